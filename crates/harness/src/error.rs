//! Errors of the studies: every one names the study, file or input it is about.

/// Why a study failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HarnessError {
    /// A scene, body or file operation failed.
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// Building a grid failed.
    #[error(transparent)]
    Grid(#[from] sdf_grid::SdfError),
    /// A collision body or step was refused.
    #[error(transparent)]
    Collide(#[from] collide_core::CollideError),
    /// The fluid solver refused a parameter or the run blew up.
    #[error(transparent)]
    Sph(#[from] sph_core::SphError),
    /// A study's configuration or result that makes no sense.
    #[error("{context}: {message}")]
    Invalid {
        /// The study and the item, e.g. `table 1, predictive at dt 0.01`.
        context: String,
        /// What is wrong.
        message: String,
    },
}

/// The crate's result alias.
pub type Result<T, E = HarnessError> = std::result::Result<T, E>;
