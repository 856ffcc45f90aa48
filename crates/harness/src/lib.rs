//! Thinwall's studies: the error-against-time-step tables of the paper's evaluation and
//! the studies beyond it, composed from the library crates and the `scene` crate.
//!
//! Each study has a configuration (with a quick variant that the tests run), a run that
//! returns its rows, and writers for its JSON and Markdown; `thinwall` and `cargo xtask`
//! run them by name. Scenes, bodies, runs and file output live in `scene`; this crate adds
//! the studies, their reference geometry, tables and SVG plots.
//!
//! ```
//! // The paper's Table 1, as `cargo xtask table1` writes it.
//! let table = harness::table1::run(&harness::table1::Setup::default())?;
//! assert!(table.rows.iter().all(|r| r.error_predictive <= 1e-9));
//! # Ok::<(), harness::HarnessError>(())
//! ```

pub mod collide_accuracy;
pub mod error;
pub mod moving_accuracy;
pub mod plot;
pub mod reference;
pub mod sdf_accuracy;
pub mod stability;
pub mod studies;
pub mod study;
pub mod table;
pub mod table1;

pub use error::{HarnessError, Result};
