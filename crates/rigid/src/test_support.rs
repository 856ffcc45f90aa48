//! Bodies and poses drawn from a seeded generator, shared by the unit tests.

use collide_core::{Pose, rotation_vector};
use rand::Rng;
use sdf_grid::math::na::Isometry3;
use sdf_grid::math::{Point, Real, Vector};
use sdf_grid::{RigidMass, Shape, mass};

/// A vector with components drawn uniformly from `(-scale, scale)`.
pub(crate) fn random_vector(rng: &mut impl Rng, scale: Real) -> Vector {
    Vector::from_fn(|_, _| rng.random_range(-scale..scale))
}

/// A pose with a random rotation and a translation within a metre.
pub(crate) fn random_pose(rng: &mut impl Rng) -> Pose {
    Pose::new(rotation_vector(&random_vector(rng, 3.0)), random_vector(rng, 1.0))
}

/// A solid box of 1000 kg/m³ with edges `edges` (m), turned and moved off the body
/// frame's origin by `placement`, so that its inertia tensor is full and its centre of
/// mass is not the origin.
pub(crate) fn placed_box(edges: Vector, placement: &Isometry3<Real>) -> RigidMass {
    let half = edges * 0.5;
    let shape = Shape::Cuboid {
        min: Point::from(-half),
        max: Point::from(half),
    };
    mass::solid_from_shape(&shape)
        .unwrap()
        .transformed(placement)
        .with_density(1000.0)
        .unwrap()
}

/// A box with three distinct random edges (0.05 to 0.5 m), randomly placed.
pub(crate) fn asymmetric_box(rng: &mut impl Rng) -> RigidMass {
    let edges = Vector::new(
        rng.random_range(0.05..0.15),
        rng.random_range(0.2..0.3),
        rng.random_range(0.35..0.5),
    );
    let turn = rotation_vector(&random_vector(rng, 3.0));
    placed_box(
        edges,
        &Isometry3::from_parts(random_vector(rng, 0.5).into(), turn),
    )
}
