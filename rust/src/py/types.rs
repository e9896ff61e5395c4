//! The typed boundary: enums for every option, the mesh, the conditions, the options and the
//! reports, as frozen Python classes of `tractor_fem._core`. `tractor_fem.problem` builds them
//! from validated user input; the constructors here re-check what the core relies on.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::assembly::Mesh as CoreMesh;
use crate::coupled::{CoupledMethod as CoreCoupledMethod, CoupledReport as CoreCoupledReport};
use crate::error::CoreError;
use crate::modal_solver::{
    BoundaryMethod, Conditions as CoreConditions, Derivatives as CoreDerivatives,
    Pivoting as CorePivoting, SolveOptions, SolveReport,
};

/// Largest `threads=` the bindings accept (the Python layer caps it at the available cores).
pub(super) const MAX_THREADS: usize = 10_000;

/// Declares an option enum of `tractor_fem._core` (frozen, compared by value, its members in
/// SCREAMING_SNAKE_CASE) and, with `=> CoreType`, the `From` into the core's enum, member by
/// member of the same name.
macro_rules! option_enum {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident),+ $(,)? }) => {
        $(#[$doc])*
        #[pyclass(
            eq,
            frozen,
            rename_all = "SCREAMING_SNAKE_CASE",
            module = "tractor_fem._core"
        )]
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum $name {
            $($(#[$vdoc])* $variant),+
        }
    };
    ($(#[$doc:meta])* $name:ident => $core:ident { $($variant:ident),+ $(,)? }) => {
        option_enum! { $(#[$doc])* $name { $($variant),+ } }

        impl From<$name> for $core {
            fn from(v: $name) -> Self {
                match v {
                    $($name::$variant => $core::$variant),+
                }
            }
        }
    };
}

option_enum! {
    /// Which conditions close the problem.
    ConditionKind {
        /// Values at t1 and t2 (the paper's two-point problem).
        Boundary,
        /// Value and rate at t1.
        Initial,
    }
}

option_enum! {
    /// Two-point algorithm of a modal solve.
    Method => BoundaryMethod { Auto, Elimination, Shooting }
}

option_enum! {
    /// Row interchanges in the modal elimination.
    Pivoting => CorePivoting { Auto, Never }
}

option_enum! {
    /// Recovery of velocity and acceleration in a modal solve.
    Derivatives => CoreDerivatives { None, Forward, Central, Flux }
}

option_enum! {
    /// Two-point algorithm of a coupled solve.
    CoupledMethod => CoreCoupledMethod { Auto, Shooting, BlockThomas, SparseLu }
}

option_enum! {
    /// Algorithm of a general tridiagonal solve.
    TridiagonalMethod { Auto, Thomas, Pivoted }
}

/// The time mesh: `n_elements` equal elements on `[t1, t2]` (s), or the node times `nodes`
/// (then `t1 = nodes[0]`, `t2 = nodes[-1]`), the same names as the core's `Mesh::Uniform`.
#[pyclass(frozen, module = "tractor_fem._core")]
pub struct Mesh {
    #[pyo3(get)]
    t1: f64,
    #[pyo3(get)]
    t2: f64,
    #[pyo3(get)]
    n_elements: usize,
    #[pyo3(get)]
    nodes: Option<Py<PyArray1<f64>>>,
}

#[pymethods]
impl Mesh {
    #[new]
    #[pyo3(signature = (*, t1, t2, n_elements, nodes=None))]
    fn new(
        py: Python<'_>,
        t1: f64,
        t2: f64,
        n_elements: usize,
        nodes: Option<Bound<'_, PyArray1<f64>>>,
    ) -> PyResult<Self> {
        let mesh = Mesh {
            t1,
            t2,
            n_elements,
            nodes: nodes.map(|a| a.unbind()),
        };
        let ro = mesh.readonly_nodes(py)?;
        mesh.core(node_slice(&ro)?)?.validate()?;
        drop(ro);
        Ok(mesh)
    }

    fn __repr__(&self) -> String {
        match &self.nodes {
            Some(_) => format!("Mesh(nodes=<{} node times>)", self.n_elements + 1),
            None => format!(
                "Mesh(t1={}, t2={}, n_elements={})",
                self.t1, self.t2, self.n_elements
            ),
        }
    }
}

impl Mesh {
    /// A read-only borrow of the node times (kept alive while the core uses the slice).
    pub(super) fn readonly_nodes<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<PyReadonlyArray1<'py, f64>>> {
        self.nodes
            .as_ref()
            .map(|a| {
                a.bind(py)
                    .try_readonly()
                    .map_err(|e| PyValueError::new_err(format!("nodes: {e}")))
            })
            .transpose()
    }

    pub(super) fn t1(&self) -> f64 {
        self.t1
    }

    pub(super) fn t2(&self) -> f64 {
        self.t2
    }

    pub(super) fn n_elements(&self) -> usize {
        self.n_elements
    }

    /// The core's mesh over `nodes` (the slice of [`Mesh::readonly_nodes`]).
    pub(super) fn core<'a>(&self, nodes: Option<&'a [f64]>) -> PyResult<CoreMesh<'a>> {
        Ok(match nodes {
            Some(t) if t.len() != self.n_elements.saturating_add(1) => {
                return Err(CoreError::Shape {
                    argument: "nodes",
                    expected: self.n_elements.saturating_add(1),
                    got: t.len(),
                }
                .into())
            }
            Some(t) => CoreMesh::Nodes(t),
            None => CoreMesh::Uniform {
                t1: self.t1,
                t2: self.t2,
                n_elements: self.n_elements,
            },
        })
    }
}

pub(super) fn node_slice<'a>(
    ro: &'a Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Option<&'a [f64]>> {
    match ro {
        Some(a) => Ok(Some(super::errors::slice("nodes", a)?)),
        None => Ok(None),
    }
}

/// The two conditions of one modal equation: `(eta(t1), eta(t2))` or `(eta(t1), eta'(t1))`.
#[pyclass(frozen, module = "tractor_fem._core")]
pub struct Conditions {
    #[pyo3(get)]
    kind: ConditionKind,
    #[pyo3(get)]
    first: f64,
    #[pyo3(get)]
    second: f64,
}

#[pymethods]
impl Conditions {
    #[new]
    #[pyo3(signature = (*, kind, first, second))]
    fn new(kind: &Bound<'_, ConditionKind>, first: f64, second: f64) -> PyResult<Self> {
        let kind = *kind.get();
        let c = Conditions {
            kind,
            first,
            second,
        };
        c.core().validate_values()?;
        Ok(c)
    }

    fn __repr__(&self) -> String {
        format!(
            "Conditions(kind={:?}, first={}, second={})",
            self.kind, self.first, self.second
        )
    }
}

trait ValidateValues {
    fn validate_values(&self) -> PyResult<()>;
}

impl ValidateValues for CoreConditions {
    fn validate_values(&self) -> PyResult<()> {
        let (a, b, name) = match *self {
            CoreConditions::Boundary { start, end } => (start, end, "boundary"),
            CoreConditions::Initial { value, rate } => (value, rate, "initial"),
        };
        if !(a.is_finite() && b.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{name}: values must be finite, got ({a}, {b})"
            )));
        }
        Ok(())
    }
}

impl Conditions {
    pub(super) fn core(&self) -> CoreConditions {
        modal_conditions(self.kind, self.first, self.second)
    }
}

pub(super) fn modal_conditions(kind: ConditionKind, first: f64, second: f64) -> CoreConditions {
    match kind {
        ConditionKind::Boundary => CoreConditions::Boundary {
            start: first,
            end: second,
        },
        ConditionKind::Initial => CoreConditions::Initial {
            value: first,
            rate: second,
        },
    }
}

/// Conditions given as two arrays of equal length: one entry per system (modal batch), per
/// coordinate (coupled solve), or per set and coordinate, row-major (coupled batch).
#[pyclass(frozen, module = "tractor_fem._core")]
pub struct ArrayConditions {
    #[pyo3(get)]
    kind: ConditionKind,
    #[pyo3(get)]
    first: Py<PyArray1<f64>>,
    #[pyo3(get)]
    second: Py<PyArray1<f64>>,
}

#[pymethods]
impl ArrayConditions {
    #[new]
    #[pyo3(signature = (*, kind, first, second))]
    fn new(
        kind: &Bound<'_, ConditionKind>,
        first: Bound<'_, PyArray1<f64>>,
        second: Bound<'_, PyArray1<f64>>,
    ) -> PyResult<Self> {
        if first.len() != second.len() {
            return Err(CoreError::Shape {
                argument: "second",
                expected: first.len(),
                got: second.len(),
            }
            .into());
        }
        Ok(ArrayConditions {
            kind: *kind.get(),
            first: first.unbind(),
            second: second.unbind(),
        })
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        self.first.bind(py).len()
    }
}

impl ArrayConditions {
    pub(super) fn kind(&self) -> ConditionKind {
        self.kind
    }

    pub(super) fn readonly<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(PyReadonlyArray1<'py, f64>, PyReadonlyArray1<'py, f64>)> {
        let ro = |a: &Py<PyArray1<f64>>, name: &str| {
            a.bind(py)
                .try_readonly()
                .map_err(|e| PyValueError::new_err(format!("conditions.{name}: {e}")))
        };
        Ok((ro(&self.first, "first")?, ro(&self.second, "second")?))
    }
}

fn check_threads(threads: Option<usize>) -> PyResult<()> {
    match threads {
        Some(t) if t == 0 || t > MAX_THREADS => Err(PyValueError::new_err(format!(
            "threads: must be between 1 and {MAX_THREADS}, got {t}"
        ))),
        _ => Ok(()),
    }
}

/// Options of a modal solve (single or batch).
#[pyclass(frozen, module = "tractor_fem._core")]
pub struct Options {
    #[pyo3(get)]
    method: Method,
    #[pyo3(get)]
    pivoting: Pivoting,
    #[pyo3(get)]
    derivatives: Derivatives,
    #[pyo3(get)]
    check_residual: bool,
    #[pyo3(get)]
    threads: Option<usize>,
}

#[pymethods]
impl Options {
    #[new]
    #[pyo3(signature = (*, method, pivoting, derivatives, check_residual, threads))]
    fn new(
        method: &Bound<'_, Method>,
        pivoting: &Bound<'_, Pivoting>,
        derivatives: &Bound<'_, Derivatives>,
        check_residual: bool,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        check_threads(threads)?;
        Ok(Options {
            method: *method.get(),
            pivoting: *pivoting.get(),
            derivatives: *derivatives.get(),
            check_residual,
            threads,
        })
    }
}

impl Options {
    pub(super) fn threads(&self) -> Option<usize> {
        self.threads
    }

    pub(super) fn core(&self) -> SolveOptions {
        SolveOptions {
            method: self.method.into(),
            pivoting: self.pivoting.into(),
            derivatives: self.derivatives.into(),
            residual: self.check_residual,
            parallel: self.threads != Some(1),
        }
    }
}

/// Options of a coupled solve (single or batch).
#[pyclass(frozen, module = "tractor_fem._core")]
pub struct CoupledOptions {
    #[pyo3(get)]
    method: CoupledMethod,
    #[pyo3(get)]
    check_residual: bool,
    #[pyo3(get)]
    threads: Option<usize>,
}

#[pymethods]
impl CoupledOptions {
    #[new]
    #[pyo3(signature = (*, method, check_residual, threads))]
    fn new(
        method: &Bound<'_, CoupledMethod>,
        check_residual: bool,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        check_threads(threads)?;
        Ok(CoupledOptions {
            method: *method.get(),
            check_residual,
            threads,
        })
    }
}

impl CoupledOptions {
    pub(super) fn threads(&self) -> Option<usize> {
        self.threads
    }

    pub(super) fn check_residual(&self) -> bool {
        self.check_residual
    }

    pub(super) fn core_method(&self) -> CoreCoupledMethod {
        self.method.into()
    }
}

/// Diagnostics of one modal solve (see `tractor_fem.ModalReport`).
#[pyclass(frozen, module = "tractor_fem._core")]
pub struct ModalReport {
    /// "marching", "thomas", "pivoted" or "shooting".
    #[pyo3(get)]
    solver: &'static str,
    #[pyo3(get)]
    scaled_residual: f64,
    #[pyo3(get)]
    condition_estimate: f64,
    #[pyo3(get)]
    interchanges: usize,
    #[pyo3(get)]
    min_pivot_ratio: f64,
    #[pyo3(get)]
    eliminated_from_end: bool,
}

impl From<&SolveReport> for ModalReport {
    fn from(r: &SolveReport) -> Self {
        ModalReport {
            solver: r.solver.name(),
            scaled_residual: r.scaled_residual,
            condition_estimate: r.condition_estimate,
            interchanges: r.interchanges,
            min_pivot_ratio: r.min_pivot_ratio,
            eliminated_from_end: r.from_end,
        }
    }
}

/// Diagnostics of one coupled solve (see `tractor_fem.CoupledReport`).
#[pyclass(frozen, module = "tractor_fem._core")]
pub struct CoupledReport {
    /// "marching", "shooting", "block_thomas" or "sparse_lu".
    #[pyo3(get)]
    solver: &'static str,
    #[pyo3(get)]
    fell_back: bool,
    #[pyo3(get)]
    segments: usize,
    #[pyo3(get)]
    condition_estimate: f64,
    #[pyo3(get)]
    min_pivot_ratio: f64,
    #[pyo3(get)]
    scaled_residual: f64,
}

impl From<&CoreCoupledReport> for CoupledReport {
    fn from(r: &CoreCoupledReport) -> Self {
        CoupledReport {
            solver: r.solver.name(),
            fell_back: r.fell_back,
            segments: r.segments,
            condition_estimate: r.condition_estimate,
            min_pivot_ratio: r.min_pivot_ratio,
            scaled_residual: r.scaled_residual,
        }
    }
}
