//! The tests in closed form: a plane, a sphere, the face rectangles of a shell box, and a
//! solid box by slab clipping.

use sdf_grid::Shape;
use sdf_grid::math::{Point, Real, Vector};

use super::Check;

impl Check {
    /// A plane through `point` with unit `normal` (out of the solid): the signed distance
    /// is linear along the segment, so a shell is met when it changes sign (or is zero) at
    /// the ends, and a solid's deepest point is an end.
    pub(super) fn plane_leaks(&self, point: &Point, normal: &Vector, p0: &Point, p1: &Point) -> bool {
        let (f0, f1) = ((p0 - point).dot(normal), (p1 - point).dot(normal));
        if self.shell {
            !same_strict_side(f0, f1)
        } else {
            f0.min(f1) < -self.tol
        }
    }

    /// A sphere shell or ball (not a container): the distance to the centre is convex along
    /// the segment, least at the centre's projection and greatest at an end.
    pub(super) fn sphere_leaks(&self, center: &Point, radius: Real, p0: &Point, p1: &Point) -> bool {
        let (r0, r1) = ((p0 - center).norm(), (p1 - center).norm());
        let r_min = (closest_on_segment(center, p0, p1) - center).norm();
        if self.shell {
            return r_min <= radius && radius <= r0.max(r1);
        }
        // A ball (containers are marched as fields): deepest at the centre's
        // projection; passage between the roots of the quadratic.
        if r_min < radius - self.tol {
            return true;
        }
        let (d, rel) = (p1 - p0, p0 - center);
        let (a, b, c) = (
            d.norm_squared(),
            2.0 * d.dot(&rel),
            rel.norm_squared() - radius * radius,
        );
        let disc = b * b - 4.0 * a * c;
        if a == 0.0 || disc <= 0.0 {
            return false;
        }
        let root = disc.sqrt();
        let (t_in, t_out) = (
            ((-b - root) / (2.0 * a)).max(0.0),
            ((-b + root) / (2.0 * a)).min(1.0),
        );
        t_in < t_out && (p0 + d * t_in - center).dot(&(p0 + d * t_out - center)) < 0.0
    }

    /// A solid box `min..max`: deeper than `tol` when the segment meets the box shrunk by
    /// `tol - eps` (open), which is where `φ < -tol + eps`; a passage when it enters and leaves
    /// through faces of the same axis on opposite sides, from the slab clip of the
    /// segment (an end inside stands in with its nearest face, as in the march).
    pub(super) fn cuboid_leaks(&self, min: &Point, max: &Point, p0: &Point, p1: &Point) -> bool {
        let d = p1 - p0;
        // Within `eps` of the level counts as reached, as in the march.
        if clip_to_box(p0, &d, min, max, self.eps - self.tol, true).is_some() {
            return true;
        }
        // Open: a segment that only lies in a face or along an edge never enters.
        let Some(clip) = clip_to_box(p0, &d, min, max, 0.0, true) else {
            return false;
        };
        // (axis, side): the outward normal is `side` along `axis`.
        let entry = if clip.t_in > 0.0 {
            Some((clip.in_axis, -d[clip.in_axis].signum()))
        } else {
            nearest_face(p0, min, max)
        };
        let exit = if clip.t_out < 1.0 {
            Some((clip.out_axis, d[clip.out_axis].signum()))
        } else {
            nearest_face(p1, min, max)
        };
        matches!((entry, exit), (Some((a, s)), Some((b, t))) if a == b && s * t < 0.0)
    }
}

/// Whether the segment `p0`-`p1` (of length `len`) meets one of the face rectangles of a
/// shell box; `cuboid` is the box, whose distance culls segments that cannot reach it.
pub(super) fn box_shell_leaks(faces: &[Face], cuboid: &Shape, p0: &Point, p1: &Point, len: Real) -> bool {
    let (f0, f1) = (cuboid.distance(p0).abs(), cuboid.distance(p1).abs());
    if f0 > len || f1 > len {
        return false;
    }
    faces.iter().any(|f| f.meets(p0, p1))
}

/// The part of a segment `p0 + t d`, `t` in `0..=1`, inside the box `min..max` grown by
/// `grow` metres (shrunk where negative), and the axes whose faces bound it.
#[derive(Clone, Copy, Debug)]
struct Clip {
    t_in: Real,
    t_out: Real,
    in_axis: usize,
    out_axis: usize,
}

/// The slab clip of a segment against a box grown by `grow`; `None` when they do not
/// meet. With `open`, only a part of positive length strictly inside counts.
fn clip_to_box(p0: &Point, d: &Vector, min: &Point, max: &Point, grow: Real, open: bool) -> Option<Clip> {
    let mut c = Clip {
        t_in: Real::NEG_INFINITY,
        t_out: Real::INFINITY,
        in_axis: 0,
        out_axis: 0,
    };
    for a in 0..3 {
        let (lo, hi) = (min[a] - grow, max[a] + grow);
        if lo > hi || (open && lo == hi) {
            return None;
        }
        if d[a] == 0.0 {
            let outside = if open {
                p0[a] <= lo || p0[a] >= hi
            } else {
                p0[a] < lo || p0[a] > hi
            };
            if outside {
                return None;
            }
            continue;
        }
        let (t0, t1) = ((lo - p0[a]) / d[a], (hi - p0[a]) / d[a]);
        let (enter, leave) = (t0.min(t1), t0.max(t1));
        if enter > c.t_in {
            (c.t_in, c.in_axis) = (enter, a);
        }
        if leave < c.t_out {
            (c.t_out, c.out_axis) = (leave, a);
        }
    }
    let (a, b) = (c.t_in.max(0.0), c.t_out.min(1.0));
    let meets = if open { a < b } else { a <= b };
    meets.then_some(c)
}

/// The face of the box `min..max` nearest to `p` (inside or on it): (axis, side), the
/// outward normal being `side` (±1) along `axis`; `None` on the mid-plane between the two
/// faces of that axis, where the distance's gradient has no component along it.
fn nearest_face(p: &Point, min: &Point, max: &Point) -> Option<(usize, Real)> {
    let mut best = (Real::INFINITY, 0, 1.0);
    for a in 0..3 {
        for (gap, side) in [(p[a] - min[a], -1.0), (max[a] - p[a], 1.0)] {
            if gap < best.0 {
                best = (gap, a, side);
            }
        }
    }
    let (gap, a, _) = best;
    let tied = (p[a] - min[a]) == gap && (max[a] - p[a]) == gap;
    (!tied).then_some((best.1, best.2))
}

/// Whether `f0` and `f1` are both strictly positive or both strictly negative.
#[inline]
pub(super) fn same_strict_side(f0: Real, f1: Real) -> bool {
    (f0 > 0.0 && f1 > 0.0) || (f0 < 0.0 && f1 < 0.0)
}

/// The point of the segment `p0`-`p1` closest to `c`.
#[inline]
fn closest_on_segment(c: &Point, p0: &Point, p1: &Point) -> Point {
    let d = p1 - p0;
    let len2 = d.norm_squared();
    let t = if len2 > 0.0 {
        ((c - p0).dot(&d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p0 + d * t
}

/// An axis-aligned rectangle at `axis = at`, spanning `lo..hi` on the axes `axis + 1` and
/// `axis + 2` (mod 3), metres.
#[derive(Clone, Copy, Debug)]
pub(super) struct Face {
    axis: usize,
    at: Real,
    lo: [Real; 2],
    hi: [Real; 2],
}

/// The face rectangles of positive area of the box `min..max` (one per axis where the box
/// is flat on it, two otherwise).
pub(super) fn box_faces(min: &Point, max: &Point) -> Vec<Face> {
    let mut faces = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        if max[u] <= min[u] || max[v] <= min[v] {
            continue;
        }
        let face = |at| Face {
            axis,
            at,
            lo: [min[u], min[v]],
            hi: [max[u], max[v]],
        };
        faces.push(face(min[axis]));
        if max[axis] > min[axis] {
            faces.push(face(max[axis]));
        }
    }
    faces
}

impl Face {
    /// Whether the segment `p0`-`p1` meets the rectangle (closed).
    fn meets(&self, p0: &Point, p1: &Point) -> bool {
        let (a, u, v) = (self.axis, (self.axis + 1) % 3, (self.axis + 2) % 3);
        let (d0, d1) = (p0[a] - self.at, p1[a] - self.at);
        if same_strict_side(d0, d1) {
            return false;
        }
        let inside = |x: Real, y: Real| {
            (self.lo[0]..=self.hi[0]).contains(&x) && (self.lo[1]..=self.hi[1]).contains(&y)
        };
        if d0 == d1 {
            // In the face's plane: clip the segment to the rectangle (Liang–Barsky).
            let (mut t0, mut t1) = (0.0, 1.0);
            for (k, axis) in [u, v].into_iter().enumerate() {
                let (start, delta) = (p0[axis], p1[axis] - p0[axis]);
                if delta == 0.0 {
                    if start < self.lo[k] || start > self.hi[k] {
                        return false;
                    }
                    continue;
                }
                let (mut ta, mut tb) = ((self.lo[k] - start) / delta, (self.hi[k] - start) / delta);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = ta.max(t0);
                t1 = tb.min(t1);
                if t0 > t1 {
                    return false;
                }
            }
            return true;
        }
        let t = d0 / (d0 - d1);
        inside(p0[u] + t * (p1[u] - p0[u]), p0[v] + t * (p1[v] - p0[v]))
    }
}
