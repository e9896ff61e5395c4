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
use crate::passes::block_finite;

/// How the history `a` is held in memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `q` contiguous histories of `n` values each (`a[k * n + i]`): the rows of a batch solve.
    Columns,
    /// `n` contiguous rows of `q` values (`a[i * q + k]`): a physical history, one state a row.
    Rows,
}

/// The history `a` of `n` rows, held as `layout` says.
#[derive(Clone, Copy)]
struct History<'a> {
    a: &'a [f64],
    layout: Layout,
    n: usize,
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
            let first = b * BLOCK;
            fixed_or_dynamic(History { a, layout, n }, w, q, p, first, block);
            block_finite(block)
        })
        .reduce(|| true, |x, y| x && y);
    Ok(finite)
}

/// `out[j * len + i] = sum_k planes[k][i] w[k * p + j]`: the product of `q` separate histories
/// of `len` values each (read in place, never put side by side) with a small `q x p` matrix,
/// written transposed (one contiguous row of `out` per column of `w`). Each sum runs from 0 over
/// `k` in order, one product at a time, as in [`superpose`]. Returns whether every value
/// written is finite.
pub fn superpose_planes(
    planes: &[&[f64]],
    w: &[f64],
    p: usize,
    out: &mut [f64],
) -> CoreResult<bool> {
    let q = planes.len();
    let len = planes.first().map_or(0, |a| a.len());
    if q == 0 || p == 0 || w.len() != q * p {
        return Err(CoreError::Value {
            argument: "w",
            message: format!(
                "must be {q} x {p} (one row per plane), got {} values",
                w.len()
            ),
        });
    }
    if let Some(bad) = planes.iter().find(|a| a.len() != len) {
        return Err(CoreError::Shape {
            argument: "planes",
            expected: len,
            got: bad.len(),
        });
    }
    if out.len() != p * len {
        return Err(CoreError::Shape {
            argument: "out",
            expected: p * len,
            got: out.len(),
        });
    }
    if len == 0 {
        return Ok(true);
    }
    // Block b of every output row, together: one task reads each plane's block once.
    let mut blocks: Vec<Vec<&mut [f64]>> = Vec::new();
    for row in out.chunks_mut(len) {
        for (b, seg) in row.chunks_mut(BLOCK).enumerate() {
            if b == blocks.len() {
                blocks.push(Vec::with_capacity(p));
            }
            blocks[b].push(seg);
        }
    }
    let finite = blocks
        .into_par_iter()
        .enumerate()
        .map(|(b, mut segs)| {
            let first = b * BLOCK;
            let mut finite = true;
            for (j, o) in segs.iter_mut().enumerate() {
                o.fill(0.0);
                let span = first..first + o.len();
                for (k, plane) in planes.iter().enumerate() {
                    let wkj = w[k * p + j];
                    for (oi, &a) in o.iter_mut().zip(&plane[span.clone()]) {
                        *oi += wkj * a;
                    }
                }
                finite &= block_finite(o);
            }
            finite
        })
        .reduce(|| true, |x, y| x && y);
    Ok(finite)
}

/// The rows `first..` of the product into `block`, with the loops unrolled for `q, p <= 4`
/// (every model width of the presets and the usual chains) and a general loop otherwise.
fn fixed_or_dynamic(h: History, w: &[f64], q: usize, p: usize, first: usize, block: &mut [f64]) {
    macro_rules! dispatch {
        ($(($qq:literal, $pp:literal)),*) => {
            match (q, p) {
                $(($qq, $pp) => fixed_dispatch::<$qq, $pp>(h, w, first, block),)*
                _ => block_dynamic(h, w, q, p, first, block),
            }
        };
    }
    dispatch!(
        (1, 1),
        (1, 2),
        (1, 3),
        (1, 4),
        (2, 1),
        (2, 2),
        (2, 3),
        (2, 4),
        (3, 1),
        (3, 2),
        (3, 3),
        (3, 4),
        (4, 1),
        (4, 2),
        (4, 3),
        (4, 4),
        (5, 5),
        (6, 6),
        (7, 7),
        (8, 8),
        (9, 9),
        (10, 10)
    )
}

/// [`block_fixed`], compiled for AVX2 where the CPU has it.
fn fixed_dispatch<const Q: usize, const P: usize>(
    h: History,
    w: &[f64],
    first: usize,
    block: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { block_fixed_avx2::<Q, P>(h, w, first, block) };
            return;
        }
    }
    block_fixed::<Q, P>(h, w, first, block)
}

/// [`block_fixed`] compiled for AVX2 (the same operations, wider vectors).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn block_fixed_avx2<const Q: usize, const P: usize>(
    h: History,
    w: &[f64],
    first: usize,
    block: &mut [f64],
) {
    block_fixed::<Q, P>(h, w, first, block)
}

/// Each output `0 + a_i0 w_0j + a_i1 w_1j + ...`, summed in `k` order (both kernels).
#[inline(always)]
fn block_fixed<const Q: usize, const P: usize>(
    h: History,
    w: &[f64],
    first: usize,
    block: &mut [f64],
) {
    let History { a, layout, n } = h;
    let wf: [[f64; P]; Q] = std::array::from_fn(|k| std::array::from_fn(|j| w[k * P + j]));
    let len = block.len() / P;
    match layout {
        Layout::Rows => {
            let rows = &a[first * Q..(first + len) * Q];
            for (row, o) in rows.chunks_exact(Q).zip(block.chunks_exact_mut(P)) {
                o.copy_from_slice(&combine::<P>(&wf, |k| row[k]));
            }
        }
        Layout::Columns => {
            let cols: [&[f64]; Q] = std::array::from_fn(|k| &a[k * n + first..k * n + first + len]);
            for (r, o) in block.chunks_exact_mut(P).enumerate() {
                o.copy_from_slice(&combine::<P>(&wf, |k| cols[k][r]));
            }
        }
    }
}

/// `sum_k x(k) cols[k]`: the `P` sums advance together over `k` (vectorised across them), each
/// from 0 in `k` order, one product at a time. A row of a history times a small matrix (the
/// matrix by rows), or a small matrix times a vector (the matrix by columns).
#[inline(always)]
pub(crate) fn combine<const P: usize>(cols: &[[f64; P]], x: impl Fn(usize) -> f64) -> [f64; P] {
    let mut acc = [0.0; P];
    for (k, col) in cols.iter().enumerate() {
        let xk = x(k);
        for (aj, &c) in acc.iter_mut().zip(col) {
            *aj += c * xk;
        }
    }
    acc
}

/// Any `q x p`: per row, the `k` loop outside and the `j` loop inside, so the `p` sums advance
/// together (vectorised across `j`) instead of one long chain each; every sum still runs over
/// `k` in order from 0, as in `block_fixed`.
fn block_dynamic(h: History, w: &[f64], q: usize, p: usize, first: usize, block: &mut [f64]) {
    let History { a, layout, n } = h;
    #[inline(always)]
    fn add_row(o: &mut [f64], w: &[f64], p: usize, x: impl Fn(usize) -> f64) {
        o.fill(0.0);
        for (k, wk) in w.chunks_exact(p).enumerate() {
            let xk = x(k);
            for (oj, &wkj) in o.iter_mut().zip(wk) {
                *oj += xk * wkj;
            }
        }
    }
    match layout {
        Layout::Rows => {
            let len = block.len() / p;
            let rows = &a[first * q..(first + len) * q];
            for (row, o) in rows.chunks_exact(q).zip(block.chunks_exact_mut(p)) {
                add_row(o, w, p, |k| row[k]);
            }
        }
        Layout::Columns => {
            for (r, o) in block.chunks_exact_mut(p).enumerate() {
                let i = first + r;
                add_row(o, w, p, |k| a[k * n + i]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the product written out entry by entry, both layouts, sizes across a block edge.
    #[test]
    fn equals_the_product_entry_by_entry() {
        for (q, p) in [(3, 2), (2, 2), (5, 3), (2, 6), (10, 10), (7, 12)] {
            let w: Vec<f64> = (0..q * p).map(|x| 0.5 - 0.75 * x as f64).collect();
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
                    assert_eq!(out, expect, "n = {n}, q = {q}, p = {p}, {layout:?}");
                }
                // The same product from separate planes, written transposed.
                let planes: Vec<&[f64]> = cols.chunks_exact(n).collect();
                let mut out = vec![f64::NAN; n * p];
                assert!(superpose_planes(&planes, &w, p, &mut out).unwrap());
                for i in 0..n {
                    for j in 0..p {
                        assert_eq!(
                            out[j * n + i],
                            expect[i * p + j],
                            "planes, n = {n}, q = {q}"
                        );
                    }
                }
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
        let planes: [&[f64]; 2] = [&a[..2], &a[2..]];
        assert!(!superpose_planes(&planes, &[2.0, 1.0, 2.0, 1.0], 2, &mut out).unwrap());
        assert!(superpose_planes(&planes, &[1.0; 3], 2, &mut out).is_err());
        assert!(superpose_planes(&[&a[..2], &a[..1]], &[1.0; 4], 2, &mut out).is_err());
        assert!(superpose_planes(&planes, &[1.0; 4], 2, &mut out[..3]).is_err());
    }
}
