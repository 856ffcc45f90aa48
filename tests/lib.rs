//! Thinwall's integration tests: one binary over the public APIs of every crate.

mod reference;
mod sdf_grid;
