//! The stable step per fluid solver and collision mode: the dam break of
//! [`crate::stability`] with the container's walls resolved by each mode in turn, at a
//! ladder of fixed steps, and what ends the first run beyond the largest stable step (a
//! detected blow-up, named with its step, particle and CFL number, or particles leaving
//! the box).
//!
//! The predictive rows are the runs [`crate::stability::run_one`] makes; the ladder is
//! shorter than that study's (steps far below every limit are left out), so it stays
//! quick.
//!
//! `cargo xtask studies` (or `cargo xtask stability-modes`) writes the default size to
//! `results/stability_modes.{json,md}` and `docs/results.md`.

use scene::Mode;
use sdf_grid::math::Real;

use crate::error::{HarnessError, Result};
use crate::stability::{StabilityConfig, StabilityRun, run_one_with_mode};
use crate::table::Table;

/// What the study runs.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StabilityModesConfig {
    /// The dam break, the solvers and the ladder of steps (seconds, ascending).
    pub dam_break: StabilityConfig,
    /// The collision modes.
    pub modes: Vec<Mode>,
}

impl Default for StabilityModesConfig {
    fn default() -> Self {
        Self {
            dam_break: StabilityConfig {
                steps: vec![1e-3, 2e-3, 3e-3, 5e-3, 7e-3, 1e-2, 1.5e-2, 2e-2],
                ..StabilityConfig::default()
            },
            modes: Mode::ALL.to_vec(),
        }
    }
}

impl StabilityModesConfig {
    /// A size that runs in seconds, for the tests: the stability study's quick dam break
    /// at three steps.
    pub fn quick() -> Self {
        Self {
            dam_break: StabilityConfig {
                steps: vec![2e-3, 5e-3, 2e-2],
                ..StabilityConfig::quick()
            },
            ..Self::default()
        }
    }
}

/// One run with its mode.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModeRun {
    /// The collision mode.
    pub mode: Mode,
    /// The run.
    pub run: StabilityRun,
}

/// The stable step of one solver with one mode.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModeLimit {
    /// Solver name.
    pub solver: String,
    /// The collision mode.
    pub mode: Mode,
    /// The largest step below which every step tried was stable, seconds; `None` when the
    /// smallest step already fails.
    pub limit: Option<Real>,
    /// The first step beyond the limit, seconds, and what ended that run.
    pub beyond: Option<(Real, String)>,
}

/// The study's result.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StabilityModesStudy {
    /// What was run.
    pub config: StabilityModesConfig,
    /// Every run, by solver, then mode, then step.
    pub runs: Vec<ModeRun>,
    /// Per solver and mode, in the same order.
    pub limits: Vec<ModeLimit>,
}

/// Runs the study.
///
/// # Errors
/// A bad ladder, or a scene that cannot be built (a blow-up is a result, not an error).
pub fn run(config: &StabilityModesConfig) -> Result<StabilityModesStudy> {
    let steps = &config.dam_break.steps;
    if steps.is_empty() || steps.windows(2).any(|w| w[0] >= w[1]) || config.modes.is_empty() {
        return Err(HarnessError::Invalid {
            context: "stability-modes study config".into(),
            message: "needs a non-empty ascending ladder of steps and at least one mode".into(),
        });
    }
    let mut runs = Vec::new();
    let mut limits = Vec::new();
    for &solver in &config.dam_break.solvers {
        for &mode in &config.modes {
            let mut limit = None;
            let mut beyond = None;
            for &dt in steps {
                let run = run_one_with_mode(&config.dam_break, solver, mode, dt)?;
                if beyond.is_none() {
                    if run.stable {
                        limit = Some(dt);
                    } else {
                        beyond = Some((dt, run.failure.clone().unwrap_or_default()));
                    }
                }
                runs.push(ModeRun { mode, run });
            }
            limits.push(ModeLimit {
                solver: solver.name().into(),
                mode,
                limit,
                beyond,
            });
        }
    }
    Ok(StabilityModesStudy {
        config: config.clone(),
        runs,
        limits,
    })
}

impl StabilityModesStudy {
    /// The limit of `solver` with `mode`, if both were run.
    pub fn limit(&self, solver: &str, mode: Mode) -> Option<&ModeLimit> {
        self.limits.iter().find(|l| l.solver == solver && l.mode == mode)
    }

    /// The study as Markdown: the largest stable step per solver and mode, then what ends
    /// the first run beyond it.
    pub fn to_markdown(&self) -> String {
        let c = &self.config.dam_break;
        let ladder: Vec<String> = c.steps.iter().map(|dt| format!("{dt:.1e}")).collect();
        let mut out = format!(
            "Dam break of {}³ particles (spacing 0.04 m) in a {} m x {} m x {} m box, {} s simulated, \
             the box's walls resolved by each collision mode; fixed steps {} s.\n\n",
            c.block,
            c.container[0],
            c.container[1],
            c.container[2],
            c.duration,
            ladder.join(", ")
        );
        let mut header = vec!["solver".to_string()];
        header.extend(self.config.modes.iter().map(|m| format!("{} (s)", m.name())));
        let mut t = Table::new(header);
        for solver in &c.solvers {
            let mut row = vec![solver.name().to_string()];
            for &mode in &self.config.modes {
                row.push(
                    self.limit(solver.name(), mode)
                        .and_then(|l| l.limit)
                        .map_or("none stable".into(), |l| format!("{l:.1e}")),
                );
            }
            t.row(row);
        }
        out += &t.to_markdown();
        out += "\n";
        let mut t = Table::new(["solver", "mode", "first unstable dt (s)", "what happens"]);
        for l in &self.limits {
            let (dt, why) = match &l.beyond {
                Some((dt, why)) => (format!("{dt:.1e}"), why.replace('|', "/")),
                None => ("-".into(), "stable at every step tried".into()),
            };
            t.row([l.solver.clone(), l.mode.name().to_string(), dt, why]);
        }
        out + &t.to_markdown()
    }
}
