//! The `thinwall` binary: runs [`thinwall::run`] on the process arguments.

use std::process::ExitCode;

fn main() -> ExitCode {
    match thinwall::run(std::env::args_os()) {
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
