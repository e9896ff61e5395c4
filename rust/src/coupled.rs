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
//! values, or a Gauss-Legendre rule with `order + 1` points per element on given values. Nodal
//! values and increments are accumulated with compensated (two-sum) arithmetic. The marching
//! kernel is monomorphised for fixed widths `d = 1..=6` (the loops unroll) with a dynamic
//! fallback.
//!
//! Solvers:
//! - initial value problems: forward marching (the direction in which the modes of a damped
//!   model decay);
//! - two-point problems, [`CoupledMethod::Shooting`] (the default): segmented marching
//!   (multiple shooting) with affine `2d x 2d` transfer maps joined by a banded GEPP system, like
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
use crate::compensated::Compensated;
use crate::error::{try_zeroed, value_error, CoreError, CoreResult};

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

/// A load `f(t)` on the coupled equations (N), row-major with `dof` values per point.
#[derive(Debug, Clone, Copy)]
pub enum CoupledLoad<'a> {
    /// Values at the nodes, `(n_elements + 1) x dof`: piecewise linear in time.
    Nodal(&'a [f64]),
    /// Values at the `order + 1` Gauss-Legendre points of each element (see
    /// [`gauss_legendre`]), element-major: `(n_elements (order + 1)) x dof`.
    Gauss(&'a [f64]),
}

/// The model matrices (row-major, `d x d` each) on a mesh, with an optional load.
///
/// The mesh is `n_elements` equal elements on `[t0, t1]`, or the explicit `nodes` (then
/// `t0`, `t1` and `n_elements` must be the first node, the last node and `nodes.len() - 1`).
#[derive(Debug, Clone, Copy)]
pub struct CoupledSystem<'a> {
    pub dof: usize,
    pub mass: &'a [f64],
    pub damping: &'a [f64],
    pub stiffness: &'a [f64],
    pub t0: f64,
    pub t1: f64,
    pub n_elements: usize,
    /// Explicit node times (strictly increasing), or `None` for the uniform mesh.
    pub nodes: Option<&'a [f64]>,
    /// Polynomial degree of the time elements: 1, 2 or 3.
    pub order: usize,
    pub load: Option<CoupledLoad<'a>>,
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

/// Gauss-Legendre points and weights on `[0, 1]` with `q = 1..=4` points (the load points of
/// an element of degree `q - 1` are `t_{e-1} + h_e s_g`).
pub fn gauss_legendre(q: usize) -> Vec<(f64, f64)> {
    let sym: Vec<(f64, f64)> = match q {
        1 => vec![(0.0, 2.0)],
        2 => {
            let a = (1.0f64 / 3.0).sqrt();
            vec![(-a, 1.0), (a, 1.0)]
        }
        3 => {
            let a = (3.0f64 / 5.0).sqrt();
            vec![(-a, 5.0 / 9.0), (0.0, 8.0 / 9.0), (a, 5.0 / 9.0)]
        }
        _ => {
            let a = (3.0 / 7.0 - 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
            let b = (3.0 / 7.0 + 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
            let wa = (18.0 + 30.0f64.sqrt()) / 36.0;
            let wb = (18.0 - 30.0f64.sqrt()) / 36.0;
            vec![(-b, wb), (-a, wa), (a, wa), (b, wb)]
        }
    };
    sym.into_iter()
        .map(|(x, w)| (0.5 * (x + 1.0), 0.5 * w))
        .collect()
}

/// Bubbles `s(1-s)`, `s(1-s)(1-2s)` and their `s`-derivatives.
fn bubbles(s: f64) -> ([f64; 2], [f64; 2]) {
    (
        [s * (1.0 - s), s * (1.0 - s) * (1.0 - 2.0 * s)],
        [1.0 - 2.0 * s, 1.0 - 6.0 * s + 6.0 * s * s],
    )
}

/// What static condensation of the interior nodes of one element of length `h` adds to the
/// linear element: corrections `C_lj = -K_lq K_qq^-1 K_qj` (row-major `d x d`, `l, j` in
/// `{0, 1}`) and `G_l = K_lq K_qq^-1` (row-major `d x (nq d)`) for the condensed load
/// `f_l - G_l f_q`. Empty for linear elements.
#[derive(Debug, Clone)]
struct ElementBlocks {
    h: f64,
    nq: usize,
    corr: [[Vec<f64>; 2]; 2],
    g: [Vec<f64>; 2],
    /// `int phi_q N_m ds` (bubble `q`, linear function `m`), for nodal loads.
    mq: [[f64; 2]; 2],
    /// The `order + 1` Gauss points and weights of a Gauss-point load, with the bubbles there.
    load_points: Vec<(f64, f64, [f64; 2])>,
}

/// Row-major `d x d` products used in the O(n) loops.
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

fn from_row_major(d: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(d, d, v)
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

/// `y += a v` for a row-major `d x c` matrix `a`.
#[inline]
fn add_mat_vec(y: &mut [f64], a: &[f64], v: &[f64], sign: f64) {
    let c = v.len();
    for (i, yi) in y.iter_mut().enumerate() {
        let mut s = 0.0;
        for j in 0..c {
            s += a[i * c + j] * v[j];
        }
        *yi += sign * s;
    }
}

/// One block row in difference form: `S Delta_i - A Delta_{i-1} + R x_i = f_i`, `G = A - S`.
struct DiffRow {
    upper: DMatrix<f64>,
    gap: DMatrix<f64>,
    sum: DMatrix<f64>,
}

impl<'a> CoupledSystem<'a> {
    /// A system on `n_elements` equal linear elements without load.
    pub fn uniform(
        dof: usize,
        (mass, damping, stiffness): (&'a [f64], &'a [f64], &'a [f64]),
        (t0, t1): (f64, f64),
        n_elements: usize,
    ) -> Self {
        CoupledSystem {
            dof,
            mass,
            damping,
            stiffness,
            t0,
            t1,
            n_elements,
            nodes: None,
            order: 1,
            load: None,
        }
    }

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
        if !(1..=3).contains(&self.order) {
            return Err(value_error(
                "order",
                format!("must be 1, 2 or 3, got {}", self.order),
            ));
        }
        let mesh = self.mesh();
        mesh.validate()?;
        if let Some(t) = self.nodes {
            if self.n_elements != t.len() - 1 || self.t0 != t[0] || self.t1 != t[t.len() - 1] {
                return Err(value_error(
                    "nodes",
                    "t_span and n_elements must be the first node, the last node and len(nodes) - 1",
                ));
            }
        }
        if let Some(load) = self.load {
            let (values, points) = match load {
                CoupledLoad::Nodal(v) => (v, self.n_elements + 1),
                CoupledLoad::Gauss(v) => (v, self.n_elements * (self.order + 1)),
            };
            let expected = points.saturating_mul(d);
            if values.len() != expected {
                return Err(CoreError::Shape {
                    argument: "load",
                    expected,
                    got: values.len(),
                });
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(value_error(
                    "load",
                    format!("value {} of point {} is not finite", i % d, i / d),
                ));
            }
        }
        Ok(())
    }

    fn mesh(&self) -> Mesh<'a> {
        match self.nodes {
            Some(t) => Mesh::Nodes(t),
            None => Mesh::Uniform {
                t0: self.t0,
                t1: self.t1,
                n_elements: self.n_elements,
            },
        }
    }

    fn is_uniform(&self) -> bool {
        self.nodes.is_none()
    }

    /// The uniform step (the longest element on explicit nodes).
    fn h(&self) -> f64 {
        match self.nodes {
            None => (self.t1 - self.t0) / self.n_elements as f64,
            Some(t) => t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max),
        }
    }

    /// Length of element `e` (1-based).
    #[inline]
    fn element_length(&self, e: usize) -> f64 {
        self.mesh().element_length(e)
    }

    fn mat(&self, a: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.dof, self.dof, a)
    }

    /// Condensation data of an element of length `h`.
    fn element_blocks(&self, h: f64) -> CoreResult<ElementBlocks> {
        let d = self.dof;
        let nq = self.order - 1;
        let zero = || vec![0.0; d * d];
        let mut mq = [[0.0f64; 2]; 2];
        for (s, w) in gauss_legendre(4) {
            let (phi, _) = bubbles(s);
            for q in 0..nq {
                mq[q][0] += w * phi[q] * (1.0 - s);
                mq[q][1] += w * phi[q] * s;
            }
        }
        let load_points = gauss_legendre(self.order + 1)
            .into_iter()
            .map(|(s, w)| (s, w, bubbles(s).0))
            .collect();
        let mut out = ElementBlocks {
            h,
            nq,
            corr: [[zero(), zero()], [zero(), zero()]],
            g: [Vec::new(), Vec::new()],
            mq,
            load_points,
        };
        if nq == 0 {
            return Ok(out);
        }
        let (m, b, k) = (
            self.mat(self.mass),
            self.mat(self.damping),
            self.mat(self.stiffness),
        );
        let lin = |s: f64| [1.0 - s, s];
        let dlin = [-1.0, 1.0];
        // Scalar integrals, 4-point Gauss (exact for these degrees).
        let mut blq = [[0.0f64; 2]; 2];
        let mut clq = [[0.0f64; 2]; 2];
        let mut bql = [[0.0f64; 2]; 2];
        let mut cql = [[0.0f64; 2]; 2];
        let mut aqq = [[0.0f64; 2]; 2];
        let mut bqq = [[0.0f64; 2]; 2];
        let mut cqq = [[0.0f64; 2]; 2];
        for (s, w) in gauss_legendre(4) {
            let (nl, (phi, dphi)) = (lin(s), bubbles(s));
            for q in 0..nq {
                for l in 0..2 {
                    blq[l][q] -= w * nl[l] * dphi[q];
                    clq[l][q] -= w * h * nl[l] * phi[q];
                    bql[q][l] -= w * phi[q] * dlin[l];
                    cql[q][l] -= w * h * phi[q] * nl[l];
                }
                for p in 0..nq {
                    aqq[q][p] += w * dphi[q] * dphi[p] / h;
                    bqq[q][p] -= w * phi[q] * dphi[p];
                    cqq[q][p] -= w * h * phi[q] * phi[p];
                }
            }
        }
        let mut kqq = DMatrix::<f64>::zeros(nq * d, nq * d);
        let mut kql = [
            DMatrix::<f64>::zeros(nq * d, d),
            DMatrix::<f64>::zeros(nq * d, d),
        ];
        let mut klq = [
            DMatrix::<f64>::zeros(d, nq * d),
            DMatrix::<f64>::zeros(d, nq * d),
        ];
        for q in 0..nq {
            for p in 0..nq {
                let blk = &m * aqq[q][p] + &b * bqq[q][p] + &k * cqq[q][p];
                kqq.view_mut((q * d, p * d), (d, d)).copy_from(&blk);
            }
            for l in 0..2 {
                let up = &b * blq[l][q] + &k * clq[l][q];
                klq[l].view_mut((0, q * d), (d, d)).copy_from(&up);
                let lo = &b * bql[q][l] + &k * cql[q][l];
                kql[l].view_mut((q * d, 0), (d, d)).copy_from(&lo);
            }
        }
        let lu = kqq.transpose().lu();
        if !(pivot_ratio(&lu.u()) > 1e3 * f64::EPSILON) {
            return Err(value_error(
                "n_elements",
                "the interior block of an element of order 2 or 3 is singular: refine the mesh (damping or stiffness too large for the element length)",
            ));
        }
        for l in 0..2 {
            let gt = lu
                .solve(&klq[l].transpose())
                .ok_or_else(|| value_error("n_elements", "the interior block is singular"))?;
            let g = gt.transpose();
            for j in 0..2 {
                out.corr[l][j] = row_major(&(-(&g * &kql[j])));
            }
            out.g[l] = row_major(&g);
        }
        Ok(out)
    }

    /// Condensed loads `(f_0, f_1)` of element `e` (1-based) at its two end nodes.
    fn element_loads(&self, e: usize, el: &ElementBlocks, f0: &mut [f64], f1: &mut [f64]) {
        let d = self.dof;
        let h = el.h;
        f0.fill(0.0);
        f1.fill(0.0);
        let Some(load) = self.load else { return };
        let mut buf = [0.0f64; 16];
        let mut heap = Vec::new();
        let fq: &mut [f64] = if el.nq * d <= buf.len() {
            &mut buf[..el.nq * d]
        } else {
            heap.resize(el.nq * d, 0.0);
            &mut heap
        };
        match load {
            CoupledLoad::Nodal(v) => {
                let (fa, fb) = (&v[(e - 1) * d..e * d], &v[e * d..(e + 1) * d]);
                for i in 0..d {
                    f0[i] = -h * (fa[i] / 3.0 + fb[i] / 6.0);
                    f1[i] = -h * (fa[i] / 6.0 + fb[i] / 3.0);
                }
                if el.nq > 0 {
                    let mq = &el.mq;
                    for q in 0..el.nq {
                        for i in 0..d {
                            fq[q * d + i] = -h * (mq[q][0] * fa[i] + mq[q][1] * fb[i]);
                        }
                    }
                }
            }
            CoupledLoad::Gauss(v) => {
                let pts = &el.load_points;
                let base = (e - 1) * pts.len() * d;
                for (gi, &(s, w, phi)) in pts.iter().enumerate() {
                    let fg = &v[base + gi * d..base + (gi + 1) * d];
                    for i in 0..d {
                        f0[i] -= h * w * (1.0 - s) * fg[i];
                        f1[i] -= h * w * s * fg[i];
                        for q in 0..el.nq {
                            fq[q * d + i] -= h * w * phi[q] * fg[i];
                        }
                    }
                }
            }
        }
        if el.nq > 0 {
            add_mat_vec(f0, &el.g[0], fq, -1.0);
            add_mat_vec(f1, &el.g[1], fq, -1.0);
        }
    }

    /// `S = -(M/h + K h/6) - B/2 + C_01` of the element on the right.
    fn upper_of(&self, er: &ElementBlocks) -> DMatrix<f64> {
        let h = er.h;
        let mut s = -(self.mat(self.mass) / h
            + self.mat(self.stiffness) * (h / 6.0)
            + self.mat(self.damping) * 0.5);
        if er.nq > 0 {
            s += from_row_major(self.dof, &er.corr[0][1]);
        }
        s
    }

    /// `A = -(M/h + K h/6) + B/2 + C_10` of the element on the left.
    fn lower_of(&self, el: &ElementBlocks) -> DMatrix<f64> {
        let h = el.h;
        let mut a = -(self.mat(self.mass) / h + self.mat(self.stiffness) * (h / 6.0))
            + self.mat(self.damping) * 0.5;
        if el.nq > 0 {
            a += from_row_major(self.dof, &el.corr[1][0]);
        }
        a
    }

    /// Interior row between the elements `el` (left) and `er` (right).
    fn diff_row(&self, el: &ElementBlocks, er: &ElementBlocks) -> DiffRow {
        let d = self.dof;
        let (hl, hr) = (el.h, er.h);
        let upper = self.upper_of(er);
        let mut gap = self.mat(self.damping);
        let jump = hl - hr;
        if jump != 0.0 {
            gap += (self.mat(self.mass) / (hl * hr) - self.mat(self.stiffness) / 6.0) * jump;
        }
        let mut sum = -(self.mat(self.stiffness) * (0.5 * (hl + hr)));
        if el.nq > 0 {
            let c = |e: &ElementBlocks, l: usize, j: usize| from_row_major(d, &e.corr[l][j]);
            gap += c(el, 1, 0) - c(er, 0, 1);
            sum += (c(el, 1, 0) + c(el, 1, 1)) + (c(er, 0, 0) + c(er, 0, 1));
        }
        DiffRow { upper, gap, sum }
    }

    /// First row: `S_0 Delta_0 + R_0 x_0 = f_0 - M x'(t1)`; returns `(S_0, R_0)`.
    fn first_row(&self, e1: &ElementBlocks) -> (DMatrix<f64>, DMatrix<f64>) {
        let d = self.dof;
        let mut r = -(self.mat(self.stiffness) * (0.5 * e1.h));
        if e1.nq > 0 {
            r += from_row_major(d, &e1.corr[0][0]) + from_row_major(d, &e1.corr[0][1]);
        }
        (self.upper_of(e1), r)
    }

    /// Second row of element `e`: `-A Delta_{e-1} + R_e x_e = f_1 + M x'(t_e)`; `(A, R_e)`.
    fn end_row(&self, e: &ElementBlocks) -> (DMatrix<f64>, DMatrix<f64>) {
        let d = self.dof;
        let mut r = -(self.mat(self.stiffness) * (0.5 * e.h));
        if e.nq > 0 {
            r += from_row_major(d, &e.corr[1][0]) + from_row_major(d, &e.corr[1][1]);
        }
        (self.lower_of(e), r)
    }

    /// Walk the elements in order, computing the condensation data once per distinct length,
    /// and call `visit(e, element)` for `e = 1..=n`.
    fn for_each_element(
        &self,
        mut visit: impl FnMut(usize, &ElementBlocks) -> CoreResult<()>,
    ) -> CoreResult<()> {
        let mut cur: Option<ElementBlocks> = None;
        for e in 1..=self.n_elements {
            let h = self.element_length(e);
            if cur.as_ref().is_none_or(|c| c.h.to_bits() != h.to_bits()) {
                cur = Some(self.element_blocks(h)?);
            }
            visit(e, cur.as_ref().expect("set above"))?;
        }
        Ok(())
    }

    /// The assembled consistent load `f_i` at every node, row-major `(n + 1) x dof`.
    fn assembled_load(&self) -> CoreResult<Option<Vec<f64>>> {
        if self.load.is_none() {
            return Ok(None);
        }
        let d = self.dof;
        let mut f = try_zeroed((self.n_elements + 1) * d)?;
        let (mut f0, mut f1) = (vec![0.0; d], vec![0.0; d]);
        self.for_each_element(|e, el| {
            self.element_loads(e, el, &mut f0, &mut f1);
            for i in 0..d {
                f[(e - 1) * d + i] += f0[i];
                f[e * d + i] += f1[i];
            }
            Ok(())
        })?;
        Ok(Some(f))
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

/// The difference-form rows prepared for marching: `P`, `Q` shared (uniform mesh) or per row,
/// the load terms `g_i = S_i^-1 f_i`, and the first row of the initial value problem,
/// `Delta_0 = -W_0 v_0 + Q_0 x_0 + g_0`.
struct Stepper {
    d: usize,
    shared: bool,
    /// Shared: `d * d`; per row: `(n + 1) d^2`, row `i` at `i d^2` (rows `1..n`).
    p: Vec<f64>,
    q: Vec<f64>,
    /// `(n + 1) d` when loaded.
    g: Option<Vec<f64>>,
    w0: Vec<f64>,
    q0: Vec<f64>,
}

fn singular_s() -> CoreError {
    value_error(
        "n_elements",
        "the block S = -(M/h + K h/6) - B/2 of the element system is singular: refine the mesh (damping or stiffness too large for the element length)",
    )
}

/// LU of `S` with the pivot check, and `S^-1 X` as row-major.
struct SFactor {
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    inv: Vec<f64>,
}

impl SFactor {
    fn new(s: DMatrix<f64>) -> CoreResult<Self> {
        let lu = s.lu();
        let ratio = pivot_ratio(&lu.u());
        if !(ratio > 1e3 * f64::EPSILON) {
            return Err(singular_s());
        }
        let inv = lu.try_inverse().ok_or_else(singular_s)?;
        Ok(SFactor {
            lu,
            inv: row_major(&inv),
        })
    }
    fn solve(&self, m: &DMatrix<f64>) -> CoreResult<Vec<f64>> {
        self.lu
            .solve(m)
            .map(|x| row_major(&x))
            .ok_or_else(singular_s)
    }
}

impl Stepper {
    fn new(sys: &CoupledSystem) -> CoreResult<Self> {
        let d = sys.dof;
        let n = sys.n_elements;
        let dd = d * d;
        let mut load = sys.assembled_load()?;
        let e1 = sys.element_blocks(sys.element_length(1))?;
        let (s0, r0) = sys.first_row(&e1);
        let f0 = SFactor::new(s0)?;
        let w0 = f0.solve(&sys.mat(sys.mass))?;
        if let Some(f) = load.as_mut() {
            let mut g = vec![0.0; d];
            add_mat_vec(&mut g, &f0.inv, &f[..d], 1.0);
            f[..d].copy_from_slice(&g);
        }
        let shared = sys.is_uniform();
        let (p, q, q0);
        if shared {
            let row = sys.diff_row(&e1, &e1);
            let fs = SFactor::new(row.upper)?;
            if sys.order == 1 {
                // The linear uniform rows: P = S^-1 B, Q = S^-1 K h, Q_0 = Q / 2.
                let h = sys.h();
                p = fs.solve(&sys.mat(sys.damping))?;
                q = fs.solve(&(sys.mat(sys.stiffness) * h))?;
                q0 = q.iter().map(|v| 0.5 * v).collect();
            } else {
                p = fs.solve(&row.gap)?;
                q = fs.solve(&(-row.sum))?;
                q0 = f0.solve(&(-r0))?;
            }
            if let Some(f) = load.as_mut() {
                let mut g = vec![0.0; d];
                for i in 1..n {
                    g.fill(0.0);
                    add_mat_vec(&mut g, &fs.inv, &f[i * d..(i + 1) * d], 1.0);
                    f[i * d..(i + 1) * d].copy_from_slice(&g);
                }
            }
        } else {
            q0 = f0.solve(&(-r0))?;
            let mut pp = try_zeroed((n + 1).saturating_mul(dd))?;
            let mut qq = try_zeroed((n + 1).saturating_mul(dd))?;
            let mut prev: Option<ElementBlocks> = None;
            let mut g = vec![0.0; d];
            // The factor of the previous row and its element lengths: equal lengths reuse it.
            let mut last: Option<(u64, u64, SFactor)> = None;
            sys.for_each_element(|e, er| {
                if let Some(el) = prev.as_ref() {
                    let i = e - 1;
                    let same = matches!(&last, Some((a, b, _)) if *a == el.h.to_bits() && *b == er.h.to_bits());
                    if same {
                        pp.copy_within((i - 1) * dd..i * dd, i * dd);
                        qq.copy_within((i - 1) * dd..i * dd, i * dd);
                    } else {
                        let row = sys.diff_row(el, er);
                        let fs = SFactor::new(row.upper)?;
                        pp[i * dd..(i + 1) * dd].copy_from_slice(&fs.solve(&row.gap)?);
                        qq[i * dd..(i + 1) * dd].copy_from_slice(&fs.solve(&(-row.sum))?);
                        last = Some((el.h.to_bits(), er.h.to_bits(), fs));
                    }
                    if let (Some(f), Some((_, _, fs))) = (load.as_mut(), last.as_ref()) {
                        g.fill(0.0);
                        add_mat_vec(&mut g, &fs.inv, &f[i * d..(i + 1) * d], 1.0);
                        f[i * d..(i + 1) * d].copy_from_slice(&g);
                    }
                }
                if prev.as_ref().is_none_or(|p| p.h.to_bits() != er.h.to_bits()) {
                    prev = Some(er.clone());
                }
                Ok(())
            })?;
            p = pp;
            q = qq;
        }
        Ok(Stepper {
            d,
            shared,
            p,
            q,
            g: load,
            w0,
            q0,
        })
    }

    /// `Delta_0` of the initial value problem.
    fn first_increment(&self, x0: &[f64], v0: &[f64]) -> Vec<f64> {
        let d = self.d;
        (0..d)
            .map(|i| {
                let mut s = 0.0;
                for j in 0..d {
                    s += -self.w0[i * d + j] * v0[j] + self.q0[i * d + j] * x0[j];
                }
                if let Some(g) = &self.g {
                    s += g[i];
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

/// March `steps` rows from `st` (the state at node `row0`, so rows `row0..row0 + steps`); node
/// values after each row go to `out` (row-major, `d` each) when given. `LOAD`: add the load
/// terms `g`; `SHARED`: one `P`, `Q` for every row.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn march<W: Width, const SHARED: bool, const LOAD: bool>(
    w: W,
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    mut out: Option<&mut [f64]>,
) {
    let d = w.get();
    let dd = d * d;
    let (x, delta, inc) = (&mut st.x[..d], &mut st.delta[..d], &mut st.inc[..d]);
    let g: &[f64] = if LOAD {
        stp.g.as_deref().unwrap_or(&[])
    } else {
        &[]
    };
    for s in 0..steps {
        let r = row0 + s;
        let (p, q) = if SHARED {
            (&stp.p[..dd], &stp.q[..dd])
        } else {
            (&stp.p[r * dd..(r + 1) * dd], &stp.q[r * dd..(r + 1) * dd])
        };
        for i in 0..d {
            let mut acc = 0.0;
            for j in 0..d {
                acc += p[i * d + j] * delta[j].value() + q[i * d + j] * x[j].value();
            }
            if LOAD {
                acc += g[r * d + i];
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

fn march_width<W: Width>(
    w: W,
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    out: Option<&mut [f64]>,
    load: bool,
) {
    match (stp.shared, load && stp.g.is_some()) {
        (true, false) => march::<W, true, false>(w, stp, st, row0, steps, out),
        (true, true) => march::<W, true, true>(w, stp, st, row0, steps, out),
        (false, false) => march::<W, false, false>(w, stp, st, row0, steps, out),
        (false, true) => march::<W, false, true>(w, stp, st, row0, steps, out),
    }
}

/// March with (`load = true`) or without the load terms.
fn march_any(
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    out: Option<&mut [f64]>,
    load: bool,
) {
    match stp.d {
        1 => march_width(Fixed::<1>, stp, st, row0, steps, out, load),
        2 => march_width(Fixed::<2>, stp, st, row0, steps, out, load),
        3 => march_width(Fixed::<3>, stp, st, row0, steps, out, load),
        4 => march_width(Fixed::<4>, stp, st, row0, steps, out, load),
        5 => march_width(Fixed::<5>, stp, st, row0, steps, out, load),
        6 => march_width(Fixed::<6>, stp, st, row0, steps, out, load),
        d => march_width(Dynamic(d), stp, st, row0, steps, out, load),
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

fn march_initial(
    sys: &CoupledSystem,
    x0: &[f64],
    v0: &[f64],
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    let d = sys.dof;
    let stp = Stepper::new(sys)?;
    let d0 = stp.first_increment(x0, v0);
    // State at node 0 with the first increment applied below: x_1 = x_0 + Delta_0.
    let mut st = BlockState::new(x0, &d0);
    x[..d].copy_from_slice(x0);
    for i in 0..d {
        st.x[i].add_compensated(st.delta[i]);
        x[d + i] = st.x[i].hi;
    }
    if sys.n_elements > 1 {
        march_any(
            &stp,
            &mut st,
            1,
            sys.n_elements - 1,
            Some(&mut x[2 * d..]),
            true,
        );
    }
    Ok(CoupledReport {
        solver: CoupledSolver::Marching,
        fell_back: false,
        segments: 0,
        min_pivot_ratio: f64::INFINITY,
        scaled_residual: f64::NAN,
    })
}

/// Segmented marching: states `X = (x_j, Delta_{j-1})` at the segment starts, affine maps
/// `X_{k+1} = T_k X_k + c_k` (`T_k` from marching the unit states without load, `c_k` from
/// marching the zero state with it), a banded GEPP system for the two-point conditions.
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
    let rows = StandardRows::new(sys)?;
    let load = sys.assembled_load()?;
    let m = n - 1; // interior unknowns x_1..x_{n-1}
    let mut cs = try_zeroed(m.saturating_mul(d * d))?;
    let mut gs = try_zeroed(m.saturating_mul(d))?;
    let mut c_prev = DMatrix::<f64>::zeros(d, d);
    let mut g_prev = xa.to_vec(); // "x_0"
    let mut min_ratio = f64::INFINITY;
    for i in 1..=m {
        let [a, dg, s] = rows.get(i);
        let dhat = if i == 1 { dg.clone() } else { dg - a * &c_prev };
        let mut r: Vec<f64> = mat_vec(a, &g_prev).iter().map(|v| -v).collect();
        if let Some(f) = &load {
            for j in 0..d {
                r[j] += f[i * d + j];
            }
        }
        if i == m {
            let sx = mat_vec(s, xb);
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
        let c = match lu.solve(s) {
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
    let rows = StandardRows::new(sys)?;
    let load = sys.assembled_load()?;
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::new();
    trip.try_reserve(3 * d * d * (n + 1))
        .map_err(|_| CoreError::Memory {
            bytes: 3 * d * d * (n + 1) * 24,
        })?;
    let mut rhs = try_zeroed(size)?;
    let scale = rows.max_norm();
    // Dirichlet rows scaled like the blocks, so that pivot sizes compare fairly.
    for i in 0..d {
        trip.push(Triplet::new(i, i, scale));
        trip.push(Triplet::new(n * d + i, n * d + i, scale));
        rhs[i] = scale * xa[i];
        rhs[n * d + i] = scale * xb[i];
    }
    for node in 1..n {
        let [a, dg, s] = rows.get(node);
        for p in 0..d {
            let r = node * d + p;
            if let Some(f) = &load {
                rhs[r] = f[r];
            }
            for q in 0..d {
                for (col_node, blk) in [(node - 1, a), (node, dg), (node + 1, s)] {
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
pub fn scaled_residual(sys: &CoupledSystem, xa: &[f64], xb: &[f64], x: &[f64]) -> CoreResult<f64> {
    let d = sys.dof;
    let n = sys.n_elements;
    let rows = StandardRows::new(sys)?;
    let load = sys.assembled_load()?;
    let norm_a = rows.norm_sum().max(1.0);
    let mut norm_x = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut res = 0.0f64;
    for i in 0..d {
        res = res
            .max((x[i] - xa[i]).abs())
            .max((x[n * d + i] - xb[i]).abs());
    }
    for node in 1..n {
        let [a, dg, s] = rows.get(node);
        for p in 0..d {
            let mut r = load.as_ref().map_or(0.0, |f| -f[node * d + p]);
            for q in 0..d {
                r += a[(p, q)] * x[(node - 1) * d + q]
                    + dg[(p, q)] * x[node * d + q]
                    + s[(p, q)] * x[(node + 1) * d + q];
            }
            res = res.max(r.abs());
        }
    }
    if let Some(f) = &load {
        // ||b|| joins ||A|| ||x|| in the scale, as in LAPACK's backward error.
        let nb = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        norm_x = norm_x.max(nb / norm_a);
    }
    if norm_x == 0.0 {
        return Ok(if res == 0.0 { 0.0 } else { f64::INFINITY });
    }
    Ok(res / (norm_a * norm_x * f64::EPSILON))
}

/// The standard-form blocks `(A_i, D_i, S_i)` of the interior rows: one set on a uniform mesh,
/// one per row on explicit nodes.
enum StandardRows {
    Shared([DMatrix<f64>; 3]),
    PerRow(Vec<[DMatrix<f64>; 3]>),
}

impl StandardRows {
    fn new(sys: &CoupledSystem) -> CoreResult<Self> {
        if sys.is_uniform() {
            let h = sys.h();
            if sys.order == 1 {
                let m = sys.mat(sys.mass);
                let k = sys.mat(sys.stiffness);
                // D = 2M/h - 2Kh/3.
                let dg = &m * (2.0 / h) - &k * (2.0 * h / 3.0);
                let el = sys.element_blocks(h)?;
                return Ok(StandardRows::Shared([
                    sys.lower_of(&el),
                    dg,
                    sys.upper_of(&el),
                ]));
            }
            let el = sys.element_blocks(h)?;
            return Ok(StandardRows::Shared(Self::blocks(sys, &el, &el)));
        }
        let mut out = Vec::new();
        out.try_reserve(sys.n_elements)
            .map_err(|_| CoreError::Memory {
                bytes: sys.n_elements * 3 * sys.dof * sys.dof * 8,
            })?;
        let mut prev: Option<ElementBlocks> = None;
        sys.for_each_element(|_, er| {
            if let Some(el) = prev.as_ref() {
                out.push(Self::blocks(sys, el, er));
            }
            prev = Some(er.clone());
            Ok(())
        })?;
        Ok(StandardRows::PerRow(out))
    }

    fn blocks(sys: &CoupledSystem, el: &ElementBlocks, er: &ElementBlocks) -> [DMatrix<f64>; 3] {
        let a = sys.lower_of(el);
        let s = sys.upper_of(er);
        let sum = sys.diff_row(el, er).sum;
        let dg = &sum - &a - &s;
        [a, dg, s]
    }

    /// Blocks of interior row `i` (1-based).
    fn get(&self, i: usize) -> &[DMatrix<f64>; 3] {
        match self {
            StandardRows::Shared(b) => b,
            StandardRows::PerRow(v) => &v[i - 1],
        }
    }

    fn max_norm(&self) -> f64 {
        let all: Box<dyn Iterator<Item = &[DMatrix<f64>; 3]>> = match self {
            StandardRows::Shared(b) => Box::new(std::iter::once(b)),
            StandardRows::PerRow(v) => Box::new(v.iter()),
        };
        let m = all
            .flat_map(|b| b.iter())
            .map(inf_norm)
            .fold(0.0f64, f64::max);
        if m > 0.0 {
            m
        } else {
            1.0
        }
    }

    /// `max_i (||A_i|| + ||D_i|| + ||S_i||)`.
    fn norm_sum(&self) -> f64 {
        let all: Box<dyn Iterator<Item = &[DMatrix<f64>; 3]>> = match self {
            StandardRows::Shared(b) => Box::new(std::iter::once(b)),
            StandardRows::PerRow(v) => Box::new(v.iter()),
        };
        all.map(|b| inf_norm(&b[0]) + inf_norm(&b[1]) + inf_norm(&b[2]))
            .fold(0.0f64, f64::max)
    }
}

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
        CoupledSystem::uniform(d, (m, b, k), (0.0, t1), n)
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

    /// The 1-DOF coupled solve with a load, order 2/3 and explicit nodes against the scalar
    /// core (an independent implementation of the same elements).
    #[test]
    fn one_dof_loaded_orders_and_nodes_match_scalar_core() {
        use crate::modal_solver::{solve_modal, Conditions, SolveOptions};
        use crate::{Mesh, ModalCoefficients, ModalSystem};
        let (m, c, k) = ([2.0], [0.3], [5.0]);
        let n = 300;
        let nodes: Vec<f64> = (0..=n)
            .map(|i| {
                let s = i as f64 / n as f64;
                3.0 * (s + 0.05 * (6.0 * s).sin() * (1.0 - s) * s)
            })
            .collect();
        let f: Vec<f64> = nodes.iter().map(|t| (2.0 * t).cos() + 0.5 * t).collect();
        for order in 1..=3 {
            for explicit in [false, true] {
                let mut s = sys(&m, &c, &k, 1, 3.0, n);
                s.order = order;
                s.load = Some(CoupledLoad::Nodal(&f));
                let mesh = if explicit {
                    s.nodes = Some(&nodes);
                    Mesh::Nodes(&nodes)
                } else {
                    Mesh::Uniform {
                        t0: 0.0,
                        t1: 3.0,
                        n_elements: n,
                    }
                };
                let coef = ModalCoefficients {
                    mass: 2.0,
                    damping: 0.3,
                    stiffness: 5.0,
                };
                let ms = ModalSystem::new(coef, mesh, Some(&f))
                    .unwrap()
                    .with_order(order)
                    .unwrap();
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
                let r = solve_modal(
                    &ms,
                    Conditions::Initial {
                        value: 1.0,
                        rate: 0.5,
                    },
                    &SolveOptions::default(),
                )
                .unwrap();
                let tag = format!("order {order} nodes {explicit}");
                assert!(
                    max_diff(&x, &r.eta) < 1e-12,
                    "{tag} {}",
                    max_diff(&x, &r.eta)
                );
                let bnd = CoupledConditions::Boundary {
                    start: &[1.0],
                    end: &[-0.5],
                };
                let rb = solve_modal(
                    &ms,
                    Conditions::Boundary {
                        start: 1.0,
                        end: -0.5,
                    },
                    &SolveOptions::default(),
                )
                .unwrap();
                for method in [
                    CoupledMethod::Shooting,
                    CoupledMethod::BlockThomas,
                    CoupledMethod::SparseLu,
                ] {
                    let (xs, rep) = solve_coupled(&s, bnd, method, true).unwrap();
                    assert!(
                        max_diff(&xs, &rb.eta) < 1e-11,
                        "{tag} {method:?} {}",
                        max_diff(&xs, &rb.eta)
                    );
                    assert!(rep.scaled_residual < 50.0, "{tag} {method:?}");
                }
                // Flux velocities against the scalar core's.
                let mut v = vec![0.0; n + 1];
                recover_rates(&s, bnd, CoupledRates::Flux, &rb.eta, None, &mut v, None).unwrap();
                let opts = SolveOptions {
                    derivatives: crate::modal_solver::Derivatives::Flux,
                    ..SolveOptions::default()
                };
                let rv = solve_modal(
                    &ms,
                    Conditions::Boundary {
                        start: 1.0,
                        end: -0.5,
                    },
                    &opts,
                )
                .unwrap();
                let vs = rv.eta_dot.unwrap();
                assert!(max_diff(&v, &vs) < 1e-10, "{tag} {}", max_diff(&v, &vs));
            }
        }
    }

    #[test]
    fn gauss_load_of_a_linear_force_equals_the_nodal_load() {
        let n = 50;
        let t: Vec<f64> = (0..=n).map(|i| 2.0 * i as f64 / n as f64).collect();
        let force = |t: f64| [3.0 + t, -2.0 * t];
        let nodal: Vec<f64> = t.iter().flat_map(|&ti| force(ti)).collect();
        for order in 1..=3 {
            let pts = gauss_legendre(order + 1);
            let mut gauss = Vec::new();
            for e in 0..n {
                for &(s, _) in &pts {
                    gauss.extend(force(t[e] + (t[e + 1] - t[e]) * s));
                }
            }
            let mut a = sys(&M2, &B2, &K2, 2, 2.0, n);
            a.order = order;
            let mut b = a;
            a.load = Some(CoupledLoad::Nodal(&nodal));
            b.load = Some(CoupledLoad::Gauss(&gauss));
            let cond = CoupledConditions::Initial {
                value: &[0.0, 0.0],
                rate: &[0.0, 0.0],
            };
            let (xa, _) = solve_coupled(&a, cond, CoupledMethod::Auto, false).unwrap();
            let (xb, _) = solve_coupled(&b, cond, CoupledMethod::Auto, false).unwrap();
            let scale = xa.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(max_diff(&xa, &xb) < 1e-13 * scale, "{order}");
            let short = vec![0.0; 3];
            b.load = Some(CoupledLoad::Gauss(&short));
            assert!(matches!(
                solve_coupled(&b, cond, CoupledMethod::Auto, false),
                Err(CoreError::Shape {
                    argument: "load",
                    ..
                })
            ));
        }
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
