//! The exact closest point of a triangle to a point, with the feature it lies on.

use crate::math::{Point, Real};

/// Which part of a triangle the closest point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// Corner `0`, `1` or `2`.
    Vertex(u8),
    /// Edge `i`, from corner `i` to corner `(i + 1) % 3`.
    Edge(u8),
    /// The interior.
    Face,
}

/// The closest point of a triangle to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoint {
    /// The closest point, world frame, metres.
    pub point: Point,
    /// Squared distance from the query point to it, m².
    pub distance_squared: Real,
    /// The feature it lies on.
    pub feature: Feature,
}

/// Closest point of triangle `a`, `b`, `c` to `p`, by the Voronoi regions of its corners
/// and edges (the classic region test, e.g. Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_point_on_triangle(p: &Point, a: &Point, b: &Point, c: &Point) -> ClosestPoint {
    let done = |q: Point, feature: Feature| ClosestPoint {
        point: q,
        distance_squared: (p - q).norm_squared(),
        feature,
    };
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return done(*a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return done(*b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return done(a + ab * v, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return done(*c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return done(a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return done(b + (c - b) * w, Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    done(a + ab * v + ac * w, Feature::Face)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rstest::rstest;

    #[rstest]
    #[case(Point::new(0.25, 0.25, 2.0), Point::new(0.25, 0.25, 0.0), Feature::Face)]
    #[case(Point::new(-1.0, -1.0, 0.0), Point::new(0.0, 0.0, 0.0), Feature::Vertex(0))]
    #[case(Point::new(3.0, -0.5, 1.0), Point::new(1.0, 0.0, 0.0), Feature::Vertex(1))]
    #[case(Point::new(-0.1, 4.0, 0.0), Point::new(0.0, 1.0, 0.0), Feature::Vertex(2))]
    #[case(Point::new(0.5, -2.0, 0.0), Point::new(0.5, 0.0, 0.0), Feature::Edge(0))]
    #[case(Point::new(1.0, 1.0, 1.0), Point::new(0.5, 0.5, 0.0), Feature::Edge(1))]
    #[case(Point::new(-3.0, 0.5, -1.0), Point::new(0.0, 0.5, 0.0), Feature::Edge(2))]
    fn regions(#[case] p: Point, #[case] q: Point, #[case] f: Feature) {
        let (a, b, c) = (
            Point::origin(),
            Point::new(1.0, 0.0, 0.0),
            Point::new(0.0, 1.0, 0.0),
        );
        let r = closest_point_on_triangle(&p, &a, &b, &c);
        assert!((r.point - q).norm() < 1e-15, "{:?}", r.point);
        assert_eq!(r.feature, f);
        assert!((r.distance_squared - (p - q).norm_squared()).abs() < 1e-14);
    }
}
