//! Predictive particle-versus-SDF collision: the contact is found on the path of the step,
//! not at its end, so fast particles cannot tunnel through thin bodies.
//!
//! One type, [`Predictive`], has two variants ([`Variant`]):
//!
//! * [`Variant::Paper`]: the paper's eqs. (4)-(7) as printed. Detection from the
//!   distance and normal at the step's start, the contact time from a linear model of the
//!   field between start and end, one elastic reflection about the start normal. Kept so
//!   the tables can quote the method itself; see `paper.rs` for the exact formulas and
//!   the guards added where they divide by zero.
//! * [`Variant::Exact`] (the default), which goes beyond the paper: the first time of
//!   impact of the straight path against the interpolated level set
//!   `phi(p) = thickness` ([`time_of_impact`]), the normal at the contact point, the
//!   body's restitution and Coulomb friction, and repeated bounces within the step.
//!
//! # Design: exact roots along a grid walk
//!
//! The trilinear field along a straight segment inside one cell is a cubic polynomial of
//! the path parameter, so the exact variant walks the cells the segment crosses (a 3D DDA,
//! with the parts outside the grid following the clamped field) and takes the first root
//! of each cubic, splitting it into monotone pieces at the roots of its derivative. A cubic
//! whose Bernstein coefficients all lie above the level cannot reach it (it lies in their
//! convex hull), which settles most cells without solving; cells the field's Lipschitz
//! bound proves clear, from values already known, are not read at all. Unlike conservative advancement this has no tolerance and no slow approach to
//! grazing contacts, and unlike sampling it cannot step over a root: a shell one cell
//! thick is caught when the step spans hundreds of cells.
//!
//! On a solid the trilinear contact, which lies up to `h^2/(4 r)` off a surface of radius
//! `r`, is then moved onto a smoother field. Where at most 4 cells of path are left after
//! it, that is the contact cell's trilinear field corrected by the cell's second
//! differences (exact for quadratics; still a cubic along the path, so a few Newton steps
//! from the trilinear root; 24 more node reads), whose gradient (second order) is the
//! normal: a normal error turns into an end error that grows with the path still to go,
//! and over 4 cells it stays far below the contact's. Where more is left, the contact is
//! polished onto the level set of the tricubic Lagrange interpolant by second-order steps
//! (value, gradient and Hessian from one 64-node stencil; one step is usually enough), and
//! the normal is that interpolant's gradient (third order). On shells, whose unsigned field
//! has a kink, the contact is the trilinear one and the normal the central-difference
//! gradient. At a contact the velocity is reflected
//! about that normal (see [`contact_response`](collide_core::contact_response)); the
//! particle is placed `contact_margin * h` along the normal from the contact (default
//! `1e-9 h`; where a moved contact on a concave surface lies just below the trilinear
//! level, it first runs on along its reflected path until it is above), so it ends at
//! `phi >= thickness` of the trilinear field, and the rest of the step is resolved from
//! there with the new velocity and the remaining time, up to
//! [`PredictiveOptions::max_bounces`] contacts (default 8); a particle that would need
//! more stays at its last contact point and is counted in
//! [`PassReport::bounce_limit_reached`](collide_core::PassReport). A particle that starts
//! inside (`phi(p_n) < thickness`) is first projected out along the gradient, iteratively,
//! and counted in `PassReport::projected`. Shells thinner than the unsigned field can
//! represent (`h sqrt(3)/2`) are refused with an error by
//! [`Body::validate`](collide_core::Body::validate), never silently thickened.
//!
//! Both variants cull particles that cannot reach the body in this step from one distance
//! sample, before any of this runs; culling never changes a result.
//!
//! # Moving bodies
//!
//! Against a body with a [`StepMotion`] the particle is resolved
//! in the body's frame. A body that only translates sees a straight relative path, which
//! both variants resolve exactly as above, with the response on the velocity relative to
//! the surface. Against a turning body the relative path is a curve: the exact variant
//! splits it into the chords that [`RelativePath::pieces`]
//! proves within [`PredictiveOptions::curve_tolerance`] of it (default `1e-3 h`, far below
//! any shell's thickness, which is at least `0.87 h`) and walks each with the exact time of
//! impact, except a piece whose end clearances exceed what the curve can travel over it
//! (clear without a walk). A contact found on a chord is moved onto the curve itself by
//! Newton's method on `phi(q(s)) - thickness`, at most half the thickness further along
//! (so nothing met on the way can be crossed); where the curve does not settle there the
//! chord's contact, within the tolerance of the curve, is kept. A contact's normal is
//! rotated to the world, the velocity relative to the surface point,
//! `v - (v_b + w x (x - c))`, is reflected with restitution and friction, the surface
//! velocity is added back, and the rest of the step is walked again from the contact.
//! Chord ends lie on the true path (their turns are stepped by angle addition, to a
//! rounding error a step), so a free particle ends exactly where it would, and no point
//! the walk accepts lies across a shell. On a turning solid with at most four cells of
//! path left after the contact, the Newton steps run on the contact cell's corrected field
//! (the still body's short-path contact, with its second-order normal); otherwise on the
//! trilinear field, whose offset from a curved surface is at most `h^2 / (4 r)`, with the
//! tricubic normal. The paper
//! variant resolves the single chord from the particle's start to its end relative to the
//! body (its method on the linearised relative motion).
//!
//! ```
//! use collide_core::{Body, CollisionMode, Particles};
//! use collide_predictive::{Predictive, Variant};
//! use sdf_grid::{GridSpec, Shape, generate::sample_shape, math::{Aabb, Point, Vector}};
//!
//! // Table 1's case: a floor at y = 4, a particle at (-4, 4.1, 0) moving at (5, -5, 0).
//! let floor = Shape::Plane { point: Point::new(0.0, 4.0, 0.0), normal: Vector::y() };
//! let spec = GridSpec::covering(&Aabb::new(Point::new(-6.0, 0.0, -1.0), Point::new(2.0, 8.0, 1.0)), 0.05)?;
//! let grid = sample_shape(&floor, spec)?;
//! let body = Body::new(&grid);
//! for variant in [Variant::Paper, Variant::Exact] {
//!     let mut p = vec![Point::new(-4.0, 4.1, 0.0)];
//!     let mut v = vec![Vector::new(5.0, -5.0, 0.0)];
//!     Predictive::variant(variant).resolve(&body, Particles::new(&mut p, &mut v), 0.4)?;
//!     assert!((p[0] - Point::new(-2.0, 5.9, 0.0)).norm() < 1e-9); // the exact answer
//!     assert!((v[0] - Vector::new(5.0, 5.0, 0.0)).norm() < 1e-9);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Accuracy of the exact variant after one step against the analytic reflection
//! (restitution 1, friction 0), from `cargo test -p thinwall-tests sphere_position_error -- --nocapture`,
//! position error in cell sizes `h`:
//!
//! | step (cells) | outside median | outside p99 | container median | container p99 |
//! |---|---|---|---|---|
//! | 0.5 | 0.0001 | 0.0085 | 0.0038 | 0.0103 |
//! | 2 | 0.0002 | 0.0014 | 0.0031 | 0.0104 |
//! | 10 | 0.0001 | 0.0020 | 0.0037 | 0.0104 |
//! | 30 | 0.0003 | 0.0010 | 0.0040 | 0.0186 |
//! | 100 | 0.0013 | 0.0033 | 0.0105 | 0.1424 |
//!
//! Sphere of radius 24 h, thickness 0.5 h, 4000 paths per row from starts spread
//! uniformly within reach of the surface with uniform directions. Flat surfaces (a floor,
//! a tilted plane, two box faces, an unsigned membrane with thickness 1.2 h) end within
//! 2e-11 m (the contact margin, h = 0.02 m) of the analytic answer at every step length
//! up to 100 cells.

mod cubic;
mod curved;
mod exact;
mod normal;
mod paper;
pub mod toi;

use collide_core::math::{Point, Real, Vector};
use collide_core::{
    Body, CollideError, CollisionMode, ParticleOutcome, RelativePath, Result, StepContext, StepMotion,
};

pub use toi::time_of_impact;

/// Which predictive method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Variant {
    /// Eqs. (4)-(7) of the paper, as printed.
    Paper,
    /// First time of impact on the interpolated field, with restitution, friction and
    /// repeated bounces.
    #[default]
    Exact,
}

/// Options of [`Predictive`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PredictiveOptions {
    /// Which method. Default [`Variant::Exact`].
    pub variant: Variant,
    /// Most contacts per particle per step (exact variant; at least 1). Default 8.
    pub max_bounces: u32,
    /// Distance from a contact point to where the particle is placed, along the normal,
    /// in cell sizes (exact variant; in `[0, 0.01]`). Default `1e-9`.
    pub contact_margin: Real,
    /// Most gradient steps to move a particle that starts inside out of the body (exact
    /// variant). Default 8.
    pub projection_iterations: u32,
    /// Against a turning body, how far the chords walked may stray from the particle's
    /// curved path relative to the body, in cell sizes (exact variant; in `(0, 0.1]`, and
    /// below the shell's thickness). Default `1e-3`.
    pub curve_tolerance: Real,
}

impl Default for PredictiveOptions {
    fn default() -> Self {
        Self {
            variant: Variant::Exact,
            max_bounces: 8,
            contact_margin: 1e-9,
            projection_iterations: 8,
            curve_tolerance: 1e-3,
        }
    }
}

impl PredictiveOptions {
    /// Sets the variant.
    pub fn with_variant(mut self, variant: Variant) -> Self {
        self.variant = variant;
        self
    }

    /// Sets the most contacts per particle per step.
    pub fn with_max_bounces(mut self, max_bounces: u32) -> Self {
        self.max_bounces = max_bounces;
        self
    }

    /// Sets the contact margin, in cell sizes.
    pub fn with_contact_margin(mut self, contact_margin: Real) -> Self {
        self.contact_margin = contact_margin;
        self
    }

    /// Sets the chord tolerance against turning bodies, in cell sizes.
    pub fn with_curve_tolerance(mut self, curve_tolerance: Real) -> Self {
        self.curve_tolerance = curve_tolerance;
        self
    }

    /// Sets the most projection steps for particles that start inside.
    pub fn with_projection_iterations(mut self, projection_iterations: u32) -> Self {
        self.projection_iterations = projection_iterations;
        self
    }
}

/// The predictive collision mode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Predictive {
    /// Its options.
    pub options: PredictiveOptions,
}

impl Predictive {
    /// The mode with `options`.
    pub fn new(options: PredictiveOptions) -> Self {
        Self { options }
    }

    /// The mode with default options but `variant`.
    pub fn variant(variant: Variant) -> Self {
        Self::new(PredictiveOptions::default().with_variant(variant))
    }
}

impl CollisionMode for Predictive {
    fn name(&self) -> &'static str {
        match self.options.variant {
            Variant::Paper => "predictive-paper",
            Variant::Exact => "predictive",
        }
    }

    fn check(&self, _body: &Body<'_>, _dt: Real) -> Result<()> {
        let o = &self.options;
        if o.max_bounces == 0 {
            return Err(CollideError::InvalidOption {
                name: "max_bounces",
                reason: "must be at least 1".into(),
            });
        }
        if !(0.0..=0.01).contains(&o.contact_margin) {
            return Err(CollideError::InvalidOption {
                name: "contact_margin",
                reason: format!("must be in [0, 0.01] cell sizes, got {}", o.contact_margin),
            });
        }
        if !(o.curve_tolerance > 0.0 && o.curve_tolerance <= 0.1) {
            return Err(CollideError::InvalidOption {
                name: "curve_tolerance",
                reason: format!("must be in (0, 0.1] cell sizes, got {}", o.curve_tolerance),
            });
        }
        Ok(())
    }

    fn resolve_moving_particle(
        &self,
        ctx: &StepContext<'_>,
        motion: &StepMotion,
        path: &RelativePath<'_>,
        start_distance: Real,
        position: &mut Point,
        velocity: &mut Vector,
    ) -> ParticleOutcome {
        match self.options.variant {
            Variant::Exact if motion.is_rotating() => {
                exact::resolve_curved(&self.options, ctx, motion, start_distance, position, velocity)
            }
            _ => collide_core::resolve_chord(self, ctx, motion, path, start_distance, position, velocity),
        }
    }

    fn resolve_particle(
        &self,
        ctx: &StepContext<'_>,
        start_distance: Real,
        position: &mut Point,
        velocity: &mut Vector,
    ) -> ParticleOutcome {
        match self.options.variant {
            Variant::Paper => paper::resolve(ctx, start_distance, position, velocity),
            Variant::Exact => exact::resolve(&self.options, ctx, start_distance, position, velocity),
        }
    }
}
