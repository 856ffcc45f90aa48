//! The stable step per solver: a dam break run at a ladder of fixed steps, each either
//! surviving (staying in its box and settling below 1% mean compression) or ending in a
//! detected, named blow-up.

use scene::{Mode, SolverChoice};
use sdf_grid::math::Real;
use sph_core::{DfsphParams, Muller2003Params, SphError, TimeStep, WcsphParams};

use crate::error::Result;
use crate::table::Table;
use scene::dam_break::DamBreak;

/// How far outside the container a particle may end a run and still count as inside,
/// metres: the rounding of a push-out onto a wall (the penetration baseline leaves
/// particles exactly on it, up to 2e-16 m beyond).
pub const CONTAINMENT_TOLERANCE: Real = 1e-9;

/// What the study runs.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StabilityConfig {
    /// Particles per axis of the block (spacing 0.04 m).
    pub block: usize,
    /// The container's far corner, metres.
    pub container: [Real; 3],
    /// Simulated seconds per run.
    pub duration: Real,
    /// The steps tried, seconds, ascending.
    pub steps: Vec<Real>,
    /// The solvers.
    pub solvers: Vec<SolverChoice>,
}

impl Default for StabilityConfig {
    fn default() -> Self {
        Self {
            block: 12,
            container: [1.0, 1.0, 0.48],
            duration: 1.0,
            steps: vec![
                1e-4, 2e-4, 3e-4, 5e-4, 7e-4, 1e-3, 1.5e-3, 2e-3, 3e-3, 5e-3, 7e-3, 1e-2, 1.5e-2, 2e-2,
            ],
            solvers: vec![
                SolverChoice::Muller2003(Muller2003Params::default()),
                SolverChoice::Wcsph(WcsphParams::default()),
                SolverChoice::Dfsph(DfsphParams::default()),
            ],
        }
    }
}

impl StabilityConfig {
    /// A size that runs in seconds, for the tests.
    pub fn quick() -> Self {
        Self {
            block: 8,
            container: [0.64, 0.64, 0.32],
            duration: 0.3,
            steps: vec![5e-4, 2e-3, 5e-3, 2e-2],
            ..Self::default()
        }
    }

    /// The study's dam break for one solver at a fixed step `dt` (seconds).
    pub fn scene(&self, solver: SolverChoice, dt: Real) -> DamBreak {
        DamBreak {
            container: self.container.into(),
            solver,
            time_step: TimeStep::Fixed(dt),
            ..DamBreak::cube(self.block)
        }
    }
}

/// One run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StabilityRun {
    /// Solver name.
    pub solver: String,
    /// Fixed step, seconds.
    pub dt: Real,
    /// Whether the run reached its end with every particle in the container.
    pub stable: bool,
    /// Steps taken (up to the failure).
    pub steps: u64,
    /// The largest CFL number seen.
    pub max_cfl: Real,
    /// Mean compression over the last fifth of the run (stable runs), relative.
    pub final_density_error: Option<Real>,
    /// Particles that left the container (a failure when non-zero).
    pub escaped: usize,
    /// The detected failure, as reported.
    pub failure: Option<String>,
}

/// The study's result.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StabilityStudy {
    /// What was run.
    pub config: StabilityConfig,
    /// Every run, by solver then step.
    pub runs: Vec<StabilityRun>,
    /// Per solver, the largest step below which every step tried was stable, seconds.
    pub stable_limit: Vec<(&'static str, Option<Real>)>,
}

/// Runs one solver at one step.
///
/// # Errors
/// A scene that cannot be built (a blow-up is a result, not an error).
pub fn run_one(config: &StabilityConfig, solver: SolverChoice, dt: Real) -> Result<StabilityRun> {
    run_one_with_mode(config, solver, Mode::Predictive, dt)
}

/// Runs one solver at one step with the container's walls resolved by `mode` (the study
/// itself uses [`Mode::Predictive`]; [`crate::studies::stability_modes`] the others).
///
/// # Errors
/// As [`run_one`].
pub fn run_one_with_mode(
    config: &StabilityConfig,
    solver: SolverChoice,
    mode: Mode,
    dt: Real,
) -> Result<StabilityRun> {
    let scene = DamBreak {
        mode,
        ..config.scene(solver, dt)
    };
    let mut sim = scene.build()?;
    let mut max_cfl: Real = 0.0;
    let mut escaped = 0;
    let mut tail = (0.0, 0usize);
    let settle_from = 0.8 * config.duration;
    let outcome = sim.run_until(config.duration, |_, r| {
        max_cfl = max_cfl.max(r.cfl);
        escaped += r.escaped;
        if r.time > settle_from {
            tail.0 += r.density_error;
            tail.1 += 1;
        }
        Ok(())
    });
    let container = scene.container_bounds();
    let inside = sim.fluid().positions.iter().all(|p| {
        (0..3).all(|k| {
            p[k] >= container.min[k] - CONTAINMENT_TOLERANCE
                && p[k] <= container.max[k] + CONTAINMENT_TOLERANCE
        })
    });
    let failure = match outcome {
        Ok(_) if escaped == 0 && inside => None,
        Ok(_) if escaped > 0 => Some(format!("{escaped} particles left the container")),
        Ok(_) => Some("a particle ended outside the container".to_string()),
        Err(e @ (SphError::BlowUp { .. } | SphError::NotConverged { .. })) => Some(e.to_string()),
        Err(e) => return Err(e.into()),
    };
    // A run that stays in its box but keeps the fluid compressed is not a usable step:
    // the study compares solvers at the same density error.
    let settled = tail.1 == 0 || tail.0 / (tail.1 as Real) < SETTLED_DENSITY_ERROR;
    let failure = match failure {
        None if !settled => Some(format!(
            "did not settle: mean compression {:.2}% over the last fifth of the run (bound {}%)",
            100.0 * tail.0 / tail.1 as Real,
            100.0 * SETTLED_DENSITY_ERROR
        )),
        f => f,
    };
    let stable = failure.is_none();
    Ok(StabilityRun {
        solver: solver.name().to_string(),
        dt,
        stable,
        steps: sim.steps(),
        max_cfl,
        final_density_error: (stable && tail.1 > 0).then(|| tail.0 / tail.1 as Real),
        escaped,
        failure,
    })
}

/// The largest mean compression over the last fifth of a run that counts as settled.
pub const SETTLED_DENSITY_ERROR: Real = 0.01;

/// Runs the study.
///
/// # Errors
/// A scene that cannot be built (a blow-up is a result, not an error).
pub fn run(config: &StabilityConfig) -> Result<StabilityStudy> {
    let mut runs = Vec::new();
    let mut stable_limit = Vec::new();
    for &solver in &config.solvers {
        let mut limit = None;
        let mut unbroken = true;
        for &dt in &config.steps {
            let r = run_one(config, solver, dt)?;
            unbroken &= r.stable;
            if unbroken {
                limit = Some(dt);
            }
            runs.push(r);
        }
        stable_limit.push((solver.name(), limit));
    }
    Ok(StabilityStudy {
        config: config.clone(),
        runs,
        stable_limit,
    })
}

impl StabilityStudy {
    /// The study as Markdown.
    pub fn to_markdown(&self) -> String {
        let c = &self.config;
        let mut out = format!(
            "Dam break of {}³ particles (spacing 0.04 m) in a {} m x {} m x {} m box, {} s simulated, \
             fixed steps, predictive collisions.\n\n",
            c.block, c.container[0], c.container[1], c.container[2], c.duration
        );
        let mut t = Table::new(["solver", "largest stable dt (s)"]);
        for (name, limit) in &self.stable_limit {
            t.row([
                name.to_string(),
                limit.map_or("none stable".into(), |l| format!("{l:.1e}")),
            ]);
        }
        out += &t.to_markdown();
        out += "\n";
        let mut t = Table::new([
            "solver",
            "dt (s)",
            "outcome",
            "steps",
            "max CFL",
            "final density error",
        ]);
        for r in &self.runs {
            t.row([
                r.solver.to_string(),
                format!("{:.1e}", r.dt),
                r.failure.clone().unwrap_or_else(|| "stable".into()),
                r.steps.to_string(),
                format!("{:.3}", r.max_cfl),
                r.final_density_error
                    .map_or("-".into(), |e| format!("{:.3}%", e * 100.0)),
            ]);
        }
        out + &t.to_markdown()
    }
}
