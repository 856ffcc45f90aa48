//! Scenes end to end: the shipped scene files build, the pipe onto a membrane holds with
//! the predictive mode and leaks with the baseline while its basin keeps the fluid, a
//! stopped run resumes bitwise, a run that blows up writes the state it reports, and
//! `thinwall run` refuses what it cannot run.

use std::path::{Path, PathBuf};

use rstest::rstest;
use scene::run::{self, Flow, Progress, RunOptions, Summary};
use scene::spec::LoadedScene;

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .join("scenes")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("thinwall-scene-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn go(_: &Progress) -> Flow {
    Flow::Continue
}

/// The pipe scene with another collision mode.
fn pipe(mode: &str) -> LoadedScene {
    let path = scenes_dir().join("pipe_membrane.json");
    let text = std::fs::read_to_string(&path).unwrap().replace(
        r#""collision": "predictive""#,
        &format!(r#""collision": "{mode}""#),
    );
    LoadedScene::from_text(text, &path, &scenes_dir()).unwrap()
}

#[rstest]
#[case("pipe_membrane.json")]
#[case("cup.json")]
#[case("block_membrane.json")]
#[case("dam_break.json")]
#[case("plate.json")]
#[case("floating_box_250.json")]
#[case("floating_box_500.json")]
#[case("floating_box_750.json")]
#[case("rising_sphere.json")]
#[case("sinking_sphere.json")]
#[case("floating_cup.json")]
#[case("dam_break_crate.json")]
fn shipped_scenes_load_and_build(#[case] name: &str) {
    let scene = LoadedScene::load(&scenes_dir().join(name)).unwrap();
    let sim = scene.build().unwrap();
    let s = scene.scene.spacing.0;
    let blocks: usize = scene
        .scene
        .fluid
        .iter()
        .map(|b| {
            (0..3)
                .map(|a| ((b.max.0[a] - b.min.0[a]) / s + 1e-9).floor() as usize)
                .product::<usize>()
        })
        .sum();
    // A dynamic body displaces the fluid where it stands.
    assert_eq!(
        sim.fluid().len() as u64 + scene.removed_in_bodies().unwrap(),
        blocks as u64
    );
    assert!(scene.particle_estimate >= blocks as u64 && scene.particle_estimate > 0);
    assert_eq!(scene.names.len(), scene.bodies.len());
}

#[test]
fn the_membrane_holds_with_the_predictive_mode_and_the_baseline_leaks() {
    let mut leaks = Vec::new();
    for mode in ["predictive", "penetration"] {
        let out = scratch(&format!("pipe-{mode}"));
        let s = run::run(&pipe(mode), &out, RunOptions::default(), &mut go).unwrap();
        assert_eq!(s.status, "completed");
        assert!(s.emitted > 1000, "{}", s.emitted);
        assert!((s.simulated_time - 2.0).abs() < 1e-9);
        assert_eq!(s.frames, 51);
        let written: Summary =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(written.leaked_total, s.leaked_total);
        assert!(out.join("frame_00050.vtk").exists() && out.join("frames.pvd").exists());
        leaks.push(s.leaked_total);
    }
    assert_eq!(leaks[0], 0, "predictive");
    assert!(leaks[1] > 100, "the baseline tunnels at this step: {}", leaks[1]);
}

/// Everything in a summary but the wall-clock figures.
fn comparable(mut s: Summary) -> Summary {
    s.wall_time = 0.0;
    s.speed = 0.0;
    s.particle_steps_per_second = 0.0;
    s.timings = Default::default();
    s.resumed = 0;
    s
}

#[test]
fn a_stopped_run_resumes_bitwise() {
    let straight_dir = scratch("straight");
    let straight = run::run(&pipe("predictive"), &straight_dir, RunOptions::default(), &mut go).unwrap();

    let dir = scratch("stopped");
    let mut stop_at_77 = |p: &Progress| if p.steps == 77 { Flow::Stop } else { Flow::Continue };
    let stopped = run::run(&pipe("predictive"), &dir, RunOptions::default(), &mut stop_at_77).unwrap();
    assert_eq!(stopped.status, "interrupted");
    assert_eq!(stopped.steps, 77);
    let resumed = run::resume(&dir, &mut go).unwrap();
    assert_eq!(resumed.resumed, 1);
    assert_eq!(comparable(resumed), comparable(straight));
    for frame in ["frame_00050.vtk", "frame_00031.vtk", "frames.pvd"] {
        let a = std::fs::read(straight_dir.join(frame)).unwrap();
        let b = std::fs::read(dir.join(frame)).unwrap();
        assert!(a == b, "{frame} differs");
    }
}

#[test]
fn a_damaged_or_foreign_checkpoint_is_refused() {
    let dir = scratch("damaged");
    let mut stop = |p: &Progress| if p.steps == 20 { Flow::Stop } else { Flow::Continue };
    run::run(&pipe("predictive"), &dir, RunOptions::default(), &mut stop).unwrap();
    let scene = std::fs::read_to_string(dir.join("scene.json")).unwrap();
    std::fs::write(dir.join("scene.json"), scene.replace("1.5", "1.25")).unwrap();
    let e = run::resume(&dir, &mut go).unwrap_err().to_string();
    assert!(e.contains("scene changed"), "{e}");
    std::fs::write(dir.join("scene.json"), &scene).unwrap();
    let ckpt = dir.join("checkpoint.bin");
    let mut bytes = std::fs::read(&ckpt).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&ckpt, &bytes).unwrap();
    let e = run::resume(&dir, &mut go).unwrap_err().to_string();
    assert!(e.contains("checkpoint.bin") && e.contains("corrupt"), "{e}");
    let e = run::resume(&scratch("nothing-here"), &mut go)
        .unwrap_err()
        .to_string();
    assert!(e.contains("scene.json"), "{e}");
}

fn cli(args: &[&str]) -> anyhow::Result<thinwall::Outcome> {
    thinwall::run(std::iter::once("thinwall").chain(args.iter().copied()))
}

#[test]
fn thinwall_run_writes_a_run_and_refuses_to_mix_runs() {
    let out = scratch("cli");
    let scene = scenes_dir().join("pipe_membrane.json");
    let (scene, out_s) = (scene.to_str().unwrap(), out.to_str().unwrap());
    cli(&["run", scene, "--out", out_s, "--quiet"]).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["leaked_total"], 0);
    assert_eq!(summary["leaked"][0]["body"], "membrane");
    // The demo (`thinwall run` without a scene runs a copy of this one) keeps its fluid in
    // view: the basin catches what runs off the membrane.
    assert_eq!(summary["leaked"][1]["body"], "basin");
    let count = |key: &str| summary[key].as_u64().unwrap();
    let (emitted, escaped) = (count("emitted"), count("escaped"));
    assert!(emitted > 2000, "{summary}");
    assert!(
        escaped * 20 < emitted && count("particles") * 10 > emitted * 9,
        "{summary}"
    );
    let e = format!(
        "{:#}",
        cli(&["run", scene, "--out", out_s, "--quiet"]).unwrap_err()
    );
    assert!(e.contains("earlier run") && e.contains("--overwrite"), "{e}");
    cli(&["run", scene, "--out", out_s, "--quiet", "--overwrite"]).unwrap();
    let e = format!("{:#}", cli(&["run", scene, "--resume", out_s]).unwrap_err());
    assert!(e.contains("cannot be used with"), "{e}");
}

#[test]
fn thinwall_run_names_the_line_of_a_bad_scene() {
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(scenes_dir().join("pipe_membrane.json"))
        .unwrap()
        .replace(r#""spacing": 0.02"#, r#""spacing": -0.02"#);
    let bad = dir.join("bad.json");
    std::fs::write(&bad, text).unwrap();
    let out = dir.join("out");
    let e = format!(
        "{:#}",
        cli(&[
            "run",
            bad.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet"
        ])
        .unwrap_err()
    );
    assert!(e.contains("bad.json:5:") && e.contains("spacing"), "{e}");
    assert!(
        !out.join("summary.json").exists(),
        "nothing is written for a scene that does not load"
    );
    let e = format!(
        "{:#}",
        cli(&["run", "/no/such/scene.json", "--quiet"]).unwrap_err()
    );
    assert!(e.contains("/no/such/scene.json"), "{e}");
}

/// The pipe scene with a parameter the solver refuses only when the simulation is built.
fn pipe_that_fails_to_build() -> LoadedScene {
    let mut scene = pipe("predictive");
    scene.scene.solver = scene::SolverChoice::Dfsph(sph_core::DfsphParams {
        density_tolerance: -1.0,
        ..Default::default()
    });
    scene
}

#[test]
fn a_scene_refused_at_build_keeps_the_earlier_run_and_writes_nothing() {
    let dir = scratch("overwrite-refused");
    let mut stop = |p: &Progress| if p.steps == 3 { Flow::Stop } else { Flow::Continue };
    run::run(&pipe("predictive"), &dir, RunOptions::default(), &mut stop).unwrap();
    let before: Vec<_> = ["scene.json", "checkpoint.bin", "summary.json", "frame_00000.vtk"]
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .into();
    let overwrite = RunOptions { overwrite: true };
    let e = run::run(&pipe_that_fails_to_build(), &dir, overwrite, &mut go).unwrap_err();
    assert!(e.to_string().contains("density_tolerance"), "{e}");
    let after: Vec<_> = ["scene.json", "checkpoint.bin", "summary.json", "frame_00000.vtk"]
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .into();
    assert!(before == after, "the earlier run is intact");
    let fresh = scratch("refused-fresh");
    run::run(
        &pipe_that_fails_to_build(),
        &fresh,
        RunOptions::default(),
        &mut go,
    )
    .unwrap_err();
    assert!(!fresh.exists(), "a refused run leaves no directory");
}

#[rstest]
#[case::solver(
    r#"{"name": "dfsph"}"#,
    r#"{"name": "dfsph", "density_tolerance": -1}"#,
    ":4:",
    "solver.density_tolerance"
)]
#[case::grid(
    r#""max": [0.6, 1.0, 0.6]"#,
    r#""max": [600, 1.0, 600]"#,
    ":9:",
    "neighbour grid cells"
)]
#[case::nozzle(r#""radius": 0.06"#, r#""radius": 600"#, ":11:", "emitters[0].radius")]
fn thinwall_run_names_the_line_of_a_fault_found_when_building(
    #[case] from: &str,
    #[case] to: &str,
    #[case] line: &str,
    #[case] field: &str,
) {
    let dir = scratch(&format!("build-fault-{}", field.len()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(scenes_dir().join("pipe_membrane.json")).unwrap();
    assert!(text.contains(from), "{from}");
    let bad = dir.join("bad.json");
    std::fs::write(&bad, text.replacen(from, to, 1)).unwrap();
    let out = dir.join("out");
    let args = [
        "run",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    let e = format!("{:#}", cli(&args).unwrap_err());
    assert!(e.contains(&format!("bad.json{line}")) && e.contains(field), "{e}");
    assert!(!out.exists(), "nothing is written for a scene that does not load");
}

#[test]
fn a_resume_with_a_frame_missing_is_refused_by_name() {
    let dir = scratch("missing-frame");
    let mut stop = |p: &Progress| if p.steps == 20 { Flow::Stop } else { Flow::Continue };
    let stopped = run::run(&pipe("predictive"), &dir, RunOptions::default(), &mut stop).unwrap();
    let last = format!("frame_{:05}.vtk", stopped.frames - 1);
    std::fs::remove_file(dir.join(&last)).unwrap();
    let e = run::resume(&dir, &mut go).unwrap_err().to_string();
    assert!(e.contains(&last) && e.contains("missing"), "{e}");
}

#[test]
fn a_resume_after_a_mesh_changed_is_refused_by_name() {
    let dir = scratch("changed-mesh");
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["cup.json", "cup.obj"] {
        std::fs::copy(scenes_dir().join(f), dir.join(f)).unwrap();
    }
    let scene = LoadedScene::load(&dir.join("cup.json")).unwrap();
    let out = dir.join("out");
    let mut stop = |p: &Progress| if p.steps == 3 { Flow::Stop } else { Flow::Continue };
    run::run(&scene, &out, RunOptions::default(), &mut stop).unwrap();
    let mut mesh = std::fs::read_to_string(dir.join("cup.obj")).unwrap();
    mesh.push_str("# moved\n");
    std::fs::write(dir.join("cup.obj"), mesh).unwrap();
    let e = run::resume(&out, &mut go).unwrap_err().to_string();
    assert!(e.contains("cup.obj") && e.contains("changed"), "{e}");
    std::fs::remove_file(dir.join("cup.obj")).unwrap();
    let e = run::resume(&out, &mut go).unwrap_err().to_string();
    assert!(e.contains("cup.obj"), "{e}");
}

/// A block dropped onto a floor at a step too long for it, with a tight bound on the mean
/// compression: the run blows up a few steps in, between two frames of its schedule.
const DROP: &str = r#"{
  "solver": {"name": "dfsph"},
  "spacing": 0.05,
  "time_step": {"fixed": 0.02},
  "duration": 1.0,
  "domain": {"min": [-0.5, -0.1, -0.5], "max": [0.5, 1.0, 0.5]},
  "fluid": [{"min": [-0.2, 0.3, -0.2], "max": [0.2, 0.7, 0.2]}],
  "bodies": [
    {"name": "floor", "shape": {"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0]},
     "cell_size": 0.05, "restitution": 0.0, "domain": {"min": [-0.5, -0.1, -0.5], "max": [0.5, 1.0, 0.5]}}
  ],
  "limits": {"max_density_error": 0.02},
  "output": {"frame_rate": 7, "formats": ["vtk"]}
}"#;

/// A VTK frame of a run: its time (from the title), densities (kg/m³) and particle ids.
fn read_frame(path: &Path) -> (f64, Vec<f32>, Vec<u32>) {
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let time = vtk
        .title
        .split("t = ")
        .nth(1)
        .and_then(|t| t.trim_end_matches(" s").parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no time in the title {:?}", vtk.title));
    let vtkio::model::DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("not poly data");
    };
    let vtkio::model::Piece::Inline(piece) = &pieces[0] else {
        panic!("not inline");
    };
    let (mut density, mut ids) = (None, None);
    for a in &piece.data.point {
        match a {
            vtkio::model::Attribute::DataArray(d) if d.name == "density" => {
                density = d.data.clone().into_vec::<f32>();
            }
            vtkio::model::Attribute::Field { data_array, .. } => {
                ids = data_array
                    .iter()
                    .find(|f| f.name == "id")
                    .and_then(|f| f.data.clone().into_vec::<u32>());
            }
            _ => {}
        }
    }
    (time, density.unwrap(), ids.unwrap())
}

/// At 7 frames a second the failure falls between two frames of the schedule; at 50, one
/// a step, on one, whose densities must then be those the failed step measured.
#[rstest]
#[case::between_frames(7)]
#[case::on_a_frame(50)]
fn a_blown_up_run_writes_the_state_whose_density_error_it_reports(#[case] rate: u32) {
    let text = DROP.replace(r#""frame_rate": 7"#, &format!(r#""frame_rate": {rate}"#));
    let scene = LoadedScene::from_text(text, Path::new("drop.json"), Path::new(".")).unwrap();
    let dir = scratch(&format!("blown-up-{rate}"));
    let e = run::run(&scene, &dir, RunOptions::default(), &mut go).unwrap_err();
    let scene::SceneError::Sph(sph_core::SphError::BlowUp {
        step,
        time,
        particle,
        reason: sph_core::BlowUpReason::DensityError { error, .. },
        ..
    }) = e
    else {
        panic!("expected a blow-up on the density error, got {e}");
    };
    assert!(
        step > 1,
        "at step {step}: the test needs a frame before the failure"
    );
    let summary: Summary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary.status, "failed");
    // The last frame is the state the fault was found in: the failed step's start, with
    // the densities whose mean compression is the reported error.
    let (at, density, ids) = read_frame(&dir.join(format!("frame_{:05}.vtk", summary.frames - 1)));
    assert!(
        (at - time).abs() <= 1e-12 * time,
        "frame at {at} s, blow-up at {time} s"
    );
    let rho0 = scene.scene.rest_density.0;
    let mean = density
        .iter()
        .map(|&d| ((f64::from(d) - rho0) / rho0).max(0.0))
        .sum::<f64>()
        / density.len() as f64;
    assert!(
        (mean - error).abs() < 1e-6,
        "the frame's mean compression {mean} against the reported {error}"
    );
    assert!(
        ids.contains(&particle),
        "the named particle {particle} is in the frame"
    );
    // The frame before it is the schedule's last: a frame holds the densities of its own
    // positions, so one at the failure's time is the failure's state. The checkpoint stays
    // at it, so a resume steps into the same failure.
    let before = read_frame(&dir.join(format!("frame_{:05}.vtk", summary.frames - 2)));
    if rate == 50 {
        assert_eq!(before, (at, density.clone(), ids));
    } else {
        assert!(before.0 < time, "{} s", before.0);
    }
    let pvd = std::fs::read_to_string(dir.join("frames.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), summary.frames);
    let again = run::resume(&dir, &mut go).unwrap_err().to_string();
    assert!(again.contains(&format!("step {step}")), "{again}");
    let (at_again, density_again, _) = read_frame(&dir.join(format!("frame_{:05}.vtk", summary.frames - 1)));
    assert_eq!((at_again, density_again), (at, density));
}

/// A run that fails on its first step still reports the time it spent: the clock runs
/// from the start of the steps, not only between frames.
#[test]
fn a_run_failing_at_its_first_step_reports_its_wall_time() {
    let text = DROP.replace(r#""max_density_error": 0.02"#, r#""max_speed": 0.01"#);
    let scene = LoadedScene::from_text(text, Path::new("drop.json"), Path::new(".")).unwrap();
    let dir = scratch("first-step-fails");
    let e = run::run(&scene, &dir, RunOptions::default(), &mut go).unwrap_err();
    assert!(
        matches!(
            e,
            scene::SceneError::Sph(sph_core::SphError::BlowUp { step: 0, .. })
        ),
        "expected a blow-up at the first step, got {e}"
    );
    let summary: Summary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!((summary.status.as_str(), summary.steps), ("failed", 0));
    assert!(summary.wall_time > 0.0, "wall time {} s", summary.wall_time);
}
