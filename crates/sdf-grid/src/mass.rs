//! Mass properties of a body's geometry: its volume, centroid and inertia tensor per unit
//! density, and those scaled to a density or a total mass.
//!
//! Data lives here ([`MassProperties`], [`RigidMass`], [`PrincipalInertia`]); the routes
//! that compute it live in one file each:
//!
//! - [`solid_from_mesh`]: a closed triangle mesh, exactly, by the divergence theorem;
//! - [`solid_from_shape`]: an analytic shape, in closed form;
//! - [`solid_from_grid`]: the solid cells of a signed grid, for a body known only by its
//!   field (accuracy in that function's documentation);
//! - [`shell_from_mesh`]: a shell of given thickness over any mesh, from its area, for a
//!   body whose mass is areal (a cup wall, a membrane).
//!
//! Everything is in the frame of the geometry (the body frame of a moving body), in metres.
//! Per unit density, volume is in m³ and the inertia tensor in m⁵ (kg m² per kg/m³).
//!
//! ```
//! use sdf_grid::{TriMesh, mass, math::Point};
//!
//! let ball = TriMesh::icosphere(Point::new(0.0, 0.0, 1.0), 0.1, 5)?;
//! let steel = mass::solid_from_mesh(&ball)?.with_density(7850.0)?;
//! // 4/3 pi r³ rho = 32.88 kg, less what the polyhedron cuts off (0.05%).
//! assert!((steel.mass - 32.88).abs() < 0.05);
//! assert!((steel.center_of_mass.z - 1.0).abs() < 1e-12);
//! # Ok::<(), sdf_grid::SdfError>(())
//! ```

mod grid;
mod mesh;
mod shape;

pub use grid::{GridMassOptions, solid_from_grid};
pub use mesh::{shell_from_mesh, solid_from_mesh};
pub use shape::solid_from_shape;

use crate::error::{Result, SdfError};
use crate::math::{Matrix3, Point, Real, Vector, na};

/// The mass properties of a solid of unit density (1 kg/m³), frame of its geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// Volume, m³.
    pub volume: Real,
    /// Centroid, metres.
    pub center: Point,
    /// Inertia tensor about [`MassProperties::center`] for unit density, kg m² per kg/m³
    /// (m⁵): `∫ (|r|² 1 - r rᵀ) dV` with `r` measured from the centroid. Symmetric.
    pub inertia: Matrix3,
}

impl MassProperties {
    /// The body made of a material of `density` kg/m³.
    ///
    /// # Errors
    /// [`SdfError::NotPositive`] for a density that is not a positive finite number.
    pub fn with_density(&self, density: Real) -> Result<RigidMass> {
        if !(density.is_finite() && density > 0.0) {
            return Err(SdfError::NotPositive {
                what: "density (kg/m^3)",
                value: density,
            });
        }
        Ok(RigidMass {
            mass: density * self.volume,
            center_of_mass: self.center,
            inertia: self.inertia * density,
        })
    }

    /// The body of uniform density whose total mass is `mass` kg.
    ///
    /// # Errors
    /// [`SdfError::NotPositive`] for a mass that is not a positive finite number.
    pub fn with_mass(&self, mass: Real) -> Result<RigidMass> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(SdfError::NotPositive {
                what: "mass (kg)",
                value: mass,
            });
        }
        Ok(RigidMass {
            mass,
            center_of_mass: self.center,
            inertia: self.inertia * (mass / self.volume),
        })
    }

    /// The same solid moved by `pose` (a rotation `R` then a translation): the centroid
    /// moves with it and the inertia turns to `R I Rᵀ`.
    pub fn transformed(&self, pose: &na::Isometry3<Real>) -> Self {
        let r = pose.rotation.to_rotation_matrix();
        Self {
            volume: self.volume,
            center: pose * self.center,
            inertia: symmetric(r.matrix() * self.inertia * r.matrix().transpose()),
        }
    }

    /// Principal moments (m⁵, per unit density) and axes of the inertia about the
    /// centroid.
    pub fn principal(&self) -> PrincipalInertia {
        PrincipalInertia::of(&self.inertia)
    }
}

/// A rigid body's mass, centre of mass and inertia, frame of its geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidMass {
    /// Mass, kg.
    pub mass: Real,
    /// Centre of mass, metres.
    pub center_of_mass: Point,
    /// Inertia tensor about [`RigidMass::center_of_mass`], kg m². Symmetric.
    pub inertia: Matrix3,
}

impl RigidMass {
    /// Principal moments (kg m²) and axes of the inertia about the centre of mass.
    pub fn principal(&self) -> PrincipalInertia {
        PrincipalInertia::of(&self.inertia)
    }
}

/// An inertia tensor in its eigenbasis: `inertia = axes · diag(moments) · axesᵀ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrincipalInertia {
    /// Principal moments in ascending order, in the unit of the tensor they came from.
    pub moments: Vector,
    /// Rotation from the principal frame to the frame of the geometry: column `i` is the
    /// unit axis of `moments[i]`. Right-handed; each axis's sign is arbitrary, and so is
    /// the choice among equal moments.
    pub axes: na::Rotation3<Real>,
}

impl PrincipalInertia {
    fn of(inertia: &Matrix3) -> Self {
        let eigen = na::SymmetricEigen::new(*inertia);
        let mut order = [0, 1, 2];
        order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
        let moments = Vector::from_fn(|i, _| eigen.eigenvalues[order[i]]);
        let mut axes = Matrix3::from_columns(&order.map(|i| eigen.eigenvectors.column(i).into_owned()));
        // The eigenvectors are orthonormal but may form a left-handed set.
        if axes.determinant() < 0.0 {
            axes.column_mut(2).neg_mut();
        }
        Self {
            moments,
            axes: na::Rotation3::from_matrix_unchecked(axes),
        }
    }
}

/// Raw moments of a solid about a reference point: `∫ dV` (m³), `∫ r dV` (m⁴) and
/// `∫ r rᵀ dV` (m⁵), with `r` measured from that point. Every route sums these about a
/// point near the body, so that the centring at the end cancels little.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Moments {
    volume: Real,
    first: Vector,
    second: Matrix3,
}

impl Moments {
    const ZERO: Self = Self {
        volume: 0.0,
        first: Vector::new(0.0, 0.0, 0.0),
        second: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// An axis-aligned cube of edge `edge` metres centred at `center` (relative to the
    /// reference point).
    fn cube(center: &Vector, edge: Real) -> Self {
        let volume = edge * edge * edge;
        Self {
            volume,
            first: center * volume,
            second: (center * center.transpose() + Matrix3::from_diagonal_element(edge * edge / 12.0))
                * volume,
        }
    }

    fn add(&mut self, other: &Self) {
        self.volume += other.volume;
        self.first += other.first;
        self.second += other.second;
    }

    fn scaled(&self, k: Real) -> Self {
        Self {
            volume: self.volume * k,
            first: self.first * k,
            second: self.second * k,
        }
    }

    /// The mass properties, given the reference point the moments were taken about and a
    /// volume already known to be positive.
    fn into_properties(self, reference: &Point) -> MassProperties {
        let offset = self.first / self.volume;
        let covariance = self.second - offset * self.first.transpose();
        let inertia = Matrix3::from_diagonal_element(covariance.trace()) - covariance;
        MassProperties {
            volume: self.volume,
            center: reference + offset,
            inertia: symmetric(inertia),
        }
    }
}

/// The symmetric part of `m`, removing the rounding that breaks the symmetry of a sum.
fn symmetric(m: Matrix3) -> Matrix3 {
    (m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::sample_shape;
    use crate::grid::GridSpec;
    use crate::mesh::TriMesh;
    use crate::shape::Shape;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rstest::rstest;
    use std::f64::consts::PI;

    /// Relative gaps of `got` from `want`: volume, centre (over the cube root of the
    /// volume) and inertia (Frobenius norm).
    fn gaps(got: &MassProperties, want: &MassProperties) -> [Real; 3] {
        [
            (got.volume - want.volume).abs() / want.volume,
            (got.center - want.center).norm() / want.volume.cbrt(),
            (got.inertia - want.inertia).norm() / want.inertia.norm(),
        ]
    }

    fn assert_close(got: &MassProperties, want: &MassProperties, tolerance: Real) {
        let g = gaps(got, want);
        assert!(
            g.iter().all(|&e| e <= tolerance),
            "gaps (volume, centre, inertia) {g:?} over {tolerance}\ngot {got:?}\nwant {want:?}"
        );
    }

    fn rotation(axis: Vector, angle: Real) -> na::UnitQuaternion<Real> {
        na::UnitQuaternion::from_axis_angle(&na::Unit::new_normalize(axis), angle)
    }

    /// A mesh with every vertex mapped by `f` (which must keep the winding outward).
    fn mapped(mesh: &TriMesh, f: impl Fn(&Point) -> Point) -> TriMesh {
        TriMesh::new(mesh.vertices().iter().map(f).collect(), mesh.triangles().to_vec()).unwrap()
    }

    /// A box of half extents `half` about the origin, turned by `rotation` and moved to
    /// `center`.
    fn box_mesh(center: Point, half: Vector, rotation: na::UnitQuaternion<Real>) -> TriMesh {
        mapped(&crate::mesh::tests::cube(), |p| {
            center + rotation * (p.coords * 2.0 - Vector::repeat(1.0)).component_mul(&half)
        })
    }

    /// A closed cylinder from `a` to `b` with `segments` sides, vertices on the true surface.
    fn cylinder_mesh(a: Point, b: Point, radius: Real, segments: u32) -> TriMesh {
        let u = (b - a).normalize();
        let e1 = u
            .cross(&Vector::x())
            .try_normalize(1e-6)
            .unwrap_or_else(|| u.cross(&Vector::y()).normalize());
        let e2 = u.cross(&e1);
        let mut v = vec![a, b];
        for s in 0..segments {
            let phi = 2.0 * PI * s as Real / segments as Real;
            let r = (e1 * phi.cos() + e2 * phi.sin()) * radius;
            v.extend([a + r, b + r]);
        }
        let ring = |s: u32, top: u32| 2 + 2 * (s % segments) + top;
        let mut t = Vec::new();
        for s in 0..segments {
            let (a0, b0, a1, b1) = (ring(s, 0), ring(s, 1), ring(s + 1, 0), ring(s + 1, 1));
            // Counter-clockwise about u, so these face outwards.
            t.extend([[a0, a1, b1], [a0, b1, b0], [0, a1, a0], [1, b0, b1]]);
        }
        TriMesh::new(v, t).unwrap()
    }

    /// The solids with a closed form, and for some a mesh of them.
    #[derive(Clone, Copy, Debug)]
    enum Body {
        Cuboid,
        OrientedBox,
        Sphere,
        Cylinder,
        Capsule,
        Torus,
    }

    impl Body {
        fn shape(self) -> Shape {
            let tilt = rotation(Vector::new(1.0, 2.0, 0.5), 0.7);
            match self {
                Body::Cuboid => Shape::Cuboid {
                    min: Point::new(0.13, -0.21, 0.32),
                    max: Point::new(1.07, 0.44, 0.61),
                },
                Body::OrientedBox => Shape::OrientedBox {
                    center: Point::new(0.2, -0.1, 0.05),
                    half_extents: Vector::new(0.5, 0.3, 0.2),
                    rotation: tilt,
                },
                Body::Sphere => Shape::Sphere {
                    center: Point::new(0.21, -0.13, 0.34),
                    radius: 0.5,
                },
                Body::Cylinder => Shape::Cylinder {
                    a: Point::new(-0.3, -0.2, -0.25),
                    b: Point::new(0.4, 0.3, 0.35),
                    radius: 0.3,
                },
                Body::Capsule => Shape::Capsule {
                    a: Point::new(-0.4, 0.1, -0.2),
                    b: Point::new(0.3, -0.2, 0.3),
                    radius: 0.25,
                },
                Body::Torus => Shape::Torus {
                    center: Point::new(0.1, 0.2, -0.1),
                    axis: Vector::new(0.3, -0.5, 1.0),
                    major_radius: 0.6,
                    minor_radius: 0.2,
                },
            }
        }

        fn mesh(self) -> TriMesh {
            match self.shape() {
                Shape::Cuboid { min, max } => box_mesh(
                    na::center(&min, &max),
                    (max - min) * 0.5,
                    na::UnitQuaternion::identity(),
                ),
                Shape::OrientedBox {
                    center,
                    half_extents,
                    rotation,
                } => box_mesh(center, half_extents, rotation),
                Shape::Sphere { center, radius } => TriMesh::icosphere(center, radius, 6).unwrap(),
                Shape::Cylinder { a, b, radius } => cylinder_mesh(a, b, radius, 512),
                other => unreachable!("no mesh of {other:?} in these tests"),
            }
        }
    }

    #[rstest]
    #[case::cuboid(Body::Cuboid, 1e-12)]
    #[case::oriented_box(Body::OrientedBox, 1e-12)]
    #[case::sphere(Body::Sphere, 3e-4)]
    #[case::cylinder(Body::Cylinder, 5e-5)]
    fn the_mesh_route_meets_the_closed_form(#[case] body: Body, #[case] tolerance: Real) {
        let exact = solid_from_shape(&body.shape()).unwrap();
        let got = solid_from_mesh(&body.mesh()).unwrap();
        assert_close(&got, &exact, tolerance);
    }

    #[rstest]
    #[case::cuboid(Body::Cuboid, 0.02, 5e-3)]
    #[case::oriented_box(Body::OrientedBox, 0.02, 6e-3)]
    #[case::sphere(Body::Sphere, 0.025, 3e-3)]
    #[case::cylinder(Body::Cylinder, 0.02, 4e-3)]
    #[case::capsule(Body::Capsule, 0.02, 4e-3)]
    #[case::torus(Body::Torus, 0.02, 3e-3)]
    fn the_grid_route_meets_the_closed_form(#[case] body: Body, #[case] h: Real, #[case] tolerance: Real) {
        let shape = body.shape();
        let spec = GridSpec::covering(&shape.bounds().unwrap().expanded(2.0 * h), h).unwrap();
        let grid = sample_shape(&shape, spec).unwrap();
        let got = solid_from_grid(&grid, &GridMassOptions::default()).unwrap();
        assert_close(&got, &solid_from_shape(&shape).unwrap(), tolerance);
    }

    #[rstest]
    #[case(1)]
    #[case(2)]
    #[case(3)]
    fn a_moved_mesh_moves_its_mass_properties(#[case] seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |r: Real| Vector::from_fn(|_, _| rng.random_range(-r..r));
        // A sheared, stretched ball: no symmetry left to hide a wrong rotation.
        let shear = Matrix3::new(1.3, 0.4, 0.0, 0.0, 0.8, 0.3, 0.2, 0.0, 0.6);
        let lump = mapped(
            &TriMesh::icosphere(Point::from(draw(1.0)), 0.7, 2).unwrap(),
            |p| Point::from(shear * p.coords),
        );
        let pose = na::Isometry3::from_parts(
            na::Translation3::from(draw(5.0)),
            rotation(draw(1.0), rng.random_range(0.0..PI)),
        );
        let before = solid_from_mesh(&lump).unwrap();
        let after = solid_from_mesh(&mapped(&lump, |p| pose * p)).unwrap();
        assert_close(&after, &before.transformed(&pose), 1e-12);
        let (a, b) = (after.principal().moments, before.principal().moments);
        assert!((a - b).norm() <= 1e-12 * b.norm(), "{a} {b}");
    }

    #[test]
    fn principal_axes_undo_the_rotation_of_a_box() {
        let Shape::OrientedBox { rotation, .. } = Body::OrientedBox.shape() else {
            unreachable!()
        };
        let props = solid_from_shape(&Body::OrientedBox.shape()).unwrap();
        let p = props.principal();
        // Half extents 0.5, 0.3, 0.2: the long axis has the smallest moment.
        let v = props.volume;
        let want = Vector::new(
            0.6f64.powi(2) + 0.4f64.powi(2),
            1.0 + 0.4f64.powi(2),
            1.0 + 0.6f64.powi(2),
        ) * v
            / 12.0;
        assert!(
            (p.moments - want).norm() < 1e-12 * want.norm(),
            "{} {want}",
            p.moments
        );
        let r = rotation.to_rotation_matrix();
        for i in 0..3 {
            let dot = p.axes.matrix().column(i).dot(&r.matrix().column(i));
            assert!((dot.abs() - 1.0).abs() < 1e-12, "axis {i}: {dot}");
        }
        assert!((p.axes.matrix().determinant() - 1.0).abs() < 1e-12);
        let back = p.axes.matrix() * Matrix3::from_diagonal(&p.moments) * p.axes.matrix().transpose();
        assert!((back - props.inertia).norm() < 1e-12 * props.inertia.norm());
    }

    #[test]
    fn density_and_total_mass_scale_the_same_solid() {
        let cube = solid_from_mesh(&crate::mesh::tests::cube()).unwrap();
        let steel = cube.with_density(7850.0).unwrap();
        assert!((steel.mass - 7850.0).abs() < 1e-9);
        assert!((steel.center_of_mass - Point::new(0.5, 0.5, 0.5)).norm() < 1e-12);
        assert!((steel.inertia - Matrix3::from_diagonal_element(7850.0 / 6.0)).norm() < 1e-9);
        let two = cube.with_mass(2.0).unwrap();
        assert!((two.inertia - Matrix3::from_diagonal_element(2.0 / 6.0)).norm() < 1e-12);
        assert!((two.principal().moments - Vector::repeat(1.0 / 3.0)).norm() < 1e-12);
        for bad in [0.0, -1.0, Real::NAN, Real::INFINITY] {
            assert!(matches!(
                cube.with_density(bad),
                Err(SdfError::NotPositive { .. })
            ));
            assert!(matches!(cube.with_mass(bad), Err(SdfError::NotPositive { .. })));
        }
    }
}
