//! Library errors as Python exceptions: bad input as `InputError` (a `ValueError`), a file
//! that cannot be read or written as `FileError` (an `OSError`), a run that blew up as
//! `SimulationError` (a `RuntimeError`), each with the fields of the library's error.

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyModule;
use scene::SceneError;

pyo3::create_exception!(
    thinwall,
    InputError,
    PyValueError,
    "Bad input: a malformed file, a value out of range, an array of the wrong shape.\n\n\
     ``str(e)`` is the message the command line prints; ``e.message`` is what is wrong,\n\
     ``e.file`` the file or input at fault, ``e.line`` and ``e.column`` its 1-based place\n\
     in that file and ``e.field`` the field (a JSON path such as ``bodies[0].shape.radius``,\n\
     a CSV column, an argument name), each ``None`` where the fault has none."
);
pyo3::create_exception!(
    thinwall,
    FileError,
    PyOSError,
    "A file or directory that could not be read or written; ``e.file`` names it."
);
pyo3::create_exception!(
    thinwall,
    SimulationError,
    PyRuntimeError,
    "A run that stopped because the fluid blew up or a pressure solve missed its tolerance."
);

/// Adds the exception types to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("FileError", py.get_type::<FileError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    Ok(())
}

/// Where a fault is, as the exception's attributes.
#[derive(Default)]
struct Place {
    file: Option<String>,
    line: Option<usize>,
    column: Option<usize>,
    field: Option<String>,
}

impl Place {
    /// The place of a fault in the file (or directory) `path`, with no line.
    fn file(path: impl std::fmt::Display) -> Self {
        Self {
            file: Some(path.to_string()),
            ..Self::default()
        }
    }
}

/// Builds the exception `E` with `text` as its message and the place's attributes.
fn raise<E: pyo3::PyTypeInfo>(py: Python<'_>, text: String, message: String, place: Place) -> PyErr {
    let err = PyErr::from_type(py.get_type::<E>(), (text,));
    let value = err.value(py);
    // Setting attributes on a fresh exception object cannot fail but for memory.
    let _ = value.setattr("message", message);
    let _ = value.setattr("file", place.file);
    let _ = value.setattr("line", place.line);
    let _ = value.setattr("column", place.column);
    let _ = value.setattr("field", place.field);
    err
}

/// An `InputError` about the argument `field` of a call, with no file.
pub fn bad_argument(field: &str, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| {
        raise::<InputError>(
            py,
            format!("field `{field}`: {message}"),
            message,
            Place {
                field: Some(field.to_string()),
                ..Place::default()
            },
        )
    })
}

/// The Python exception for a library error.
pub fn to_py(error: SceneError) -> PyErr {
    let text = error.to_string();
    Python::attach(|py| match error {
        SceneError::Io { path, error } => {
            raise::<FileError>(py, text, error.to_string(), Place::file(path.display()))
        }
        SceneError::Sdf { path, error } => {
            raise::<InputError>(py, text, error.to_string(), Place::file(path.display()))
        }
        SceneError::UnknownMeshFormat(path) => {
            raise::<InputError>(py, text.clone(), text, Place::file(path.display()))
        }
        SceneError::Json {
            path,
            line,
            column,
            field,
            message,
        } => raise::<InputError>(
            py,
            text,
            message,
            Place {
                file: Some(path.display().to_string()),
                line: Some(line),
                column: Some(column),
                field,
            },
        ),
        SceneError::Invalid {
            input,
            line,
            field,
            message,
        } => raise::<InputError>(
            py,
            text,
            message,
            Place {
                file: Some(input),
                line,
                column: None,
                field,
            },
        ),
        SceneError::Sph(sph_core::SphError::BlowUp { .. } | sph_core::SphError::NotConverged { .. }) => {
            raise::<SimulationError>(py, text.clone(), text, Place::default())
        }
        _ => raise::<InputError>(py, text.clone(), text, Place::default()),
    })
}

/// The Python exception for an error of `sdf-grid` about `input` (an argument or a file).
pub fn sdf_to_py(input: &str, error: sdf_grid::SdfError) -> PyErr {
    to_py(SceneError::Sdf {
        path: input.into(),
        error,
    })
}

/// The Python exception for an error of drawing a run.
pub fn render_to_py(error: render::RenderError) -> PyErr {
    use render::RenderError;
    let text = error.to_string();
    match error {
        RenderError::Scene(e) => to_py(e),
        RenderError::Invalid { input, message } => {
            // An option is named as the argument it came from, anything else as a file.
            let option = match input.as_str() {
                "size" => Some("size"),
                "preview size" => Some("preview_size"),
                "max speed" => Some("max_speed"),
                i if i.starts_with("camera `") => Some("camera"),
                _ => None,
            };
            let place = match option {
                Some(field) => Place {
                    field: Some(field.to_string()),
                    ..Place::default()
                },
                None => Place::file(input),
            };
            Python::attach(|py| raise::<InputError>(py, text, message, place))
        }
        RenderError::Io { path, error } => {
            Python::attach(|py| raise::<FileError>(py, text, error.to_string(), Place::file(path.display())))
        }
        RenderError::Encode { path, message } => {
            Python::attach(|py| raise::<FileError>(py, text, message, Place::file(path.display())))
        }
        _ => Python::attach(|py| raise::<InputError>(py, text.clone(), text, Place::default())),
    }
}
