//! tractor_fem's numerical core: Galerkin finite elements in time for the modal equations of
//! vehicle suspension models, and the linear algebra behind them.
//!
//! Pure Rust over slices; the Python bindings live in `py.rs` behind the `python` feature.
//!
//! Pipeline position: model -> modal analysis -> **Galerkin solve (here)** -> physical response.

// Index loops mirror the formulas; `!(x > 0.0)` is deliberate so that NaN is refused too.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod assembly;
pub mod banded;
pub mod batch;
mod compensated;
pub mod coupled;
mod envelope;
pub mod error;
pub mod modal_solver;
pub mod passes;
pub mod report;
mod shooting;
pub mod superpose;
pub mod tridiagonal;

#[cfg(feature = "python")]
mod py;

pub use assembly::{element_matrix, Mesh, ModalCoefficients, ModalSystem};
pub use error::{CoreError, CoreResult};
pub use modal_solver::{
    solve_modal, BoundaryMethod, Conditions, Derivatives, Pivoting, SolveOptions, SolveReport,
    SolverKind,
};
