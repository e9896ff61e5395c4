//! `CoreError` -> Python exceptions, panics -> `RuntimeError`, and fallible output arrays.

use std::panic::{catch_unwind, AssertUnwindSafe};

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PySlice;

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

/// Huge-page size on x86-64 and aarch64 Linux: the boundary large outputs start on.
const HUGE_PAGE: usize = 1 << 21;

/// A zero-filled float64 array of `n` entries from NumPy's own allocator; a failed allocation is
/// NumPy's `MemoryError`, not an abort. NumPy asks the kernel for huge pages on large arrays,
/// but the kernel backs only the 2 MiB-aligned stretches of an allocation with them. So an array
/// of at least two huge pages is a view that starts on a 2 MiB boundary of one that is a huge page
/// longer: its pages are faulted in a huge page at a time instead of 4 KiB at a time. The unused
/// head and tail are never written, so they take no memory.
pub(super) fn zeros(py: Python<'_>, n: usize) -> PyResult<Bound<'_, PyArray1<f64>>> {
    let zeros = py.import("numpy")?.getattr("zeros")?;
    let pad = HUGE_PAGE / std::mem::size_of::<f64>();
    if n.saturating_mul(std::mem::size_of::<f64>()) < 2 * HUGE_PAGE {
        return Ok(zeros.call1((n, "float64"))?.cast_into::<PyArray1<f64>>()?);
    }
    let len = n
        .checked_add(pad)
        .ok_or_else(|| PyMemoryError::new_err(format!("an array of {n} float64")))?;
    let raw = zeros
        .call1((len, "float64"))?
        .cast_into::<PyArray1<f64>>()?;
    let address = raw.data() as usize;
    let head = (HUGE_PAGE - address % HUGE_PAGE) % HUGE_PAGE / std::mem::size_of::<f64>();
    let view = raw.get_item(PySlice::new(py, head as isize, (head + n) as isize, 1))?;
    Ok(view.cast_into::<PyArray1<f64>>()?)
}

/// [`zeros`] of shape `(rows, cols)`, C-contiguous.
pub(super) fn zeros_2d(
    py: Python<'_>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let n = rows
        .checked_mul(cols)
        .ok_or_else(|| PyMemoryError::new_err(format!("an array of {rows} x {cols} float64")))?;
    Ok(zeros(py, n)?
        .call_method1("reshape", ((rows, cols),))?
        .cast_into::<PyArray2<f64>>()?)
}

/// A 1-D contiguous slice of a read-only array, or a `ValueError` naming it.
pub(super) fn slice<'a>(
    name: &str,
    a: &'a numpy::PyReadonlyArray1<'_, f64>,
) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name}: must be a contiguous float64 array")))
}
