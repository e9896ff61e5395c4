//! The coupled physical equations `M x'' + B x' + K x = f(t)` of a `d`-degree-of-freedom model
//! on Galerkin time elements of degree 1, 2 or 3, without modal decoupling.
//!
//! Every scalar coefficient of the element matrix of [`crate::assembly`] becomes a `d x d`
//! block: block `(i, j)` of an element is `M a_ij + B b_ij + K c_ij` with the scalar basis
//! integrals `a_ij = 1/h int N_i' N_j'`, `b_ij = -int N_i N_j'`, `c_ij = -h int N_i N_j` (in the
//! sign convention of [`crate::assembly`]). Elements of degree 2 and 3 add hierarchical bubbles
//! whose unknowns are condensed statically in blocks (one LU of the `(p-1)d x (p-1)d` interior
//! block per distinct element length), so the global system stays block tridiagonal on the
//! element end nodes. For linear elements on a uniform mesh of step `h`, interior block row `i`
//! reads `A x_{i-1} + D x_i + S x_{i+1} = f_i` with
//!
//! ```text
//! A = -(M/h + K h/6) + B/2,   S = -(M/h + K h/6) - B/2,   A + D + S = R = -K h,   A - S = B.
//! ```
//!
//! As in the scalar core the rows are kept in *difference form*, `S Delta_i - A Delta_{i-1} +
//! R x_i = f_i` with `Delta_i = x_{i+1} - x_i`, so that `D` is never formed and `B` (which lives
//! in `G = A - S`, computed from `B`, the mesh and the condensation corrections, never by
//! subtraction) is exact. Solved for the next increment:
//!
//! ```text
//! Delta_i = Delta_{i-1} + P_i Delta_{i-1} + Q_i x_i + g_i,   P = S^-1 G,  Q = -S^-1 R,  g = S^-1 f,
//! ```
//!
//! the correction is `O(h^2)` against `Delta`. On a uniform mesh `S`, `P` and `Q` are shared
//! (factored once, nalgebra LU); on explicit `nodes` they are formed per row. The load `f_i` is
//! the consistent block load vector: `-int f N_i` of the piecewise-linear interpolant of nodal
//! values, or a Gauss-Legendre rule with `order + 1` points per element on given values. On a
//! uniform mesh `g_i` is a fixed combination of the load values of the two elements meeting at
//! node `i`, formed in the march itself (no assembled load is stored); on explicit nodes the
//! rows are formed beforehand. Nodal
//! values and increments are accumulated with compensated (two-sum) arithmetic. The marching
//! kernel is monomorphised for fixed widths `d = 1..=6` (the loops unroll) with a dynamic
//! fallback.
//!
//! Solvers:
//! - initial value problems: forward marching (the direction in which the modes of a damped
//!   model decay); on a uniform mesh without load, in 16 segments side by side
//!   (`lanes`: lockstep lanes, start states through a shared transfer map);
//! - two-point problems, [`CoupledMethod::Shooting`] (the default): segmented marching
//!   (multiple shooting) with affine `2d x 2d` transfer maps joined by a banded GEPP system, like
//!   [`crate::shooting`] for one mode: accurate at large `n`;
//! - [`CoupledMethod::BlockThomas`]: block elimination of the standard-form system over nalgebra
//!   blocks, with a pivot-growth / singular-block check; where it is unsafe it falls back to
//! - [`CoupledMethod::SparseLu`]: faer's sparse LU with partial pivoting on the assembled
//!   standard-form matrix (moderate sizes); its `U` diagonal is checked here, since faer does not
//!   report singularity. Both standard-form solvers round `D` and so carry a floor of about
//!   `eps M / (K h^2)` relative: they are for moderate element counts and cross-checks.

mod batch;
mod block_thomas;
mod lanes;
mod load;
mod marching;
mod rates;
mod shooting;
mod sparse_lu;
mod standard;
mod system;
#[cfg(test)]
mod tests;

pub use batch::{solve_coupled_batch, CoupledItem};
#[cfg(feature = "python")]
pub(crate) use rates::{check_force, recover_rates_of_valid};
pub use rates::{recover_rates, CoupledRates, NodalForce};
pub use sparse_lu::SPARSE_LU_MAX_UNKNOWNS;
pub use standard::scaled_residual;
pub use system::gauss_legendre;

use block_thomas::block_thomas;
use marching::march_initial;
use shooting::shooting;
use sparse_lu::sparse_lu;

use crate::error::{try_zeroed, value_error, CoreError, CoreResult};
use crate::passes::first_not_finite;

/// A load `f(t)` on the coupled equations (N), row-major with `dof` values per point.
#[derive(Debug, Clone, Copy)]
pub enum CoupledLoad<'a> {
    /// Values at the nodes, `(n_elements + 1) x dof`: piecewise linear in time.
    Nodal(&'a [f64]),
    /// Values at the `order + 1` Gauss-Legendre points of each element (see
    /// [`gauss_legendre`]), element-major: `(n_elements (order + 1)) x dof`.
    Gauss(&'a [f64]),
    /// The Gauss-point values of a load given through `load_map` as one slice per input (its
    /// columns), `n_elements (order + 1)` values each: `W u` without the inputs side by side.
    GaussInputs(&'a [&'a [f64]]),
}

impl<'a> CoupledLoad<'a> {
    /// The load's values as the marches and recoveries read them.
    pub(crate) fn values(&self) -> load::Values<'a> {
        match *self {
            CoupledLoad::Nodal(v) | CoupledLoad::Gauss(v) => load::Values::Rows(v),
            CoupledLoad::GaussInputs(p) => load::Values::Planes(p),
        }
    }
}

/// The model matrices (row-major, `d x d` each) on a mesh, with an optional load.
///
/// The mesh is `n_elements` equal elements on `[t1, t2]`, or the explicit `nodes` (then
/// `t1`, `t2` and `n_elements` must be the first node, the last node and `nodes.len() - 1`).
#[derive(Debug, Clone, Copy)]
pub struct CoupledSystem<'a> {
    pub dof: usize,
    pub mass: &'a [f64],
    pub damping: &'a [f64],
    pub stiffness: &'a [f64],
    pub t1: f64,
    pub t2: f64,
    pub n_elements: usize,
    /// Explicit node times (strictly increasing), or `None` for the uniform mesh.
    pub nodes: Option<&'a [f64]>,
    /// Polynomial degree of the time elements: 1, 2 or 3.
    pub order: usize,
    pub load: Option<CoupledLoad<'a>>,
    /// The load given as `w` inputs per point with `f = W u`: `W` row-major `dof x w` (e.g.
    /// `[K r, B r]` for a ground input `u = (z, z')`), so that the load of `dof` values per
    /// point is never formed; `None`: the load values are `f` itself (`w = dof`).
    pub load_map: Option<&'a [f64]>,
}

/// The conditions of the coupled problem; each slice has `dof` entries.
#[derive(Debug, Clone, Copy)]
pub enum CoupledConditions<'a> {
    /// `x(t1) = start`, `x(t2) = end`.
    Boundary { start: &'a [f64], end: &'a [f64] },
    /// `x(t1) = value`, `x'(t1) = rate`.
    Initial { value: &'a [f64], rate: &'a [f64] },
}

/// Algorithm for two-point problems (initial value problems always march).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoupledMethod {
    /// Segmented marching.
    Auto,
    Shooting,
    /// Block Thomas, falling back to the sparse LU where block elimination is unsafe.
    BlockThomas,
    /// faer sparse LU with partial pivoting.
    SparseLu,
}

/// Which algorithm produced the nodal values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoupledSolver {
    Marching,
    Shooting,
    BlockThomas,
    SparseLu,
}

impl CoupledSolver {
    pub fn name(&self) -> &'static str {
        match self {
            CoupledSolver::Marching => "marching",
            CoupledSolver::Shooting => "shooting",
            CoupledSolver::BlockThomas => "block_thomas",
            CoupledSolver::SparseLu => "sparse_lu",
        }
    }
}

/// Diagnostics of one coupled solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledReport {
    pub solver: CoupledSolver,
    /// Block Thomas was asked for but judged unsafe, and the sparse LU ran instead.
    pub fell_back: bool,
    /// Shooting segments (0 for the other solvers).
    pub segments: usize,
    /// Smallest relative pivot met (reduced banded system, pivot blocks, or `U` of the LU);
    /// `inf` for marching.
    pub min_pivot_ratio: f64,
    /// `||b - A x||_inf / (||A||_inf ||x||_inf eps)` of the standard-form two-point system (NaN
    /// for initial value problems or when not computed).
    pub scaled_residual: f64,
    /// `||A||_inf` times an estimate of `||A^-1||_inf` of the shooting's reduced system (in
    /// scaled unknowns): how much rounding can be amplified (NaN for the other solvers).
    pub condition_estimate: f64,
}

impl<'a> CoupledSystem<'a> {
    /// A system on `n_elements` equal linear elements without load.
    pub fn uniform(
        dof: usize,
        (mass, damping, stiffness): (&'a [f64], &'a [f64], &'a [f64]),
        (t1, t2): (f64, f64),
        n_elements: usize,
    ) -> Self {
        CoupledSystem {
            dof,
            mass,
            damping,
            stiffness,
            t1,
            t2,
            n_elements,
            nodes: None,
            order: 1,
            load: None,
            load_map: None,
        }
    }

    /// Values per load point: `dof`, or the inputs of the load map.
    pub(crate) fn load_width(&self) -> usize {
        self.load_map.map_or(self.dof, |m| m.len() / self.dof)
    }

    /// Every input checked: shapes, finiteness, the mesh, the load and its map.
    pub fn validate(&self) -> CoreResult<()> {
        self.check(true)
    }

    /// [`Self::validate`], the load's values scanned for finiteness only with `scan_load`.
    fn check(&self, scan_load: bool) -> CoreResult<()> {
        let d = self.dof;
        if d == 0 {
            return Err(value_error("mass", "must be at least 1 x 1"));
        }
        for (name, a) in [
            ("mass", self.mass),
            ("damping", self.damping),
            ("stiffness", self.stiffness),
        ] {
            if a.len() != d * d {
                return Err(CoreError::Shape {
                    argument: name,
                    expected: d * d,
                    got: a.len(),
                });
            }
            if let Some(i) = a.iter().position(|v| !v.is_finite()) {
                return Err(value_error(name, format!("entry {i} is not finite")));
            }
        }
        if !(1..=3).contains(&self.order) {
            return Err(value_error(
                "order",
                format!("must be 1, 2 or 3, got {}", self.order),
            ));
        }
        let mesh = self.mesh();
        mesh.validate()?;
        if let Some(t) = self.nodes {
            if self.n_elements != t.len() - 1 || self.t1 != t[0] || self.t2 != t[t.len() - 1] {
                return Err(value_error(
                    "nodes",
                    "t_span and n_elements must be the first node, the last node and len(nodes) - 1",
                ));
            }
        }
        if let Some(m) = self.load_map {
            if m.is_empty() || m.len() % d != 0 {
                return Err(value_error(
                    "load_map",
                    format!("must hold dof x inputs values ({d} rows), got {}", m.len()),
                ));
            }
            if let Some(i) = m.iter().position(|v| !v.is_finite()) {
                return Err(value_error("load_map", format!("entry {i} is not finite")));
            }
        }
        let w = self.load_width();
        if let Some(load) = self.load {
            let gauss_points = self.n_elements.saturating_mul(self.order + 1);
            let (values, points) =
                match load {
                    CoupledLoad::Nodal(v) => (v, self.n_elements + 1),
                    CoupledLoad::Gauss(v) => (v, gauss_points),
                    CoupledLoad::GaussInputs(planes) => {
                        if self.load_map.is_none() || planes.len() != w {
                            return Err(value_error(
                                "load",
                                format!(
                                "one slice per column of load_map expected ({w}), got {} slices{}",
                                planes.len(),
                                if self.load_map.is_none() { " and no load_map" } else { "" }
                            ),
                            ));
                        }
                        for (j, plane) in planes.iter().enumerate() {
                            if plane.len() != gauss_points {
                                return Err(CoreError::Shape {
                                    argument: "load",
                                    expected: gauss_points,
                                    got: plane.len(),
                                });
                            }
                            if let Some(i) = scan_load.then(|| first_not_finite(plane)).flatten() {
                                return Err(crate::assembly::non_finite_gauss_input(
                                    j,
                                    i,
                                    self.order + 1,
                                ));
                            }
                        }
                        return Ok(());
                    }
                };
            let expected = points.saturating_mul(w);
            if values.len() != expected {
                return Err(CoreError::Shape {
                    argument: "load",
                    expected,
                    got: values.len(),
                });
            }
            if let Some(i) = scan_load.then(|| first_not_finite(values)).flatten() {
                return Err(value_error(
                    "load",
                    format!("value {} of point {} is not finite", i % w, i / w),
                ));
            }
        }
        Ok(())
    }
}

fn check_vec(name: &'static str, v: &[f64], d: usize) -> CoreResult<()> {
    if v.len() != d {
        return Err(CoreError::Shape {
            argument: name,
            expected: d,
            got: v.len(),
        });
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(value_error(name, format!("entry {i} is not finite")));
    }
    Ok(())
}

/// Solve the coupled problem into `x` (row-major `(n_elements + 1) x dof`).
pub fn solve_coupled_into(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    method: CoupledMethod,
    residual: bool,
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    solve_coupled_into_with(sys, cond, method, residual, x, true)
}

/// The error of a solution `x` that is not finite ([`solve_coupled_into`]'s own check): the
/// load's first non-finite value when the solve left its scan to this point, else the first
/// node that is not finite.
pub(crate) fn check_solution(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    x: &[f64],
) -> CoreResult<()> {
    let Some(i) = first_not_finite(x) else {
        return Ok(());
    };
    Err(load_first(
        sys,
        cond,
        CoreError::Overflow {
            message: format!(
                "the coupled solution is not representable in float64 (first at node {})",
                i / sys.dof
            ),
        },
    ))
}

/// `e`, or the load's error when the solve of `cond` left the load's scan to its failure (an
/// initial value problem) and a load value is not finite.
fn load_first(sys: &CoupledSystem, cond: CoupledConditions, e: CoreError) -> CoreError {
    match (
        matches!(cond, CoupledConditions::Initial { .. }),
        sys.validate(),
    ) {
        (true, Err(load)) => load,
        _ => e,
    }
}

/// [`solve_coupled_into`]; without `scan` an initial value solution's finiteness is left to
/// the caller: a recovery of its rates reads every node but the first (given) one, and a rate
/// is finite only if the nodes it reads are (`0 * inf` is NaN), so rates that are all finite
/// show it; when they are not, [`check_solution`] gives the solution's error first.
pub(crate) fn solve_coupled_into_with(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    method: CoupledMethod,
    residual: bool,
    x: &mut [f64],
    scan: bool,
) -> CoreResult<CoupledReport> {
    // An initial value march reads every load value into the rows it marches, and a value
    // that is not finite makes every later node so: its load is scanned only when the
    // solution is not finite (or the march overflows), to name the value before the overflow.
    let deferred = matches!(cond, CoupledConditions::Initial { .. });
    sys.check(!deferred)?;
    let named_first = |e: CoreError| load_first(sys, cond, e);
    let d = sys.dof;
    let n = sys.n_elements;
    let total = (n + 1)
        .checked_mul(d)
        .ok_or(CoreError::Memory { bytes: usize::MAX })?;
    if x.len() != total {
        return Err(CoreError::Shape {
            argument: "x",
            expected: total,
            got: x.len(),
        });
    }
    let mut report = match cond {
        CoupledConditions::Initial { value, rate } => {
            // A non-finite load is named before a non-finite initial value, as by `validate`.
            check_vec("initial[0]", value, d).map_err(named_first)?;
            check_vec("initial[1]", rate, d).map_err(named_first)?;
            march_initial(sys, value, rate, x, rayon::current_num_threads() > 1)
                .map_err(named_first)?
        }
        CoupledConditions::Boundary { start, end } => {
            check_vec("boundary[0]", start, d)?;
            check_vec("boundary[1]", end, d)?;
            match method {
                CoupledMethod::Auto | CoupledMethod::Shooting => shooting(sys, start, end, x)?,
                CoupledMethod::BlockThomas => match block_thomas(sys, start, end, x)? {
                    Some(r) => r,
                    None => {
                        let mut r = sparse_lu(sys, start, end, x)?;
                        r.fell_back = true;
                        r
                    }
                },
                CoupledMethod::SparseLu => sparse_lu(sys, start, end, x)?,
            }
        }
    };
    if scan || !deferred {
        check_solution(sys, cond, x)?;
    }
    if residual {
        if let CoupledConditions::Boundary { start, end } = cond {
            report.scaled_residual = scaled_residual(sys, start, end, x)?;
        }
    }
    Ok(report)
}

/// Allocate and solve.
pub fn solve_coupled(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    method: CoupledMethod,
    residual: bool,
) -> CoreResult<(Vec<f64>, CoupledReport)> {
    let mut x = try_zeroed((sys.n_elements + 1).saturating_mul(sys.dof))?;
    let r = solve_coupled_into(sys, cond, method, residual, &mut x)?;
    Ok((x, r))
}
