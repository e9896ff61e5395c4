//! Segmented marching (multiple shooting) for two-point problems: affine transfer maps of the
//! segments joined by a banded GEPP system, with segment lengths from the model's rates.

use nalgebra::DMatrix;

use super::marching::*;
use super::{CoupledReport, CoupledSolver, CoupledSystem};
use crate::banded::{self, Banded};
use crate::envelope;
use crate::error::{value_error, CoreError, CoreResult};

/// Longest shooting segment, in rows.
const SEGMENT_ROWS: usize = 1 << 20;
/// Largest decay `exp(-alpha L h)` across one segment, as its logarithm.
const SEGMENT_DECAY: f64 = 40.0;
/// `(fastest decay - slowest decay) (t2 - t1)` above which a refused two-point problem is
/// explained by the spread of decay rates rather than by a singular horizon (`e^-30` ~ 1e-13).
const SPREAD_LIMIT: f64 = 30.0;
/// Sign vectors solved with the reduced system for its condition estimate.
const PROBES: usize = 2;
/// Largest growth across one segment (models with growing modes), as its logarithm.
const SEGMENT_GROWTH: f64 = 4.0;

impl<'a> CoupledSystem<'a> {
    /// Exponential rates of the model: (fastest decay, fastest growth, dominant rate: the
    /// largest real part, largest modulus), from the eigenvalues of the state matrix
    /// `[[0, I], [-M^-1 K, -M^-1 B]]`.
    fn rates(&self) -> CoreResult<(f64, f64, f64, f64)> {
        let d = self.dof;
        let lu = self.mat(self.mass).lu();
        let mk = lu
            .solve(&self.mat(self.stiffness))
            .ok_or_else(|| value_error("mass", "is singular"))?;
        let mb = lu
            .solve(&self.mat(self.damping))
            .ok_or_else(|| value_error("mass", "is singular"))?;
        let mut a = DMatrix::<f64>::zeros(2 * d, 2 * d);
        for i in 0..d {
            a[(i, d + i)] = 1.0;
            for j in 0..d {
                a[(d + i, j)] = -mk[(i, j)];
                a[(d + i, d + j)] = -mb[(i, j)];
            }
        }
        let ev = a.complex_eigenvalues();
        let decay = ev.iter().map(|z| (-z.re).max(0.0)).fold(0.0, f64::max);
        let grow = ev.iter().map(|z| z.re.max(0.0)).fold(0.0, f64::max);
        let dominant = ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        let fastest = ev.iter().map(|z| z.norm()).fold(0.0, f64::max);
        if !(decay.is_finite() && grow.is_finite() && dominant.is_finite() && fastest.is_finite()) {
            return Err(value_error(
                "damping",
                "the state matrix has non-finite eigenvalues",
            ));
        }
        Ok((decay, grow, dominant, fastest))
    }
}

/// Row and column scalings `D_r`, `D_c` of the reduced system that put its Delta unknowns in
/// the units of x: columns of Delta times `h`, the equations of the Delta components times
/// `1/h`, for `h` the step times the fastest rate.
fn displacement_units(d: usize, k_segments: usize, h: f64) -> (Vec<f64>, Vec<f64>) {
    let m2 = 2 * d;
    let size = m2 * (k_segments + 1);
    let cols = (0..size)
        .map(|j| if j % m2 >= d { h } else { 1.0 })
        .collect();
    // rows: d near-end rows, then m2 per segment (d for x, d for Delta), then d far-end rows
    let rows = (0..size)
        .map(|r| {
            if r >= d && r < size - d && (r - d) % m2 >= d {
                1.0 / h
            } else {
                1.0
            }
        })
        .collect();
    (rows, cols)
}

/// Segmented marching: states `X = (x_j, Delta_{j-1})` at the segment starts, affine maps
/// `X_{k+1} = T_k X_k + c_k` (`T_k` from marching the unit states without load, `c_k` from
/// marching the zero state with it), a banded GEPP system for the two-point conditions.
pub(super) fn shooting(
    sys: &CoupledSystem,
    xa: &[f64],
    xb: &[f64],
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    shooting_with(sys, xa, xb, x, true)
}

/// [`shooting`], with unloaded uniform segments marched side by side or not (`lanes`).
pub(super) fn shooting_with(
    sys: &CoupledSystem,
    xa: &[f64],
    xb: &[f64],
    x: &mut [f64],
    lanes: bool,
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
            condition_estimate: f64::NAN,
        });
    }
    let stp = Stepper::new(sys)?;
    let h = sys.h();
    let (decay, grow, dominant, fastest) = sys.rates()?;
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

    // Transfer maps (column c = image of unit state e_c), row-major 2d x 2d. Unloaded on a
    // uniform mesh, one map serves every segment of the same length (and the segments march
    // side by side below).
    let side_by_side = lanes && stp.shared && !stp.loaded() && k_segments > 1;
    let parallel = rayon::current_num_threads() > 1;
    let mut maps: Vec<Vec<f64>> = Vec::with_capacity(k_segments);
    let mut particular: Vec<Vec<f64>> = Vec::new();
    if side_by_side {
        let full = super::lanes::rounded_map(&stp, seg, parallel);
        if full.iter().any(|v| !v.is_finite()) {
            return Err(CoreError::Overflow {
                message: "a segment transfer map overflowed".into(),
            });
        }
        let last_len = bounds[k_segments] - bounds[k_segments - 1];
        let last = if last_len == seg {
            full.clone()
        } else {
            super::lanes::rounded_map(&stp, last_len, parallel)
        };
        maps.resize(k_segments - 1, full);
        maps.push(last);
    } else {
        let mut e = vec![0.0; m2];
        for k in 0..k_segments {
            let mut t = vec![0.0; m2 * m2];
            for c in 0..m2 {
                e.fill(0.0);
                e[c] = 1.0;
                let mut st = BlockState::new(&e[..d], &e[d..]);
                march_any(
                    &stp,
                    &mut st,
                    bounds[k],
                    bounds[k + 1] - bounds[k],
                    None,
                    false,
                );
                for i in 0..d {
                    t[i * m2 + c] = st.x[i].value();
                    t[(d + i) * m2 + c] = st.delta[i].value();
                }
            }
            if stp.loaded() {
                let z = vec![0.0; d];
                let mut st = BlockState::new(&z, &z);
                march_any(
                    &stp,
                    &mut st,
                    bounds[k],
                    bounds[k + 1] - bounds[k],
                    None,
                    true,
                );
                let mut c = vec![0.0; m2];
                for i in 0..d {
                    c[i] = st.x[i].value();
                    c[d + i] = st.delta[i].value();
                }
                if c.iter().any(|v| !v.is_finite()) {
                    return Err(CoreError::Overflow {
                        message: "a segment load response overflowed".into(),
                    });
                }
                particular.push(c);
            }
            if t.iter().any(|v| !v.is_finite()) {
                return Err(CoreError::Overflow {
                    message: "a segment transfer map overflowed".into(),
                });
            }
            maps.push(t);
        }
    }

    // Unknowns X_k = 2^{e_k} Y_k, solved for Y: over hundreds of decay times X leaves
    // float64's range (see [`envelope`]).
    let mesh = sys.mesh();
    let spans: Vec<f64> = bounds
        .windows(2)
        .map(|w| mesh.node(w[1]) - mesh.node(w[0]))
        .collect();
    let sizes: Vec<f64> = particular
        .iter()
        .map(|c| c.iter().fold(0.0f64, |m, v| m.max(v.abs())))
        .collect();
    let e = envelope::exponents(dominant, &spans, &sizes);
    let size = m2 * (k_segments + 1);
    let mut a = Banded::zeros(size, 3 * d - 1, d)?;
    let mut rhs = vec![0.0; size];
    for i in 0..d {
        // x_0 = x_1 - Delta_0 = xa (e_0 = 0)
        a.set(i, i, 1.0);
        a.set(i, d + i, -1.0);
        rhs[i] = xa[i];
    }
    for (k, t) in maps.iter().enumerate() {
        // X_{k+1} - T X_k = c  ->  Y_{k+1} - 2^{e_k - e_{k+1}} T Y_k = 2^{-e_{k+1}} c
        let down = e[k] - e[k + 1];
        for i in 0..m2 {
            let r = d + m2 * k + i;
            for c in 0..m2 {
                a.set(r, m2 * k + c, -envelope::times_pow2(t[i * m2 + c], down));
            }
            a.set(r, m2 * (k + 1) + i, 1.0);
            if let Some(c) = particular.get(k) {
                rhs[r] = envelope::times_pow2(c[i], -e[k + 1]);
            }
        }
    }
    for i in 0..d {
        a.set(size - d + i, m2 * k_segments + i, 1.0);
        rhs[size - d + i] = envelope::times_pow2(xb[i], -e[k_segments]);
    }
    // The solution and PROBES sign vectors in one elimination: ||A^-1 w|| for random signs w
    // estimates ||A^-1|| (within a small factor), so rounding's amplification is known. The
    // estimate is taken with Delta in displacement units (Delta / (h omega), omega the largest
    // eigenvalue modulus, and its equations times 1/(h omega)), so that it measures the problem
    // rather than the ratio between the two kinds of unknown. A model with no rate faster than
    // 1 / (t2 - t1) (free masses: B = K = 0) has the horizon as its time scale.
    let (row_scale, col_scale) =
        displacement_units(d, k_segments, h * fastest.max(1.0 / mesh.horizon()));
    let norm = a.norm_inf_scaled(&row_scale, &col_scale);
    let cols = 1 + PROBES;
    let probes = banded::sign_probes(size, PROBES);
    let mut all = vec![0.0; size * cols];
    for i in 0..size {
        all[i * cols] = rhs[i];
        for p in 0..PROBES {
            // D_r^-1 w
            all[i * cols + 1 + p] = probes[i * PROBES + p] / row_scale[i];
        }
    }
    let ratio = a.solve_many_in_place(&mut all, cols)?;
    // D_c^-1 A^-1 D_r^-1 w
    let mut inverse = 0.0f64;
    for i in 0..size {
        for v in &all[i * cols + 1..(i + 1) * cols] {
            inverse = inverse.max((v / col_scale[i]).abs());
        }
    }
    let condition = norm * inverse;
    for i in 0..size {
        rhs[i] = all[i * cols];
    }
    for (k, &ek) in e.iter().enumerate() {
        for v in &mut rhs[m2 * k..m2 * (k + 1)] {
            *v = envelope::times_pow2(*v, ek);
        }
    }
    // Refused where rounding is amplified to the size of the answer (errors measured 0.001 to
    // 0.1 of eps times the estimate, benches/coupled_long_horizon.py: eps times it at 10 leaves
    // no correct digit) or a pivot vanished.
    if !(ratio > 16.0 * f64::EPSILON) || !(condition * f64::EPSILON < 10.0) {
        // The fastest modes feel the value at t2 only through e^{-spread T}, below the
        // rounding of the slowest in physical coordinates: not singular, but not solvable
        // in float64 without decoupling the modes.
        let spread = decay + dominant.min(0.0);
        let horizon = mesh.horizon();
        let message = if spread * horizon > SPREAD_LIMIT {
            format!(
                "the two-point problem of the coupled model cannot be solved in float64 on this horizon \
                 (condition estimate {condition:.3e}): its modes decay at {slowest:.4} to {decay:.4} 1/s, so the \
                 value at t2 reaches the fastest only through a factor e^-{gap:.0}, below the rounding of the \
                 slowest; use a shorter horizon, an initial value problem, or a modal decoupling",
                slowest = -dominant.min(0.0),
                gap = spread * horizon,
            )
        } else if !particular.is_empty() && -dominant * horizon > SPREAD_LIMIT {
            // With a load the scales follow the load's response, under which the homogeneous
            // solutions fall by e^-(decay T): the far value is reachable only through them.
            format!(
                "the loaded two-point problem of the coupled model cannot be solved in float64 on this horizon: \
                 its slowest mode decays at {slowest:.4} 1/s, so the value at t2 reaches t1 only through a factor \
                 e^-{gap:.0} against the load's response (ill conditioned as posed where that response is the \
                 far value); use an initial value problem or a horizon of fewer decay times",
                slowest = -dominant,
                gap = -dominant * horizon,
            )
        } else {
            "the two-point problem of the coupled model is singular on this horizon (the boundary values do not determine the solution)".into()
        };
        return Err(CoreError::Singular { row: 0, message });
    }

    x[..d].copy_from_slice(xa);
    let mut marched = 0;
    if side_by_side {
        // The segments of length `seg` side by side; a shorter last one after them.
        let full = (0..k_segments)
            .filter(|&k| bounds[k + 1] - bounds[k] == seg)
            .count();
        // Segment k writes nodes b_k + 1 ..= b_{k+1}: contiguous runs of `seg` nodes.
        let (_, rest) = x.split_at_mut((bounds[0] + 1) * d);
        let segments = rest
            .chunks_mut(seg * d)
            .take(full)
            .enumerate()
            .map(|(k, out)| (bounds[k], &rhs[m2 * k..m2 * (k + 1)], out))
            .collect();
        super::lanes::march_segments(&stp, segments, seg, parallel);
        // Each segment's first node holds its start, as in the march one after the other.
        for k in 0..full {
            let b = bounds[k];
            x[b * d..(b + 1) * d].copy_from_slice(&rhs[m2 * k..m2 * k + d]);
        }
        marched = full;
    }
    for k in marched..k_segments {
        let s0 = &rhs[m2 * k..m2 * (k + 1)];
        let mut st = BlockState::new(&s0[..d], &s0[d..]);
        let b = bounds[k];
        x[b * d..(b + 1) * d].copy_from_slice(&s0[..d]);
        let steps = bounds[k + 1] - b;
        march_any(
            &stp,
            &mut st,
            b,
            steps,
            Some(&mut x[(b + 1) * d..(b + 1 + steps) * d]),
            true,
        );
    }
    x[n * d..].copy_from_slice(xb);
    Ok(CoupledReport {
        solver: CoupledSolver::Shooting,
        fell_back: false,
        segments: k_segments,
        min_pivot_ratio: ratio,
        scaled_residual: f64::NAN,
        condition_estimate: condition,
    })
}
