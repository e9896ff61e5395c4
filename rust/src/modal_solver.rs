//! Solving the assembled modal system: the two-point boundary value problem by elimination
//! (Thomas, or with row interchanges as LAPACK's `gtsv`), the initial value problem by
//! marching, both in the difference form of [`crate::assembly`].
//!
//! Accuracy at 10^8 elements rests on four choices:
//! 1. the rows are combined in difference form, so `k` and `c` are never rounded away against
//!    `m / h` (see `assembly`);
//! 2. nodal values are accumulated from their increments with compensated (two-sum)
//!    arithmetic, so the rounding of `eta_{j+1} = eta_j + Delta_j` does not pile up over `n`
//!    steps;
//! 3. damped two-point problems are eliminated from the far end and substituted forward in
//!    time, the direction in which both homogeneous solutions decay: substitution then damps
//!    errors instead of amplifying them by `exp(zeta omega T)`, and values that sink towards
//!    underflow are never multiplied back up;
//! 4. the eliminated relations are kept normalised (largest coefficient one), so they cannot
//!    overflow or underflow on long horizons.

// `v - v` is 0 for a finite v and NaN for inf or NaN: the finiteness checks fused into the
// passes accumulate it on purpose.
#![allow(clippy::eq_op)]

use crate::assembly::{ModalSystem, NodalLoad, Row};
use crate::compensated::Compensated;
use crate::error::{try_zeroed, value_error, CoreError, CoreResult};
pub use crate::report::{SolveReport, SolverKind};
use crate::shooting::MarchDerivatives;

/// The conditions that close the modal problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Conditions {
    /// `eta(t1) = start`, `eta(t2) = end` (the paper's two-point problem).
    Boundary { start: f64, end: f64 },
    /// `eta(t1) = value`, `eta'(t1) = rate` (the initial value problem).
    Initial { value: f64, rate: f64 },
}

impl Conditions {
    fn validate(&self) -> CoreResult<()> {
        let (a, b, name) = match *self {
            Conditions::Boundary { start, end } => (start, end, "boundary"),
            Conditions::Initial { value, rate } => (value, rate, "initial"),
        };
        if !(a.is_finite() && b.is_finite()) {
            return Err(value_error(name, "values must be finite"));
        }
        Ok(())
    }
}

/// Row interchanges in the two-point elimination.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pivoting {
    /// Interchange rows wherever partial pivoting (gtsv's criterion) asks for it; the report
    /// says `Thomas` when no interchange was needed.
    Auto,
    /// Plain Thomas elimination, whatever the pivots.
    Never,
}

/// How velocity and acceleration are recovered from the nodal values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derivatives {
    /// Only `eta`.
    None,
    /// The paper's forward differences: first order in `h` for both.
    Forward,
    /// Second-order three-point differences for the velocity (one-sided at the ends, exact
    /// `eta'(t1)` for initial value problems); acceleration from the equation itself.
    Central,
    /// Velocity from the element equations (the boundary term of each element, solved for
    /// eta'), which converges at the order of the nodal values, O(h^(2p)) for degree p;
    /// acceleration from the equation.
    Flux,
}

/// Algorithm for two-point problems.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundaryMethod {
    /// Segmented marching for `k >= 0`, elimination for negative stiffness.
    Auto,
    /// Tridiagonal elimination (Thomas / pivoted), whatever the mode.
    Elimination,
    /// Segmented marching (multiple shooting) wherever it is stable (`k >= 0`).
    Shooting,
}

/// Segmented marching wherever every homogeneous solution decays (or oscillates) in one time
/// direction, i.e. `k >= 0`; a negative stiffness has a growing and a decaying solution in
/// both directions, and elimination handles that dichotomy.
fn use_shooting(sys: &ModalSystem, opts: &SolveOptions) -> bool {
    match opts.method {
        BoundaryMethod::Elimination => false,
        // Marching a growing mode is unstable: negative stiffness is always eliminated.
        BoundaryMethod::Shooting | BoundaryMethod::Auto => sys.coef.stiffness >= 0.0,
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    pub method: BoundaryMethod,
    pub pivoting: Pivoting,
    pub derivatives: Derivatives,
    /// Compute the scaled residual (one more O(n) pass).
    pub residual: bool,
    /// Let independent segments of one solve run on several threads (rayon's current pool).
    /// Results do not depend on it.
    pub parallel: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            method: BoundaryMethod::Auto,
            pivoting: Pivoting::Auto,
            derivatives: Derivatives::Central,
            residual: true,
            parallel: true,
        }
    }
}

/// Nodal values and, if asked for, their derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalOutput {
    pub eta: Vec<f64>,
    pub eta_dot: Option<Vec<f64>>,
    pub eta_ddot: Option<Vec<f64>>,
    pub report: SolveReport,
}

/// Solve one modal system and allocate the outputs.
pub fn solve_modal(
    sys: &ModalSystem,
    cond: Conditions,
    opts: &SolveOptions,
) -> CoreResult<ModalOutput> {
    let n = sys.n_elements() + 1;
    let mut eta = try_zeroed(n)?;
    let (mut v, mut a) = match opts.derivatives {
        Derivatives::None => (None, None),
        _ => (Some(try_zeroed(n)?), Some(try_zeroed(n)?)),
    };
    let report = solve_modal_into(
        sys,
        cond,
        opts,
        &mut eta,
        v.as_deref_mut(),
        a.as_deref_mut(),
    )?;
    Ok(ModalOutput {
        eta,
        eta_dot: v,
        eta_ddot: a,
        report,
    })
}

/// Solve one modal system into caller-provided buffers (each of length `n_elements + 1`).
pub fn solve_modal_into(
    sys: &ModalSystem,
    cond: Conditions,
    opts: &SolveOptions,
    eta: &mut [f64],
    eta_dot: Option<&mut [f64]>,
    eta_ddot: Option<&mut [f64]>,
) -> CoreResult<SolveReport> {
    // An initial value problem marches every row, so it reads every Gauss-point value (each
    // element's first-node moment weighs all of them, and 0 * NaN is NaN) or, without them,
    // every nodal value; central and flux derivatives, when their buffers are given, read every
    // nodal value into the accelerations (forward differences read none). A non-finite value
    // makes the node it enters and every later one non-finite, and the solve refuses a
    // non-finite solution: so a deferred scan runs only when the solve fails, to name the value
    // (before any other error, as the scan up front would). Anything else is scanned first.
    let deferred = sys.load_check_deferred();
    let reads_nodal = matches!(opts.derivatives, Derivatives::Central | Derivatives::Flux)
        && eta_dot.is_some()
        && eta_ddot.is_some();
    let reads_every_value = matches!(cond, Conditions::Initial { .. })
        && (!sys.has_gauss_load() || sys.nodal_load().is_none() || reads_nodal);
    if deferred && !reads_every_value {
        sys.check_load()?;
    }
    let result = solve_checked_into(sys, cond, opts, eta, eta_dot, eta_ddot);
    if deferred && reads_every_value && result.is_err() {
        sys.check_load()?;
    }
    result
}

/// [`solve_modal_into`] once the load's finiteness is settled (checked, or left to this solve
/// to show).
fn solve_checked_into(
    sys: &ModalSystem,
    cond: Conditions,
    opts: &SolveOptions,
    eta: &mut [f64],
    eta_dot: Option<&mut [f64]>,
    eta_ddot: Option<&mut [f64]>,
) -> CoreResult<SolveReport> {
    cond.validate()?;
    if sys.has_gauss_load() && sys.nodal_load().is_none() && opts.derivatives != Derivatives::None {
        return Err(value_error(
            "load",
            "the acceleration from the equation needs the load at the nodes: give the nodal values (or the inputs at the nodes) with the Gauss-point ones, or derivatives=\"none\"",
        ));
    }
    let n_nodes = sys.n_elements() + 1;
    check_len("eta", eta.len(), n_nodes)?;
    if let Some(v) = eta_dot.as_deref() {
        check_len("eta_dot", v.len(), n_nodes)?;
    }
    if let Some(a) = eta_ddot.as_deref() {
        check_len("eta_ddot", a.len(), n_nodes)?;
    }
    let fuse = opts.derivatives == Derivatives::Central;
    let mut der = match (eta_dot, eta_ddot) {
        (Some(v), Some(a)) => Some(MarchDerivatives { v, a }),
        _ => None,
    };
    let (mut report, stats, filled) = match cond {
        Conditions::Initial { value, rate } => crate::shooting::solve_initial_segmented(
            sys,
            value,
            rate,
            eta,
            der.as_mut().filter(|_| fuse),
            opts.parallel,
            opts.residual,
        )?,
        Conditions::Boundary { start, end } => {
            if use_shooting(sys, opts) {
                crate::shooting::solve_boundary_segmented(
                    sys,
                    start,
                    end,
                    eta,
                    der.as_mut().filter(|_| fuse),
                    opts.parallel,
                    opts.residual,
                )?
            } else {
                let report = eliminate_boundary(sys, start, end, opts, eta)?;
                (
                    report,
                    nodal_stats(sys, eta, opts.residual, opts.parallel),
                    None,
                )
            }
        }
    };
    if !stats.finite {
        let i = eta.iter().position(|x| !x.is_finite()).unwrap_or(0);
        return Err(CoreError::Overflow {
            message: format!(
                "the nodal solution is not representable in float64 (first at node {i}); the problem's solution exceeds 1.8e308"
            ),
        });
    }
    if opts.residual {
        report.scaled_residual = finish_residual(sys, cond, eta, stats.res_max, stats.x_max);
    }
    let rate = match cond {
        Conditions::Initial { rate, .. } => Some(rate),
        Conditions::Boundary { .. } => None,
    };
    if let Some(MarchDerivatives { v, a }) = der {
        let finite = match filled {
            Some(finite) => finite,
            None => {
                recover_derivatives_parallel(sys, opts.derivatives, rate, eta, v, a, opts.parallel)
            }
        };
        if !finite {
            for (what, d) in [("velocity", &*v), ("acceleration", &*a)] {
                if let Some(i) = d.iter().position(|x| !x.is_finite()) {
                    return Err(CoreError::Overflow {
                        message: format!(
                            "the {what} is not representable in float64 (first at node {i}); the nodal values are, but their derivatives exceed 1.8e308"
                        ),
                    });
                }
            }
        }
    }
    Ok(report)
}

/// Nodes per parallel task of the passes over the solution.
const CHUNK: usize = 1 << 16;

/// Residual of interior row `i` (1 <= i <= n - 1) at the values `eta`, in the difference form
/// of the assembly: `|f_i - (S (eta_{i+1} - eta_i) - A (eta_i - eta_{i-1}) + r eta_i)|`.
#[inline]
pub(crate) fn interior_residual(sys: &ModalSystem, i: usize, eta: &[f64]) -> f64 {
    let row = sys.interior_row(i);
    (row.load
        - (row.upper * (eta[i + 1] - eta[i]) - row.lower * (eta[i] - eta[i - 1])
            + row.sum * eta[i]))
        .abs()
}

/// Largest interior residual and magnitude of `eta` and its finiteness, by chunks in parallel
/// (the elimination path's counterpart of what the march gathers as it writes).
fn nodal_stats(
    sys: &ModalSystem,
    eta: &[f64],
    residual: bool,
    parallel: bool,
) -> crate::shooting::MarchStats {
    let n = sys.n_elements();
    let chunk = |lo: usize, hi: usize| -> (f64, f64, bool) {
        let mut r = 0.0f64;
        let mut x = 0.0f64;
        let mut nf = 0.0f64;
        for (i, v) in eta[lo..hi].iter().enumerate() {
            x = x.max(v.abs());
            nf += v - v;
            let i = lo + i;
            if residual && i >= 1 && i < n {
                r = r.max(interior_residual(sys, i, eta));
            }
        }
        (r, x, nf == 0.0)
    };
    let merge = |a: (f64, f64, bool), b: (f64, f64, bool)| (a.0.max(b.0), a.1.max(b.1), a.2 && b.2);
    let len = eta.len();
    let (r, x, finite) = if parallel && len > CHUNK {
        use rayon::prelude::*;
        (0..len.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| chunk(c * CHUNK, ((c + 1) * CHUNK).min(len)))
            .reduce(|| (0.0, 0.0, true), merge)
    } else {
        chunk(0, len)
    };
    crate::shooting::MarchStats {
        res_max: if residual { r } else { f64::NAN },
        x_max: x,
        finite,
    }
}

/// The scaled residual from the largest interior residual and `||x||_inf`: adds the first row
/// of an initial value problem and divides by `||A||_inf ||x||_inf eps` as
/// [`scaled_residual`] does.
fn finish_residual(
    sys: &ModalSystem,
    cond: Conditions,
    eta: &[f64],
    interior_max: f64,
    x_norm: f64,
) -> f64 {
    let mut res_max = interior_max;
    let a_norm = residual_head(sys, cond, eta, &mut res_max);
    if res_max == 0.0 {
        return 0.0;
    }
    res_max / (a_norm * x_norm * f64::EPSILON)
}

/// `||A||_inf` of the system, and the initial value problem's first row folded into
/// `res_max`.
fn residual_head(sys: &ModalSystem, cond: Conditions, eta: &[f64], res_max: &mut f64) -> f64 {
    let n = sys.n_elements();
    let mut a_norm = 1.0f64; // the Dirichlet row
    if let Conditions::Initial { rate, .. } = cond {
        let (s0, r0, f0) = sys.first_row();
        let d0 = r0 - s0; // the diagonal m/h + c/2 - kh/3
        let res = f0 - sys.coef.mass * rate - (s0 * (eta[1] - eta[0]) + r0 * eta[0]);
        *res_max = res_max.max(res.abs());
        a_norm = a_norm.max(s0.abs() + d0.abs());
    }
    let rows = match sys.mesh {
        crate::assembly::Mesh::Nodes(_) => n.saturating_sub(1),
        crate::assembly::Mesh::Uniform { .. } => n.saturating_sub(1).min(1),
    };
    let row_norm = |i: usize| {
        let row = sys.interior_row(i);
        let diag = row.sum - row.lower - row.upper;
        row.lower.abs() + diag.abs() + row.upper.abs()
    };
    let rows_max = if rows > CHUNK {
        use rayon::prelude::*;
        (1..rows + 1)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(row_norm)
            .reduce(|| 0.0, f64::max)
    } else {
        (1..=rows).map(row_norm).fold(0.0, f64::max)
    };
    a_norm.max(rows_max)
}

fn check_len(argument: &'static str, got: usize, expected: usize) -> CoreResult<()> {
    if got != expected {
        Err(CoreError::Shape {
            argument,
            expected,
            got,
        })
    } else {
        Ok(())
    }
}

/// Interchange rows only when the pivot is below this fraction of the sub-diagonal
/// (threshold partial pivoting: growth stays below 1 + 1/threshold per row).
pub const PIVOT_THRESHOLD: f64 = 0.1;

/// Bit set over relation indices.
struct Bits(Vec<u64>);

impl Bits {
    fn new(n: usize) -> CoreResult<Self> {
        let words = n.div_ceil(64);
        let mut v: Vec<u64> = Vec::new();
        v.try_reserve_exact(words)
            .map_err(|_| CoreError::Memory { bytes: words * 8 })?;
        v.resize(words, 0);
        Ok(Bits(v))
    }
    #[inline(always)]
    fn set(&mut self, i: usize) {
        self.0[i >> 6] |= 1u64 << (i & 63);
    }
    #[inline(always)]
    fn get(&self, i: usize) -> bool {
        (self.0[i >> 6] >> (i & 63)) & 1 == 1
    }
}

/// The two-point problem. Relations `R_j: p Delta_j + q eta_{j+1} = gamma` are built from the
/// near end, one row at a time, normalised so that `max(|p|, |q|) = 1`, and substituted back
/// from the far end. All indices here are in the elimination's own orientation.
fn eliminate_boundary(
    sys: &ModalSystem,
    start: f64,
    end: f64,
    opts: &SolveOptions,
    eta: &mut [f64],
) -> CoreResult<SolveReport> {
    let n = sys.n_elements();
    // Damped problems: both homogeneous solutions decay forward in time; eliminate from t2 so
    // that the substitution runs forward, where errors decay.
    let from_end = sys.coef.damping > 0.0;
    let (near, far) = if from_end { (end, start) } else { (start, end) };
    let row_at = |j: usize| -> Row {
        if from_end {
            sys.interior_row(n - j).reversed()
        } else {
            sys.interior_row(j)
        }
    };
    let out = |j: usize| if from_end { n - j } else { j };

    if n == 1 {
        eta[out(0)] = near;
        eta[out(1)] = far;
        return Ok(SolveReport {
            solver: SolverKind::Thomas,
            from_end,
            interchanges: 0,
            min_pivot_ratio: f64::INFINITY,
            scaled_residual: f64::NAN,
            condition_estimate: 1.0,
        });
    }

    // coef[j]: the non-unit coefficient of R_j; unit_q: whether q (else p) is the unit one.
    let mut coef = try_zeroed(n)?;
    let mut gamma = try_zeroed(n)?;
    let mut unit_q = Bits::new(n)?;
    let mut swapped = Bits::new(n)?;
    let pivot = opts.pivoting == Pivoting::Auto;

    // R_0 from the Dirichlet row: Delta_0 - eta_1 = -eta_0.
    let (mut p, mut q, mut gam) = (1.0f64, Compensated::new(-1.0), Compensated::new(-near));
    coef[0] = q.hi;
    gamma[0] = gam.hi;
    // LU scale of the current relation: the reduced row of Gaussian elimination equals
    // `scale * R_j`, so its coefficient of the eliminated unknown is `-scale * p`.
    let mut scale = f64::NAN;
    let mut interchanges = 0usize;
    let mut min_ratio = f64::INFINITY;
    for j in 1..n {
        let row = row_at(j);
        let (qv, gv) = (q.value(), gam.value());
        let gr = row.gap + row.sum;
        // p row_j + A R_{j-1}, then eta_j = eta_{j+1} - Delta_j:
        let big_p = row.lower * (p - qv) - p * gr;
        let big_q = p * row.sum + row.lower * qv;
        // Partial pivoting between R_{j-1} (coefficient -scale p of eta_{j-1}) and row j (A),
        // with a threshold: interchange only when the pivot is small against the sub-diagonal.
        let interchange = if j == 1 {
            false // eta_0 is known: row 1 has no competitor.
        } else {
            let ratio = (scale * p).abs() / row.lower.abs();
            min_ratio = min_ratio.min(ratio);
            ratio < PIVOT_THRESHOLD
        };
        let mu = big_p.abs().max(big_q.abs());
        if !(mu > 0.0) || !mu.is_finite() {
            return Err(CoreError::Singular {
                row: out(j),
                message: "the eliminated relation vanished (the two-point problem is singular)"
                    .into(),
            });
        }
        scale = if interchange && pivot {
            swapped.set(j - 1);
            interchanges += 1;
            scale / row.lower * mu
        } else {
            mu / p
        };
        if big_p.abs() >= big_q.abs() {
            if p == 1.0 {
                // Increment form: q and gamma change by O(h^2) and O(h) per row; computing the
                // increments directly (the A q terms cancel algebraically) and accumulating them
                // with compensation keeps the recurrence exact to rounding over 10^8 rows.
                let aq = row.lower * qv;
                let dq = (row.sum * (1.0 + qv) + qv * (aq + row.gap)) / big_p;
                let dg = (row.load + gv * (aq + gr)) / big_p;
                q.add(dq);
                gam.add(dg);
            } else {
                let big_g = p * row.load + row.lower * gv;
                q = Compensated::new(big_q / big_p);
                gam = Compensated::new(big_g / big_p);
            }
            p = 1.0;
            coef[j] = q.hi;
        } else {
            let big_g = p * row.load + row.lower * gv;
            p = big_p / big_q;
            q = Compensated::new(1.0);
            gam = Compensated::new(big_g / big_q);
            coef[j] = p;
            unit_q.set(j);
        }
        if !gam.hi.is_finite() {
            return Err(CoreError::Overflow {
                message: "the eliminated right-hand side overflows float64: the two-point problem's solution is too large to represent".into(),
            });
        }
        gamma[j] = gam.hi;
    }

    // Singularity indicator from the final relation p Delta + q eta_N = gamma: for the
    // near-pinned homogeneous solution u, p / q = -u_N / Delta(u), so h omega |p / q| is the
    // relative size of u at the far end (|tan(omega_d T)| for light damping).
    let h_last = sys.mesh.element_length(if from_end { 1 } else { n });
    let m = sys.coef.mass;
    let omega_ref = (sys.coef.stiffness.abs() / m).sqrt()
        + sys.coef.damping.abs() / m
        + 1.0 / sys.mesh.horizon();
    let ratio_pq = if unit_q.get(n - 1) {
        coef[n - 1].abs()
    } else {
        1.0 / coef[n - 1].abs()
    };
    let nu = ratio_pq * h_last * omega_ref;
    let condition_estimate = if nu >= 1.0 { 1.0 } else { 1.0 / nu };
    if coef[n - 1] == 0.0 && unit_q.get(n - 1) || !condition_estimate.is_finite() {
        return Err(CoreError::Singular {
            row: out(n - 1),
            message: "zero final pivot: the horizon makes the two-point problem singular (omega_d (t2 - t1) a multiple of pi)".into(),
        });
    }

    // Back substitution from the far end.
    let delta_from_relation = |j: usize, eta_next: f64| -> f64 {
        if unit_q.get(j) {
            (gamma[j] - eta_next) / coef[j]
        } else {
            gamma[j] - coef[j] * eta_next
        }
    };
    eta[out(n)] = far;
    let mut x = Compensated::new(far);
    let mut delta = Compensated::new(delta_from_relation(n - 1, far));
    x.add(-delta.hi);
    x.lo -= delta.lo;
    eta[out(n - 1)] = x.hi;
    for j in (1..n).rev() {
        // Known: eta_j (x), Delta_j (delta). Wanted: Delta_{j-1}.
        if pivot && swapped.get(j - 1) {
            let row = row_at(j);
            // -A Delta_{j-1} + S Delta_j + r eta_j = f, with S = A - g.
            delta.add((-row.gap * delta.value() + row.sum * x.value() - row.load) / row.lower);
        } else {
            delta = Compensated::new(delta_from_relation(j - 1, x.value()));
        }
        x.add(-delta.hi);
        x.lo -= delta.lo;
        eta[out(j - 1)] = x.hi;
    }
    eta[out(0)] = near;

    Ok(SolveReport {
        solver: if interchanges > 0 && pivot {
            SolverKind::Pivoted
        } else {
            SolverKind::Thomas
        },
        from_end,
        interchanges: if pivot { interchanges } else { 0 },
        min_pivot_ratio: min_ratio,
        scaled_residual: f64::NAN,
        condition_estimate,
    })
}

/// `||b - A x||_inf / (||A||_inf ||x||_inf eps)` of the assembled system (difference form).
pub fn scaled_residual(sys: &ModalSystem, cond: Conditions, eta: &[f64]) -> f64 {
    let n = sys.n_elements();
    let mut res_max = 0.0f64;
    let mut a_norm = 1.0f64; // the Dirichlet row
    if let Conditions::Initial { rate, .. } = cond {
        let (s0, r0, f0) = sys.first_row();
        let d0 = r0 - s0; // the diagonal m/h + c/2 - kh/3
        let res = f0 - sys.coef.mass * rate - (s0 * (eta[1] - eta[0]) + r0 * eta[0]);
        res_max = res_max.max(res.abs());
        a_norm = a_norm.max(s0.abs() + d0.abs());
    }
    for i in 1..n {
        let row = sys.interior_row(i);
        let res = row.load
            - (row.upper * (eta[i + 1] - eta[i]) - row.lower * (eta[i] - eta[i - 1])
                + row.sum * eta[i]);
        res_max = res_max.max(res.abs());
        if i == 1 || matches!(sys.mesh, crate::assembly::Mesh::Nodes(_)) {
            let diag = row.sum - row.lower - row.upper;
            a_norm = a_norm.max(row.lower.abs() + diag.abs() + row.upper.abs());
        }
    }
    let x_norm = eta.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    if res_max == 0.0 {
        return 0.0;
    }
    res_max / (a_norm * x_norm * f64::EPSILON)
}

/// Velocity and acceleration from the nodal values.
pub fn recover_derivatives(
    sys: &ModalSystem,
    kind: Derivatives,
    initial_rate: Option<f64>,
    eta: &[f64],
    v: &mut [f64],
    a: &mut [f64],
) {
    let n = sys.n_elements();
    let h = |e: usize| sys.mesh.element_length(e);
    match kind {
        Derivatives::None => {}
        Derivatives::Forward => {
            for i in 0..n {
                v[i] = (eta[i + 1] - eta[i]) / h(i + 1);
            }
            v[n] = v[n - 1];
            for i in 0..n {
                a[i] = (v[i + 1] - v[i]) / h(i + 1);
            }
            // The last two velocities coincide; repeat the last acceleration that has data.
            a[n] = if n >= 2 { a[n - 2] } else { a[0] };
            if n >= 2 {
                a[n - 1] = a[n - 2];
            }
        }
        Derivatives::Central => {
            let slope = |e: usize| (eta[e] - eta[e - 1]) / h(e);
            if n == 1 {
                v[0] = slope(1);
                v[1] = slope(1);
            } else {
                match UniformCentral::of(sys) {
                    Some(uc) => {
                        for i in 1..n {
                            v[i] = uc.velocity(eta[i - 1], eta[i + 1]);
                        }
                    }
                    None => {
                        for i in 1..n {
                            let (hl, hr) = (h(i), h(i + 1));
                            v[i] = (hr * slope(i) + hl * slope(i + 1)) / (hl + hr);
                        }
                    }
                }
                let (h1, h2) = (h(1), h(2));
                v[0] = slope(1) - h1 * (slope(2) - slope(1)) / (h1 + h2);
                let (hm, hn) = (h(n - 1), h(n));
                v[n] = slope(n) + hn * (slope(n) - slope(n - 1)) / (hm + hn);
            }
            if let Some(rate) = initial_rate {
                v[0] = rate;
            }
            acceleration_from_equation(sys, eta, v, a);
        }
        Derivatives::Flux => {
            let m = sys.coef.mass;
            let (s0, r0, f0) = sys.first_row();
            v[0] = match initial_rate {
                Some(rate) => rate,
                None => -(s0 * (eta[1] - eta[0]) + r0 * eta[0] - f0) / m,
            };
            for i in 1..=n {
                let (lower, sum, load) = sys.element_end_row(i);
                v[i] = (-lower * (eta[i] - eta[i - 1]) + sum * eta[i] - load) / m;
            }
            acceleration_from_equation(sys, eta, v, a);
        }
    }
}

/// Three-point velocity on a uniform mesh, `(eta_{i+1} - eta_{i-1}) / 2h`, and the
/// acceleration from the unloaded equation: one formula for the recovery pass and for the
/// march that recovers them as it writes (so both give the same values).
#[derive(Clone, Copy, Default)]
pub(crate) struct UniformCentral {
    inv2h: f64,
    m: f64,
    c: f64,
    k: f64,
}

impl UniformCentral {
    /// On a uniform mesh ([`Self::at`] serves systems without load, [`Self::at_loaded`]
    /// those with one).
    pub(crate) fn of(sys: &ModalSystem) -> Option<Self> {
        matches!(sys.mesh, crate::assembly::Mesh::Uniform { .. }).then(|| UniformCentral {
            inv2h: 0.5 / sys.mesh.element_length(1),
            m: sys.coef.mass,
            c: sys.coef.damping,
            k: sys.coef.stiffness,
        })
    }
    #[inline(always)]
    pub(crate) fn velocity(&self, prev: f64, next: f64) -> f64 {
        (next - prev) * self.inv2h
    }
    /// Acceleration of the unloaded equation at value `x` and velocity `v` (`x / 1` is `x`,
    /// so a unit mass gives what the division-free form gives).
    #[inline(always)]
    pub(crate) fn acceleration(&self, x: f64, v: f64) -> f64 {
        (0.0 - self.c * v - self.k * x) / self.m
    }
    /// [`Self::at`] for a system with the nodal load `f` at the node: the acceleration
    /// `(f - c v - k x) / m`, as the loaded recovery forms it.
    #[inline(always)]
    pub(crate) fn at_loaded(&self, prev: f64, x: f64, next: f64, f: f64) -> (f64, f64) {
        let v = self.velocity(prev, next);
        (v, (f - self.c * v - self.k * x) / self.m)
    }
    /// `(velocity, acceleration)` at a node from its value and its neighbours' (in physical
    /// order), for a system without load.
    #[inline(always)]
    pub(crate) fn at(&self, prev: f64, x: f64, next: f64) -> (f64, f64) {
        let v = self.velocity(prev, next);
        (v, self.acceleration(x, v))
    }
}

/// The derivative recovery of one system at any node range: the end velocities (found once)
/// and the per-node formulas of [`recover_derivatives`] (the same values). For `n >= 2` and
/// central or flux derivatives.
pub(crate) struct Recovery<'s> {
    sys: &'s ModalSystem<'s>,
    kind: Derivatives,
    v0: f64,
    vn: f64,
    central: Option<UniformCentral>,
    /// Flux rows are the same for every element on a uniform mesh without load.
    flux_row: Option<(f64, f64, f64)>,
}

impl<'s> Recovery<'s> {
    pub(crate) fn new(
        sys: &'s ModalSystem<'s>,
        kind: Derivatives,
        initial_rate: Option<f64>,
        eta: &[f64],
    ) -> Self {
        let n = sys.n_elements();
        let h = |e: usize| sys.mesh.element_length(e);
        let (v0, vn) = match kind {
            Derivatives::Central => {
                let slope = |e: usize| (eta[e] - eta[e - 1]) / h(e);
                let (h1, h2) = (h(1), h(2));
                let (hm, hn) = (h(n - 1), h(n));
                (
                    slope(1) - h1 * (slope(2) - slope(1)) / (h1 + h2),
                    slope(n) + hn * (slope(n) - slope(n - 1)) / (hm + hn),
                )
            }
            _ => {
                let m = sys.coef.mass;
                let (s0, r0, f0) = sys.first_row();
                let (lower, sum, load) = sys.element_end_row(n);
                (
                    -(s0 * (eta[1] - eta[0]) + r0 * eta[0] - f0) / m,
                    (-lower * (eta[n] - eta[n - 1]) + sum * eta[n] - load) / m,
                )
            }
        };
        let uniform = matches!(sys.mesh, crate::assembly::Mesh::Uniform { .. });
        Recovery {
            sys,
            kind,
            v0: initial_rate.unwrap_or(v0),
            vn,
            central: UniformCentral::of(sys),
            flux_row: (uniform && !sys.has_load()).then(|| sys.element_end_row(1)),
        }
    }

    /// Velocity and acceleration of nodes `lo .. lo + v.len()` into `v`, `a`; whether all are
    /// finite.
    pub(crate) fn chunk(&self, lo: usize, eta: &[f64], v: &mut [f64], a: &mut [f64]) -> bool {
        let sys = self.sys;
        let n = sys.n_elements();
        let (m, c, k) = (sys.coef.mass, sys.coef.damping, sys.coef.stiffness);
        let hi = lo + v.len();
        let (ilo, ihi) = (lo.max(1), hi.min(n));
        match (self.kind, self.central) {
            (Derivatives::Central, Some(uc)) => {
                for i in ilo..ihi {
                    v[i - lo] = uc.velocity(eta[i - 1], eta[i + 1]);
                }
            }
            (Derivatives::Central, None) => {
                let h = |e: usize| sys.mesh.element_length(e);
                for i in ilo..ihi {
                    let (hl, hr) = (h(i), h(i + 1));
                    let sl = (eta[i] - eta[i - 1]) / hl;
                    let sr = (eta[i + 1] - eta[i]) / hr;
                    v[i - lo] = (hr * sl + hl * sr) / (hl + hr);
                }
            }
            _ => match self.flux_row {
                Some((lower, sum, load)) => {
                    for i in ilo..ihi {
                        v[i - lo] = (-lower * (eta[i] - eta[i - 1]) + sum * eta[i] - load) / m;
                    }
                }
                None => {
                    for i in ilo..ihi {
                        let (lower, sum, load) = sys.element_end_row(i);
                        v[i - lo] = (-lower * (eta[i] - eta[i - 1]) + sum * eta[i] - load) / m;
                    }
                }
            },
        }
        if lo == 0 {
            v[0] = self.v0;
        }
        if hi == n + 1 {
            v[n - lo] = self.vn;
        }
        let e = &eta[lo..hi];
        let mut nf = 0.0f64;
        match sys.nodal_load() {
            None => {
                for ((ai, vi), ei) in a.iter_mut().zip(v.iter()).zip(e) {
                    *ai = (0.0 - c * vi - k * ei) / m;
                    nf += (*ai - *ai) + (vi - vi);
                }
            }
            Some(NodalLoad::Values(f)) => {
                for (((ai, vi), ei), fi) in a.iter_mut().zip(v.iter()).zip(e).zip(&f[lo..hi]) {
                    *ai = (fi - c * vi - k * ei) / m;
                    nf += (*ai - *ai) + (vi - vi);
                }
            }
            Some(f) => {
                for (j, ((ai, vi), ei)) in a.iter_mut().zip(v.iter()).zip(e).enumerate() {
                    *ai = (f.at(lo + j) - c * vi - k * ei) / m;
                    nf += (*ai - *ai) + (vi - vi);
                }
            }
        }
        nf == 0.0
    }
}

/// [`recover_derivatives`] by chunks of nodes in parallel (the same formulas, so the same
/// values), with the finiteness of every value gathered in the same pass. Returns whether all
/// are finite.
pub fn recover_derivatives_parallel(
    sys: &ModalSystem,
    kind: Derivatives,
    initial_rate: Option<f64>,
    eta: &[f64],
    v: &mut [f64],
    a: &mut [f64],
    parallel: bool,
) -> bool {
    let n = sys.n_elements();
    if n < 2 || matches!(kind, Derivatives::None | Derivatives::Forward) {
        recover_derivatives(sys, kind, initial_rate, eta, v, a);
        return v.iter().chain(a.iter()).all(|x| x.is_finite());
    }
    let rec = Recovery::new(sys, kind, initial_rate, eta);
    if parallel && n + 1 > CHUNK {
        use rayon::prelude::*;
        v.par_chunks_mut(CHUNK)
            .zip(a.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(ci, (vc, ac))| rec.chunk(ci * CHUNK, eta, vc, ac))
            .reduce(|| true, |x, y| x && y)
    } else {
        rec.chunk(0, eta, v, a)
    }
}

fn acceleration_from_equation(sys: &ModalSystem, eta: &[f64], v: &[f64], a: &mut [f64]) {
    let (m, c, k) = (sys.coef.mass, sys.coef.damping, sys.coef.stiffness);
    let load = sys.nodal_load();
    for i in 0..eta.len() {
        let f = load.map_or(0.0, |f| f.at(i));
        a[i] = (f - c * v[i] - k * eta[i]) / m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::{Mesh, ModalCoefficients};

    fn system(m: f64, c: f64, k: f64, t2: f64, n: usize) -> ModalSystem<'static> {
        ModalSystem::new(
            ModalCoefficients {
                mass: m,
                damping: c,
                stiffness: k,
            },
            Mesh::Uniform {
                t1: 0.0,
                t2,
                n_elements: n,
            },
            None,
        )
        .unwrap()
    }

    /// Exact nodal values of the discrete homogeneous recurrence (uniform mesh), the oracle
    /// that separates solver error from discretisation error. Real distinct roots only.
    /// With `lambda = 1 + mu` the characteristic equation `S l^2 + D l + A = 0` becomes
    /// `S mu^2 + (r - g) mu + r = 0`, whose coefficients carry no cancellation.
    fn recurrence_oracle(sys: &ModalSystem, start: f64, end: f64) -> Vec<f64> {
        let row = sys.interior_row(1);
        let (s, b, c) = (row.upper, row.sum - row.gap, row.sum);
        let disc = (b * b - 4.0 * s * c).sqrt();
        // Stable quadratic roots.
        let qq = -0.5 * (b + b.signum() * disc);
        let (mu1, mu2) = (qq / s, c / qq);
        let n = sys.n_elements() as f64;
        let pow = |mu: f64, i: f64| (i * mu.ln_1p()).exp();
        let (l1n, l2n) = (pow(mu1, n), pow(mu2, n));
        let det = l2n - l1n;
        let a = (start * l2n - end) / det;
        let bb = (end - start * l1n) / det;
        (0..=sys.n_elements())
            .map(|i| a * pow(mu1, i as f64) + bb * pow(mu2, i as f64))
            .collect()
    }

    #[test]
    fn boundary_solve_matches_recurrence_oracle() {
        let sys = system(1.0, 38.946, 56.0126, 1.0, 200);
        let oracle = recurrence_oracle(&sys, 1.0, 0.3);
        for method in [BoundaryMethod::Elimination, BoundaryMethod::Shooting] {
            let out = solve_modal(
                &sys,
                Conditions::Boundary {
                    start: 1.0,
                    end: 0.3,
                },
                &SolveOptions {
                    method,
                    ..SolveOptions::default()
                },
            )
            .unwrap();
            for (x, y) in out.eta.iter().zip(&oracle) {
                assert!((x - y).abs() < 1e-13, "{method:?}: {x} vs {y}");
            }
            assert_eq!(out.report.from_end, method == BoundaryMethod::Elimination);
            assert!(out.report.scaled_residual < 30.0);
        }
    }

    #[test]
    fn initial_value_march_matches_closed_form_to_second_order() {
        // eta'' + eta = 0, eta(0) = 1, eta'(0) = 0 -> cos t.
        let mut errs = vec![];
        for n in [100usize, 200, 400] {
            let sys = system(1.0, 0.0, 1.0, 3.0, n);
            let out = solve_modal(
                &sys,
                Conditions::Initial {
                    value: 1.0,
                    rate: 0.0,
                },
                &SolveOptions::default(),
            )
            .unwrap();
            let h = 3.0 / n as f64;
            let e = out
                .eta
                .iter()
                .enumerate()
                .map(|(i, x)| (x - (i as f64 * h).cos()).abs())
                .fold(0.0, f64::max);
            errs.push(e);
        }
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((order - 2.0).abs() < 0.1, "order {order}");
        }
    }

    #[test]
    fn undamped_zero_pivot_forces_interchanges() {
        // Choose k so that the discrete near-pinned solution sin(theta i) vanishes at node 10.
        let n = 25usize;
        let h = 1.0 / n as f64;
        let theta = std::f64::consts::PI / 10.0;
        let x = (1.0 - theta.cos()) / (theta.cos() / 6.0 + 1.0 / 3.0);
        let k = x / (h * h);
        let sys = system(1.0, 0.0, k, 1.0, n);
        let cond = Conditions::Boundary {
            start: 1.0,
            end: 0.5,
        };
        let elim = SolveOptions {
            method: BoundaryMethod::Elimination,
            ..SolveOptions::default()
        };
        let auto = solve_modal(&sys, cond, &elim).unwrap();
        assert_eq!(auto.report.solver, SolverKind::Pivoted);
        assert!(auto.report.interchanges > 0);
        assert!(
            auto.report.scaled_residual < 30.0,
            "{}",
            auto.report.scaled_residual
        );
        // Thomas through the (numerically) zero pivot.
        let plain = solve_modal(
            &sys,
            cond,
            &SolveOptions {
                pivoting: Pivoting::Never,
                ..elim
            },
        );
        let shot = solve_modal(&sys, cond, &SolveOptions::default()).unwrap();
        assert_eq!(shot.report.solver, SolverKind::Shooting);
        for (x, y) in shot.eta.iter().zip(&auto.eta) {
            assert!((x - y).abs() < 1e-12, "{x} vs {y}");
        }
        if let Ok(plain) = plain {
            assert_eq!(plain.report.solver, SolverKind::Thomas);
            assert!(plain.report.min_pivot_ratio < 1e-6);
        }
    }

    #[test]
    fn singular_horizon_is_an_error_or_flagged() {
        // Undamped, discrete theta * n = pi exactly up to rounding.
        let n = 50usize;
        let h = 1.0 / n as f64;
        let theta = std::f64::consts::PI / n as f64;
        let x = (1.0 - theta.cos()) / (theta.cos() / 6.0 + 1.0 / 3.0);
        let sys = system(1.0, 0.0, x / (h * h), 1.0, n);
        let res = solve_modal(
            &sys,
            Conditions::Boundary {
                start: 1.0,
                end: 0.0,
            },
            &SolveOptions::default(),
        );
        match res {
            Err(CoreError::Singular { .. }) => {}
            Ok(out) => assert!(out.report.condition_estimate > 1e12),
            Err(e) => panic!("unexpected {e}"),
        }
    }

    #[test]
    fn derivatives_that_overflow_are_errors_not_infinities() {
        // eta(0) = 1e308 is representable, eta'' = -4 eta is not.
        let sys = system(1.0, 0.1, 4.0, 5.0, 1000);
        let r = solve_modal(
            &sys,
            Conditions::Initial {
                value: 1e308,
                rate: 0.0,
            },
            &SolveOptions::default(),
        );
        assert!(matches!(r, Err(CoreError::Overflow { .. })), "{r:?}");
        let ok = solve_modal(
            &sys,
            Conditions::Initial {
                value: 1e300,
                rate: 0.0,
            },
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(ok.eta_ddot.unwrap().iter().all(|v| v.is_finite()));
    }

    /// `nodes` (300 elements on (0, 2)) when `explicit`, else `n` equal elements on (0, 2).
    fn test_mesh(nodes: &[f64], n: usize, explicit: bool) -> Mesh<'_> {
        if explicit {
            Mesh::Nodes(nodes)
        } else {
            Mesh::Uniform {
                t1: 0.0,
                t2: 2.0,
                n_elements: n,
            }
        }
    }

    fn build_loaded<'a>(
        coef: ModalCoefficients,
        mesh: Mesh<'a>,
        order: usize,
        nodal: &'a [f64],
        gauss: Option<&'a [f64]>,
        deferred: bool,
    ) -> CoreResult<ModalSystem<'a>> {
        let make = if deferred {
            ModalSystem::deferring_load_check
        } else {
            ModalSystem::new
        };
        make(coef, mesh, Some(nodal))
            .and_then(|s| s.with_order(order))
            .and_then(|s| s.with_gauss_load(gauss))
    }

    /// A load formed from shared inputs ([`crate::assembly::LoadInputs`]) marches bit for bit
    /// as the same load formed first (each value `0 + w_0 u_0 + w_1 u_1`, as
    /// `superpose_planes` forms it): row by row (300 elements) and in lockstep lanes (200,000),
    /// uniform and explicit nodes, orders 1-3, three derivative settings, initial and boundary
    /// conditions.
    #[test]
    fn load_inputs_march_as_the_formed_load() {
        let nodes: Vec<f64> = (0..=300)
            .map(|i| 2.0 * (i as f64 / 300.0).powf(1.1))
            .collect();
        let coef = ModalCoefficients {
            mass: 1.0,
            damping: 0.3,
            stiffness: 9.0,
        };
        let weights = [3.1e3, -40.0];
        let form = |u: &[Vec<f64>]| -> Vec<f64> {
            (0..u[0].len())
                .map(|i| {
                    let mut v = 0.0;
                    for (x, w) in u.iter().zip(weights) {
                        v += w * x[i];
                    }
                    v
                })
                .collect()
        };
        // 5,000 and 10,000: segments of unequal length, whose derivatives are recovered over
        // runs of more than one block of nodal loads
        let sizes = [
            (300usize, false),
            (300, true),
            (5_000, false),
            (10_000, false),
            (200_000, false),
        ];
        for (n, explicit) in sizes {
            let mesh = test_mesh(&nodes, n, explicit);
            for order in 1..=3 {
                let q = crate::assembly::gauss_points_per_element(order);
                let wave = |len: usize, a: f64| -> Vec<f64> {
                    (0..len).map(|i| (i as f64 * a).sin() * 0.02).collect()
                };
                let gauss = [wave(n * q, 3e-4), wave(n * q, 7e-4)];
                let nodal = [wave(n + 1, 9e-4), wave(n + 1, 2e-3)];
                let (formed_gauss, formed_nodal) = (form(&gauss), form(&nodal));
                let (gauss_planes, nodal_planes): (Vec<&[f64]>, Vec<&[f64]>) = (
                    gauss.iter().map(|v| &v[..]).collect(),
                    nodal.iter().map(|v| &v[..]).collect(),
                );
                for derivs in [Derivatives::Central, Derivatives::Flux, Derivatives::None] {
                    let opts = SolveOptions {
                        derivatives: derivs,
                        ..SolveOptions::default()
                    };
                    let formed = ModalSystem::new(coef, mesh, Some(&formed_nodal))
                        .and_then(|s| s.with_order(order))
                        .and_then(|s| s.with_gauss_load(Some(&formed_gauss)))
                        .unwrap();
                    let inputs = ModalSystem::deferring_load_check(coef, mesh, None)
                        .and_then(|s| s.with_order(order))
                        .and_then(|s| {
                            s.with_load_inputs(Some(crate::assembly::LoadInputs {
                                gauss: &gauss_planes,
                                nodal: Some(&nodal_planes),
                                weights: &weights,
                            }))
                        })
                        .unwrap();
                    for cond in [
                        Conditions::Initial {
                            value: 0.01,
                            rate: -0.02,
                        },
                        Conditions::Boundary {
                            start: 0.01,
                            end: 0.0,
                        },
                    ] {
                        let a = solve_modal(&formed, cond, &opts).unwrap();
                        let b = solve_modal(&inputs, cond, &opts).unwrap();
                        let same = |x: &[f64], y: &[f64]| {
                            x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())
                        };
                        let case =
                            format!("n {n} explicit {explicit} order {order} {derivs:?} {cond:?}");
                        assert!(same(&a.eta, &b.eta), "{case}");
                        for (x, y) in [(&a.eta_dot, &b.eta_dot), (&a.eta_ddot, &b.eta_ddot)] {
                            assert_eq!(x.is_some(), y.is_some(), "{case}");
                            if let (Some(x), Some(y)) = (x, y) {
                                assert!(same(x, y), "{case}");
                            }
                        }
                        assert_eq!(
                            a.report.scaled_residual.to_bits(),
                            b.report.scaled_residual.to_bits(),
                            "{case}"
                        );
                    }
                }
            }
        }
    }

    /// A system that leaves its load's finiteness to the solve gives, for every non-finite
    /// load value, exactly the error of the scan up front: NaN and infinity at the first, a
    /// middle and the last value; nodal loads alone, Gauss-point loads of orders 1-3 with nodal
    /// values (central, flux, forward derivatives or "none"; the last two read no nodal value);
    /// row by row (300 elements) and in lockstep lanes
    /// (200,000), uniform and explicit nodes; initial and boundary conditions, with a NaN
    /// initial value given too (the load is named first, as the scan up front does). Returning
    /// the solve's own error instead (an overflow) fails it, and so does the deferred system
    /// leaving a finite load's solution different from the checked one's.
    #[test]
    fn a_deferred_load_check_names_the_value_as_the_scan_up_front() {
        let nodes: Vec<f64> = (0..=300)
            .map(|i| 2.0 * (i as f64 / 300.0).powf(1.1))
            .collect();
        let initial = Conditions::Initial {
            value: 0.1,
            rate: 0.0,
        };
        let bad_initial = Conditions::Initial {
            value: f64::NAN,
            rate: 0.0,
        };
        let boundary = Conditions::Boundary {
            start: 0.1,
            end: 0.0,
        };
        let coef = ModalCoefficients {
            mass: 1.0,
            damping: 0.3,
            stiffness: 9.0,
        };
        for n in [300usize, 200_000] {
            for explicit in [false, true] {
                if explicit && n != 300 {
                    continue;
                }
                let mesh = test_mesh(&nodes, n, explicit);
                for order in 1..=3 {
                    let q = crate::assembly::gauss_points_per_element(order);
                    let nodal: Vec<f64> = (0..=n).map(|i| (i as f64 * 1e-3).sin()).collect();
                    let gauss: Vec<f64> = (0..n * q).map(|i| (i as f64 * 3e-4).cos()).collect();
                    for (with_gauss, derivs) in [
                        (false, Derivatives::Central),
                        (false, Derivatives::None),
                        (true, Derivatives::Central),
                        (true, Derivatives::Flux),
                        (true, Derivatives::Forward),
                        (true, Derivatives::None),
                    ] {
                        if !with_gauss && order > 1 {
                            continue;
                        }
                        let opts = SolveOptions {
                            derivatives: derivs,
                            ..SolveOptions::default()
                        };
                        // a finite load: the same solution, bit for bit
                        let checked = solve_modal(
                            &build_loaded(
                                coef,
                                mesh,
                                order,
                                &nodal,
                                with_gauss.then_some(&gauss[..]),
                                false,
                            )
                            .unwrap(),
                            initial,
                            &opts,
                        )
                        .unwrap();
                        let deferred = solve_modal(
                            &build_loaded(
                                coef,
                                mesh,
                                order,
                                &nodal,
                                with_gauss.then_some(&gauss[..]),
                                true,
                            )
                            .unwrap(),
                            initial,
                            &opts,
                        )
                        .unwrap();
                        assert!(checked
                            .eta
                            .iter()
                            .zip(&deferred.eta)
                            .all(|(a, b)| a.to_bits() == b.to_bits()));
                        let targets: &[bool] = if with_gauss { &[false, true] } else { &[false] };
                        for &in_gauss in targets {
                            let len = if in_gauss { n * q } else { n + 1 };
                            for at in [0, len / 2, len - 1] {
                                for bad in [f64::NAN, f64::INFINITY] {
                                    let (mut f, mut g) = (nodal.clone(), gauss.clone());
                                    if in_gauss {
                                        g[at] = bad;
                                    } else {
                                        f[at] = bad;
                                    }
                                    let want = build_loaded(
                                        coef,
                                        mesh,
                                        order,
                                        &f,
                                        with_gauss.then_some(&g[..]),
                                        false,
                                    )
                                    .map(|_| ())
                                    .unwrap_err()
                                    .to_string();
                                    let sys = build_loaded(
                                        coef,
                                        mesh,
                                        order,
                                        &f,
                                        with_gauss.then_some(&g[..]),
                                        true,
                                    )
                                    .unwrap();
                                    for cond in [initial, bad_initial, boundary] {
                                        let got = solve_modal(&sys, cond, &opts)
                                            .map(|_| ())
                                            .unwrap_err()
                                            .to_string();
                                        assert_eq!(
                                            got, want,
                                            "n {n} explicit {explicit} order {order} gauss {with_gauss} {derivs:?} in_gauss {in_gauss} at {at} {bad} {cond:?}"
                                        );
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn wrong_buffer_lengths_are_errors() {
        let sys = system(1.0, 0.1, 1.0, 1.0, 10);
        let mut eta = vec![0.0; 5];
        let r = solve_modal_into(
            &sys,
            Conditions::Boundary {
                start: 0.0,
                end: 1.0,
            },
            &SolveOptions::default(),
            &mut eta,
            None,
            None,
        );
        assert!(matches!(r, Err(CoreError::Shape { .. })));
        let r = solve_modal(
            &sys,
            Conditions::Initial {
                value: f64::NAN,
                rate: 0.0,
            },
            &SolveOptions::default(),
        );
        assert!(matches!(r, Err(CoreError::Value { .. })));
    }

    /// The residual gathered while the solution is written equals the two-pass
    /// `scaled_residual` over the returned values, and the derivatives (recovered by the march
    /// itself on a uniform mesh, else by the parallel pass) the sequential recovery, bit for
    /// bit: uniform and non-uniform meshes, without load and with nodal or Gauss-point loads,
    /// unit and other masses, both time orientations, orders 1-3, few and many segments.
    #[test]
    fn fused_residual_and_parallel_derivatives_equal_the_two_pass_oracles() {
        let nodes: Vec<f64> = (0..=70_001)
            .map(|i| {
                let x = i as f64 / 70_001.0;
                3.0 * (x + 0.1 * x * x)
            })
            .collect();
        let load: Vec<f64> = nodes.iter().map(|t| (2.0 * t).sin()).collect();
        // (damping, stiffness, elements, explicit nodes, nodal load, Gauss-point load)
        let cases: [(f64, f64, usize, bool, bool, bool); 12] = [
            (1.0061, 7.4789, 300_000, false, false, false),
            (0.5, 9.0, 70_001, false, false, false),
            (38.946, 56.0126, 70_001, false, false, false),
            (-0.3, 4.0, 70_001, false, false, false),
            (0.5, 9.0, 70_001, true, false, false),
            (0.5, 9.0, 70_001, true, true, false),
            (0.2, 3.0, 9, false, false, false),
            (0.0, 2.0, 70_001, false, true, false),
            (-0.3, 4.0, 70_001, false, true, false),
            (1.0061, 7.4789, 300_000, false, true, true),
            (-0.3, 4.0, 70_001, false, true, true),
            (0.5, 9.0, 17, false, true, true),
        ];
        for (c, k, n, on_nodes, loaded, at_gauss) in cases {
            for order in 1..=3 {
                let q = order + 1;
                let h = 3.0 / n as f64;
                let gauss: Vec<f64> = (0..n * q)
                    .map(|g| (2.0 * ((g / q) as f64 + (0.5 + (g % q) as f64) / q as f64) * h).sin())
                    .collect();
                let uniform_load: Vec<f64> =
                    (0..=n).map(|i| (2.0 * (i as f64 * h)).sin()).collect();
                let coef = ModalCoefficients {
                    mass: if c == 0.5 { 2.0 } else { 1.0 },
                    damping: c,
                    stiffness: k,
                };
                let mesh = if on_nodes {
                    Mesh::Nodes(&nodes)
                } else {
                    Mesh::Uniform {
                        t1: 0.0,
                        t2: 3.0,
                        n_elements: n,
                    }
                };
                let f = match (loaded, on_nodes) {
                    (false, _) => None,
                    (true, true) => Some(&load[..]),
                    (true, false) if n + 1 == load.len() => Some(&load[..]),
                    (true, false) => Some(&uniform_load[..]),
                };
                let sys = ModalSystem::new(coef, mesh, f)
                    .unwrap()
                    .with_order(order)
                    .unwrap()
                    .with_gauss_load(at_gauss.then_some(&gauss[..]))
                    .unwrap();
                for cond in [
                    Conditions::Initial {
                        value: 1.0,
                        rate: -0.5,
                    },
                    Conditions::Boundary {
                        start: 1.0,
                        end: 0.25,
                    },
                ] {
                    for (derivatives, method) in [
                        (Derivatives::Central, BoundaryMethod::Auto),
                        (Derivatives::Flux, BoundaryMethod::Auto),
                        (Derivatives::Central, BoundaryMethod::Elimination),
                    ] {
                        let opts = SolveOptions {
                            derivatives,
                            method,
                            ..SolveOptions::default()
                        };
                        let out = solve_modal(&sys, cond, &opts).unwrap();
                        let oracle = scaled_residual(&sys, cond, &out.eta);
                        assert_eq!(
                            out.report.scaled_residual.to_bits(),
                            oracle.to_bits(),
                            "c={c} k={k} n={n} order={order} {cond:?}: {} vs {oracle}",
                            out.report.scaled_residual
                        );
                        let nn = out.eta.len();
                        let (mut v, mut a) = (vec![0.0; nn], vec![0.0; nn]);
                        let rate = match cond {
                            Conditions::Initial { rate, .. } => Some(rate),
                            _ => None,
                        };
                        recover_derivatives(&sys, derivatives, rate, &out.eta, &mut v, &mut a);
                        assert_eq!(out.eta_dot.as_ref().unwrap(), &v);
                        assert_eq!(out.eta_ddot.as_ref().unwrap(), &a);
                    }
                }
            }
        }
    }

    #[test]
    fn one_element_problems() {
        let sys = system(1.0, 0.5, 2.0, 1.0, 1);
        let b = solve_modal(
            &sys,
            Conditions::Boundary {
                start: 1.0,
                end: 2.0,
            },
            &SolveOptions::default(),
        )
        .unwrap();
        assert_eq!(b.eta, vec![1.0, 2.0]);
        let i = solve_modal(
            &sys,
            Conditions::Initial {
                value: 1.0,
                rate: 0.0,
            },
            &SolveOptions::default(),
        )
        .unwrap();
        assert_eq!(i.eta.len(), 2);
        assert!(i.eta[1].is_finite());
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use crate::assembly::{Mesh, ModalCoefficients};
    use proptest::prelude::*;

    fn finite() -> impl Strategy<Value = f64> {
        prop_oneof![-1e3..1e3f64, -1e-3..1e-3f64, Just(0.0)]
    }

    proptest! {
        // A fixed seed: the same 256 cases on every machine and run (a random seed let CI
        // draw cases no run here had seen).
        #![proptest_config(ProptestConfig {
            cases: 256,
            rng_seed: proptest::test_runner::RngSeed::Fixed(20261218),
            failure_persistence: None,
            .. ProptestConfig::default()
        })]

        /// Whatever the coefficients and conditions, the core returns a result or an error,
        /// never panics; a returned two-point solution satisfies the discrete equations.
        #[test]
        fn never_panics_and_residual_is_small(
            m in prop_oneof![1e-3..1e3f64, -1.0..0.0f64],
            c in finite(),
            k in finite(),
            n in 1usize..400,
            t2 in 0.01..100.0f64,
            a in finite(),
            b in finite(),
            initial in any::<bool>(),
            method in 0usize..3,
            order in 1usize..4,
        ) {
            let coef = ModalCoefficients { mass: m, damping: c, stiffness: k };
            let mesh = Mesh::Uniform { t1: 0.0, t2, n_elements: n };
            let Ok(sys) = ModalSystem::new(coef, mesh, None).and_then(|s| s.with_order(order)) else {
                return Ok(());
            };
            let cond = if initial { Conditions::Initial { value: a, rate: b } } else { Conditions::Boundary { start: a, end: b } };
            let opts = SolveOptions {
                method: [BoundaryMethod::Auto, BoundaryMethod::Elimination, BoundaryMethod::Shooting][method],
                ..SolveOptions::default()
            };
            if let Ok(out) = solve_modal(&sys, cond, &opts) {
                prop_assert!(out.eta.iter().all(|x| x.is_finite()));
                if !initial && out.report.condition_estimate < 1e6 {
                    prop_assert!(out.report.scaled_residual < 30.0 || !out.report.scaled_residual.is_finite() || out.eta.iter().all(|x| *x == 0.0),
                        "residual {}", out.report.scaled_residual);
                }
            }
        }
    }
}
