//! The coupled physical equations `M x'' + B x' + K x = 0` of a `d`-degree-of-freedom model on
//! linear time elements, without modal decoupling.
//!
//! Every scalar coefficient of the element matrix of [`crate::assembly`] becomes a `d x d`
//! block, and the global system is block tridiagonal. On a uniform mesh of step `h`, interior
//! block row `i` reads `A x_{i-1} + D x_i + S x_{i+1} = 0` with
//!
//! ```text
//! A = -(M/h + K h/6) + B/2,   S = -(M/h + K h/6) - B/2,   A + D + S = R = -K h,   A - S = B.
//! ```
//!
//! As in the scalar core the rows are kept in *difference form*, `S Delta_i - A Delta_{i-1} +
//! R x_i = 0` with `Delta_i = x_{i+1} - x_i`, so that `D = 2M/h - 2Kh/3` is never formed and `B`
//! (which lives in `A - S`) is exact. Solved for the next increment:
//!
//! ```text
//! Delta_i = Delta_{i-1} + P Delta_{i-1} + Q x_i,   P = S^-1 B,   Q = S^-1 K h,
//! ```
//!
//! the correction `P Delta + Q x` is `O(h^2)` against `Delta`; `S` is constant on a uniform mesh
//! and is factored once (nalgebra LU), `P` and `Q` formed once, and the nodal values and
//! increments are accumulated with compensated (two-sum) arithmetic. The marching kernel is
//! monomorphised for fixed widths `d = 1..=6` (the loops unroll) with a dynamic fallback.
//!
//! Solvers:
//! - initial value problems: forward marching (the direction in which the modes of a damped
//!   model decay);
//! - two-point problems, [`CoupledMethod::Shooting`] (the default): segmented marching
//!   (multiple shooting) with `2d x 2d` transfer maps joined by a banded GEPP system, like
//!   [`crate::shooting`] for one mode: accurate at large `n`;
//! - [`CoupledMethod::BlockThomas`]: block elimination of the standard-form system over nalgebra
//!   blocks, with a pivot-growth / singular-block check; where it is unsafe it falls back to
//! - [`CoupledMethod::SparseLu`]: faer's sparse LU with partial pivoting on the assembled
//!   standard-form matrix (moderate sizes); its `U` diagonal is checked here, since faer does not
//!   report singularity. Both standard-form solvers round `D` and so carry a floor of about
//!   `eps M / (K h^2)` relative: they are for moderate element counts and cross-checks.

mod batch;
mod block_thomas;
mod marching;
mod shooting;
mod sparse_lu;
mod system;
#[cfg(test)]
mod tests;

pub use batch::{solve_coupled_batch, CoupledItem};
pub use sparse_lu::SPARSE_LU_MAX_UNKNOWNS;
pub use system::{
    scaled_residual, CoupledConditions, CoupledMethod, CoupledReport, CoupledSolver, CoupledSystem,
};

use block_thomas::block_thomas;
use marching::march_initial;
use shooting::shooting;
use sparse_lu::sparse_lu;

use crate::error::{try_zeroed, value_error, CoreError, CoreResult};

fn check_vec(name: &'static str, v: &[f64], d: usize) -> CoreResult<()> {
    if v.len() != d {
        return Err(CoreError::Shape {
            argument: name,
            expected: d,
            got: v.len(),
        });
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(value_error(name, format!("entry {i} is not finite")));
    }
    Ok(())
}

/// Solve the coupled problem into `x` (row-major `(n_elements + 1) x dof`).
pub fn solve_coupled_into(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    method: CoupledMethod,
    residual: bool,
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    sys.validate()?;
    let d = sys.dof;
    let n = sys.n_elements;
    let total = (n + 1)
        .checked_mul(d)
        .ok_or(CoreError::Memory { bytes: usize::MAX })?;
    if x.len() != total {
        return Err(CoreError::Shape {
            argument: "x",
            expected: total,
            got: x.len(),
        });
    }
    let mut report = match cond {
        CoupledConditions::Initial { value, rate } => {
            check_vec("initial[0]", value, d)?;
            check_vec("initial[1]", rate, d)?;
            march_initial(sys, value, rate, x)?
        }
        CoupledConditions::Boundary { start, end } => {
            check_vec("boundary[0]", start, d)?;
            check_vec("boundary[1]", end, d)?;
            match method {
                CoupledMethod::Auto | CoupledMethod::Shooting => shooting(sys, start, end, x)?,
                CoupledMethod::BlockThomas => match block_thomas(sys, start, end, x)? {
                    Some(r) => r,
                    None => {
                        let mut r = sparse_lu(sys, start, end, x)?;
                        r.fell_back = true;
                        r
                    }
                },
                CoupledMethod::SparseLu => sparse_lu(sys, start, end, x)?,
            }
        }
    };
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(CoreError::Overflow {
            message: format!(
                "the coupled solution is not representable in float64 (first at node {})",
                i / d
            ),
        });
    }
    if residual {
        if let CoupledConditions::Boundary { start, end } = cond {
            report.scaled_residual = scaled_residual(sys, start, end, x);
        }
    }
    Ok(report)
}

/// Allocate and solve.
pub fn solve_coupled(
    sys: &CoupledSystem,
    cond: CoupledConditions,
    method: CoupledMethod,
    residual: bool,
) -> CoreResult<(Vec<f64>, CoupledReport)> {
    let mut x = try_zeroed((sys.n_elements + 1).saturating_mul(sys.dof))?;
    let r = solve_coupled_into(sys, cond, method, residual, &mut x)?;
    Ok((x, r))
}
