//! A collision body: an SDF grid with the contact parameters the modes read.

use sdf_grid::math::Real;
use sdf_grid::{FieldKind, SdfGrid};

use crate::error::{CollideError, Result};
use crate::motion::StepMotion;

/// The smallest shell thickness, in cell sizes, that an unsigned field can represent
/// (`sqrt(3)/2`): half a cell diagonal, the largest distance from a cell's nodes to a
/// surface crossing it, which is how far from zero the interpolated field may stay.
pub const SHELL_BLUR_FACTOR: Real = 0.866_025_403_784_438_6;

/// Whether a body is a closed solid or an open shell, read from its field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyKind {
    /// Signed field: negative inside, the body occupies `phi < thickness`.
    Solid,
    /// Unsigned field of an open surface (membrane, cup wall): the body is the layer
    /// `phi < thickness` around it.
    Shell,
}

/// A body: its grid (in the body's own frame), contact parameters, and its motion over
/// the step when it moves.
///
/// Defaults: thickness 0 m, restitution 1 (elastic, as in the paper), friction 0, no
/// motion (the grid's frame is the world's, and the body is still).
/// Builder methods do not check; [`Body::validate`] does, and every pass calls it.
#[derive(Clone, Copy, Debug)]
pub struct Body<'g> {
    grid: &'g SdfGrid,
    thickness: Real,
    restitution: Real,
    friction: Real,
    motion: Option<StepMotion>,
}

impl<'g> Body<'g> {
    /// A body with default contact parameters.
    pub fn new(grid: &'g SdfGrid) -> Self {
        Self {
            grid,
            thickness: 0.0,
            restitution: 1.0,
            friction: 0.0,
            motion: None,
        }
    }

    /// The body moves over the step by `motion` (see [`StepMotion`]): a particle is
    /// resolved against the grid in the body's frame, and its response uses its velocity
    /// relative to the body's surface. Without a motion the body is still and its grid's
    /// frame is the world's.
    pub fn with_motion(mut self, motion: StepMotion) -> Self {
        self.motion = Some(motion);
        self
    }

    /// The body's motion over the step, `None` for a still body.
    #[inline]
    pub fn motion(&self) -> Option<&StepMotion> {
        self.motion.as_ref()
    }

    /// Collision thickness in metres: particles are kept where `phi >= thickness`.
    pub fn with_thickness(mut self, thickness: Real) -> Self {
        self.thickness = thickness;
        self
    }

    /// Normal restitution coefficient in [0, 1] (0 stops the normal velocity, 1 reflects it).
    pub fn with_restitution(mut self, restitution: Real) -> Self {
        self.restitution = restitution;
        self
    }

    /// Coulomb friction coefficient (dimensionless, >= 0) on the tangential velocity.
    pub fn with_friction(mut self, friction: Real) -> Self {
        self.friction = friction;
        self
    }

    /// The distance field.
    pub fn grid(&self) -> &'g SdfGrid {
        self.grid
    }

    /// Solid (signed field) or shell (unsigned field).
    pub fn kind(&self) -> BodyKind {
        match self.grid.kind() {
            FieldKind::Signed => BodyKind::Solid,
            FieldKind::Unsigned => BodyKind::Shell,
        }
    }

    /// Collision thickness, metres.
    pub fn thickness(&self) -> Real {
        self.thickness
    }

    /// Restitution coefficient.
    pub fn restitution(&self) -> Real {
        self.restitution
    }

    /// Friction coefficient.
    pub fn friction(&self) -> Real {
        self.friction
    }

    /// The smallest thickness the field can represent, metres: 0 for a solid,
    /// `SHELL_BLUR_FACTOR * h` for a shell.
    pub fn min_thickness(&self) -> Real {
        match self.kind() {
            BodyKind::Solid => 0.0,
            BodyKind::Shell => SHELL_BLUR_FACTOR * self.grid.cell_size(),
        }
    }

    /// Checks the contact parameters. A shell thinner than [`Body::min_thickness`] is
    /// refused rather than silently thickened, so a table never reports a thickness that
    /// was not simulated.
    pub fn validate(&self) -> Result<()> {
        if !(self.thickness.is_finite() && self.thickness >= 0.0) {
            return Err(CollideError::InvalidThickness(self.thickness));
        }
        let minimum = self.min_thickness();
        if self.thickness < minimum {
            return Err(CollideError::ThicknessBelowResolution {
                thickness: self.thickness,
                minimum,
            });
        }
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(CollideError::InvalidRestitution(self.restitution));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(CollideError::InvalidFriction(self.friction));
        }
        Ok(())
    }
}

/// Checks a time step in seconds: finite and positive.
pub fn validate_time_step(dt: Real) -> Result<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(CollideError::InvalidTimeStep(dt))
    }
}
