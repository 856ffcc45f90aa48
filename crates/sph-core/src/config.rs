//! A simulation's fixed settings: the fluid, gravity, the step policy, the domain and the
//! bounds past which a run counts as blown up.

use crate::error::{Result, SphError, positive};
use crate::fluid::FluidParams;
use crate::math::{Bounds, Real, Vector};

/// How the step length is chosen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStep {
    /// Every step is `dt` seconds.
    Fixed(Real),
    /// `dt = number * spacing / max speed`, clamped to `[min, max]` seconds and to the
    /// solver's stability bound.
    Cfl {
        /// The CFL number (0.4 is conservative for explicit solvers).
        number: Real,
        /// The smallest step, seconds.
        min: Real,
        /// The largest step, seconds.
        max: Real,
    },
}

/// The most halvings [`Limits::max_step_halvings`] may allow: a step shortened 2^20 times
/// is a millionth of its length, beyond any use.
pub const MAX_STEP_HALVINGS: u32 = 20;

/// When a run counts as blown up.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Limits {
    /// The largest speed, m/s; `None` takes the solver's speed of sound (flow at Mach 1
    /// is outside what a weakly compressible solver represents), or 100 m/s without one.
    pub max_speed: Option<Real>,
    /// The largest mean compression `mean(max(rho - rho0, 0)) / rho0` (0.3 is 30%).
    pub max_density_error: Real,
    /// How many times a step that fails may be halved (0: a failure stops the run).
    ///
    /// The policy: a step that fails within itself (a pressure solve that does not
    /// converge, a speed beyond the bound or a non-finite value after the solve or the
    /// collision pass) is taken again from its start as two steps of half its length,
    /// each of which may be halved again, down to `dt / 2^max_step_halvings`; a failure
    /// beyond that stops the run with the step's error. So is a step whose result is
    /// compressed beyond [`halve_above`](Self::halve_above) on average (measured at the
    /// end of each step while halvings are allowed, with the neighbour search and
    /// densities the next step then reuses, unless a nozzle adds particles). The
    /// steps after a halving keep the shorter length for two full steps' time, and beyond
    /// it while the compression they leave is above half of `halve_above` (for six full
    /// steps' time at most); then the full step is tried again. A step is also shortened before it fails: when the
    /// compression the last step left, grown once more by that step's growth, would
    /// pass `halve_above`, the steps after it are held at half its length as after a
    /// failure (a failed step costs a whole step's work). A compression beyond
    /// [`max_density_error`](Self::max_density_error) at the start of a step stops the
    /// run at once: the state it was measured on is already the previous step's result.
    #[serde(default)]
    pub max_step_halvings: u32,
    /// With halvings allowed, the mean compression a step may leave (0.1 is 10%): a
    /// step whose result is more compressed is halved like a failed one. The solver's
    /// tolerance bounds the compression it predicts; at large steps the result can
    /// differ from the prediction by far more.
    #[serde(default = "default_halve_above")]
    pub halve_above: Real,
}

fn default_halve_above() -> Real {
    0.1
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_speed: None,
            max_density_error: 0.3,
            max_step_halvings: 0,
            halve_above: default_halve_above(),
        }
    }
}

/// A simulation's fixed settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimulationConfig {
    /// The fluid's material and spacing.
    pub fluid: FluidParams,
    /// Gravity, m/s².
    pub gravity: Vector,
    /// The step policy.
    pub time_step: TimeStep,
    /// The region particles live in, metres; particles that leave it are removed and
    /// counted as escaped.
    pub domain: Bounds,
    /// Blow-up bounds.
    pub limits: Limits,
    /// The most particles the run may hold (a memory bound checked before allocating).
    pub max_particles: u64,
}

impl SimulationConfig {
    /// A configuration with default fluid, gravity -9.81 m/s² along y, a fixed step and
    /// default limits.
    pub fn new(domain: Bounds, dt: Real) -> Self {
        Self {
            fluid: FluidParams::default(),
            gravity: Vector::new(0.0, -9.81, 0.0),
            time_step: TimeStep::Fixed(dt),
            domain,
            limits: Limits::default(),
            max_particles: 50_000_000,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] naming the first field out of its range.
    pub(crate) fn validate(&self) -> Result<()> {
        self.fluid.validate()?;
        if !self.gravity.iter().all(|c| c.is_finite()) {
            return Err(SphError::InvalidParameter {
                name: "gravity",
                value: Real::NAN,
                reason: "must be finite",
            });
        }
        match self.time_step {
            TimeStep::Fixed(dt) => {
                positive("dt", dt)?;
            }
            TimeStep::Cfl { number, min, max } => {
                positive("cfl number", number)?;
                positive("min dt", min)?;
                positive("max dt", max)?;
                if max < min {
                    return Err(SphError::InvalidParameter {
                        name: "max dt",
                        value: max,
                        reason: "must not be below min dt",
                    });
                }
            }
        }
        positive("max_density_error", self.limits.max_density_error)?;
        positive("halve_above", self.limits.halve_above)?;
        if self.limits.max_step_halvings > MAX_STEP_HALVINGS {
            return Err(SphError::InvalidParameter {
                name: "max_step_halvings",
                value: Real::from(self.limits.max_step_halvings),
                reason: "must be at most 20",
            });
        }
        if let Some(s) = self.limits.max_speed {
            positive("max_speed", s)?;
        }
        Ok(())
    }
}
