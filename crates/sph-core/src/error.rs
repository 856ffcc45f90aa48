//! Errors of the fluid solver: bad parameters, runs that blew up, walls that failed.

use crate::math::Real;

/// What went wrong in a simulation step, with enough context to find the cause.
///
/// Non-exhaustive, so that a new kind of failure is not a breaking change: a `match`
/// outside this crate needs a wildcard arm.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SphError {
    /// A parameter is out of its valid range.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name, as in the API.
        name: &'static str,
        /// The offending value.
        value: Real,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A request that would not fit in memory or in the index types.
    #[error("{what}: {requested} exceeds the limit of {limit}")]
    TooLarge {
        /// What was being sized.
        what: &'static str,
        /// The size asked for.
        requested: u64,
        /// The largest size allowed.
        limit: u64,
    },
    /// The run left the regime the solver can represent; the state is not advanced further.
    #[error(
        "simulation blew up at step {step} (t = {time:.6} s, dt = {dt:.3e} s, CFL {cfl:.3}): \
         particle {particle}: {reason}"
    )]
    BlowUp {
        /// The step that failed (0-based count of steps taken before it).
        step: u64,
        /// Simulated time at the start of the failed step, seconds.
        time: Real,
        /// The failed step's length, seconds.
        dt: Real,
        /// The CFL number of the failed step: max speed * dt / spacing.
        cfl: Real,
        /// The stable id of the offending particle.
        particle: u32,
        /// What was detected.
        reason: BlowUpReason,
    },
    /// An implicit solve did not reach its tolerance within its iteration cap.
    #[error(
        "step {step}: the {solve} solve did not converge in {iterations} iterations (residual {residual:.3e})"
    )]
    NotConverged {
        /// The failing step.
        step: u64,
        /// Which solve.
        solve: &'static str,
        /// Iterations run.
        iterations: usize,
        /// The residual reached (relative density error or divergence).
        residual: Real,
    },
    /// The boundary (collision pass or wall query) refused the step.
    #[error("boundary: {0}")]
    Boundary(#[source] BoundaryError),
}

/// An error raised by a [`Boundary`](crate::Boundary) implementation.
pub type BoundaryError = Box<dyn std::error::Error + Send + Sync>;

/// Why a run was declared blown up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BlowUpReason {
    /// A position or velocity is NaN or infinite.
    NonFinite,
    /// A speed beyond the bound, m/s.
    Speed {
        /// The particle's speed, m/s.
        speed: Real,
        /// The bound, m/s.
        bound: Real,
    },
    /// The mean compression beyond the bound (relative to the rest density).
    DensityError {
        /// The mean relative compression.
        error: Real,
        /// The bound.
        bound: Real,
    },
}

impl std::fmt::Display for BlowUpReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NonFinite => write!(f, "non-finite position or velocity"),
            Self::Speed { speed, bound } => {
                write!(f, "speed {speed:.3} m/s exceeds the bound {bound:.3} m/s")
            }
            Self::DensityError { error, bound } => write!(
                f,
                "mean density error {:.3}% exceeds the bound {:.3}% (the densest particle is named)",
                error * 100.0,
                bound * 100.0
            ),
        }
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = SphError> = std::result::Result<T, E>;

/// Checks `value` is finite and positive, naming it otherwise.
pub(crate) fn positive(name: &'static str, value: Real) -> Result<Real> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SphError::InvalidParameter {
            name,
            value,
            reason: "must be finite and positive",
        })
    }
}

/// Checks `value` is finite and not negative, naming it otherwise.
pub(crate) fn non_negative(name: &'static str, value: Real) -> Result<Real> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(SphError::InvalidParameter {
            name,
            value,
            reason: "must be finite and not negative",
        })
    }
}
