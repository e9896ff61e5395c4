//! Segmented marching (multiple shooting) for two-point problems: affine transfer maps of the
//! segments joined by a banded GEPP system, with segment lengths from the model's rates.

use nalgebra::DMatrix;

use super::marching::*;
use super::{CoupledReport, CoupledSolver, CoupledSystem};
use crate::banded::Banded;
use crate::error::{value_error, CoreError, CoreResult};

/// Longest shooting segment, in rows.
const SEGMENT_ROWS: usize = 1 << 20;
/// Largest decay `exp(-alpha L h)` across one segment, as its logarithm.
const SEGMENT_DECAY: f64 = 40.0;
/// Largest growth across one segment (models with growing modes), as its logarithm.
const SEGMENT_GROWTH: f64 = 4.0;

impl<'a> CoupledSystem<'a> {
    /// Exponential rates of the model: (fastest decay, fastest growth), from the eigenvalues of
    /// the state matrix `[[0, I], [-M^-1 K, -M^-1 B]]`.
    fn rates(&self) -> CoreResult<(f64, f64)> {
        let d = self.dof;
        let lu = self.mat(self.mass).lu();
        let mk = lu
            .solve(&self.mat(self.stiffness))
            .ok_or_else(|| value_error("mass", "is singular"))?;
        let mb = lu
            .solve(&self.mat(self.damping))
            .ok_or_else(|| value_error("mass", "is singular"))?;
        let mut a = DMatrix::<f64>::zeros(2 * d, 2 * d);
        for i in 0..d {
            a[(i, d + i)] = 1.0;
            for j in 0..d {
                a[(d + i, j)] = -mk[(i, j)];
                a[(d + i, d + j)] = -mb[(i, j)];
            }
        }
        let ev = a.complex_eigenvalues();
        let decay = ev.iter().map(|z| (-z.re).max(0.0)).fold(0.0, f64::max);
        let grow = ev.iter().map(|z| z.re.max(0.0)).fold(0.0, f64::max);
        if !(decay.is_finite() && grow.is_finite()) {
            return Err(value_error(
                "damping",
                "the state matrix has non-finite eigenvalues",
            ));
        }
        Ok((decay, grow))
    }
}

/// Segmented marching: states `X = (x_j, Delta_{j-1})` at the segment starts, affine maps
/// `X_{k+1} = T_k X_k + c_k` (`T_k` from marching the unit states without load, `c_k` from
/// marching the zero state with it), a banded GEPP system for the two-point conditions.
pub(super) fn shooting(
    sys: &CoupledSystem,
    xa: &[f64],
    xb: &[f64],
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    let d = sys.dof;
    let n = sys.n_elements;
    let m2 = 2 * d;
    if n == 1 {
        x[..d].copy_from_slice(xa);
        x[d..].copy_from_slice(xb);
        return Ok(CoupledReport {
            solver: CoupledSolver::Shooting,
            fell_back: false,
            segments: 0,
            min_pivot_ratio: 1.0,
            scaled_residual: f64::NAN,
        });
    }
    let stp = Stepper::new(sys)?;
    let h = sys.h();
    let (decay, grow) = sys.rates()?;
    let mut seg = SEGMENT_ROWS;
    if decay > 0.0 {
        seg = seg.min(((SEGMENT_DECAY / (decay * h)) as usize).max(16));
    }
    if grow > 0.0 {
        seg = seg.min(((SEGMENT_GROWTH / (grow * h)) as usize).max(16));
    }
    let rows = n - 1;
    let seg = seg.min(rows).max(1);
    let k_segments = rows.div_ceil(seg);
    let bounds: Vec<usize> = (0..=k_segments).map(|k| (1 + k * seg).min(n)).collect();

    // Transfer maps (column c = image of unit state e_c), row-major 2d x 2d.
    let mut maps: Vec<Vec<f64>> = Vec::with_capacity(k_segments);
    let mut particular: Vec<Vec<f64>> = Vec::new();
    let mut e = vec![0.0; m2];
    for k in 0..k_segments {
        let mut t = vec![0.0; m2 * m2];
        for c in 0..m2 {
            e.fill(0.0);
            e[c] = 1.0;
            let mut st = BlockState::new(&e[..d], &e[d..]);
            march_any(
                &stp,
                &mut st,
                bounds[k],
                bounds[k + 1] - bounds[k],
                None,
                false,
            );
            for i in 0..d {
                t[i * m2 + c] = st.x[i].value();
                t[(d + i) * m2 + c] = st.delta[i].value();
            }
        }
        if stp.g.is_some() {
            let z = vec![0.0; d];
            let mut st = BlockState::new(&z, &z);
            march_any(
                &stp,
                &mut st,
                bounds[k],
                bounds[k + 1] - bounds[k],
                None,
                true,
            );
            let mut c = vec![0.0; m2];
            for i in 0..d {
                c[i] = st.x[i].value();
                c[d + i] = st.delta[i].value();
            }
            if c.iter().any(|v| !v.is_finite()) {
                return Err(CoreError::Overflow {
                    message: "a segment load response overflowed".into(),
                });
            }
            particular.push(c);
        }
        if t.iter().any(|v| !v.is_finite()) {
            return Err(CoreError::Overflow {
                message: "a segment transfer map overflowed".into(),
            });
        }
        maps.push(t);
    }

    let size = m2 * (k_segments + 1);
    let mut a = Banded::zeros(size, 3 * d - 1, d)?;
    let mut rhs = vec![0.0; size];
    for i in 0..d {
        // x_0 = x_1 - Delta_0 = xa
        a.set(i, i, 1.0);
        a.set(i, d + i, -1.0);
        rhs[i] = xa[i];
    }
    for (k, t) in maps.iter().enumerate() {
        for i in 0..m2 {
            let r = d + m2 * k + i;
            for c in 0..m2 {
                a.set(r, m2 * k + c, -t[i * m2 + c]);
            }
            a.set(r, m2 * (k + 1) + i, 1.0);
            if let Some(c) = particular.get(k) {
                rhs[r] = c[i];
            }
        }
    }
    for i in 0..d {
        a.set(size - d + i, m2 * k_segments + i, 1.0);
        rhs[size - d + i] = xb[i];
    }
    let ratio = a.solve_in_place(&mut rhs)?;
    if !(ratio > 16.0 * f64::EPSILON) {
        return Err(CoreError::Singular {
            row: 0,
            message: "the two-point problem of the coupled model is singular on this horizon (the boundary values do not determine the solution)".into(),
        });
    }

    x[..d].copy_from_slice(xa);
    for k in 0..k_segments {
        let s0 = &rhs[m2 * k..m2 * (k + 1)];
        let mut st = BlockState::new(&s0[..d], &s0[d..]);
        let b = bounds[k];
        x[b * d..(b + 1) * d].copy_from_slice(&s0[..d]);
        let steps = bounds[k + 1] - b;
        march_any(
            &stp,
            &mut st,
            b,
            steps,
            Some(&mut x[(b + 1) * d..(b + 1 + steps) * d]),
            true,
        );
    }
    x[n * d..].copy_from_slice(xb);
    Ok(CoupledReport {
        solver: CoupledSolver::Shooting,
        fell_back: false,
        segments: k_segments,
        min_pivot_ratio: ratio,
        scaled_residual: f64::NAN,
    })
}
