//! What a step reports: its length and counts, its solver's and boundary's statistics,
//! and where its wall-clock time went.

use crate::boundary::BoundaryReport;
use crate::math::{Real, Vector};
use crate::solver::SolverStats;

/// Wall-clock seconds spent in each phase of a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepTimings {
    /// Sorting and neighbour lists.
    pub neighbours: Real,
    /// Densities and wall terms.
    pub density: Real,
    /// The solver's velocity update (forces and pressure solves).
    pub forces: Real,
    /// The collision pass, which also integrates positions.
    pub collision: Real,
    /// Emission, removal and checks.
    pub other: Real,
}

impl StepTimings {
    /// Adds another step's timings.
    pub fn add(&mut self, o: &StepTimings) {
        self.neighbours += o.neighbours;
        self.density += o.density;
        self.forces += o.forces;
        self.collision += o.collision;
        self.other += o.other;
    }

    /// The total, seconds.
    pub fn total(&self) -> Real {
        self.neighbours + self.density + self.forces + self.collision + self.other
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepReport {
    /// Steps taken, this one included.
    pub step: u64,
    /// Simulated time at the end of the step, seconds.
    pub time: Real,
    /// The step's length, seconds.
    pub dt: Real,
    /// How many times this step's planned length was halved after failures or a
    /// foreseen failure (see
    /// [`Limits::max_step_halvings`](crate::Limits::max_step_halvings)); 0 for a step
    /// taken as planned.
    pub halvings: u32,
    /// Attempts at this step that failed and were thrown away before it was taken in
    /// halves (see [`Limits::max_step_halvings`](crate::Limits::max_step_halvings)):
    /// work spent on no step.
    pub redone: u32,
    /// The step's CFL number: max speed * dt / spacing.
    pub cfl: Real,
    /// Particles at the end of the step.
    pub particles: usize,
    /// Particles emitted this step.
    pub emitted: usize,
    /// Particles removed this step for leaving the domain.
    pub escaped: usize,
    /// The momentum the emitted particles brought in, kg m/s (world).
    pub emitted_momentum: Vector,
    /// The momentum the escaped particles took out, kg m/s (world), as they left.
    pub escaped_momentum: Vector,
    /// Particles projected out of walls before the first step (first step only).
    pub projected: usize,
    /// Mean relative compression at the start of the step: `mean(max(rho - rho0, 0))/rho0`.
    pub density_error: Real,
    /// Largest relative compression at the start of the step.
    pub max_density_error: Real,
    /// Largest speed after the velocity update, m/s.
    pub max_speed: Real,
    /// The solver's statistics.
    pub solver: SolverStats,
    /// The collision pass's counts.
    pub boundary: BoundaryReport,
    /// Where the time went.
    pub timings: StepTimings,
}
