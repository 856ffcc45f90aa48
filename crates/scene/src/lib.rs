//! Thinwall's scenes and runs: what `thinwall run` and `thinwall collide` need, and what a
//! library user needs to run a scene of their own.
//!
//! This crate reads and writes files: body descriptions (`BODY.json`) and scene files
//! with every fault placed at its line, meshes and grid caches by path, the run driver's
//! frames (VTK, PLY), moving bodies' surfaces and poses, checkpoints and `summary.json`,
//! all written atomically (a temporary file renamed into place, so a reader never sees
//! half a file). It counts leaks from each body's true geometry. The crates below it stay
//! free of I/O and configuration; the studies live above it, in `harness`.
//!
//! ```
//! use std::path::Path;
//! use scene::body::{build_body, parse_body};
//!
//! // A container: solid outside a sphere of radius 0.5 m, on a 2 cm grid.
//! let text = r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}, "invert": true}"#;
//! let desc = parse_body(text, Path::new("cup.json"))?;
//! let body = build_body(desc, Path::new("."), Path::new("cup.json"))?;
//! assert!((body.grid.distance(&[0.0, 0.0, 0.0].into()) - 0.5).abs() < 1e-12);
//! # Ok::<(), scene::SceneError>(())
//! ```

pub mod body;
pub mod budget;
pub mod checkpoint;
pub mod dam_break;
pub mod dynamic;
pub mod error;
pub mod frames;
pub mod io;
pub mod leaks;
pub mod locate;
pub mod mode;
pub mod motion;
pub mod preview;
pub mod probe;
pub mod ranges;
pub mod readback;
pub mod run;
pub mod solver;
pub mod spec;
pub mod surface;

pub use error::{Result, SceneError};
pub use mode::Mode;
pub use solver::SolverChoice;
pub use spec::{LoadedScene, Scene};
