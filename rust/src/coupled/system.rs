//! The coupled model on its mesh: the Gauss rule, the element blocks with the static
//! condensation of the bubbles, and the difference-form rows.

use nalgebra::DMatrix;

use super::CoupledSystem;
use crate::assembly::Mesh;
use crate::error::{value_error, CoreResult};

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
pub(super) fn bubbles(s: f64) -> ([f64; 2], [f64; 2]) {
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
pub(super) struct ElementBlocks {
    pub(super) h: f64,
    pub(super) nq: usize,
    corr: [[Vec<f64>; 2]; 2],
    pub(super) g: [Vec<f64>; 2],
    /// `int phi_q N_m ds` (bubble `q`, linear function `m`), for nodal loads.
    pub(super) mq: [[f64; 2]; 2],
    /// The `order + 1` Gauss points and weights of a Gauss-point load, with the bubbles there.
    pub(super) load_points: Vec<(f64, f64, [f64; 2])>,
}

impl ElementBlocks {
    /// `c0 I + sum_q c[q] G_q` (row-major `d x d`) for the bubble coupling `G_q` of end `l`
    /// (block `q` of `g[l]`): how a load value enters the condensed end load `f_l`.
    pub(super) fn load_block(&self, d: usize, l: usize, c0: f64, c: &[f64; 2]) -> Vec<f64> {
        let mut m = vec![0.0; d * d];
        for i in 0..d {
            m[i * d + i] = c0;
            for q in 0..self.nq {
                for j in 0..d {
                    m[i * d + j] += c[q] * self.g[l][i * (self.nq * d) + q * d + j];
                }
            }
        }
        m
    }
}

/// Row-major `d x d` products used in the O(n) loops.
pub(super) fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let (r, c) = m.shape();
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    v
}

pub(super) fn from_row_major(d: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(d, d, v)
}

/// `min |U_jj| / max |U_jj|` of an LU factor (0 for a singular block).
pub(super) fn pivot_ratio(u: &DMatrix<f64>) -> f64 {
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
pub(super) fn add_mat_vec(y: &mut [f64], a: &[f64], v: &[f64], sign: f64) {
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
pub(super) struct DiffRow {
    pub(super) upper: DMatrix<f64>,
    pub(super) gap: DMatrix<f64>,
    pub(super) sum: DMatrix<f64>,
}

impl<'a> CoupledSystem<'a> {
    pub(super) fn mesh(&self) -> Mesh<'a> {
        match self.nodes {
            Some(t) => Mesh::Nodes(t),
            None => Mesh::Uniform {
                t1: self.t1,
                t2: self.t2,
                n_elements: self.n_elements,
            },
        }
    }

    pub(super) fn is_uniform(&self) -> bool {
        self.nodes.is_none()
    }

    /// The uniform step (the longest element on explicit nodes).
    pub(super) fn h(&self) -> f64 {
        match self.nodes {
            None => (self.t2 - self.t1) / self.n_elements as f64,
            Some(t) => t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max),
        }
    }

    /// Length of element `e` (1-based).
    #[inline]
    pub(super) fn element_length(&self, e: usize) -> f64 {
        self.mesh().element_length(e)
    }

    pub(super) fn mat(&self, a: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.dof, self.dof, a)
    }

    /// Condensation data of an element of length `h`.
    pub(super) fn element_blocks(&self, h: f64) -> CoreResult<ElementBlocks> {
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

    /// `S = -(M/h + K h/6) - B/2 + C_01` of the element on the right.
    pub(super) fn upper_of(&self, er: &ElementBlocks) -> DMatrix<f64> {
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
    pub(super) fn lower_of(&self, el: &ElementBlocks) -> DMatrix<f64> {
        let h = el.h;
        let mut a = -(self.mat(self.mass) / h + self.mat(self.stiffness) * (h / 6.0))
            + self.mat(self.damping) * 0.5;
        if el.nq > 0 {
            a += from_row_major(self.dof, &el.corr[1][0]);
        }
        a
    }

    /// Interior row between the elements `el` (left) and `er` (right).
    pub(super) fn diff_row(&self, el: &ElementBlocks, er: &ElementBlocks) -> DiffRow {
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
    pub(super) fn first_row(&self, e1: &ElementBlocks) -> (DMatrix<f64>, DMatrix<f64>) {
        let d = self.dof;
        let mut r = -(self.mat(self.stiffness) * (0.5 * e1.h));
        if e1.nq > 0 {
            r += from_row_major(d, &e1.corr[0][0]) + from_row_major(d, &e1.corr[0][1]);
        }
        (self.upper_of(e1), r)
    }

    /// Second row of element `e`: `-A Delta_{e-1} + R_e x_e = f_1 + M x'(t_e)`; `(A, R_e)`.
    pub(super) fn end_row(&self, e: &ElementBlocks) -> (DMatrix<f64>, DMatrix<f64>) {
        let d = self.dof;
        let mut r = -(self.mat(self.stiffness) * (0.5 * e.h));
        if e.nq > 0 {
            r += from_row_major(d, &e.corr[1][0]) + from_row_major(d, &e.corr[1][1]);
        }
        (self.lower_of(e), r)
    }

    /// Walk the elements in order, computing the condensation data once per distinct length,
    /// and call `visit(e, element)` for `e = 1..=n`.
    pub(super) fn for_each_element(
        &self,
        visit: impl FnMut(usize, &ElementBlocks) -> CoreResult<()>,
    ) -> CoreResult<()> {
        self.for_each_element_in(1..=self.n_elements, visit)
    }

    /// [`Self::for_each_element`] over the elements `range` only (a part of `1..=n`).
    pub(super) fn for_each_element_in(
        &self,
        range: std::ops::RangeInclusive<usize>,
        mut visit: impl FnMut(usize, &ElementBlocks) -> CoreResult<()>,
    ) -> CoreResult<()> {
        let mut cur: Option<ElementBlocks> = None;
        for e in range {
            let h = self.element_length(e);
            if cur.as_ref().is_none_or(|c| c.h.to_bits() != h.to_bits()) {
                cur = Some(self.element_blocks(h)?);
            }
            visit(e, cur.as_ref().expect("set above"))?;
        }
        Ok(())
    }
}
