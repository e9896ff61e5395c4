//! Nodal velocities and accelerations of a coupled solution: central differences or the
//! element equations (flux), and `a = M^-1 (f - B v - K x)`.

use rayon::prelude::*;

use super::load::{LoadTaps, Values};
use super::system::*;
use super::{CoupledConditions, CoupledLoad, CoupledSystem};
use crate::error::{value_error, CoreError, CoreResult};
use crate::passes::block_finite;
use crate::superpose::combine;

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

/// The load at the nodes, for the accelerations.
#[derive(Debug, Clone, Copy)]
pub enum NodalForce<'a> {
    /// The force itself, `(n + 1) x dof` values row-major by node.
    Values(&'a [f64]),
    /// Inputs at the nodes through the system's load map `W` (`dof x w`): one slice of `n + 1`
    /// values per column of `W`, the force `W u` (a ground input's `z`, `z'`: the force is not
    /// stored).
    Inputs(&'a [&'a [f64]]),
}

fn inverse_row_major(sys: &CoupledSystem, a: &[f64], name: &'static str) -> CoreResult<Vec<f64>> {
    sys.mat(a)
        .lu()
        .try_inverse()
        .map(|m| row_major(&m))
        .ok_or_else(|| value_error(name, "is singular"))
}

/// Nodes above which the recovery runs in parallel over blocks of nodes; below it one thread
/// does it all (a small solve pays no thread start-up).
const PARALLEL_NODES: usize = 1 << 16;

/// Nodes per parallel block: large enough that scheduling is negligible, small enough that a
/// block's rows of `x`, `v` and `a` stay in cache together.
const BLOCK: usize = 1 << 14;

/// Velocities `v` and (when given) accelerations `a = M^-1 (f - B v - K x)` of a solution `x`
/// of `sys` under `cond`, all row-major `(n + 1) x dof`, in one pass over the nodes. `force` is
/// the load at the nodes (N) for the accelerations, given or as inputs through the load map
/// ([`NodalForce`]; read only for the accelerations, and scanned for finiteness only where an
/// acceleration is not finite, to name it); `None` takes the nodal load of `sys` (or zero).
/// With `parallel`, a mesh of more than `PARALLEL_NODES` nodes is done in blocks of nodes on
/// rayon's current pool; every node's values are the same whatever the blocks.
#[allow(clippy::too_many_arguments)]
pub fn recover_rates(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    rates: CoupledRates,
    x: &[f64],
    force: Option<NodalForce>,
    v: &mut [f64],
    a: Option<&mut [f64]>,
    parallel: bool,
) -> CoreResult<()> {
    sys.validate()?;
    recover_rates_of_valid(sys, cond, rates, x, force, v, a, parallel)
}

/// [`recover_rates`] of a system that has passed [`CoupledSystem::validate`], or whose solution
/// `x` came finite from [`super::solve_coupled_into`] (an initial value problem's load is then
/// finite, see there): its load is not scanned again.
#[allow(clippy::too_many_arguments)]
pub(crate) fn recover_rates_of_valid(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    rates: CoupledRates,
    x: &[f64],
    force: Option<NodalForce>,
    v: &mut [f64],
    a: Option<&mut [f64]>,
    parallel: bool,
) -> CoreResult<()> {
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
        (None, Some(_)) if sys.load_map.is_some() => {
            if a.is_some() {
                return Err(value_error(
                    "force",
                    "the accelerations of a load given through a load map need the load at the nodes",
                ));
            }
            None
        }
        (None, Some(CoupledLoad::Nodal(f))) => Some(NodalForce::Values(f)),
        (None, Some(CoupledLoad::Gauss(_))) if a.is_some() => {
            return Err(value_error(
                "force",
                "the accelerations of a Gauss-point load need the load at the nodes",
            ))
        }
        _ => None,
    };
    check_force(sys, force)?;
    if let Some(a) = a.as_deref() {
        if a.len() != total {
            return Err(CoreError::Shape {
                argument: "a",
                expected: total,
                got: a.len(),
            });
        }
    }
    let minv = inverse_row_major(sys, sys.mass, "mass")?;
    let job = Recovery {
        sys,
        cond,
        rates,
        x,
        force,
        minv: &minv,
    };
    let block = (parallel && n + 1 > PARALLEL_NODES).then_some(BLOCK);
    job.run(v, a, block)
}

/// The shapes of a nodal force for `sys`: `(n + 1) x dof` values, or one slice of `n + 1`
/// inputs per column of its load map (checked before a solve whose rates read it, so that a
/// bad force is refused before the solve's work).
pub(crate) fn check_force(sys: &CoupledSystem, force: Option<NodalForce>) -> CoreResult<()> {
    let n = sys.n_elements;
    let total = (n + 1) * sys.dof;
    match force {
        Some(NodalForce::Values(f)) if f.len() != total => {
            return Err(CoreError::Shape {
                argument: "load",
                expected: total,
                got: f.len(),
            });
        }
        Some(NodalForce::Inputs(u)) => {
            let w = sys.load_width();
            if sys.load_map.is_none() || u.len() != w {
                return Err(value_error(
                    "force_inputs",
                    format!(
                        "one slice per column of load_map expected ({w}), got {}{}",
                        u.len(),
                        if sys.load_map.is_none() {
                            " and no load_map"
                        } else {
                            ""
                        }
                    ),
                ));
            }
            if let Some(bad) = u.iter().find(|p| p.len() != n + 1) {
                return Err(CoreError::Shape {
                    argument: "force_inputs",
                    expected: n + 1,
                    got: bad.len(),
                });
            }
        }
        _ => {}
    }
    Ok(())
}

/// An overflow error naming the first node of the block (rows from node `first`) whose
/// `what` is not finite: a value float64 cannot hold is never returned.
fn not_finite(what: &str, first: usize, d: usize, values: &[f64]) -> CoreResult<()> {
    if block_finite(values) {
        return Ok(());
    }
    let i = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
    Err(CoreError::Overflow {
        message: format!(
            "the {what} is not representable in float64 (first at node {}); the displacements are, but their rates exceed 1.8e308",
            first + i / d
        ),
    })
}

/// One recovery: everything a block of nodes needs.
struct Recovery<'r, 's> {
    sys: &'r CoupledSystem<'s>,
    cond: CoupledConditions<'r>,
    rates: CoupledRates,
    x: &'r [f64],
    force: Option<NodalForce<'r>>,
    minv: &'r [f64],
}

impl Recovery<'_, '_> {
    /// All nodes: in one piece (`block` `None`), else in parallel blocks of `block` nodes.
    fn run(&self, v: &mut [f64], a: Option<&mut [f64]>, block: Option<usize>) -> CoreResult<()> {
        let d = self.sys.dof;
        let Some(b) = block else {
            return self.nodes(0, v, a);
        };
        match a {
            Some(a) => v
                .par_chunks_mut(b * d)
                .zip(a.par_chunks_mut(b * d))
                .enumerate()
                .try_for_each(|(k, (vb, ab))| self.nodes(k * b, vb, Some(ab))),
            None => v
                .par_chunks_mut(b * d)
                .enumerate()
                .try_for_each(|(k, vb)| self.nodes(k * b, vb, None)),
        }
    }

    /// The rows of the nodes `first..` held in `v` (and `a`): velocities, the given `x'(t1)` of
    /// an initial value problem, then the accelerations.
    fn nodes(&self, first: usize, v: &mut [f64], a: Option<&mut [f64]>) -> CoreResult<()> {
        let d = self.sys.dof;
        match self.rates {
            CoupledRates::Central => match d {
                1 => central_rates::<1>(self.sys, self.x, first, v),
                2 => central_rates::<2>(self.sys, self.x, first, v),
                3 => central_rates::<3>(self.sys, self.x, first, v),
                4 => central_rates::<4>(self.sys, self.x, first, v),
                _ => central_rates::<0>(self.sys, self.x, first, v),
            },
            CoupledRates::Flux => flux_rates(self.sys, self.cond, self.x, self.minv, first, v)?,
        }
        if first == 0 {
            if let CoupledConditions::Initial { rate, .. } = self.cond {
                v[..d].copy_from_slice(rate);
            }
        }
        if let Some(a) = a {
            match d {
                1 => self.accelerations::<1>(first, v, a),
                2 => self.accelerations::<2>(first, v, a),
                3 => self.accelerations::<3>(first, v, a),
                4 => self.accelerations::<4>(first, v, a),
                5 => self.accelerations::<5>(first, v, a),
                6 => self.accelerations::<6>(first, v, a),
                7 => self.accelerations::<7>(first, v, a),
                8 => self.accelerations::<8>(first, v, a),
                9 => self.accelerations::<9>(first, v, a),
                10 => self.accelerations::<10>(first, v, a),
                _ => self.accelerations::<0>(first, v, a),
            }
            if !block_finite(a) {
                // A non-finite force value makes its node's accelerations so: named before the
                // overflow (the force is scanned only here).
                let nodes = first..first + a.len() / d;
                match self.force {
                    Some(NodalForce::Inputs(u)) => {
                        for (j, plane) in u.iter().enumerate() {
                            if let Some(k) =
                                plane[nodes.clone()].iter().position(|v| !v.is_finite())
                            {
                                return Err(value_error(
                                    "load",
                                    format!("input {j} at node {} is not finite", first + k),
                                ));
                            }
                        }
                    }
                    Some(NodalForce::Values(f)) => {
                        let block = &f[nodes.start * d..nodes.end * d];
                        if let Some(k) = block.iter().position(|v| !v.is_finite()) {
                            return Err(value_error(
                                "force",
                                format!("value {} of node {} is not finite", k % d, first + k / d),
                            ));
                        }
                    }
                    None => {}
                }
                not_finite("acceleration", first, d, a)?;
            }
        }
        not_finite("velocity", first, d, v)
    }

    /// `a = M^-1 f - (M^-1 B) v - (M^-1 K) x` at the nodes `first..` of the block: two
    /// products a node without load, three with. `D` is the number of coordinates when known at
    /// compile time (the loops unrolled), else 0.
    fn accelerations<const D: usize>(&self, first: usize, v: &[f64], a: &mut [f64]) {
        let d = if D == 0 { self.sys.dof } else { D };
        let minv = from_row_major(d, self.minv);
        let (b, k) = (
            from_row_major(d, &self.sys.damping[..d * d]),
            from_row_major(d, &self.sys.stiffness[..d * d]),
        );
        // Column-major, so each node's sums advance together (see `add_mat_vec_cols`).
        let (mb, mk) = (&minv * b, &minv * k);
        // Inputs through the load map: M^-1 W, column-major (`w` columns of `d`).
        let mw = match (self.force, self.sys.load_map) {
            (Some(NodalForce::Inputs(_)), Some(map)) => {
                let w = self.sys.load_width();
                &minv * nalgebra::DMatrix::from_row_slice(d, w, &map[..d * w])
            }
            _ => nalgebra::DMatrix::zeros(d, 0),
        };
        let job = Accelerations {
            mb: mb.as_slice(),
            mk: mk.as_slice(),
            minv: minv.as_slice(),
            mw: mw.as_slice(),
            force: self.force,
            x: self.x,
            first,
        };
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { job.run_avx2::<D>(v, a) };
                return;
            }
        }
        job.run::<D>(v, a)
    }
}

/// The accelerations of a block of nodes from column-major `M^-1 B`, `M^-1 K` and `M^-1` (or
/// `M^-1 W` for inputs through the load map).
struct Accelerations<'a> {
    mb: &'a [f64],
    mk: &'a [f64],
    minv: &'a [f64],
    /// `M^-1 W` column-major for inputs through the load map (else empty).
    mw: &'a [f64],
    force: Option<NodalForce<'a>>,
    x: &'a [f64],
    first: usize,
}

impl Accelerations<'_> {
    #[inline(always)]
    fn run<const D: usize>(&self, v: &[f64], a: &mut [f64]) {
        if D == 0 {
            return self.run_dynamic(v, a);
        }
        let (mb, mk, minv) = (
            columns::<D>(self.mb),
            columns::<D>(self.mk),
            columns::<D>(self.minv),
        );
        let rows = v.chunks_exact(D).zip(a.chunks_exact_mut(D)).enumerate();
        match self.force {
            None => {
                for (j, (vi, ai)) in rows {
                    let at = (self.first + j) * D;
                    let sb = combine::<D>(&mb, |c| vi[c]);
                    let sk = combine::<D>(&mk, |c| self.x[at + c]);
                    for i in 0..D {
                        ai[i] = (0.0 - sb[i]) - sk[i];
                    }
                }
            }
            Some(NodalForce::Values(f)) => {
                for (j, (vi, ai)) in rows {
                    let at = (self.first + j) * D;
                    let sf = combine::<D>(&minv, |c| f[at + c]);
                    let sb = combine::<D>(&mb, |c| vi[c]);
                    let sk = combine::<D>(&mk, |c| self.x[at + c]);
                    for i in 0..D {
                        ai[i] = (sf[i] - sb[i]) - sk[i];
                    }
                }
            }
            Some(NodalForce::Inputs(u)) => {
                let mw: Vec<[f64; D]> = self
                    .mw
                    .chunks_exact(D)
                    .map(|c| std::array::from_fn(|i| c[i]))
                    .collect();
                for (j, (vi, ai)) in rows {
                    let node = self.first + j;
                    let at = node * D;
                    let sf = combine::<D>(&mw, |c| u[c][node]);
                    let sb = combine::<D>(&mb, |c| vi[c]);
                    let sk = combine::<D>(&mk, |c| self.x[at + c]);
                    for i in 0..D {
                        ai[i] = (sf[i] - sb[i]) - sk[i];
                    }
                }
            }
        }
    }

    /// Any width (taken from the matrices).
    fn run_dynamic(&self, v: &[f64], a: &mut [f64]) {
        let d = self.mb.len().isqrt();
        let mut s = vec![0.0; d];
        let mut ui = Vec::new();
        for (j, (vi, ai)) in v.chunks_exact(d).zip(a.chunks_exact_mut(d)).enumerate() {
            let node = self.first + j;
            let at = node * d;
            ai.fill(0.0);
            match self.force {
                Some(NodalForce::Values(f)) => {
                    add_mat_vec_cols(ai, self.minv, &f[at..at + d], 1.0, &mut s)
                }
                Some(NodalForce::Inputs(u)) => {
                    ui.clear();
                    ui.extend(u.iter().map(|p| p[node]));
                    add_mat_vec_cols(ai, self.mw, &ui, 1.0, &mut s);
                }
                None => {}
            }
            add_mat_vec_cols(ai, self.mb, vi, -1.0, &mut s);
            add_mat_vec_cols(ai, self.mk, &self.x[at..at + d], -1.0, &mut s);
        }
    }

    /// [`Self::run`] compiled for AVX2 (the same operations, wider vectors).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2<const D: usize>(&self, v: &[f64], a: &mut [f64]) {
        self.run::<D>(v, a)
    }
}

/// The columns of a column-major `D x D` matrix.
fn columns<const D: usize>(m: &[f64]) -> [[f64; D]; D] {
    std::array::from_fn(|c| std::array::from_fn(|i| m[c * D + i]))
}

/// Central-difference velocities of the nodes `first..` whose rows `v` holds. Each node time
/// is computed once (a rolling window of three). `D` is the number of coordinates when known
/// at compile time, else 0.
fn central_rates<const D: usize>(sys: &CoupledSystem, x: &[f64], first: usize, v: &mut [f64]) {
    let d = if D == 0 { sys.dof } else { D };
    let n = sys.n_elements;
    let end = first + v.len() / d;
    let mesh = sys.mesh();
    let t = |i: usize| mesh.node(i);
    let row = |node: usize| (node - first) * d;
    if n == 1 {
        let h = t(1) - t(0);
        for node in first..end {
            for i in 0..d {
                v[row(node) + i] = (x[d + i] - x[i]) / h;
            }
        }
        return;
    }
    let (lo, hi) = (first.max(1), end.min(n));
    if sys.nodes.is_none() {
        // Uniform: the element length itself, not differences of rounded node times (those
        // carry a relative error of eps t / h, 2e-9 at t = 5 s on 1e7 elements).
        let inv2h = 0.5 / sys.h();
        for node in lo..hi {
            let r = row(node);
            let (vr, xs) = (&mut v[r..r + d], &x[(node - 1) * d..(node + 2) * d]);
            let (xa, xc) = (&xs[..d], &xs[2 * d..]);
            for i in 0..d {
                vr[i] = (xc[i] - xa[i]) * inv2h;
            }
        }
        if first == 0 {
            for i in 0..d {
                v[i] = (4.0 * x[d + i] - 3.0 * x[i] - x[2 * d + i]) * inv2h;
            }
        }
        if end == n + 1 {
            let r = row(n);
            for i in 0..d {
                v[r + i] =
                    (3.0 * x[n * d + i] - 4.0 * x[(n - 1) * d + i] + x[(n - 2) * d + i]) * inv2h;
            }
        }
        return;
    }
    if lo < hi {
        let (mut t0, mut t1) = (t(lo - 1), t(lo));
        for node in lo..hi {
            let t2 = t(node + 1);
            let (dx1, dx2) = (t1 - t0, t2 - t1);
            let ca = -dx2 / (dx1 * (dx1 + dx2));
            let cb = (dx2 - dx1) / (dx1 * dx2);
            let cc = dx1 / (dx2 * (dx1 + dx2));
            let r = row(node);
            let (vr, xs) = (&mut v[r..r + d], &x[(node - 1) * d..(node + 2) * d]);
            let (xa, xb, xc) = (&xs[..d], &xs[d..2 * d], &xs[2 * d..]);
            for i in 0..d {
                vr[i] = ca * xa[i] + cb * xb[i] + cc * xc[i];
            }
            (t0, t1) = (t1, t2);
        }
    }
    if first == 0 {
        let (ta, tb, tc) = (t(0), t(1), t(2));
        let (dx1, dx2) = (tb - ta, tc - tb);
        let ca = -(2.0 * dx1 + dx2) / (dx1 * (dx1 + dx2));
        let cb = (dx1 + dx2) / (dx1 * dx2);
        let cc = -dx1 / (dx2 * (dx1 + dx2));
        for i in 0..d {
            v[i] = ca * x[i] + cb * x[d + i] + cc * x[2 * d + i];
        }
    }
    if end == n + 1 {
        let (ta, tb, tc) = (t(n - 2), t(n - 1), t(n));
        let (dx1, dx2) = (tb - ta, tc - tb);
        let ca = dx2 / (dx1 * (dx1 + dx2));
        let cb = -(dx2 + dx1) / (dx1 * dx2);
        let cc = (2.0 * dx2 + dx1) / (dx2 * (dx1 + dx2));
        let r = row(n);
        for i in 0..d {
            v[r + i] = ca * x[(n - 2) * d + i] + cb * x[(n - 1) * d + i] + cc * x[n * d + i];
        }
    }
}

/// The flux velocities `v_e = -(M^-1 A) Delta_{e-1} + (M^-1 R) x_e - M^-1 f_1(e)` of nodes
/// `e >= 1` for one shared element row: the load term from the taps of
/// [`CoupledSystem::end_load_taps`] (premultiplied by `M^-1`), or none. `ma` and `mr` are
/// column-major, so each node's `d` sums advance together (vectorised across the rows) while
/// each still runs over the columns in order from 0: without load these are the operations of
/// [`flux_rates`]'s general loop in its order.
struct FluxRows<'a> {
    ma: &'a [f64],
    mr: &'a [f64],
    taps: Option<&'a LoadTaps<'a>>,
    x: &'a [f64],
}

impl FluxRows<'_> {
    /// The nodes `first..` (`first >= 1`) whose rows `v` holds, `D` coordinates each (0: taken
    /// from the matrices); compiled for AVX2 where the CPU has it (the same operations).
    fn run<const D: usize>(&self, first: usize, v: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { self.run_avx2::<D>(first, v) };
                return;
            }
        }
        self.rows::<D>(first, v)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2<const D: usize>(&self, first: usize, v: &mut [f64]) {
        self.rows::<D>(first, v)
    }

    /// The taps as columns of `d`, point by point and input by input, so that the load's sums
    /// advance together as the others do (each in the order of the points and inputs), and a
    /// buffer for one element's load values.
    fn tap_columns(&self, d: usize) -> (Vec<f64>, Vec<f64>) {
        let Some(t) = self.taps else {
            return (Vec::new(), Vec::new());
        };
        let w = t.width;
        let mut ut = vec![0.0; t.u.len()];
        for (p, u) in t.u.chunks_exact(d * w).enumerate() {
            for i in 0..d {
                for k in 0..w {
                    ut[(p * w + k) * d + i] = u[i * w + k];
                }
            }
        }
        let points = t.u.len() / d;
        (ut, vec![0.0; points])
    }

    #[inline(always)]
    fn rows<const D: usize>(&self, first: usize, v: &mut [f64]) {
        if D == 0 {
            return self.rows_dynamic(first, v);
        }
        let (ca, cr) = (columns::<D>(self.ma), columns::<D>(self.mr));
        let (flat, _) = self.tap_columns(D);
        let ut: Vec<[f64; D]> = flat
            .chunks_exact(D)
            .map(|c| std::array::from_fn(|i| c[i]))
            .collect();
        let x = self.x;
        let width = self.taps.map_or(1, |t| t.width);
        // Blocks of nodes, each node's sums advancing side by side with the others' (their
        // chains are independent), each in combine's order over its columns and taps.
        const NODES: usize = 8;
        for (jb, vb) in v.chunks_mut(NODES * D).enumerate() {
            let nb = vb.len() / D;
            let e0 = first + jb * NODES;
            let (mut s1, mut s2) = ([[0.0f64; D]; NODES], [[0.0f64; D]; NODES]);
            for k in 0..D {
                for b in 0..nb {
                    let e = e0 + b;
                    let (xa, xb) = (x[(e - 1) * D + k], x[e * D + k]);
                    let dk = xb - xa;
                    for i in 0..D {
                        s1[b][i] += ca[k][i] * dk;
                        s2[b][i] += cr[k][i] * xb;
                    }
                }
            }
            for b in 0..nb {
                for i in 0..D {
                    vb[b * D + i] = (0.0 - s1[b][i]) + s2[b][i];
                }
            }
            let Some(t) = self.taps else { continue };
            // The taps' sums over the points and, within each, the inputs, in that order,
            // read where the values lie.
            let mut s3 = [[0.0f64; D]; NODES];
            for (k, point) in ut.chunks_exact(width).enumerate() {
                for (j, col) in point.iter().enumerate() {
                    for b in 0..nb {
                        let p = (e0 + b - 1) * t.stride + k;
                        let xk = match t.values {
                            Values::Rows(r) => r[p * width + j],
                            Values::Planes(planes) => planes[j][p],
                        };
                        for i in 0..D {
                            s3[b][i] += col[i] * xk;
                        }
                    }
                }
            }
            for b in 0..nb {
                for i in 0..D {
                    vb[b * D + i] -= s3[b][i];
                }
            }
        }
    }

    /// [`Self::rows`] of any width (taken from the matrices).
    fn rows_dynamic(&self, first: usize, v: &mut [f64]) {
        let d = self.ma.len().isqrt();
        let (ut, mut buf) = self.tap_columns(d);
        let (mut delta, mut s) = (vec![0.0; d], vec![0.0; d]);
        let x = self.x;
        for (j, ve) in v.chunks_exact_mut(d).enumerate() {
            let e = first + j;
            let (xa, xb) = (&x[(e - 1) * d..e * d], &x[e * d..(e + 1) * d]);
            for k in 0..d {
                delta[k] = xb[k] - xa[k];
            }
            ve.fill(0.0);
            add_mat_vec_cols(ve, self.ma, &delta, -1.0, &mut s);
            add_mat_vec_cols(ve, self.mr, xb, 1.0, &mut s);
            if let Some(t) = self.taps {
                let w = t.width;
                t.values
                    .gather((e - 1) * t.stride, buf.len() / w, w, &mut buf);
                add_mat_vec_cols(ve, &ut, &buf, -1.0, &mut s);
            }
        }
    }
}

/// `y += sign (A v)` for a column-major `d x d` `A`: the `d` sums advance together, each over
/// the columns in order from 0 (the operations of [`add_mat_vec`] on the row-major `A`).
#[inline(always)]
fn add_mat_vec_cols(y: &mut [f64], a: &[f64], v: &[f64], sign: f64, s: &mut [f64]) {
    let d = y.len();
    s.fill(0.0);
    for (col, &vk) in a.chunks_exact(d).zip(v) {
        for i in 0..d {
            s[i] += col[i] * vk;
        }
    }
    for i in 0..d {
        y[i] += sign * s[i];
    }
}

/// Flux velocities of the nodes `first..` whose rows `v` holds: node `e >= 1` from element
/// `e`, node 0 of a two-point problem from element 1.
fn flux_rates(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    x: &[f64],
    minv: &[f64],
    first: usize,
    v: &mut [f64],
) -> CoreResult<()> {
    let d = sys.dof;
    if sys.nodes.is_some() || v.len() < 2 * d {
        return flux_rates_general(sys, cond, x, minv, first, v);
    }
    // One element length: the element rows (and the load's taps) are the same for every node.
    let (first, v) = if first == 0 {
        let (v0, rest) = v.split_at_mut(d);
        flux_rates_general(sys, cond, x, minv, 0, v0)?;
        (1, rest)
    } else {
        (first, v)
    };
    let el = sys.element_blocks(sys.h())?;
    let minv_m = from_row_major(d, minv);
    let (ae, re) = sys.end_row(&el);
    let (ma, mr) = (&minv_m * ae, &minv_m * re);
    let (ma, mr) = (ma.as_slice(), mr.as_slice());
    let taps = sys.end_load_taps(&el, minv);
    let job = FluxRows {
        ma,
        mr,
        taps: taps.as_ref(),
        x,
    };
    match d {
        1 => job.run::<1>(first, v),
        2 => job.run::<2>(first, v),
        3 => job.run::<3>(first, v),
        4 => job.run::<4>(first, v),
        5 => job.run::<5>(first, v),
        6 => job.run::<6>(first, v),
        7 => job.run::<7>(first, v),
        8 => job.run::<8>(first, v),
        9 => job.run::<9>(first, v),
        10 => job.run::<10>(first, v),
        _ => job.run::<0>(first, v),
    }
    Ok(())
}

/// [`flux_rates`] element by element, the element data recomputed where the length changes
/// (explicit nodes), and node 0.
fn flux_rates_general(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    x: &[f64],
    minv: &[f64],
    first: usize,
    v: &mut [f64],
) -> CoreResult<()> {
    let d = sys.dof;
    let end = first + v.len() / d;
    let minv_m = from_row_major(d, minv);
    let (mut f0, mut f1) = (vec![0.0; d], vec![0.0; d]);
    let (mut delta, mut r) = (vec![0.0; d], vec![0.0; d]);
    // M^-1 A and M^-1 R of the element's second row, recomputed when the length changes.
    let mut cached: Option<(u64, Vec<f64>, Vec<f64>)> = None;
    let elements = first.max(1)..=(end - 1).max(1);
    sys.for_each_element_in(elements, |e, el| {
        if e == 1 && first == 0 {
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
        if e >= end {
            return Ok(());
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
        let ve = &mut v[(e - first) * d..(e - first + 1) * d];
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The parallel blocks (the path above `PARALLEL_NODES`) give the very same bits as one
    /// pass on one thread, for both recoveries, uniform and explicit nodes, with and without
    /// load (the unloaded uniform flux blocks take their own loop), both conditions.
    #[test]
    fn parallel_blocks_equal_one_pass_bitwise() {
        let (mass, damping, stiffness) = (
            [2.0, 0.3, 0.3, 1.5],
            [0.4, -0.1, -0.1, 0.2],
            [50.0, -20.0, -20.0, 80.0],
        );
        let n = PARALLEL_NODES + 4321;
        let d = 2;
        // Three element lengths (exact multiples of 2^-15, so the flux recovery builds the
        // element data a few times per block, not once per element), joined unevenly.
        let mut nodes = vec![0.0; n + 1];
        let mut units = 0u64;
        for (i, t) in nodes.iter_mut().enumerate().skip(1) {
            units += if i < n / 3 {
                1
            } else if i < 4 * n / 5 {
                3
            } else {
                2
            };
            *t = units as f64 / 32768.0;
        }
        let x: Vec<f64> = (0..(n + 1) * d)
            .map(|k| (0.001 * k as f64).sin() + 0.01 * (k % 7) as f64)
            .collect();
        let f: Vec<f64> = (0..(n + 1) * d).map(|k| (0.003 * k as f64).cos()).collect();
        let (start, end, rate) = ([0.01, -0.02], [0.0, 0.005], [0.3, -0.1]);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        for (explicit, loaded) in [(false, true), (true, true), (false, false), (true, false)] {
            for order in [1, 2] {
                let sys = CoupledSystem {
                    dof: d,
                    mass: &mass,
                    damping: &damping,
                    stiffness: &stiffness,
                    t1: 0.0,
                    t2: nodes[n],
                    n_elements: n,
                    nodes: explicit.then_some(&nodes[..]),
                    order,
                    load: loaded.then_some(CoupledLoad::Nodal(&f)),
                    load_map: None,
                };
                let conds = [
                    CoupledConditions::Boundary {
                        start: &start,
                        end: &end,
                    },
                    CoupledConditions::Initial {
                        value: &start,
                        rate: &rate,
                    },
                ];
                for cond in conds {
                    for rates in [CoupledRates::Central, CoupledRates::Flux] {
                        let run = |parallel: bool| {
                            let (mut v, mut a) = (vec![0.0; x.len()], vec![0.0; x.len()]);
                            pool.install(|| {
                                recover_rates(
                                    &sys,
                                    cond,
                                    rates,
                                    &x,
                                    None,
                                    &mut v,
                                    Some(&mut a),
                                    parallel,
                                )
                            })
                            .unwrap();
                            (v, a)
                        };
                        let (v1, a1) = run(false);
                        let (vp, ap) = run(true);
                        let tag = format!("{explicit} {order} {cond:?} {rates:?}");
                        assert!(
                            v1.iter().all(|v| v.is_finite()) && v1[d * 1000] != 0.0,
                            "{tag}"
                        );
                        let bits = |s: &[f64]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(&v1), bits(&vp), "{tag}: v");
                        assert_eq!(bits(&a1), bits(&ap), "{tag}: a");
                        // Without accelerations, the same velocities.
                        let mut v2 = vec![0.0; x.len()];
                        pool.install(|| {
                            recover_rates(&sys, cond, rates, &x, None, &mut v2, None, true)
                        })
                        .unwrap();
                        assert_eq!(bits(&v1), bits(&v2), "{tag}: v alone");
                    }
                }
            }
        }
    }

    /// The loaded flux velocities of a uniform mesh (the load's taps, premultiplied by `M^-1`)
    /// equal the element-by-element loop ([`CoupledSystem::element_loads`], then `M^-1`) to
    /// the rounding of the regrouped load sum: per component at most 32 eps times that sum
    /// taken in absolute values (`|M^-1| |B_p| |W| |u_p|`), plus the last addition's rounding
    /// (one unit in the last place of the velocity), for nodal and Gauss-point loads,
    /// with and without a load map, orders 1 to 3, both conditions.
    #[test]
    fn uniform_loaded_flux_equals_the_element_loop() {
        let (m3, b3, k3) = (
            [2.0, 0.3, 0.0, 0.3, 1.5, 0.1, 0.0, 0.1, 1.0],
            [0.4, -0.1, 0.0, -0.1, 0.3, -0.05, 0.0, -0.05, 0.2],
            [50.0, -20.0, 0.0, -20.0, 80.0, -10.0, 0.0, -10.0, 30.0],
        );
        let n = 257;
        let (t2, eps) = (3.0, f64::EPSILON);
        for d in [2usize, 3] {
            let pick =
                |a: &[f64; 9]| -> Vec<f64> { (0..d * d).map(|k| a[(k / d) * 3 + k % d]).collect() };
            let (mass, damping, stiffness) = (pick(&m3), pick(&b3), pick(&k3));
            let x: Vec<f64> = (0..(n + 1) * d)
                .map(|k| (0.01 * k as f64).sin() + 0.1 * (k % 5) as f64)
                .collect();
            let map: Vec<f64> = (0..d * 2).map(|k| 1.0 + 0.5 * k as f64).collect();
            let (start, rate) = (vec![0.01; d], vec![0.2; d]);
            for order in [1, 2, 3] {
                let gauss_w: Vec<f64> = (0..n * (order + 1) * d)
                    .map(|k| 10.0 * (0.007 * k as f64).cos())
                    .collect();
                let gauss_2: Vec<f64> = (0..n * (order + 1) * 2)
                    .map(|k| 10.0 * (0.005 * k as f64).sin())
                    .collect();
                let nodal_w: Vec<f64> = (0..(n + 1) * d).map(|k| (0.02 * k as f64).cos()).collect();
                let nodal_2: Vec<f64> = (0..(n + 1) * 2).map(|k| (0.03 * k as f64).sin()).collect();
                let cases: [(CoupledLoad, Option<&[f64]>); 4] = [
                    (CoupledLoad::Nodal(&nodal_w), None),
                    (CoupledLoad::Gauss(&gauss_w), None),
                    (CoupledLoad::Nodal(&nodal_2), Some(&map)),
                    (CoupledLoad::Gauss(&gauss_2), Some(&map)),
                ];
                for (load, load_map) in cases {
                    let sys = CoupledSystem {
                        dof: d,
                        mass: &mass,
                        damping: &damping,
                        stiffness: &stiffness,
                        t1: 0.0,
                        t2,
                        n_elements: n,
                        nodes: None,
                        order,
                        load: Some(load),
                        load_map,
                    };
                    let minv = inverse_row_major(&sys, &mass, "mass").unwrap();
                    let el = sys.element_blocks(sys.h()).unwrap();
                    let taps = sys.end_load_taps(&el, &minv).unwrap();
                    let abs_minv: Vec<f64> = minv.iter().map(|v| v.abs()).collect();
                    let abs_taps = {
                        // |M^-1| |B_p| |W|, the same taps of absolute values.
                        let mut abs_el = el.clone();
                        for g in abs_el.g.iter_mut() {
                            g.iter_mut().for_each(|v| *v = v.abs());
                        }
                        let abs_map: Option<Vec<f64>> =
                            load_map.map(|m| m.iter().map(|v| v.abs()).collect());
                        let abs_sys = CoupledSystem {
                            load_map: abs_map.as_deref(),
                            ..sys
                        };
                        let mut t = abs_sys.end_load_taps(&abs_el, &abs_minv).unwrap();
                        t.u.iter_mut().for_each(|v| *v = v.abs());
                        t.u
                    };
                    let conds = [
                        CoupledConditions::Boundary {
                            start: &start,
                            end: &start,
                        },
                        CoupledConditions::Initial {
                            value: &start,
                            rate: &rate,
                        },
                    ];
                    for cond in conds {
                        let (mut fast, mut slow) = (vec![0.0; x.len()], vec![0.0; x.len()]);
                        flux_rates(&sys, cond, &x, &minv, 0, &mut fast).unwrap();
                        flux_rates_general(&sys, cond, &x, &minv, 0, &mut slow).unwrap();
                        let kind = matches!(load, CoupledLoad::Nodal(_));
                        let tag = format!(
                            "d={d} order={order} nodal={kind} map={}",
                            load_map.is_some()
                        );
                        assert_eq!(fast[..d], slow[..d], "{tag}: node 0");
                        let w = taps.width;
                        for e in 1..=n {
                            let at = (e - 1) * taps.stride;
                            for i in 0..d {
                                let mut bound = 0.0;
                                for (p, u) in abs_taps.chunks_exact(d * w).enumerate() {
                                    for k in 0..w {
                                        bound += u[i * w + k] * taps.values.get(at + p, k, w).abs();
                                    }
                                }
                                let (a, b) = (fast[e * d + i], slow[e * d + i]);
                                assert!(
                                    (a - b).abs() <= 32.0 * eps * bound + 2.0 * eps * b.abs(),
                                    "{tag}: node {e}, {i}: {a} vs {b}, bound {bound}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}
