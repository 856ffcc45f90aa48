//! A simulation's state between two steps, taken and restored bitwise.

use super::Simulation;
use crate::error::{Result, SphError};
use crate::fluid::Fluid;
use crate::math::{Point, Real, Vector};
use crate::source::EmitterState;
use crate::step_control::{Hold, StepController};

/// A simulation's whole state between two steps: enough to continue it bitwise in a new
/// [`Simulation`] built from the same configuration, solver, walls and emitters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    /// Simulated time, seconds.
    pub time: Real,
    /// Steps taken.
    pub steps: u64,
    /// Whether particles inside walls were already projected out.
    pub prepared: bool,
    /// The id the next new particle gets.
    pub next_id: u32,
    /// Positions, metres, in particle order.
    pub positions: Vec<Point>,
    /// Velocities, m/s.
    pub velocities: Vec<Vector>,
    /// Densities of the last step, kg/m³.
    pub densities: Vec<Real>,
    /// Stable particle ids.
    pub ids: Vec<u32>,
    /// Each nozzle's distance travelled since its last layer, metres.
    pub emitters: Vec<Real>,
    /// The solver's name, checked on restore.
    pub solver: String,
    /// The solver's per-particle state (see [`Solver::state`](crate::Solver::state)).
    pub solver_state: Vec<Vec<Real>>,
    /// The halves of a failed step still to take: (length in seconds, halvings), the
    /// next last (see [`Limits::max_step_halvings`](crate::Limits::max_step_halvings)).
    #[serde(default)]
    pub pending_steps: Vec<(Real, u32)>,
    /// The shorter steps that follow a halving, while they hold.
    #[serde(default)]
    pub hold: Option<Hold>,
    /// The walls' own state (see [`Boundary::state`](crate::Boundary::state)): empty
    /// unless walls move by the fluid's push.
    #[serde(default)]
    pub boundary_state: Vec<Real>,
}

impl Simulation {
    /// The state between steps, to save and [`restore`](Self::restore) later.
    pub fn snapshot(&self) -> Snapshot {
        let (pending_steps, hold) = self.control.state();
        Snapshot {
            time: self.time,
            steps: self.steps,
            prepared: self.prepared,
            next_id: self.fluid.next_id(),
            positions: self.fluid.positions.clone(),
            velocities: self.fluid.velocities.clone(),
            densities: self.fluid.densities.clone(),
            ids: self.fluid.ids.clone(),
            emitters: self.emitters.iter().map(EmitterState::travelled).collect(),
            solver: self.solver.name().to_string(),
            solver_state: self.solver.state(),
            pending_steps,
            hold,
            boundary_state: self.boundary.state(),
        }
    }

    /// Continues from `snapshot`. The simulation must have been built like the one that
    /// took it (the same configuration, solver, walls and nozzles); what can be checked is.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] for a snapshot of another solver, another number of
    /// nozzles, a non-finite time, or particle arrays that do not fit together; the
    /// simulation is unchanged then.
    pub fn restore(&mut self, snapshot: Snapshot) -> Result<()> {
        let bad = |name, value: Real, reason| SphError::InvalidParameter { name, value, reason };
        if snapshot.solver != self.solver.name() {
            return Err(bad(
                "snapshot solver",
                Real::NAN,
                "must be the simulation's solver",
            ));
        }
        if snapshot.emitters.len() != self.emitters.len() {
            return Err(bad(
                "snapshot nozzles",
                snapshot.emitters.len() as Real,
                "must match the simulation's nozzles",
            ));
        }
        if !snapshot.time.is_finite() || snapshot.time < 0.0 {
            return Err(bad(
                "snapshot time",
                snapshot.time,
                "must be finite and non-negative",
            ));
        }
        StepController::check_state(&snapshot.pending_steps, snapshot.hold)?;
        if let Some(t) = snapshot.emitters.iter().find(|t| !t.is_finite() || **t < 0.0) {
            return Err(bad(
                "snapshot nozzle travel",
                *t,
                "must be finite and non-negative",
            ));
        }
        self.check_capacity(snapshot.positions.len().saturating_sub(self.fluid.len()))?;
        let fluid = Fluid::from_parts(
            snapshot.positions,
            snapshot.velocities,
            snapshot.densities,
            snapshot.ids,
            snapshot.next_id,
        )?;
        let walls_before = self.boundary.state();
        self.boundary
            .set_state(&snapshot.boundary_state)
            .map_err(SphError::Boundary)?;
        if let Err(e) = self.solver.set_state(snapshot.solver_state, fluid.len()) {
            // Put back what the walls were given: the simulation is unchanged on an error.
            self.boundary
                .set_state(&walls_before)
                .map_err(SphError::Boundary)?;
            return Err(e);
        }
        self.fluid = fluid;
        for (e, t) in self.emitters.iter_mut().zip(snapshot.emitters) {
            e.set_travelled(t);
        }
        self.time = snapshot.time;
        self.steps = snapshot.steps;
        self.prepared = snapshot.prepared;
        self.control.set_state(snapshot.pending_steps, snapshot.hold);
        self.measured = false;
        if let Some(m) = &mut self.motion_start {
            m.clear();
        }
        Ok(())
    }
}
