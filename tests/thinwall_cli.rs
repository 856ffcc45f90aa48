//! The `thinwall` tool end to end, in-process: `collide` from files, its refusals, and the
//! committed Table 1 outputs being current.

use std::path::{Path, PathBuf};

use harness::table1;

use crate::committed::assert_close;

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("thinwall-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> anyhow::Result<thinwall::Outcome> {
    thinwall::run(std::iter::once("thinwall").chain(args.iter().copied()))
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

const MEMBRANE: &str = r#"{
  "shape": {"kind": "plane", "point": [0, 4, 0], "normal": [0, 1, 0]},
  "shell": true,
  "thickness": 0.02,
  "cell_size": 0.02,
  "domain": {"min": [-5, 1.5, -0.5], "max": [-1, 6.5, 0.5]}
}"#;

const PARTICLES: &str = "x,y,z,vx,vy,vz\n-4,4.1,0,5,-5,0\n-3,5,0,1,0,0\n-4,3.9,0,5,5,0\n";

/// `thinwall collide` of `input` against `body` over `dt` seconds into `output`, with the
/// error's message on failure.
fn collide(body: &Path, dt: &str, input: &Path, output: &Path) -> Result<(), String> {
    run(&[
        "collide",
        "--body",
        path(body),
        "--dt",
        dt,
        "--input",
        path(input),
        "--output",
        path(output),
    ])
    .map(|_| ())
    .map_err(|e| e.to_string())
}

fn rows(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect()
}

#[test]
fn collide_holds_a_membrane_from_both_sides() -> anyhow::Result<()> {
    let d = scratch("membrane");
    std::fs::write(d.join("body.json"), MEMBRANE)?;
    std::fs::write(d.join("in.csv"), PARTICLES)?;
    let out = d.join("out.csv");
    for (mode, holds) in [
        ("predictive", true),
        ("predictive-paper", true),
        ("penetration", false),
    ] {
        run(&[
            "collide",
            "--body",
            path(&d.join("body.json")),
            "--mode",
            mode,
            "--dt",
            "0.4",
            "--input",
            path(&d.join("in.csv")),
            "--output",
            path(&out),
        ])?;
        let text = std::fs::read_to_string(&out)?;
        assert!(text.starts_with("x,y,z,vx,vy,vz,hit\n"));
        let r = rows(&text);
        assert_eq!(r.len(), 3, "one row per input row, in order");
        // Row 2 never comes near the membrane.
        assert_eq!(r[1][..3], [-2.6, 5.0, 0.0]);
        assert_eq!(r[1][6], 0.0);
        // Row 1 falls onto it from above, row 3 rises into it from below.
        let kept = r[0][1] > 4.0 && r[2][1] < 4.0;
        assert_eq!(kept, holds, "{mode}: {r:?}");
        if mode == "predictive" {
            assert!(
                (r[0][0] + 2.0).abs() < 1e-9 && (r[0][1] - 5.94).abs() < 1e-9,
                "{r:?}"
            );
            assert_eq!(r[0][6], 1.0);
        }
    }
    Ok(())
}

/// The membrane with `motion` on line 4.
fn moving_membrane(motion: &str) -> String {
    MEMBRANE.replace(
        "\"shell\": true,\n",
        &format!("\"shell\": true,\n  \"motion\": {motion},\n"),
    )
}

#[test]
fn collide_moves_a_body_by_its_motion_over_the_step() -> anyhow::Result<()> {
    let d = scratch("moving");
    let (body, input, out) = (d.join("body.json"), d.join("in.csv"), d.join("out.csv"));
    // The membrane at y = 4 rises at 10 m/s: 1 m over the step of 0.1 s.
    std::fs::write(
        &body,
        moving_membrane(r#"{"constant": {"linear_velocity": [0, 10, 0]}}"#),
    )?;
    // At rest: just above it (swept), just below it (left behind) and above its reach.
    std::fs::write(
        &input,
        "x,y,z,vx,vy,vz\n-3,4.1,0,0,0,0\n-3,3.9,0,0,0,0\n-4,5.5,0,0,0,0\n",
    )?;
    collide(&body, "0.1", &input, &out).map_err(anyhow::Error::msg)?;
    let r = rows(&std::fs::read_to_string(&out)?);
    // Met 0.02 m (the thickness) above the membrane after 0.008 s, reflected elastically in
    // its frame (10 m/s up relative to it, 20 m/s in the world) and carried 0.92 m above
    // it by the end, where the membrane is at y = 5: world frame.
    assert!(
        (r[0][1] - 5.94).abs() < 1e-9 && (r[0][4] - 20.0).abs() < 1e-9,
        "{r:?}"
    );
    assert_eq!(r[0][6], 1.0);
    assert_eq!(r[1][..7], [-3.0, 3.9, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(r[2][..7], [-4.0, 5.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    // A motion that describes none is refused at its line and field.
    std::fs::write(
        &body,
        moving_membrane(
            r#"{"oscillation": {"translation": {"amplitude": 1, "frequency": 0, "axis": [0, 1, 0]}}}"#,
        ),
    )?;
    let e = collide(&body, "0.1", &input, &out).unwrap_err();
    assert!(
        e.contains("body.json:4:") && e.contains("motion.oscillation.translation.frequency"),
        "{e}"
    );
    Ok(())
}

#[test]
fn collide_reads_a_mesh_relative_to_the_body_file() -> anyhow::Result<()> {
    let d = scratch("mesh");
    std::fs::create_dir_all(d.join("meshes"))?;
    let ball = sdf_grid::TriMesh::icosphere(sdf_grid::math::Point::origin(), 0.5, 3)?;
    ball.write_stl(std::fs::File::create(d.join("meshes/ball.stl"))?)?;
    std::fs::write(
        d.join("body.json"),
        r#"{"shape": {"kind": "mesh", "path": "meshes/ball.stl"}, "cell_size": 0.025}"#,
    )?;
    std::fs::write(d.join("in.csv"), "x,y,z,vx,vy,vz\n0,2,0,0,-10,0\n")?;
    let (body, input, out) = (d.join("body.json"), d.join("in.csv"), d.join("out.csv"));
    run(&[
        "collide",
        "--body",
        path(&body),
        "--dt",
        "0.2",
        "--input",
        path(&input),
        "--output",
        path(&out),
    ])?;
    let r = rows(&std::fs::read_to_string(&out)?);
    // Falls 2 m, bounces off the top of the ball at y = 0.5 and rises 0.5 m: ends at 1.0.
    assert!((r[0][1] - 1.0).abs() < 0.01, "{r:?}");
    assert!(r[0][4] > 0.0 && r[0][6] == 1.0);
    Ok(())
}

#[test]
fn bad_input_names_the_file_line_and_field() -> anyhow::Result<()> {
    let d = scratch("bad");
    let body = d.join("body.json");
    let input = d.join("in.csv");
    let out = d.join("out.csv");
    std::fs::write(&input, PARTICLES)?;
    let collide = |dt: &str| {
        run(&[
            "collide",
            "--body",
            path(&body),
            "--dt",
            dt,
            "--input",
            path(&input),
            "--output",
            path(&out),
        ])
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    std::fs::write(
        &body,
        MEMBRANE.replace("\"shell\": true", "\"shell\": true, \"colour\": 3"),
    )?;
    let e = collide("0.1");
    assert!(e.contains("body.json:3:") && e.contains("colour"), "{e}");
    std::fs::write(
        &body,
        MEMBRANE.replace("\"thickness\": 0.02", "\"thickness\": -1"),
    )?;
    let e = collide("0.1");
    assert!(e.contains("body.json:4:") && e.contains("thickness"), "{e}");
    std::fs::write(&body, r#"{"shape": {"kind": "mesh", "path": "missing.obj"}}"#)?;
    let e = collide("0.1");
    assert!(e.contains("missing.obj"), "{e}");
    std::fs::write(
        &body,
        MEMBRANE.replace("0.02,\n  \"cell_size\"", "0.001,\n  \"cell_size\""),
    )?;
    let e = collide("0.1");
    assert!(
        e.contains("thickness"),
        "a shell thinner than the grid can represent: {e}"
    );
    std::fs::write(&body, MEMBRANE)?;
    assert!(collide("0").contains("dt"));
    assert!(collide("nan").contains("dt"));
    let e = collide("-1");
    assert!(e.contains("--dt must be a positive number of seconds"), "{e}");
    std::fs::write(&input, "x,y,z,vx,vy,vz\n1,2,3,4,5,6\n1,2,3,4,NaN,6\n")?;
    let e = collide("0.1");
    assert!(e.contains("in.csv:3") && e.contains("`vy`"), "{e}");
    std::fs::write(&input, "x,y,z\n1,2,3\n")?;
    assert!(collide("0.1").contains("header"));
    let e = run(&[
        "collide",
        "--body",
        path(&body),
        "--mode",
        "teleport",
        "--dt",
        "0.1",
    ])
    .map(|_| ())
    .unwrap_err();
    assert!(e.to_string().contains("teleport"), "{e}");
    assert!(!out.exists(), "nothing is written when the input is refused");
    Ok(())
}

#[test]
fn collide_refuses_an_output_directory_that_does_not_exist() -> anyhow::Result<()> {
    let d = scratch("no-out-dir");
    let (body, input) = (d.join("body.json"), d.join("in.csv"));
    std::fs::write(&body, MEMBRANE)?;
    std::fs::write(&input, PARTICLES)?;
    let out = d.join("missing").join("out.csv");
    let e = collide(&body, "0.1", &input, &out).unwrap_err();
    assert!(e.contains("missing") && e.contains("does not exist"), "{e}");
    assert!(!d.join("missing").exists(), "the directory is not created");
    Ok(())
}

#[test]
fn collide_refuses_a_row_that_cannot_be_moved() -> anyhow::Result<()> {
    let d = scratch("unmovable");
    let (body, input, out) = (d.join("body.json"), d.join("in.csv"), d.join("out.csv"));
    std::fs::write(&body, MEMBRANE)?;
    // Row 3 (line 3) moves 1e10 m/s for 1e300 s: its new position is not a number.
    std::fs::write(&input, "x,y,z,vx,vy,vz\n-3,5,0,1,0,0\n-3,5,0,1e10,0,0\n")?;
    let e = collide(&body, "1e300", &input, &out).unwrap_err();
    assert!(e.contains("in.csv:3"), "{e}");
    assert!(!out.exists(), "nothing is written");
    Ok(())
}

#[test]
fn json_faults_are_told_in_plain_words() -> anyhow::Result<()> {
    let d = scratch("json-words");
    let (body, input, out) = (d.join("body.json"), d.join("in.csv"), d.join("out.csv"));
    std::fs::write(&input, PARTICLES)?;
    let attempt = || collide(&body, "0.1", &input, &out);
    std::fs::write(&body, "[]")?;
    let e = attempt().unwrap_err();
    assert!(
        e.contains("body.json:1:1") && e.contains("expected a JSON object") && e.contains("array"),
        "{e}"
    );
    // A byte-order mark, as some editors write, is not a fault.
    std::fs::write(&body, format!("\u{feff}{MEMBRANE}"))?;
    attempt().map_err(anyhow::Error::msg)?;
    // Nor does it move the columns of a fault.
    std::fs::write(&body, "{\"shape\": 3}")?;
    let plain = attempt().unwrap_err();
    std::fs::write(&body, "\u{feff}{\"shape\": 3}")?;
    assert_eq!(attempt().unwrap_err(), plain);
    Ok(())
}

/// `results/table1.{json,csv,md}` are what `cargo xtask table1` produces now, within the
/// stated tolerance of [`crate::committed`], and `docs/results.md` quotes them.
#[test]
fn committed_table1_is_current() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let read = |p: &str| std::fs::read_to_string(root.join(p));
    let committed: table1::Table1 = serde_json::from_str(&read("results/table1.json")?)?;
    assert_close(
        &table1::run(&table1::Setup::default())?,
        &committed,
        "cargo xtask table1",
    );
    let md = read("results/table1.md")?;
    assert_eq!(md, committed.to_markdown(), "run `cargo xtask table1`");
    assert_eq!(
        read("results/table1.csv")?,
        committed.to_csv(),
        "run `cargo xtask table1`"
    );
    assert!(
        read("docs/results.md")?.contains(md.trim_end()),
        "docs/results.md is stale: run `cargo xtask table1`"
    );
    Ok(())
}

/// The accuracy studies quoted in `docs/` are what `cargo xtask sdf-accuracy` and
/// `cargo xtask collide-accuracy` produce now, within the stated tolerance.
#[test]
fn committed_studies_are_current() -> anyhow::Result<()> {
    use harness::{collide_accuracy, sdf_accuracy};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let read = |p: &str| std::fs::read_to_string(root.join(p));
    let committed: sdf_accuracy::SdfAccuracy = serde_json::from_str(&read("results/sdf_accuracy.json")?)?;
    let now = sdf_accuracy::run(&sdf_accuracy::SdfAccuracyConfig::default())?;
    assert_close(&now, &committed, "cargo xtask sdf-accuracy");
    let md = read("results/sdf_accuracy.md")?;
    assert_eq!(md, committed.to_markdown(), "run `cargo xtask sdf-accuracy`");
    assert!(
        read("docs/accuracy.md")?.contains(md.trim_end()),
        "run `cargo xtask sdf-accuracy`"
    );
    let committed: collide_accuracy::CollideAccuracy =
        serde_json::from_str(&read("results/collide_accuracy.json")?)?;
    let now = collide_accuracy::run(&collide_accuracy::CollideAccuracyConfig::default())?;
    assert_close(&now, &committed, "cargo xtask collide-accuracy");
    let md = read("results/collide_accuracy.md")?;
    assert_eq!(md, committed.to_markdown(), "run `cargo xtask collide-accuracy`");
    assert!(
        read("docs/results.md")?.contains(md.trim_end()),
        "run `cargo xtask collide-accuracy`"
    );
    Ok(())
}

/// The scene `thinwall run` runs without arguments is a copy inside the `thinwall`
/// package (so the package builds on its own) of `scenes/pipe_membrane.json`.
#[test]
fn the_built_in_scene_is_the_committed_pipe_scene() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let read = |p: &str| std::fs::read_to_string(root.join(p));
    assert_eq!(
        read("crates/thinwall/scenes/pipe_membrane.json")?,
        read("scenes/pipe_membrane.json")?,
        "copy scenes/pipe_membrane.json into crates/thinwall/scenes/"
    );
    Ok(())
}

/// Every study runs by its name from one list; a wrong name is refused with the list.
#[test]
fn studies_run_by_name_from_one_list() -> anyhow::Result<()> {
    let names: Vec<&str> = harness::study::STUDIES.iter().map(|s| s.name).collect();
    assert_eq!(
        names,
        [
            "table1",
            "sdf-accuracy",
            "collide-accuracy",
            "moving-accuracy",
            "leakage",
            "buoyancy",
            "cost-accuracy",
            "stability",
            "stability-modes"
        ]
    );
    assert_eq!(run(&["study", "--list"])?, thinwall::Outcome::Done);
    let e = run(&["study", "table-1"]).unwrap_err().to_string();
    assert!(
        e.contains("unknown study `table-1`") && e.contains("collide-accuracy"),
        "{e}"
    );
    assert!(run(&["study"]).is_err(), "a study or --list is required");
    let out = scratch("study-table1");
    run(&["study", "table1", "--out", path(&out)])?;
    for file in ["table1.json", "table1.md", "table1.csv"] {
        assert!(out.join(file).is_file(), "{file}");
    }
    Ok(())
}
