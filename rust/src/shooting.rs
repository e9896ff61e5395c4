//! Two-point problems of oscillatory modes (complex characteristic roots) by segmented marching
//! (multiple shooting): the time rows are cut into segments; in each, the interior recurrence is
//! marched from two unit states (and from rest under the load) to get the segment's affine
//! transfer map; a small banded system joins the segments and imposes both boundary values;
//! a last march from each segment's solved start state writes the nodal values.
//!
//! Why not elimination: the near-pinned homogeneous solution of an oscillatory mode has zeros
//! inside the window, and Thomas-style back substitution amplifies the rounding made near each
//! zero by `1 / (omega h)`. Marching in the direction in which the modes decay never amplifies
//! rounding; the segments keep the transfer maps well conditioned on long horizons.

use crate::assembly::{ModalSystem, Row};
use crate::banded::Banded;
use crate::error::{value_error, CoreError, CoreResult};
use crate::modal_solver::{Compensated, SolveReport, SolverKind};

/// Longest segment, in rows.
const SEGMENT_ROWS: usize = 1 << 20;
/// Largest envelope decay exp(-alpha L h) allowed across one segment, as its logarithm.
const SEGMENT_DECAY: f64 = 40.0;

/// The interior rows seen in marching orientation (time reversed for negative damping).
struct Oriented<'a> {
    sys: &'a ModalSystem<'a>,
    reversed: bool,
    n: usize,
}

impl Oriented<'_> {
    #[inline(always)]
    fn row(&self, j: usize) -> Row {
        if self.reversed {
            let r = self.sys.interior_row(self.n - j);
            Row {
                lower: r.upper,
                upper: r.lower,
                gap: -r.gap,
                sum: r.sum,
                load: r.load,
            }
        } else {
            self.sys.interior_row(j)
        }
    }
    #[inline(always)]
    fn node(&self, j: usize) -> usize {
        if self.reversed {
            self.n - j
        } else {
            j
        }
    }
}

/// State at node j: (eta_j, Delta_{j-1}), each carried with compensation.
#[derive(Clone, Copy)]
struct State {
    eta: Compensated,
    delta: Compensated,
}

impl State {
    fn new(eta: f64, delta: f64) -> Self {
        State {
            eta: Compensated::new(eta),
            delta: Compensated::new(delta),
        }
    }
    /// Apply row j: Delta_j = Delta_{j-1} + (g Delta_{j-1} - r eta_j + f) / S; eta_{j+1} = eta_j + Delta_j.
    #[inline(always)]
    fn step(&mut self, row: &Row, load: bool) {
        let f = if load { row.load } else { 0.0 };
        self.delta
            .add((row.gap * self.delta.value() - row.sum * self.eta.value() + f) / row.upper);
        self.eta.add_compensated(self.delta);
    }
}

/// Solve the two-point problem `eta(t1) = start`, `eta(t2) = end` for a mode with complex roots.
pub(crate) fn solve_boundary_segmented(
    sys: &ModalSystem,
    start: f64,
    end: f64,
    eta: &mut [f64],
) -> CoreResult<SolveReport> {
    let n = sys.n_elements();
    let reversed = sys.coef.damping < 0.0;
    let o = Oriented { sys, reversed, n };
    let (near, far) = if reversed { (end, start) } else { (start, end) };
    let has_load = sys.load.is_some();
    if n == 1 {
        eta[o.node(0)] = near;
        eta[o.node(1)] = far;
        return Ok(report(1.0));
    }

    // Segment boundaries b_0 = 1 < ... < b_K = n (states live at these nodes).
    let m = sys.coef.mass;
    let alpha = sys.coef.damping.abs() / (2.0 * m);
    let h_max = (1..=n)
        .step_by((n / 64).max(1))
        .map(|e| sys.mesh.element_length(e))
        .fold(0.0f64, f64::max)
        .max(sys.mesh.horizon() / n as f64);
    let by_decay = if alpha > 0.0 {
        ((SEGMENT_DECAY / (alpha * h_max)) as usize).max(16)
    } else {
        usize::MAX
    };
    let rows = n - 1;
    let seg_len = SEGMENT_ROWS.min(by_decay).min(rows).max(1);
    let k_segments = rows.div_ceil(seg_len);
    let bounds: Vec<usize> = (0..=k_segments).map(|k| (1 + k * seg_len).min(n)).collect();

    // Transfer maps X_{k+1} = T_k X_k + p_k, X = (eta, Delta).
    let mut maps: Vec<([[f64; 2]; 2], [f64; 2])> = Vec::with_capacity(k_segments);
    for k in 0..k_segments {
        let (mut u, mut v) = (State::new(1.0, 0.0), State::new(0.0, 1.0));
        let mut p = State::new(0.0, 0.0);
        for j in bounds[k]..bounds[k + 1] {
            let row = o.row(j);
            u.step(&row, false);
            v.step(&row, false);
            if has_load {
                p.step(&row, true);
            }
        }
        let t = [
            [u.eta.value(), v.eta.value()],
            [u.delta.value(), v.delta.value()],
        ];
        let pk = [p.eta.value(), p.delta.value()];
        if t.iter().flatten().chain(pk.iter()).any(|x| !x.is_finite()) {
            return Err(CoreError::Overflow {
                message: "a segment transfer map overflowed".into(),
            });
        }
        maps.push((t, pk));
    }

    // Reduced system: unknowns X_0..X_K (2 each); rows BC0, segments, BCN.
    let size = 2 * (k_segments + 1);
    let mut a = Banded::zeros(size, 2, 2)?;
    let mut rhs = vec![0.0; size];
    // BC0: eta_0 = eta_1 - Delta_0 = near.
    a.set(0, 0, 1.0);
    a.set(0, 1, -1.0);
    rhs[0] = near;
    for (k, (t, pk)) in maps.iter().enumerate() {
        for i in 0..2 {
            let r = 1 + 2 * k + i;
            a.set(r, 2 * k, -t[i][0]);
            a.set(r, 2 * k + 1, -t[i][1]);
            a.set(r, 2 * k + 2 + i, 1.0);
            rhs[r] = pk[i];
        }
    }
    a.set(size - 1, 2 * k_segments, 1.0);
    rhs[size - 1] = far;
    a.solve_in_place(&mut rhs)?;

    // Condition indicator: the near-pinned homogeneous solution u (eta_0 = 0, Delta_0 = 1),
    // with its decay envelope removed; nu = |u(t2)| h omega_d is |sin(omega_d T)| for a
    // uniform mesh, zero at a singular horizon.
    let omega_d = (sys.coef.stiffness / m - alpha * alpha).max(0.0).sqrt();
    let mut x = [1.0f64, 1.0];
    for (k, (t, _)) in maps.iter().enumerate() {
        let span = (sys.mesh.node(bounds[k + 1]) - sys.mesh.node(bounds[k])).abs();
        let grow = (alpha * span).exp();
        x = [
            grow * (t[0][0] * x[0] + t[0][1] * x[1]),
            grow * (t[1][0] * x[0] + t[1][1] * x[1]),
        ];
    }
    let span0 = (sys.mesh.node(o.node(1)) - sys.mesh.node(o.node(0))).abs();
    let nu = (x[0] * (alpha * span0).exp()).abs()
        * sys.mesh.element_length(1).min(sys.mesh.element_length(n))
        * omega_d;
    let h_ratio = sys.mesh.horizon() / n as f64 / h_max.max(f64::MIN_POSITIVE);
    let nu = nu / h_ratio.max(f64::MIN_POSITIVE);
    let condition = if nu >= 1.0 { 1.0 } else { 1.0 / nu };
    if !condition.is_finite() || nu < 16.0 * f64::EPSILON {
        return Err(CoreError::Singular {
            row: o.node(n - 1),
            message: "the horizon makes the two-point problem singular (omega_d (t2 - t1) a multiple of pi)".into(),
        });
    }

    // Final march from each solved state, writing the nodal values.
    eta[o.node(0)] = near;
    for k in 0..k_segments {
        let mut s = State::new(rhs[2 * k], rhs[2 * k + 1]);
        eta[o.node(bounds[k])] = s.eta.hi;
        for j in bounds[k]..bounds[k + 1] {
            s.step(&o.row(j), has_load);
            eta[o.node(j + 1)] = s.eta.hi;
        }
    }
    eta[o.node(n)] = far;
    if let Some(i) = eta.iter().position(|v| !v.is_finite()) {
        return Err(value_error(
            "boundary",
            format!("the two-point solution is not finite at node {i}"),
        ));
    }
    Ok(report(condition))
}

fn report(condition: f64) -> SolveReport {
    SolveReport {
        solver: SolverKind::Shooting,
        from_end: false,
        interchanges: 0,
        min_pivot_ratio: f64::INFINITY,
        scaled_residual: f64::NAN,
        condition_estimate: condition,
    }
}
