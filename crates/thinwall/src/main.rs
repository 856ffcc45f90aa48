//! The `thinwall` binary: runs [`thinwall::run`] on the process arguments.

use std::process::ExitCode;

fn main() -> ExitCode {
    // On a worker of rayon's pool, so that the parallel passes of each step and of the
    // per-step bookkeeping share work among the workers directly.
    let args: Vec<_> = std::env::args_os().collect();
    match rayon::scope(|_| thinwall::run(args)) {
        Ok(thinwall::Outcome::Done) => ExitCode::SUCCESS,
        Ok(thinwall::Outcome::Info(text)) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("thinwall: {e:#}");
            ExitCode::FAILURE
        }
    }
}
