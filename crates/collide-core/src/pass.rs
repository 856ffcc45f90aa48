//! One collision pass over a particle batch: the shared driver (validation, culling,
//! fixed-size parallel chunks, report reduction in chunk order) and the mode trait.

use rayon::prelude::*;
use sdf_grid::SdfGrid;
use sdf_grid::math::{Point, Real, Vector};

use crate::body::{Body, validate_time_step};
use crate::error::{CollideError, Result};
use crate::motion::{RelativePath, StepMotion};

/// Particles per parallel work item. Fixed, so that the split never depends on the number
/// of threads.
pub const CHUNK_SIZE: usize = 1024;

/// The particle batch of one pass, structure of arrays, world frame.
///
/// On entry `positions` (metres) and `velocities` (m/s) hold the state at the start of the
/// step; on return they hold the state at its end. `hits`, when given, receives the number
/// of contacts of each particle in this pass.
#[derive(Debug)]
pub struct Particles<'a> {
    /// Positions, metres.
    pub positions: &'a mut [Point],
    /// Velocities, m/s.
    pub velocities: &'a mut [Vector],
    /// Optional per-particle contact counts (output only).
    pub hits: Option<&'a mut [u32]>,
}

impl<'a> Particles<'a> {
    /// A batch without per-particle hit output.
    pub fn new(positions: &'a mut [Point], velocities: &'a mut [Vector]) -> Self {
        Self {
            positions,
            velocities,
            hits: None,
        }
    }

    /// Also write per-particle contact counts into `hits` (same length as `positions`).
    pub fn with_hits(mut self, hits: &'a mut [u32]) -> Self {
        self.hits = Some(hits);
        self
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// Options every mode shares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassOptions {
    /// Skip particles that cannot reach the body this step: `phi(p_n) - thickness` larger
    /// than `lipschitz() * |v| * dt`, from one distance sample. The bound uses the field's
    /// Lipschitz constant rather than 1, so culling never changes a result. Default `true`.
    pub cull: bool,
}

impl Default for PassOptions {
    fn default() -> Self {
        Self { cull: true }
    }
}

impl PassOptions {
    /// Turns culling on or off (off is for checking that culling changes nothing).
    pub fn with_cull(mut self, cull: bool) -> Self {
        self.cull = cull;
        self
    }
}

/// What happened to one particle that was not culled.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParticleOutcome {
    /// Contacts (bounces or push-outs) in this pass.
    pub contacts: u32,
    /// Whether the particle was moved out of the body before its path was resolved.
    pub projected: bool,
    /// Whether the mode's bound on bounces per step stopped the particle early.
    pub bounce_limit_reached: bool,
    /// `thickness - phi` at the final position when positive, metres (0 otherwise).
    pub residual_penetration: Real,
}

/// Counts of one pass, summed over particles.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassReport {
    /// Particles with finite state that entered the pass.
    pub tested: usize,
    /// Of those, particles culled by the one-sample distance test.
    pub culled: usize,
    /// Particles with at least one contact.
    pub hits: usize,
    /// Contacts in total (a particle bouncing twice counts twice).
    pub bounces: usize,
    /// Particles that started the step inside the body (`phi(p_n) < thickness`).
    pub started_inside: usize,
    /// Particles moved out of the body before their path was resolved.
    pub projected: usize,
    /// Particles stopped by the bound on bounces per step.
    pub bounce_limit_reached: usize,
    /// Particles left untouched because their position, velocity or displacement was not
    /// finite.
    pub skipped_non_finite: usize,
    /// Largest `thickness - phi` over final positions, metres (0 when none is inside),
    /// as measured by the mode on the interpolated field.
    pub max_residual_penetration: Real,
    /// The particles' change of momentum in the pass per unit particle mass, m/s summed
    /// over particles (world): `sum (v_end - v_start)`. Times the particle mass it is
    /// minus the impulse the body took (N s). Particles without contact add nothing.
    pub momentum_change: Vector,
    /// The particles' change of angular momentum about the world origin in the pass per
    /// unit particle mass, m^2/s summed over particles: `sum (x_end x v_end - x_start x
    /// v_start)`. A free flight leaves it unchanged, so it is the moment of the contact
    /// impulses (and of any position the mode corrected); times the particle mass it is
    /// minus the angular impulse the body took about the origin (N m s).
    pub angular_momentum_change: Vector,
}

impl PassReport {
    /// Adds `other`'s counts to these.
    pub fn merge(&mut self, other: &PassReport) {
        self.tested += other.tested;
        self.culled += other.culled;
        self.hits += other.hits;
        self.bounces += other.bounces;
        self.started_inside += other.started_inside;
        self.projected += other.projected;
        self.bounce_limit_reached += other.bounce_limit_reached;
        self.skipped_non_finite += other.skipped_non_finite;
        self.max_residual_penetration = self.max_residual_penetration.max(other.max_residual_penetration);
        self.momentum_change += other.momentum_change;
        self.angular_momentum_change += other.angular_momentum_change;
    }

    /// Adds one particle's resolution.
    #[inline]
    fn add(&mut self, r: &Resolved) {
        let o = &r.outcome;
        self.hits += usize::from(o.contacts > 0);
        self.bounces += o.contacts as usize;
        self.projected += usize::from(o.projected);
        self.bounce_limit_reached += usize::from(o.bounce_limit_reached);
        self.max_residual_penetration = self.max_residual_penetration.max(o.residual_penetration);
        self.momentum_change += r.momentum_change;
        self.angular_momentum_change += r.angular_momentum_change;
    }
}

/// One particle as a mode resolved it: its outcome and what it exchanged with the body,
/// per unit mass (see [`PassReport::momentum_change`]).
struct Resolved {
    outcome: ParticleOutcome,
    momentum_change: Vector,
    angular_momentum_change: Vector,
}

impl Resolved {
    /// The resolution of a particle whose state was (`p0`, `v0`) before the mode and is
    /// (`p`, `v`) after it.
    #[inline]
    fn new(outcome: ParticleOutcome, (p0, v0): (Point, Vector), p: &Point, v: &Vector) -> Self {
        // A particle the mode left on its free path exchanged nothing with the body.
        let (momentum_change, angular_momentum_change) = if outcome.contacts > 0 || outcome.projected {
            (v - v0, p.coords.cross(v) - p0.coords.cross(&v0))
        } else {
            (Vector::zeros(), Vector::zeros())
        };
        Self {
            outcome,
            momentum_change,
            angular_momentum_change,
        }
    }
}

/// What a mode sees of the pass: the body's parameters, flattened, and the step.
#[derive(Clone, Copy, Debug)]
pub struct StepContext<'g> {
    /// The body.
    pub body: Body<'g>,
    /// The field.
    pub grid: &'g SdfGrid,
    /// Time step, seconds.
    pub dt: Real,
    /// Collision thickness, metres.
    pub thickness: Real,
    /// Restitution coefficient.
    pub restitution: Real,
    /// Friction coefficient.
    pub friction: Real,
    /// Cell size, metres.
    pub cell_size: Real,
    /// The field's Lipschitz constant (dimensionless).
    pub lipschitz: Real,
}

impl<'g> StepContext<'g> {
    /// The context of a pass; checks nothing (the driver has).
    pub fn new(body: &Body<'g>, dt: Real) -> Self {
        let grid = body.grid();
        Self {
            body: *body,
            grid,
            dt,
            thickness: body.thickness(),
            restitution: body.restitution(),
            friction: body.friction(),
            cell_size: grid.cell_size(),
            lipschitz: grid.lipschitz(),
        }
    }

    /// `thickness - phi(p)` when positive, else 0 (metres).
    #[inline]
    pub fn penetration_at(&self, p: &Point) -> Real {
        (self.thickness - self.grid.distance(p)).max(0.0)
    }
}

/// A collision mode: how a particle's step is resolved against a body.
///
/// Implementors write [`CollisionMode::resolve_particle`]; the provided
/// [`CollisionMode::resolve_with`] runs it over a batch. Because provided methods are
/// compiled for each implementor, the per-particle call is static even when the mode is
/// used as `dyn CollisionMode`.
pub trait CollisionMode: Send + Sync {
    /// A short name for tables and logs.
    fn name(&self) -> &'static str;

    /// Refuses a body, step or option set this mode cannot handle. Called once per pass,
    /// after the shared checks and before any particle moves.
    fn check(&self, body: &Body<'_>, dt: Real) -> Result<()> {
        let _ = (body, dt);
        Ok(())
    }

    /// Resolves one particle's step: on entry `position` is `p_n` (metres, world) with
    /// `start_distance = phi(p_n)` already sampled, and `velocity` the step's velocity
    /// (m/s); on return both hold the end-of-step state. State is finite on entry, and
    /// must be finite on return.
    ///
    /// A particle without contact must end at exactly `p_n + velocity * ctx.dt` (the
    /// expression the driver uses for culled particles), so that culling is invisible.
    fn resolve_particle(
        &self,
        ctx: &StepContext<'_>,
        start_distance: Real,
        position: &mut Point,
        velocity: &mut Vector,
    ) -> ParticleOutcome;

    /// Resolves one particle's step against a moving body ([`Body::motion`]): on entry
    /// `position` (world, metres) and `velocity` (world, m/s) are the start state, `path`
    /// is the particle's free path seen from the body's frame and `start_distance =
    /// phi(path.at(0))`; on return both hold the end-of-step state in the world.
    ///
    /// The provided method resolves the step's chord in the body's frame, from where the
    /// particle starts to where its free path ends, both relative to the body, with
    /// [`CollisionMode::resolve_particle`] as if the body were still, and maps the result
    /// to the world at the step's end, adding the body's velocity at the end point to the
    /// relative velocity. For a body that only translates the chord is the relative path
    /// itself, so this is the mode's static method applied to the relative motion, with
    /// the response on the velocity relative to the surface. For a turning body it is that
    /// method on the linearised relative motion; a mode that follows the curved path
    /// overrides this.
    fn resolve_moving_particle(
        &self,
        ctx: &StepContext<'_>,
        motion: &StepMotion,
        path: &RelativePath<'_>,
        start_distance: Real,
        position: &mut Point,
        velocity: &mut Vector,
    ) -> ParticleOutcome {
        resolve_chord(self, ctx, motion, path, start_distance, position, velocity)
    }

    /// Resolves a batch with default [`PassOptions`].
    fn resolve(&self, body: &Body<'_>, particles: Particles<'_>, dt: Real) -> Result<PassReport> {
        self.resolve_with(body, particles, dt, &PassOptions::default())
    }

    /// Resolves a batch: every particle moves from its start state over `dt` seconds.
    /// Runs on the current rayon pool; the output is bitwise the same for any number of
    /// threads.
    fn resolve_with(
        &self,
        body: &Body<'_>,
        particles: Particles<'_>,
        dt: Real,
        options: &PassOptions,
    ) -> Result<PassReport> {
        run_pass(self, body, particles, dt, options)
    }
}

/// The shared driver behind [`CollisionMode::resolve_with`].
pub fn run_pass<M: CollisionMode + ?Sized>(
    mode: &M,
    body: &Body<'_>,
    particles: Particles<'_>,
    dt: Real,
    options: &PassOptions,
) -> Result<PassReport> {
    validate_time_step(dt)?;
    body.validate()?;
    mode.check(body, dt)?;
    let ctx = StepContext::new(body, dt);
    let cull = options.cull;
    let reports = map_chunks(particles, |c| {
        run_chunk(mode, &ctx, cull, c.positions, c.velocities, c.hits)
    })?;
    let mut total = PassReport::default();
    for r in &reports {
        total.merge(r);
    }
    Ok(total)
}

/// Runs `f` on fixed chunks of [`CHUNK_SIZE`] particles in parallel and returns its
/// results in chunk order, so that a reduction over them in that order is the same for
/// any number of threads. Every pass is split this way; a caller that resolves several
/// bodies per particle (the walls of a fluid) splits its batch with it too.
///
/// # Errors
/// [`CollideError::LengthMismatch`] when `velocities` or `hits` differ in length from
/// `positions` (nothing is run then).
pub fn map_chunks<R, F>(particles: Particles<'_>, f: F) -> Result<Vec<R>>
where
    R: Send,
    F: Fn(Particles<'_>) -> R + Sync + Send,
{
    let Particles {
        positions,
        velocities,
        hits,
    } = particles;
    let n = positions.len();
    if velocities.len() != n {
        return Err(CollideError::LengthMismatch {
            what: "velocities",
            expected: n,
            actual: velocities.len(),
        });
    }
    if let Some(h) = &hits
        && h.len() != n
    {
        return Err(CollideError::LengthMismatch {
            what: "hits",
            expected: n,
            actual: h.len(),
        });
    }
    let chunks = positions
        .par_chunks_mut(CHUNK_SIZE)
        .zip(velocities.par_chunks_mut(CHUNK_SIZE));
    let chunk = |positions, velocities, hits| Particles {
        positions,
        velocities,
        hits,
    };
    // Results are collected in chunk order: no sum over them depends on how rayon split
    // the work.
    Ok(match hits {
        Some(h) => chunks
            .zip(h.par_chunks_mut(CHUNK_SIZE))
            .map(|((p, v), h)| f(chunk(p, v, Some(h))))
            .collect(),
        None => chunks.map(|(p, v)| f(chunk(p, v, None))).collect(),
    })
}

fn run_chunk<M: CollisionMode + ?Sized>(
    mode: &M,
    ctx: &StepContext<'_>,
    cull: bool,
    positions: &mut [Point],
    velocities: &mut [Vector],
    mut hits: Option<&mut [u32]>,
) -> PassReport {
    let mut report = PassReport::default();
    for i in 0..positions.len() {
        let contacts = resolve_one(
            mode,
            ctx,
            cull,
            &mut positions[i],
            &mut velocities[i],
            &mut report,
        );
        if let Some(h) = hits.as_deref_mut() {
            h[i] = contacts;
        }
    }
    report
}

/// Resolves one particle exactly as a pass does (the finite-state check, culling, then the
/// mode's kernel), adding its counts to `report`; returns its contacts. For callers that
/// compose several bodies per particle; `ctx` must come from a body and step that passed
/// [`Body::validate`], [`validate_time_step`] and [`CollisionMode::check`].
#[inline]
pub fn resolve_one<M: CollisionMode + ?Sized>(
    mode: &M,
    ctx: &StepContext<'_>,
    cull: bool,
    p: &mut Point,
    v: &mut Vector,
    report: &mut PassReport,
) -> u32 {
    if let Some(motion) = ctx.body.motion() {
        return resolve_one_moving(mode, ctx, motion, cull, p, v, report);
    }
    let dt = ctx.dt;
    let t = ctx.thickness;
    // Slack on the cull bound covers rounding in the two distance evaluations.
    let reach_factor = ctx.lipschitz * (1.0 + 1e-9);
    let reach2 = reach_factor * reach_factor;
    let slack = 1e-12 * ctx.cell_size;
    let step = *v * dt;
    if !(p.coords.iter().all(|c| c.is_finite()) && step.iter().all(|c| c.is_finite())) {
        report.skipped_non_finite += 1;
        return 0;
    }
    report.tested += 1;
    // The cached block bound settles most far particles without reading the grid.
    let far = ctx.grid.lower_bound(p) - t - slack;
    if cull && far > 0.0 && far * far > reach2 * step.norm_squared() {
        *p += *v * dt;
        report.culled += 1;
        return 0;
    }
    let phi = ctx.grid.distance(p);
    if phi < t {
        report.started_inside += 1;
    }
    // Compared squared: no square root for the particles that are culled.
    let clearance = phi - t - slack;
    if cull && clearance > 0.0 && clearance * clearance > reach2 * step.norm_squared() {
        *p += *v * dt;
        report.culled += 1;
        return 0;
    }
    let r = resolve_counted(mode, ctx, phi, p, v);
    report.add(&r);
    r.outcome.contacts
}

// Out of line, and handing back its counts rather than adding them to the report, so
// that the cull above, which settles most particles, inlines into the pass's loop with
// the report in registers.
#[inline(never)]
fn resolve_counted<M: CollisionMode + ?Sized>(
    mode: &M,
    ctx: &StepContext<'_>,
    phi: Real,
    p: &mut Point,
    v: &mut Vector,
) -> Resolved {
    counted(mode, p, v, |p, v| mode.resolve_particle(ctx, phi, p, v))
}

/// The particle resolved by `resolve`, with what it exchanged with the body.
#[inline(always)]
fn counted<M: CollisionMode + ?Sized>(
    mode: &M,
    p: &mut Point,
    v: &mut Vector,
    resolve: impl FnOnce(&mut Point, &mut Vector) -> ParticleOutcome,
) -> Resolved {
    let start = (*p, *v);
    let o = resolve(p, v);
    debug_assert!(
        p.coords.iter().chain(v.iter()).all(|c| c.is_finite()),
        "{} produced NaN",
        mode.name()
    );
    Resolved::new(o, start, p, v)
}

/// [`resolve_one`] for a moving body: the same checks, with the distance read in the
/// body's frame and the cull bound taken over the particle's path relative to the body.
#[inline]
fn resolve_one_moving<M: CollisionMode + ?Sized>(
    mode: &M,
    ctx: &StepContext<'_>,
    motion: &StepMotion,
    cull: bool,
    p: &mut Point,
    v: &mut Vector,
    report: &mut PassReport,
) -> u32 {
    let dt = ctx.dt;
    let t = ctx.thickness;
    let step = *v * dt;
    if !(p.coords.iter().all(|c| c.is_finite()) && step.iter().all(|c| c.is_finite())) {
        report.skipped_non_finite += 1;
        return 0;
    }
    let path = RelativePath::new(motion, p, v, 0.0, dt);
    let q = path.at(0.0);
    // The path relative to the body is no longer than its length bound, so a clearance
    // above the field's Lipschitz constant times it cannot be closed this step. The
    // bound's square-root-free upper bound settles most far particles, and an exact test
    // against the bound, also without roots, those it leaves (against a turning body).
    let factor = ctx.lipschitz * (1.0 + 1e-9);
    let reach2 = path.length_bound_squared_upper() * (factor * factor);
    // The squared bound overflows before the bound does; only a bound that is itself
    // infinite marks a particle that cannot be followed.
    if !(q.coords.iter().all(|c| c.is_finite()) && (reach2.is_finite() || path.length_bound().is_finite())) {
        report.skipped_non_finite += 1;
        return 0;
    }
    report.tested += 1;
    let slack = 1e-12 * ctx.cell_size;
    let rotating = motion.is_rotating();
    let overflowed = !reach2.is_finite();
    let beyond = |clearance: Real| {
        clearance > 0.0
            && (clearance * clearance > reach2
                || (rotating && path.shorter_than(clearance / factor))
                || (overflowed && clearance > path.length_bound() * factor))
    };
    if cull && beyond(ctx.grid.lower_bound(&q) - t - slack) {
        *p += *v * dt;
        report.culled += 1;
        return 0;
    }
    let phi = ctx.grid.distance(&q);
    if phi < t {
        report.started_inside += 1;
    }
    if cull && beyond(phi - t - slack) {
        *p += *v * dt;
        report.culled += 1;
        return 0;
    }
    let r = resolve_moving_counted(mode, ctx, motion, &path, phi, p, v);
    report.add(&r);
    r.outcome.contacts
}

/// [`resolve_counted`] against a moving body.
#[inline(never)]
fn resolve_moving_counted<M: CollisionMode + ?Sized>(
    mode: &M,
    ctx: &StepContext<'_>,
    motion: &StepMotion,
    path: &RelativePath<'_>,
    phi: Real,
    p: &mut Point,
    v: &mut Vector,
) -> Resolved {
    counted(mode, p, v, |p, v| {
        mode.resolve_moving_particle(ctx, motion, path, phi, p, v)
    })
}

/// The provided [`CollisionMode::resolve_moving_particle`]: the step's chord in the
/// body's frame, resolved as against a still body, then mapped to the world at the
/// step's end. A particle without contact ends at exactly `p + v dt`.
pub fn resolve_chord<M: CollisionMode + ?Sized>(
    mode: &M,
    ctx: &StepContext<'_>,
    motion: &StepMotion,
    path: &RelativePath<'_>,
    start_distance: Real,
    position: &mut Point,
    velocity: &mut Vector,
) -> ParticleOutcome {
    let dt = ctx.dt;
    let mut q = path.at(0.0);
    let mut u = if motion.is_rotating() {
        (path.at(dt) - q) / dt
    } else {
        path.straight_velocity()
    };
    let o = mode.resolve_particle(ctx, start_distance, &mut q, &mut u);
    if o.contacts == 0 && !o.projected {
        *position += *velocity * dt;
        return o;
    }
    let end = motion.pose_at(dt);
    let x = end.to_world(&q);
    *velocity = end.rotation * u + motion.point_velocity(&x, dt);
    *position = x;
    o
}

/// The mode that ignores the body: every particle moves freely. A reference for tables
/// (how many particles would have tunnelled) and for testing the driver.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoCollision;

impl CollisionMode for NoCollision {
    fn name(&self) -> &'static str {
        "none"
    }

    fn resolve_particle(
        &self,
        ctx: &StepContext<'_>,
        _: Real,
        position: &mut Point,
        velocity: &mut Vector,
    ) -> ParticleOutcome {
        *position += *velocity * ctx.dt;
        ParticleOutcome::default()
    }
}
