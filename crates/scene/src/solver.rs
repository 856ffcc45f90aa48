//! The fluid solvers by name: a solver and its parameters as scenes write them
//! (`{"name": "dfsph", ...}`).

use sph_core::{Dfsph, DfsphParams, Muller2003, Muller2003Params, Solver, Wcsph, WcsphParams};

use crate::error::Result;

/// A solver and its parameters, chosen by name in scenes.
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
