//! Block Thomas elimination of the standard-form two-point system, with a pivot-growth and
//! singular-block check (`Ok(None)`: unsafe, the caller falls back to the sparse LU).

use nalgebra::DMatrix;

use super::standard::*;
use super::system::*;
use super::{CoupledReport, CoupledSolver, CoupledSystem};
use crate::error::{try_zeroed, CoreResult};

/// Block Thomas is refused (and the sparse LU used) when a reduced pivot block has
/// `min |U_jj| / max |U_jj|` below this, or a multiplier block `C_i` grows beyond `1 / this`.
const BLOCK_PIVOT_RTOL: f64 = 1e-10;

/// Block Thomas on the standard form. `Ok(None)` when block elimination is unsafe (a pivot block
/// nearly singular, or the multipliers grow); nothing is written then.
pub(super) fn block_thomas(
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
            condition_estimate: f64::NAN,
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
        condition_estimate: f64::NAN,
    }))
}
