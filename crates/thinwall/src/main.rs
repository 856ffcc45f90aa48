//! The `thinwall` binary: runs [`thinwall::run`] on the process arguments.

use std::process::ExitCode;

fn main() -> ExitCode {
    // On a worker of rayon's pool, so that the parallel passes of each step and of the
    // per-step bookkeeping share work among the workers directly; with the stack of a
    // main thread, since the whole tool runs there.
    if let Err(e) = rayon::ThreadPoolBuilder::new().stack_size(8 << 20).build_global() {
        eprintln!("thinwall: {e}; running on rayon's default pool");
    }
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
