//! Nodal velocities and accelerations of a coupled solution: central differences or the
//! element equations (flux), and `a = M^-1 (f - B v - K x)`.

use super::system::*;
use super::{CoupledConditions, CoupledLoad, CoupledSystem};
use crate::error::{value_error, CoreError, CoreResult};

/// How nodal velocities are recovered from the nodal displacements.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoupledRates {
    /// Second-order differences on the (possibly non-uniform) nodes, one-sided second order at
    /// the ends (NumPy's `gradient(x, t, edge_order=2)`); the given `x'(t1)` of an initial value
    /// problem. `O(h^2)`.
    Central,
    /// From the element equations: the second row of element `e` solved for `M x'(t_e)`
    /// (the first row of element 1 for `x'(t1)` of a two-point problem). Superconvergent for
    /// elements of order 2 and 3.
    Flux,
}

fn inverse_row_major(sys: &CoupledSystem, a: &[f64], name: &'static str) -> CoreResult<Vec<f64>> {
    sys.mat(a)
        .lu()
        .try_inverse()
        .map(|m| row_major(&m))
        .ok_or_else(|| value_error(name, "is singular"))
}

/// Velocities `v` and (when given) accelerations `a = M^-1 (f - B v - K x)` of a solution `x`
/// of `sys` under `cond`, all row-major `(n + 1) x dof`, in one pass. `force` is the load at the
/// nodes (N) for the accelerations; `None` takes the nodal load of `sys` (or zero).
pub fn recover_rates(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    rates: CoupledRates,
    x: &[f64],
    force: Option<&[f64]>,
    v: &mut [f64],
    a: Option<&mut [f64]>,
) -> CoreResult<()> {
    sys.validate()?;
    let d = sys.dof;
    let n = sys.n_elements;
    let total = (n + 1) * d;
    for (name, len) in [("x", x.len()), ("v", v.len())] {
        if len != total {
            return Err(CoreError::Shape {
                argument: name,
                expected: total,
                got: len,
            });
        }
    }
    let force = match (force, sys.load) {
        (Some(f), _) => Some(f),
        (None, Some(CoupledLoad::Nodal(f))) => Some(f),
        (None, Some(CoupledLoad::Gauss(_))) if a.is_some() => {
            return Err(value_error(
                "force",
                "the accelerations of a Gauss-point load need the load at the nodes",
            ))
        }
        _ => None,
    };
    if let Some(f) = force {
        if f.len() != total {
            return Err(CoreError::Shape {
                argument: "load",
                expected: total,
                got: f.len(),
            });
        }
    }
    let minv = inverse_row_major(sys, sys.mass, "mass")?;
    match rates {
        CoupledRates::Central => central_rates(sys, x, v),
        CoupledRates::Flux => flux_rates(sys, cond, x, &minv, v)?,
    }
    if let CoupledConditions::Initial { rate, .. } = cond {
        v[..d].copy_from_slice(rate);
    }
    if let Some(a) = a {
        if a.len() != total {
            return Err(CoreError::Shape {
                argument: "a",
                expected: total,
                got: a.len(),
            });
        }
        let (b, k) = (sys.damping, sys.stiffness);
        let mut r = vec![0.0; d];
        for node in 0..=n {
            let (xi, vi) = (&x[node * d..(node + 1) * d], &v[node * d..(node + 1) * d]);
            match force {
                Some(f) => r.copy_from_slice(&f[node * d..(node + 1) * d]),
                None => r.fill(0.0),
            }
            add_mat_vec(&mut r, b, vi, -1.0);
            add_mat_vec(&mut r, k, xi, -1.0);
            let ai = &mut a[node * d..(node + 1) * d];
            ai.fill(0.0);
            add_mat_vec(ai, &minv, &r, 1.0);
        }
    }
    Ok(())
}

fn central_rates(sys: &CoupledSystem, x: &[f64], v: &mut [f64]) {
    let d = sys.dof;
    let n = sys.n_elements;
    let mesh = sys.mesh();
    let t = |i: usize| mesh.node(i);
    if n == 1 {
        let h = t(1) - t(0);
        for i in 0..d {
            let s = (x[d + i] - x[i]) / h;
            v[i] = s;
            v[d + i] = s;
        }
        return;
    }
    for node in 1..n {
        let (dx1, dx2) = (t(node) - t(node - 1), t(node + 1) - t(node));
        let ca = -dx2 / (dx1 * (dx1 + dx2));
        let cb = (dx2 - dx1) / (dx1 * dx2);
        let cc = dx1 / (dx2 * (dx1 + dx2));
        for i in 0..d {
            v[node * d + i] =
                ca * x[(node - 1) * d + i] + cb * x[node * d + i] + cc * x[(node + 1) * d + i];
        }
    }
    let (dx1, dx2) = (t(1) - t(0), t(2) - t(1));
    let ca = -(2.0 * dx1 + dx2) / (dx1 * (dx1 + dx2));
    let cb = (dx1 + dx2) / (dx1 * dx2);
    let cc = -dx1 / (dx2 * (dx1 + dx2));
    for i in 0..d {
        v[i] = ca * x[i] + cb * x[d + i] + cc * x[2 * d + i];
    }
    let (dx1, dx2) = (t(n - 1) - t(n - 2), t(n) - t(n - 1));
    let ca = dx2 / (dx1 * (dx1 + dx2));
    let cb = -(dx2 + dx1) / (dx1 * dx2);
    let cc = (2.0 * dx2 + dx1) / (dx2 * (dx1 + dx2));
    for i in 0..d {
        v[n * d + i] = ca * x[(n - 2) * d + i] + cb * x[(n - 1) * d + i] + cc * x[n * d + i];
    }
}

fn flux_rates(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    x: &[f64],
    minv: &[f64],
    v: &mut [f64],
) -> CoreResult<()> {
    let d = sys.dof;
    let minv_m = from_row_major(d, minv);
    let (mut f0, mut f1) = (vec![0.0; d], vec![0.0; d]);
    let (mut delta, mut r) = (vec![0.0; d], vec![0.0; d]);
    // M^-1 A and M^-1 R of the element's second row, recomputed when the length changes.
    let mut cached: Option<(u64, Vec<f64>, Vec<f64>)> = None;
    sys.for_each_element(|e, el| {
        if e == 1 {
            if let CoupledConditions::Boundary { .. } = cond {
                // M v_0 = f_0 - S_0 Delta_0 - R_0 x_0.
                let (s0, r0) = sys.first_row(el);
                sys.element_loads(1, el, &mut f0, &mut f1);
                for i in 0..d {
                    delta[i] = x[d + i] - x[i];
                }
                r.copy_from_slice(&f0);
                add_mat_vec(&mut r, &row_major(&s0), &delta, -1.0);
                add_mat_vec(&mut r, &row_major(&r0), &x[..d], -1.0);
                let v0 = &mut v[..d];
                v0.fill(0.0);
                add_mat_vec(v0, minv, &r, 1.0);
            }
        }
        if cached.as_ref().is_none_or(|c| c.0 != el.h.to_bits()) {
            let (ae, re) = sys.end_row(el);
            cached = Some((
                el.h.to_bits(),
                row_major(&(&minv_m * ae)),
                row_major(&(&minv_m * re)),
            ));
        }
        let (_, ma, mr) = cached.as_ref().expect("set above");
        // M v_e = -A Delta_{e-1} + R x_e - f_1.
        let (xa, xb) = (&x[(e - 1) * d..e * d], &x[e * d..(e + 1) * d]);
        for i in 0..d {
            delta[i] = xb[i] - xa[i];
        }
        let ve = &mut v[e * d..(e + 1) * d];
        ve.fill(0.0);
        add_mat_vec(ve, ma, &delta, -1.0);
        add_mat_vec(ve, mr, xb, 1.0);
        if sys.load.is_some() {
            sys.element_loads(e, el, &mut f0, &mut f1);
            add_mat_vec(ve, minv, &f1, -1.0);
        }
        Ok(())
    })
}
