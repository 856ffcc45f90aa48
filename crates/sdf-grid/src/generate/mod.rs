//! Generators that fill a grid: exact sampling of analytic shapes, and triangle meshes by
//! an exact narrow band followed by fast sweeping.

mod analytic;
mod mesh;
mod sweep;

pub use analytic::sample_shape;
pub use mesh::{MeshSdfOptions, MeshSdfReport, SignMode, mesh_to_grid};
pub use sweep::{SweepOptions, SweepReport, fast_sweep};
