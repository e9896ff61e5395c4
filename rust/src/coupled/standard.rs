//! The standard-form two-point system `A x_{i-1} + D x_i + S x_{i+1} = f_i` (for the
//! block Thomas and sparse LU solvers) and its scaled residual.

use nalgebra::DMatrix;

use super::system::*;
use super::CoupledSystem;
use crate::error::{CoreError, CoreResult};

pub(super) fn mat_vec(a: &DMatrix<f64>, v: &[f64]) -> Vec<f64> {
    let d = a.nrows();
    (0..d)
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)] * v[j]).sum())
        .collect()
}

pub(super) fn inf_norm(a: &DMatrix<f64>) -> f64 {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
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
pub(super) enum StandardRows {
    Shared([DMatrix<f64>; 3]),
    PerRow(Vec<[DMatrix<f64>; 3]>),
}

impl StandardRows {
    pub(super) fn new(sys: &CoupledSystem) -> CoreResult<Self> {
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
    pub(super) fn get(&self, i: usize) -> &[DMatrix<f64>; 3] {
        match self {
            StandardRows::Shared(b) => b,
            StandardRows::PerRow(v) => &v[i - 1],
        }
    }

    pub(super) fn max_norm(&self) -> f64 {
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
