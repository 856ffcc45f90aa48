//! The studies behind "fast and accurate" that run whole scenes: leaks against the time
//! step ([`leakage`]), run time against accuracy ([`cost_accuracy`]) and the stable step
//! per solver and collision mode ([`stability_modes`]). The one-step error against the
//! time step is [`crate::collide_accuracy`]; the stable step with the predictive mode is
//! [`crate::stability`].
//!
//! A scene study runs the shipped scene files at other fixed steps and modes
//! ([`LoadedScene::with_step_and_mode`]) through [`run_scene`]: the steps of
//! [`scene::run::run`] and its geometric leak counter, without frames, checkpoints or any
//! file, timing only the steps and the leak counting. A run that blows up is a result:
//! its named error is kept with the leaks counted up to it.
//!
//! `cargo xtask studies` regenerates every study into `results/` and `docs/results.md`.

pub mod buoyancy;
pub mod cost_accuracy;
pub mod leakage;
pub mod stability_modes;

use std::path::Path;
use std::time::Instant;

use scene::leaks::{LeakCounter, LeakOptions};
use scene::{LoadedScene, Mode};
use sph_core::{Bounds, Fluid, Real, Simulation, SphError, StepReport};

use crate::error::{HarnessError, Result};

/// How a scene run ended.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SceneRun {
    /// The fixed step, seconds.
    pub dt: Real,
    /// The collision mode.
    pub mode: Mode,
    /// Whether the run reached the scene's duration.
    pub completed: bool,
    /// The detected failure (a blow-up or a pressure solve that did not converge), named
    /// with its step, as the solver reports it.
    pub failure: Option<String>,
    /// Steps taken (up to the failure).
    pub steps: u64,
    /// Simulated seconds reached.
    pub simulated_time: Real,
    /// Particles emitted by nozzles.
    pub emitted: u64,
    /// Particles that leaked through a body, all bodies, each counted once per body
    /// (see [`scene::leaks`]).
    pub leaked: usize,
    /// The largest CFL number of a step (dimensionless).
    pub max_cfl: Real,
    /// Wall-clock seconds of the steps and the leak counting (the smallest over the
    /// repeats); building the scene is not counted.
    pub wall_time: Real,
    /// The probe's samples, at the requested times.
    pub samples: Vec<Sample>,
}

/// What the probe region holds at one time.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// Simulated time of the sample, seconds (the end of the first step at or after the
    /// requested time).
    pub time: Real,
    /// Particles inside the probe region.
    pub particles: usize,
    /// Mean height (y) of those particles, metres; `None` when there is none.
    pub mean_height: Option<Real>,
}

/// What [`run_scene`] samples: the particles inside `region` every `every` seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe {
    /// The region, metres (world frame; boundaries included).
    pub region: Bounds,
    /// Seconds between samples; the first is at `every`.
    pub every: Real,
}

/// Runs `scene` at the fixed step `dt` (seconds) with `mode`, `repeats` times (at least
/// once; the simulation is deterministic, so only the wall time differs and the smallest
/// is kept), counting leaks after every step and sampling `probe` if one is given.
///
/// # Errors
/// A scene that cannot be built at that step or mode, a probe interval that is not
/// positive, or a failure of the leak counter; a blow-up is a result, not an error.
pub fn run_scene(
    scene: &LoadedScene,
    dt: Real,
    mode: Mode,
    probe: Option<&Probe>,
    repeats: usize,
) -> Result<SceneRun> {
    if let Some(p) = probe
        && !(p.every.is_finite() && p.every > 0.0)
    {
        return Err(HarnessError::Invalid {
            context: "scene study: probe interval".into(),
            message: format!("must be a positive number of seconds, got {}", p.every),
        });
    }
    let variant = scene.with_step_and_mode(dt, mode)?;
    let mut best: Option<SceneRun> = None;
    for _ in 0..repeats.max(1) {
        let run = run_once(&variant, dt, mode, probe)?;
        best = Some(match best {
            Some(b) if b.wall_time <= run.wall_time => b,
            _ => run,
        });
    }
    Ok(best.expect("at least one repeat"))
}

/// Steps `sim` to `duration` seconds, `counter` judging every step for leaks, and calls
/// `each` after each step with the step's report. Returns the failure that ended the run
/// early: a blow-up or a pressure solve that missed its tolerance is a study's result, not
/// an error.
///
/// # Errors
/// Any other failure of a step, of the leak counter or of `each`.
fn step_counting_leaks(
    sim: &mut Simulation,
    counter: &mut LeakCounter,
    duration: Real,
    mut each: impl FnMut(&Simulation, &StepReport) -> Result<()>,
) -> Result<Option<String>> {
    // The same end test as `Simulation::run_until`, so the last step is not one too many.
    while !sph_core::time_reached(sim.time(), duration) {
        let start_time = sim.time();
        let r = match sim.step() {
            Ok(r) => r,
            Err(e @ (SphError::BlowUp { .. } | SphError::NotConverged { .. })) => {
                return Ok(Some(e.to_string()));
            }
            Err(e) => return Err(e.into()),
        };
        if let Some(start) = sim.motion_start() {
            let f = sim.fluid();
            let motions = scene::dynamic::stepped_motions(sim);
            counter.record_stepped(&f.ids, start, &f.positions, start_time, r.dt, &motions)?;
        }
        each(sim, &r)?;
    }
    Ok(None)
}

fn run_once(scene: &LoadedScene, dt: Real, mode: Mode, probe: Option<&Probe>) -> Result<SceneRun> {
    let duration = scene.scene.duration.0;
    let mut sim = scene.build()?;
    sim.track_motion(true);
    let mut counter = scene.leak_counter(LeakOptions::default())?;
    sim.prepare()?;
    let mut samples = Vec::new();
    let mut emitted = 0u64;
    let mut max_cfl: Real = 0.0;
    let clock = Instant::now();
    let failure = step_counting_leaks(&mut sim, &mut counter, duration, |sim, r| {
        emitted += r.emitted as u64;
        max_cfl = max_cfl.max(r.cfl);
        if let Some(p) = probe {
            let due = (samples.len() + 1) as Real * p.every;
            if sim.time() >= due * (1.0 - 1e-9) && due <= duration * (1.0 + 1e-9) {
                samples.push(sample(sim.time(), sim.fluid(), &p.region));
            }
        }
        Ok(())
    })?;
    let wall_time = clock.elapsed().as_secs_f64();
    Ok(SceneRun {
        dt,
        mode,
        completed: failure.is_none(),
        failure,
        steps: sim.steps(),
        simulated_time: sim.time(),
        emitted,
        leaked: counter.total(),
        max_cfl,
        wall_time,
        samples,
    })
}

fn sample(time: Real, fluid: &Fluid, region: &Bounds) -> Sample {
    let (n, sum) = fluid
        .positions
        .iter()
        .filter(|p| region.contains(p))
        .fold((0usize, 0.0), |(n, s), p| (n + 1, s + p.y));
    Sample {
        time,
        particles: n,
        mean_height: (n > 0).then(|| sum / n as Real),
    }
}

/// A scene file and the fixed steps a study runs it at.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LadderScene {
    /// The scene file's name inside the study's scene directory.
    pub file: String,
    /// Fixed steps, seconds, ascending.
    pub steps: Vec<Real>,
}

impl LadderScene {
    /// What is wrong with the ladder, if anything: its steps must be a non-empty
    /// ascending list.
    fn fault(&self) -> Option<String> {
        (self.steps.is_empty() || self.steps.windows(2).any(|w| w[0] >= w[1]))
            .then(|| format!("{}: steps must be a non-empty ascending list", self.file))
    }
}

/// Loads the scene file `name` from `dir`, naming the file on failure.
fn load_scene(dir: &Path, name: &str) -> Result<LoadedScene> {
    Ok(LoadedScene::load(&dir.join(name))?)
}

/// A step for tables: `1.0e-2`.
fn fmt_dt(dt: Real) -> String {
    format!("{dt:.2e}")
}

/// Markdown-safe text of a failure message (no table separators).
fn cell_text(s: &str) -> String {
    s.replace('|', "/")
}
