//! The one error type of the collision crates: every refusal names its input and what is wrong.

use sdf_grid::math::Real;

/// Why a collision pass refused to run. Nothing has been moved when one is returned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CollideError {
    /// A time step that is NaN, infinite, zero or negative.
    #[error("time step must be a positive finite number of seconds, got {0}")]
    InvalidTimeStep(Real),
    /// A thickness that is NaN, infinite or negative.
    #[error("thickness must be a finite non-negative number of metres, got {0}")]
    InvalidThickness(Real),
    /// A shell thickness the unsigned field cannot represent: interpolated across a cell
    /// that the surface passes through, an unsigned field never reaches zero, so a thinner
    /// level set has holes.
    #[error(
        "shell thickness {thickness} m is below the {minimum} m (h*sqrt(3)/2) that an unsigned \
         field with this cell size can represent; use a thicker shell or a finer grid"
    )]
    ThicknessBelowResolution {
        /// The requested thickness, metres.
        thickness: Real,
        /// The smallest accepted thickness, metres.
        minimum: Real,
    },
    /// A restitution coefficient outside [0, 1].
    #[error("restitution must be in [0, 1], got {0}")]
    InvalidRestitution(Real),
    /// A friction coefficient that is NaN, infinite or negative.
    #[error("friction coefficient must be a finite non-negative number, got {0}")]
    InvalidFriction(Real),
    /// Particle arrays of different lengths.
    #[error("{what} has {actual} entries but there are {expected} positions")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Number of positions.
        expected: usize,
        /// Entries in the other array.
        actual: usize,
    },
    /// A mode option outside its range.
    #[error("invalid option `{name}`: {reason}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A body motion that cannot be followed (not finite, or not a rigid motion).
    #[error("invalid body motion: {0}")]
    InvalidMotion(String),
    /// A combination of body and mode that the mode does not handle.
    #[error("unsupported: {0}")]
    Unsupported(&'static str),
}

/// Result alias of the collision crates.
pub type Result<T, E = CollideError> = std::result::Result<T, E>;
