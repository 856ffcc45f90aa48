//! Thinwall's SPH fluid: particles, kernels, neighbour search, explicit and implicit
//! pressure solvers and the step driver, with the walls behind the [`Boundary`] trait.
//!
//! One number sets the discretisation: the particle spacing (metres), from which the
//! mass, the support radius `h` and the particle radius follow ([`FluidParams`]). A step
//! of `dt` seconds is symplectic Euler as in the paper: `v += a dt`, then the boundary's
//! collision pass moves `p += v dt` and resolves contacts.
//!
//! # Design
//!
//! * **Storage** is structure-of-arrays ([`Fluid`]), reordered by neighbour-grid cell every
//!   step with a counting sort ([`NeighbourGrid`]); sums over neighbours run in a fixed
//!   order, so a run is bitwise the same for any number of threads.
//! * **Solvers** implement [`Solver`]: the driver computes densities and wall terms, the
//!   solver computes the step's velocities. [`Muller2003`] is the paper's model,
//!   [`Wcsph`] the weakly compressible solver of Becker and Teschner 2007, [`Dfsph`] the
//!   implicit divergence-free solver of Bender and Koschier, whose steps are bounded by a
//!   CFL number instead of a speed of sound.
//! * **Walls** are anything implementing [`Boundary`]: distances for the wall density term
//!   ([`WallTable`]) and a collision pass. This crate knows no distance fields and no
//!   collision modes; the composing crate supplies them.
//! * **Only what a scene needs runs**: no viscosity loop when the viscosity is 0, no wall
//!   term without walls, no neighbour work for a step without fluid.
//! * **Blow-up is an error** ([`SphError::BlowUp`]), naming the step, the particle and the
//!   CFL number, never a silently continued run.
//!
//! ```
//! use sph_core::{Bounds, Point, Simulation, SimulationConfig, Vector, Wcsph, WcsphParams};
//!
//! let domain = Bounds::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0));
//! let mut config = SimulationConfig::new(domain, 1e-3);
//! config.gravity = Vector::zeros();
//! let solver = Wcsph::new(WcsphParams::default())?;
//! let mut sim = Simulation::without_walls(config, Box::new(solver))?;
//! let block = Bounds::new(Point::new(-0.2, -0.2, -0.2), Point::new(0.2, 0.2, 0.2));
//! assert_eq!(sim.add_block(&block, Vector::zeros())?, 1000);
//! let report = sim.step()?;
//! assert_eq!(report.particles, 1000);
//! # Ok::<(), sph_core::SphError>(())
//! ```

pub mod boundary;
mod config;
pub mod error;
pub mod fluid;
pub mod kernel;
pub mod math;
pub mod neighbour;
mod report;
mod sim;
pub mod solver;
pub mod source;
mod step_control;
pub mod wall;

pub use boundary::{Boundary, BoundaryReport, FluidPush, NoBoundary, WallLoad, WallSample};
pub use config::{Limits, MAX_STEP_HALVINGS, SimulationConfig, TimeStep};
pub use error::{BlowUpReason, BoundaryError, Result, SphError};
pub use fluid::{Fluid, FluidParams};
pub use kernel::{CubicSpline, DensityKernel, Kernel, Poly6, Spiky, Viscosity, lattice_sum};
pub use math::{Bounds, Point, Real, Vector};
pub use neighbour::NeighbourGrid;
pub use report::{StepReport, StepTimings};
pub use sim::{Simulation, Snapshot};
pub use solver::{
    Dfsph, DfsphParams, Muller2003, Muller2003Params, PressureSolver, SOLVER_NAMES, Solver, SolverContext,
    SolverStats, Wcsph, WcsphParams,
};
pub use source::{Emitter, block};
pub use step_control::{Hold, time_reached};
pub use wall::WallTable;
