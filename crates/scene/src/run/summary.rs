//! `summary.json`: what a run did, written when it ends (and read back by a resume that
//! finds the run already complete).

use sph_core::{BoundaryReport, Real, StepTimings};

/// Mean and maximum of a per-step quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stat {
    /// Mean over steps.
    pub mean: Real,
    /// Largest value.
    pub max: Real,
}

/// Leaks through one body.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyLeaks {
    /// The body's name.
    pub body: String,
    /// Particles that leaked through it, each counted once.
    pub particles: usize,
}

/// What a run did: `summary.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// The scene's title.
    pub scene: String,
    /// `completed`, `failed` or `interrupted`.
    pub status: String,
    /// Why it failed.
    pub error: Option<String>,
    /// The solver.
    pub solver: String,
    /// The collision mode.
    pub collision: String,
    /// Particles at the end.
    pub particles: usize,
    /// The most particles at once.
    pub max_particles: usize,
    /// Particles emitted by nozzles.
    pub emitted: u64,
    /// Particles removed for leaving the domain.
    pub escaped: u64,
    /// Particles projected out of bodies before the first step.
    pub projected: u64,
    /// Particles of the fluid blocks left out because a dynamic body stands there.
    pub removed_in_bodies: u64,
    /// The deepest overlap of a dynamic body with a still body after any step, metres.
    pub deepest_contact: Real,
    /// Steps taken.
    pub steps: u64,
    /// Simulated seconds.
    pub simulated_time: Real,
    /// Wall-clock seconds, across resumes.
    pub wall_time: Real,
    /// Simulated seconds per wall second.
    pub speed: Real,
    /// Particle-steps per wall second.
    pub particle_steps_per_second: Real,
    /// Leaks per body, counted geometrically (see [`crate::leaks`]).
    pub leaked: Vec<BodyLeaks>,
    /// Leaks of all bodies.
    pub leaked_total: usize,
    /// Mean relative compression per step.
    pub density_error: Stat,
    /// CFL number per step.
    pub cfl: Stat,
    /// Step length, seconds.
    pub dt: Stat,
    /// Smallest step, seconds.
    pub dt_min: Real,
    /// Steps taken at a fraction of their planned length because a longer one failed or
    /// was foreseen to (the scene's `limits.max_step_halvings`).
    pub halved_steps: u64,
    /// Steps that failed and were taken again in halves: their work was thrown away.
    pub redone_steps: u64,
    /// Pressure-solve iterations per step.
    pub solver_iterations: Stat,
    /// Collision counts summed over steps.
    pub collisions: BoundaryReport,
    /// Tested particles that were culled, over all steps.
    pub culled_fraction: Real,
    /// Frames written.
    pub frames: usize,
    /// Times the run was resumed.
    pub resumed: u32,
    /// Where the time went, seconds.
    pub timings: StepTimings,
    /// The linear momentum budget of a run with dynamic bodies (see [`crate::budget`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub momentum: Option<crate::budget::MomentumBudget>,
}
