//! Signed and unsigned distance fields on regular grids, for collision against particles.
//!
//! A [`SdfGrid`] stores one distance per node of a regular grid (cell size `h` in metres,
//! x-fastest layout). Queries ([`query`]) interpolate trilinearly, so a field that is
//! linear in space, such as the distance to a plane, is reproduced exactly up to rounding;
//! they never return NaN for finite points outside the grid. Generators ([`generate`])
//! fill a grid from an analytic [`Shape`] by exact sampling, or from a triangle mesh by an
//! exact narrow band around the surface followed by the fast sweeping method for the rest.
//! [`mass`] gives a body's volume, centroid and inertia from its mesh, shape or grid.
//!
//! The crate knows nothing about particles or time steps, and it opens no files: mesh and
//! cache codecs read from and write to any `std::io` stream.
//!
//! ```
//! use sdf_grid::{GridSpec, Shape, generate::sample_shape, math::{Aabb, Point}};
//!
//! let sphere = Shape::Sphere { center: Point::origin(), radius: 1.0 };
//! let spec = GridSpec::covering(&Aabb::new(Point::new(-2.0, -2.0, -2.0), Point::new(2.0, 2.0, 2.0)), 0.1)?;
//! let grid = sample_shape(&sphere, spec)?;
//! let d = grid.distance_and_gradient(&Point::new(1.5, 0.0, 0.0));
//! assert!((d.distance - 0.5).abs() < 1e-2);
//! assert!((d.gradient.x - 1.0).abs() < 1e-2);
//! # Ok::<(), sdf_grid::SdfError>(())
//! ```

pub mod cache;
pub mod error;
pub mod generate;
pub mod geometry;
pub mod grid;
pub mod mass;
pub mod math;
pub mod mesh;
pub mod query;
pub mod shape;

pub use error::{Result, SdfError};
pub use geometry::{Geometry, Side, Surface};
pub use grid::{DEFAULT_MEMORY_LIMIT, FieldKind, GridSpec, SdfGrid};
pub use mass::{MassProperties, PrincipalInertia, RigidMass};
pub use mesh::{MeshReport, TriMesh};
pub use query::DistanceGradient;
pub use shape::Shape;
