//! What the fluid needs from its walls: distances for the wall density term, and a
//! collision pass that moves particles over a step without crossing a wall.
//!
//! The solver knows nothing of distance fields or collision modes; a composing crate
//! implements [`Boundary`] over them (Thinwall's `harness` does it with `collide-core`
//! bodies and any `CollisionMode`). [`NoBoundary`] is the empty scene.

use crate::error::BoundaryError;
use crate::math::{Point, Real, Vector};

/// One wall near a particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSample {
    /// Distance from the particle to the wall's surface, metres: positive on the fluid
    /// side, negative inside a solid.
    pub distance: Real,
    /// Unit normal of the surface, pointing into the fluid (towards larger `distance`).
    pub normal: Vector,
    /// Velocity of the wall's material at the particle's position, m/s (world): zero for
    /// a still wall.
    pub velocity: Vector,
    /// Which wall of the boundary this is, `0..` in the boundary's own order: the index
    /// that [`Boundary::push`] gives each wall's load under.
    pub wall: usize,
}

/// What the fluid's wall pressure gave one wall over a step, world frame: the opposite of
/// the momentum the wall term gave the particles near it.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallLoad {
    /// Impulse on the wall, N s.
    pub impulse: Vector,
    /// Its moment about the world origin, N m s: `Σ x_i × J_i` over the particles `x_i`
    /// (where each particle's share `J_i` acts, on the line through it along the wall's
    /// normal).
    pub moment: Vector,
}

impl WallLoad {
    /// Adds another load.
    pub fn merge(&mut self, o: &WallLoad) {
        self.impulse += o.impulse;
        self.moment += o.moment;
    }
}

/// The fluid's push on the walls over the coming step, handed to [`Boundary::push`].
#[derive(Clone, Copy, Debug)]
pub struct FluidPush<'a> {
    /// The wall pressure's load on each wall, by [`WallSample::wall`].
    pub loads: &'a [WallLoad],
    /// The step's length, seconds.
    pub dt: Real,
    /// Gravity, m/s² (world).
    pub gravity: Vector,
    /// Mass of one particle, kg: the collision pass's momentum changes are per particle.
    pub particle_mass: Real,
}

/// Counts of one collision pass, summed over walls: a particle tested against two walls
/// counts twice in `tested`, and a contact that a later wall's result replaced still
/// counts in `hits` and `contacts`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoundaryReport {
    /// Particles tested against some wall (summed over walls).
    pub tested: usize,
    /// Tested particles that were skipped as unable to reach the wall this step.
    pub culled: usize,
    /// Particles with at least one contact with a wall (per wall).
    pub hits: usize,
    /// Contacts handled, counting every bounce.
    pub contacts: usize,
    /// Particles that started the step inside a wall (per wall; then projected out).
    pub started_inside: usize,
    /// Particles whose contacts with several walls did not settle on one path within the
    /// boundary's bound on rounds; they stay where the step began.
    #[serde(default)]
    pub held: usize,
}

impl BoundaryReport {
    /// Adds another pass's counts.
    pub fn merge(&mut self, o: &BoundaryReport) {
        self.tested += o.tested;
        self.culled += o.culled;
        self.hits += o.hits;
        self.contacts += o.contacts;
        self.started_inside += o.started_inside;
        self.held += o.held;
    }
}

/// The walls of a scene, as the solver sees them.
///
/// Walls may move: [`Boundary::set_time`] puts them where they are at a time, the wall
/// samples are taken there, and [`Boundary::advance`] moves them with the particles over
/// the step that starts then. Still walls ignore the time.
pub trait Boundary: Send + Sync {
    /// Whether there are no walls, so the solver can skip every wall term.
    fn is_empty(&self) -> bool;

    /// Puts moving walls at their poses at `time` seconds: the samples of
    /// [`Boundary::for_each_wall`], [`Boundary::wall_speed`] and
    /// [`Boundary::project_out`] are taken there, and [`Boundary::advance`] starts there.
    /// The solver calls it before every use at a new time.
    ///
    /// # Errors
    /// Whatever the walls refuse (a motion that cannot be followed).
    fn set_time(&mut self, time: Real) -> Result<(), BoundaryError> {
        let _ = time;
        Ok(())
    }

    /// The fastest any wall's surface moves at the time set, m/s (0 for still walls): the
    /// solver's CFL number and step control count it with the particles' speeds.
    fn wall_speed(&self) -> Real {
        0.0
    }

    /// Calls `f` for each wall whose surface may lie within `reach` metres of `p`.
    /// Walls farther away may be reported too; the wall term vanishes there.
    fn for_each_wall(&self, p: &Point, reach: Real, f: &mut dyn FnMut(WallSample));

    /// Moves every particle from `positions` with `velocities` over `dt` seconds from the
    /// time set ([`Boundary::set_time`]) and resolves its contacts with the walls, moving
    /// over the same step: on return both arrays hold the end-of-step state. A particle
    /// with no contact ends at `p + v dt`.
    ///
    /// # Errors
    /// Whatever the walls refuse (a step or thickness the collision mode cannot handle).
    fn advance(
        &mut self,
        positions: &mut [Point],
        velocities: &mut [Vector],
        dt: Real,
    ) -> Result<BoundaryReport, BoundaryError>;

    /// Projects particles that lie inside a wall out onto its surface; returns how many
    /// moved. Run once before the first step so no particle starts inside.
    ///
    /// # Errors
    /// Whatever the walls refuse.
    fn project_out(&self, positions: &mut [Point]) -> Result<usize, BoundaryError>;

    /// How many walls the fluid pushes (walls that move by the loads on them); 0, the
    /// default, lets the solver skip measuring its wall pressure's reaction.
    fn pushed_walls(&self) -> usize {
        0
    }

    /// Hands the walls the fluid's push over the coming step, before
    /// [`Boundary::advance`] of the same step: walls that move by it take their motion
    /// over the step from it (and from the collision impulses of the step before). Called
    /// once a step, empty fluid included, only when [`Boundary::pushed_walls`] is above 0.
    ///
    /// # Errors
    /// Whatever the walls refuse (a load or motion that is not finite).
    fn push(&mut self, push: &FluidPush<'_>) -> Result<(), BoundaryError> {
        let _ = push;
        Ok(())
    }

    /// The walls' own state between steps, for a snapshot (empty, the default, for walls
    /// whose state is a function of time).
    fn state(&self) -> Vec<Real> {
        Vec::new()
    }

    /// Puts the walls back in a state of [`Boundary::state`].
    ///
    /// # Errors
    /// [`BoundaryError`] for a state that does not fit these walls; they are unchanged
    /// then.
    fn set_state(&mut self, state: &[Real]) -> Result<(), BoundaryError> {
        if state.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "walls without a state of their own were given {} values",
                state.len()
            )
            .into())
        }
    }

    /// The walls as `Any`, so the code that built them can read them back (their poses
    /// for the frames) through the simulation that owns them.
    fn as_any(&self) -> &dyn std::any::Any;
}

/// No walls: particles move freely.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoBoundary;

impl Boundary for NoBoundary {
    fn is_empty(&self) -> bool {
        true
    }

    fn for_each_wall(&self, _p: &Point, _reach: Real, _f: &mut dyn FnMut(WallSample)) {}

    fn advance(
        &mut self,
        positions: &mut [Point],
        velocities: &mut [Vector],
        dt: Real,
    ) -> Result<BoundaryReport, BoundaryError> {
        use rayon::prelude::*;
        positions
            .par_iter_mut()
            .zip(velocities.par_iter())
            .with_min_len(4096)
            .for_each(|(p, v)| *p += v * dt);
        Ok(BoundaryReport::default())
    }

    fn project_out(&self, _positions: &mut [Point]) -> Result<usize, BoundaryError> {
        Ok(0)
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
