//! The `thinwall` command-line tool as a library: argument parsing over `harness`, so the
//! commands can be driven in-process (by the integration tests) exactly as from a shell.
//!
//! ```
//! let out = std::env::temp_dir().join("thinwall-doc-table1");
//! let outcome = thinwall::run(["thinwall", "study", "table1", "--out", out.to_str().unwrap()])?;
//! assert_eq!(outcome, thinwall::Outcome::Done);
//! assert!(out.join("table1.json").exists());
//! assert!(thinwall::run(["thinwall", "collide", "--dt", "-1"]).is_err());
//! # Ok::<(), anyhow::Error>(())
//! ```

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::error::ErrorKind;
use clap::{Parser, Subcommand};
use harness::study::{self, StudyEntry, StudyEnv};
use render::{CameraSpec, RenderOptions};
use scene::{Mode, probe};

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
        /// Body description (JSON); a body with a `motion` starts the step at its pose at
        /// t = 0 and moves by it over the step (the output is in the world frame).
        #[arg(long)]
        body: PathBuf,
        /// Collision mode: predictive, predictive-paper or penetration.
        #[arg(long, default_value = "predictive")]
        mode: Mode,
        /// Time step, seconds.
        // Negative numbers are values here, so `--dt -1` meets the range check below
        // rather than being read as a flag.
        #[arg(long, allow_negative_numbers = true)]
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
        /// a thin membrane over a basin (`scenes/pipe_membrane.json`).
        scene: Option<PathBuf>,
        /// Output directory; under `runs/`, which git ignores, by default.
        #[arg(long, default_value = "runs/out")]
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
    /// Draws a run's frames as PNG images (`frame_NNNN.png`) and an animated preview
    /// (`preview.gif`), in `DIR/render` unless `--out` says otherwise.
    Render {
        /// The run directory, as `thinwall run --out DIR` wrote it.
        dir: PathBuf,
        /// The camera: `key=value` items joined by `:`, from `azimuth` and `elevation`
        /// (degrees), `distance` (m), `target`, `eye` and `up` (`x,y,z`) and `fov`
        /// (vertical, degrees); what is left out is framed from the scene's domain. For
        /// example `azimuth=30:elevation=20` (the default) or `eye=2,1.5,2:target=0,0.3,0`.
        #[arg(long, value_parser = camera_spec)]
        camera: Option<CameraSpec>,
        /// The frame images' size, `WIDTHxHEIGHT` pixels.
        #[arg(long, default_value = "800x600", value_parser = image_size)]
        size: (u32, u32),
        /// The preview's size, `WIDTHxHEIGHT` pixels.
        #[arg(long, default_value = "400x300", value_parser = image_size)]
        preview_size: (u32, u32),
        /// Output directory; `DIR/render` by default.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only the preview, no frame images.
        #[arg(long)]
        preview_only: bool,
        /// The speed drawn in the colour map's last colour, m/s; by default the largest
        /// of the frames' 99th-percentile speeds.
        #[arg(long)]
        max_speed: Option<f64>,
        /// The directory the scene's mesh paths are relative to; by default the one the
        /// run recorded in its checkpoint.
        #[arg(long)]
        scene_dir: Option<PathBuf>,
    },
    /// Runs a study and writes its results (`STEM.json`, `STEM.md` and its plots or
    /// tables); `--list` names every study.
    Study {
        /// The study's name, e.g. `table1` or `collide-accuracy` (see `--list`).
        #[arg(required_unless_present = "list", value_parser = study_name)]
        name: Option<&'static StudyEntry>,
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// A small size that runs in seconds.
        #[arg(long)]
        quick: bool,
        /// The directory of the scene files, for the studies that run scenes.
        #[arg(long, default_value = "scenes")]
        scenes: PathBuf,
        /// Print every study, one a line: name, result stem, the document that quotes it
        /// and what it measures, separated by tabs.
        #[arg(long, conflicts_with = "name")]
        list: bool,
    },
}

fn camera_spec(text: &str) -> Result<CameraSpec, String> {
    text.parse().map_err(|e: render::RenderError| e.to_string())
}

fn image_size(text: &str) -> Result<(u32, u32), String> {
    let parsed = text
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)));
    match parsed {
        Some((w, h)) if render::SIDE_RANGE.contains(&w) && render::SIDE_RANGE.contains(&h) => Ok((w, h)),
        Some((w, h)) => Err(format!(
            "{w} x {h} pixels: each side must be from {} to {}",
            render::SIDE_RANGE.start(),
            render::SIDE_RANGE.end()
        )),
        None => Err(format!("`{text}` is not `WIDTHxHEIGHT`, e.g. 800x600")),
    }
}

fn study_name(name: &str) -> Result<&'static StudyEntry, String> {
    study::find(name).ok_or_else(|| {
        let known: Vec<&str> = study::STUDIES.iter().map(|s| s.name).collect();
        format!("unknown study `{name}` (expected one of {})", known.join(", "))
    })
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
            let loaded = scene::body::load_body(&body)?;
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
            let mut observe = |p: &scene::run::Progress| {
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
                scene::run::Flow::Continue
            };
            let (summary, dir, preview) = match resume {
                Some(dir) => {
                    let preview = RenderOptions::for_run(&dir)?;
                    (scene::run::resume(&dir, &mut observe), dir, preview)
                }
                None => {
                    let loaded = match &scene {
                        Some(path) => scene::spec::LoadedScene::load(path)?,
                        None => scene::spec::LoadedScene::from_text(
                            BUILT_IN_SCENE.to_string(),
                            std::path::Path::new("scenes/pipe_membrane.json (built in)"),
                            std::path::Path::new("."),
                        )?,
                    };
                    // A bad camera is refused before the run, not after it.
                    let preview = RenderOptions::for_scene(&loaded.scene, &loaded.source)?
                        .map(|o| o.with_scene_dir(loaded.base.clone()));
                    let options = scene::run::RunOptions { overwrite };
                    (
                        scene::run::run(&loaded, &out, options, &mut observe),
                        out,
                        preview,
                    )
                }
            };
            bar.finish_and_clear();
            let summary = summary.with_context(|| format!("run in {}", dir.display()))?;
            eprintln!("{}", summary_line(&summary, &dir));
            if let Some(options) = preview {
                let report = render::render_run(&dir, &options)
                    .with_context(|| format!("preview of the run in {}", dir.display()))?;
                eprintln!("{}", render_line(&report));
            }
        }
        Command::Render {
            dir,
            camera,
            size,
            preview_size,
            out,
            preview_only,
            max_speed,
            scene_dir,
        } => {
            let mut options = RenderOptions::default()
                .with_camera(camera.unwrap_or_default())
                .with_size(size.0, size.1)
                .with_preview_size(preview_size.0, preview_size.1)
                .with_frames(!preview_only);
            options.out = out;
            options.max_speed = max_speed;
            options.scene_dir = scene_dir;
            let report =
                render::render_run(&dir, &options).with_context(|| format!("render of {}", dir.display()))?;
            eprintln!("{}", render_line(&report));
        }
        Command::Study {
            name,
            out,
            quick,
            scenes,
            list,
        } => match name {
            Some(entry) if !list => {
                let env = StudyEnv {
                    quick,
                    scenes_dir: scenes,
                };
                let written = entry
                    .run(&env, &out)
                    .with_context(|| format!("study {}", entry.name))?;
                println!("{}", written.markdown);
                for f in &written.files {
                    println!("wrote {}", f.display());
                }
            }
            _ => {
                for s in &study::STUDIES {
                    println!("{}\t{}\t{}\t{}", s.name, s.stem, s.doc, s.about);
                }
            }
        },
    }
    Ok(Outcome::Done)
}

/// The line `thinwall run` ends with. Nozzles emit and the domain's sides remove
/// particles, so the count at the end alone hides most of what happened: the line gives
/// the emitted, escaped and peak counts beside it.
fn summary_line(summary: &scene::run::Summary, dir: &std::path::Path) -> String {
    format!(
        "{}: {} steps, {:.3} s simulated in {:.1} s, {} particles emitted, {} escaped (left the domain), \
         {} at the peak, {} at the end, {} leaked ({}), {} frames in {}",
        summary.scene,
        summary.steps,
        summary.simulated_time,
        summary.wall_time,
        summary.emitted,
        summary.escaped,
        summary.max_particles,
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
    )
}

/// The line `thinwall render` (and a run with a preview) ends with.
fn render_line(report: &render::RenderReport) -> String {
    let preview = match &report.preview {
        Some(p) => format!(
            ", a preview of {} frames ({:.0} KB) in {}",
            report.preview_frames,
            report.preview_bytes as f64 / 1024.0,
            p.display()
        ),
        None => String::new(),
    };
    let images = match report.images.first().and_then(|p| p.parent()) {
        Some(dir) => format!("{} frame images in {}", report.images.len(), dir.display()),
        None => "no frame images".to_string(),
    };
    format!(
        "drew {} frames in {:.1} s (speeds 0 to {:.2} m/s): {images}{preview}",
        report.frames, report.seconds, report.max_speed
    )
}

/// The scene `thinwall run` runs without arguments: a copy of `scenes/pipe_membrane.json`
/// inside the package, so that it packages on its own (a test keeps the two the same).
const BUILT_IN_SCENE: &str = include_str!("../scenes/pipe_membrane.json");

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

#[cfg(test)]
mod tests {
    use super::*;

    /// A nozzle pouring past a small membrane onto the domain's floor, so that much of
    /// what it emits has left the domain by the end.
    const JET: &str = r#"{
  "solver": {"name": "dfsph"},
  "spacing": 0.02,
  "time_step": {"fixed": 0.01},
  "duration": 0.5,
  "domain": {"min": [-0.3, 0.0, -0.3], "max": [0.3, 0.9, 0.3]},
  "emitters": [{"center": [0, 0.7, 0], "direction": [0, -1, 0], "radius": 0.06, "speed": 1.5}],
  "bodies": [{"name": "membrane", "shape": {"kind": "box", "min": [-0.04, 0.2, -0.04], "max": [0.04, 0.2, 0.04]},
              "shell": true, "thickness": 0.012, "cell_size": 0.01}],
  "output": {"frame_rate": 20, "formats": ["vtk"], "checkpoint": false}
}"#;

    #[test]
    fn the_summary_line_counts_emitted_escaped_and_peak_particles() {
        let loaded = scene::spec::LoadedScene::from_text(
            JET.to_string(),
            std::path::Path::new("jet.json"),
            std::path::Path::new("."),
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("thinwall-summary-line-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let options = scene::run::RunOptions { overwrite: false };
        let s = scene::run::run(&loaded, &dir, options, &mut |_| scene::run::Flow::Continue).unwrap();
        assert!(s.escaped > 0 && s.emitted > s.particles as u64, "{s:?}");
        let line = summary_line(&s, &dir);
        for part in [
            format!("{} particles emitted", s.emitted),
            format!("{} escaped (left the domain)", s.escaped),
            format!("{} at the peak", s.max_particles),
            format!("{} at the end", s.particles),
        ] {
            assert!(line.contains(&part), "{part:?} not in {line}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
