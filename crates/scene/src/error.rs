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
    /// A JSON document that does not parse or does not match its schema.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the fault.
        line: usize,
        /// 1-based column of the fault.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// An input that parsed but makes no sense.
    #[error("{context}: {message}")]
    Invalid {
        /// The file and field, or the argument.
        context: String,
        /// What is wrong.
        message: String,
    },
}

/// The crate's result alias.
pub type Result<T, E = SceneError> = std::result::Result<T, E>;
