//! The `thinwall` command-line tool as a library: argument parsing over `harness`, so the
//! commands can be driven in-process (by the integration tests) exactly as from a shell.
//!
//! ```
//! let out = std::env::temp_dir().join("thinwall-doc-table1");
//! let outcome = thinwall::run(["thinwall", "table1", "--out", out.to_str().unwrap()])?;
//! assert_eq!(outcome, thinwall::Outcome::Done);
//! assert!(out.join("table1.json").exists());
//! assert!(thinwall::run(["thinwall", "collide", "--dt", "-1"]).is_err());
//! # Ok::<(), anyhow::Error>(())
//! ```

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::error::ErrorKind;
use clap::{Parser, Subcommand};
use harness::collide_accuracy::{self, CollideAccuracyConfig};
use harness::probe::{self, ModeName};
use harness::sdf_accuracy::{self, SdfAccuracyConfig};
use harness::stability::{self, StabilityConfig};
use harness::studies::cost_accuracy::{self, CostAccuracyConfig};
use harness::studies::leakage::{self, LeakageConfig};
use harness::studies::stability_modes::{self, StabilityModesConfig};
use harness::table1;

/// Particle fluids against thin walls stored as signed distance fields.
#[derive(Parser)]
#[command(name = "thinwall", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// One straight-line step of every particle in IN.csv against a body, written to OUT.csv.
    Collide {
        /// Body description (JSON).
        #[arg(long)]
        body: PathBuf,
        /// Collision mode: predictive, predictive-paper or penetration.
        #[arg(long, default_value = "predictive")]
        mode: ModeName,
        /// Time step, seconds.
        #[arg(long)]
        dt: f64,
        /// Particles: a CSV file with header x,y,z,vx,vy,vz.
        #[arg(long)]
        input: PathBuf,
        /// Result: a CSV file with header x,y,z,vx,vy,vz,hit.
        #[arg(long)]
        output: PathBuf,
    },
    /// Runs a scene: frames, checkpoints and `summary.json` in the output directory.
    Run {
        /// The scene file; without one, the built-in scene: fluid poured from a pipe onto
        /// a thin membrane (`scenes/pipe_membrane.json`).
        scene: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Continue the interrupted run in this directory from its last checkpoint.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "overwrite"])]
        resume: Option<PathBuf>,
        /// Replace an earlier run's files in the output directory.
        #[arg(long)]
        overwrite: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Reproduce the paper's Table 1 (and its membrane variant): table1.{json,csv,md}.
    Table1 {
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Error against time step per shape and collision mode, against analytic reflections:
    /// collide_accuracy.{json,md} and a plot per shape, collide_accuracy_<shape>.svg.
    CollideAccuracy {
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// A small size that runs in seconds.
        #[arg(long)]
        quick: bool,
    },
    /// The largest stable step per solver on a dam break, and what fails beyond it:
    /// stability.{json,md}.
    Stability {
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// A small size that runs in seconds.
        #[arg(long)]
        quick: bool,
    },
    /// Leaks against the time step per collision mode, for the pipe onto a membrane and
    /// the cup: leakage.{json,md} and leakage_<scene>.svg.
    Leakage {
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// A small size that runs in seconds.
        #[arg(long)]
        quick: bool,
        /// The directory of the scene files.
        #[arg(long, default_value = "scenes")]
        scenes: PathBuf,
    },
    /// Wall time against accuracy per collision mode on the pipe onto a membrane, against
    /// a fine-step reference: cost_accuracy.{json,md,svg} and cost_accuracy_leaks.svg.
    CostAccuracy {
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// A small size that runs in seconds.
        #[arg(long)]
        quick: bool,
        /// The directory of the scene files.
        #[arg(long, default_value = "scenes")]
        scenes: PathBuf,
    },
    /// The largest stable step per solver and collision mode on a dam break, and what
    /// fails beyond it: stability_modes.{json,md}.
    StabilityModes {
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// A small size that runs in seconds.
        #[arg(long)]
        quick: bool,
    },
    /// Measure the accuracy of generated distance fields (analytic shapes, an icosphere
    /// against the true sphere, normals) and write sdf_accuracy.{json,md}.
    SdfAccuracy {
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// A small size that runs in seconds.
        #[arg(long)]
        quick: bool,
    },
}

/// What a run asks of the process: print help or version text and exit 0, or nothing.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The command ran.
    Done,
    /// Help or version text to print on stdout.
    Info(String),
}

/// Runs the tool with `args` (the first one is the program name, as in `std::env::args`).
/// Errors carry a message naming the input at fault; a usage error is one of them.
pub fn run<I, T>(args: I) -> anyhow::Result<Outcome>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            return Ok(Outcome::Info(e.to_string()));
        }
        Err(e) => bail!("{}", e.render().to_string().trim_end()),
    };
    match cli.command {
        Command::Collide {
            body,
            mode,
            dt,
            input,
            output,
        } => {
            if !(dt.is_finite() && dt > 0.0) {
                bail!("--dt must be a positive number of seconds, got {dt}");
            }
            let loaded = harness::body::load_body(&body)?;
            let text = std::fs::read_to_string(&input).with_context(|| format!("{}", input.display()))?;
            let mut particles = probe::parse_particles(&text, &input)?;
            let (hits, report) = probe::collide(&loaded, mode, dt, &mut particles)?;
            probe::write_particles(&output, &particles, &hits)?;
            eprintln!(
                "{} particles: {} culled, {} hit, {} bounces, {} started inside; wrote {}",
                report.tested,
                report.culled,
                report.hits,
                report.bounces,
                report.started_inside,
                output.display()
            );
        }
        Command::Run {
            scene,
            out,
            resume,
            overwrite,
            quiet,
        } => {
            let bar = progress_bar(quiet);
            let mut observe = |p: &harness::run::Progress| {
                bar.set_length((p.duration * 1000.0).round() as u64);
                bar.set_position((p.time * 1000.0).round() as u64);
                let rate = if p.wall_seconds > 0.0 {
                    p.steps as f64 / p.wall_seconds
                } else {
                    0.0
                };
                bar.set_message(format!(
                    "t {:.3}/{:.3} s, {} steps ({rate:.0}/s), {} particles, {} frames, {} leaked",
                    p.time, p.duration, p.steps, p.particles, p.frames, p.leaked
                ));
                harness::run::Flow::Continue
            };
            let (summary, dir) = match resume {
                Some(dir) => (harness::run::resume(&dir, &mut observe), dir),
                None => {
                    let loaded = match &scene {
                        Some(path) => harness::scene::LoadedScene::load(path)?,
                        None => harness::scene::LoadedScene::from_text(
                            BUILT_IN_SCENE.to_string(),
                            std::path::Path::new("scenes/pipe_membrane.json (built in)"),
                            std::path::Path::new("."),
                        )?,
                    };
                    let options = harness::run::RunOptions { overwrite };
                    (harness::run::run(&loaded, &out, options, &mut observe), out)
                }
            };
            bar.finish_and_clear();
            let summary = summary.with_context(|| format!("run in {}", dir.display()))?;
            eprintln!(
                "{}: {} steps, {:.3} s simulated in {:.1} s, {} particles, {} leaked ({}), {} frames in {}",
                summary.scene,
                summary.steps,
                summary.simulated_time,
                summary.wall_time,
                summary.particles,
                summary.leaked_total,
                summary
                    .leaked
                    .iter()
                    .map(|l| format!("{}: {}", l.body, l.particles))
                    .collect::<Vec<_>>()
                    .join(", "),
                summary.frames,
                dir.display()
            );
        }
        Command::Table1 { out } => {
            let t = table1::run(&table1::Setup::default()).context("table 1")?;
            harness::io::write_string(&out.join("table1.csv"), &t.to_csv())?;
            write_study(&out, "table1", &t, &t.to_markdown())?;
        }
        Command::CollideAccuracy { out, quick } => {
            let config = if quick {
                CollideAccuracyConfig::quick()
            } else {
                CollideAccuracyConfig::default()
            };
            let study = collide_accuracy::run(&config).context("collision accuracy study")?;
            write_study(&out, "collide_accuracy", &study, &study.to_markdown())?;
            report_plots(&study.write_plots(&out)?);
        }
        Command::Stability { out, quick } => {
            let config = if quick {
                StabilityConfig::quick()
            } else {
                StabilityConfig::default()
            };
            let study = stability::run(&config).context("stability study")?;
            write_study(&out, "stability", &study, &study.to_markdown())?;
        }
        Command::Leakage { out, quick, scenes } => {
            let config = if quick {
                LeakageConfig::quick()
            } else {
                LeakageConfig::default()
            };
            let study = leakage::run(&config.with_scenes_dir(scenes)).context("leakage study")?;
            write_study(&out, "leakage", &study, &study.to_markdown())?;
            report_plots(&study.write_plots(&out)?);
        }
        Command::CostAccuracy { out, quick, scenes } => {
            let config = if quick {
                CostAccuracyConfig::quick()
            } else {
                CostAccuracyConfig::default()
            };
            let study = cost_accuracy::run(&config.with_scenes_dir(scenes)).context("cost-accuracy study")?;
            write_study(&out, "cost_accuracy", &study, &study.to_markdown())?;
            report_plots(&study.write_plots(&out)?);
        }
        Command::StabilityModes { out, quick } => {
            let config = if quick {
                StabilityModesConfig::quick()
            } else {
                StabilityModesConfig::default()
            };
            let study = stability_modes::run(&config).context("stability-modes study")?;
            write_study(&out, "stability_modes", &study, &study.to_markdown())?;
        }
        Command::SdfAccuracy { out, quick } => {
            let config = if quick {
                SdfAccuracyConfig::quick()
            } else {
                SdfAccuracyConfig::default()
            };
            let study = sdf_accuracy::run(&config).context("sdf accuracy study")?;
            write_study(&out, "sdf_accuracy", &study, &study.to_markdown())?;
        }
    }
    Ok(Outcome::Done)
}

/// Writes a study's results as `out/stem.json` and `out/stem.md`, and prints the table.
/// The scene `thinwall run` runs without arguments.
const BUILT_IN_SCENE: &str = include_str!("../../../scenes/pipe_membrane.json");

fn progress_bar(quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(1);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:30} {elapsed_precise} {msg}") {
        bar.set_style(style);
    }
    bar
}

fn report_plots(files: &[PathBuf]) {
    for f in files {
        println!("wrote {}", f.display());
    }
}

fn write_study<T: serde::Serialize>(
    out: &std::path::Path,
    stem: &str,
    results: &T,
    md: &str,
) -> anyhow::Result<()> {
    harness::io::write_json(&out.join(format!("{stem}.json")), results)?;
    harness::io::write_string(&out.join(format!("{stem}.md")), md)?;
    println!("{md}");
    println!("wrote {}", out.join(format!("{stem}.{{json,md}}")).display());
    Ok(())
}
