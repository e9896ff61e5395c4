//! The one error type of the numerical core. No pyo3 here: the bindings map it to Python.

use std::fmt;

/// Everything the core can refuse. Each variant names the offending argument so that the
/// Python layer can pass the message through unchanged.
#[derive(Debug, Clone, PartialEq)]
pub enum CoreError {
    /// An argument has the wrong length or an inconsistent size.
    Shape {
        argument: &'static str,
        expected: usize,
        got: usize,
    },
    /// An argument is outside its allowed range (non-finite, non-positive, ...).
    Value {
        argument: &'static str,
        message: String,
    },
    /// The linear system is singular (or numerically so) at the given row.
    Singular { row: usize, message: String },
    /// The solution is not representable in float64 (it overflows).
    Overflow { message: String },
    /// A buffer of this many bytes could not be reserved.
    Memory { bytes: usize },
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::Shape {
                argument,
                expected,
                got,
            } => write!(f, "{argument}: expected length {expected}, got {got}"),
            CoreError::Value { argument, message } => write!(f, "{argument}: {message}"),
            CoreError::Singular { row, message } => {
                write!(f, "singular system at row {row}: {message}")
            }
            CoreError::Overflow { message } => write!(f, "overflow: {message}"),
            CoreError::Memory { bytes } => {
                write!(f, "cannot allocate {bytes} bytes for the solve")
            }
        }
    }
}

impl std::error::Error for CoreError {}

pub type CoreResult<T> = Result<T, CoreError>;

/// A zero-filled vector of `len` floats, or `CoreError::Memory` instead of an abort. The
/// memory comes zeroed from the allocator (fresh pages of a large vector are not written
/// twice).
pub fn try_zeroed(len: usize) -> CoreResult<Vec<f64>> {
    let bytes = len.saturating_mul(std::mem::size_of::<f64>());
    if len == 0 {
        return Ok(Vec::new());
    }
    let layout = std::alloc::Layout::array::<f64>(len).map_err(|_| CoreError::Memory { bytes })?;
    // SAFETY: `layout` has a non-zero size.
    let ptr = unsafe { std::alloc::alloc_zeroed(layout) }.cast::<f64>();
    if ptr.is_null() {
        return Err(CoreError::Memory { bytes });
    }
    // SAFETY: `ptr` was allocated by the global allocator with the layout of `len` floats
    // (the one `Vec<f64>` of capacity `len` frees with), and all-zero bytes are `0.0`.
    Ok(unsafe { Vec::from_raw_parts(ptr, len, len) })
}

pub(crate) fn value_error(argument: &'static str, message: impl Into<String>) -> CoreError {
    CoreError::Value {
        argument,
        message: message.into(),
    }
}
