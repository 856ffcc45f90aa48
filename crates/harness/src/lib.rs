//! Thinwall's studies and file formats, composed from the library crates.
//!
//! This is the only library crate that touches the file system: it loads meshes and grid
//! caches by path, writes results atomically (a temporary file renamed into place, so a
//! reader never sees half a table), and runs the studies whose tables the documentation
//! quotes. The command-line tool and `cargo xtask` call into it; the crates below it stay
//! free of I/O and configuration.
//!
//! ```
//! use std::path::Path;
//! use harness::body::{build_body, parse_body};
//!
//! // A container: solid outside a sphere of radius 0.5 m, on a 2 cm grid.
//! let text = r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}, "invert": true}"#;
//! let desc = parse_body(text, Path::new("cup.json"))?;
//! let body = build_body(desc, Path::new("."), Path::new("cup.json"))?;
//! assert!((body.grid.distance(&[0.0, 0.0, 0.0].into()) - 0.5).abs() < 1e-12);
//!
//! // The paper's Table 1, as `cargo xtask table1` writes it.
//! let table = harness::table1::run(&harness::table1::Setup::default())?;
//! assert!(table.rows.iter().all(|r| r.error_predictive <= 1e-9));
//! # Ok::<(), harness::HarnessError>(())
//! ```

pub mod body;
pub mod checkpoint;
pub mod collide_accuracy;
pub mod dam_break;
pub mod error;
pub mod frames;
pub mod io;
pub mod leaks;
pub mod locate;
pub mod plot;
pub mod probe;
pub mod reference;
pub mod run;
pub mod scene;
pub mod sdf_accuracy;
pub mod stability;
pub mod studies;
pub mod table;
pub mod table1;
pub mod walls;

pub use error::{HarnessError, Result};
