//! What a modal solve reports back: which algorithm ran and its diagnostics. A leaf module
//! shared by the elimination (`modal_solver`) and the segmented marching (`shooting`).

/// Which algorithm produced the nodal values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverKind {
    /// Forward substitution of the lower-banded initial value system.
    Marching,
    /// Tridiagonal elimination without interchanges.
    Thomas,
    /// Tridiagonal elimination with row interchanges (partial pivoting).
    Pivoted,
    /// Segmented marching joined by a small banded system (multiple shooting).
    Shooting,
}

impl SolverKind {
    pub fn name(&self) -> &'static str {
        match self {
            SolverKind::Marching => "marching",
            SolverKind::Thomas => "thomas",
            SolverKind::Pivoted => "pivoted",
            SolverKind::Shooting => "shooting",
        }
    }
}

/// Diagnostics of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    pub solver: SolverKind,
    /// The elimination ran from `t2` towards `t1` (damped two-point problems).
    pub from_end: bool,
    /// Number of row interchanges made.
    pub interchanges: usize,
    /// Smallest ratio |pivot| / |competing sub-diagonal| met in the elimination (below 1, gtsv
    /// would interchange); `inf` when not applicable.
    pub min_pivot_ratio: f64,
    /// `||b - A x||_inf / (||A||_inf ||x||_inf eps)`; NaN when not computed.
    pub scaled_residual: f64,
    /// Estimate of the amplification of relative errors by the two-point problem, large near a
    /// singular horizon (`omega_d (t2 - t1)` a multiple of pi); NaN for initial value problems.
    pub condition_estimate: f64,
}
