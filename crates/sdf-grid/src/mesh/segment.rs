//! Where a straight segment hits a triangle (Möller–Trumbore), for tests that follow a
//! point along its step.

use crate::math::{Point, Real, Vector};

/// Slack on the barycentric coordinates of a [`segment_triangle_hit`] (dimensionless): a
/// segment through an edge shared by two triangles hits at least one of them despite
/// rounding.
pub const BARYCENTRIC_SLACK: Real = 1e-9;

/// Where the segment `p0 + t d`, `t` in `[0, 1]`, hits the triangle `triangle` (world
/// frame, metres): the parameter `t`, or `None` when it misses.
///
/// The triangle is closed and grown by [`BARYCENTRIC_SLACK`] in barycentric coordinates.
/// A segment (nearly) parallel to the triangle's plane never hits it, even lying in that
/// plane: its determinant is at most `1e-14` of the product of the two edge lengths and
/// the segment's length. A zero-length segment never hits. Either winding hits alike.
#[inline]
pub fn segment_triangle_hit(p0: &Point, d: &Vector, triangle: &[Point; 3]) -> Option<Real> {
    let e1 = triangle[1] - triangle[0];
    let e2 = triangle[2] - triangle[0];
    let pv = d.cross(&e2);
    let det = e1.dot(&pv);
    if det.abs() <= 1e-14 * e1.norm() * e2.norm() * d.norm() || det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = p0 - triangle[0];
    let u = s.dot(&pv) * inv;
    if !(-BARYCENTRIC_SLACK..=1.0 + BARYCENTRIC_SLACK).contains(&u) {
        return None;
    }
    let q = s.cross(&e1);
    let v = d.dot(&q) * inv;
    if v < -BARYCENTRIC_SLACK || u + v > 1.0 + BARYCENTRIC_SLACK {
        return None;
    }
    let t = e2.dot(&q) * inv;
    (0.0..=1.0).contains(&t).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rstest::rstest;

    fn p(x: Real, y: Real, z: Real) -> Point {
        Point::new(x, y, z)
    }

    /// The triangle (0,0,0), (1,0,0), (0,1,0) in the plane z = 0.
    const TRI: [[Real; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    fn tri() -> [Point; 3] {
        TRI.map(Point::from)
    }

    #[rstest]
    #[case::through_the_middle(p(0.25, 0.25, 1.0), p(0.25, 0.25, -1.0), Some(0.5))]
    #[case::upwards(p(0.25, 0.25, -1.0), p(0.25, 0.25, 3.0), Some(0.25))]
    #[case::ends_on_it(p(0.2, 0.2, 1.0), p(0.2, 0.2, 0.0), Some(1.0))]
    #[case::starts_on_it(p(0.2, 0.2, 0.0), p(0.2, 0.2, 1.0), Some(0.0))]
    #[case::through_a_corner(p(0.0, 0.0, 1.0), p(0.0, 0.0, -1.0), Some(0.5))]
    #[case::beside_it(p(0.6, 0.6, 1.0), p(0.6, 0.6, -1.0), None)]
    #[case::stops_short(p(0.2, 0.2, 1.0), p(0.2, 0.2, 0.1), None)]
    #[case::in_its_plane(p(-1.0, 0.2, 0.0), p(2.0, 0.2, 0.0), None)]
    #[case::zero_length(p(0.2, 0.2, 0.0), p(0.2, 0.2, 0.0), None)]
    fn hits(#[case] a: Point, #[case] b: Point, #[case] t: Option<Real>) {
        let hit = segment_triangle_hit(&a, &(b - a), &tri());
        match (hit, t) {
            (Some(h), Some(t)) => assert!((h - t).abs() < 1e-15, "{h} against {t}"),
            (h, t) => assert_eq!(h, t),
        }
        // The winding does not matter.
        let [x, y, z] = tri();
        assert_eq!(
            segment_triangle_hit(&a, &(b - a), &[x, z, y]).is_some(),
            t.is_some()
        );
    }

    #[test]
    fn a_shared_edge_is_hit_by_one_of_its_triangles_at_least() {
        // The unit square in z = 0 as two triangles sharing the diagonal x + y = 1.
        let square = [
            [p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(0.0, 1.0, 0.0)],
            [p(1.0, 0.0, 0.0), p(1.0, 1.0, 0.0), p(0.0, 1.0, 0.0)],
        ];
        let d = Vector::new(0.01, -0.02, -0.7);
        for k in 1..1000 {
            // Aimed at a point of the diagonal, which rounding moves to either side.
            let x = k as Real / 1000.0 + 1e-4;
            let a = p(x, 1.0 - x, 0.0) - d * 0.37;
            assert!(
                square.iter().any(|t| segment_triangle_hit(&a, &d, t).is_some()),
                "{x}"
            );
        }
    }
}
