//! The fluid solvers by name: a solver and its parameters as scenes write them
//! (`{"name": "dfsph", ...}`).

use sph_core::{Dfsph, DfsphParams, Muller2003, Muller2003Params, Real, Solver, Wcsph, WcsphParams};

use crate::error::Result;

/// A solver and its parameters, chosen by name in scenes. Scenes accept at most: for
/// `muller2003` a stiffness of 1e10 m²/s² and a viscosity of 1e6 Pa·s; for `wcsph` a
/// sound speed of 1e5 m/s, an exponent of 100 and a viscosity of 100; for `dfsph`
/// tolerances and `xsph` of 1 and 1e6 iterations.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "name", rename_all = "snake_case", deny_unknown_fields)]
pub enum SolverChoice {
    /// The paper's model.
    Muller2003(Muller2003Params),
    /// Weakly compressible SPH.
    Wcsph(WcsphParams),
    /// Divergence-free SPH.
    Dfsph(DfsphParams),
}

impl SolverChoice {
    /// The solver's name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Muller2003(_) => "muller2003",
            Self::Wcsph(_) => "wcsph",
            Self::Dfsph(_) => "dfsph",
        }
    }

    /// Each bounded parameter with its value, its largest accepted value and its unit.
    /// `sph-core` checks signs; these upper bounds, far above any working scene, keep a
    /// typing slip (`1e308`) from overflowing pressures.
    pub fn ranges(&self) -> Vec<(&'static str, Real, Real, &'static str)> {
        match self {
            Self::Muller2003(p) => vec![
                ("stiffness", p.stiffness, 1e10, "m²/s²"),
                ("viscosity", p.viscosity, 1e6, "Pa·s"),
            ],
            Self::Wcsph(p) => vec![
                ("sound_speed", p.sound_speed, 1e5, "m/s"),
                ("exponent", p.exponent, 100.0, ""),
                ("viscosity", p.viscosity, 100.0, ""),
            ],
            Self::Dfsph(p) => vec![
                ("density_tolerance", p.density_tolerance, 1.0, ""),
                ("divergence_tolerance", p.divergence_tolerance, 1.0, ""),
                ("max_iterations", p.max_iterations as Real, 1e6, ""),
                ("xsph", p.xsph, 1.0, ""),
            ],
        }
    }

    /// Builds the solver.
    ///
    /// # Errors
    /// A parameter the solver refuses.
    pub fn build(&self) -> Result<Box<dyn Solver>> {
        Ok(match self {
            Self::Muller2003(p) => Box::new(Muller2003::new(*p)?),
            Self::Wcsph(p) => Box::new(Wcsph::new(*p)?),
            Self::Dfsph(p) => Box::new(Dfsph::new(*p)?),
        })
    }
}
