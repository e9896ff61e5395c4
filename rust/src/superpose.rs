//! Superposition of a few long coordinate histories: `out = a w` for an `n x q` history `a`
//! (a row per time node) and a small `q x p` matrix `w` (the mode shapes, or `M Phi` for the
//! modal coordinates of a physical history).
//!
//! This is the last step of the pipeline, modal solve -> physical response. It is one pass over
//! memory: `q` reads and `p` writes per node, in parallel over blocks of nodes. A general matrix
//! product (BLAS) is the wrong tool for a product whose inner dimension is two or three: its
//! blocking and threading cost more than the arithmetic, and on a loaded machine its spinning
//! threads cost far more (measured: 370 ms for `(1e6 x 2) @ (2 x 2)` against 21 ms on one
//! thread).

use rayon::prelude::*;

use crate::error::{CoreError, CoreResult};

/// How the history `a` is held in memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `q` contiguous histories of `n` values each (`a[k * n + i]`): the rows of a batch solve.
    Columns,
    /// `n` contiguous rows of `q` values (`a[i * q + k]`): a physical history, one state a row.
    Rows,
}

/// Nodes per parallel block: large enough that scheduling is negligible, small enough that the
/// blocks of the `q` input streams stay in cache together.
const BLOCK: usize = 1 << 14;

/// Writes `out[i * p + j] = sum_k a_ik w[k * p + j]` (row-major `n x p`) and returns whether
/// every value written is finite. The sum runs over `k` in order, one product at a time.
pub fn superpose(
    a: &[f64],
    layout: Layout,
    n: usize,
    w: &[f64],
    q: usize,
    p: usize,
    out: &mut [f64],
) -> CoreResult<bool> {
    let shape = |argument, expected, got| CoreError::Shape {
        argument,
        expected,
        got,
    };
    if q == 0 || p == 0 {
        return Err(CoreError::Value {
            argument: "w",
            message: format!("must have at least one row and one column, got {q} x {p}"),
        });
    }
    if w.len() != q * p {
        return Err(shape("w", q * p, w.len()));
    }
    if a.len() != n * q {
        return Err(shape("a", n * q, a.len()));
    }
    if out.len() != n * p {
        return Err(shape("out", n * p, out.len()));
    }
    let finite = out
        .par_chunks_mut(BLOCK * p)
        .enumerate()
        .map(|(b, block)| {
            let (first, len) = (b * BLOCK, block.len() / p);
            match layout {
                Layout::Columns => {
                    // Accumulate column by column, in k order: out = 0 + a_i0 w_0 + a_i1 w_1 + ...
                    for k in 0..q {
                        let col = &a[k * n + first..k * n + first + len];
                        let wk = &w[k * p..(k + 1) * p];
                        for (&x, o) in col.iter().zip(block.chunks_exact_mut(p)) {
                            for (oj, &wkj) in o.iter_mut().zip(wk) {
                                *oj = if k == 0 { 0.0 + x * wkj } else { *oj + x * wkj };
                            }
                        }
                    }
                }
                Layout::Rows => {
                    let rows = &a[first * q..(first + len) * q];
                    for (row, o) in rows.chunks_exact(q).zip(block.chunks_exact_mut(p)) {
                        for (j, oj) in o.iter_mut().enumerate() {
                            let mut acc = 0.0;
                            for (k, &x) in row.iter().enumerate() {
                                acc += x * w[k * p + j];
                            }
                            *oj = acc;
                        }
                    }
                }
            }
            block.iter().all(|v| v.is_finite())
        })
        .reduce(|| true, |x, y| x && y);
    Ok(finite)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the product written out entry by entry, both layouts, sizes across a block edge.
    #[test]
    fn equals_the_product_entry_by_entry() {
        let (q, p) = (3, 2);
        let w = [0.5, -1.0, 2.0, 0.25, -3.0, 1.5];
        for n in [1, 7, BLOCK - 1, BLOCK + 3, 2 * BLOCK + 1] {
            let rows: Vec<f64> = (0..n * q).map(|x| (x as f64 * 0.37).sin()).collect();
            let mut cols = vec![0.0; n * q];
            for i in 0..n {
                for k in 0..q {
                    cols[k * n + i] = rows[i * q + k];
                }
            }
            let mut expect = vec![0.0; n * p];
            for i in 0..n {
                for j in 0..p {
                    let mut acc = 0.0;
                    for k in 0..q {
                        acc += rows[i * q + k] * w[k * p + j];
                    }
                    expect[i * p + j] = acc;
                }
            }
            for (a, layout) in [(&rows, Layout::Rows), (&cols, Layout::Columns)] {
                let mut out = vec![f64::NAN; n * p];
                assert!(superpose(a, layout, n, &w, q, p, &mut out).unwrap());
                assert_eq!(out, expect, "n = {n}, {layout:?}");
            }
        }
    }

    #[test]
    fn reports_a_non_finite_value_and_refuses_bad_shapes() {
        let mut out = vec![0.0; 4];
        let a = [1.0, f64::MAX, 1.0, f64::MAX];
        assert!(!superpose(&a, Layout::Rows, 2, &[2.0, 1.0, 2.0, 1.0], 2, 2, &mut out).unwrap());
        assert!(superpose(&a, Layout::Rows, 2, &[1.0; 3], 2, 2, &mut out).is_err());
        assert!(superpose(&a[..3], Layout::Rows, 2, &[1.0; 4], 2, 2, &mut out).is_err());
        assert!(superpose(&a, Layout::Rows, 2, &[], 2, 0, &mut out).is_err());
    }
}
