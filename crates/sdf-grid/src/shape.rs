//! Analytic shapes with exact signed distances (negative inside), and their complement
//! and union. Data only: sampling them onto a grid is in [`crate::generate`].

use crate::error::{Result, SdfError};
use crate::math::{Aabb, Point, Real, Vector, na};

/// A solid described by its exact signed distance function (world frame, metres).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// The half-space behind a plane: solid on the side opposite `normal`.
    Plane {
        /// Any point on the plane.
        point: Point,
        /// Outward normal (need not be unit length; must be non-zero).
        normal: Vector,
    },
    /// A ball.
    Sphere {
        /// Centre.
        center: Point,
        /// Radius, metres.
        radius: Real,
    },
    /// An axis-aligned box; flat on one axis (`min == max` there), a rectangle, whose
    /// distance is unsigned and which only a shell can use.
    Cuboid {
        /// Lowest corner.
        min: Point,
        /// Highest corner.
        max: Point,
    },
    /// A box rotated about its centre.
    OrientedBox {
        /// Centre.
        center: Point,
        /// Half edge lengths in the box's own frame, metres.
        half_extents: Vector,
        /// Rotation from the box frame to the world frame.
        rotation: na::UnitQuaternion<Real>,
    },
    /// The points within `radius` of the segment `a`-`b`.
    Capsule {
        /// Segment end.
        a: Point,
        /// Segment end.
        b: Point,
        /// Radius, metres.
        radius: Real,
    },
    /// A capped cylinder whose axis runs from `a` to `b`.
    Cylinder {
        /// Centre of one cap.
        a: Point,
        /// Centre of the other cap.
        b: Point,
        /// Radius, metres.
        radius: Real,
    },
    /// A torus around `axis` through `center`.
    Torus {
        /// Centre.
        center: Point,
        /// Axis of symmetry (non-zero).
        axis: Vector,
        /// Distance from the centre to the tube's centre line, metres.
        major_radius: Real,
        /// Tube radius, metres.
        minor_radius: Real,
    },
    /// The complement: solid outside, free inside (a container).
    Invert(Box<Shape>),
    /// The union of several solids. Its value is the minimum of theirs: exact outside the
    /// union and wherever the members do not overlap, a bound inside overlaps.
    Union(Vec<Shape>),
}

impl Shape {
    /// The complement of this shape.
    pub fn inverted(self) -> Self {
        match self {
            Shape::Invert(inner) => *inner,
            s => Shape::Invert(Box::new(s)),
        }
    }

    /// Checks that the parameters describe a solid: finite numbers, positive radii and
    /// extents, non-zero normals and axes.
    pub fn validate(&self) -> Result<()> {
        let finite_p = |p: &Point| p.iter().all(|c| c.is_finite());
        let finite_v = |v: &Vector| v.iter().all(|c| c.is_finite());
        let bad = |msg: String| Err(SdfError::InvalidShape(msg));
        match self {
            Shape::Plane { point, normal } => {
                if !finite_p(point) || !finite_v(normal) || normal.norm() == 0.0 {
                    return bad(format!(
                        "plane needs a finite point and a non-zero normal, got {point:?}, {normal:?}"
                    ));
                }
            }
            Shape::Sphere { center, radius } => {
                if !(finite_p(center) && radius.is_finite() && *radius > 0.0) {
                    return bad(format!(
                        "sphere needs a finite centre and a positive radius, got radius {radius}"
                    ));
                }
            }
            Shape::Cuboid { min, max } => {
                // A box flat on one axis is a rectangle: a membrane's shape.
                let flat = (0..3).filter(|&a| max[a] == min[a]).count();
                if !finite_p(min) || !finite_p(max) || (0..3).any(|a| max[a] < min[a]) || flat > 1 {
                    return bad(format!(
                        "box needs finite corners with max > min on every axis (or on two, for a \
                         flat rectangle), got {min:?}..{max:?}"
                    ));
                }
            }
            Shape::OrientedBox {
                center, half_extents, ..
            } => {
                if !finite_p(center) || !finite_v(half_extents) || half_extents.iter().any(|&e| e <= 0.0) {
                    return bad(format!(
                        "oriented box needs positive half extents, got {half_extents:?}"
                    ));
                }
            }
            Shape::Capsule { a, b, radius } | Shape::Cylinder { a, b, radius } => {
                if !(finite_p(a) && finite_p(b) && radius.is_finite() && *radius > 0.0) {
                    return bad(format!(
                        "capsule or cylinder needs finite ends and a positive radius, got {radius}"
                    ));
                }
                if matches!(self, Shape::Cylinder { .. }) && (b - a).norm() == 0.0 {
                    return bad("cylinder needs distinct cap centres".into());
                }
            }
            Shape::Torus {
                center,
                axis,
                major_radius,
                minor_radius,
            } => {
                if !finite_p(center) || !finite_v(axis) || axis.norm() == 0.0 {
                    return bad("torus needs a finite centre and a non-zero axis".into());
                }
                if !(minor_radius.is_finite()
                    && major_radius.is_finite()
                    && *minor_radius > 0.0
                    && major_radius > minor_radius)
                {
                    return bad(format!(
                        "torus needs 0 < minor radius < major radius, got {minor_radius} and {major_radius}"
                    ));
                }
            }
            Shape::Invert(inner) => inner.validate()?,
            Shape::Union(members) => {
                if members.is_empty() {
                    return bad("union of no shapes".into());
                }
                for m in members {
                    m.validate()?;
                }
            }
        }
        Ok(())
    }

    /// Exact signed distance from `p` to the surface, metres (negative inside).
    pub fn distance(&self, p: &Point) -> Real {
        match self {
            Shape::Plane { point, normal } => (p - point).dot(normal) / normal.norm(),
            Shape::Sphere { center, radius } => (p - center).norm() - radius,
            Shape::Cuboid { min, max } => {
                let center = na::center(min, max);
                box_distance(&(p - center), &((max - min) * 0.5))
            }
            Shape::OrientedBox {
                center,
                half_extents,
                rotation,
            } => box_distance(&rotation.inverse_transform_vector(&(p - center)), half_extents),
            Shape::Capsule { a, b, radius } => segment_distance(p, a, b) - radius,
            Shape::Cylinder { a, b, radius } => {
                let axis = b - a;
                let len = axis.norm();
                let u = axis / len;
                let rel = p - na::center(a, b);
                let s = rel.dot(&u);
                let radial = (rel - u * s).norm();
                rect_distance(radial - radius, s.abs() - 0.5 * len)
            }
            Shape::Torus {
                center,
                axis,
                major_radius,
                minor_radius,
            } => {
                let u = axis.normalize();
                let rel = p - center;
                let s = rel.dot(&u);
                let radial = (rel - u * s).norm();
                (radial - major_radius).hypot(s) - minor_radius
            }
            Shape::Invert(inner) => -inner.distance(p),
            Shape::Union(members) => members
                .iter()
                .map(|m| m.distance(p))
                .fold(Real::INFINITY, Real::min),
        }
    }

    /// A box holding the solid, or `None` when the solid is unbounded (a plane, a complement).
    pub fn bounds(&self) -> Option<Aabb> {
        match self {
            Shape::Plane { .. } | Shape::Invert(_) => None,
            Shape::Sphere { center, radius } => Some(Aabb::new(*center, *center).expanded(*radius)),
            Shape::Cuboid { min, max } => Some(Aabb::new(*min, *max)),
            Shape::OrientedBox {
                center,
                half_extents,
                rotation,
            } => {
                let m = rotation.to_rotation_matrix();
                let r = m.matrix().abs() * half_extents;
                Some(Aabb {
                    min: center - r,
                    max: center + r,
                })
            }
            Shape::Capsule { a, b, radius } => Some(Aabb::new(*a, *b).expanded(*radius)),
            Shape::Cylinder { a, b, radius } => Some(Aabb::new(*a, *b).expanded(*radius)),
            Shape::Torus {
                center,
                major_radius,
                minor_radius,
                ..
            } => Some(Aabb::new(*center, *center).expanded(major_radius + minor_radius)),
            Shape::Union(members) => members.iter().try_fold(None::<Aabb>, |acc, m| {
                let b = m.bounds()?;
                Some(Some(acc.map_or(b, |a| a.union(&b))))
            })?,
        }
    }
}

/// Signed distance to a box of half extents `half` centred at the origin.
fn box_distance(rel: &Vector, half: &Vector) -> Real {
    let q = rel.abs() - half;
    let outside = q.sup(&Vector::zeros()).norm();
    let inside = q.max().min(0.0);
    outside + inside
}

/// Signed distance to a 2D rectangle given the per-axis excesses `dx`, `dy`.
fn rect_distance(dx: Real, dy: Real) -> Real {
    let outside = dx.max(0.0).hypot(dy.max(0.0));
    outside + dx.max(dy).min(0.0)
}

/// Distance from `p` to the segment `a`-`b`.
fn segment_distance(p: &Point, a: &Point, b: &Point) -> Real {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rstest::rstest;

    #[rstest]
    #[case(Point::new(0.0, 2.0, 0.0), 1.0)]
    #[case(Point::new(0.0, 0.5, 0.0), -0.5)]
    #[case(Point::new(0.0, 0.0, 3.0), 2.0)]
    #[case(Point::new(2.0, 2.0, 0.0), 2.0f64.sqrt())]
    fn cube(#[case] p: Point, #[case] d: Real) {
        let s = Shape::Cuboid {
            min: Point::new(-1.0, -1.0, -1.0),
            max: Point::new(1.0, 1.0, 1.0),
        };
        assert!((s.distance(&p) - d).abs() < 1e-15);
    }

    #[rstest]
    #[case(Point::new(0.0, 0.0, 0.0), 0.0)]
    #[case(Point::new(0.3, 0.5, -0.2), 0.5)]
    #[case(Point::new(2.0, -1.0, 0.0), 2.0f64.sqrt())]
    #[case(Point::new(1.0, 0.0, 1.5), 0.5)]
    fn flat_rectangle(#[case] p: Point, #[case] d: Real) {
        let s = Shape::Cuboid {
            min: Point::new(-1.0, 0.0, -1.0),
            max: Point::new(1.0, 0.0, 1.0),
        };
        s.validate().unwrap();
        assert!((s.distance(&p) - d).abs() < 1e-15, "{}", s.distance(&p));
        let line = Shape::Cuboid {
            min: Point::new(0.0, 0.0, -1.0),
            max: Point::new(0.0, 0.0, 1.0),
        };
        assert!(line.validate().is_err());
    }

    #[rstest]
    #[case(Point::new(0.0, 0.0, 0.0), -0.5)]
    #[case(Point::new(2.0, 0.0, 0.0), 1.5)]
    #[case(Point::new(0.0, 0.0, 3.0), 1.0)]
    #[case(Point::new(0.0, 0.3, 2.4), 0.4)]
    fn cylinder(#[case] p: Point, #[case] d: Real) {
        let s = Shape::Cylinder {
            a: Point::new(0.0, 0.0, -2.0),
            b: Point::new(0.0, 0.0, 2.0),
            radius: 0.5,
        };
        assert!((s.distance(&p) - d).abs() < 1e-14, "{}", s.distance(&p));
    }

    #[test]
    fn torus_and_capsule() {
        let t = Shape::Torus {
            center: Point::origin(),
            axis: Vector::z(),
            major_radius: 2.0,
            minor_radius: 0.5,
        };
        assert!((t.distance(&Point::new(2.0, 0.0, 0.0)) + 0.5).abs() < 1e-15);
        assert!((t.distance(&Point::origin()) - 1.5).abs() < 1e-15);
        let c = Shape::Capsule {
            a: Point::origin(),
            b: Point::new(1.0, 0.0, 0.0),
            radius: 0.25,
        };
        assert!((c.distance(&Point::new(0.5, 1.0, 0.0)) - 0.75).abs() < 1e-15);
        assert!((c.distance(&Point::new(2.0, 0.0, 0.0)) - 0.75).abs() < 1e-15);
    }

    #[test]
    fn oriented_box_matches_rotated_cuboid() {
        let r = na::UnitQuaternion::from_axis_angle(&Vector::z_axis(), std::f64::consts::FRAC_PI_2);
        let ob = Shape::OrientedBox {
            center: Point::origin(),
            half_extents: Vector::new(2.0, 1.0, 1.0),
            rotation: r,
        };
        assert!((ob.distance(&Point::new(0.0, 3.0, 0.0)) - 1.0).abs() < 1e-12);
        assert!((ob.distance(&Point::new(3.0, 0.0, 0.0)) - 2.0).abs() < 1e-12);
        let b = ob.bounds().unwrap();
        assert!((b.max.y - 2.0).abs() < 1e-12 && (b.max.x - 1.0).abs() < 1e-12);
    }

    #[test]
    fn invert_and_union() {
        let s = Shape::Sphere {
            center: Point::origin(),
            radius: 1.0,
        };
        let p = Point::new(0.2, 0.0, 0.0);
        assert_eq!(s.clone().inverted().distance(&p), 0.8);
        assert_eq!(s.clone().inverted().inverted(), s);
        let u = Shape::Union(vec![
            s.clone(),
            Shape::Sphere {
                center: Point::new(5.0, 0.0, 0.0),
                radius: 1.0,
            },
        ]);
        assert_eq!(u.distance(&Point::new(4.0, 0.0, 0.0)), 0.0);
        assert!(u.bounds().unwrap().max.x >= 6.0);
        assert!(Shape::Union(vec![]).validate().is_err());
        assert!(
            Shape::Sphere {
                center: Point::origin(),
                radius: -1.0
            }
            .validate()
            .is_err()
        );
    }
}
