//! Generators that fill a grid: exact sampling of analytic shapes, and triangle meshes by
//! an exact narrow band followed by fast sweeping.

mod analytic;

pub use analytic::sample_shape;
