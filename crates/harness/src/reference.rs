//! Reference geometry written independently of `sdf-grid`'s fast paths: brute-force
//! distances that the studies and tests check generated fields against, small procedural
//! meshes (a torus, a flat patch), and analytic reflections of straight paths off still
//! and moving surfaces.

use sdf_grid::TriMesh;
use sdf_grid::math::na::UnitQuaternion;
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

/// A body's screw motion over a step, written out from its definition for the analytic
/// answers, independently of `collide_core::StepMotion`: at `s` seconds into the step the
/// body's rotation is `Rot(angular s) rotation` and its pivot (a body point) is at
/// `rotation pivot + translation + linear s` (world frame, metres, m/s, axis times rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScrewMotion {
    /// The rotation at the step's start, body frame to world.
    pub rotation: UnitQuaternion<Real>,
    /// The translation at the step's start, metres.
    pub translation: Vector,
    /// The body point that moves in a straight line, metres (body frame).
    pub pivot: Point,
    /// The pivot's velocity, m/s (world).
    pub linear: Vector,
    /// The angular velocity, axis times rad/s (world).
    pub angular: Vector,
}

impl ScrewMotion {
    /// The rotation at `s` seconds.
    pub fn rotation_at(&self, s: Real) -> UnitQuaternion<Real> {
        UnitQuaternion::from_scaled_axis(self.angular * s) * self.rotation
    }

    /// The pivot's world position at `s` seconds, metres.
    pub fn pivot_at(&self, s: Real) -> Point {
        self.rotation * self.pivot + self.translation + self.linear * s
    }

    /// The world position of the body point `q` at `s` seconds, metres.
    pub fn to_world(&self, q: &Point, s: Real) -> Point {
        self.pivot_at(s) + self.rotation_at(s) * (q - self.pivot)
    }

    /// The body point at the world position `x` at `s` seconds, metres.
    pub fn to_body(&self, x: &Point, s: Real) -> Point {
        self.pivot
            + self
                .rotation_at(s)
                .inverse_transform_vector(&(x - self.pivot_at(s)))
    }

    /// The velocity of the body's material point at world position `x` at `s` seconds, m/s.
    pub fn point_velocity(&self, x: &Point, s: Real) -> Vector {
        self.linear + self.angular.cross(&(x - self.pivot_at(s)))
    }
}

/// One contact of a path against a moving body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingContact {
    /// Seconds into the step.
    pub time: Real,
    /// Where the particle meets the surface, metres (world).
    pub point: Point,
}

/// The analytic end of a straight world path against a moving body: world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct MovingPath {
    /// End position, metres.
    pub end: Point,
    /// End velocity, m/s.
    pub velocity: Vector,
    /// The contacts on the way, in time order.
    pub contacts: Vec<MovingContact>,
}

/// The end of a particle's step of `dt` seconds from `x` with velocity `v` (world) against
/// `surface` (body frame) carried by a `motion` that does not turn: in the body's frame
/// the path is the straight line along the relative velocity, which [`reflect_path`]
/// reflects elastically off the surface; the result is carried back to the world at the
/// step's end, with the body's velocity added to the reflected relative velocity. `None`
/// if it needs more than `max_bounces` reflections.
///
/// # Panics
/// When the motion turns: a broken invariant of the caller.
pub fn reflect_translating(
    surface: &impl AnalyticSurface,
    motion: &ScrewMotion,
    x: Point,
    v: Vector,
    dt: Real,
    max_bounces: u32,
) -> Option<MovingPath> {
    assert!(
        motion.angular == Vector::zeros(),
        "a translating body does not turn"
    );
    let u = motion.rotation.inverse_transform_vector(&(v - motion.linear));
    let speed = u.norm();
    let q = motion.to_body(&x, 0.0);
    if speed == 0.0 {
        return Some(MovingPath {
            end: motion.to_world(&q, dt),
            velocity: v,
            contacts: Vec::new(),
        });
    }
    let (mut p, mut d, mut left) = (q, u / speed, speed * dt);
    let mut contacts = Vec::new();
    while let Some(s) = surface.cast(&p, &d, left) {
        if contacts.len() == max_bounces as usize {
            return None;
        }
        p += d * s;
        left -= s;
        let time = dt - left / speed;
        contacts.push(MovingContact {
            time,
            point: motion.to_world(&p, time),
        });
        let n = surface.normal(&p);
        d -= n * (2.0 * d.dot(&n));
    }
    Some(MovingPath {
        end: motion.to_world(&(p + d * left), dt),
        velocity: motion.rotation * (d * speed) + motion.linear,
        contacts,
    })
}

/// Most conservative advances of one contact search before the path is called grazing.
const MAX_ADVANCES: usize = 100_000;

/// How close to the plane a search calls a contact, metres.
const CONTACT_GAP: Real = 1e-13;

/// What a contact search found.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Search {
    /// The first contact, seconds into the step.
    At(Real),
    /// No contact before the step's end.
    None,
    /// Too close to grazing to settle.
    Unresolved,
}

/// The end of a particle's step of `dt` seconds from `x` with velocity `v` (world) against
/// the plane `plane` (body frame, free on its normal's side) of a body moving by `motion`,
/// turning or not, reflected elastically (restitution 1, friction 0) on the velocity
/// relative to the surface at each contact; `None` if it needs more than `max_bounces`
/// reflections or a contact cannot be settled (a path grazing the plane).
///
/// Each contact is the first root of the particle's signed distance from the plane,
/// `g(t) = (x(t) - P(t)) . N(t)`, a trigonometric function of time. A particle at rest
/// against a plane turning about a fixed axis parallel to it meets it when
/// `a cos(wt) + b sin(wt) = k`, solved in closed form ([`turning_plane_contact_at_rest`]);
/// otherwise the root is found by conservative advancement: from `g`, its derivative (the
/// normal velocity relative to the surface) and the bound `|g''| <= |w| (2 |r| + |w|
/// |x - c|)`, each advance is the longest that provably cannot pass a root.
pub fn reflect_off_moving_plane(
    plane: &PlaneSurface,
    motion: &ScrewMotion,
    x: Point,
    v: Vector,
    dt: Real,
    max_bounces: u32,
) -> Option<MovingPath> {
    let (mut x, mut v, mut s) = (x, v, 0.0);
    let mut contacts = Vec::new();
    loop {
        let search = if contacts.is_empty() && v == Vector::zeros() {
            match turning_plane_contact_at_rest(plane, motion, &x, dt) {
                Some(found) => found.map_or(Search::None, Search::At),
                None => advance(plane, motion, &x, &v, s, dt, false),
            }
        } else {
            advance(plane, motion, &x, &v, s, dt, !contacts.is_empty())
        };
        let tc = match search {
            Search::At(t) => t,
            Search::None => break,
            Search::Unresolved => return None,
        };
        if contacts.len() == max_bounces as usize {
            return None;
        }
        x += v * (tc - s);
        s = tc;
        let n = motion.rotation_at(s) * plane.normal;
        let relative = v - motion.point_velocity(&x, s);
        v -= n * (2.0 * relative.dot(&n));
        contacts.push(MovingContact { time: s, point: x });
    }
    Some(MovingPath {
        end: x + v * (dt - s),
        velocity: v,
        contacts,
    })
}

/// The time (seconds) a particle at rest at `x` (world) first meets `plane` (body frame)
/// within `dt` seconds, from the trigonometric equation `a cos(wt) + b sin(wt) = k`:
/// `Some(None)` when it is not met, and `None` when the equation does not apply (the body
/// translates, does not turn, or turns about an axis that is not parallel to the plane,
/// or the particle is not on the plane's free side).
pub fn turning_plane_contact_at_rest(
    plane: &PlaneSurface,
    motion: &ScrewMotion,
    x: &Point,
    dt: Real,
) -> Option<Option<Real>> {
    let w = motion.angular.norm();
    let n0 = motion.rotation * plane.normal;
    if motion.linear != Vector::zeros() || w == 0.0 || (motion.angular / w).dot(&n0).abs() > 1e-12 {
        return None;
    }
    // With the axis a = w / |w| normal to n0, N(t) = n0 cos(wt) + (a x n0) sin(wt), and
    // the particle's distance from the plane is d . N(t) - k.
    let d = x - motion.pivot_at(0.0);
    let k = (plane.point - motion.pivot).dot(&plane.normal);
    let (a, b) = (d.dot(&n0), d.dot(&(motion.angular / w).cross(&n0)));
    let rho = a.hypot(b);
    if a <= k {
        // On the plane or behind it already: not a contact to come.
        return None;
    }
    if k <= -rho {
        // The plane turns past the particle without reaching it.
        return Some(None);
    }
    // g > 0 while |wt - phi| < alpha: the particle is met when wt = phi + alpha.
    let time = (b.atan2(a) + (k / rho).acos()) / w;
    Some((time <= dt).then_some(time))
}

/// The first contact of the straight world path `x + v (t - s)`, `t` in `(s, dt]`, with
/// `plane` (body frame) of a body moving by `motion`, by conservative advancement. A path
/// that `just_left` the plane at `s` starts at its surface, moving away.
fn advance(
    plane: &PlaneSurface,
    motion: &ScrewMotion,
    x: &Point,
    v: &Vector,
    s: Real,
    dt: Real,
    just_left: bool,
) -> Search {
    let r = (v - motion.linear).norm();
    let w = motion.angular.norm();
    let bound = w * (2.0 * r + w * ((x - motion.pivot_at(s)).norm() + r * (dt - s)));
    let mut a = s;
    let mut skip = just_left;
    for _ in 0..MAX_ADVANCES {
        let xa = x + v * (a - s);
        let g = (motion.to_body(&xa, a) - plane.point).dot(&plane.normal);
        if g <= CONTACT_GAP && !skip {
            return Search::At(a);
        }
        skip = false;
        let g = g.max(0.0);
        let slope = (v - motion.point_velocity(&xa, a)).dot(&(motion.rotation_at(a) * plane.normal));
        // The longest advance over which g(a) + slope t - bound t^2 / 2 stays positive.
        let step = if bound == 0.0 {
            if slope >= 0.0 {
                return Search::None;
            }
            g / -slope
        } else {
            (slope + (slope * slope + 2.0 * bound * g).sqrt()) / bound
        };
        if step.is_nan() || step <= 0.0 {
            return Search::At(a);
        }
        a += step;
        if a > dt {
            return Search::None;
        }
    }
    Search::Unresolved
}
