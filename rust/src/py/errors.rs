//! `CoreError` -> Python exceptions, panics -> `RuntimeError`, and fallible output arrays.

use std::panic::{catch_unwind, AssertUnwindSafe};

use numpy::PyArray1;
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::error::CoreError;

fn errors_class(py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
    Ok(py.import("tractor_fem.errors")?.getattr(name)?.unbind())
}

fn family_error(name: &str, message: String) -> PyErr {
    Python::attach(|py| match errors_class(py, name) {
        Ok(cls) => PyErr::from_value(
            cls.bind(py)
                .call1((message,))
                .unwrap_or_else(|err| err.into_value(py).into_bound(py).into_any()),
        ),
        Err(err) => err,
    })
}

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        let message = e.to_string();
        match e {
            CoreError::Shape { .. } | CoreError::Value { .. } => PyValueError::new_err(message),
            CoreError::Memory { .. } => PyMemoryError::new_err(message),
            CoreError::Singular { .. } => family_error("SingularSystemError", message),
            CoreError::Overflow { .. } => family_error("SolutionOverflowError", message),
        }
    }
}

/// Run a binding body; a panic anywhere below (including rayon workers, whose panics resume on
/// the calling thread) becomes a `RuntimeError` naming the entry point instead of a
/// `PanicException`, which `except Exception` would not catch.
pub(super) fn guarded<T>(entry: &str, body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown cause".to_string());
            Err(PyRuntimeError::new_err(format!(
                "{entry}: internal error in the numerical core ({what}); please report it"
            )))
        }
    }
}

/// A zero-filled float64 array of `n` entries from NumPy's own allocator (which asks the kernel
/// for huge pages on large arrays); a failed allocation is NumPy's `MemoryError`, not an abort.
pub(super) fn zeros(py: Python<'_>, n: usize) -> PyResult<Bound<'_, PyArray1<f64>>> {
    let arr = py
        .import("numpy")?
        .getattr("zeros")?
        .call1((n, "float64"))?;
    Ok(arr.cast_into::<PyArray1<f64>>()?)
}

/// A 1-D contiguous slice of a read-only array, or a `ValueError` naming it.
pub(super) fn slice<'a>(
    name: &str,
    a: &'a numpy::PyReadonlyArray1<'_, f64>,
) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name}: must be a contiguous float64 array")))
}
