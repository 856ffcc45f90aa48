//! Run time against accuracy: the pipe onto a membrane at a ladder of fixed steps per
//! collision mode, each run's wall time set against its leaks and its position error
//! against a fine-step reference run, so that one can read off which mode reaches a given
//! accuracy soonest.
//!
//! Particles cannot be matched one to one between runs at different steps (the nozzle
//! emits at other times), so the error compares what the scene is about: the fluid held
//! on the membrane. Every [`CostAccuracyConfig::sample_every`] seconds a run counts the
//! particles in the box from [`CostAccuracyConfig::region_min`] to
//! [`CostAccuracyConfig::region_max`] (the layer just above the membrane, over its
//! footprint) and their mean height. The **position error** of a run is the mean, over the
//! samples where both hold fluid, of `|h_k - r_k|`, its mean height against the
//! reference's (metres): where the fluid rests on the membrane, which a collision mode
//! decides. The **held-fluid error** `Σ_k |N_k - R_k| / Σ_k R_k` (dimensionless) compares
//! the counts; it is reported but not used for the ratios, because the fluid the solver
//! keeps on the membrane depends on the step by itself, whatever the collision mode. The
//! reference is the predictive mode at [`CostAccuracyConfig::reference_step`], finer than
//! every step of the ladder.
//!
//! A run's accuracy is its leaks and its position error. The study reports three ratios
//! of wall time, baseline over predictive, each run picked as the largest step that
//! qualifies:
//!
//! * to zero leaks: each mode's largest leak-free step;
//! * to the baseline's accuracy where it stops leaking: its largest leak-free step against
//!   the predictive mode's largest step with no leak and no larger position error;
//! * to the baseline's best accuracy: its leak-free run of least position error, against
//!   the same.
//!
//! Wall times are the smallest of [`CostAccuracyConfig::repeats`] runs, one run at a time,
//! the repeats going round the whole ladder.
//!
//! `cargo xtask studies` (or `cargo xtask cost-accuracy`) writes the default size to
//! `results/cost_accuracy.{json,md}`, `results/cost_accuracy.svg` (position error against
//! wall time), `results/cost_accuracy_leaks.svg` (leaks against wall time) and
//! `docs/results.md`.

use std::path::{Path, PathBuf};

use scene::Mode;
use sph_core::{Bounds, Point, Real};

use super::{Probe, SceneRun, cell_text, fmt_dt, load_scene, run_scene};
use crate::error::{HarnessError, Result};
use crate::plot::{PlotSpec, Series, line_plot_svg};
use crate::table::Table;

/// The file name of the study's plot of position error against wall time.
pub const PLOT_FILE: &str = "cost_accuracy.svg";
/// The file name of the study's plot of leaks against wall time.
pub const LEAKS_PLOT_FILE: &str = "cost_accuracy_leaks.svg";

/// What the study runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CostAccuracyConfig {
    /// The directory of the scene file (`scenes` by default).
    pub scenes_dir: PathBuf,
    /// The scene file's name.
    pub file: String,
    /// Fixed steps of the ladder, seconds, ascending.
    pub steps: Vec<Real>,
    /// The reference run's step, seconds (predictive mode); below every ladder step.
    pub reference_step: Real,
    /// The collision modes.
    pub modes: Vec<Mode>,
    /// The low corner of the sampled region, metres.
    pub region_min: [Real; 3],
    /// The high corner of the sampled region, metres.
    pub region_max: [Real; 3],
    /// Seconds between samples.
    pub sample_every: Real,
    /// Runs per (step, mode); the smallest wall time is kept.
    pub repeats: usize,
}

impl Default for CostAccuracyConfig {
    fn default() -> Self {
        Self {
            scenes_dir: PathBuf::from("scenes"),
            file: "pipe_membrane.json".into(),
            steps: vec![6.25e-4, 1.25e-3, 2.5e-3, 5e-3, 1e-2, 2e-2],
            reference_step: 3.125e-4,
            modes: Mode::ALL.to_vec(),
            // The membrane is the square |x|, |z| <= 0.4 m at y = 0.2 m; the layer is ten
            // spacings deep.
            region_min: [-0.4, 0.2, -0.4],
            region_max: [0.4, 0.4, 0.4],
            sample_every: 0.02,
            repeats: 3,
        }
    }
}

impl CostAccuracyConfig {
    /// A size that runs in seconds, for the tests: three steps, a reference at half the
    /// smallest, one run each.
    pub fn quick() -> Self {
        Self {
            steps: vec![5e-3, 1e-2, 2e-2],
            reference_step: 2.5e-3,
            repeats: 1,
            ..Self::default()
        }
    }

    /// The same study with the scene file read from `dir`.
    pub fn with_scenes_dir(self, dir: impl Into<PathBuf>) -> Self {
        Self {
            scenes_dir: dir.into(),
            ..self
        }
    }

    /// The probe every run samples.
    pub fn probe(&self) -> Probe {
        Probe {
            region: Bounds::new(Point::from(self.region_min), Point::from(self.region_max)),
            every: self.sample_every,
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |message: String| {
            Err(HarnessError::Invalid {
                context: "cost-accuracy study config".into(),
                message,
            })
        };
        if self.modes.is_empty() {
            return bad("needs at least one mode".into());
        }
        if self.steps.is_empty() || self.steps.windows(2).any(|w| w[0] >= w[1]) {
            return bad("steps must be a non-empty ascending list".into());
        }
        if !(self.reference_step > 0.0 && self.reference_step < self.steps[0]) {
            return bad(format!(
                "reference_step must be positive and below the smallest step {}, got {}",
                self.steps[0], self.reference_step
            ));
        }
        if (0..3).any(|k| self.region_max[k] <= self.region_min[k]) {
            return bad("region_max must exceed region_min on every axis".into());
        }
        Ok(())
    }
}

/// One run of the ladder with its accuracy.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CostRow {
    /// The run.
    pub run: SceneRun,
    /// Position error against the reference, metres; `None` for a failed run.
    pub position_error: Option<Real>,
    /// Held-fluid error against the reference (dimensionless); `None` for a failed run.
    pub held_error: Option<Real>,
}

/// A wall-time ratio: the baseline's run against the predictive mode's.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Speedup {
    /// The baseline's step, seconds.
    pub baseline_dt: Real,
    /// The baseline's wall time, seconds.
    pub baseline_wall_time: Real,
    /// The baseline run's position error, metres.
    pub baseline_error: Real,
    /// The predictive mode's step, seconds.
    pub predictive_dt: Real,
    /// The predictive mode's wall time, seconds.
    pub predictive_wall_time: Real,
    /// The predictive run's position error, metres.
    pub predictive_error: Real,
    /// `baseline_wall_time / predictive_wall_time`: how many times sooner the predictive
    /// mode gets there.
    pub ratio: Real,
}

/// The study's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CostAccuracyStudy {
    /// What was run.
    pub config: CostAccuracyConfig,
    /// The scene's title.
    pub title: String,
    /// The reference run.
    pub reference: SceneRun,
    /// Every run of the ladder, by mode (in the config's order) then step (ascending).
    pub rows: Vec<CostRow>,
    /// To zero leaks: each mode's largest leak-free step; `None` when either mode has none
    /// (or is not in the study).
    pub zero_leaks: Option<Speedup>,
    /// To the baseline's accuracy where it stops leaking: its largest leak-free step
    /// against the predictive mode's largest step with no leak and no larger position
    /// error; `None` when there is no such pair.
    pub baseline_leak_free: Option<Speedup>,
    /// To the baseline's best accuracy: its leak-free run of least position error against
    /// the predictive mode's largest step with no leak and no larger position error;
    /// `None` when there is no such pair.
    pub baseline_best: Option<Speedup>,
}

/// Runs the study: the reference, then the ladder, one run at a time, the whole ladder
/// once per repeat.
///
/// # Errors
/// A scene file that does not load, a bad config, or a reference run that fails (a
/// failed ladder run is a result).
pub fn run(config: &CostAccuracyConfig) -> Result<CostAccuracyStudy> {
    config.validate()?;
    let scene = load_scene(&config.scenes_dir, &config.file)?;
    let probe = config.probe();
    let reference = run_scene(&scene, config.reference_step, Mode::Predictive, Some(&probe), 1)?;
    if let Some(why) = &reference.failure {
        return Err(HarnessError::Invalid {
            context: format!(
                "cost-accuracy study: reference run at dt {}",
                config.reference_step
            ),
            message: why.clone(),
        });
    }
    // The repeats go round the whole ladder rather than one run after another, so that a
    // burst of load on the machine slows one repeat of several runs, not every repeat of
    // one; the runs themselves are deterministic, only the smallest wall time is kept.
    let jobs: Vec<(Mode, Real)> = config
        .modes
        .iter()
        .flat_map(|&mode| config.steps.iter().map(move |&dt| (mode, dt)))
        .collect();
    let mut runs: Vec<Option<SceneRun>> = vec![None; jobs.len()];
    for _ in 0..config.repeats.max(1) {
        for (slot, &(mode, dt)) in runs.iter_mut().zip(&jobs) {
            let run = run_scene(&scene, dt, mode, Some(&probe), 1)?;
            *slot = Some(match slot.take() {
                Some(best) if best.wall_time <= run.wall_time => best,
                _ => run,
            });
        }
    }
    let rows: Vec<CostRow> = runs
        .into_iter()
        .flatten()
        .map(|run| {
            let (position_error, held_error) = errors(&run, &reference);
            CostRow {
                run,
                position_error,
                held_error,
            }
        })
        .collect();
    let (zero_leaks, baseline_leak_free, baseline_best) = speedups(&rows);
    Ok(CostAccuracyStudy {
        config: config.clone(),
        title: scene.title(),
        reference,
        rows,
        zero_leaks,
        baseline_leak_free,
        baseline_best,
    })
}

/// The position error (metres) and the held-fluid error (dimensionless) of `run` against
/// `reference`; `None` for a run that failed or sampled other times.
fn errors(run: &SceneRun, reference: &SceneRun) -> (Option<Real>, Option<Real>) {
    if !run.completed || run.samples.len() != reference.samples.len() {
        return (None, None);
    }
    let pairs = run.samples.iter().zip(&reference.samples);
    let heights: Vec<Real> = pairs
        .clone()
        .filter_map(|(a, b)| Some((a.mean_height? - b.mean_height?).abs()))
        .collect();
    let diff: Real = pairs
        .map(|(a, b)| (a.particles as Real - b.particles as Real).abs())
        .sum();
    let total: Real = reference.samples.iter().map(|s| s.particles as Real).sum();
    let position = (!heights.is_empty()).then(|| heights.iter().sum::<Real>() / heights.len() as Real);
    let held = (total > 0.0).then(|| diff / total);
    (position, held)
}

/// The completed, leak-free runs of `mode` with a position error.
fn leak_free(rows: &[CostRow], mode: Mode) -> impl Iterator<Item = &CostRow> {
    rows.iter().filter(move |r| {
        r.run.mode == mode && r.run.completed && r.run.leaked == 0 && r.position_error.is_some()
    })
}

/// The row of the largest step.
fn largest_step<'a>(rows: impl Iterator<Item = &'a CostRow>) -> Option<&'a CostRow> {
    rows.max_by(|a, b| a.run.dt.total_cmp(&b.run.dt))
}

fn speedup(baseline: &CostRow, predictive: &CostRow) -> Speedup {
    Speedup {
        baseline_dt: baseline.run.dt,
        baseline_wall_time: baseline.run.wall_time,
        baseline_error: baseline.position_error.unwrap_or(Real::NAN),
        predictive_dt: predictive.run.dt,
        predictive_wall_time: predictive.run.wall_time,
        predictive_error: predictive.position_error.unwrap_or(Real::NAN),
        ratio: baseline.run.wall_time / predictive.run.wall_time,
    }
}

/// The three ratios of [`CostAccuracyStudy`]: to zero leaks, to the baseline's accuracy
/// where it stops leaking, to its best accuracy.
fn speedups(rows: &[CostRow]) -> (Option<Speedup>, Option<Speedup>, Option<Speedup>) {
    let (base, pred) = (Mode::Penetration, Mode::Predictive);
    let as_good = |target: &CostRow| {
        let e = target.position_error.unwrap_or(Real::NAN);
        largest_step(leak_free(rows, pred).filter(move |r| r.position_error.is_some_and(|p| p <= e)))
    };
    let stops = largest_step(leak_free(rows, base));
    let zero = stops.zip(largest_step(leak_free(rows, pred)));
    let at_stop = stops.and_then(|b| Some((b, as_good(b)?)));
    let best = leak_free(rows, base).min_by(|a, b| {
        let key = |r: &CostRow| r.position_error.unwrap_or(Real::INFINITY);
        key(a).total_cmp(&key(b)).then(b.run.dt.total_cmp(&a.run.dt))
    });
    let at_best = best.and_then(|b| Some((b, as_good(b)?)));
    let ratio = |pair: Option<(&CostRow, &CostRow)>| pair.map(|(b, p)| speedup(b, p));
    (ratio(zero), ratio(at_stop), ratio(at_best))
}

fn completed(rows: &[CostRow], mode: Mode) -> impl Iterator<Item = &CostRow> {
    rows.iter().filter(move |r| r.run.mode == mode && r.run.completed)
}

fn fmt_held(e: Option<Real>) -> String {
    e.map_or("-".into(), |e| format!("{:.1}%", 100.0 * e))
}

fn fmt_position(e: Option<Real>) -> String {
    e.map_or("-".into(), |e| format!("{:.2} mm", 1000.0 * e))
}

impl CostAccuracyStudy {
    /// The row of `mode` at `dt`, if it was run.
    pub fn row(&self, mode: Mode, dt: Real) -> Option<&CostRow> {
        self.rows.iter().find(|r| r.run.mode == mode && r.run.dt == dt)
    }

    /// The study as Markdown: the setup, the table of runs, the three ratios and the
    /// plots.
    pub fn to_markdown(&self) -> String {
        let c = &self.config;
        let r = &self.reference;
        let mut s = format!(
            "{} (`scenes/{}`), fixed steps; reference: predictive at dt {} ({} steps, {:.1} s). \
             Held fluid: the particles in [{}, {}] x [{}, {}] x [{}, {}] m (the layer over the \
             membrane), sampled every {} s. Position error: the mean over the samples of |their \
             mean height - the reference's|; held-fluid error: `Σ|N - N_ref| / Σ N_ref`. Wall time: \
             the steps and the leak counting, the smallest of {} rounds over the ladder.\n\n",
            self.title,
            c.file,
            fmt_dt(c.reference_step),
            r.steps,
            r.wall_time,
            c.region_min[0],
            c.region_max[0],
            c.region_min[1],
            c.region_max[1],
            c.region_min[2],
            c.region_max[2],
            c.sample_every,
            c.repeats,
        );
        let mut t = Table::new([
            "mode",
            "dt (s)",
            "leaked",
            "wall time (s)",
            "position error",
            "held-fluid error",
            "steps",
        ]);
        for row in &self.rows {
            let run = &row.run;
            t.row([
                run.mode.name().to_string(),
                fmt_dt(run.dt),
                if run.completed {
                    run.leaked.to_string()
                } else {
                    format!(
                        "failed at step {}: {}",
                        run.steps,
                        cell_text(&run.failure.clone().unwrap_or_default())
                    )
                },
                format!("{:.3}", run.wall_time),
                fmt_position(row.position_error),
                fmt_held(row.held_error),
                run.steps.to_string(),
            ]);
        }
        s += &t.to_markdown();
        s += "\n";
        let line = |what: &str, x: &Option<Speedup>| match x {
            Some(x) => format!(
                "- **{what}:** the baseline at dt {} ({} position error, {:.3} s), the predictive \
                 mode at dt {} ({}, {:.3} s): predictive is **{:.1}x** sooner.\n",
                fmt_dt(x.baseline_dt),
                fmt_position(Some(x.baseline_error)),
                x.baseline_wall_time,
                fmt_dt(x.predictive_dt),
                fmt_position(Some(x.predictive_error)),
                x.predictive_wall_time,
                x.ratio
            ),
            None => format!("- **{what}:** not reached on this ladder.\n"),
        };
        s += &line("To zero leaks", &self.zero_leaks);
        s += &line(
            "To the baseline's accuracy where it stops leaking (no leak, no larger position error)",
            &self.baseline_leak_free,
        );
        s += &line(
            "To the baseline's best accuracy (its leak-free run of least position error)",
            &self.baseline_best,
        );
        s += &format!(
            "\n![position error against wall time](../results/{PLOT_FILE})\n\
             ![leaked particles against wall time](../results/{LEAKS_PLOT_FILE})\n"
        );
        s
    }

    /// Draws the position error against the wall time (`dir/cost_accuracy.svg`) and the
    /// leaked particles + 1 against the wall time (`dir/cost_accuracy_leaks.svg`), log-log,
    /// one line per mode over its completed runs; returns the files.
    ///
    /// # Errors
    /// A file that cannot be written.
    pub fn write_plots(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let series = |y: &dyn Fn(&CostRow) -> Option<Real>| -> Vec<Series> {
            self.config
                .modes
                .iter()
                .map(|&mode| Series {
                    label: mode.name().into(),
                    points: completed(&self.rows, mode)
                        .filter_map(|r| Some((r.run.wall_time, y(r)?)))
                        .collect(),
                })
                .collect()
        };
        let plots = [
            (
                PLOT_FILE,
                "position error against the reference (m)",
                series(&|r| r.position_error),
            ),
            (
                LEAKS_PLOT_FILE,
                "leaked particles + 1",
                series(&|r| Some(r.run.leaked as Real + 1.0)),
            ),
        ];
        let mut files = Vec::new();
        for (file, y_label, series) in plots {
            let spec = PlotSpec {
                title: format!("Run time against accuracy: {}", self.title),
                x_label: "wall time (s)".into(),
                y_label: y_label.into(),
                log_x: true,
                log_y: true,
            };
            let path = dir.join(file);
            line_plot_svg(&path, &spec, &series)?;
            files.push(path);
        }
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::Sample;

    fn fake(mode: Mode, dt: Real, wall: Real, leaked: usize, counts: &[usize]) -> SceneRun {
        SceneRun {
            dt,
            mode,
            completed: true,
            failure: None,
            steps: 1,
            simulated_time: 1.0,
            emitted: 10,
            leaked,
            max_cfl: 1.0,
            wall_time: wall,
            samples: counts
                .iter()
                .enumerate()
                .map(|(k, &n)| Sample {
                    time: k as Real,
                    particles: n,
                    mean_height: (n > 0).then_some(0.1 * n as Real),
                })
                .collect(),
        }
    }

    #[test]
    fn errors_and_speedups() {
        let reference = fake(Mode::Predictive, 1e-4, 9.0, 0, &[10, 20, 10]);
        let a = fake(Mode::Penetration, 1e-2, 1.0, 5, &[8, 18, 10]);
        let (position, held) = errors(&a, &reference);
        assert!((position.unwrap() - 0.4 / 3.0).abs() < 1e-12);
        assert!((held.unwrap() - 4.0 / 40.0).abs() < 1e-12);
        let mut failed = a.clone();
        failed.completed = false;
        assert_eq!(errors(&failed, &reference), (None, None));

        let row = |run: SceneRun| {
            let (position_error, held_error) = errors(&run, &reference);
            CostRow {
                run,
                position_error,
                held_error,
            }
        };
        let rows = vec![
            // Leaks at the long step; leak-free at the two shorter ones, best at the shortest.
            row(fake(Mode::Penetration, 1e-2, 1.0, 5, &[8, 18, 10])),
            row(fake(Mode::Penetration, 1e-3, 8.0, 0, &[10, 18, 10])),
            row(fake(Mode::Penetration, 1e-4, 64.0, 0, &[10, 20, 10])),
            row(fake(Mode::Predictive, 1e-2, 2.0, 0, &[10, 21, 10])),
            row(fake(Mode::Predictive, 1e-3, 16.0, 0, &[10, 20, 10])),
        ];
        let (zero, at_stop, best) = speedups(&rows);
        let zero = zero.unwrap();
        assert_eq!(
            (zero.baseline_dt, zero.predictive_dt, zero.ratio),
            (1e-3, 1e-2, 4.0)
        );
        // The baseline stops leaking at 1e-3 with an error of 0.2/3 m; the predictive run
        // at 1e-2 is closer (0.1/3 m).
        let at_stop = at_stop.unwrap();
        assert_eq!((at_stop.baseline_dt, at_stop.predictive_dt), (1e-3, 1e-2));
        // Its best is exact at 1e-4; only the predictive run at 1e-3 matches that.
        let best = best.unwrap();
        assert_eq!(
            (best.baseline_dt, best.predictive_dt, best.ratio),
            (1e-4, 1e-3, 4.0)
        );
        assert_eq!(speedups(&rows[..1]), (None, None, None));
    }

    #[test]
    fn refuses_a_bad_config() {
        let c = CostAccuracyConfig {
            reference_step: 1e-2,
            ..CostAccuracyConfig::quick()
        };
        assert!(matches!(run(&c), Err(HarnessError::Invalid { .. })));
        let c = CostAccuracyConfig {
            region_max: [0.4, 0.1, 0.4],
            ..CostAccuracyConfig::quick()
        };
        assert!(matches!(run(&c), Err(HarnessError::Invalid { .. })));
    }
}
