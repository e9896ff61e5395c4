//! Segmented marching (multiple shooting) for two-point problems: transfer maps of the unit
//! states joined by a banded GEPP system.

use super::marching::*;
use super::system::*;
use crate::banded::Banded;
use crate::error::{CoreError, CoreResult};

/// Longest shooting segment, in rows.
pub(super) const SEGMENT_ROWS: usize = 1 << 20;
/// Largest decay `exp(-alpha L h)` across one segment, as its logarithm.
pub(super) const SEGMENT_DECAY: f64 = 40.0;
/// Largest growth across one segment (models with growing modes), as its logarithm.
pub(super) const SEGMENT_GROWTH: f64 = 4.0;

/// Segmented marching: states `X = (x_j, Delta_{j-1})` at the segment starts, `2d x 2d` transfer
/// maps from marching the unit states, a banded GEPP system for the two-point conditions.
pub(super) fn shooting(
    sys: &CoupledSystem,
    xa: &[f64],
    xb: &[f64],
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    let d = sys.dof;
    let n = sys.n_elements;
    let m2 = 2 * d;
    if n == 1 {
        x[..d].copy_from_slice(xa);
        x[d..].copy_from_slice(xb);
        return Ok(CoupledReport {
            solver: CoupledSolver::Shooting,
            fell_back: false,
            segments: 0,
            min_pivot_ratio: 1.0,
            scaled_residual: f64::NAN,
        });
    }
    let stp = Stepper::new(sys)?;
    let h = sys.h();
    let (decay, grow) = sys.rates()?;
    let mut seg = SEGMENT_ROWS;
    if decay > 0.0 {
        seg = seg.min(((SEGMENT_DECAY / (decay * h)) as usize).max(16));
    }
    if grow > 0.0 {
        seg = seg.min(((SEGMENT_GROWTH / (grow * h)) as usize).max(16));
    }
    let rows = n - 1;
    let seg = seg.min(rows).max(1);
    let k_segments = rows.div_ceil(seg);
    let bounds: Vec<usize> = (0..=k_segments).map(|k| (1 + k * seg).min(n)).collect();

    // Transfer maps (column c = image of unit state e_c), row-major 2d x 2d.
    let mut maps: Vec<Vec<f64>> = Vec::with_capacity(k_segments);
    let mut e = vec![0.0; m2];
    for k in 0..k_segments {
        let mut t = vec![0.0; m2 * m2];
        for c in 0..m2 {
            e.fill(0.0);
            e[c] = 1.0;
            let mut st = BlockState::new(&e[..d], &e[d..]);
            march_any(&stp, &mut st, bounds[k + 1] - bounds[k], None);
            for i in 0..d {
                t[i * m2 + c] = st.x[i].value();
                t[(d + i) * m2 + c] = st.delta[i].value();
            }
        }
        if t.iter().any(|v| !v.is_finite()) {
            return Err(CoreError::Overflow {
                message: "a segment transfer map overflowed".into(),
            });
        }
        maps.push(t);
    }

    let size = m2 * (k_segments + 1);
    let mut a = Banded::zeros(size, 3 * d - 1, d)?;
    let mut rhs = vec![0.0; size];
    for i in 0..d {
        // x_0 = x_1 - Delta_0 = xa
        a.set(i, i, 1.0);
        a.set(i, d + i, -1.0);
        rhs[i] = xa[i];
    }
    for (k, t) in maps.iter().enumerate() {
        for i in 0..m2 {
            let r = d + m2 * k + i;
            for c in 0..m2 {
                a.set(r, m2 * k + c, -t[i * m2 + c]);
            }
            a.set(r, m2 * (k + 1) + i, 1.0);
        }
    }
    for i in 0..d {
        a.set(size - d + i, m2 * k_segments + i, 1.0);
        rhs[size - d + i] = xb[i];
    }
    let ratio = a.solve_in_place(&mut rhs)?;
    if !(ratio > 16.0 * f64::EPSILON) {
        return Err(CoreError::Singular {
            row: 0,
            message: "the two-point problem of the coupled model is singular on this horizon (the boundary values do not determine the solution)".into(),
        });
    }

    x[..d].copy_from_slice(xa);
    for k in 0..k_segments {
        let s0 = &rhs[m2 * k..m2 * (k + 1)];
        let mut st = BlockState::new(&s0[..d], &s0[d..]);
        let b = bounds[k];
        x[b * d..(b + 1) * d].copy_from_slice(&s0[..d]);
        let steps = bounds[k + 1] - b;
        march_any(
            &stp,
            &mut st,
            steps,
            Some(&mut x[(b + 1) * d..(b + 1 + steps) * d]),
        );
    }
    x[n * d..].copy_from_slice(xb);
    Ok(CoupledReport {
        solver: CoupledSolver::Shooting,
        fell_back: false,
        segments: k_segments,
        min_pivot_ratio: ratio,
        scaled_residual: f64::NAN,
    })
}
