//! Gaussian elimination with partial pivoting for small banded systems (the algorithm of LAPACK
//! `dgbsv`), used for the reduced systems of the segmented two-point solver.

use crate::error::{try_zeroed, CoreError, CoreResult};

/// A square banded matrix with `kl` sub- and `ku` super-diagonals, stored by rows with room for
/// the `kl` extra super-diagonals that row interchanges create.
pub struct Banded {
    n: usize,
    kl: usize,
    ku: usize,
    width: usize,
    data: Vec<f64>,
}

impl Banded {
    pub fn zeros(n: usize, kl: usize, ku: usize) -> CoreResult<Self> {
        let width = 2 * kl + ku + 1;
        Ok(Banded {
            n,
            kl,
            ku,
            width,
            data: try_zeroed(n * width)?,
        })
    }

    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        debug_assert!(j + self.kl >= i && j <= i + self.kl + self.ku);
        i * self.width + (j + self.kl - i)
    }

    /// Set entry `(i, j)`, which must lie inside the band.
    pub fn set(&mut self, i: usize, j: usize, value: f64) {
        let k = self.idx(i, j);
        self.data[k] = value;
    }

    #[inline]
    fn get(&self, i: usize, j: usize) -> f64 {
        self.data[self.idx(i, j)]
    }

    /// Solve `A x = b` in place of `b`; the matrix is overwritten by its factors. Returns the
    /// smallest |pivot| relative to the largest entry (a cheap singularity indicator).
    pub fn solve_in_place(&mut self, b: &mut [f64]) -> CoreResult<f64> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        if b.len() != n {
            return Err(CoreError::Shape {
                argument: "rhs",
                expected: n,
                got: b.len(),
            });
        }
        let scale = self.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut min_pivot = f64::INFINITY;
        for c in 0..n {
            let last = (c + kl).min(n - 1);
            let mut p = c;
            let mut best = self.get(c, c).abs();
            for i in c + 1..=last {
                let v = self.get(i, c).abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return Err(CoreError::Singular {
                    row: c,
                    message: "zero pivot in the reduced system".into(),
                });
            }
            min_pivot = min_pivot.min(best);
            let right = (c + kl + ku).min(n - 1);
            if p != c {
                for j in c..=right {
                    let (a, bb) = (self.idx(c, j), self.idx(p, j));
                    self.data.swap(a, bb);
                }
                b.swap(c, p);
            }
            let piv = self.get(c, c);
            for i in c + 1..=last {
                let f = self.get(i, c) / piv;
                if f == 0.0 {
                    continue;
                }
                let k = self.idx(i, c);
                self.data[k] = 0.0;
                for j in c + 1..=right {
                    let (dst, src) = (self.idx(i, j), self.idx(c, j));
                    self.data[dst] -= f * self.data[src];
                }
                b[i] -= f * b[c];
            }
        }
        for i in (0..n).rev() {
            let right = (i + kl + ku).min(n - 1);
            let mut s = b[i];
            for j in i + 1..=right {
                s -= self.get(i, j) * b[j];
            }
            b[i] = s / self.get(i, i);
        }
        if let Some(i) = b.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::Overflow {
                message: format!("reduced-system solution component {i} is not finite"),
            });
        }
        Ok(if scale > 0.0 { min_pivot / scale } else { 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn banded_solve_with_interchanges_matches_dense() {
        // Pentadiagonal with a zero leading diagonal entry (forces an interchange).
        let n = 9;
        let (kl, ku) = (2, 2);
        let entry = |i: usize, j: usize| -> f64 {
            if i == j {
                if i == 0 {
                    0.0
                } else {
                    3.0 + i as f64
                }
            } else if i.abs_diff(j) <= 2 {
                1.0 / (1.0 + (i + 2 * j) as f64)
            } else {
                0.0
            }
        };
        let mut a = Banded::zeros(n, kl, ku).unwrap();
        let xs: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let mut b = vec![0.0; n];
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                a.set(i, j, entry(i, j));
                b[i] += entry(i, j) * xs[j];
            }
        }
        a.solve_in_place(&mut b).unwrap();
        for i in 0..n {
            assert!((b[i] - xs[i]).abs() < 1e-13, "{b:?}");
        }
    }

    #[test]
    fn singular_banded_is_an_error() {
        let mut a = Banded::zeros(3, 1, 1).unwrap();
        a.set(0, 0, 1.0);
        a.set(1, 0, 1.0);
        a.set(2, 2, 1.0);
        let mut b = vec![1.0, 1.0, 1.0];
        assert!(matches!(
            a.solve_in_place(&mut b),
            Err(CoreError::Singular { .. })
        ));
    }
}
