//! `cargo xtask`: regenerates what the documentation quotes, by running the release build
//! of the `thinwall` tool (so xtask itself stays dependency-free and compiles in seconds).

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

mod docs;

const USAGE: &str = "\
usage: cargo xtask <task>

tasks:
  table1         reproduce the paper's Table 1: results/table1.{json,csv,md}, docs/results.md
  sdf-accuracy   measure generated distance fields: results/sdf_accuracy.{json,md}, docs/accuracy.md
  collide-accuracy
                 error against time step per shape and mode: results/collide_accuracy.{json,md}, collide_accuracy_*.svg, docs/results.md
  stability      the largest stable step per solver: results/stability.{json,md}, docs/results.md
  leakage        leaks against time step per mode (pipe, cup): results/leakage.{json,md,svg}, docs/results.md
  cost-accuracy  wall time against accuracy per mode (pipe): results/cost_accuracy.{json,md,svg}, docs/results.md
  stability-modes
                 the largest stable step per solver and mode: results/stability_modes.{json,md}, docs/results.md
  studies [NAME...]
                 every study behind \"fast and accurate\" (collide-accuracy, leakage, cost-accuracy,
                 stability, stability-modes), or only those named
";

/// The studies `cargo xtask studies` runs, in order: (task, results stem).
const STUDIES: [(&str, &str); 5] = [
    ("collide-accuracy", "collide_accuracy"),
    ("leakage", "leakage"),
    ("cost-accuracy", "cost_accuracy"),
    ("stability", "stability"),
    ("stability-modes", "stability_modes"),
];

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = project_root();
    let result = match args.first().map(String::as_str) {
        Some("table1") => table1(&root, &args[1..]),
        Some("sdf-accuracy") => study(
            &root,
            "sdf-accuracy",
            "sdf_accuracy",
            "docs/accuracy.md",
            &args[1..],
        ),
        Some("studies") => studies(&root, &args[1..]),
        Some(task) if STUDIES.iter().any(|(t, _)| *t == task) => {
            let stem = STUDIES.iter().find(|(t, _)| *t == task).map_or(task, |(_, s)| *s);
            study(&root, task, stem, "docs/results.md", &args[1..])
        }
        Some("-h" | "--help" | "help") => {
            print!("{USAGE}");
            Ok(())
        }
        Some(other) => Err(format!("unknown task `{other}`\n\n{USAGE}")),
        None => Err(USAGE.to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The workspace root: the parent of this crate's manifest directory.
fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace root")
        .to_path_buf()
}

/// Runs `cargo run --release -p thinwall -- ARGS` from the root.
fn thinwall(root: &Path, args: &[&str]) -> Result<(), String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(root)
        .args(["run", "--release", "--quiet", "-p", "thinwall", "--"])
        .args(args)
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`thinwall {}` failed ({status})", args.join(" ")))
    }
}

fn table1(root: &Path, extra: &[String]) -> Result<(), String> {
    let mut args = vec!["table1", "--out", "results"];
    args.extend(extra.iter().map(String::as_str));
    thinwall(root, &args)?;
    let md = read(&root.join("results/table1.md"))?;
    docs::write_section(&root.join("docs/results.md"), "table1", &md)
}

/// Runs the study `command` of `thinwall`, which writes `results/{stem}.md`, and splices
/// that into the section named `command` of `doc`.
fn study(root: &Path, command: &str, stem: &str, doc: &str, extra: &[String]) -> Result<(), String> {
    let mut args = vec![command, "--out", "results"];
    args.extend(extra.iter().map(String::as_str));
    thinwall(root, &args)?;
    let md = read(&root.join(format!("results/{stem}.md")))?;
    docs::write_section(&root.join(doc), command, &md)
}

/// Runs the studies named in `names` (every one of [`STUDIES`] when empty), each into
/// `results/` and its section of `docs/results.md`, and prints how long each took.
fn studies(root: &Path, names: &[String]) -> Result<(), String> {
    if let Some(bad) = names.iter().find(|n| !STUDIES.iter().any(|(t, _)| t == n)) {
        let known: Vec<&str> = STUDIES.iter().map(|(t, _)| *t).collect();
        return Err(format!(
            "unknown study `{bad}` (expected one of {})",
            known.join(", ")
        ));
    }
    let mut times = Vec::new();
    for (task, stem) in STUDIES {
        if !names.is_empty() && !names.iter().any(|n| n == task) {
            continue;
        }
        let clock = std::time::Instant::now();
        study(root, task, stem, "docs/results.md", &[])?;
        times.push((task, clock.elapsed().as_secs_f64()));
    }
    for (task, seconds) in times {
        println!("{task}: {seconds:.1} s");
    }
    Ok(())
}

fn read(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))
}
