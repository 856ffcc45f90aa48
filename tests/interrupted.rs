//! `thinwall run` interrupted from outside: killed with SIGKILL at seeded moments and
//! resumed, or refused its writes mid-run (a file-size limit, a read-only directory), it
//! fails by name, keeps what it wrote, and ends with the frames and summary of a run that
//! was never interrupted.
//!
//! The tool runs in a child process: this test binary started again with only the test
//! at hand, which sees [`CHILD_ARGS`] and runs the tool instead of the test.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scene::run::{self, Flow, Progress, RunOptions};

/// The tool's arguments, one a line, for a child process.
const CHILD_ARGS: &str = "THINWALL_TEST_TOOL_ARGS";

/// A pour onto a floor beside a dynamic box that the fluid pushes (its state is part of
/// every checkpoint, so the frames of a resumed run hold only if it is restored bitwise):
/// 216 particles to start with and a nozzle adding more, none of them leaving the domain,
/// so that every frame and checkpoint is larger than the one before; 100 steps, a frame
/// and a checkpoint every 4.
const SCENE: &str = r#"{
  "name": "pour",
  "solver": {"name": "dfsph"},
  "spacing": 0.04,
  "time_step": {"fixed": 0.01},
  "duration": 1.0,
  "domain": {"min": [-1, -0.3, -1], "max": [1, 0.6, 1]},
  "fluid": [{"min": [-0.12, 0.0, -0.12], "max": [0.12, 0.24, 0.12]}],
  "emitters": [{"center": [0, 0.45, 0], "direction": [0, -1, 0], "radius": 0.08, "speed": 1.0}],
  "bodies": [
    {"name": "floor", "shape": {"kind": "plane", "point": [0, -0.05, 0], "normal": [0, 1, 0]},
     "cell_size": 0.04, "domain": {"min": [-1, -0.3, -1], "max": [1, 0.6, 1]}},
    {"name": "crate", "shape": {"kind": "box", "min": [0.16, 0.0, -0.08], "max": [0.32, 0.08, 0.08]},
     "cell_size": 0.02, "friction": 0.2, "dynamic": {"density": 500, "angular_velocity": [0, 1, 0]}}
  ],
  "output": {"frame_rate": 25, "formats": ["vtk"]}
}"#;

/// When this process is a child started by [`tool`], runs the tool on the arguments it was
/// given, as the `thinwall` binary does, and exits with its status.
fn serve_as_tool() {
    let Some(args) = std::env::var_os(CHILD_ARGS) else {
        return;
    };
    let args = args.into_string().expect("UTF-8 arguments");
    let argv = std::iter::once("thinwall").chain(args.lines());
    let code = match thinwall::run(argv) {
        Ok(_) => 0,
        Err(e) => {
            eprintln!("thinwall: {e:#}");
            1
        }
    };
    std::process::exit(code);
}

/// The tool with `args`, as a child process running the test `test` of this binary;
/// `limit` sets the largest file it may write, in 512-byte blocks.
fn tool(test: &str, args: &[&str], limit: Option<u64>) -> Command {
    let exe = std::env::current_exe().unwrap();
    let mut c = match limit {
        // An ignored SIGXFSZ stays ignored across `exec`: writes past the limit then fail
        // with EFBIG, as on a full disk, instead of killing the process.
        Some(blocks) => {
            let mut c = Command::new("sh");
            c.arg("-c")
                .arg(format!("trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\""))
                .arg(exe);
            c
        }
        None => Command::new(exe),
    };
    c.args([test, "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD_ARGS, args.join("\n"))
        .stdin(Stdio::null())
        .stdout(Stdio::null());
    c
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("thinwall-interrupted-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs a child to its end; its status and what it said on stderr.
fn finish(mut c: Command) -> (ExitStatus, String) {
    let out = c.stderr(Stdio::piped()).output().unwrap();
    (out.status, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The run of [`SCENE`] that nothing interrupts, in `dir`.
fn straight_run(test: &str, dir: &Path, scene: &Path) {
    let (status, err) = finish(tool(
        test,
        &["run", path(scene), "--out", path(dir), "--quiet"],
        None,
    ));
    assert!(status.success(), "{err}");
}

/// The checkpoint's bytes, if it is there.
fn checkpoint(dir: &Path) -> Option<Vec<u8>> {
    std::fs::read(dir.join(run::CHECKPOINT_FILE)).ok()
}

/// Waits until the checkpoint in `dir` differs from `before` (or appears) or `child` has
/// exited, then a further `delay`, and kills the child if it still runs.
fn kill_after_checkpoint(mut child: Child, dir: &Path, before: Option<Vec<u8>>, delay: Duration) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().unwrap().is_none() && checkpoint(dir) == before {
        assert!(Instant::now() < deadline, "no checkpoint in a minute");
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(delay);
    // Killing a child that has exited is no fault: its run has finished.
    let _ = child.kill();
    child.wait().unwrap();
}

/// The summary without what the wall clock and the interruptions decide.
fn comparable_summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join(run::SUMMARY_FILE)).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let o = v.as_object_mut().unwrap();
    for wall in [
        "wall_time",
        "speed",
        "particle_steps_per_second",
        "timings",
        "resumed",
    ] {
        assert!(o.remove(wall).is_some(), "summary has no `{wall}`");
    }
    v
}

/// The frames (with the ParaView index and the bodies' poses) in `dir`, by name.
fn frames(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut f: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let name = p.file_name()?.to_str()?.to_string();
            let frame = (name.starts_with("frame_") && name.ends_with(".vtk"))
                || name == run::PVD_FILE
                || name == run::BODIES_FILE;
            frame.then(|| (name, std::fs::read(&p).unwrap()))
        })
        .collect();
    f.sort();
    f
}

/// `dir` ended as the uninterrupted run in `straight` did: the same frame files, bit for
/// bit, and the same summary but for the wall clock.
fn assert_same_run(dir: &Path, straight: &Path) {
    let (a, b) = (frames(dir), frames(straight));
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>(),
        "frame files"
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs from the uninterrupted run's");
    }
    let s = comparable_summary(dir);
    assert_eq!(s["status"], "completed");
    assert_eq!(s, comparable_summary(straight));
}

#[test]
fn a_run_killed_at_random_moments_resumes_bitwise() {
    const TEST: &str = "interrupted::a_run_killed_at_random_moments_resumes_bitwise";
    serve_as_tool();
    let d = scratch("killed");
    let scene = d.join("pour.json");
    std::fs::write(&scene, SCENE).unwrap();
    let straight = d.join("straight");
    let started = Instant::now();
    straight_run(TEST, &straight, &scene);
    // Kills spread over about one run's length after a checkpoint.
    let span = started.elapsed().as_micros().max(1000) as u64;
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_4b11);
    let out = d.join("out");
    let first = tool(TEST, &["run", path(&scene), "--out", path(&out), "--quiet"], None)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    kill_after_checkpoint(
        first,
        &out,
        None,
        Duration::from_micros(rng.random_range(0..span / 4)),
    );
    for _ in 0..3 {
        let before = checkpoint(&out);
        let child = tool(TEST, &["run", "--resume", path(&out), "--quiet"], None)
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        kill_after_checkpoint(
            child,
            &out,
            before,
            Duration::from_micros(rng.random_range(0..span / 4)),
        );
    }
    let (status, err) = finish(tool(TEST, &["run", "--resume", path(&out), "--quiet"], None));
    assert!(status.success(), "{err}");
    assert_same_run(&out, &straight);
    // The crate's pose at every frame, with its centre of mass: it falls onto the floor.
    let poses: Vec<run::BodyPose> = std::fs::read_to_string(out.join(run::BODIES_FILE))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(poses.len(), 26, "one pose a frame");
    let com = |p: &run::BodyPose| p.center_of_mass.expect("a dynamic body's centre of mass")[1];
    let (first, last) = (com(&poses[0]), com(poses.last().unwrap()));
    assert!(
        (first - 0.04).abs() < 1e-12 && (last - -0.01).abs() < 2e-3,
        "{first} to {last}"
    );
    // A finished run resumed again is left as it was.
    let (status, err) = finish(tool(TEST, &["run", "--resume", path(&out), "--quiet"], None));
    assert!(status.success(), "{err}");
    assert_same_run(&out, &straight);
}

#[test]
fn a_run_on_one_thread_is_bitwise_the_run_on_two() {
    const TEST: &str = "interrupted::a_run_on_one_thread_is_bitwise_the_run_on_two";
    serve_as_tool();
    let d = scratch("threads");
    let scene = d.join("pour.json");
    std::fs::write(&scene, SCENE).unwrap();
    let run_on = |threads: &str| {
        let out = d.join(format!("threads-{threads}"));
        let mut c = tool(TEST, &["run", path(&scene), "--out", path(&out), "--quiet"], None);
        c.env("RAYON_NUM_THREADS", threads);
        let (status, err) = finish(c);
        assert!(status.success(), "{err}");
        out
    };
    assert_same_run(&run_on("1"), &run_on("2"));
}

/// Every frame in `dir` parses as VTK, and its checkpoint reads; how many frames there are.
fn assert_intact(dir: &Path) -> usize {
    let names = frames(dir);
    for (name, bytes) in &names {
        if name.ends_with(".vtk") {
            vtkio::Vtk::parse_legacy_be(&bytes[..]).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }
    scene::checkpoint::read::<serde_json::Value>(&dir.join(run::CHECKPOINT_FILE)).unwrap();
    names.len()
}

#[test]
fn a_run_that_cannot_write_fails_by_name_and_resumes() {
    const TEST: &str = "interrupted::a_run_that_cannot_write_fails_by_name_and_resumes";
    serve_as_tool();
    let d = scratch("full");
    let scene = d.join("pour.json");
    std::fs::write(&scene, SCENE).unwrap();
    // The uninterrupted run, with the size of its checkpoint at every frame.
    let straight = d.join("straight");
    let loaded = scene::LoadedScene::load(&scene).unwrap();
    let mut sizes = vec![];
    let mut record = |p: &Progress| {
        if sizes.len() < p.frames {
            sizes.push(
                std::fs::metadata(straight.join(run::CHECKPOINT_FILE))
                    .unwrap()
                    .len(),
            );
        }
        Flow::Continue
    };
    run::run(&loaded, &straight, RunOptions::default(), &mut record).unwrap();
    // Room for every file up to the middle frame's checkpoint: the particles, and with
    // them the files, grow, and the disk fills up mid-run.
    let middle = sizes.len() / 2;
    let blocks = sizes[..=middle].iter().max().unwrap().div_ceil(512);
    let later = *sizes[middle..].iter().max().unwrap();
    assert!(later > blocks * 512, "the checkpoints grow: {sizes:?}");
    let out = d.join("out");
    let (status, err) = finish(tool(
        TEST,
        &["run", path(&scene), "--out", path(&out), "--quiet"],
        Some(blocks),
    ));
    assert!(!status.success(), "the run must fail");
    assert!(
        err.contains(path(&out)) && err.contains("too large") && !err.contains(".tmp"),
        "the error names the file and why: {err}"
    );
    let kept = assert_intact(&out);
    assert!(kept > middle, "the frames before the fault stay: {kept}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(run::SUMMARY_FILE)).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed", "{summary}");
    // With room again, it resumes to the uninterrupted run's end.
    let (status, err) = finish(tool(TEST, &["run", "--resume", path(&out), "--quiet"], None));
    assert!(status.success(), "{err}");
    assert_same_run(&out, &straight);
}

/// Whether a read-only directory stops this process from writing (it does not for root).
fn read_only_is_enforced(dir: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    let probe = dir.join("probe");
    std::fs::create_dir_all(&probe).unwrap();
    std::fs::set_permissions(&probe, std::fs::Permissions::from_mode(0o555)).unwrap();
    let enforced = std::fs::write(probe.join("file"), b"x").is_err();
    std::fs::set_permissions(&probe, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::remove_dir_all(&probe).unwrap();
    enforced
}

#[test]
fn a_run_whose_directory_turns_read_only_fails_by_name_and_resumes() {
    use std::os::unix::fs::PermissionsExt;
    let d = scratch("read-only");
    if !read_only_is_enforced(&d) {
        eprintln!(
            "note: read-only directories do not stop this user's writes (root); \
             a_run_that_cannot_write_fails_by_name_and_resumes covers the refused write"
        );
        return;
    }
    let load = || scene::LoadedScene::from_text(SCENE.to_string(), &d.join("pour.json"), &d).unwrap();
    let straight = d.join("straight");
    run::run(&load(), &straight, RunOptions::default(), &mut |_| Flow::Continue).unwrap();
    let out = d.join("out");
    let mode = |m: u32| std::fs::set_permissions(&out, std::fs::Permissions::from_mode(m)).unwrap();
    let mut lock_at_step_10 = |p: &Progress| {
        if p.steps == 10 {
            mode(0o555);
        }
        Flow::Continue
    };
    let e = run::run(&load(), &out, RunOptions::default(), &mut lock_at_step_10).unwrap_err();
    mode(0o755);
    let e = e.to_string();
    // The first file refused, by its own name, not a temporary's.
    assert!(
        e.contains(path(&out)) && !e.contains(".tmp"),
        "the error names the file: {e}"
    );
    assert!(assert_intact(&out) > 2);
    run::resume(&out, &mut |_| Flow::Continue).unwrap();
    assert_same_run(&out, &straight);
}
