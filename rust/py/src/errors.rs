//! The one mapping of core errors onto Python exceptions.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use saac_core::CoreError;

/// The one place core errors become Python exceptions, one class per variant:
///
/// | `CoreError`        | Python exception                                   |
/// |--------------------|----------------------------------------------------|
/// | `InvalidArgument`  | `ValueError` ("invalid {param}: ...; allowed: ...") |
/// | `Shape`            | `ValueError`                                       |
/// | `UnknownColour`    | `ValueError` (an index frame the palette has not learned) |
/// | `Torch`            | `RuntimeError` (libtorch's message)                |
/// | `Host`             | the Python exception it carries, unchanged (`RuntimeError` otherwise) |
///
/// Python errors met inside the binding (a failed ALE call, a wrong argument type) travel as
/// `Host`, so every binding function returns `Result<_, PyCoreError>` and uses `?` throughout.
/// A Rust panic is not an error value: pyo3 raises it as `pyo3_runtime.PanicException`.
pub(crate) struct PyCoreError(pub(crate) CoreError);

pub(crate) type CoreResult<T> = Result<T, PyCoreError>;

impl From<CoreError> for PyCoreError {
    fn from(e: CoreError) -> Self {
        PyCoreError(e)
    }
}

impl From<PyErr> for PyCoreError {
    fn from(e: PyErr) -> Self {
        PyCoreError(CoreError::Host(Box::new(e)))
    }
}

impl From<tch::TchError> for PyCoreError {
    fn from(e: tch::TchError) -> Self {
        PyCoreError(CoreError::Torch(e))
    }
}

impl From<PyCoreError> for PyErr {
    fn from(PyCoreError(e): PyCoreError) -> PyErr {
        match e {
            CoreError::InvalidArgument { .. } | CoreError::Shape { .. } | CoreError::UnknownColour => PyValueError::new_err(e.to_string()),
            CoreError::Torch(_) => PyRuntimeError::new_err(e.to_string()),
            CoreError::Host(inner) => match inner.downcast::<PyErr>() {
                Ok(py_err) => *py_err,
                Err(other) => PyRuntimeError::new_err(other.to_string()),
            },
        }
    }
}

/// A Python error as the core's `Host` error (inside [`Emulator`] calls, which return core results).
pub(crate) fn host<T>(r: PyResult<T>) -> saac_core::error::Result<T> {
    r.map_err(|e| CoreError::Host(Box::new(e)))
}
