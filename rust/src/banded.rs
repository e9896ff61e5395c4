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
        self.solve_many_in_place(b, 1)
    }

    /// [`Banded::solve_in_place`] for `nrhs` right-hand sides at once, `b` row-major
    /// `n x nrhs` (column `r` is system `r`).
    pub fn solve_many_in_place(&mut self, b: &mut [f64], nrhs: usize) -> CoreResult<f64> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        if b.len() != n * nrhs {
            return Err(CoreError::Shape {
                argument: "rhs",
                expected: n * nrhs,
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
                for r in 0..nrhs {
                    b.swap(c * nrhs + r, p * nrhs + r);
                }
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
                for r in 0..nrhs {
                    b[i * nrhs + r] -= f * b[c * nrhs + r];
                }
            }
        }
        for i in (0..n).rev() {
            let right = (i + kl + ku).min(n - 1);
            for r in 0..nrhs {
                let mut s = b[i * nrhs + r];
                for j in i + 1..=right {
                    s -= self.get(i, j) * b[j * nrhs + r];
                }
                b[i * nrhs + r] = s / self.get(i, i);
            }
        }
        if let Some(i) = b.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::Overflow {
                message: format!(
                    "reduced-system solution component {} is not finite",
                    i / nrhs
                ),
            });
        }
        Ok(if scale > 0.0 { min_pivot / scale } else { 0.0 })
    }

    /// `||A||_inf` (before factoring).
    pub fn norm_inf(&self) -> f64 {
        self.norm_inf_scaled(&[], &[])
    }

    /// `||D_r A D_c||_inf` (before factoring) for the diagonal scalings `rows` and `cols`
    /// (empty: the identity).
    pub fn norm_inf_scaled(&self, rows: &[f64], cols: &[f64]) -> f64 {
        let scale = |s: &[f64], i: usize| s.get(i).copied().unwrap_or(1.0);
        (0..self.n)
            .map(|i| {
                let lo = i.saturating_sub(self.kl);
                let hi = (i + self.ku).min(self.n - 1);
                scale(rows, i)
                    * (lo..=hi)
                        .map(|j| (self.get(i, j) * scale(cols, j)).abs())
                        .sum::<f64>()
            })
            .fold(0.0, f64::max)
    }
}

/// Probe right-hand sides for a condition estimate: `count` columns of pseudo-random signs
/// (a fixed sequence, so that results never depend on the run), row-major `n x count`.
pub fn sign_probes(n: usize, count: usize) -> Vec<f64> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    (0..n * count)
        .map(|_| {
            // xorshift64*
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            if state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 63 == 0 {
                1.0
            } else {
                -1.0
            }
        })
        .collect()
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
    fn many_right_hand_sides_equal_single_solves_bitwise() {
        let (n, kl, ku) = (12, 3, 2);
        let fill = || {
            let mut a = Banded::zeros(n, kl, ku).unwrap();
            for i in 0..n {
                for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                    // The small diagonal forces interchanges.
                    let v = if i == j {
                        0.01
                    } else {
                        1.0 + ((3 * i + j) % 7) as f64
                    };
                    a.set(i, j, v);
                }
            }
            a
        };
        let norm = fill().norm_inf();
        let want = (0..n)
            .map(|i| {
                (i.saturating_sub(kl)..=(i + ku).min(n - 1))
                    .map(|j| {
                        if i == j {
                            0.01
                        } else {
                            1.0 + ((3 * i + j) % 7) as f64
                        }
                    })
                    .sum::<f64>()
            })
            .fold(0.0, f64::max);
        assert_eq!(norm, want);
        let probes = sign_probes(n, 2);
        assert!(probes.iter().all(|v| v.abs() == 1.0));
        assert!(probes.iter().any(|v| *v > 0.0) && probes.iter().any(|v| *v < 0.0));
        let mut all = vec![0.0; n * 3];
        for i in 0..n {
            all[i * 3] = (i as f64).sin();
            all[i * 3 + 1] = probes[i * 2];
            all[i * 3 + 2] = probes[i * 2 + 1];
        }
        let mut many = all.clone();
        fill().solve_many_in_place(&mut many, 3).unwrap();
        for r in 0..3 {
            let mut one: Vec<f64> = (0..n).map(|i| all[i * 3 + r]).collect();
            fill().solve_in_place(&mut one).unwrap();
            for i in 0..n {
                assert_eq!(one[i].to_bits(), many[i * 3 + r].to_bits());
            }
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
