//! The momentum budget of a run with dynamic bodies: the linear momentum of the fluid and
//! the bodies at the start and the end, and everything from outside that changed it.
//!
//! Inside the system, fluid and bodies exchange momentum through equal and opposite
//! impulses (the wall pressure term and the collision pass, `fluid_walls`), so only what
//! crosses its edge moves the total: gravity on every particle and body over every step,
//! the impulses of the still walls (what `fluid_walls::SdfWalls::taken` books on them,
//! reversed), the particles that nozzles add and those that leave the domain. The budget
//! closes to rounding when the solver's own forces between particles are pairwise equal
//! and opposite; the velocity smoothing of XSPH and the Laplacian viscosities are not,
//! and show up in the residual.

use fluid_walls::SdfWalls;
use sph_core::{Real, Simulation, StepReport, Vector};

/// A run's momentum budget in `summary.json`, kg m/s (world), each a vector `[x, y, z]`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MomentumBudget {
    /// The fluid's and the dynamic bodies' linear momentum at the start.
    pub start: [Real; 3],
    /// The same at the end (with the impulses that the last collision pass left waiting
    /// on the bodies).
    pub end: [Real; 3],
    /// Gravity's impulse on the fluid and the bodies, summed over the steps.
    pub gravity: [Real; 3],
    /// The still walls' impulse on the fluid and the bodies.
    pub walls: [Real; 3],
    /// The momentum the nozzles' particles brought in.
    pub emitted: [Real; 3],
    /// The momentum that particles leaving the domain took out.
    pub escaped: [Real; 3],
    /// `end - start - (gravity + walls + emitted - escaped)`: what the budget misses.
    pub residual: [Real; 3],
    /// `|residual|` over the sum of the terms' magnitudes (0 where they are all zero).
    pub relative_residual: Real,
}

/// The running sums of a budget, kept in the checkpoint.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Budget {
    start: [Real; 3],
    gravity: [Real; 3],
    emitted: [Real; 3],
    escaped: [Real; 3],
}

/// The walls of `sim` when some of them are dynamic bodies.
fn dynamic_walls(sim: &Simulation) -> Option<&SdfWalls> {
    let walls = sim.boundary().as_any().downcast_ref::<SdfWalls>()?;
    walls.bodies().any(|b| b.is_some()).then_some(walls)
}

/// The fluid's and the dynamic bodies' linear momentum now, kg m/s, with the impulses
/// waiting on the bodies for their next step.
fn momentum(sim: &Simulation, walls: &SdfWalls) -> Vector {
    let m = sim.config().fluid.mass();
    let fluid: Vector = sim.fluid().velocities.iter().sum::<Vector>() * m;
    walls
        .bodies()
        .flatten()
        .fold(fluid, |p, b| p + b.linear_momentum() + b.loads().impulse)
}

fn add(sum: &mut [Real; 3], v: Vector) {
    for (s, c) in sum.iter_mut().zip(v.iter()) {
        *s += c;
    }
}

impl Budget {
    /// The budget of `sim` from where it stands; `None` without dynamic bodies.
    pub(crate) fn start(sim: &Simulation) -> Option<Self> {
        let walls = dynamic_walls(sim)?;
        Some(Self {
            start: momentum(sim, walls).into(),
            ..Self::default()
        })
    }

    /// Adds the step of `report` that `sim` has just taken.
    pub(crate) fn record(&mut self, sim: &Simulation, report: &StepReport) {
        let Some(walls) = dynamic_walls(sim) else {
            return;
        };
        // Gravity acted on the particles of the step's velocity update: those emitted
        // included, and those that left afterwards.
        let fluid = (report.particles + report.escaped) as Real * sim.config().fluid.mass();
        let bodies: Real = walls.bodies().flatten().map(rigid::RigidBody::mass).sum();
        add(
            &mut self.gravity,
            sim.config().gravity * ((fluid + bodies) * report.dt),
        );
        add(&mut self.emitted, report.emitted_momentum);
        add(&mut self.escaped, report.escaped_momentum);
    }

    /// The budget of the run so far, `sim` where it stands.
    pub(crate) fn close(&self, sim: &Simulation) -> Option<MomentumBudget> {
        let walls = dynamic_walls(sim)?;
        let end = momentum(sim, walls);
        // A still wall books what it took from the fluid and the bodies; they got the opposite.
        let given: Vector = walls
            .taken()
            .iter()
            .zip(walls.bodies())
            .filter(|(_, b)| b.is_none())
            .map(|(t, _)| -t.impulse)
            .sum();
        let v = Vector::from;
        let (start, gravity, emitted, escaped) =
            (v(self.start), v(self.gravity), v(self.emitted), v(self.escaped));
        let residual = end - start - (gravity + given + emitted - escaped);
        let scale: Real = [start, end, gravity, given, emitted, escaped]
            .iter()
            .map(Vector::norm)
            .sum();
        Some(MomentumBudget {
            start: self.start,
            end: end.into(),
            gravity: self.gravity,
            walls: given.into(),
            emitted: self.emitted,
            escaped: self.escaped,
            residual: residual.into(),
            relative_residual: if scale > 0.0 { residual.norm() / scale } else { 0.0 },
        })
    }
}
