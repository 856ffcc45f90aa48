//! Mass properties of the analytic shapes in closed form.

use std::f64::consts::PI;

use super::{MassProperties, symmetric};
use crate::error::{Result, SdfError};
use crate::math::{Matrix3, Point, Real, Vector, na};
use crate::shape::Shape;

/// The mass properties of a bounded analytic shape of unit density, exactly (to rounding).
///
/// Sphere, box (axis-aligned or oriented), cylinder, capsule (a cylinder capped by two
/// hemispheres) and torus.
///
/// # Errors
/// [`SdfError::InvalidShape`] for parameters that [`Shape::validate`] refuses;
/// [`SdfError::NoVolume`] for a flat box (a rectangle); [`SdfError::Unsupported`] for a
/// plane or a complement, which are unbounded, and for a union, whose members may overlap
/// (sample it onto a grid and use [`super::solid_from_grid`]).
pub fn solid_from_shape(shape: &Shape) -> Result<MassProperties> {
    shape.validate()?;
    match shape {
        Shape::Sphere { center, radius } => {
            let volume = 4.0 / 3.0 * PI * radius.powi(3);
            Ok(MassProperties {
                volume,
                center: *center,
                inertia: Matrix3::from_diagonal_element(0.4 * volume * radius * radius),
            })
        }
        Shape::Cuboid { min, max } => {
            let edges = max - min;
            if edges.iter().any(|&e| e == 0.0) {
                return Err(SdfError::NoVolume {
                    what: "a flat box (a rectangle)",
                    volume: 0.0,
                });
            }
            Ok(cuboid(na::center(min, max), &edges, &Matrix3::identity()))
        }
        Shape::OrientedBox {
            center,
            half_extents,
            rotation,
        } => Ok(cuboid(
            *center,
            &(half_extents * 2.0),
            rotation.to_rotation_matrix().matrix(),
        )),
        Shape::Cylinder { a, b, radius } => {
            let length = (b - a).norm();
            let volume = PI * radius * radius * length;
            let axial = 0.5 * volume * radius * radius;
            let across = volume * (3.0 * radius * radius + length * length) / 12.0;
            Ok(revolved(na::center(a, b), &(b - a), volume, axial, across))
        }
        Shape::Capsule { a, b, radius } => {
            let (r, length) = (*radius, (b - a).norm());
            let tube = PI * r * r * length;
            let ball = 4.0 / 3.0 * PI * r.powi(3);
            let axial = 0.5 * tube * r * r + 0.4 * ball * r * r;
            // Each hemisphere about its own centroid, 3r/8 from its flat face, moved out to
            // the capsule's centre by the parallel-axis theorem.
            let across = tube * (3.0 * r * r + length * length) / 12.0
                + ball * (0.4 * r * r + 0.25 * length * length + 0.375 * r * length);
            // A capsule of zero length is a ball: any axis will do.
            let axis = if length > 0.0 { b - a } else { Vector::x() };
            Ok(revolved(na::center(a, b), &axis, tube + ball, axial, across))
        }
        Shape::Torus {
            center,
            axis,
            major_radius,
            minor_radius,
        } => {
            let (big, small) = (*major_radius, *minor_radius);
            let volume = 2.0 * PI * PI * big * small * small;
            let axial = volume * (big * big + 0.75 * small * small);
            let across = volume * (0.5 * big * big + 0.625 * small * small);
            Ok(revolved(*center, axis, volume, axial, across))
        }
        Shape::Plane { .. } => Err(SdfError::Unsupported {
            what: "the mass of a plane",
            why: "a half-space is unbounded",
        }),
        Shape::Invert(_) => Err(SdfError::Unsupported {
            what: "the mass of a complement",
            why: "the solid outside a shape is unbounded",
        }),
        Shape::Union(_) => Err(SdfError::Unsupported {
            what: "the closed-form mass of a union",
            why: "its members may overlap and would be counted twice there; sample the union onto \
                  a signed grid and use solid_from_grid",
        }),
    }
}

/// A box of edge lengths `edges` (its own frame) turned by `rotation` (box to geometry
/// frame) about `center`.
fn cuboid(center: Point, edges: &Vector, rotation: &Matrix3) -> MassProperties {
    let volume = edges.product();
    let sq = edges.component_mul(edges);
    let local = Matrix3::from_diagonal(&Vector::new(sq.y + sq.z, sq.x + sq.z, sq.x + sq.y)) * (volume / 12.0);
    MassProperties {
        volume,
        center,
        inertia: symmetric(rotation * local * rotation.transpose()),
    }
}

/// A solid of revolution about `axis` (any non-zero length) through `center`, with
/// moments `axial` about the axis and `across` about any line through the centre
/// perpendicular to it.
fn revolved(center: Point, axis: &Vector, volume: Real, axial: Real, across: Real) -> MassProperties {
    let u = axis.normalize();
    MassProperties {
        volume,
        center,
        inertia: Matrix3::from_diagonal_element(across) + u * u.transpose() * (axial - across),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rstest::rstest;

    #[test]
    fn a_capsule_of_zero_length_is_a_ball() {
        let c = Point::new(1.0, 2.0, 3.0);
        let capsule = solid_from_shape(&Shape::Capsule {
            a: c,
            b: c,
            radius: 0.5,
        })
        .unwrap();
        let ball = solid_from_shape(&Shape::Sphere {
            center: c,
            radius: 0.5,
        })
        .unwrap();
        assert!((capsule.volume - ball.volume).abs() < 1e-15);
        assert!((capsule.inertia - ball.inertia).norm() < 1e-15);
    }

    #[test]
    fn a_long_cylinder_approaches_a_rod() {
        // A thin rod of length L about its middle: V L² / 12.
        let (a, b) = (Point::new(0.0, 0.0, -50.0), Point::new(0.0, 0.0, 50.0));
        let m = solid_from_shape(&Shape::Cylinder { a, b, radius: 0.01 }).unwrap();
        let rod = m.volume * 100.0f64.powi(2) / 12.0;
        assert!((m.inertia[(0, 0)] - rod).abs() < 1e-6 * rod);
        assert!((m.inertia[(1, 1)] - rod).abs() < 1e-6 * rod);
        assert!(m.inertia[(2, 2)] < 1e-7 * rod);
    }

    #[test]
    fn a_thin_torus_is_a_hoop() {
        // A hoop of radius R: V R² about its axis, V R² / 2 across.
        let m = solid_from_shape(&Shape::Torus {
            center: Point::origin(),
            axis: Vector::y() * 3.0,
            major_radius: 2.0,
            minor_radius: 1e-4,
        })
        .unwrap();
        assert!((m.inertia[(1, 1)] - 4.0 * m.volume).abs() < 1e-6 * m.volume);
        assert!((m.inertia[(0, 0)] - 2.0 * m.volume).abs() < 1e-6 * m.volume);
        assert!((m.inertia[(2, 2)] - 2.0 * m.volume).abs() < 1e-6 * m.volume);
        assert!(m.inertia[(0, 1)].abs() < 1e-15);
    }

    #[rstest]
    #[case::plane(Shape::Plane { point: Point::origin(), normal: Vector::z() }, "plane")]
    #[case::complement(
        Shape::Sphere { center: Point::origin(), radius: 1.0 }.inverted(),
        "complement"
    )]
    #[case::union(Shape::Union(vec![Shape::Sphere { center: Point::origin(), radius: 1.0 }]), "union")]
    #[case::rectangle(
        Shape::Cuboid { min: Point::origin(), max: Point::new(1.0, 0.0, 1.0) },
        "flat box"
    )]
    #[case::negative_radius(Shape::Sphere { center: Point::origin(), radius: -1.0 }, "radius")]
    fn refuses_what_has_no_closed_form(#[case] shape: Shape, #[case] says: &str) {
        let e = solid_from_shape(&shape).unwrap_err().to_string();
        assert!(e.contains(says), "{e}");
    }
}
