//! Pressure solvers behind one trait, so a scene picks one by name.
//!
//! The step driver ([`Simulation`](crate::Simulation)) sorts particles, builds neighbour
//! lists and computes densities and wall terms; a [`Solver`] then turns the state into new
//! velocities for the step (`v += a dt` for the explicit solvers; [`Dfsph`] runs its two
//! pressure solves here). The driver then moves the particles through the
//! boundary's collision pass.

mod dfsph;
mod muller;
mod wcsph;

pub use dfsph::{Dfsph, DfsphParams, PressureSolver};
pub use muller::{Muller2003, Muller2003Params};
pub use wcsph::{Wcsph, WcsphParams};

use crate::error::Result;
use crate::fluid::FluidParams;
use crate::kernel::DensityKernel;
use crate::math::{Point, Real, Vector};
use crate::neighbour::NeighbourGrid;

/// Everything a solver reads and writes in one step. Arrays are in the sorted order of
/// the neighbour grid and all have the fluid's length, except the wall arrays, which are
/// empty when the scene has no walls.
pub struct SolverContext<'a> {
    /// The fluid's parameters.
    pub params: &'a FluidParams,
    /// Gravity, m/s².
    pub gravity: Vector,
    /// This step's length, seconds.
    pub dt: Real,
    /// Steps taken before this one.
    pub step: u64,
    /// Positions at the start of the step, metres.
    pub positions: &'a [Point],
    /// Velocities: the start of the step on entry, the step's velocity on return (m/s).
    pub velocities: &'a mut [Vector],
    /// Densities at the start of the step (fluid plus wall), kg/m³.
    pub densities: &'a [Real],
    /// The wall volume fraction `Z` per particle (dimensionless), or empty.
    pub wall_volume: &'a [Real],
    /// The gradient `∇Z` per particle (1/m) with the solver's pressure kernel, pointing
    /// into the walls, or empty.
    pub wall_gradient: &'a [Vector],
    /// Per particle, `∇Z · v_wall` (1/s): how fast the walls near it move into it,
    /// combined as `wall_gradient` is; empty where every wall is still.
    pub wall_motion: &'a [Real],
    /// Empty unless the walls are pushed by the fluid; then the solver writes, per
    /// particle, the `s` (m²/s) with which its wall term changed the particle's velocity
    /// over the step, `Δv = -s ∇Z` (`∇Z` of `wall_gradient`), so the driver can hand the
    /// walls the reaction.
    pub wall_impulse: &'a mut [Real],
    /// Neighbour lists of the sorted positions.
    pub neighbours: &'a NeighbourGrid,
}

/// What a solver reports of its step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolverStats {
    /// Pressure iterations run (0 for explicit solvers): the constant-density solve's.
    pub iterations: usize,
    /// The final residual of that solve (0 for explicit solvers).
    pub residual: Real,
    /// Iterations of a divergence-free solve, if the solver runs one.
    pub divergence_iterations: usize,
    /// Its final residual.
    pub divergence_residual: Real,
}

/// A pressure solver.
pub trait Solver: Send + Sync {
    /// The name scenes use to pick it.
    fn name(&self) -> &'static str;

    /// The kernel its densities use (the driver computes them, and the wall table, with it).
    fn density_kernel(&self) -> DensityKernel;

    /// The kernel its pressure gradients use, for the wall's gradient term. Defaults to
    /// the density kernel.
    fn pressure_kernel(&self) -> DensityKernel {
        self.density_kernel()
    }

    /// Its speed of sound, m/s, for weakly compressible solvers; `None` for
    /// incompressible ones. Bounds the time step and the speed a run may reach.
    fn sound_speed(&self) -> Option<Real>;

    /// The largest step the solver is stable at for the current maximum speed (m/s), in
    /// seconds. The adaptive step never exceeds it.
    fn max_time_step(&self, params: &FluidParams, max_speed: Real) -> Real;

    /// Computes the step's velocities in place.
    ///
    /// # Errors
    /// A solve that cannot produce a valid step (an implicit solve that did not converge).
    fn update_velocities(&mut self, ctx: SolverContext<'_>) -> Result<SolverStats>;

    /// Called when particles were reordered: slot `k` now holds the particle that was at
    /// `order[k]`. Solvers with per-particle state (warm starts) permute it.
    fn reorder(&mut self, order: &[u32]) {
        let _ = order;
    }

    /// Called when particles were removed: only those with `keep[i]` remain, in order.
    fn retain(&mut self, keep: &[bool]) {
        let _ = keep;
    }

    /// Per-particle state carried from step to step (warm starts), one array per
    /// quantity, each in particle order or empty; empty for solvers that carry none.
    /// [`Simulation::snapshot`](crate::Simulation::snapshot) saves it so that a resumed
    /// run continues bitwise.
    fn state(&self) -> Vec<Vec<Real>> {
        Vec::new()
    }

    /// Restores what [`state`](Self::state) returned, for `particles` particles.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`](crate::SphError::InvalidParameter) when the arrays
    /// do not match this solver or the particle count.
    fn set_state(&mut self, state: Vec<Vec<Real>>, particles: usize) -> Result<()> {
        let _ = particles;
        if state.is_empty() {
            Ok(())
        } else {
            Err(crate::SphError::InvalidParameter {
                name: "solver state",
                value: state.len() as Real,
                reason: "this solver carries no state between steps",
            })
        }
    }
}

/// The solvers known by name.
pub const SOLVER_NAMES: [&str; 3] = ["muller2003", "wcsph", "dfsph"];
