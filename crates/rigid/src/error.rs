//! The error type of the rigid-body crate: every refusal names its input and what is wrong.

use collide_core::CollideError;
use sdf_grid::math::Real;

/// Why a body was not built, a load not applied or a step not taken. Nothing has changed
/// when one is returned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RigidError {
    /// A mass that is NaN, infinite, zero or negative.
    #[error("mass must be a positive finite number of kilograms, got {0}")]
    InvalidMass(Real),
    /// An inertia tensor that is not finite, not symmetric or not positive definite.
    #[error("inertia tensor (kg m^2, about the centre of mass) {0}")]
    InvalidInertia(String),
    /// An input (a position, velocity, load or gravity) or a result with a NaN or an
    /// infinite component.
    #[error("{what} must be finite, got {value}")]
    NotFinite {
        /// What the value is, with its unit and frame.
        what: &'static str,
        /// Its components.
        value: String,
    },
    /// A pose whose rotation quaternion is not of unit norm to 1e-9.
    #[error("the pose's rotation must be a unit quaternion, but its norm is {0}")]
    NotUnitRotation(Real),
    /// A time step that is NaN, infinite, zero or negative.
    #[error("time step must be a positive finite number of seconds, got {0}")]
    InvalidTimeStep(Real),
    /// A step whose angular velocity (taken at the step's midpoint orientation) did not
    /// settle: the body turns too far over one step for its inertia.
    #[error(
        "the step's angular velocity did not settle in {iterations} iterations (the body would \
         turn {turn} rad over the step); take a shorter step"
    )]
    Unsettled {
        /// Iterations tried.
        iterations: usize,
        /// The turn over the step of the last iterate, radians.
        turn: Real,
    },
    /// The step's motion, refused by `collide-core`: not expected, since the step checks
    /// every value the motion is built from first.
    #[error("the step's motion was refused: {0}")]
    Motion(#[from] CollideError),
}

/// Result alias of the rigid-body crate.
pub type Result<T, E = RigidError> = std::result::Result<T, E>;

/// `values` as `(a, b, c)`, for a message.
pub(crate) fn components(values: &[Real]) -> String {
    let parts: Vec<String> = values.iter().map(|v| v.to_string()).collect();
    format!("({})", parts.join(", "))
}

/// `Ok` when every component is finite, else [`RigidError::NotFinite`] naming `what`.
pub(crate) fn finite(what: &'static str, values: &[Real]) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(RigidError::NotFinite {
            what,
            value: components(values),
        })
    }
}
