//! General tridiagonal solvers in standard form `lower[i] x[i-1] + diag[i] x[i] + upper[i] x[i+1]
//! = rhs[i]` (`lower[0]` and `upper[n-1]` are ignored): the Thomas algorithm and Gaussian
//! elimination with partial pivoting as LAPACK's `dgtsv`. The modal solver uses the structured
//! difference form of [`crate::modal_solver`]; these serve general systems and comparisons.

use crate::error::{try_zeroed, CoreError, CoreResult};

fn check(lower: &[f64], diag: &[f64], upper: &[f64], rhs: &[f64]) -> CoreResult<usize> {
    let n = diag.len();
    for (name, len) in [
        ("lower", lower.len()),
        ("upper", upper.len()),
        ("rhs", rhs.len()),
    ] {
        if len != n {
            return Err(CoreError::Shape {
                argument: name,
                expected: n,
                got: len,
            });
        }
    }
    if n == 0 {
        return Err(CoreError::Shape {
            argument: "diag",
            expected: 1,
            got: 0,
        });
    }
    Ok(n)
}

/// The Thomas algorithm. Fails on an exactly zero pivot; it is only safe for matrices such as
/// diagonally dominant ones (see [`thomas_is_safe`]).
pub fn solve_thomas(
    lower: &[f64],
    diag: &[f64],
    upper: &[f64],
    rhs: &[f64],
) -> CoreResult<Vec<f64>> {
    let n = check(lower, diag, upper, rhs)?;
    let mut c = try_zeroed(n)?; // modified upper
    let mut x = try_zeroed(n)?;
    let mut piv = diag[0];
    if piv == 0.0 {
        return Err(CoreError::Singular {
            row: 0,
            message: "zero pivot in the Thomas algorithm".into(),
        });
    }
    c[0] = upper[0] / piv;
    x[0] = rhs[0] / piv;
    for i in 1..n {
        piv = diag[i] - lower[i] * c[i - 1];
        if piv == 0.0 || !piv.is_finite() {
            return Err(CoreError::Singular {
                row: i,
                message: "zero pivot in the Thomas algorithm".into(),
            });
        }
        c[i] = if i + 1 < n { upper[i] / piv } else { 0.0 };
        x[i] = (rhs[i] - lower[i] * x[i - 1]) / piv;
    }
    for i in (0..n - 1).rev() {
        x[i] -= c[i] * x[i + 1];
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(CoreError::Overflow {
            message: format!("solution component {i} is not finite"),
        });
    }
    Ok(x)
}

/// Weak row diagonal dominance (strict in at least one row): the Thomas algorithm is then
/// backward stable without interchanges.
pub fn thomas_is_safe(lower: &[f64], diag: &[f64], upper: &[f64]) -> bool {
    let n = diag.len();
    let mut strict = false;
    for i in 0..n {
        let off =
            if i > 0 { lower[i].abs() } else { 0.0 } + if i + 1 < n { upper[i].abs() } else { 0.0 };
        if diag[i].abs() < off {
            return false;
        }
        strict |= diag[i].abs() > off;
    }
    strict
}

/// Gaussian elimination with partial pivoting (the algorithm of LAPACK `dgtsv`).
pub fn solve_pivoted(
    lower: &[f64],
    diag: &[f64],
    upper: &[f64],
    rhs: &[f64],
) -> CoreResult<Vec<f64>> {
    let n = check(lower, diag, upper, rhs)?;
    // Row i of U: d[i] x[i] + du[i] x[i+1] + du2[i] x[i+2].
    let mut d = try_zeroed(n)?;
    let mut du = try_zeroed(n)?;
    let mut du2 = try_zeroed(n)?;
    let mut b = try_zeroed(n)?;
    d.copy_from_slice(diag);
    b.copy_from_slice(rhs);
    du[..n - 1].copy_from_slice(&upper[..n - 1]);
    for i in 0..n.saturating_sub(1) {
        let sub = lower[i + 1];
        if d[i].abs() >= sub.abs() {
            if d[i] == 0.0 {
                return Err(CoreError::Singular {
                    row: i,
                    message: "zero pivot in pivoted elimination".into(),
                });
            }
            let f = sub / d[i];
            d[i + 1] -= f * du[i];
            b[i + 1] -= f * b[i];
            du2[i] = 0.0;
        } else {
            // Interchange rows i and i+1.
            let f = d[i] / sub;
            d[i] = sub;
            let tmp = d[i + 1];
            d[i + 1] = du[i] - f * tmp;
            let up_next = if i + 2 < n { upper[i + 1] } else { 0.0 };
            du2[i] = up_next;
            du[i] = tmp;
            if i + 2 < n {
                du[i + 1] = -f * up_next;
            }
            let tb = b[i];
            b[i] = b[i + 1];
            b[i + 1] = tb - f * b[i + 1];
        }
    }
    if d[n - 1] == 0.0 {
        return Err(CoreError::Singular {
            row: n - 1,
            message: "zero pivot in pivoted elimination".into(),
        });
    }
    let mut x = b;
    x[n - 1] /= d[n - 1];
    if n >= 2 {
        x[n - 2] = (x[n - 2] - du[n - 2] * x[n - 1]) / d[n - 2];
    }
    for i in (0..n.saturating_sub(2)).rev() {
        x[i] = (x[i] - du[i] * x[i + 1] - du2[i] * x[i + 2]) / d[i];
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(CoreError::Overflow {
            message: format!("solution component {i} is not finite"),
        });
    }
    Ok(x)
}

/// `||b - A x||_inf / (||A||_inf ||x||_inf eps)`.
pub fn scaled_residual(lower: &[f64], diag: &[f64], upper: &[f64], rhs: &[f64], x: &[f64]) -> f64 {
    let n = diag.len();
    let mut r = 0.0f64;
    let mut a = 0.0f64;
    for i in 0..n {
        let mut ax = diag[i] * x[i];
        let mut row = diag[i].abs();
        if i > 0 {
            ax += lower[i] * x[i - 1];
            row += lower[i].abs();
        }
        if i + 1 < n {
            ax += upper[i] * x[i + 1];
            row += upper[i].abs();
        }
        r = r.max((rhs[i] - ax).abs());
        a = a.max(row);
    }
    let xn = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if r == 0.0 {
        0.0
    } else {
        r / (a * xn * f64::EPSILON)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overflowing_solutions_are_errors_in_both_solvers() {
        let (l, d, u, b) = ([0.0, 0.0], [1e-300, 1e-300], [0.0, 0.0], [1e300, 1e300]);
        assert!(matches!(
            solve_thomas(&l, &d, &u, &b),
            Err(CoreError::Overflow { .. })
        ));
        assert!(matches!(
            solve_pivoted(&l, &d, &u, &b),
            Err(CoreError::Overflow { .. })
        ));
    }

    #[test]
    fn thomas_on_dominant_system() {
        let n = 50;
        let lower = vec![-1.0; n];
        let diag = vec![4.0; n];
        let upper = vec![-1.0; n];
        let xs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
        let mut rhs = vec![0.0; n];
        for i in 0..n {
            rhs[i] = diag[i] * xs[i]
                + if i > 0 { lower[i] * xs[i - 1] } else { 0.0 }
                + if i + 1 < n { upper[i] * xs[i + 1] } else { 0.0 };
        }
        assert!(thomas_is_safe(&lower, &diag, &upper));
        let x = solve_thomas(&lower, &diag, &upper, &rhs).unwrap();
        let y = solve_pivoted(&lower, &diag, &upper, &rhs).unwrap();
        for i in 0..n {
            assert!((x[i] - xs[i]).abs() < 1e-14);
            assert!((y[i] - xs[i]).abs() < 1e-14);
        }
        assert!(scaled_residual(&lower, &diag, &upper, &rhs, &x) < 30.0);
    }

    #[test]
    fn zero_leading_pivot_needs_interchange() {
        // [[0, 1, 0], [1, 0, 1], [0, 1, 1]] x = b
        let lower = [0.0, 1.0, 1.0];
        let diag = [0.0, 0.0, 1.0];
        let upper = [1.0, 1.0, 0.0];
        let xs = [1.0, 2.0, 3.0];
        let rhs = [2.0, 4.0, 5.0];
        assert!(solve_thomas(&lower, &diag, &upper, &rhs).is_err());
        assert!(!thomas_is_safe(&lower, &diag, &upper));
        let x = solve_pivoted(&lower, &diag, &upper, &rhs).unwrap();
        for i in 0..3 {
            assert!((x[i] - xs[i]).abs() < 1e-15, "{x:?}");
        }
    }

    #[test]
    fn tiny_pivot_thomas_loses_pivoted_does_not() {
        let e = 1e-17;
        let lower = [0.0, 1.0, 1.0, 1.0];
        let diag = [e, 1.0, 2.0, 3.0];
        let upper = [1.0, 1.0, 1.0, 0.0];
        let xs = [1.0, -1.0, 0.5, 2.0];
        let rhs: Vec<f64> = (0..4)
            .map(|i| {
                diag[i] * xs[i]
                    + if i > 0 { lower[i] * xs[i - 1] } else { 0.0 }
                    + if i < 3 { upper[i] * xs[i + 1] } else { 0.0 }
            })
            .collect();
        let x = solve_pivoted(&lower, &diag, &upper, &rhs).unwrap();
        assert!(scaled_residual(&lower, &diag, &upper, &rhs, &x) < 30.0);
        for i in 0..4 {
            assert!((x[i] - xs[i]).abs() < 1e-14, "{x:?}");
        }
        let t = solve_thomas(&lower, &diag, &upper, &rhs).unwrap();
        assert!(
            (t[0] - xs[0]).abs() > 1e-3,
            "Thomas should fail here: {t:?}"
        );
    }

    #[test]
    fn overflow_is_reported_by_both() {
        // A subnormal pivot: 1 / 2.2e-309 overflows.
        let d = [2.225073858507203e-309];
        for solve in [solve_thomas, solve_pivoted] {
            assert!(matches!(
                solve(&[0.0], &d, &[0.0], &[1.0]),
                Err(CoreError::Overflow { .. })
            ));
        }
    }

    #[test]
    fn singular_is_reported() {
        let lower = [0.0, 1.0];
        let diag = [1.0, 1.0];
        let upper = [1.0, 0.0];
        assert!(matches!(
            solve_pivoted(&lower, &diag, &upper, &[1.0, 1.0]),
            Err(CoreError::Singular { .. })
        ));
        assert!(matches!(
            solve_pivoted(&lower, &diag, &upper[..1], &[1.0, 1.0]),
            Err(CoreError::Shape { .. })
        ));
    }
}
