//! Thinwall's integration tests: one binary over the public APIs of every crate.

mod collide_penetration;
mod collide_predictive;
mod committed;
mod coupling;
mod interrupted;
mod parsers;
mod render;
mod scenes;
mod sdf_grid;
mod sph_core;
mod studies;
mod thinwall_cli;
mod tidy;
