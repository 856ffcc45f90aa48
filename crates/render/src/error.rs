//! Errors of drawing a run: every one names the file, directory or option it is about.

use std::path::PathBuf;

/// Why a run could not be drawn.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// A file of the run could not be read or made sense of (the scene crate's error,
    /// which names the file, the line and the field).
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// An option, a run directory or a value in it that makes no sense.
    #[error("{input}: {message}")]
    Invalid {
        /// The option or the file at fault (`camera`, `DIR/bodies.jsonl`).
        input: String,
        /// What is wrong.
        message: String,
    },
    /// An image could not be written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (part of the message, so not repeated as a cause).
        error: std::io::Error,
    },
    /// An image could not be encoded.
    #[error("{}: cannot encode the image: {message}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// What the encoder said.
        message: String,
    },
}

impl RenderError {
    /// An [`RenderError::Invalid`] of `input`.
    pub fn invalid(input: impl std::fmt::Display, message: impl Into<String>) -> Self {
        Self::Invalid {
            input: input.to_string(),
            message: message.into(),
        }
    }
}

/// The crate's result alias.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;
