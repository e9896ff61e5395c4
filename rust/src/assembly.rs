//! Element matrices (paper Eq. 8) and the rows of the global tridiagonal system (Eq. 9) for one
//! modal equation `m eta'' + c eta' + k eta = F(t)`, on uniform or non-uniform time meshes.
//!
//! The element matrix of linear time elements is
//!
//! ```text
//! k_e = m/h [[1, -1], [-1, 1]] - c [[-1/2, 1/2], [-1/2, 1/2]] - k h [[1/3, 1/6], [1/6, 1/3]]
//! ```
//!
//! Assembled, interior row `i` reads `A eta_{i-1} + D eta_i + S eta_{i+1} = f_i`. Forming the
//! diagonal `D = 2m/h - 2kh/3` in floating point throws away `k` once `k h^2 / m` nears the
//! rounding unit, and forming `A` and `S` separately throws away `c` (it lives in `A - S`). So the
//! rows are kept in *difference form*: with `Delta_i = eta_{i+1} - eta_i`,
//!
//! ```text
//! S Delta_i - A Delta_{i-1} + r eta_i = f_i,      r = A + D + S = -k (h_l + h_r) / 2,
//! ```
//!
//! and every row carries `g = A - S` computed from `c` and the mesh, never by subtracting the two
//! rounded numbers. The solvers in [`crate::modal_solver`] only combine these quantities.

use crate::error::{value_error, CoreError, CoreResult};

/// Coefficients of one modal equation `mass eta'' + damping eta' + stiffness eta = F`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalCoefficients {
    pub mass: f64,
    pub damping: f64,
    pub stiffness: f64,
}

impl ModalCoefficients {
    pub fn validate(&self) -> CoreResult<()> {
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(value_error(
                "mass",
                format!("must be finite and > 0, got {}", self.mass),
            ));
        }
        if !self.damping.is_finite() {
            return Err(value_error("damping", "must be finite"));
        }
        if !self.stiffness.is_finite() {
            return Err(value_error("stiffness", "must be finite"));
        }
        Ok(())
    }
}

/// The time mesh: `n` equal elements on `[t1, t2]`, or explicit node times.
#[derive(Debug, Clone, Copy)]
pub enum Mesh<'a> {
    Uniform { t1: f64, t2: f64, n_elements: usize },
    Nodes(&'a [f64]),
}

impl<'a> Mesh<'a> {
    pub fn n_elements(&self) -> usize {
        match self {
            Mesh::Uniform { n_elements, .. } => *n_elements,
            Mesh::Nodes(t) => t.len().saturating_sub(1),
        }
    }

    pub fn n_nodes(&self) -> usize {
        self.n_elements() + 1
    }

    /// Time of node `i`.
    #[inline]
    pub fn node(&self, i: usize) -> f64 {
        match self {
            Mesh::Uniform {
                t1, t2, n_elements, ..
            } => {
                if i == *n_elements {
                    *t2
                } else {
                    t1 + (t2 - t1) * (i as f64 / *n_elements as f64)
                }
            }
            Mesh::Nodes(t) => t[i],
        }
    }

    /// `out[j] = self.node(first + j)`: the same arithmetic (the index as f64, one correctly
    /// rounded division per node), in groups of 8 that vectorise.
    pub fn nodes_into(&self, first: usize, out: &mut [f64]) {
        let (t1, t2, n) = match self {
            Mesh::Nodes(t) => {
                out.copy_from_slice(&t[first..first + out.len()]);
                return;
            }
            Mesh::Uniform {
                t1, t2, n_elements, ..
            } => (*t1, *t2, *n_elements),
        };
        const STEPS: [f64; 8] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let (span, nf) = (t2 - t1, n as f64);
        let mut groups = out.chunks_exact_mut(8);
        let mut i = first;
        for g in &mut groups {
            // i + j < 2^53: the sum of two exact integers is the index as f64
            let base = i as f64;
            for (v, s) in g.iter_mut().zip(STEPS) {
                *v = t1 + span * ((base + s) / nf);
            }
            i += 8;
        }
        for v in groups.into_remainder() {
            *v = t1 + span * (i as f64 / nf);
            i += 1;
        }
        if (first..first + out.len()).contains(&n) {
            out[n - first] = t2;
        }
    }

    /// Length of element `e` (1-based: element `e` joins nodes `e - 1` and `e`).
    #[inline]
    pub fn element_length(&self, e: usize) -> f64 {
        match self {
            Mesh::Uniform {
                t1, t2, n_elements, ..
            } => (t2 - t1) / *n_elements as f64,
            Mesh::Nodes(t) => t[e] - t[e - 1],
        }
    }

    /// `h_e - h_{e+1}`, exact zero on a uniform mesh.
    #[inline]
    fn length_jump(&self, e: usize) -> f64 {
        match self {
            Mesh::Uniform { .. } => 0.0,
            Mesh::Nodes(t) => (t[e] - t[e - 1]) - (t[e + 1] - t[e]),
        }
    }

    pub fn horizon(&self) -> f64 {
        self.node(self.n_elements()) - self.node(0)
    }

    pub fn validate(&self) -> CoreResult<()> {
        match self {
            Mesh::Uniform { t1, t2, n_elements } => {
                if !(t1.is_finite() && t2.is_finite()) {
                    return Err(value_error("t_span", "must be finite"));
                }
                if !(t2 > t1) {
                    return Err(value_error(
                        "t_span",
                        format!("must satisfy t1 < t2, got ({t1}, {t2})"),
                    ));
                }
                if *n_elements == 0 {
                    return Err(value_error("n_elements", "must be >= 1"));
                }
                let h = (t2 - t1) / *n_elements as f64;
                // Nodes closer than a few ulps of the end times cannot be told apart.
                if !(h > 4.0 * f64::EPSILON * t1.abs().max(t2.abs())) || !(h > 0.0) {
                    return Err(value_error(
                        "n_elements",
                        format!("{n_elements} elements are too many to resolve in float64 on ({t1}, {t2})"),
                    ));
                }
                Ok(())
            }
            Mesh::Nodes(t) => {
                if t.len() < 2 {
                    return Err(CoreError::Shape {
                        argument: "nodes",
                        expected: 2,
                        got: t.len(),
                    });
                }
                for (i, w) in t.windows(2).enumerate() {
                    if !(w[0].is_finite() && w[1].is_finite()) {
                        return Err(value_error("nodes", format!("entry {i} is not finite")));
                    }
                    if !(w[1] > w[0]) {
                        return Err(value_error(
                            "nodes",
                            format!("must be strictly increasing (entries {i} and {})", i + 1),
                        ));
                    }
                }
                Ok(())
            }
        }
    }
}

/// The element matrix of paper Eq. 8 (Table 2's damping sign corrected).
pub fn element_matrix(coef: &ModalCoefficients, h: f64) -> [[f64; 2]; 2] {
    let (m, c, k) = (coef.mass, coef.damping, coef.stiffness);
    [
        [
            m / h + c / 2.0 - k * h / 3.0,
            -m / h - c / 2.0 - k * h / 6.0,
        ],
        [
            -m / h + c / 2.0 - k * h / 6.0,
            m / h - c / 2.0 - k * h / 3.0,
        ],
    ]
}

/// One row of the global system in difference form (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// `A`, the coefficient of `eta_{i-1}`.
    pub lower: f64,
    /// `S`, the coefficient of `eta_{i+1}`.
    pub upper: f64,
    /// `g = A - S`, computed from the damping and the mesh without cancellation.
    pub gap: f64,
    /// `r = A + D + S`, the row sum.
    pub sum: f64,
    /// The consistent load `f_i = -integral(F N_i)`.
    pub load: f64,
}

/// What static condensation of the interior nodes adds to the linear element (module docs of
/// [`condensed_element`]): `correction` to the element matrix, the weights `w` of the
/// condensed load from nodal values, `f_l = -h sum_m w[l][m] F_m`, and the weights `W` of the
/// condensed load from values at the element's Gauss points, `f_l = -h sum_g W[l][g] F(s_g)`
/// (`order + 1` points, [`gauss_points`]; unused entries zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condensed {
    pub correction: [[f64; 2]; 2],
    pub load_weights: [[f64; 2]; 2],
    pub gauss_weights: [[f64; 4]; 2],
}

impl Condensed {
    /// `sum_g W[node][g] F(s_g)` over an element's Gauss-point values, in order from `g = 0`.
    #[inline(always)]
    fn gauss_moment(&self, node: usize, values: &[f64]) -> f64 {
        let mut m = 0.0;
        for (w, v) in self.gauss_weights[node].iter().zip(values) {
            m += w * v;
        }
        m
    }
    /// `w[node][0] F_a + w[node][1] F_b` of an element's nodal values `F_a`, `F_b`.
    #[inline(always)]
    fn nodal_moment(&self, node: usize, fa: f64, fb: f64) -> f64 {
        let w = &self.load_weights[node];
        w[0] * fa + w[1] * fb
    }
}

/// Two-point Gauss-Legendre nodes on [0, 1]: `1/2 -+ 1/(2 sqrt 3)`.
const G2_LO: f64 = 0.211_324_865_405_187_1;
const G2_HI: f64 = 0.788_675_134_594_812_9;

const LINEAR: Condensed = Condensed {
    correction: [[0.0; 2]; 2],
    load_weights: [[1.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 3.0]],
    // w_g N_l(s_g) with w_g = 1/2, N_0 = 1 - s, N_1 = s.
    gauss_weights: [
        [0.5 * G2_HI, 0.5 * G2_LO, 0.0, 0.0],
        [0.5 * G2_LO, 0.5 * G2_HI, 0.0, 0.0],
    ],
};

/// Number of Gauss-Legendre points per element of the Gauss-point load form: `order + 1`,
/// exact for loads of polynomial degree up to `order + 1` against the element's basis.
pub fn gauss_points_per_element(order: usize) -> usize {
    order + 1
}

/// The `q`-point Gauss-Legendre rule on [0, 1] (q = 2, 3, 4): nodes in increasing order and
/// weights (summing to 1). Element `e` of length `h` starting at `t_e` has its points at
/// `t_e + h s_g`.
pub fn gauss_points(q: usize) -> ([f64; 4], [f64; 4]) {
    let map = |x: [f64; 4], w: [f64; 4]| (x.map(|x| 0.5 * (x + 1.0)), w.map(|w| 0.5 * w));
    match q {
        2 => {
            let a = 1.0 / 3.0f64.sqrt();
            map([-a, a, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0])
        }
        3 => {
            let a = (3.0f64 / 5.0).sqrt();
            map([-a, 0.0, a, 0.0], [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0, 0.0])
        }
        _ => {
            let a = (3.0 / 7.0 - 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
            let b = (3.0 / 7.0 + 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
            let wa = (18.0 + 30.0f64.sqrt()) / 36.0;
            let wb = (18.0 - 30.0f64.sqrt()) / 36.0;
            map([-b, -a, a, b], [wb, wa, wa, wb])
        }
    }
}

/// Element of degree `order` (1, 2 or 3) on a length `h`, its interior nodes condensed.
///
/// In the hierarchical basis (the two linear functions plus bubbles `s(1-s)` and
/// `s(1-s)(1-2s)`, which vanish at the element ends) the mass term `m/h int N_l' phi_q'` between
/// the linear functions and the bubbles is zero, so condensation adds to the linear element only
/// `C = -K_lq K_qq^-1 K_ql`, built from the damping and stiffness terms: a small matrix
/// (O(h (c + k h)^2 / m)) computed to full relative accuracy, never a difference of large
/// numbers. Integrals by 4-point Gauss-Legendre quadrature (exact for these degrees).
pub fn condensed_element(coef: &ModalCoefficients, h: f64, order: usize) -> Condensed {
    if order <= 1 {
        return LINEAR;
    }
    let (m, c, k) = (coef.mass, coef.damping, coef.stiffness);
    // Gauss-Legendre on [0, 1].
    let a = (3.0 / 7.0 - 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
    let b = (3.0 / 7.0 + 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
    let wa = (18.0 + 30.0f64.sqrt()) / 36.0;
    let wb = (18.0 - 30.0f64.sqrt()) / 36.0;
    let pts = [(-b, wb), (-a, wa), (a, wa), (b, wb)].map(|(x, w)| (0.5 * (x + 1.0), 0.5 * w));
    let nq = order - 1;
    // Linear functions, bubbles and their s-derivatives.
    let lin = |s: f64| [1.0 - s, s];
    let dlin = [-1.0, 1.0];
    let bub = |s: f64| [s * (1.0 - s), s * (1.0 - s) * (1.0 - 2.0 * s)];
    let dbub = |s: f64| [1.0 - 2.0 * s, 1.0 - 6.0 * s + 6.0 * s * s];
    let mut klq = [[0.0f64; 2]; 2]; // [l][q]
    let mut kql = [[0.0f64; 2]; 2]; // [q][l]
    let mut kqq = [[0.0f64; 2]; 2];
    let mut mql = [[0.0f64; 2]; 2]; // int phi_q N_l
    for &(s, w) in &pts {
        let (nl, phi, dphi) = (lin(s), bub(s), dbub(s));
        for q in 0..nq {
            for l in 0..2 {
                // K_ij = m/h int N_i' N_j' - c int N_i N_j' - k h int N_i N_j
                klq[l][q] += w * (-c * nl[l] * dphi[q] - k * h * nl[l] * phi[q]);
                kql[q][l] += w * (-c * phi[q] * dlin[l] - k * h * phi[q] * nl[l]);
                mql[q][l] += w * phi[q] * nl[l];
            }
            for p in 0..nq {
                kqq[q][p] += w
                    * (m / h * dphi[q] * dphi[p] - c * phi[q] * dphi[p] - k * h * phi[q] * phi[p]);
            }
        }
    }
    // G = K_lq K_qq^-1 (2 x nq).
    let mut g = [[0.0f64; 2]; 2];
    if nq == 1 {
        for l in 0..2 {
            g[l][0] = klq[l][0] / kqq[0][0];
        }
    } else {
        let det = kqq[0][0] * kqq[1][1] - kqq[0][1] * kqq[1][0];
        let inv = [
            [kqq[1][1] / det, -kqq[0][1] / det],
            [-kqq[1][0] / det, kqq[0][0] / det],
        ];
        for l in 0..2 {
            for q in 0..2 {
                g[l][q] = klq[l][0] * inv[0][q] + klq[l][1] * inv[1][q];
            }
        }
    }
    let mut out = LINEAR;
    for l in 0..2 {
        for j in 0..2 {
            let mut cc = 0.0;
            let mut ww = 0.0;
            for q in 0..nq {
                cc -= g[l][q] * kql[q][j];
                ww -= g[l][q] * mql[q][j];
            }
            out.correction[l][j] = cc;
            out.load_weights[l][j] += ww;
        }
    }
    // Gauss-point load: the end-node moments int N_l F minus the interior moments int phi_q F
    // that condensation folds into the end rows, each by the (order + 1)-point rule.
    let (gs, gw) = gauss_points(gauss_points_per_element(order));
    out.gauss_weights = [[0.0; 4]; 2];
    for i in 0..gauss_points_per_element(order) {
        let (nl, phi) = (lin(gs[i]), bub(gs[i]));
        for l in 0..2 {
            let mut v = nl[l];
            for q in 0..nq {
                v -= g[l][q] * phi[q];
            }
            out.gauss_weights[l][i] = gw[i] * v;
        }
    }
    out
}

impl Row {
    /// The row seen with time reversed (node order flipped): lower and upper trade places, the
    /// damping changes sign.
    #[inline(always)]
    pub fn reversed(self) -> Row {
        Row {
            lower: self.upper,
            upper: self.lower,
            gap: -self.gap,
            sum: self.sum,
            load: self.load,
        }
    }
}

/// A load formed where it is read from `w` inputs shared by many systems (the ground input's
/// `z`, `z'` of a forced run, for every mode): `sum_k weights[k] u_k`, each sum from 0 over `k`
/// in order, one product at a time (as `superpose_planes` forms it), at the Gauss points of
/// every element (`gauss`: `w` arrays, element-major) and, for the accelerations, at the nodes
/// (`nodal`: `w` arrays of one value per node).
#[derive(Debug, Clone, Copy)]
pub struct LoadInputs<'a> {
    pub gauss: &'a [&'a [f64]],
    pub nodal: Option<&'a [&'a [f64]]>,
    pub weights: &'a [f64],
}

/// The weighted sum of `inputs` at `i`.
#[inline(always)]
fn weighted(inputs: &[&[f64]], weights: &[f64], i: usize) -> f64 {
    let mut v = 0.0;
    for (u, w) in inputs.iter().zip(weights) {
        v += w * u[i];
    }
    v
}

/// The error of a non-finite Gauss-point input: value `i` of input `j`, `q` points per element
/// (the modal and the coupled solves name it alike).
pub(crate) fn non_finite_gauss_input(j: usize, i: usize, q: usize) -> CoreError {
    value_error(
        "load",
        format!(
            "input {j} at Gauss point {} of element {} is not finite",
            i % q,
            i / q
        ),
    )
}

/// The first non-finite value of `inputs` as (input, index), scanned in parallel.
fn first_not_finite_input(inputs: &[&[f64]]) -> Option<(usize, usize)> {
    inputs
        .iter()
        .enumerate()
        .find_map(|(j, u)| crate::passes::first_not_finite(u).map(|i| (j, i)))
}

/// The load at the nodes, as the accelerations read it: given values, or formed from inputs.
#[derive(Debug, Clone, Copy)]
pub enum NodalLoad<'a> {
    Values(&'a [f64]),
    Inputs(&'a [&'a [f64]], &'a [f64]),
}

impl NodalLoad<'_> {
    /// The load at node `i`.
    #[inline(always)]
    pub fn at(&self, i: usize) -> f64 {
        match self {
            NodalLoad::Values(f) => f[i],
            NodalLoad::Inputs(u, w) => weighted(u, w, i),
        }
    }
    /// `out[s] = self.at(i0 + s)`: the inputs' weighted sums in one pass over each input's
    /// contiguous values, in [`weighted`]'s order (the same values).
    #[inline(always)]
    pub fn run(&self, i0: usize, out: &mut [f64]) {
        match self {
            NodalLoad::Values(f) => out.copy_from_slice(&f[i0..i0 + out.len()]),
            NodalLoad::Inputs(u, w) => {
                let len = out.len();
                out.fill(0.0);
                for (u, &w) in u.iter().zip(w.iter()) {
                    for (o, &x) in out.iter_mut().zip(&u[i0..i0 + len]) {
                        *o += w * x;
                    }
                }
            }
        }
    }
}

/// Rows per block of the load runs formed from inputs ([`UniformLoads::run`]).
const RUN_BLOCK: usize = 128;

/// Where the loads of a uniform mesh come from.
#[derive(Clone, Copy)]
enum LoadSource<'a> {
    /// Values at the Gauss points, `q` per element.
    Gauss(&'a [f64], usize),
    /// Values at the Gauss points formed from inputs, `q` per element.
    GaussInputs(&'a [&'a [f64]], &'a [f64], usize),
    /// Nodal values.
    Nodal(&'a [f64]),
}

/// The interior-row loads of a uniform mesh ([`ModalSystem::interior_load`]: the same
/// arithmetic, so the same values), for marches that read them row by row.
#[derive(Clone, Copy)]
pub struct UniformLoads<'a> {
    h: f64,
    cd: Condensed,
    source: LoadSource<'a>,
}

impl UniformLoads<'_> {
    /// `out[s] = self.row(i0 + s)`, or `self.row(i0 - s)` when `reversed`: the loads of a run
    /// of consecutive rows, the rule's size fixed for the loop.
    #[inline(always)]
    pub fn run(&self, i0: usize, reversed: bool, out: &mut [f64]) {
        match self.source {
            LoadSource::Gauss(g, 2) => self.gauss_run::<2>(g, i0, reversed, out),
            LoadSource::Gauss(g, 3) => self.gauss_run::<3>(g, i0, reversed, out),
            LoadSource::Gauss(g, 4) => self.gauss_run::<4>(g, i0, reversed, out),
            LoadSource::GaussInputs(u, w, 2) => self.inputs_run::<2>(u, w, i0, reversed, out),
            LoadSource::GaussInputs(u, w, 3) => self.inputs_run::<3>(u, w, i0, reversed, out),
            LoadSource::GaussInputs(u, w, 4) => self.inputs_run::<4>(u, w, i0, reversed, out),
            _ => {
                for (s, o) in out.iter_mut().enumerate() {
                    *o = self.row(if reversed { i0 - s } else { i0 + s });
                }
            }
        }
    }

    /// [`Self::run`] with `Q` Gauss points per element: [`Self::row`]'s sums, in its order.
    #[inline(always)]
    fn gauss_run<const Q: usize>(&self, g: &[f64], i0: usize, reversed: bool, out: &mut [f64]) {
        let (h, cd) = (self.h, &self.cd);
        for (s, o) in out.iter_mut().enumerate() {
            let i = if reversed { i0 - s } else { i0 + s };
            let (left, right) = g[(i - 1) * Q..(i + 1) * Q].split_at(Q);
            *o = -h * cd.gauss_moment(1, left) + -h * cd.gauss_moment(0, right);
        }
    }

    /// [`Self::run`] from inputs, `Q` Gauss points per element, in blocks of [`RUN_BLOCK`]
    /// rows: the Gauss-point values of the block's elements formed as [`LoadInputs`] says, in
    /// one pass over each input's contiguous values, point by point (`g[p][e]`), then
    /// [`Self::row`]'s moments of each row's two elements, row after row in vectors. The sums
    /// and products of [`Self::row`], in its order: the same values.
    #[inline(always)]
    fn inputs_run<const Q: usize>(
        &self,
        inputs: &[&[f64]],
        weights: &[f64],
        i0: usize,
        reversed: bool,
        out: &mut [f64],
    ) {
        let (h, cd) = (self.h, &self.cd);
        let (w0, w1) = (&cd.gauss_weights[0], &cd.gauss_weights[1]);
        let mut g = [[0.0f64; RUN_BLOCK + 1]; Q];
        let mut rows = [0.0f64; RUN_BLOCK];
        for (b, block) in out.chunks_mut(RUN_BLOCK).enumerate() {
            let len = block.len();
            let start = b * RUN_BLOCK;
            // The block's rows are lo..lo + len; they read elements lo - 1 ..= lo + len - 1.
            let lo = if reversed {
                i0 - start - (len - 1)
            } else {
                i0 + start
            };
            let span = (lo - 1) * Q..(lo + len) * Q;
            for (k, (u, &w)) in inputs.iter().zip(weights).enumerate() {
                for (e, xe) in u[span.clone()].chunks_exact(Q).enumerate() {
                    for p in 0..Q {
                        // from 0, as weighted() sums
                        g[p][e] = if k == 0 { 0.0 } else { g[p][e] } + w * xe[p];
                    }
                }
            }
            // Row r (from lo) reads elements r and r + 1 of the block: gauss_moment(1, .) of
            // the first and gauss_moment(0, .) of the second, each summed from 0 in point order.
            let rows = &mut rows[..len];
            for (r, o) in rows.iter_mut().enumerate() {
                let (mut m1, mut m0) = (0.0f64, 0.0f64);
                for p in 0..Q {
                    m1 += w1[p] * g[p][r];
                }
                for p in 0..Q {
                    m0 += w0[p] * g[p][r + 1];
                }
                *o = -h * m1 + -h * m0;
            }
            if reversed {
                block
                    .iter_mut()
                    .zip(rows.iter().rev())
                    .for_each(|(o, &x)| *o = x);
            } else {
                block.copy_from_slice(rows);
            }
        }
    }

    /// The load of interior row `i` (1 <= i <= n_elements - 1).
    #[inline(always)]
    pub fn row(&self, i: usize) -> f64 {
        let (h, cd) = (self.h, &self.cd);
        match self.source {
            // Element i's second-node load, then element i + 1's first-node load.
            LoadSource::Gauss(g, q) => {
                -h * cd.gauss_moment(1, &g[(i - 1) * q..i * q])
                    + -h * cd.gauss_moment(0, &g[i * q..(i + 1) * q])
            }
            LoadSource::GaussInputs(u, w, q) => {
                let mut g = [0.0; 8];
                for (p, gp) in g[..2 * q].iter_mut().enumerate() {
                    *gp = weighted(u, w, (i - 1) * q + p);
                }
                -h * cd.gauss_moment(1, &g[..q]) + -h * cd.gauss_moment(0, &g[q..2 * q])
            }
            LoadSource::Nodal(f) => {
                -h * cd.nodal_moment(1, f[i - 1], f[i]) + -h * cd.nodal_moment(0, f[i], f[i + 1])
            }
        }
    }
}

/// One modal equation on a mesh, with an optional load: nodal values `F(t_i)` (linear
/// between nodes), or values at the Gauss points of every element ([`Self::with_gauss_load`]).
#[derive(Debug, Clone, Copy)]
pub struct ModalSystem<'a> {
    pub coef: ModalCoefficients,
    pub mesh: Mesh<'a>,
    /// Nodal values of the load: the consistent load vector when `load_gauss` is absent, and
    /// the load in the acceleration recovered from the equation.
    pub load: Option<&'a [f64]>,
    /// Values at the `order + 1` Gauss-Legendre points of every element, element-major
    /// (`n_elements * (order + 1)`): integrated exactly by that rule against the basis.
    pub load_gauss: Option<&'a [f64]>,
    /// Polynomial degree of the time elements (1 = the paper's linear elements).
    pub order: usize,
    /// Condensation data of the (uniform) element; per element on non-uniform meshes.
    uniform: Condensed,
    /// Whether the load's finiteness is left to the solve ([`Self::deferring_load_check`]).
    load_check_deferred: bool,
    /// The load formed from shared inputs ([`Self::with_load_inputs`]), in place of `load`
    /// and `load_gauss`.
    pub inputs: Option<LoadInputs<'a>>,
}

impl<'a> ModalSystem<'a> {
    /// The system, its load checked for shape and finiteness ([`Self::check_load`]).
    pub fn new(
        coef: ModalCoefficients,
        mesh: Mesh<'a>,
        load: Option<&'a [f64]>,
    ) -> CoreResult<Self> {
        let sys = Self::deferring_load_check(coef, mesh, load)?;
        sys.check_load()?;
        Ok(ModalSystem {
            load_check_deferred: false,
            ..sys
        })
    }

    /// [`Self::new`] without the scan of the load's values: the solve
    /// ([`crate::modal_solver::solve_modal_into`]) runs [`Self::check_load`] itself, before it
    /// starts where it would not read every value, else only when it fails. (An initial value
    /// problem reads every load value into the march, and a non-finite one makes every later
    /// node non-finite, which the solve refuses; [`Self::with_gauss_load`] then scans nothing
    /// either.) Shapes are checked here as in [`Self::new`].
    pub fn deferring_load_check(
        coef: ModalCoefficients,
        mesh: Mesh<'a>,
        load: Option<&'a [f64]>,
    ) -> CoreResult<Self> {
        coef.validate()?;
        mesh.validate()?;
        if let Some(f) = load {
            if f.len() != mesh.n_nodes() {
                return Err(CoreError::Shape {
                    argument: "load",
                    expected: mesh.n_nodes(),
                    got: f.len(),
                });
            }
        }
        let sys = ModalSystem {
            coef,
            mesh,
            load,
            load_gauss: None,
            order: 1,
            uniform: LINEAR,
            load_check_deferred: true,
            inputs: None,
        };
        sys.check_off_diagonals()?;
        Ok(sys)
    }

    /// Whether the load's finiteness is still to be checked by the solve.
    #[inline]
    pub fn load_check_deferred(&self) -> bool {
        self.load_check_deferred
    }

    /// The one-line error of the first non-finite load value: the nodal values first ("load:
    /// entry i is not finite"), then the Gauss-point values ("load: Gauss-point value p of
    /// element e is not finite").
    /// Loads from inputs: "load: input j at node k is not finite", then "load: input j at Gauss
    /// point p of element e is not finite".
    pub fn check_load(&self) -> CoreResult<()> {
        if let Some(i) = self.load.and_then(crate::passes::first_not_finite) {
            return Err(value_error("load", format!("entry {i} is not finite")));
        }
        if let Some(inp) = self.inputs {
            if let Some((j, k)) = inp.nodal.and_then(first_not_finite_input) {
                return Err(value_error(
                    "load",
                    format!("input {j} at node {k} is not finite"),
                ));
            }
            if let Some((j, i)) = first_not_finite_input(inp.gauss) {
                return Err(non_finite_gauss_input(
                    j,
                    i,
                    gauss_points_per_element(self.order),
                ));
            }
        }
        self.check_gauss_load()
    }

    /// [`Self::check_load`] of the Gauss-point values alone.
    fn check_gauss_load(&self) -> CoreResult<()> {
        if let Some(i) = self.load_gauss.and_then(crate::passes::first_not_finite) {
            let q = gauss_points_per_element(self.order);
            return Err(value_error(
                "load",
                format!(
                    "Gauss-point value {} of element {} is not finite",
                    i % q,
                    i / q
                ),
            ));
        }
        Ok(())
    }

    /// The same system on elements of degree `order` (1, 2 or 3), interior nodes condensed.
    pub fn with_order(mut self, order: usize) -> CoreResult<Self> {
        if !(1..=3).contains(&order) {
            return Err(value_error(
                "order",
                format!("must be 1, 2 or 3, got {order}"),
            ));
        }
        self.order = order;
        self.uniform = condensed_element(&self.coef, self.mesh.element_length(1), order);
        self.check_off_diagonals()?;
        Ok(self)
    }

    /// The load given at the Gauss points of every element (element-major, `order + 1` values
    /// per element, see [`gauss_points`]); call after [`Self::with_order`]. Replaces the nodal
    /// values in the load vector; nodal values given to [`Self::new`] as well serve only the
    /// acceleration recovered from the equation.
    pub fn with_gauss_load(mut self, values: Option<&'a [f64]>) -> CoreResult<Self> {
        if let Some(g) = values {
            let want = self.gauss_values_len()?;
            if g.len() != want {
                return Err(CoreError::Shape {
                    argument: "load_gauss",
                    expected: want,
                    got: g.len(),
                });
            }
        }
        self.load_gauss = values;
        if !self.load_check_deferred {
            self.check_gauss_load()?;
        }
        Ok(self)
    }

    /// The load formed from `inputs` where it is read ([`LoadInputs`]); call after
    /// [`Self::with_order`], on a system given no other load. The finiteness of the inputs is
    /// checked here unless the system defers it ([`Self::deferring_load_check`]).
    pub fn with_load_inputs(mut self, inputs: Option<LoadInputs<'a>>) -> CoreResult<Self> {
        let Some(inp) = inputs else {
            return Ok(self);
        };
        if self.load.is_some() || self.load_gauss.is_some() {
            return Err(value_error(
                "load",
                "give the load as values or as inputs, not both",
            ));
        }
        if inp.gauss.is_empty() || inp.weights.len() != inp.gauss.len() {
            return Err(value_error(
                "load_weights",
                format!(
                    "expected one weight per input ({}), got {}",
                    inp.gauss.len(),
                    inp.weights.len()
                ),
            ));
        }
        if let Some(w) = inp.weights.iter().position(|w| !w.is_finite()) {
            return Err(value_error(
                "load_weights",
                format!("entry {w} is not finite"),
            ));
        }
        let want = self.gauss_values_len()?;
        if let Some(u) = inp.gauss.iter().find(|u| u.len() != want) {
            return Err(CoreError::Shape {
                argument: "load_inputs_gauss",
                expected: want,
                got: u.len(),
            });
        }
        if let Some(nodal) = inp.nodal {
            if nodal.len() != inp.gauss.len() {
                return Err(value_error(
                    "load_inputs_nodal",
                    format!(
                        "expected {} inputs (one per weight), got {}",
                        inp.gauss.len(),
                        nodal.len()
                    ),
                ));
            }
            let nodes = self.mesh.n_nodes();
            if let Some(u) = nodal.iter().find(|u| u.len() != nodes) {
                return Err(CoreError::Shape {
                    argument: "load_inputs_nodal",
                    expected: nodes,
                    got: u.len(),
                });
            }
        }
        self.inputs = Some(inp);
        if !self.load_check_deferred {
            self.check_load()?;
        }
        Ok(self)
    }

    /// Values at the Gauss points of every element, `n_elements * (order + 1)`.
    fn gauss_values_len(&self) -> CoreResult<usize> {
        self.n_elements()
            .checked_mul(gauss_points_per_element(self.order))
            .ok_or(CoreError::Memory { bytes: usize::MAX })
    }

    /// Whether any load is present.
    #[inline]
    pub fn has_load(&self) -> bool {
        self.load.is_some() || self.load_gauss.is_some() || self.inputs.is_some()
    }

    /// Whether the load is given at the Gauss points (as values or inputs).
    #[inline]
    pub fn has_gauss_load(&self) -> bool {
        self.load_gauss.is_some() || self.inputs.is_some()
    }

    /// The load at the nodes, where the accelerations read it (None without one).
    #[inline]
    pub fn nodal_load(&self) -> Option<NodalLoad<'a>> {
        match (self.load, self.inputs) {
            (Some(f), _) => Some(NodalLoad::Values(f)),
            (
                None,
                Some(LoadInputs {
                    nodal: Some(u),
                    weights,
                    ..
                }),
            ) => Some(NodalLoad::Inputs(u, weights)),
            _ => None,
        }
    }

    #[inline]
    fn condensed(&self, h: f64) -> Condensed {
        match (self.order, self.mesh) {
            (1, _) => LINEAR,
            (_, Mesh::Uniform { .. }) => self.uniform,
            (o, Mesh::Nodes(_)) => condensed_element(&self.coef, h, o),
        }
    }

    /// Condensed load of element `e` (1-based) at its (first, second) node.
    #[inline]
    fn element_load(&self, e: usize, h: f64, cd: &Condensed) -> (f64, f64) {
        if let Some(inp) = self.inputs {
            let q = gauss_points_per_element(self.order);
            let mut vals = [0.0; 4];
            for (p, v) in vals[..q].iter_mut().enumerate() {
                *v = weighted(inp.gauss, inp.weights, (e - 1) * q + p);
            }
            let vals = &vals[..q];
            return (-h * cd.gauss_moment(0, vals), -h * cd.gauss_moment(1, vals));
        }
        if let Some(g) = self.load_gauss {
            let q = gauss_points_per_element(self.order);
            let vals = &g[(e - 1) * q..e * q];
            return (-h * cd.gauss_moment(0, vals), -h * cd.gauss_moment(1, vals));
        }
        match self.load {
            None => (0.0, 0.0),
            Some(f) => {
                let (fa, fb) = (f[e - 1], f[e]);
                (
                    -h * cd.nodal_moment(0, fa, fb),
                    -h * cd.nodal_moment(1, fa, fb),
                )
            }
        }
    }

    pub fn n_elements(&self) -> usize {
        self.mesh.n_elements()
    }

    /// `b(h) = -(m/h + k h / 6)`, the part of the off-diagonal shared by both neighbours.
    #[inline]
    fn base(&self, h: f64) -> f64 {
        -(self.coef.mass / h + self.coef.stiffness * h / 6.0)
    }

    /// The load of interior row `i` from its two elements' (lengths and condensation data).
    #[inline]
    fn load_between(&self, i: usize, left: (f64, &Condensed), right: (f64, &Condensed)) -> f64 {
        self.element_load(i, left.0, left.1).1 + self.element_load(i + 1, right.0, right.1).0
    }

    /// The interior-row loads of a uniform mesh with a load, what they share taken once
    /// (None for other systems).
    pub fn uniform_loads(&self) -> Option<UniformLoads<'a>> {
        if !matches!(self.mesh, Mesh::Uniform { .. }) {
            return None;
        }
        let h = self.mesh.element_length(1);
        let cd = self.condensed(h);
        let q = gauss_points_per_element(self.order);
        if let Some(inp) = self.inputs {
            let source = LoadSource::GaussInputs(inp.gauss, inp.weights, q);
            return Some(UniformLoads { h, cd, source });
        }
        let source = match (self.load_gauss, self.load) {
            (Some(g), _) => LoadSource::Gauss(g, q),
            (None, Some(f)) => LoadSource::Nodal(f),
            (None, None) => return None,
        };
        Some(UniformLoads { h, cd, source })
    }

    /// The load of interior row `i` (1 <= i <= n_elements - 1): [`Self::interior_row`]'s
    /// `load`, formed the same way, without the rest of the row.
    #[inline]
    pub fn interior_load(&self, i: usize) -> f64 {
        let (hl, hr) = (self.mesh.element_length(i), self.mesh.element_length(i + 1));
        let (cl, cr) = (self.condensed(hl), self.condensed(hr));
        self.load_between(i, (hl, &cl), (hr, &cr))
    }

    /// Interior row `i` (1 <= i <= n_elements - 1).
    #[inline]
    pub fn interior_row(&self, i: usize) -> Row {
        let (m, c, k) = (self.coef.mass, self.coef.damping, self.coef.stiffness);
        let hl = self.mesh.element_length(i);
        let hr = self.mesh.element_length(i + 1);
        let jump = self.mesh.length_jump(i);
        let (cl, cr) = (self.condensed(hl), self.condensed(hr));
        let (xl, xr) = (cl.correction, cr.correction);
        let lower = self.base(hl) + 0.5 * c + xl[1][0];
        let upper = self.base(hr) - 0.5 * c + xr[0][1];
        // b(hl) - b(hr) = (hl - hr) (m / (hl hr) - k / 6), then + c, then the corrections.
        let mut gap = if jump == 0.0 {
            c
        } else {
            c + jump * (m / (hl * hr) - k / 6.0)
        };
        let mut sum = -0.5 * k * (hl + hr);
        if self.order > 1 {
            gap += xl[1][0] - xr[0][1];
            sum += (xl[1][0] + xl[1][1]) + (xr[0][0] + xr[0][1]);
        }
        let load = if self.has_load() {
            self.load_between(i, (hl, &cl), (hr, &cr))
        } else {
            0.0
        };
        Row {
            lower,
            upper,
            gap,
            sum,
            load,
        }
    }

    /// First row of the element system (node 0), whose right side is `-m eta'(t1)`.
    /// Returns `(S_0, r_0, f_0)` with `S_0 Delta_0 + r_0 eta_0 = f_0 - m eta'(t1)`.
    pub fn first_row(&self) -> (f64, f64, f64) {
        let h = self.mesh.element_length(1);
        let cd = self.condensed(h);
        let x = cd.correction;
        let upper = self.base(h) - 0.5 * self.coef.damping + x[0][1];
        let sum = -0.5 * self.coef.stiffness * h + (x[0][0] + x[0][1]);
        let load = self.element_load(1, h, &cd).0;
        (upper, sum, load)
    }

    /// Second row of element `e` (its right node, time t_e), whose right side is `+m eta'(t_e)`:
    /// `(A, r, f)` with `-A Delta_{e-1} + r eta_e = f + m eta'(t_e)`. Solved for eta'(t_e) it is
    /// the flux recovery of the nodal velocity.
    pub fn element_end_row(&self, e: usize) -> (f64, f64, f64) {
        let n = e;
        let h = self.mesh.element_length(n);
        let cd = self.condensed(h);
        let x = cd.correction;
        let lower = self.base(h) + 0.5 * self.coef.damping + x[1][0];
        let sum = -0.5 * self.coef.stiffness * h + (x[1][0] + x[1][1]);
        let load = self.element_load(n, h, &cd).1;
        (lower, sum, load)
    }

    /// The system in standard tridiagonal form `(lower, diag, upper, rhs)` for the equations
    /// of the two-point problem, with the Dirichlet rows in place: the textbook assembly, kept
    /// for tests and comparisons. It loses accuracy at large element counts (module docs).
    pub fn standard_form_boundary(
        &self,
        start: f64,
        end: f64,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.n_elements();
        let mut lower = vec![0.0; n + 1];
        let mut diag = vec![0.0; n + 1];
        let mut upper = vec![0.0; n + 1];
        let mut rhs = vec![0.0; n + 1];
        diag[0] = 1.0;
        rhs[0] = start;
        diag[n] = 1.0;
        rhs[n] = end;
        for i in 1..n {
            let row = self.interior_row(i);
            lower[i] = row.lower;
            upper[i] = row.upper;
            diag[i] = row.sum - row.lower - row.upper;
            rhs[i] = row.load;
        }
        (lower, diag, upper, rhs)
    }

    /// Refuse meshes on which an off-diagonal vanishes (only possible with negative stiffness
    /// or damping large against `m / h`): the difference form divides by them. Each is judged
    /// against `m / h` of its own element (1-based `e`), so that a mesh of very unequal
    /// elements is not refused for the longer ones.
    fn check_off_diagonals(&self) -> CoreResult<()> {
        let n = self.n_elements();
        let check = |value: f64, e: usize, what: &str| -> CoreResult<()> {
            let scale = self.coef.mass / self.mesh.element_length(e).max(f64::MIN_POSITIVE);
            if !value.is_finite() || value.abs() <= 1e-12 * scale {
                let key = match self.mesh {
                    Mesh::Uniform { .. } => "n_elements",
                    Mesh::Nodes(_) => "nodes",
                };
                Err(value_error(
                    key,
                    format!("the {what} coefficient of the element system vanishes: damping or stiffness too large for the element length (refine the mesh), or an element so short that m/h is beyond float64 (merge its nodes)"),
                ))
            } else {
                Ok(())
            }
        };
        check(self.first_row().0, 1, "upper")?;
        // Uniform meshes have constant rows: checking one interior row suffices.
        let rows: Box<dyn Iterator<Item = usize>> = match self.mesh {
            Mesh::Uniform { .. } => Box::new((1..n).take(1)),
            Mesh::Nodes(_) => Box::new(1..n),
        };
        for i in rows {
            let row = self.interior_row(i);
            check(row.lower, i, "lower")?;
            check(row.upper, i + 1, "upper")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coef() -> ModalCoefficients {
        ModalCoefficients {
            mass: 1.3,
            damping: 0.7,
            stiffness: 5.0,
        }
    }

    #[test]
    fn element_matrix_matches_eq8_and_integrals() {
        let h = 0.25;
        let k = element_matrix(&coef(), h);
        // Row sums: only the stiffness part survives, -k h / 2.
        for row in k {
            assert!((row[0] + row[1] + 5.0 * h / 2.0).abs() < 1e-14);
        }
        // Damping enters antisymmetrically: k12 - k21 = -c.
        assert!(((k[0][1] - k[1][0]) + 0.7).abs() < 1e-14);
    }

    #[test]
    fn interior_rows_assemble_two_elements() {
        let t = [0.0, 0.3, 0.7, 1.2];
        let sys = ModalSystem::new(coef(), Mesh::Nodes(&t), None).unwrap();
        let row = sys.interior_row(1);
        let kl = element_matrix(&coef(), 0.3);
        let kr = element_matrix(&coef(), 0.4);
        assert!((row.lower - kl[1][0]).abs() < 1e-13);
        assert!((row.upper - kr[0][1]).abs() < 1e-13);
        let diag = kl[1][1] + kr[0][0];
        assert!((row.sum - (row.lower + diag + row.upper)).abs() < 1e-12);
        assert!((row.gap - (row.lower - row.upper)).abs() < 1e-12);
    }

    #[test]
    fn uniform_and_node_meshes_agree() {
        let n = 8;
        let t: Vec<f64> = (0..=n).map(|i| 2.0 * i as f64 / n as f64).collect();
        let a = ModalSystem::new(coef(), Mesh::Nodes(&t), None).unwrap();
        let b = ModalSystem::new(
            coef(),
            Mesh::Uniform {
                t1: 0.0,
                t2: 2.0,
                n_elements: n,
            },
            None,
        )
        .unwrap();
        for i in 1..n {
            let (ra, rb) = (a.interior_row(i), b.interior_row(i));
            assert!((ra.lower - rb.lower).abs() < 1e-12);
            assert!((ra.gap - rb.gap).abs() < 1e-12);
            assert!((ra.sum - rb.sum).abs() < 1e-12);
        }
    }

    #[test]
    fn consistent_load_integrates_constant_force() {
        let n = 4;
        let f = vec![2.0; n + 1];
        let sys = ModalSystem::new(
            coef(),
            Mesh::Uniform {
                t1: 0.0,
                t2: 1.0,
                n_elements: n,
            },
            Some(&f),
        )
        .unwrap();
        // -integral(F N_i) = -F h for interior hat functions.
        assert!((sys.interior_row(2).load + 2.0 * 0.25).abs() < 1e-15);
        assert!((sys.first_row().2 + 2.0 * 0.25 / 2.0).abs() < 1e-15);
    }

    /// Values of `f` at the Gauss points of every element of `t` for elements of `order`.
    fn gauss_values(t: &[f64], order: usize, f: impl Fn(f64) -> f64) -> Vec<f64> {
        let q = gauss_points_per_element(order);
        let (s, _) = gauss_points(q);
        t.windows(2)
            .flat_map(|w| (0..q).map(move |g| (w[0], w[1] - w[0], s[g])))
            .map(|(t0, h, s)| f(t0 + h * s))
            .collect()
    }

    #[test]
    fn gauss_rules_integrate_their_degree() {
        for q in 2..=4 {
            let (s, w) = gauss_points(q);
            for d in 0..2 * q {
                let sum: f64 = (0..q).map(|g| w[g] * s[g].powi(d as i32)).sum();
                assert!((sum - 1.0 / (d as f64 + 1.0)).abs() < 1e-15, "q={q} d={d}");
            }
        }
    }

    #[test]
    fn gauss_load_of_quadratic_matches_exact_integral_on_linear_elements() {
        // Non-uniform mesh; -integral(F N_i) by Simpson's rule per element (exact: F N_i is cubic).
        let t = [0.0, 0.3, 0.7, 1.2, 1.25];
        let f = |x: f64| 2.0 - 3.0 * x + 4.5 * x * x;
        let g = gauss_values(&t, 1, f);
        let sys = ModalSystem::new(coef(), Mesh::Nodes(&t), None)
            .unwrap()
            .with_gauss_load(Some(&g))
            .unwrap();
        let simpson = |a: f64, b: f64, phi: &dyn Fn(f64) -> f64| {
            let m = 0.5 * (a + b);
            (b - a) / 6.0 * (f(a) * phi(a) + 4.0 * f(m) * phi(m) + f(b) * phi(b))
        };
        for i in 1..t.len() - 1 {
            let (a, b, c) = (t[i - 1], t[i], t[i + 1]);
            let up = |x: f64| (x - a) / (b - a);
            let down = |x: f64| (c - x) / (c - b);
            let exact = -(simpson(a, b, &up) + simpson(b, c, &down));
            let got = sys.interior_row(i).load;
            assert!(
                (got - exact).abs() < 4.0 * f64::EPSILON * exact.abs(),
                "{got} vs {exact}"
            );
        }
        let first = -simpson(t[0], t[1], &|x| (t[1] - x) / (t[1] - t[0]));
        assert!((sys.first_row().2 - first).abs() < 4.0 * f64::EPSILON * first.abs());
    }

    #[test]
    fn linear_load_gives_the_same_vector_both_ways() {
        let t = [0.0, 0.3, 0.7, 1.2, 1.25, 2.0];
        let f = |x: f64| 1.5 - 2.0 * x;
        let nodal: Vec<f64> = t.iter().map(|&x| f(x)).collect();
        for order in 1..=3 {
            let g = gauss_values(&t, order, f);
            let a = ModalSystem::new(coef(), Mesh::Nodes(&t), Some(&nodal))
                .unwrap()
                .with_order(order)
                .unwrap();
            let b = ModalSystem::new(coef(), Mesh::Nodes(&t), None)
                .unwrap()
                .with_order(order)
                .unwrap()
                .with_gauss_load(Some(&g))
                .unwrap();
            // |load| <= max|f| (h_l + h_r) / 2 <= 2.5 * 0.75: rounding of that size.
            let tol = 8.0 * f64::EPSILON * 2.5;
            for i in 1..t.len() - 1 {
                let (x, y) = (a.interior_row(i).load, b.interior_row(i).load);
                assert!((x - y).abs() < tol, "order {order}: {x} vs {y}");
            }
            for e in 1..t.len() {
                let (x, y) = (a.element_end_row(e).2, b.element_end_row(e).2);
                assert!((x - y).abs() < tol, "order {order}: {x} vs {y}");
            }
        }
    }

    #[test]
    fn gauss_load_reproduces_polynomial_solutions_of_higher_order_elements() {
        // eta(t) a polynomial of degree `order` lies in the trial space: with the load
        // F = m eta'' + c eta' + k eta (degree <= order + 1) integrated exactly, interior
        // moments included, the Galerkin nodal values are eta itself up to rounding.
        use crate::modal_solver::{solve_modal, Conditions, Derivatives, SolveOptions};
        let cf = coef();
        let (m, c, k) = (cf.mass, cf.damping, cf.stiffness);
        let t: Vec<f64> = (0..=40)
            .map(|i| 2.0 * (i as f64 / 40.0).powf(1.3))
            .collect();
        for order in 2..=3 {
            let p = [0.4, -1.1, 0.7, if order == 3 { -0.35 } else { 0.0 }];
            let eta = |x: f64| p[0] + x * (p[1] + x * (p[2] + x * p[3]));
            let d1 = |x: f64| p[1] + x * (2.0 * p[2] + 3.0 * x * p[3]);
            let d2 = |x: f64| 2.0 * p[2] + 6.0 * x * p[3];
            let force = |x: f64| m * d2(x) + c * d1(x) + k * eta(x);
            let g = gauss_values(&t, order, force);
            let nodal: Vec<f64> = t.iter().map(|&x| force(x)).collect();
            let sys = ModalSystem::new(cf, Mesh::Nodes(&t), Some(&nodal))
                .unwrap()
                .with_order(order)
                .unwrap()
                .with_gauss_load(Some(&g))
                .unwrap();
            let opts = SolveOptions {
                derivatives: Derivatives::Flux,
                ..SolveOptions::default()
            };
            let out = solve_modal(
                &sys,
                Conditions::Initial {
                    value: eta(0.0),
                    rate: d1(0.0),
                },
                &opts,
            )
            .unwrap();
            let v = out.eta_dot.unwrap();
            for (i, &x) in t.iter().enumerate() {
                assert!(
                    (out.eta[i] - eta(x)).abs() < 1e-12,
                    "order {order} node {i}"
                );
                assert!(
                    (v[i] - d1(x)).abs() < 1e-11,
                    "order {order} node {i} velocity"
                );
            }
            // The nodal form integrates only the linear interpolant: not exact here.
            let lin = ModalSystem::new(cf, Mesh::Nodes(&t), Some(&nodal))
                .unwrap()
                .with_order(order)
                .unwrap();
            let out_lin = solve_modal(
                &lin,
                Conditions::Initial {
                    value: eta(0.0),
                    rate: d1(0.0),
                },
                &opts,
            )
            .unwrap();
            let err = (0..t.len())
                .map(|i| (out_lin.eta[i] - eta(t[i])).abs())
                .fold(0.0, f64::max);
            assert!(
                err > 1e-8,
                "order {order}: nodal form unexpectedly exact ({err})"
            );
        }
    }

    #[test]
    fn gauss_load_of_wrong_length_or_not_finite_is_an_error() {
        let t = [0.0, 0.5, 1.0];
        let sys = ModalSystem::new(coef(), Mesh::Nodes(&t), None).unwrap();
        assert!(sys.with_gauss_load(Some(&[1.0; 3])).is_err());
        assert!(sys
            .with_gauss_load(Some(&[1.0, f64::INFINITY, 0.0, 0.0]))
            .is_err());
        assert!(sys.with_gauss_load(Some(&[1.0; 4])).is_ok());
    }

    #[test]
    fn bad_inputs_are_errors() {
        let bad = ModalCoefficients {
            mass: 0.0,
            ..coef()
        };
        assert!(bad.validate().is_err());
        let t = [0.0, 1.0, 1.0];
        assert!(Mesh::Nodes(&t).validate().is_err());
        assert!(Mesh::Uniform {
            t1: 1.0,
            t2: 0.0,
            n_elements: 3
        }
        .validate()
        .is_err());
        let f = [1.0, f64::NAN, 0.0];
        assert!(ModalSystem::new(
            coef(),
            Mesh::Uniform {
                t1: 0.0,
                t2: 1.0,
                n_elements: 2
            },
            Some(&f)
        )
        .is_err());
    }
}
