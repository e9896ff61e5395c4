//! The coupled physical equations `M x'' + B x' + K x = 0` of a `d`-degree-of-freedom model on
//! linear time elements, without modal decoupling.
//!
//! Every scalar coefficient of the element matrix of [`crate::assembly`] becomes a `d x d`
//! block, and the global system is block tridiagonal. On a uniform mesh of step `h`, interior
//! block row `i` reads `A x_{i-1} + D x_i + S x_{i+1} = 0` with
//!
//! ```text
//! A = -(M/h + K h/6) + B/2,   S = -(M/h + K h/6) - B/2,   A + D + S = R = -K h,   A - S = B.
//! ```
//!
//! As in the scalar core the rows are kept in *difference form*, `S Delta_i - A Delta_{i-1} +
//! R x_i = 0` with `Delta_i = x_{i+1} - x_i`, so that `D = 2M/h - 2Kh/3` is never formed and `B`
//! (which lives in `A - S`) is exact. Solved for the next increment:
//!
//! ```text
//! Delta_i = Delta_{i-1} + P Delta_{i-1} + Q x_i,   P = S^-1 B,   Q = S^-1 K h,
//! ```
//!
//! the correction `P Delta + Q x` is `O(h^2)` against `Delta`; `S` is constant on a uniform mesh
//! and is factored once (nalgebra LU), `P` and `Q` formed once, and the nodal values and
//! increments are accumulated with compensated (two-sum) arithmetic. The marching kernel is
//! monomorphised for fixed widths `d = 1..=6` (the loops unroll) with a dynamic fallback.
//!
//! Solvers:
//! - initial value problems: forward marching (the direction in which the modes of a damped
//!   model decay);
//! - two-point problems, [`CoupledMethod::Shooting`] (the default): segmented marching
//!   (multiple shooting) with `2d x 2d` transfer maps joined by a banded GEPP system, like
//!   [`crate::shooting`] for one mode: accurate at large `n`;
//! - [`CoupledMethod::BlockThomas`]: block elimination of the standard-form system over nalgebra
//!   blocks, with a pivot-growth / singular-block check; where it is unsafe it falls back to
//! - [`CoupledMethod::SparseLu`]: faer's sparse LU with partial pivoting on the assembled
//!   standard-form matrix (moderate sizes); its `U` diagonal is checked here, since faer does not
//!   report singularity. Both standard-form solvers round `D` and so carry a floor of about
//!   `eps M / (K h^2)` relative: they are for moderate element counts and cross-checks.

use nalgebra::DMatrix;

use crate::assembly::Mesh;
use crate::banded::Banded;
use crate::error::{try_zeroed, value_error, CoreError, CoreResult};
use crate::modal_solver::Compensated;

/// Largest number of unknowns `(n + 1) d` handed to the sparse LU.
pub const SPARSE_LU_MAX_UNKNOWNS: usize = 4_000_000;
/// Longest shooting segment, in rows.
const SEGMENT_ROWS: usize = 1 << 20;
/// Largest decay `exp(-alpha L h)` across one segment, as its logarithm.
const SEGMENT_DECAY: f64 = 40.0;
/// Largest growth across one segment (models with growing modes), as its logarithm.
const SEGMENT_GROWTH: f64 = 4.0;
/// Block Thomas is refused (and the sparse LU used) when a reduced pivot block has
/// `min |U_jj| / max |U_jj|` below this, or a multiplier block `C_i` grows beyond `1 / this`.
const BLOCK_PIVOT_RTOL: f64 = 1e-10;

/// The model matrices (row-major, `d x d` each) on a uniform mesh.
#[derive(Debug, Clone, Copy)]
pub struct CoupledSystem<'a> {
    pub dof: usize,
    pub mass: &'a [f64],
    pub damping: &'a [f64],
    pub stiffness: &'a [f64],
    pub t0: f64,
    pub t1: f64,
    pub n_elements: usize,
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
}

impl<'a> CoupledSystem<'a> {
    pub fn validate(&self) -> CoreResult<()> {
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
        Mesh::Uniform {
            t0: self.t0,
            t1: self.t1,
            n_elements: self.n_elements,
        }
        .validate()
    }

    fn h(&self) -> f64 {
        (self.t1 - self.t0) / self.n_elements as f64
    }

    fn mat(&self, a: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.dof, self.dof, a)
    }

    /// `S = -(M/h + K h/6) - B/2` (also the upper block of the first row).
    fn upper_block(&self) -> DMatrix<f64> {
        let h = self.h();
        -(self.mat(self.mass) / h
            + self.mat(self.stiffness) * (h / 6.0)
            + self.mat(self.damping) * 0.5)
    }

    /// `A = S + B`.
    fn lower_block(&self) -> DMatrix<f64> {
        let h = self.h();
        -(self.mat(self.mass) / h + self.mat(self.stiffness) * (h / 6.0))
            + self.mat(self.damping) * 0.5
    }

    /// `D = 2M/h - 2Kh/3` (standard form only).
    fn diagonal_block(&self) -> DMatrix<f64> {
        let h = self.h();
        self.mat(self.mass) * (2.0 / h) - self.mat(self.stiffness) * (2.0 * h / 3.0)
    }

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

/// Row-major `d x d` products used in the O(n) loops.
struct Stepper {
    d: usize,
    /// `P = S^-1 B`
    p: Vec<f64>,
    /// `Q = S^-1 K h`
    q: Vec<f64>,
    /// `W = S^-1 M` (first row: `Delta_0 = -W v0 + Q x0 / 2`)
    w: Vec<f64>,
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let (r, c) = m.shape();
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    v
}

/// `min |U_jj| / max |U_jj|` of an LU factor (0 for a singular block).
fn pivot_ratio(u: &DMatrix<f64>) -> f64 {
    let d = u.nrows().min(u.ncols());
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for j in 0..d {
        let v = u[(j, j)].abs();
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi > 0.0 && lo.is_finite() {
        lo / hi
    } else {
        0.0
    }
}

impl Stepper {
    fn new(sys: &CoupledSystem) -> CoreResult<Self> {
        let h = sys.h();
        let s = sys.upper_block();
        let lu = s.lu();
        let ratio = pivot_ratio(&lu.u());
        if !(ratio > 1e3 * f64::EPSILON) {
            return Err(value_error(
                "n_elements",
                "the block S = -(M/h + K h/6) - B/2 of the element system is singular: refine the mesh (damping or stiffness too large for the element length)",
            ));
        }
        let solve = |m: DMatrix<f64>| -> CoreResult<Vec<f64>> {
            lu.solve(&m)
                .map(|x| row_major(&x))
                .ok_or_else(|| value_error("n_elements", "the block S is singular"))
        };
        let p = solve(sys.mat(sys.damping))?;
        let q = solve(sys.mat(sys.stiffness) * h)?;
        let w = solve(sys.mat(sys.mass))?;
        Ok(Stepper {
            d: sys.dof,
            p,
            q,
            w,
        })
    }

    /// `Delta_0` of the initial value problem.
    fn first_increment(&self, x0: &[f64], v0: &[f64]) -> Vec<f64> {
        let d = self.d;
        (0..d)
            .map(|i| {
                let mut s = 0.0;
                for j in 0..d {
                    s += -self.w[i * d + j] * v0[j] + 0.5 * self.q[i * d + j] * x0[j];
                }
                s
            })
            .collect()
    }
}

/// The block width, constant for the fixed-size instances.
trait Width: Copy + Send + Sync {
    fn get(self) -> usize;
}
#[derive(Clone, Copy)]
struct Fixed<const D: usize>;
impl<const D: usize> Width for Fixed<D> {
    #[inline(always)]
    fn get(self) -> usize {
        D
    }
}
#[derive(Clone, Copy)]
struct Dynamic(usize);
impl Width for Dynamic {
    #[inline(always)]
    fn get(self) -> usize {
        self.0
    }
}

/// State at node j: `x_j` and `Delta_{j-1}`, compensated.
struct BlockState {
    x: Vec<Compensated>,
    delta: Vec<Compensated>,
    inc: Vec<f64>,
}

impl BlockState {
    fn new(x: &[f64], delta: &[f64]) -> Self {
        BlockState {
            x: x.iter().map(|&v| Compensated::new(v)).collect(),
            delta: delta.iter().map(|&v| Compensated::new(v)).collect(),
            inc: vec![0.0; x.len()],
        }
    }
}

/// March `steps` rows from `st`; node values after each row go to `out` (row-major, `d` each)
/// when given.
#[inline(never)]
fn march<W: Width>(
    w: W,
    stp: &Stepper,
    st: &mut BlockState,
    steps: usize,
    mut out: Option<&mut [f64]>,
) {
    let d = w.get();
    let (p, q) = (&stp.p[..d * d], &stp.q[..d * d]);
    let (x, delta, inc) = (&mut st.x[..d], &mut st.delta[..d], &mut st.inc[..d]);
    for s in 0..steps {
        for i in 0..d {
            let mut acc = 0.0;
            for j in 0..d {
                acc += p[i * d + j] * delta[j].value() + q[i * d + j] * x[j].value();
            }
            inc[i] = acc;
        }
        for i in 0..d {
            delta[i].add(inc[i]);
            x[i].add_compensated(delta[i]);
        }
        if let Some(o) = out.as_deref_mut() {
            let row = &mut o[s * d..(s + 1) * d];
            for i in 0..d {
                row[i] = x[i].hi;
            }
        }
    }
}

fn march_any(stp: &Stepper, st: &mut BlockState, steps: usize, out: Option<&mut [f64]>) {
    match stp.d {
        1 => march(Fixed::<1>, stp, st, steps, out),
        2 => march(Fixed::<2>, stp, st, steps, out),
        3 => march(Fixed::<3>, stp, st, steps, out),
        4 => march(Fixed::<4>, stp, st, steps, out),
        5 => march(Fixed::<5>, stp, st, steps, out),
        6 => march(Fixed::<6>, stp, st, steps, out),
        d => march(Dynamic(d), stp, st, steps, out),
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
    sys.validate()?;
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
            check_vec("initial[0]", value, d)?;
            check_vec("initial[1]", rate, d)?;
            march_initial(sys, value, rate, x)?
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
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(CoreError::Overflow {
            message: format!(
                "the coupled solution is not representable in float64 (first at node {})",
                i / d
            ),
        });
    }
    if residual {
        if let CoupledConditions::Boundary { start, end } = cond {
            report.scaled_residual = scaled_residual(sys, start, end, x);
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

fn march_initial(
    sys: &CoupledSystem,
    x0: &[f64],
    v0: &[f64],
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    let d = sys.dof;
    let stp = Stepper::new(sys)?;
    let d0 = stp.first_increment(x0, v0);
    let x1: Vec<f64> = (0..d).map(|i| x0[i]).collect();
    // State at node 0 with the first increment applied below: x_1 = x_0 + Delta_0.
    let mut st = BlockState::new(&x1, &d0);
    x[..d].copy_from_slice(x0);
    for i in 0..d {
        st.x[i].add_compensated(st.delta[i]);
        x[d + i] = st.x[i].hi;
    }
    if sys.n_elements > 1 {
        march_any(&stp, &mut st, sys.n_elements - 1, Some(&mut x[2 * d..]));
    }
    Ok(CoupledReport {
        solver: CoupledSolver::Marching,
        fell_back: false,
        segments: 0,
        min_pivot_ratio: f64::INFINITY,
        scaled_residual: f64::NAN,
    })
}

/// Segmented marching: states `X = (x_j, Delta_{j-1})` at the segment starts, `2d x 2d` transfer
/// maps from marching the unit states, a banded GEPP system for the two-point conditions.
fn shooting(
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
    let mut e = vec![0.0; m2];
    for k in 0..k_segments {
        let mut t = vec![0.0; m2 * m2];
        for c in 0..m2 {
            e.fill(0.0);
            e[c] = 1.0;
            let mut st = BlockState::new(&e[..d], &e[d..]);
            march_any(&stp, &mut st, bounds[k + 1] - bounds[k], None);
            for i in 0..d {
                t[i * m2 + c] = st.x[i].value();
                t[(d + i) * m2 + c] = st.delta[i].value();
            }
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
            steps,
            Some(&mut x[(b + 1) * d..(b + 1 + steps) * d]),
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

fn mat_vec(a: &DMatrix<f64>, v: &[f64]) -> Vec<f64> {
    let d = a.nrows();
    (0..d)
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)] * v[j]).sum())
        .collect()
}

fn inf_norm(a: &DMatrix<f64>) -> f64 {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Block Thomas on the standard form. `Ok(None)` when block elimination is unsafe (a pivot block
/// nearly singular, or the multipliers grow); nothing is written then.
fn block_thomas(
    sys: &CoupledSystem,
    xa: &[f64],
    xb: &[f64],
    x: &mut [f64],
) -> CoreResult<Option<CoupledReport>> {
    let d = sys.dof;
    let n = sys.n_elements;
    if n == 1 {
        x[..d].copy_from_slice(xa);
        x[d..].copy_from_slice(xb);
        return Ok(Some(CoupledReport {
            solver: CoupledSolver::BlockThomas,
            fell_back: false,
            segments: 0,
            min_pivot_ratio: 1.0,
            scaled_residual: f64::NAN,
        }));
    }
    let (a, dg, s) = (sys.lower_block(), sys.diagonal_block(), sys.upper_block());
    let m = n - 1; // interior unknowns x_1..x_{n-1}
    let mut cs = try_zeroed(m.saturating_mul(d * d))?;
    let mut gs = try_zeroed(m.saturating_mul(d))?;
    let mut c_prev = DMatrix::<f64>::zeros(d, d);
    let mut g_prev = xa.to_vec(); // "x_0"
    let mut min_ratio = f64::INFINITY;
    for i in 1..=m {
        let dhat = if i == 1 {
            dg.clone()
        } else {
            &dg - &a * &c_prev
        };
        let mut r: Vec<f64> = mat_vec(&a, &g_prev).iter().map(|v| -v).collect();
        if i == m {
            let sx = mat_vec(&s, xb);
            for j in 0..d {
                r[j] -= sx[j];
            }
        }
        let lu = dhat.lu();
        let ratio = pivot_ratio(&lu.u());
        min_ratio = min_ratio.min(ratio);
        if !(ratio > BLOCK_PIVOT_RTOL) {
            return Ok(None);
        }
        let c = match lu.solve(&s) {
            Some(c) => c,
            None => return Ok(None),
        };
        let g = match lu.solve(&nalgebra::DVector::from_column_slice(&r)) {
            Some(g) => g,
            None => return Ok(None),
        };
        if !(inf_norm(&c) < 1.0 / BLOCK_PIVOT_RTOL) {
            return Ok(None);
        }
        let base = (i - 1) * d * d;
        for p in 0..d {
            for q in 0..d {
                cs[base + p * d + q] = c[(p, q)];
            }
            gs[(i - 1) * d + p] = g[p];
        }
        c_prev = c;
        g_prev = g.iter().copied().collect();
    }
    x[..d].copy_from_slice(xa);
    x[n * d..].copy_from_slice(xb);
    // x_m = g_m; x_i = g_i - C_i x_{i+1}
    x[m * d..(m + 1) * d].copy_from_slice(&gs[(m - 1) * d..m * d]);
    for i in (1..m).rev() {
        let base = (i - 1) * d * d;
        for p in 0..d {
            let mut v = gs[(i - 1) * d + p];
            for q in 0..d {
                v -= cs[base + p * d + q] * x[(i + 1) * d + q];
            }
            x[i * d + p] = v;
        }
    }
    Ok(Some(CoupledReport {
        solver: CoupledSolver::BlockThomas,
        fell_back: false,
        segments: 0,
        min_pivot_ratio: min_ratio,
        scaled_residual: f64::NAN,
    }))
}

/// faer sparse LU (simplicial, natural column order, partial row pivoting) of the standard-form
/// system with the Dirichlet rows in place; `U`'s diagonal is checked here.
fn sparse_lu(
    sys: &CoupledSystem,
    xa: &[f64],
    xb: &[f64],
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
    use faer::sparse::linalg::lu::simplicial::{
        factorize_simplicial_numeric_lu, factorize_simplicial_numeric_lu_scratch, SimplicialLu,
    };
    use faer::sparse::{SparseColMat, Triplet};

    let d = sys.dof;
    let n = sys.n_elements;
    let size = (n + 1) * d;
    if size > SPARSE_LU_MAX_UNKNOWNS {
        return Err(value_error(
            "method",
            format!(
                "the sparse LU is for moderate sizes ((n_elements + 1) * dof <= {SPARSE_LU_MAX_UNKNOWNS}, got {size}); use method='shooting'"
            ),
        ));
    }
    let (a, dg, s) = (sys.lower_block(), sys.diagonal_block(), sys.upper_block());
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::new();
    trip.try_reserve(3 * d * d * (n + 1))
        .map_err(|_| CoreError::Memory {
            bytes: 3 * d * d * (n + 1) * 24,
        })?;
    let mut rhs = try_zeroed(size)?;
    let mut scale = 0.0f64;
    for blk in [&a, &dg, &s] {
        scale = scale.max(inf_norm(blk));
    }
    let scale = if scale > 0.0 { scale } else { 1.0 };
    // Dirichlet rows scaled like the blocks, so that pivot sizes compare fairly.
    for i in 0..d {
        trip.push(Triplet::new(i, i, scale));
        trip.push(Triplet::new(n * d + i, n * d + i, scale));
        rhs[i] = scale * xa[i];
        rhs[n * d + i] = scale * xb[i];
    }
    for node in 1..n {
        for p in 0..d {
            let r = node * d + p;
            for q in 0..d {
                for (col_node, blk) in [(node - 1, &a), (node, &dg), (node + 1, &s)] {
                    let v = blk[(p, q)];
                    if v != 0.0 {
                        trip.push(Triplet::new(r, col_node * d + q, v));
                    }
                }
            }
        }
    }
    let mat =
        SparseColMat::<usize, f64>::try_new_from_triplets(size, size, &trip).map_err(|_| {
            CoreError::Memory {
                bytes: trip.len() * 24,
            }
        })?;
    drop(trip);
    let ident: Vec<usize> = (0..size).collect();
    let col_perm = faer::perm::PermRef::new_checked(&ident, &ident, size);
    let mut row_perm = vec![0usize; size];
    let mut row_perm_inv = vec![0usize; size];
    let mut lu = SimplicialLu::<usize, f64>::new();
    let req = StackReq::any_of(&[
        factorize_simplicial_numeric_lu_scratch::<usize, f64>(size, size),
        faer::perm::permute_rows_in_place_scratch::<usize, f64>(size, 1),
    ]);
    let mut buf = MemBuffer::try_new(req).map_err(|_| CoreError::Memory { bytes: size * 64 })?;
    factorize_simplicial_numeric_lu(
        &mut row_perm,
        &mut row_perm_inv,
        &mut lu,
        mat.as_ref(),
        col_perm,
        MemStack::new(&mut buf),
    )
    .map_err(|e| match e {
        faer::sparse::linalg::LuError::SymbolicSingular { index } => CoreError::Singular {
            row: index / d,
            message: "the sparse LU found no pivot: the coupled two-point problem is singular on this horizon".into(),
        },
        faer::sparse::linalg::LuError::Generic(_) => CoreError::Memory { bytes: size * 64 },
    })?;
    // Pivots: faer does not report a singular matrix.
    let u = lu.u_factor_unsorted();
    let mut min_piv = f64::INFINITY;
    for j in 0..size {
        let rows = u.row_idx_of_col_raw(j);
        let vals = u.val_of_col(j);
        let diag = rows
            .iter()
            .zip(vals.iter())
            .find(|(r, _)| **r == j)
            .map_or(0.0, |(_, v)| v.abs());
        min_piv = min_piv.min(diag);
    }
    let ratio = min_piv / scale;
    if !(ratio > 16.0 * f64::EPSILON * (size as f64).sqrt()) {
        return Err(CoreError::Singular {
            row: 0,
            message: format!(
                "the sparse LU met a pivot of relative size {ratio:.3e}: the coupled two-point problem is singular (or numerically so) on this horizon"
            ),
        });
    }
    let rp = faer::perm::PermRef::new_checked(&row_perm, &row_perm_inv, size);
    let rhs_mat = faer::MatMut::from_column_major_slice_mut(&mut rhs, size, 1);
    lu.solve_in_place_with_conj(
        rp,
        col_perm,
        faer::Conj::No,
        rhs_mat,
        faer::Par::Seq,
        MemStack::new(&mut buf),
    );
    x.copy_from_slice(&rhs);
    // The Dirichlet rows hold exactly; keep the given values bit for bit.
    x[..d].copy_from_slice(xa);
    x[n * d..].copy_from_slice(xb);
    Ok(CoupledReport {
        solver: CoupledSolver::SparseLu,
        fell_back: false,
        segments: 0,
        min_pivot_ratio: ratio,
        scaled_residual: f64::NAN,
    })
}

/// `||b - A x||_inf / (||A||_inf ||x||_inf eps)` of the standard-form two-point system.
pub fn scaled_residual(sys: &CoupledSystem, xa: &[f64], xb: &[f64], x: &[f64]) -> f64 {
    let d = sys.dof;
    let n = sys.n_elements;
    let (a, dg, s) = (sys.lower_block(), sys.diagonal_block(), sys.upper_block());
    let norm_a = (inf_norm(&a) + inf_norm(&dg) + inf_norm(&s)).max(1.0);
    let norm_x = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut res = 0.0f64;
    for i in 0..d {
        res = res
            .max((x[i] - xa[i]).abs())
            .max((x[n * d + i] - xb[i]).abs());
    }
    for node in 1..n {
        for p in 0..d {
            let mut r = 0.0;
            for q in 0..d {
                r += a[(p, q)] * x[(node - 1) * d + q]
                    + dg[(p, q)] * x[node * d + q]
                    + s[(p, q)] * x[(node + 1) * d + q];
            }
            res = res.max(r.abs());
        }
    }
    if norm_x == 0.0 {
        return if res == 0.0 { 0.0 } else { f64::INFINITY };
    }
    res / (norm_a * norm_x * f64::EPSILON)
}

/// One problem of a coupled batch: its conditions (the model and mesh are shared).
#[derive(Debug, Clone, Copy)]
pub struct CoupledItem<'a> {
    pub cond: CoupledConditions<'a>,
}

/// Many condition sets for one model on one mesh, in parallel (`threads = Some(1)` or small
/// work: sequential). `x` holds `items.len()` blocks of `(n + 1) dof` values; a failed item
/// leaves NaN in its block.
pub fn solve_coupled_batch(
    sys: &CoupledSystem,
    items: &[CoupledItem],
    method: CoupledMethod,
    residual: bool,
    x: &mut [f64],
    threads: Option<usize>,
) -> CoreResult<Vec<CoreResult<CoupledReport>>> {
    sys.validate()?;
    let block = (sys.n_elements + 1) * sys.dof;
    let total = block
        .checked_mul(items.len())
        .ok_or(CoreError::Memory { bytes: usize::MAX })?;
    if x.len() != total {
        return Err(CoreError::Shape {
            argument: "x",
            expected: total,
            got: x.len(),
        });
    }
    if items.is_empty() {
        return Ok(Vec::new());
    }
    let run = |(item, out): (&CoupledItem, &mut [f64])| {
        let r = solve_coupled_into(sys, item.cond, method, residual, out);
        if r.is_err() {
            out.fill(f64::NAN);
        }
        r
    };
    let work: Vec<(&CoupledItem, &mut [f64])> = items.iter().zip(x.chunks_mut(block)).collect();
    let sequential = threads == Some(1) || total < 20_000 || items.len() == 1;
    crate::batch::run_work(work, sequential, threads, run)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2-DOF paper model.
    const M2: [f64; 4] = [425.0, 0.0, 0.0, 225.0];
    const B2: [f64; 4] = [21.0, -20.0, -20.0, 20.0];
    const K2: [f64; 4] = [12850.0, -7500.0, -7500.0, 7500.0];

    fn sys<'a>(
        m: &'a [f64],
        b: &'a [f64],
        k: &'a [f64],
        d: usize,
        t1: f64,
        n: usize,
    ) -> CoupledSystem<'a> {
        CoupledSystem {
            dof: d,
            mass: m,
            damping: b,
            stiffness: k,
            t0: 0.0,
            t1,
            n_elements: n,
        }
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn one_dof_matches_scalar_core() {
        use crate::modal_solver::{solve_modal, Conditions, SolveOptions};
        use crate::{Mesh, ModalCoefficients, ModalSystem};
        let (m, c, k) = ([2.0], [0.3], [5.0]);
        let s = sys(&m, &c, &k, 1, 3.0, 400);
        let (x, _) = solve_coupled(
            &s,
            CoupledConditions::Initial {
                value: &[1.0],
                rate: &[0.5],
            },
            CoupledMethod::Auto,
            false,
        )
        .unwrap();
        let ms = ModalSystem::new(
            ModalCoefficients {
                mass: 2.0,
                damping: 0.3,
                stiffness: 5.0,
            },
            Mesh::Uniform {
                t0: 0.0,
                t1: 3.0,
                n_elements: 400,
            },
            None,
        )
        .unwrap();
        let r = solve_modal(
            &ms,
            Conditions::Initial {
                value: 1.0,
                rate: 0.5,
            },
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(max_diff(&x, &r.eta) < 1e-13, "{}", max_diff(&x, &r.eta));
        let bnd = CoupledConditions::Boundary {
            start: &[1.0],
            end: &[-0.5],
        };
        let (xs, _) = solve_coupled(&s, bnd, CoupledMethod::Shooting, false).unwrap();
        let rb = solve_modal(
            &ms,
            Conditions::Boundary {
                start: 1.0,
                end: -0.5,
            },
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(max_diff(&xs, &rb.eta) < 1e-12);
    }

    #[test]
    fn boundary_solvers_agree_and_match_ivp() {
        let s = sys(&M2, &B2, &K2, 2, 5.0, 2000);
        // IVP, then its end value as the far boundary: the BVP must give the IVP back.
        let (xi, _) = solve_coupled(
            &s,
            CoupledConditions::Initial {
                value: &[0.05, 0.02],
                rate: &[0.1, -0.3],
            },
            CoupledMethod::Auto,
            false,
        )
        .unwrap();
        let end = [xi[2000 * 2], xi[2000 * 2 + 1]];
        let bnd = CoupledConditions::Boundary {
            start: &[0.05, 0.02],
            end: &end,
        };
        let mut outs = Vec::new();
        for (method, solver) in [
            (CoupledMethod::Shooting, CoupledSolver::Shooting),
            (CoupledMethod::BlockThomas, CoupledSolver::BlockThomas),
            (CoupledMethod::SparseLu, CoupledSolver::SparseLu),
        ] {
            let (x, r) = solve_coupled(&s, bnd, method, true).unwrap();
            assert_eq!(r.solver, solver);
            assert!(r.scaled_residual < 50.0, "{method:?} {}", r.scaled_residual);
            // Conditioning of the BVP amplifies rounding modestly here; 1e-10 of 0.05 m.
            assert!(
                max_diff(&x, &xi) < 1e-10,
                "{method:?} {}",
                max_diff(&x, &xi)
            );
            outs.push(x);
        }
    }

    #[test]
    fn long_horizon_uses_several_segments() {
        // Damping x 100: decay rates of several 1/s, so 40 s needs segments (e^-40 each).
        let b: Vec<f64> = B2.iter().map(|v| 100.0 * v).collect();
        let s = sys(&M2, &b, &K2, 2, 40.0, 200_000);
        let bnd = CoupledConditions::Boundary {
            start: &[0.05, 0.02],
            end: &[0.0, 0.0],
        };
        let (x, r) = solve_coupled(&s, bnd, CoupledMethod::Auto, true).unwrap();
        assert!(r.segments > 1);
        assert!(x.iter().all(|v| v.is_finite()));
        assert_eq!(&x[x.len() - 2..], &[0.0, 0.0]);
    }

    #[test]
    fn singular_pivot_block_forces_sparse_lu() {
        // Negative stiffness of size 3 M / h^2 makes D = 2M/h - 2Kh/3 = 0: the first pivot
        // block of block Thomas is singular, while the system itself is not.
        // With an odd element count the even and odd nodes decouple and the system is regular.
        let h = 0.1;
        let kk = [3.0 / (h * h), 0.0, 0.0, 2.0];
        let m = [1.0, 0.0, 0.0, 1.0];
        let b = [0.0, 0.0, 0.0, 0.0];
        let s = sys(&m, &b, &kk, 2, 1.1, 11);
        let bnd = CoupledConditions::Boundary {
            start: &[1.0, 1.0],
            end: &[0.5, 0.0],
        };
        let (x, r) = solve_coupled(&s, bnd, CoupledMethod::BlockThomas, true).unwrap();
        assert_eq!(r.solver, CoupledSolver::SparseLu);
        assert!(r.fell_back);
        assert!(r.scaled_residual < 50.0, "{}", r.scaled_residual);
        assert!(x.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn singular_system_is_an_error_not_a_panic() {
        // Two elements with D = 2M/h - 2Kh/3 = 0: the only interior row, A x0 + 0 x1 + S x2 = 0,
        // does not involve x1 (the discrete horizon is a half period): singular.
        let h = 0.5;
        let k = [3.0 / (h * h)];
        let (m, b) = ([1.0], [0.0]);
        let s = sys(&m, &b, &k, 1, 1.0, 2);
        let bnd = CoupledConditions::Boundary {
            start: &[0.0],
            end: &[1.0],
        };
        for method in [CoupledMethod::SparseLu, CoupledMethod::BlockThomas] {
            let r = solve_coupled(&s, bnd, method, false);
            assert!(
                matches!(r, Err(CoreError::Singular { .. })),
                "{method:?} {r:?}"
            );
        }
    }

    #[test]
    fn fixed_and_dynamic_kernels_agree() {
        // d = 7 runs the dynamic kernel: its IVP, fed back as a BVP, must come back from the
        // shooting (same kernel) and from the sparse LU (no kernel at all).
        let d = 7;
        let mut m = vec![0.0; d * d];
        let mut k = vec![0.0; d * d];
        let mut b = vec![0.0; d * d];
        for i in 0..d {
            m[i * d + i] = 1.0 + i as f64;
            k[i * d + i] = 200.0;
            b[i * d + i] = 0.4;
            if i + 1 < d {
                k[i * d + i + 1] = -100.0;
                k[(i + 1) * d + i] = -100.0;
                b[i * d + i + 1] = -0.2;
                b[(i + 1) * d + i] = -0.2;
            }
        }
        let s = sys(&m, &b, &k, d, 2.0, 500);
        let z = vec![0.0; d];
        let e0: Vec<f64> = (0..d).map(|i| (i as f64 * 0.3).sin()).collect();
        let (xa, _) = solve_coupled(
            &s,
            CoupledConditions::Initial {
                value: &e0,
                rate: &z,
            },
            CoupledMethod::Auto,
            false,
        )
        .unwrap();
        let bnd = CoupledConditions::Boundary {
            start: &e0,
            end: &xa[500 * d..],
        };
        let (xb, r) = solve_coupled(&s, bnd, CoupledMethod::Shooting, false).unwrap();
        assert_eq!(r.solver, CoupledSolver::Shooting);
        assert!(max_diff(&xa, &xb) < 1e-10, "{}", max_diff(&xa, &xb));
        let (xc, _) = solve_coupled(&s, bnd, CoupledMethod::SparseLu, false).unwrap();
        assert!(max_diff(&xa, &xc) < 1e-9, "{}", max_diff(&xa, &xc));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let s = sys(&M2, &B2, &K2, 2, 1.0, 10);
        let r = solve_coupled(
            &s,
            CoupledConditions::Initial {
                value: &[1.0],
                rate: &[0.0, 0.0],
            },
            CoupledMethod::Auto,
            false,
        );
        assert!(matches!(r, Err(CoreError::Shape { .. })));
        let bad = [1.0, f64::NAN, 0.0, 1.0];
        let s = sys(&bad, &B2, &K2, 2, 1.0, 10);
        assert!(s.validate().is_err());
        let s = sys(&M2, &B2, &K2, 2, 1.0, 0);
        assert!(s.validate().is_err());
    }

    #[test]
    fn batch_matches_single_solves() {
        let s = sys(&M2, &B2, &K2, 2, 2.0, 20_000);
        let starts = [[0.05, 0.02], [0.0, 0.01], [1.0, -1.0]];
        let z = [0.0, 0.0];
        let items: Vec<CoupledItem> = starts
            .iter()
            .map(|st| CoupledItem {
                cond: CoupledConditions::Boundary { start: st, end: &z },
            })
            .collect();
        let block = 20_001 * 2;
        let mut x = vec![0.0; 3 * block];
        let res =
            solve_coupled_batch(&s, &items, CoupledMethod::Auto, false, &mut x, Some(2)).unwrap();
        for (i, r) in res.iter().enumerate() {
            assert!(r.is_ok());
            let (xi, _) = solve_coupled(&s, items[i].cond, CoupledMethod::Auto, false).unwrap();
            assert_eq!(&x[i * block..(i + 1) * block], &xi[..]);
        }
    }
}
