//! Reference geometry written independently of `sdf-grid`'s fast paths: brute-force
//! distances that the studies and tests check generated fields against, and small
//! procedural meshes (a torus, a flat patch).

use sdf_grid::TriMesh;
use sdf_grid::math::{Point, Real, Vector};

/// Distance from `p` to the segment `a`-`b`.
pub fn segment_distance(p: &Point, a: &Point, b: &Point) -> Real {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Distance from `p` to a triangle: the plane distance if the projection falls inside
/// (barycentric test), otherwise the nearest edge.
pub fn triangle_distance(p: &Point, a: &Point, b: &Point, c: &Point) -> Real {
    let n = (b - a).cross(&(c - a));
    let q = p - n * ((p - a).dot(&n) / n.norm_squared());
    let inside = [(a, b), (b, c), (c, a)]
        .iter()
        .all(|(u, v)| (*v - *u).cross(&(q - *u)).dot(&n) >= 0.0);
    if inside {
        return (p - q).norm();
    }
    segment_distance(p, a, b)
        .min(segment_distance(p, b, c))
        .min(segment_distance(p, c, a))
}

/// Distance from `p` to the nearest triangle of `mesh`, by testing every triangle.
pub fn mesh_distance(mesh: &TriMesh, p: &Point) -> Real {
    (0..mesh.triangles().len())
        .map(|t| {
            let [a, b, c] = mesh.triangle(t);
            triangle_distance(p, &a, &b, &c)
        })
        .fold(Real::INFINITY, Real::min)
}

/// A closed torus mesh around the z axis, outward winding: `rings` × `sides` quads.
pub fn torus_mesh(major: Real, minor: Real, rings: u32, sides: u32) -> TriMesh {
    let mut v = Vec::new();
    for i in 0..rings {
        let u = i as Real / rings as Real * std::f64::consts::TAU;
        for j in 0..sides {
            let w = j as Real / sides as Real * std::f64::consts::TAU;
            let r = major + minor * w.cos();
            v.push(Point::new(r * u.cos(), r * u.sin(), minor * w.sin()));
        }
    }
    let idx = |i: u32, j: u32| (i % rings) * sides + (j % sides);
    let mut t = Vec::new();
    for i in 0..rings {
        for j in 0..sides {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    TriMesh::new(v, t).expect("valid torus")
}

/// A flat square patch in the plane y = `y`, spanning [-half, half] in x and z, as
/// `2 n²` triangles: an open surface.
pub fn square_patch(y: Real, half: Real, n: u32) -> TriMesh {
    let mut v = Vec::new();
    for k in 0..=n {
        for i in 0..=n {
            let x = -half + 2.0 * half * i as Real / n as Real;
            let z = -half + 2.0 * half * k as Real / n as Real;
            v.push(Point::new(x, y, z));
        }
    }
    let id = |i: u32, k: u32| k * (n + 1) + i;
    let mut t = Vec::new();
    for k in 0..n {
        for i in 0..n {
            t.push([id(i, k), id(i + 1, k), id(i + 1, k + 1)]);
            t.push([id(i, k), id(i + 1, k + 1), id(i, k + 1)]);
        }
    }
    TriMesh::new(v, t).expect("valid patch")
}

/// Distance from `p` to the square [-half, half]² in the plane y = `y`.
pub fn square_distance(p: &Point, y: Real, half: Real) -> Real {
    let q = Point::new(p.x.clamp(-half, half), y, p.z.clamp(-half, half));
    (p - q).norm()
}

/// Angle between two vectors, degrees.
pub fn angle_deg(a: &Vector, b: &Vector) -> Real {
    a.angle(b).to_degrees()
}
