//! `cargo xtask`: regenerates what the documentation quotes, by running the release build
//! of the `thinwall` tool (so xtask itself stays dependency-free and compiles in seconds).

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

mod docs;

const USAGE: &str = "\
usage: cargo xtask <task>

tasks:
  STUDY [ARGS...]  run one study (`cargo xtask list` names them) into results/ and splice its
                   table into the document that quotes it, e.g. `cargo xtask table1`
  studies [STUDY...]
                   every study in turn, or only those named, with the time each took
  list             the studies: name, result stem, document, what each measures
";

/// A study as `thinwall study --list` prints it.
struct Study {
    name: String,
    stem: String,
    doc: String,
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = project_root();
    let result = match args.first().map(String::as_str) {
        Some("-h" | "--help" | "help") => {
            print!("{USAGE}");
            Ok(())
        }
        None => Err(USAGE.to_string()),
        Some("list") => thinwall(&root, &["study", "--list"]),
        Some(task) => {
            // The list below builds the release binary on a first run: say so before
            // cargo's progress starts.
            eprintln!("xtask: {task}: building the release `thinwall` where needed (minutes on a first build), then running it");
            studies_list(&root)
        }
        .and_then(|list| match task {
            "studies" => studies(&root, &list, &args[1..]),
            _ => match list.iter().find(|s| s.name == task) {
                Some(s) => study(&root, s, &args[1..]),
                None => Err(format!("unknown task `{task}`\n\n{USAGE}")),
            },
        }),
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

/// `cargo run --release -p thinwall -- ARGS` from the root. Cargo's own progress is
/// left on, so a first build (some minutes on two cores) shows what it is doing.
fn thinwall_command(root: &Path, args: &[&str]) -> Command {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut command = Command::new(cargo);
    command
        .current_dir(root)
        .args(["run", "--release", "-p", "thinwall", "--"])
        .args(args);
    command
}

/// Runs `thinwall ARGS` from the root.
fn thinwall(root: &Path, args: &[&str]) -> Result<(), String> {
    let status = thinwall_command(root, args)
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`thinwall {}` failed ({status})", args.join(" ")))
    }
}

/// The studies, from the one list that `thinwall study --list` prints. Only its output
/// is read: cargo's progress and any error go to the terminal, since this is the call
/// that builds the release binary on a first run.
fn studies_list(root: &Path) -> Result<Vec<Study>, String> {
    let output = thinwall_command(root, &["study", "--list"])
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "`thinwall study --list` failed ({}); its error is above",
            output.status
        ));
    }
    parse_list(&String::from_utf8_lossy(&output.stdout))
}

fn parse_list(text: &str) -> Result<Vec<Study>, String> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|line| match line.split('\t').collect::<Vec<_>>()[..] {
            [name, stem, doc, _about] => Ok(Study {
                name: name.into(),
                stem: stem.into(),
                doc: doc.into(),
            }),
            _ => Err(format!(
                "`thinwall study --list` printed `{line}`, expected four tab-separated fields"
            )),
        })
        .collect()
}

/// Runs `study` into `results/` and splices its Markdown into the section of its
/// document named after it.
fn study(root: &Path, study: &Study, extra: &[String]) -> Result<(), String> {
    let mut args = vec!["study", &study.name, "--out", "results"];
    args.extend(extra.iter().map(String::as_str));
    thinwall(root, &args)?;
    let md = read(&root.join(format!("results/{}.md", study.stem)))?;
    docs::write_section(&root.join(&study.doc), &study.name, &md)
}

/// Runs the studies named in `names` (every one when empty), in list order, and prints
/// how long each took.
fn studies(root: &Path, list: &[Study], names: &[String]) -> Result<(), String> {
    if let Some(bad) = names.iter().find(|n| !list.iter().any(|s| &s.name == *n)) {
        let known: Vec<&str> = list.iter().map(|s| s.name.as_str()).collect();
        return Err(format!(
            "unknown study `{bad}` (expected one of {})",
            known.join(", ")
        ));
    }
    let mut times = Vec::new();
    for s in list {
        if !names.is_empty() && !names.contains(&s.name) {
            continue;
        }
        let clock = std::time::Instant::now();
        study(root, s, &[])?;
        times.push((&s.name, clock.elapsed().as_secs_f64()));
    }
    for (name, seconds) in times {
        println!("{name}: {seconds:.1} s");
    }
    Ok(())
}

fn read(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_study_list() {
        let list = parse_list("table1\ttable1\tdocs/results.md\tthe paper's Table 1\n\n").unwrap();
        assert_eq!(list.len(), 1);
        assert_eq!(
            (list[0].name.as_str(), list[0].stem.as_str()),
            ("table1", "table1")
        );
        assert_eq!(list[0].doc, "docs/results.md");
        assert!(parse_list("table1 table1\n").is_err());
    }
}
