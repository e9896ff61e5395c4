//! Python bindings: the only code that touches pyo3 and numpy. One typed description of a
//! problem crosses the boundary: a [`types::Mesh`], its conditions ([`types::Conditions`] for one
//! system, [`types::ArrayConditions`] for arrays of them), the solver options
//! ([`types::Options`], [`types::CoupledOptions`]) with every option already an enum, and a typed
//! report back ([`types::ModalReport`], [`types::CoupledReport`]). `tractor_fem.problem` builds
//! these once after validating the user's arguments; everything is re-checked here, and errors
//! come back as the exception family of `tractor_fem.errors`. Every entry point runs inside
//! [`errors::guarded`], so a panic is a `RuntimeError`, never a `PanicException`.

mod coupled;
mod errors;
mod linalg;
mod modal;
mod pool;
mod types;

/// The numerical core of tractor_fem (private; import from `tractor_fem`).
#[pyo3::pymodule]
mod _core {
    #[pymodule_export]
    use super::coupled::solve_coupled;
    #[pymodule_export]
    use super::coupled::solve_coupled_batch;
    #[pymodule_export]
    use super::linalg::all_finite;
    #[pymodule_export]
    use super::linalg::deflections;
    #[pymodule_export]
    use super::linalg::element_matrix;
    #[pymodule_export]
    use super::linalg::gauss_times;
    #[pymodule_export]
    use super::linalg::node_times;
    #[pymodule_export]
    use super::linalg::solve_tridiagonal;
    #[pymodule_export]
    use super::linalg::stack_rows;
    #[pymodule_export]
    use super::linalg::superpose;
    #[pymodule_export]
    use super::linalg::superpose_planes;
    #[pymodule_export]
    use super::modal::solve_modal;
    #[pymodule_export]
    use super::modal::solve_modal_batch;
    #[pymodule_export]
    use super::types::ArrayConditions;
    #[pymodule_export]
    use super::types::ConditionKind;
    #[pymodule_export]
    use super::types::Conditions;
    #[pymodule_export]
    use super::types::CoupledMethod;
    #[pymodule_export]
    use super::types::CoupledOptions;
    #[pymodule_export]
    use super::types::CoupledReport;
    #[pymodule_export]
    use super::types::Derivatives;
    #[pymodule_export]
    use super::types::Mesh;
    #[pymodule_export]
    use super::types::Method;
    #[pymodule_export]
    use super::types::ModalReport;
    #[pymodule_export]
    use super::types::Options;
    #[pymodule_export]
    use super::types::Pivoting;
    #[pymodule_export]
    use super::types::TridiagonalMethod;
}
