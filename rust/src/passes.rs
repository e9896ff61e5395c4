//! One-pass array kernels of the physical response's inputs and outputs, parallel over blocks
//! of nodes: whether an input is finite (and where it is not), the ground inputs stacked as rows, and the deflections
//! (differences of two coordinates, or of a coordinate and its ground input).
//!
//! Pipeline position: the inputs of a forced run (before the solve) and the deflections of its
//! physical response (after it). Each is a pass over memory that NumPy runs on one thread.

use rayon::prelude::*;

use crate::error::{CoreError, CoreResult};

/// Values per parallel block.
const BLOCK: usize = 1 << 16;

/// Exponent bits of an f64: all set for an infinity or a NaN, and only for them.
const EXPONENT: u64 = 0x7ff0_0000_0000_0000;

/// Whether every value of `a` is finite, by blocks in parallel.
pub fn all_finite(a: &[f64]) -> bool {
    if a.len() <= BLOCK {
        return block_finite(a);
    }
    a.par_chunks(BLOCK).all(block_finite)
}

/// Index of the first non-finite value of `a`, if any ([`all_finite`] first).
pub fn first_not_finite(a: &[f64]) -> Option<usize> {
    if all_finite(a) {
        None
    } else {
        a.iter().position(|v| !v.is_finite())
    }
}

/// [`all_finite`] of one block, without short-circuiting so that the test vectorises.
pub(crate) fn block_finite(c: &[f64]) -> bool {
    !c.iter()
        .fold(false, |any, v| any | (v.to_bits() & EXPONENT == EXPONENT))
}

/// Copies the equally long `inputs` into the rows of `out` (`inputs.len() x n`, row-major);
/// returns whether every value is finite, each block checked as it is copied (in cache).
pub fn stack_rows(inputs: &[&[f64]], out: &mut [f64]) -> CoreResult<bool> {
    let n = inputs.first().map_or(0, |a| a.len());
    if let Some(bad) = inputs.iter().find(|a| a.len() != n) {
        return Err(CoreError::Shape {
            argument: "inputs",
            expected: n,
            got: bad.len(),
        });
    }
    if out.len() != inputs.len() * n {
        return Err(CoreError::Shape {
            argument: "out",
            expected: inputs.len() * n,
            got: out.len(),
        });
    }
    if n == 0 {
        return Ok(true);
    }
    // Every block is copied (no short circuit), then its own check.
    let finite = out
        .par_chunks_mut(n)
        .zip(inputs)
        .map(|(row, input)| {
            row.par_chunks_mut(BLOCK)
                .zip(input.par_chunks(BLOCK))
                .map(|(o, i)| {
                    o.copy_from_slice(i);
                    block_finite(o)
                })
                .reduce(|| true, |a, b| a & b)
        })
        .reduce(|| true, |a, b| a & b);
    Ok(finite)
}

/// Deflections of a history `x` (`r x d`, row-major): `pairs[k] = (i, j)` gives
/// `between[s, k] = x[s, i] - x[s, j]` (`r x pairs.len()`), and `contacts[k] = (c, j)` gives
/// `ground[s, k] = x[s, c] - inputs[j * r + s]` (`r x contacts.len()`, `inputs` one row of `r`
/// values per ground input).
pub fn deflections(
    x: &[f64],
    d: usize,
    pairs: &[(usize, usize)],
    inputs: &[f64],
    contacts: &[(usize, usize)],
    between: &mut [f64],
    ground: &mut [f64],
) -> CoreResult<()> {
    let r = x.len().checked_div(d).unwrap_or(0);
    let value = |message: String| CoreError::Value {
        argument: "deflections",
        message,
    };
    if x.len() != r * d || between.len() != r * pairs.len() || ground.len() != r * contacts.len() {
        return Err(value(format!(
            "shapes do not chain: x {} values of {d} coordinates, {} pairs, {} contacts",
            x.len(),
            pairs.len(),
            contacts.len()
        )));
    }
    let m = inputs.len().checked_div(r).unwrap_or(0);
    if pairs.iter().any(|&(i, j)| i >= d || j >= d)
        || contacts.iter().any(|&(c, j)| c >= d || j >= m)
    {
        return Err(value(format!(
            "a coordinate beyond {d} or an input beyond {m}"
        )));
    }
    // One pass over the rows of `x`: each block of rows gives both outputs' rows.
    const ROWS: usize = 1 << 14;
    let (p, q) = (pairs.len(), contacts.len());
    let between_blocks = between.par_chunks_mut((ROWS * p).max(1));
    let ground_blocks = ground.par_chunks_mut((ROWS * q).max(1));
    let block = |b: usize, out_b: &mut [f64], out_g: &mut [f64]| {
        let rows = b * ROWS..((b + 1) * ROWS).min(r);
        for (c, &(i, j)) in pairs.iter().enumerate() {
            for (o, s) in out_b.iter_mut().skip(c).step_by(p).zip(rows.clone()) {
                *o = x[s * d + i] - x[s * d + j];
            }
        }
        for (c, &(k, j)) in contacts.iter().enumerate() {
            let input = &inputs[j * r..(j + 1) * r];
            for (o, s) in out_g.iter_mut().skip(c).step_by(q).zip(rows.clone()) {
                *o = x[s * d + k] - input[s];
            }
        }
    };
    match (p, q) {
        (0, 0) => {}
        (_, 0) => between_blocks
            .enumerate()
            .for_each(|(b, o)| block(b, o, &mut [])),
        (0, _) => ground_blocks
            .enumerate()
            .for_each(|(b, o)| block(b, &mut [], o)),
        _ => between_blocks
            .zip(ground_blocks)
            .enumerate()
            .for_each(|(b, (ob, og))| block(b, ob, og)),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_finds_one_bad_value_anywhere() {
        let mut a: Vec<f64> = (0..200_003).map(|i| (i as f64).sin() * 1e300).collect();
        assert!(all_finite(&a));
        assert!(all_finite(&[]));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in [0, 65_535, 65_536, 200_002] {
                let keep = a[at];
                a[at] = bad;
                assert!(!all_finite(&a), "{bad} at {at}");
                a[at] = keep;
            }
        }
        assert!(all_finite(&[
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            -0.0,
            5e-324
        ]));
    }

    #[test]
    fn stacked_rows_are_the_inputs() {
        let a: Vec<f64> = (0..70_000).map(|i| i as f64).collect();
        let b: Vec<f64> = a.iter().map(|v| -v).collect();
        let mut out = vec![0.0; 140_000];
        assert!(stack_rows(&[&a, &b], &mut out).unwrap());
        assert_eq!(&out[..70_000], &a[..]);
        assert_eq!(&out[70_000..], &b[..]);
        assert!(stack_rows(&[&a, &b[1..]], &mut out).is_err());
        // One value not finite anywhere (in either row, in any block): reported, and every
        // value still copied.
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in [0, 65_535, 65_536, 69_999, 70_000, 139_999] {
                let (mut a, mut b) = (a.clone(), b.clone());
                if at < 70_000 {
                    a[at] = bad;
                } else {
                    b[at - 70_000] = bad;
                }
                out.fill(0.0);
                assert!(!stack_rows(&[&a, &b], &mut out).unwrap(), "{bad} at {at}");
                let same =
                    |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(same(&out[..70_000], &a) && same(&out[70_000..], &b));
            }
        }
    }

    #[test]
    fn deflections_are_the_differences() {
        let (r, d) = (40_000, 3);
        let x: Vec<f64> = (0..r * d).map(|k| (k as f64 * 0.37).cos()).collect();
        let inputs: Vec<f64> = (0..2 * r).map(|k| (k as f64 * 0.11).sin()).collect();
        let (pairs, contacts) = ([(0, 1), (2, 0)], [(2, 1), (1, 0)]);
        let (mut between, mut ground) = (vec![0.0; 2 * r], vec![0.0; 2 * r]);
        deflections(&x, d, &pairs, &inputs, &contacts, &mut between, &mut ground).unwrap();
        for s in 0..r {
            for (k, &(i, j)) in pairs.iter().enumerate() {
                assert_eq!(between[s * 2 + k], x[s * d + i] - x[s * d + j]);
            }
            for (k, &(c, j)) in contacts.iter().enumerate() {
                assert_eq!(ground[s * 2 + k], x[s * d + c] - inputs[j * r + s]);
            }
        }
        // Pairs alone and contacts alone.
        let mut one = vec![0.0; r];
        deflections(&x, d, &[(2, 1)], &inputs, &[], &mut one, &mut []).unwrap();
        assert!((0..r).all(|s| one[s] == x[s * d + 2] - x[s * d + 1]));
        deflections(&x, d, &[], &inputs, &[(0, 1)], &mut [], &mut one).unwrap();
        assert!((0..r).all(|s| one[s] == x[s * d] - inputs[r + s]));
        let bad = deflections(&x, d, &[(0, 3)], &inputs, &[], &mut between, &mut []);
        assert!(bad.is_err());
    }
}
