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

/// A grid of `kind` whose node values are `f` at the nodes (world frame, metres): a field
/// written down directly, bypassing the generators.
pub fn grid_from_fn(
    spec: sdf_grid::GridSpec,
    kind: sdf_grid::FieldKind,
    f: impl Fn(&Point) -> Real,
) -> sdf_grid::Result<sdf_grid::SdfGrid> {
    let [nx, ny, nz] = spec.dims();
    let mut values = Vec::with_capacity(spec.node_count());
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                values.push(f(&spec.node_position(i, j, k)));
            }
        }
    }
    sdf_grid::SdfGrid::from_values(spec, kind, values)
}

/// A unit vector drawn uniformly on the sphere (rejection from the cube).
pub fn random_unit_vector(rng: &mut impl rand::Rng) -> Vector {
    loop {
        let v = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A unit vector orthogonal to the unit vector `n`, at a uniformly drawn angle about it.
pub fn random_tangent(n: &Vector, rng: &mut impl rand::Rng) -> Vector {
    loop {
        let u = random_unit_vector(rng);
        let t = u - n * u.dot(n);
        if t.norm() > 1e-3 {
            return t.normalize();
        }
    }
}

/// An analytic surface a particle reflects off: the first hit of a ray and the normal there.
pub trait AnalyticSurface {
    /// Smallest path length `s` in `(0, max]` metres at which `p + d s` (unit `d`) meets the
    /// surface from its free side, or `None`. A ray starting on the surface and leaving it
    /// does not hit it again at `s = 0`.
    fn cast(&self, p: &Point, d: &Vector, max: Real) -> Option<Real>;
    /// Unit normal at the surface point `q`, toward the free side.
    fn normal(&self, q: &Point) -> Vector;
    /// Signed distance from `p` to the surface, metres: positive on the free side.
    fn signed_distance(&self, p: &Point) -> Real;
}

/// A plane, free on the side its normal points to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneSurface {
    /// Any point on the plane, metres.
    pub point: Point,
    /// Unit normal toward the free side.
    pub normal: Vector,
}

impl AnalyticSurface for PlaneSurface {
    fn cast(&self, p: &Point, d: &Vector, max: Real) -> Option<Real> {
        let dn = d.dot(&self.normal);
        if dn >= 0.0 {
            return None;
        }
        let s = (self.point - p).dot(&self.normal) / dn;
        (s >= 0.0 && s <= max).then_some(s)
    }

    fn normal(&self, _: &Point) -> Vector {
        self.normal
    }

    fn signed_distance(&self, p: &Point) -> Real {
        (p - self.point).dot(&self.normal)
    }
}

/// A sphere, free outside it (a ball) or free inside it (a container).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereSurface {
    /// Centre, metres.
    pub center: Point,
    /// Radius, metres.
    pub radius: Real,
    /// Whether the free side is the inside (a container).
    pub inside: bool,
}

impl AnalyticSurface for SphereSurface {
    fn cast(&self, p: &Point, d: &Vector, max: Real) -> Option<Real> {
        let m = p - self.center;
        let b = m.dot(d);
        let c = m.norm_squared() - self.radius * self.radius;
        let disc = b * b - c;
        if disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let s = if self.inside {
            // The far root: where the chord leaves the ball. A ray on the wall heading in
            // has its near root at 0, which is the contact it just made.
            let s = -b + root;
            (s > 1e-12 * self.radius).then_some(s)?
        } else {
            // The near root of a ray that approaches the centre.
            let s = -b - root;
            (s >= 0.0 && b < 0.0).then_some(s)?
        };
        (s <= max).then_some(s)
    }

    fn normal(&self, q: &Point) -> Vector {
        let n = (q - self.center).normalize();
        if self.inside { -n } else { n }
    }

    fn signed_distance(&self, p: &Point) -> Real {
        let d = (p - self.center).norm() - self.radius;
        if self.inside { -d } else { d }
    }
}

/// The analytic end of a reflected straight path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReflectedPath {
    /// End position, metres.
    pub end: Point,
    /// Unit direction at the end.
    pub direction: Vector,
    /// Reflections on the way.
    pub bounces: u32,
}

/// The end of a path of length `len` metres from `p` along the unit `d`, reflected
/// elastically (restitution 1, friction 0) off `surface` each time it meets it; `None`
/// if it needs more than `max_bounces` reflections.
pub fn reflect_path(
    surface: &impl AnalyticSurface,
    p: Point,
    d: Vector,
    len: Real,
    max_bounces: u32,
) -> Option<ReflectedPath> {
    let (mut p, mut d, mut left) = (p, d, len);
    let mut bounces = 0;
    while let Some(s) = surface.cast(&p, &d, left) {
        if bounces == max_bounces {
            return None;
        }
        p += d * s;
        let n = surface.normal(&p);
        d -= n * (2.0 * d.dot(&n));
        left -= s;
        bounces += 1;
    }
    Some(ReflectedPath {
        end: p + d * left,
        direction: d,
        bounces,
    })
}

/// Signed distance from `p` to the axis-aligned box `min`..`max`, metres (negative inside).
pub fn cuboid_signed_distance(p: &Point, min: &Point, max: &Point) -> Real {
    let c = na_center(min, max);
    let half = (max - min) * 0.5;
    let q = (p - c).abs() - half;
    let outside = q.sup(&Vector::zeros()).norm();
    outside + q.max().min(0.0)
}

fn na_center(a: &Point, b: &Point) -> Point {
    Point::from((a.coords + b.coords) * 0.5)
}

/// The `q`-quantile (`q` in [0, 1]) of the sorted, non-empty `xs`, by nearest rank.
pub fn sorted_quantile(xs: &[Real], q: Real) -> Real {
    let i = ((xs.len() - 1) as Real * q).round() as usize;
    xs[i]
}
