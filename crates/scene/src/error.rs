//! Errors of scenes, bodies and their files: every one names the file or input it is about.

use std::path::PathBuf;

/// Why a scene, a body or a file operation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// A file could not be read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (part of the message, so not repeated as a cause).
        error: std::io::Error,
    },
    /// A mesh or grid cache file was refused by `sdf-grid`.
    #[error("{}: {error}", path.display())]
    Sdf {
        /// The file.
        path: PathBuf,
        /// What `sdf-grid` said (part of the message, so not repeated as a cause).
        error: sdf_grid::SdfError,
    },
    /// Building a grid failed.
    #[error(transparent)]
    Grid(#[from] sdf_grid::SdfError),
    /// A collision body or step was refused.
    #[error(transparent)]
    Collide(#[from] collide_core::CollideError),
    /// The fluid solver refused a parameter or the run blew up.
    #[error(transparent)]
    Sph(#[from] sph_core::SphError),
    /// A file whose name says neither OBJ nor STL.
    #[error("{}: unknown mesh format (expected a .obj or .stl file)", .0.display())]
    UnknownMeshFormat(PathBuf),
    /// A JSON document that does not parse, does not match its schema, or holds a value
    /// that a later check refuses.
    #[error("{}:{line}:{column}: {}{message}", path.display(), in_field(field.as_deref()))]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the fault.
        line: usize,
        /// 1-based column of the fault.
        column: usize,
        /// The JSON path of the field at fault (`bodies[0].shape.radius`), if it is inside
        /// one.
        field: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// An input that parsed but makes no sense.
    #[error("{input}{}: {}{message}", at_line(*line), in_field(field.as_deref()))]
    Invalid {
        /// The file, or the value or argument, at fault (`IN.csv`, `leak counter`).
        input: String,
        /// 1-based line in the file, where the fault has one.
        line: Option<usize>,
        /// The field at fault: a JSON path, a CSV column, an option.
        field: Option<String>,
        /// What is wrong.
        message: String,
    },
}

impl SceneError {
    /// An [`SceneError::Invalid`] of `input` at no particular line or field.
    pub fn invalid(input: impl std::fmt::Display, message: impl Into<String>) -> Self {
        Self::Invalid {
            input: input.to_string(),
            line: None,
            field: None,
            message: message.into(),
        }
    }

    /// An [`SceneError::Invalid`] of the field `field` of `input`.
    pub fn invalid_field(
        input: impl std::fmt::Display,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            input: input.to_string(),
            line: None,
            field: Some(field.into()),
            message: message.into(),
        }
    }
}

fn at_line(line: Option<usize>) -> String {
    line.map(|l| format!(":{l}")).unwrap_or_default()
}

fn in_field(field: Option<&str>) -> String {
    field.map(|f| format!("field `{f}`: ")).unwrap_or_default()
}

/// The crate's result alias.
pub type Result<T, E = SceneError> = std::result::Result<T, E>;
