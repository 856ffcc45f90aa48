//! Thinwall's studies and file formats, composed from the library crates.
//!
//! This is the only library crate that touches the file system: it loads meshes and grid
//! caches by path, writes results atomically (a temporary file renamed into place, so a
//! reader never sees half a table), and runs the studies whose tables the documentation
//! quotes. The command-line tool and `cargo xtask` call into it; the crates below it stay
//! free of I/O and configuration.

pub mod body;
pub mod collide_accuracy;
pub mod error;
pub mod io;
pub mod probe;
pub mod reference;
pub mod sdf_accuracy;
pub mod table;
pub mod table1;

pub use error::{HarnessError, Result};
