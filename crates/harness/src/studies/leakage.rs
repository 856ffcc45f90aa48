//! Leaks against the time step: the shipped scenes with a thin shell (the pipe onto a
//! membrane, the cup, and the moving shells: a paddle, a mixer's blades, a shaken tank, a
//! rising membrane), and those with a body the fluid pushes (the cup floating, filling
//! and sinking; a crate carried by a dam break) at a ladder of fixed steps, once per collision mode, counting the
//! particles that got through the shell (judged on the true geometry, in a moving body's
//! own frame, see [`scene::leaks`]).
//!
//! The target: no leak with the predictive mode at any step the fluid solver survives,
//! while the baseline's count grows with the step. A run that blows up is reported with its
//! named failure and the leaks counted before it.
//!
//! `cargo xtask studies` (or `cargo xtask leakage`) writes the default size to
//! `results/leakage.{json,md}`, one plot per scene (`results/leakage_<scene>.svg`) and
//! `docs/results.md`.

use std::path::{Path, PathBuf};

use scene::Mode;
use sph_core::Real;

pub use super::LadderScene;
use super::{SceneRun, cell_text, fmt_dt, load_scene, run_scene};
use crate::error::{HarnessError, Result};
use crate::plot::{PlotSpec, Series, line_plot_svg};
use crate::table::Table;

/// What the study runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LeakageConfig {
    /// The directory of the scene files (`scenes`, relative to the working directory, by
    /// default).
    pub scenes_dir: PathBuf,
    /// The scenes and their steps.
    pub scenes: Vec<LadderScene>,
    /// The collision modes.
    pub modes: Vec<Mode>,
}

impl Default for LeakageConfig {
    fn default() -> Self {
        Self {
            scenes_dir: PathBuf::from("scenes"),
            scenes: vec![
                LadderScene {
                    file: "pipe_membrane.json".into(),
                    steps: vec![1.25e-3, 2.5e-3, 5e-3, 1e-2, 2e-2, 4e-2],
                },
                LadderScene {
                    file: "cup.json".into(),
                    steps: vec![1.25e-3, 2.5e-3, 5e-3, 1e-2, 2e-2],
                },
                LadderScene {
                    file: "paddle.json".into(),
                    steps: vec![2.5e-3, 5e-3, 1e-2, 2e-2],
                },
                LadderScene {
                    file: "mixer.json".into(),
                    steps: vec![2.5e-3, 5e-3, 1e-2, 2e-2],
                },
                LadderScene {
                    file: "shaken_tank.json".into(),
                    steps: vec![2.5e-3, 5e-3, 1e-2, 2e-2],
                },
                LadderScene {
                    file: "rising_membrane.json".into(),
                    steps: vec![2.5e-3, 5e-3, 1e-2, 2e-2],
                },
                LadderScene {
                    file: "floating_cup.json".into(),
                    steps: vec![2e-3, 4e-3, 8e-3, 1.6e-2],
                },
                LadderScene {
                    file: "dam_break_crate.json".into(),
                    steps: vec![2e-3, 4e-3, 8e-3, 1.6e-2],
                },
            ],
            modes: Mode::ALL.to_vec(),
        }
    }
}

impl LeakageConfig {
    /// A size that runs in seconds, for the tests: three steps of the pipe, two of the cup.
    pub fn quick() -> Self {
        Self {
            scenes: vec![
                LadderScene {
                    file: "pipe_membrane.json".into(),
                    steps: vec![5e-3, 1e-2, 2e-2],
                },
                LadderScene {
                    file: "cup.json".into(),
                    steps: vec![5e-3, 1e-2],
                },
            ],
            ..Self::default()
        }
    }

    /// The same study with the scene files read from `dir`.
    pub fn with_scenes_dir(self, dir: impl Into<PathBuf>) -> Self {
        Self {
            scenes_dir: dir.into(),
            ..self
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |message: String| {
            Err(HarnessError::Invalid {
                context: "leakage study config".into(),
                message,
            })
        };
        if self.modes.is_empty() || self.scenes.is_empty() {
            return bad("needs at least one scene and one mode".into());
        }
        if let Some(fault) = self.scenes.iter().find_map(LadderScene::fault) {
            return bad(fault);
        }
        Ok(())
    }
}

/// One scene's runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LeakageScene {
    /// The scene file's name.
    pub file: String,
    /// The scene's title.
    pub title: String,
    /// The solver's name.
    pub solver: String,
    /// Simulated seconds per run.
    pub duration: Real,
    /// Every run, by step (ascending) then mode (in the config's order).
    pub runs: Vec<SceneRun>,
}

impl LeakageScene {
    /// The run at `dt` with `mode`, if there is one.
    pub fn run(&self, dt: Real, mode: Mode) -> Option<&SceneRun> {
        self.runs.iter().find(|r| r.dt == dt && r.mode == mode)
    }

    /// The name of the scene's plot: `leakage_<file stem>.svg`.
    pub fn plot_name(&self) -> String {
        let stem = Path::new(&self.file)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("scene");
        format!("leakage_{stem}.svg")
    }
}

/// The study's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LeakageStudy {
    /// What was run.
    pub config: LeakageConfig,
    /// One entry per scene, in the config's order.
    pub scenes: Vec<LeakageScene>,
}

/// Runs the study, one run at a time.
///
/// # Errors
/// A scene file that does not load, or a step it refuses; a blow-up is a result.
pub fn run(config: &LeakageConfig) -> Result<LeakageStudy> {
    config.validate()?;
    let mut scenes = Vec::with_capacity(config.scenes.len());
    for ladder in &config.scenes {
        let scene = load_scene(&config.scenes_dir, &ladder.file)?;
        let mut runs = Vec::new();
        for &dt in &ladder.steps {
            for &mode in &config.modes {
                runs.push(run_scene(&scene, dt, mode, None, 1)?);
            }
        }
        scenes.push(LeakageScene {
            file: ladder.file.clone(),
            title: scene.title(),
            solver: scene.scene.solver.name().into(),
            duration: scene.scene.duration.0,
            runs,
        });
    }
    Ok(LeakageStudy {
        config: config.clone(),
        scenes,
    })
}

impl LeakageStudy {
    /// The study as Markdown: per scene, a table of leaked particles by step and mode, the
    /// failed runs named below it, and the scene's plot.
    pub fn to_markdown(&self) -> String {
        let c = &self.config;
        let mut s = String::from(
            "Particles that leaked through the shell, counted once each from the true geometry \
             (the membrane's plane, the cup's triangles, a moving body's shape in its own frame), \
             at fixed steps; every run simulates the whole scene. A run that blew up shows the leaks counted before the failure, which is \
             named below its table. The plots draw leaked particles + 1 on a log axis, so that zero \
             is drawn (at 1); failed runs are left out of them.\n",
        );
        let Some(&cfl_mode) = c.modes.first() else {
            return s;
        };
        for scene in &self.scenes {
            let Some(ladder) = c.scenes.iter().find(|l| l.file == scene.file) else {
                continue;
            };
            let emitted = scene
                .runs
                .iter()
                .filter(|r| r.completed)
                .map(|r| r.emitted)
                .max()
                .unwrap_or(0);
            let poured = if emitted > 0 {
                format!(", {emitted} particles emitted")
            } else {
                String::new()
            };
            s += &format!(
                "\n### {} (`scenes/{}`, {}, {} s{})\n\n",
                scene.title, scene.file, scene.solver, scene.duration, poured
            );
            let mut header = vec!["dt (s)".to_string(), format!("max CFL ({})", cfl_mode.name())];
            header.extend(c.modes.iter().map(|m| m.name().to_string()));
            let mut t = Table::new(header);
            let mut failures = Vec::new();
            for &dt in &ladder.steps {
                let cfl = scene
                    .run(dt, cfl_mode)
                    .map_or("-".into(), |r| format!("{:.2}", r.max_cfl));
                let mut row = vec![fmt_dt(dt), cfl];
                for &mode in &c.modes {
                    row.push(match scene.run(dt, mode) {
                        None => "-".into(),
                        Some(r) if r.completed => r.leaked.to_string(),
                        Some(r) => {
                            failures.push((dt, mode, r.failure.clone().unwrap_or_default()));
                            format!(
                                "failed at step {} [{}] ({} leaked before)",
                                r.steps,
                                failures.len(),
                                r.leaked
                            )
                        }
                    });
                }
                t.row(row);
            }
            s += &t.to_markdown();
            if !failures.is_empty() {
                s += "\n";
                for (k, (dt, mode, why)) in failures.iter().enumerate() {
                    s += &format!(
                        "{}. dt {}, {}: {}\n",
                        k + 1,
                        fmt_dt(*dt),
                        mode.name(),
                        cell_text(why)
                    );
                }
            }
            s += &format!(
                "\n![leaked particles against the step, {}](../results/{})\n",
                scene.title,
                scene.plot_name()
            );
        }
        s
    }

    /// Draws one plot per scene into `dir`, leaked particles + 1 against the step on
    /// log-log axes, one line per mode over the completed runs; returns the files.
    ///
    /// # Errors
    /// A file that cannot be written.
    pub fn write_plots(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let mut files = Vec::new();
        for scene in &self.scenes {
            let series: Vec<Series> = self
                .config
                .modes
                .iter()
                .map(|&mode| Series {
                    label: mode.name().into(),
                    points: scene
                        .runs
                        .iter()
                        .filter(|r| r.mode == mode && r.completed)
                        .map(|r| (r.dt, r.leaked as Real + 1.0))
                        .collect(),
                })
                .collect();
            let spec = PlotSpec {
                title: format!("Leaks against the time step: {}", scene.title),
                x_label: "time step dt (s)".into(),
                y_label: "leaked particles + 1".into(),
                log_x: true,
                log_y: true,
            };
            let path = dir.join(scene.plot_name());
            line_plot_svg(&path, &spec, &series)?;
            files.push(path);
        }
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_a_bad_config() {
        let mut c = LeakageConfig::quick();
        c.scenes[0].steps = vec![1e-2, 5e-3];
        assert!(matches!(run(&c), Err(HarnessError::Invalid { .. })));
        let c = LeakageConfig {
            modes: vec![],
            ..LeakageConfig::quick()
        };
        assert!(matches!(run(&c), Err(HarnessError::Invalid { .. })));
        let c = LeakageConfig::quick().with_scenes_dir("/no/such/dir");
        let e = run(&c).unwrap_err().to_string();
        assert!(e.contains("/no/such/dir/pipe_membrane.json"), "{e}");
    }
}
