//! SDF bodies as the walls of an SPH fluid: `sph-core`'s [`Boundary`] over `collide-core`
//! bodies and any collision mode.
//!
//! This is the one place where the fluid solver meets the collision crates; neither knows
//! the other. It opens no files and reads no configuration: a scene builds its [`Wall`]s
//! and picks the mode.
//!
//! A wall is still, moves along a prescribed [`Trajectory`], or is a dynamic
//! [`RigidBody`] that the fluid pushes: each step the solver's wall-pressure reaction
//! ([`Boundary::push`]) and the previous pass's collision impulses are applied to the body
//! with gravity, the body steps, and the collision pass resolves the particles against
//! its motion over that step. The impulses that pass gives each particle go back to the
//! body as equal and opposite impulses, so fluid and bodies exchange momentum exactly.

use std::sync::Arc;

mod contact;

pub use contact::ContactReport;

use collide_core::{
    Body, CollisionMode, Particles, PassOptions, PassReport, Pose, StepContext, StepMotion, Trajectory,
    map_chunks, resolve_one, validate_time_step,
};
use rigid::{Loads, RigidBody, STATE_LEN};

/// Numbers a dynamic body adds to the walls' state: its own [`STATE_LEN`] and the 12 of
/// the loads gathered on it since its last step.
const BODY_STATE_LEN: usize = STATE_LEN + 12;
use sdf_grid::SdfGrid;
use sdf_grid::math::{Point, Real, Vector};
use sph_core::{Boundary, BoundaryError, BoundaryReport, FluidPush, WallLoad, WallSample};

/// One wall: a grid and its contact parameters (see [`collide_core::Body`]), and its
/// path when it moves.
#[derive(Clone, Debug)]
pub struct Wall {
    /// The distance field, metres.
    pub grid: SdfGrid,
    /// Contact distance from the surface, metres.
    pub thickness: Real,
    /// Normal restitution in [0, 1].
    pub restitution: Real,
    /// Coulomb friction coefficient.
    pub friction: Real,
    /// Where the wall is over time (its grid stays in the wall's own frame); `None` for a
    /// still wall whose grid's frame is the world's.
    pub trajectory: Option<Arc<dyn Trajectory>>,
    /// The rigid body the wall is, when the fluid pushes it (its pose maps the grid's
    /// frame to the world); a wall has a trajectory or a body, not both.
    pub dynamic: Option<RigidBody>,
}

impl Wall {
    /// A wall with the paper's defaults (thickness 0, elastic, frictionless).
    pub fn new(grid: SdfGrid) -> Self {
        Self {
            grid,
            thickness: 0.0,
            restitution: 1.0,
            friction: 0.0,
            trajectory: None,
            dynamic: None,
        }
    }

    /// The wall as the dynamic body `body`, pushed by the fluid.
    pub fn with_body(mut self, body: RigidBody) -> Self {
        self.dynamic = Some(body);
        self
    }

    /// The wall moving along `trajectory`.
    pub fn with_trajectory(mut self, trajectory: Arc<dyn Trajectory>) -> Self {
        self.trajectory = Some(trajectory);
        self
    }

    /// The collision body this wall stands for, without its motion.
    pub fn body(&self) -> Body<'_> {
        Body::new(&self.grid)
            .with_thickness(self.thickness)
            .with_restitution(self.restitution)
            .with_friction(self.friction)
    }
}

/// Walls resolved with one collision mode.
///
/// Bodies are resolved one after another, per particle: the first moves the particle over
/// the step; each later body re-runs the step from the start position along the straight
/// chord to where the earlier bodies left the particle (the step itself when none touched
/// it), and a contact it finds replaces the earlier result. Because that response can
/// carry the particle into a body already passed, the bodies are gone over again until
/// none finds a contact on the final chord (a bounded number of rounds; a particle that
/// does not settle stays at its start and is counted in [`BoundaryReport::held`]). Each
/// body culls on its own, so far walls cost a bounds lookup per particle.
pub struct SdfWalls {
    walls: Vec<Wall>,
    mode: Box<dyn CollisionMode>,
    options: PassOptions,
    /// The time set, seconds, and each moving wall's state then (`None` for still walls).
    time: Real,
    now: Vec<Option<WallNow>>,
    speed: Real,
    /// Each dynamic wall's motion over the step that [`Boundary::push`] began, until the
    /// step's pass has run.
    stepping: Vec<Option<StepMotion>>,
    /// Each dynamic wall's motion over the last step that ran its pass.
    last_step: Vec<Option<StepMotion>>,
    /// The mass of one particle, kg, from the last push.
    particle_mass: Real,
    /// Everything each wall has taken from the fluid since the start (wall pressure and
    /// collision impulses) and, for still walls, from the dynamic bodies' contacts, world
    /// frame.
    taken: Vec<WallLoad>,
    /// Each dynamic wall's surface points in its own frame (empty for other walls).
    samples: Vec<Vec<Point>>,
    /// Each dynamic wall's contacts with the still walls over the last step.
    contacts: Vec<ContactReport>,
    /// The deepest overlap of a dynamic body with a still wall after any step, metres.
    deepest: Real,
}

/// A moving wall at the time set.
#[derive(Clone, Copy, Debug)]
struct WallNow {
    pose: Pose,
    pivot: Point,
    linear: Vector,
    angular: Vector,
}

impl WallNow {
    /// `p` in the wall's frame.
    #[inline]
    fn to_body(self, p: &Point) -> Point {
        self.pose.to_body(p)
    }
}

impl SdfWalls {
    /// Walls resolved by `mode`.
    ///
    /// # Errors
    /// The first wall that `collide-core` refuses (a thickness a shell cannot represent,
    /// a restitution outside [0, 1]), or a wall with both a trajectory and a body.
    pub fn new(walls: Vec<Wall>, mode: Box<dyn CollisionMode>) -> Result<Self, collide_core::CollideError> {
        for (i, w) in walls.iter().enumerate() {
            w.body().validate()?;
            if w.trajectory.is_some() && w.dynamic.is_some() {
                return Err(collide_core::CollideError::InvalidMotion(format!(
                    "wall {i} has both a prescribed trajectory and a dynamic body"
                )));
            }
        }
        let mut s = Self {
            now: vec![None; walls.len()],
            stepping: vec![None; walls.len()],
            last_step: vec![None; walls.len()],
            taken: vec![WallLoad::default(); walls.len()],
            samples: walls
                .iter()
                .map(|w| {
                    if w.dynamic.is_some() {
                        contact::surface_samples(&w.grid, w.thickness)
                    } else {
                        Vec::new()
                    }
                })
                .collect(),
            contacts: vec![ContactReport::default(); walls.len()],
            deepest: 0.0,
            walls,
            mode,
            options: PassOptions::default(),
            time: 0.0,
            speed: 0.0,
            particle_mass: 0.0,
        };
        s.move_to(0.0)?;
        Ok(s)
    }

    /// The time set, seconds.
    pub fn time(&self) -> Real {
        self.time
    }

    /// The walls, as given.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The dynamic body of each wall (`None` for still and prescribed walls), in its state
    /// at the end of the last step.
    pub fn bodies(&self) -> impl Iterator<Item = Option<&RigidBody>> {
        self.walls.iter().map(|w| w.dynamic.as_ref())
    }

    /// Each dynamic wall's motion over the last step whose collision pass ran (`None` for
    /// other walls, and before the first step): where a leak count judges that step.
    pub fn last_step_motions(&self) -> &[Option<StepMotion>] {
        &self.last_step
    }

    /// What each wall has taken from the fluid since the start, world frame: the
    /// opposite of the momentum (N s) and of the angular momentum about the world origin
    /// (N m s) that its wall pressure and its collisions gave the particles. With the
    /// gravity on fluid and bodies, it closes the momentum budget of a run.
    pub fn taken(&self) -> &[WallLoad] {
        &self.taken
    }

    /// Each wall's contacts with the still walls over the last step (the default for
    /// walls that are not dynamic).
    pub fn contacts(&self) -> &[ContactReport] {
        &self.contacts
    }

    /// The deepest overlap of a dynamic body's surface with a still wall after any step
    /// so far, metres.
    pub fn deepest_contact(&self) -> Real {
        self.deepest
    }

    /// The still walls, as the dynamic bodies' contacts see them; `stepping` is the
    /// dynamic wall whose body is out of it while it steps.
    fn still_walls(&self, stepping: usize) -> Vec<contact::StillWall<'_>> {
        self.walls
            .iter()
            .enumerate()
            .filter(|(i, w)| *i != stepping && w.trajectory.is_none() && w.dynamic.is_none())
            .map(|(index, w)| contact::StillWall {
                index,
                grid: &w.grid,
                thickness: w.thickness,
                friction: w.friction,
            })
            .collect()
    }

    /// Steps the dynamic body of wall `k` (taken out of it) over the step of `push`
    /// under the fluid's `load`, gravity and its contacts with the still walls, which take
    /// the contacts' reaction.
    fn step_body(
        &mut self,
        k: usize,
        body: &mut RigidBody,
        load: &WallLoad,
        push: &FluidPush<'_>,
    ) -> Result<StepMotion, BoundaryError> {
        body.apply_impulse_with_moment(load.impulse, load.moment)?;
        let still = self.still_walls(k);
        let (shares, active) = contact::resolve(body, &self.samples[k], &still, push.dt, push.gravity)?;
        let motion = body.step(push.dt, push.gravity)?;
        let report = contact::report(body, &self.samples[k], &still, active);
        drop(still);
        for (wall, impulse, moment) in shares {
            self.taken[wall].merge(&WallLoad {
                impulse: -impulse,
                moment: -moment,
            });
        }
        self.deepest = self.deepest.max(report.deepest);
        self.contacts[k] = report;
        Ok(motion)
    }

    /// Each wall's pose at the time set (the identity for a still wall).
    pub fn poses(&self) -> Vec<Pose> {
        self.now
            .iter()
            .map(|n| n.map_or_else(Pose::identity, |n| n.pose))
            .collect()
    }

    fn move_to(&mut self, time: Real) -> Result<(), collide_core::CollideError> {
        if !time.is_finite() {
            return Err(collide_core::CollideError::InvalidMotion(format!(
                "time {time} s is not finite"
            )));
        }
        self.time = time;
        self.speed = 0.0;
        for (w, now) in self.walls.iter().zip(&mut self.now) {
            // A dynamic wall is where its body is; it turns about its centre of mass.
            let (pose, linear, angular, pivot_body) = match (&w.trajectory, &w.dynamic) {
                (Some(t), _) => {
                    let (linear, angular) = t.velocity_at(time);
                    (t.pose_at(time), linear, angular, t.pivot())
                }
                (None, Some(b)) => (
                    b.pose(),
                    b.linear_velocity(),
                    b.angular_velocity(),
                    Point::from(b.mass_properties().center_of_mass),
                ),
                (None, None) => continue,
            };
            let finite = pose.is_finite() && linear.iter().chain(angular.iter()).all(|c| c.is_finite());
            if !finite {
                return Err(collide_core::CollideError::InvalidMotion(format!(
                    "the pose or velocity at {time} s is not finite"
                )));
            }
            let pivot = pose.to_world(&pivot_body);
            // The fastest point of the grid's box: the grid reaches no farther.
            let b = w.grid.spec().bounds();
            let mut reach: Real = 0.0;
            for i in 0..8 {
                let c = Point::new(
                    if i & 1 == 0 { b.min.x } else { b.max.x },
                    if i & 2 == 0 { b.min.y } else { b.max.y },
                    if i & 4 == 0 { b.min.z } else { b.max.z },
                );
                reach = reach.max((c - pivot_body).norm());
            }
            self.speed = self.speed.max(linear.norm() + angular.norm() * reach);
            *now = Some(WallNow {
                pose,
                pivot,
                linear,
                angular,
            });
        }
        Ok(())
    }
}

impl Boundary for SdfWalls {
    fn is_empty(&self) -> bool {
        self.walls.is_empty()
    }

    fn set_time(&mut self, time: Real) -> Result<(), BoundaryError> {
        // Dynamic walls move by their own steps, so they are read again at every call.
        if time != self.time || self.pushed_walls() > 0 {
            self.move_to(time)?;
        }
        Ok(())
    }

    fn pushed_walls(&self) -> usize {
        self.walls.iter().filter(|w| w.dynamic.is_some()).count()
    }

    fn push(&mut self, push: &FluidPush<'_>) -> Result<(), BoundaryError> {
        self.particle_mass = push.particle_mass;
        for k in 0..self.walls.len() {
            let load = push.loads.get(k).copied().unwrap_or_default();
            self.taken[k].merge(&load);
            // Out of its wall while the still walls are read.
            let Some(mut body) = self.walls[k].dynamic.take() else {
                continue;
            };
            let stepped = self.step_body(k, &mut body, &load, push);
            self.walls[k].dynamic = Some(body);
            self.stepping[k] = Some(stepped?);
        }
        Ok(())
    }

    fn state(&self) -> Vec<Real> {
        if self.pushed_walls() == 0 {
            return Vec::new();
        }
        let mut state = Vec::new();
        for b in self.walls.iter().filter_map(|w| w.dynamic.as_ref()) {
            state.extend_from_slice(&b.state());
            // The collision pass's impulses wait on the body for its next step.
            let l = b.loads();
            for v in [l.impulse, l.angular_impulse, l.force, l.torque] {
                state.extend(v.iter());
            }
        }
        for t in &self.taken {
            state.extend(t.impulse.iter().chain(t.moment.iter()));
        }
        state.push(self.deepest);
        state
    }

    fn set_state(&mut self, state: &[Real]) -> Result<(), BoundaryError> {
        let bodies = self.pushed_walls();
        if bodies == 0 && state.is_empty() {
            return Ok(());
        }
        let expected = bodies * BODY_STATE_LEN + 6 * self.walls.len() + 1;
        if state.len() != expected {
            return Err(format!(
                "a state of {} values for walls that hold {expected} ({bodies} dynamic bodies of \
                 {BODY_STATE_LEN} with their pending loads, 6 per wall for what it took from the fluid, and the deepest contact)",
                state.len()
            )
            .into());
        }
        let (state, deepest) = state.split_at(state.len() - 1);
        let deepest = deepest[0];
        if !(deepest.is_finite() && deepest >= 0.0) {
            return Err(format!("a deepest contact of {deepest} m is not a depth").into());
        }
        let (body_state, taken) = state.split_at(bodies * BODY_STATE_LEN);
        let mut restored = Vec::with_capacity(bodies);
        for (b, s) in self
            .walls
            .iter()
            .filter_map(|w| w.dynamic.as_ref())
            .zip(body_state.chunks_exact(BODY_STATE_LEN))
        {
            let (s, l) = s.split_at(STATE_LEN);
            let mut b = b.clone();
            b.set_state(s.try_into().expect("chunks of STATE_LEN"))?;
            let v = |i: usize| Vector::new(l[3 * i], l[3 * i + 1], l[3 * i + 2]);
            b.set_loads(Loads {
                impulse: v(0),
                angular_impulse: v(1),
                force: v(2),
                torque: v(3),
            })?;
            restored.push(b);
        }
        if let Some(bad) = taken.iter().find(|v| !v.is_finite()) {
            return Err(format!("a wall's exchanged momentum {bad} is not finite").into());
        }
        let mut restored = restored.into_iter();
        for w in &mut self.walls {
            if let Some(b) = &mut w.dynamic {
                *b = restored.next().expect("one restored body per dynamic wall");
            }
        }
        for (t, v) in self.taken.iter_mut().zip(taken.chunks_exact(6)) {
            t.impulse = Vector::new(v[0], v[1], v[2]);
            t.moment = Vector::new(v[3], v[4], v[5]);
        }
        self.deepest = deepest;
        self.stepping.iter_mut().for_each(|s| *s = None);
        self.last_step.iter_mut().for_each(|s| *s = None);
        self.move_to(self.time)?;
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn wall_speed(&self) -> Real {
        self.speed
    }

    fn for_each_wall(&self, p: &Point, reach: Real, f: &mut dyn FnMut(WallSample)) {
        for (wall, (w, now)) in self.walls.iter().zip(&self.now).enumerate() {
            let q = match now {
                Some(n) => n.to_body(p),
                None => *p,
            };
            // The cached block minimum rejects most particles without reading the grid.
            if w.grid.lower_bound(&q) > reach {
                continue;
            }
            let dg = w.grid.distance_and_gradient(&q);
            if dg.distance >= reach {
                continue;
            }
            let n = dg.gradient.norm();
            if n > 0.0 && n.is_finite() {
                let normal = dg.gradient / n;
                f(match now {
                    None => WallSample {
                        distance: dg.distance,
                        normal,
                        velocity: Vector::zeros(),
                        wall,
                    },
                    Some(m) => WallSample {
                        distance: dg.distance,
                        normal: m.pose.rotation * normal,
                        velocity: m.linear + m.angular.cross(&(p - m.pivot)),
                        wall,
                    },
                });
            }
        }
    }

    fn advance(
        &mut self,
        positions: &mut [Point],
        velocities: &mut [Vector],
        dt: Real,
    ) -> Result<BoundaryReport, BoundaryError> {
        validate_time_step(dt)?;
        let mut ctxs = Vec::with_capacity(self.walls.len());
        for (k, w) in self.walls.iter().enumerate() {
            let mut body = w.body();
            if let Some(t) = &w.trajectory {
                body = body.with_motion(t.step_motion(self.time, dt)?);
            }
            if w.dynamic.is_some() {
                let Some(motion) = self.stepping[k] else {
                    return Err(format!(
                        "wall {k} is a dynamic body with no motion over this step: the \
                         fluid's push must come before the step's collision pass"
                    )
                    .into());
                };
                body = body.with_motion(motion);
            }
            body.validate()?;
            self.mode.check(&body, dt)?;
            ctxs.push(StepContext::new(&body, dt));
        }
        // What the pass gives the particles is measured only where a body takes it back.
        let exchange = self.pushed_walls() > 0;
        let walls = self.walls.len();
        let mode = &*self.mode;
        let cull = self.options.cull;
        let reports = map_chunks(Particles::new(positions, velocities), |c| {
            let mut report = PassReport::default();
            let mut held = 0;
            let mut given = if exchange {
                vec![WallLoad::default(); walls]
            } else {
                Vec::new()
            };
            for (p, v) in c.positions.iter_mut().zip(c.velocities.iter_mut()) {
                let (p0, v0) = (*p, *v);
                let (settled, last) = resolve_walls(mode, &ctxs, cull, dt, p, v, &mut report);
                held += usize::from(!settled);
                if let (true, Some(k)) = (exchange, last) {
                    // Per unit particle mass; the particle's last contact answers for it.
                    given[k].impulse += *v - v0;
                    given[k].moment += p.coords.cross(v) - p0.coords.cross(&v0);
                }
            }
            (report, held, given)
        })?;
        let mut total = PassReport::default();
        let mut held = 0;
        let mut given = vec![WallLoad::default(); if exchange { walls } else { 0 }];
        for (r, h, g) in &reports {
            total.merge(r);
            held += h;
            for (t, g) in given.iter_mut().zip(g) {
                t.merge(g);
            }
        }
        drop(ctxs);
        let m = self.particle_mass;
        for (k, g) in given.iter().enumerate() {
            // The wall takes the opposite of what it gave the particles.
            let (impulse, moment) = (-g.impulse * m, -g.moment * m);
            self.taken[k].merge(&WallLoad { impulse, moment });
            if let Some(b) = &mut self.walls[k].dynamic {
                b.apply_impulse_with_moment(impulse, moment)?;
            }
        }
        self.last_step.clone_from(&self.stepping);
        self.stepping.iter_mut().for_each(|s| *s = None);
        Ok(BoundaryReport {
            tested: total.tested,
            culled: total.culled,
            hits: total.hits,
            contacts: total.bounces,
            started_inside: total.started_inside,
            held,
        })
    }

    fn project_out(&self, positions: &mut [Point]) -> Result<usize, BoundaryError> {
        let mut moved = 0;
        for p in positions.iter_mut() {
            let mut was_inside = false;
            for (w, now) in self.walls.iter().zip(&self.now) {
                // Moved in the wall's own frame, where its grid is.
                let mut q = match now {
                    Some(n) => n.to_body(p),
                    None => *p,
                };
                // Newton steps to just past phi = thickness, clear of the passes' contact
                // margin, along the smoothed gradient; a few suffice for a distance field.
                let target = w.thickness + 1e-6 * w.grid.spec().cell_size();
                let mut inside = false;
                for _ in 0..16 {
                    let dg = w.grid.distance_and_central_gradient(&q);
                    if dg.distance >= target {
                        break;
                    }
                    inside = true;
                    let g2 = dg.gradient.norm_squared();
                    if g2.is_nan() || g2 <= 1e-12 {
                        break;
                    }
                    q += dg.gradient * ((target - dg.distance) / g2 * 1.0001);
                }
                if inside {
                    *p = match now {
                        Some(n) => n.pose.to_world(&q),
                        None => q,
                    };
                    was_inside = true;
                }
            }
            moved += usize::from(was_inside);
        }
        Ok(moved)
    }
}

/// How many times the walls are gone over for one particle before its path is taken as
/// unsettled: two rounds suffice where two walls meet at a right angle.
const MAX_ROUNDS: usize = 4;

/// Resolves one particle against every wall; returns whether the walls settled on one
/// path (the particle is held at its start otherwise) and which wall answered last (the
/// last with a contact; `None` when none touched the particle).
///
/// The walls are taken in turn, each from the start position along the chord to where
/// the earlier walls left the particle (the straight step until one touches it). A
/// later wall's response can carry the particle into an earlier one (sliding down a side
/// wall into a plate that meets it), so the walls are gone over again, in turn, until
/// every other wall has found no contact on the chord since the last change: the end is
/// then valid for all of them. A particle whose walls have not settled after
/// [`MAX_ROUNDS`] rounds stays at its start, which was valid, with the last response's
/// velocity.
fn resolve_walls(
    mode: &dyn CollisionMode,
    ctxs: &[StepContext<'_>],
    cull: bool,
    dt: Real,
    p: &mut Point,
    v: &mut Vector,
    report: &mut PassReport,
) -> (bool, Option<usize>) {
    let n = ctxs.len();
    let start = *p;
    let mut touched = false;
    let mut last = None;
    // Walls in a row, the changing one included, that left the path as it was.
    let mut quiet = 0;
    let mut evaluations = 0;
    while quiet < n {
        if evaluations == MAX_ROUNDS * n {
            *p = start;
            return (false, last);
        }
        let ctx = &ctxs[evaluations % n];
        // After the first round only contacts are counted: the particle was tested once.
        let mut again = PassReport::default();
        let counts = if evaluations < n { &mut *report } else { &mut again };
        // The straight step until a wall touches the particle, then the chord from the
        // start to where the walls left it.
        let (mut q, mut u) = if touched {
            (start, (*p - start) / dt)
        } else {
            (start, *v)
        };
        if resolve_one(mode, ctx, cull, &mut q, &mut u, counts) > 0 {
            *p = q;
            *v = u;
            touched = true;
            last = Some(evaluations % n);
            quiet = 1;
        } else {
            if !touched {
                // The free end `start + v dt`, the same for every wall.
                *p = q;
            }
            quiet += 1;
        }
        if evaluations >= n {
            report.bounces += again.bounces;
            report.max_residual_penetration = report
                .max_residual_penetration
                .max(again.max_residual_penetration);
        }
        evaluations += 1;
    }
    (true, last)
}

#[cfg(test)]
mod tests {
    use sdf_grid::generate::sample_shape;
    use sdf_grid::math::Aabb;
    use sdf_grid::{GridSpec, Shape};

    use collide_predictive::{Predictive, Variant};

    use super::*;

    fn floor() -> SdfGrid {
        let floor = Shape::Plane {
            point: Point::origin(),
            normal: Vector::y(),
        };
        let spec = GridSpec::covering(
            &Aabb::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0)),
            0.05,
        )
        .unwrap();
        sample_shape(&floor, spec).unwrap()
    }

    #[test]
    fn projects_particles_out_and_samples_walls() {
        let walls = SdfWalls::new(
            vec![Wall::new(floor())],
            Box::new(Predictive::variant(Variant::Exact)),
        )
        .unwrap();
        let mut p = vec![Point::new(0.1, -0.3, 0.2), Point::new(0.0, 0.5, 0.0)];
        assert_eq!(walls.project_out(&mut p).unwrap(), 1);
        assert!(p[0].y >= 0.0 && p[0].y < 1e-4, "{}", p[0].y);
        assert_eq!(p[1], Point::new(0.0, 0.5, 0.0));
        let mut seen = Vec::new();
        walls.for_each_wall(&Point::new(0.0, 0.03, 0.0), 0.08, &mut |s| seen.push(s));
        assert_eq!(seen.len(), 1);
        assert!((seen[0].distance - 0.03).abs() < 1e-12);
        assert!((seen[0].normal - Vector::y()).norm() < 1e-12);
        seen.clear();
        walls.for_each_wall(&Point::new(0.0, 0.5, 0.0), 0.08, &mut |s| seen.push(s));
        assert!(seen.is_empty());
    }

    /// A wall sliding at a constant velocity, for the tests.
    #[derive(Debug)]
    struct Sliding(Vector);

    impl Trajectory for Sliding {
        fn pose_at(&self, t: Real) -> Pose {
            Pose::new(Default::default(), self.0 * t)
        }
        fn pivot(&self) -> Point {
            Point::origin()
        }
    }

    #[test]
    fn a_rising_floor_lifts_the_fluid_in_its_own_frame() {
        let mut walls = SdfWalls::new(
            vec![Wall::new(floor()).with_trajectory(Arc::new(Sliding(Vector::new(0.0, 2.0, 0.0))))],
            Box::new(Predictive::variant(Variant::Exact)),
        )
        .unwrap();
        assert!((walls.wall_speed() - 2.0).abs() < 1e-6, "{}", walls.wall_speed());
        walls.set_time(0.1).unwrap();
        // The floor is now at y = 0.2: a particle at 0.1 is inside and projected above it.
        let mut p = vec![Point::new(0.0, 0.1, 0.0)];
        assert_eq!(walls.project_out(&mut p).unwrap(), 1);
        assert!(p[0].y >= 0.2 && p[0].y < 0.2 + 1e-4, "{}", p[0]);
        let mut seen = Vec::new();
        walls.for_each_wall(&Point::new(0.0, 0.23, 0.0), 0.08, &mut |s| seen.push(s));
        assert_eq!(seen.len(), 1);
        assert!((seen[0].distance - 0.03).abs() < 1e-9, "{:?}", seen[0]);
        assert!((seen[0].velocity - Vector::new(0.0, 2.0, 0.0)).norm() < 1e-6);
        // A particle resting 1 cm above it is met after 5 ms and thrown up (elastic).
        let mut p = vec![Point::new(0.0, 0.21, 0.0)];
        let mut v = vec![Vector::zeros()];
        let r = walls.advance(&mut p, &mut v, 0.02).unwrap();
        assert_eq!(r.hits, 1);
        assert!((v[0] - Vector::new(0.0, 4.0, 0.0)).norm() < 1e-6, "{}", v[0]);
        assert!((p[0].y - (0.21 + 4.0 * 0.015)).abs() < 1e-6, "{}", p[0]);
        assert_eq!(walls.time(), 0.1);
        assert!((walls.poses()[0].translation.y - 0.2).abs() < 1e-12);
    }

    #[test]
    fn two_walls_both_hold() {
        // A floor and a ceiling; particles thrown at either stay between them.
        let ceiling = {
            let s = Shape::Plane {
                point: Point::new(0.0, 0.5, 0.0),
                normal: -Vector::y(),
            };
            let spec = GridSpec::covering(
                &Aabb::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0)),
                0.05,
            )
            .unwrap();
            sample_shape(&s, spec).unwrap()
        };
        let mut walls = SdfWalls::new(
            vec![Wall::new(floor()), Wall::new(ceiling)],
            Box::new(Predictive::variant(Variant::Exact)),
        )
        .unwrap();
        let mut p = vec![Point::new(0.0, 0.25, 0.0); 3];
        let mut v = vec![
            Vector::new(0.0, -3.0, 0.0),
            Vector::new(0.0, 3.0, 0.0),
            Vector::new(1.0, 0.0, 0.0),
        ];
        let r = walls.advance(&mut p, &mut v, 0.1).unwrap();
        assert_eq!(r.hits, 2);
        assert!((p[0].y - 0.05).abs() < 1e-9, "{}", p[0].y);
        assert!((p[1].y - 0.45).abs() < 1e-9, "{}", p[1].y);
        assert!((p[2] - Point::new(0.1, 0.25, 0.0)).norm() < 1e-12);
        assert_eq!(v[0], Vector::new(0.0, 3.0, 0.0));
    }

    /// A plate 1 cm thick that reaches into a side wall, both inelastic, the plate
    /// first: a particle that the plate stops slides into the wall, whose response sends
    /// it down the wall into the plate unless the plate is gone over again.
    fn plate_and_side_wall() -> SdfWalls {
        let domain = Aabb::new(Point::new(-0.2, 0.3, -0.2), Point::new(1.2, 0.8, 0.2));
        let spec = GridSpec::covering(&domain, 0.005).unwrap();
        let plate = Shape::Cuboid {
            min: Point::new(0.0, 0.5, -0.2),
            max: Point::new(1.04, 0.51, 0.2),
        };
        let wall = Shape::Plane {
            point: Point::new(1.0, 0.0, 0.0),
            normal: -Vector::x(),
        };
        let inelastic = |grid| Wall {
            restitution: 0.0,
            ..Wall::new(grid)
        };
        SdfWalls::new(
            vec![
                inelastic(sample_shape(&plate, spec).unwrap()),
                inelastic(sample_shape(&wall, spec).unwrap()),
            ],
            Box::new(Predictive::variant(Variant::Exact)),
        )
        .unwrap()
    }

    #[test]
    fn a_particle_sliding_off_one_wall_is_held_by_the_one_before() {
        use rand::{Rng, SeedableRng};
        let mut walls = plate_and_side_wall();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let n = 20_000;
        let mut p: Vec<Point> = (0..n)
            .map(|_| Point::new(rng.random_range(0.9..0.999), rng.random_range(0.515..0.6), 0.0))
            .collect();
        let mut v: Vec<Vector> = (0..n)
            .map(|_| Vector::new(rng.random_range(0.0..3.0), rng.random_range(-4.0..0.0), 0.0))
            .collect();
        // The case that went through: 5 mm over the plate, 5 mm from the wall.
        p[0] = Point::new(0.995, 0.515, 0.0);
        v[0] = Vector::new(1.0, -2.0, 0.0);
        let start = p.clone();
        let r = walls.advance(&mut p, &mut v, 0.05).unwrap();
        assert!(r.hits > n / 2, "{r:?}");
        assert_eq!(r.held, 0, "{r:?}");
        for (i, (q, s)) in p.iter().zip(&start).enumerate() {
            assert!(q.x <= 1.0, "particle {i} from {s} ended beyond the wall at {q}");
            // Above the plate, never in it or under it (it started above).
            assert!(
                q.y >= 0.51 - 1e-9,
                "particle {i} from {s} ended in the plate at {q}"
            );
        }
        assert!(
            (p[0].y - 0.51).abs() < 1e-3 && (p[0].x - 1.0).abs() < 1e-3,
            "{}",
            p[0]
        );
    }
}
