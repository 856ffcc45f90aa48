//! The studies behind "fast and accurate" at their quick sizes: leaks against the step
//! (none with the predictive mode, the baseline's growing), run time against accuracy (a
//! well-formed table, the predictive mode at least as accurate as the baseline at equal
//! step), the stable step per solver and mode (every failure named), the plots of the
//! one-step error study being those of its committed results, and the committed one-step
//! study against moving bodies being current.

use std::path::{Path, PathBuf};

use harness::collide_accuracy::CollideAccuracy;
use harness::moving_accuracy::{self, MovingAccuracy, MovingAccuracyConfig};
use harness::stability;
use harness::studies::buoyancy::{BuoyancyStudy, Settles};
use harness::studies::cost_accuracy::{CostAccuracyConfig, CostAccuracyStudy, LEAKS_PLOT_FILE, PLOT_FILE};
use harness::studies::leakage::{LeakageConfig, LeakageStudy};
use harness::studies::stability_modes::{self, ModeLimit, ModeRun, StabilityModesConfig};
use harness::studies::{SceneRun, run_scene};
use rstest::rstest;
use scene::run::{self, Flow, RunOptions};
use scene::{LoadedScene, Mode};

use crate::committed::assert_close;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

fn scenes_dir() -> PathBuf {
    root().join("scenes")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("thinwall-studies-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cli(args: &[&str]) -> anyhow::Result<thinwall::Outcome> {
    thinwall::run(std::iter::once("thinwall").chain(args.iter().copied()))
}

/// Runs `thinwall study NAME --quick` over the shipped scenes into a scratch directory
/// `dir`, and returns that directory.
fn quick_study(name: &str, dir: &str) -> anyhow::Result<PathBuf> {
    let out = scratch(dir);
    let scenes = scenes_dir();
    let (out_s, scenes_s) = (out.to_str().unwrap(), scenes.to_str().unwrap());
    cli(&["study", name, "--quick", "--out", out_s, "--scenes", scenes_s])?;
    Ok(out)
}

/// A run that completed reached the scene's duration with no failure; one that did not
/// stopped before it at the step its failure names.
fn assert_run_ended_as_reported(r: &SceneRun, duration: f64) {
    let reached = r.simulated_time >= duration - 0.5 * r.dt;
    match &r.failure {
        None => assert!(r.completed && reached && r.steps > 0, "{r:?}"),
        Some(f) => {
            assert!(!r.completed && !reached, "{r:?}");
            let named = |s: &str| f.contains(&format!("step {}{s}", r.steps));
            assert!(named(":") || named(" ("), "{r:?}");
        }
    }
}

fn assert_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.trim_start().starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    assert!(text.contains("<polyline"), "{}: no line drawn", path.display());
}

#[test]
fn leakage_quick_holds_with_predictive_and_the_baseline_leaks_more_at_longer_steps() -> anyhow::Result<()> {
    let out = quick_study("leakage", "leakage")?;
    let study: LeakageStudy = serde_json::from_str(&std::fs::read_to_string(out.join("leakage.json"))?)?;
    assert_eq!(study.scenes.len(), 2);
    for scene in &study.scenes {
        let ladder = &study
            .config
            .scenes
            .iter()
            .find(|l| l.file == scene.file)
            .unwrap()
            .steps;
        assert_eq!(scene.runs.len(), ladder.len() * Mode::ALL.len(), "{}", scene.file);
        let duration = LoadedScene::load(&scenes_dir().join(&scene.file))?
            .scene
            .duration
            .0;
        for r in &scene.runs {
            assert_run_ended_as_reported(r, duration);
            assert!(r.emitted > 0, "{r:?}");
        }
        // The target: no leak with the predictive mode at any step the solver survives.
        let survived: Vec<&SceneRun> = scene
            .runs
            .iter()
            .filter(|r| r.mode == Mode::Predictive && r.completed)
            .collect();
        assert!(
            !survived.is_empty(),
            "{}: no predictive run completed",
            scene.file
        );
        for r in survived {
            assert_eq!(r.leaked, 0, "{}: predictive leaked at dt {}", scene.file, r.dt);
        }
        // The baseline leaks at the largest step, and no less at a longer step.
        let baseline: Vec<&SceneRun> = ladder
            .iter()
            .filter_map(|&dt| scene.run(dt, Mode::Penetration))
            .filter(|r| r.completed)
            .collect();
        let last = baseline.last().unwrap();
        assert_eq!(
            last.dt,
            *ladder.last().unwrap(),
            "{}: the baseline failed",
            scene.file
        );
        assert!(
            last.leaked > 0,
            "{}: the baseline held at dt {}",
            scene.file,
            last.dt
        );
        for w in baseline.windows(2) {
            assert!(w[0].leaked <= w[1].leaked, "{}: {:?}", scene.file, w);
        }
        assert_svg(&out.join(scene.plot_name()));
    }
    let md = std::fs::read_to_string(out.join("leakage.md"))?;
    assert_eq!(md, study.to_markdown());
    for needle in [
        "### pipe onto a membrane",
        "### cup filled by a nozzle",
        "| dt (s) | max CFL (predictive) | predictive | predictive-paper | penetration |",
        "| 1.00e-2 |",
        "../results/leakage_cup.svg",
    ] {
        assert!(md.contains(needle), "{needle} missing:\n{md}");
    }
    Ok(())
}

/// The study's runner counts what `thinwall run` counts: the same leaks, steps and
/// emitted particles for the shipped pipe scene.
#[rstest]
#[case::predictive(Mode::Predictive)]
#[case::paper(Mode::PredictivePaper)]
fn the_study_runner_agrees_with_a_scene_run(#[case] mode: Mode) {
    let path = scenes_dir().join("pipe_membrane.json");
    let scene = LoadedScene::load(&path).unwrap();
    let study = run_scene(&scene, 0.01, mode, None, 1).unwrap();
    let variant = scene.with_step_and_mode(0.01, mode).unwrap();
    let out = scratch(&format!("runner-{}", mode.name()));
    let summary = run::run(&variant, &out, RunOptions::default(), &mut |_| Flow::Continue).unwrap();
    assert_eq!(summary.status, "completed");
    assert!(study.completed);
    assert_eq!(study.leaked, summary.leaked_total);
    assert_eq!(study.steps, summary.steps);
    assert_eq!(study.emitted, summary.emitted);
    assert!(
        !out.join("frame_00000.vtk").exists() && !out.join("checkpoint.bin").exists(),
        "a study variant writes no frame and no checkpoint"
    );
    if mode == Mode::PredictivePaper {
        assert!(study.leaked > 0, "the paper's method leaks at this step");
    }
}

#[test]
fn cost_accuracy_quick_table_is_well_formed_and_predictive_is_at_least_as_accurate() -> anyhow::Result<()> {
    let out = quick_study("cost-accuracy", "cost")?;
    let study: CostAccuracyStudy =
        serde_json::from_str(&std::fs::read_to_string(out.join("cost_accuracy.json"))?)?;
    let c = CostAccuracyConfig::quick();
    let duration = LoadedScene::load(&scenes_dir().join(&c.file))?.scene.duration.0;
    assert_eq!(study.rows.len(), c.steps.len() * c.modes.len());
    assert!(study.reference.completed && study.reference.leaked == 0);
    let samples = study.reference.samples.len();
    assert_eq!(
        samples,
        (study.reference.simulated_time / c.sample_every).round() as usize
    );
    assert!(
        study.reference.samples.iter().any(|s| s.particles > 100),
        "the membrane holds fluid"
    );
    for row in &study.rows {
        let r = &row.run;
        assert!(r.wall_time > 0.0 && r.wall_time.is_finite(), "{r:?}");
        if r.completed {
            assert_eq!(r.samples.len(), samples, "{r:?}");
            let e = row.position_error.expect("a completed run has a position error");
            assert!(e.is_finite() && e >= 0.0, "{row:?}");
            assert!(
                row.held_error.is_some_and(|h| h.is_finite() && h >= 0.0),
                "{row:?}"
            );
        } else {
            assert!(row.position_error.is_none() && r.failure.is_some(), "{row:?}");
        }
    }
    // At a step where the baseline loses more than 5% of the fluid through the membrane,
    // the predictive mode holds all of it and keeps closer to the reference's held fluid.
    // (Where the baseline leaks less, both are within the solver's own step error of the
    // reference and either may be closer.)
    let mut compared = 0;
    for &dt in &c.steps {
        let (Some(p), Some(b)) = (study.row(Mode::Predictive, dt), study.row(Mode::Penetration, dt)) else {
            panic!("missing rows at dt {dt}");
        };
        // Zero leaks at every step the solver itself survives; a run the solver gives up
        // on names why and leaked nothing before.
        assert_eq!(p.run.leaked, 0, "{p:?}");
        assert_run_ended_as_reported(&p.run, duration);
        if p.run.completed && b.run.completed && b.run.leaked as f64 > 0.05 * b.run.emitted as f64 {
            compared += 1;
            assert!(
                p.held_error.unwrap() <= b.held_error.unwrap(),
                "at dt {dt} the predictive mode is less accurate than the baseline: {p:?} {b:?}"
            );
        }
    }
    assert!(compared > 0, "the baseline leaks at no step of the quick ladder");
    let md = std::fs::read_to_string(out.join("cost_accuracy.md"))?;
    assert_eq!(md, study.to_markdown());
    assert!(
        md.contains("| mode | dt (s) | leaked | wall time (s) | position error |"),
        "{md}"
    );
    assert!(
        md.contains("**To zero leaks:**") && md.contains("**To the baseline's best accuracy"),
        "{md}"
    );
    assert_eq!(md.matches("\n| predictive | ").count(), c.steps.len(), "{md}");
    assert_svg(&out.join(PLOT_FILE));
    assert_svg(&out.join(LEAKS_PLOT_FILE));
    Ok(())
}

#[test]
fn stability_modes_quick_names_every_failure_and_matches_the_stability_study() {
    let config = StabilityModesConfig::quick();
    let study = stability_modes::run(&config).unwrap();
    let c = &config.dam_break;
    assert_eq!(
        study.runs.len(),
        c.solvers.len() * config.modes.len() * c.steps.len()
    );
    assert_eq!(study.limits.len(), c.solvers.len() * config.modes.len());
    for m in &study.runs {
        assert_eq!(m.run.stable, m.run.failure.is_none(), "{m:?}");
        if let Some(why) = &m.run.failure {
            assert!(
                why.contains("blew up")
                    || why.contains("did not converge")
                    || why.contains("container")
                    || why.contains("did not settle"),
                "an unnamed failure: {why}"
            );
        }
    }
    for l in &study.limits {
        if let (Some(limit), Some((beyond, _))) = (l.limit, &l.beyond) {
            assert!(limit < *beyond, "{l:?}");
        }
    }
    // The predictive rows are the stability study's own runs, bitwise.
    for solver in &c.solvers {
        let dt = c.steps[0];
        let own = stability::run_one(c, *solver, dt).unwrap();
        let here = study
            .runs
            .iter()
            .find(|m| m.mode == Mode::Predictive && m.run.solver == solver.name() && m.run.dt == dt)
            .unwrap();
        assert_eq!(here.run, own);
    }
    let md = study.to_markdown();
    assert!(
        md.contains("| solver | predictive (s) | predictive-paper (s) | penetration (s) |"),
        "{md}"
    );
    for solver in &c.solvers {
        assert!(md.contains(&format!("| {} |", solver.name())), "{md}");
    }
}

/// The one-step error plots in `results/` are those of `results/collide_accuracy.json`
/// (`cargo xtask collide-accuracy` draws both).
#[test]
fn committed_collide_accuracy_plots_are_current() -> anyhow::Result<()> {
    let json = std::fs::read_to_string(root().join("results/collide_accuracy.json"))?;
    let study: CollideAccuracy = serde_json::from_str(&json)?;
    let out = scratch("collide-plots");
    for drawn in study.write_plots(&out)? {
        let name = drawn.file_name().unwrap();
        let committed = std::fs::read(root().join("results").join(name));
        assert!(
            committed.is_ok_and(|c| c == std::fs::read(&drawn).unwrap()),
            "results/{} is stale: run `cargo xtask collide-accuracy`",
            name.to_string_lossy()
        );
    }
    Ok(())
}

/// The committed one-step study against moving bodies is what `cargo xtask
/// moving-accuracy` gives now, within the stated tolerance, and the docs quote its table.
#[test]
fn committed_moving_accuracy_is_current() -> anyhow::Result<()> {
    let read = |p: &str| std::fs::read_to_string(root().join(p));
    let committed: MovingAccuracy = serde_json::from_str(&read("results/moving_accuracy.json")?)?;
    let now = moving_accuracy::run(&MovingAccuracyConfig::default())?;
    assert_close(&now, &committed, "cargo xtask moving-accuracy");
    let md = read("results/moving_accuracy.md")?;
    assert_eq!(md, committed.to_markdown(), "run `cargo xtask moving-accuracy`");
    assert!(
        read("docs/results.md")?.contains(md.trim_end()),
        "run `cargo xtask moving-accuracy`"
    );
    Ok(())
}

/// Everything in a run but its wall time.
fn comparable(mut r: SceneRun) -> SceneRun {
    r.wall_time = 0.0;
    r
}

/// The committed leakage study is what `cargo xtask leakage` gives now: its config is the
/// default, each scene's runs at its first step from 1e-2 s on reproduce (all but their
/// wall time), and the docs quote the committed table.
#[test]
fn committed_leakage_study_is_current() -> anyhow::Result<()> {
    let read = |p: &str| std::fs::read_to_string(root().join(p));
    let committed: LeakageStudy = serde_json::from_str(&read("results/leakage.json")?)?;
    assert_eq!(
        committed.config,
        LeakageConfig::default(),
        "run `cargo xtask leakage`"
    );
    for scene in &committed.scenes {
        let loaded = LoadedScene::load(&scenes_dir().join(&scene.file))?;
        let ladder = &LeakageConfig::default().scenes;
        let steps = &ladder
            .iter()
            .find(|l| l.file == scene.file)
            .expect("a default scene")
            .steps;
        let dt = *steps
            .iter()
            .find(|&&dt| dt >= 1e-2 * (1.0 - 1e-9))
            .expect("each ladder reaches 1e-2 s");
        for &mode in &committed.config.modes {
            let then = scene.run(dt, mode).expect("the run of a step of the ladder");
            let now = run_scene(&loaded, dt, mode, None, 1)?;
            assert_close(&comparable(now), &comparable(then.clone()), "cargo xtask leakage");
        }
    }
    let md = read("results/leakage.md")?;
    assert_eq!(md, committed.to_markdown(), "run `cargo xtask leakage`");
    assert!(
        read("docs/results.md")?.contains(md.trim_end()),
        "run `cargo xtask leakage`"
    );
    Ok(())
}

/// The committed stability-modes study is what `cargo xtask stability-modes` gives now:
/// its config is the default, the baseline's runs at each solver's limit reproduce, and
/// the docs quote the committed table.
#[test]
fn committed_stability_modes_study_is_current() -> anyhow::Result<()> {
    let read = |p: &str| std::fs::read_to_string(root().join(p));
    let json: serde_json::Value = serde_json::from_str(&read("results/stability_modes.json")?)?;
    let config = StabilityModesConfig::default();
    assert_eq!(
        json["config"],
        serde_json::to_value(&config)?,
        "run `cargo xtask stability-modes`"
    );
    let runs: Vec<ModeRun> = serde_json::from_value(json["runs"].clone())?;
    let limits: Vec<ModeLimit> = serde_json::from_value(json["limits"].clone())?;
    let mode = Mode::Penetration;
    for solver in &config.dam_break.solvers {
        let limit = limits
            .iter()
            .find(|l| l.solver == solver.name() && l.mode == mode)
            .and_then(|l| l.limit)
            .expect("a stable step");
        let then = runs
            .iter()
            .find(|m| m.mode == mode && m.run.solver == solver.name() && m.run.dt == limit)
            .unwrap();
        let now = stability::run_one_with_mode(&config.dam_break, *solver, mode, limit)?;
        assert_close(&now, &then.run, "cargo xtask stability-modes");
    }
    let md = read("results/stability_modes.md")?;
    assert!(
        read("docs/results.md")?.contains(md.trim_end()),
        "run `cargo xtask stability-modes`"
    );
    Ok(())
}

/// The buoyancy study's quick size: the bodies move with the fluid, nothing leaks, the
/// sphere never sinks into the floor, and where each should settle is Archimedes'.
#[test]
fn buoyancy_quick_moves_the_bodies_without_leaks() -> anyhow::Result<()> {
    let out = quick_study("buoyancy", "buoyancy")?;
    let study: BuoyancyStudy = serde_json::from_str(&std::fs::read_to_string(out.join("buoyancy.json"))?)?;
    assert_eq!(study.scenes.len(), 2);
    let (boxed, sphere) = (&study.scenes[0], &study.scenes[1]);
    match boxed.settles {
        Settles::Draft(d) => assert!((d - 0.06).abs() < 1e-12, "{d}"),
        other => panic!("the half-density box floats: {other:?}"),
    }
    assert!((boxed.density_ratio - 0.5).abs() < 1e-12);
    assert_eq!(sphere.settles, Settles::Floor(0.0));
    for sc in &study.scenes {
        for r in &sc.runs {
            assert!(r.completed && r.leaked == 0, "{}: {r:?}", sc.file);
            assert!(r.deepest_contact < 0.1 * sc.spacing, "{}: {r:?}", sc.file);
            // Both were let go above the water and have gone down into it.
            assert!(r.bottom < 0.2 && r.draft > 0.0, "{}: {r:?}", sc.file);
        }
    }
    let md = std::fs::read_to_string(out.join("buoyancy.md"))?;
    assert!(md.contains("| floating box 500 |"), "{md}");
    Ok(())
}
