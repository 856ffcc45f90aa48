//! Baseline collision by penetration push-out, the paper's eq. (3) (Fuhrmann et al. 2003).
//!
//! Each particle first moves freely, `p_{n+1} = p_n + v dt`. If the field there is below
//! the body's thickness, `phi(p_{n+1}) < thickness`, it is pushed out along the unit
//! normal `N` at `p_{n+1}` (the central-difference gradient) by the penetration depth:
//! `p' = p_{n+1} + N (thickness - phi(p_{n+1}))`, which puts it on `phi = thickness` for
//! a flat field. With `thickness = 0` and a signed field this is `p_{n+1} + N |phi|`,
//! eq. (3) as printed.
//!
//! # Design
//!
//! The method only ever looks at the end point, on purpose: it is the baseline the
//! predictive modes are compared with. On an unsigned shell it sees `|phi|` alone, so a
//! particle whose end point lands beyond the shell, farther than the thickness, is not
//! seen at all and passes through; one that lands within the thickness past the middle
//! of the shell is pushed out on the far side. Neither is corrected here.
//!
//! Against a moving body (see `collide_core::StepMotion`) the particle moves freely in
//! the world and is pushed out of the body at its end-of-step pose, in the body's frame;
//! the response acts on its velocity relative to the body's surface there. That is eq. (3)
//! applied to the relative motion, kept as blind to the path as for a still body.
//!
//! The velocity response is chosen by [`Response`]. The default,
//! [`Response::Reflect`], applies the body's restitution and Coulomb friction
//! ([`contact_response`]) to a velocity approaching the surface; [`Response::RemoveNormal`]
//! only removes the approaching normal component. The position, which is what Table 1
//! compares, is the same for both.
//!
//! ```
//! use collide_core::{Body, CollisionMode, Particles};
//! use collide_penetration::Penetration;
//! use sdf_grid::{GridSpec, Shape, generate::sample_shape, math::{Aabb, Point, Vector}};
//!
//! // Table 1's case: a floor at y = 4, a particle at (-4, 4.1, 0) moving at (5, -5, 0).
//! let floor = Shape::Plane { point: Point::new(0.0, 4.0, 0.0), normal: Vector::y() };
//! let spec = GridSpec::covering(&Aabb::new(Point::new(-6.0, 0.0, -1.0), Point::new(2.0, 8.0, 1.0)), 0.05)?;
//! let grid = sample_shape(&floor, spec)?;
//! let body = Body::new(&grid);
//! let mut p = vec![Point::new(-4.0, 4.1, 0.0)];
//! let mut v = vec![Vector::new(5.0, -5.0, 0.0)];
//! let report = Penetration::default().resolve(&body, Particles::new(&mut p, &mut v), 0.4)?;
//! assert_eq!(report.hits, 1);
//! // Pushed straight up from (-2, 2.1) onto the floor; the exact answer is (-2, 5.9).
//! assert!((p[0] - Point::new(-2.0, 4.0, 0.0)).norm() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use collide_core::math::{Point, Real, Vector};
use collide_core::{CollisionMode, ParticleOutcome, StepContext, contact_response, unit_or_none};

/// How the velocity changes at a push-out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Response {
    /// Restitution on the normal part and Coulomb friction on the tangential part, with
    /// the body's coefficients.
    #[default]
    Reflect,
    /// Remove the normal part when it points into the body; keep the rest.
    RemoveNormal,
}

/// Options of the push-out mode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PenetrationOptions {
    /// Velocity response at a push-out. Default [`Response::Reflect`].
    pub response: Response,
}

impl PenetrationOptions {
    /// Sets the velocity response.
    pub fn with_response(mut self, response: Response) -> Self {
        self.response = response;
        self
    }
}

/// The push-out mode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Penetration {
    /// Its options.
    pub options: PenetrationOptions,
}

impl Penetration {
    /// The mode with `options`.
    pub fn new(options: PenetrationOptions) -> Self {
        Self { options }
    }
}

impl CollisionMode for Penetration {
    fn name(&self) -> &'static str {
        "penetration"
    }

    fn resolve_particle(
        &self,
        ctx: &StepContext<'_>,
        _: Real,
        position: &mut Point,
        velocity: &mut Vector,
    ) -> ParticleOutcome {
        let end = *position + *velocity * ctx.dt;
        *position = end;
        let phi = ctx.grid.distance(&end);
        if phi >= ctx.thickness {
            return ParticleOutcome::default();
        }
        // The central-difference normal is the smoother one; the cell's own gradient is the
        // fallback where central differences cancel (the middle of an unsigned shell).
        let normal =
            unit_or_none(&ctx.grid.gradient_central(&end)).or_else(|| unit_or_none(&ctx.grid.gradient(&end)));
        let Some(n) = normal else {
            // No direction to push along: report the particle as inside.
            return ParticleOutcome {
                contacts: 1,
                residual_penetration: ctx.thickness - phi,
                ..Default::default()
            };
        };
        *position = end + n * (ctx.thickness - phi);
        *velocity = push_out_velocity(self.options.response, velocity, &n, ctx);
        ParticleOutcome {
            contacts: 1,
            residual_penetration: ctx.penetration_at(position),
            ..Default::default()
        }
    }
}

fn push_out_velocity(response: Response, v: &Vector, n: &Vector, ctx: &StepContext<'_>) -> Vector {
    match response {
        Response::Reflect => contact_response(v, n, ctx.restitution, ctx.friction),
        // Restitution 0 and no friction: only the approaching normal part goes.
        Response::RemoveNormal => contact_response(v, n, 0.0, 0.0),
    }
}
