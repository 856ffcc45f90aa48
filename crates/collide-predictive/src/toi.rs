//! Time of impact of a straight path against a level set of the interpolated field, by
//! exact per-cell roots along a grid traversal.

use collide_core::math::{Point, Real, Vector};
use sdf_grid::SdfGrid;

use crate::cubic::{Cubic, Linear};

/// The first time `t` in `[0, max_time]` (seconds) at which
/// `grid.distance(start + velocity * t) <= level`, or `None` if there is none.
///
/// The path is walked cell by cell (including the parts outside the grid, where the field
/// is the value at the clamped point); in each cell the trilinear field along the path is
/// a cubic whose first root is found exactly, and cells where its Bernstein coefficients
/// all lie above `level` are settled without solving. So the answer never steps over a root, however
/// long the step and however thin the level set. The returned time is the last one found
/// where the field is still above `level` (up to rounding), so the point it gives is on
/// the free side; it is 0 when the start itself is not above `level`.
///
/// `start` is in metres (world), `velocity` in m/s, `level` in metres.
pub fn time_of_impact(
    grid: &SdfGrid,
    start: &Point,
    velocity: &Vector,
    max_time: Real,
    level: Real,
) -> Option<Real> {
    let unknown = Real::NEG_INFINITY;
    time_of_impact_within(
        grid,
        start,
        velocity,
        velocity.norm(),
        max_time,
        level,
        0.0,
        [unknown; 2],
    )
}

/// [`time_of_impact`] with the root in its cell narrowed only to `tolerance` (in units of
/// the path's parameter across the cell; 0 narrows to rounding): the time returned is
/// still on the free side, within about `tolerance` of the cell's crossing time before
/// the root. For a start that is polished anyway.
///
/// `ends` holds `grid.distance` at the start and at the end of the path where the caller
/// knows them (else minus infinity): with the field's Lipschitz bound they show how long
/// after the start and before the end the path must stay above `level`, and the cells it
/// crosses in those times are not examined. The same bound from the value where the path
/// leaves each examined cell ends the walk once the rest of the path cannot reach `level`.
/// Only cells that cannot hold a root are left out; a path inside the node box is walked
/// from the time it is first not known to be clear, so its first cell is cut there, which
/// moves the answer by rounding (or within `tolerance`) and no more.
pub(crate) fn time_of_impact_within(
    grid: &SdfGrid,
    start: &Point,
    velocity: &Vector,
    speed: Real,
    max_time: Real,
    level: Real,
    tolerance: Real,
    ends: [Real; 2],
) -> Option<Real> {
    first_hit(grid, start, velocity, speed, max_time, level, tolerance, ends).map(|h| h.time)
}

/// A root found by the walk.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Hit {
    /// Seconds from the path's start (see [`time_of_impact_within`]).
    pub time: Real,
    /// The cell it lies in; `None` for a path of zero length.
    pub cell: Option<HitCell>,
}

/// The cell of a root, as the walk saw it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HitCell {
    /// Linear index of the cell's lowest node.
    pub base: usize,
    /// The cell's lowest node per axis.
    pub node: [usize; 3],
    /// The 8 corner values, x fastest, metres.
    pub corners: [Real; 8],
    /// Cell-local coordinates of the path over its span in the cell, per axis, in the
    /// span's parameter `s` in [0, 1].
    pub local: [Linear; 3],
    /// The span, seconds: `s = 0` at `t0`, `s = 1` at `t1`.
    pub t0: Real,
    /// See `t0`.
    pub t1: Real,
    /// The root's parameter in the span.
    pub s: Real,
    /// The trilinear field minus the level along the span, in `s`.
    pub cubic: Cubic,
}

/// [`time_of_impact_within`], also returning the cell of the root.
pub(crate) fn first_hit(
    grid: &SdfGrid,
    start: &Point,
    velocity: &Vector,
    speed: Real,
    max_time: Real,
    level: Real,
    tolerance: Real,
    ends: [Real; 2],
) -> Option<Hit> {
    let mut clear = Clearance::new(grid, start, speed, max_time, level, ends);
    if clear.done() {
        return None;
    }
    let spec = grid.spec();
    let inv_h = 1.0 / spec.cell_size();
    let o = spec.origin();
    let dims = spec.dims();
    let line = Line {
        a: [
            (start.x - o.x) * inv_h,
            (start.y - o.y) * inv_h,
            (start.z - o.z) * inv_h,
        ],
        b: [velocity.x * inv_h, velocity.y * inv_h, velocity.z * inv_h],
        top: [
            (dims[0] as i64 - 1) as Real,
            (dims[1] as i64 - 1) as Real,
            (dims[2] as i64 - 1) as Real,
        ],
    };
    // A path whose ends both lie strictly inside the node box stays inside it (the box is
    // convex): one span, walked without clamping.
    let inside = (0..3).all(|ax| {
        let (a, end, top) = (line.a[ax], line.a[ax] + line.b[ax] * max_time, line.top[ax]);
        a > INSIDE && a < top - INSIDE && end > INSIDE && end < top - INSIDE
    });
    if inside {
        return match march::<true>(grid, &line, 0.0, max_time, level, tolerance, &mut clear) {
            Walk::Hit(h) => Some(h),
            Walk::Clear | Walk::Open => None,
        };
    }
    // Times at which the path enters or leaves the node box along some axis: between two
    // of them each coordinate is either moving or clamped. An axis whose start and end
    // both lie inside the box has none, which settles most paths without a division.
    let mut cuts = [0.0; 8];
    let mut n = 1;
    for ax in 0..3 {
        let (a, end, top) = (line.a[ax], line.a[ax] + line.b[ax] * max_time, line.top[ax]);
        let inside = |u: Real| u > INSIDE && u < top - INSIDE;
        if line.b[ax] != 0.0 && !(inside(a) && inside(end)) {
            for edge in [0.0, top] {
                let t = (edge - a) / line.b[ax];
                if t > 0.0 && t < max_time {
                    cuts[n] = t;
                    n += 1;
                }
            }
        }
    }
    cuts[n] = max_time;
    n += 1;
    if n > 2 {
        cuts[..n].sort_unstable_by(Real::total_cmp);
    }
    for w in 0..n - 1 {
        let (ta, tb) = (cuts[w], cuts[w + 1]);
        if tb > ta && tb > clear.until {
            match march::<false>(grid, &line, ta, tb, level, tolerance, &mut clear) {
                Walk::Hit(t) => return Some(t),
                Walk::Clear => return None,
                Walk::Open => {}
            }
        }
    }
    // A zero-length step: only the start point matters.
    if max_time <= 0.0 && grid.distance(start) <= level {
        return Some(Hit {
            time: 0.0,
            cell: None,
        });
    }
    None
}

/// How far inside the node box (in cells) both ends of a path must lie along an axis for
/// the path to be taken as never leaving it along that axis; far above rounding.
const INSIDE: Real = 1e-6;

/// Margin on the field values that the clearance bound trusts, in cell sizes: far above
/// the rounding of a cell's cubic, far below any distance that matters (a relative margin
/// on the coordinates is added to it).
const CLEARANCE_SLACK: Real = 1e-9;

/// Times before and after which the path is known to stay above the level: from a value
/// `phi` at time `t`, the path cannot be at the level within `(phi - level) / (L |v|)` of
/// `t`, `L` the field's Lipschitz bound (inflated and the value lowered by a margin, so
/// that rounding never makes the bound claim too much).
struct Clearance {
    /// Above the level from the start until this time, seconds (minus infinity while
    /// nothing is known).
    until: Real,
    /// Above the level from this time to the end of the path, seconds.
    from: Real,
    /// `1 / (L |v|)`, or 0 when the path does not move.
    inv_rate: Real,
    /// The margin on values, metres.
    slack: Real,
    /// The level, metres.
    level: Real,
}

impl Clearance {
    fn new(grid: &SdfGrid, start: &Point, speed: Real, max_time: Real, level: Real, ends: [Real; 2]) -> Self {
        let rate = grid.lipschitz() * (1.0 + 1e-9) * speed;
        // Rounding of positions (and of values, which are no larger) grows with the
        // coordinates; the margin covers it on grids far from the origin too.
        let reach = start.coords.amax() + speed * max_time;
        let mut c = Self {
            until: Real::NEG_INFINITY,
            from: max_time,
            inv_rate: if rate > 0.0 && rate.is_finite() {
                1.0 / rate
            } else {
                0.0
            },
            slack: CLEARANCE_SLACK * grid.cell_size() + 1e-13 * reach,
            level,
        };
        c.above(0.0, ends[0]);
        let gap = ends[1] - level - c.slack;
        if gap > 0.0 && c.inv_rate > 0.0 {
            c.from = max_time - gap * c.inv_rate;
        }
        c
    }

    /// Whether the whole path is known to be above the level.
    #[inline]
    fn done(&self) -> bool {
        self.until >= self.from
    }

    /// Takes in that the field is at least `phi` at time `t`.
    #[inline]
    fn above(&mut self, t: Real, phi: Real) {
        let gap = phi - self.level - self.slack;
        if gap > 0.0 {
            let u = t + gap * self.inv_rate;
            if u > self.until {
                self.until = u;
            }
        }
    }
}

/// How a walk over one span ended.
// Returned once per walk, in registers or on the stack; boxing the hit would allocate.
#[allow(clippy::large_enum_variant)]
enum Walk {
    /// A root.
    Hit(Hit),
    /// No root up to the end of the whole path.
    Clear,
    /// No root in this span.
    Open,
}

/// The path in grid index coordinates: `u(t) = a + b t`, nodes at `0..=top`.
struct Line {
    a: [Real; 3],
    b: [Real; 3],
    top: [Real; 3],
}

/// Walks the cells the path crosses over `[ta, tb]`, a span on which each coordinate
/// either moves or stays clamped to a face of the node box. Cells the path leaves before
/// `clear.until` are not read (inside the node box the walk starts at that time, without
/// stepping through them); each cell read raises that bound from the value
/// where the path leaves it, and the walk stops once the path is known to be above the
/// level from there to its end.
fn march<const INSIDE: bool>(
    grid: &SdfGrid,
    line: &Line,
    ta: Real,
    tb: Real,
    level: Real,
    tolerance: Real,
    clear: &mut Clearance,
) -> Walk {
    let dims = grid.spec().dims();
    let values = grid.values();
    let strides = [1, dims[0], dims[0] * dims[1]];
    let tm = 0.5 * (ta + tb);
    let start = if INSIDE && clear.until > ta {
        clear.until.min(tb)
    } else {
        ta
    };
    // Per axis `u(t) = a + b t`, with `b = 0` where the coordinate is clamped to a face.
    let mut a = line.a;
    let mut b = line.b;
    let mut inv_b = [0.0; 3];
    let mut cell = [0i64; 3];
    // The cell's lowest node as a float, and `1 - a` or `-a`: the time the path leaves
    // the cell along an axis is then `(node + face) * inv_b`.
    let mut node = [0.0; 3];
    let mut face = [0.0; 3];
    let mut next = [Real::INFINITY; 3];
    for ax in 0..3 {
        if INSIDE {
            // The caller checked that the path stays strictly inside the node box; the walk
            // starts where the path is not yet known to be clear.
            cell[ax] = (a[ax] + b[ax] * start) as i64;
        } else {
            let um = a[ax] + b[ax] * tm;
            let top = line.top[ax];
            let u0 = if b[ax] == 0.0 || um < 0.0 || um > top {
                (a[ax], b[ax]) = (um.clamp(0.0, top), 0.0);
                a[ax]
            } else {
                (a[ax] + b[ax] * ta).clamp(0.0, top)
            };
            cell[ax] = (u0 as i64).min(dims[ax] as i64 - 2);
        }
        node[ax] = cell[ax] as Real;
        if b[ax] != 0.0 {
            inv_b[ax] = 1.0 / b[ax];
            face[ax] = if b[ax] > 0.0 { 1.0 - a[ax] } else { -a[ax] };
            next[ax] = (node[ax] + face[ax]) * inv_b[ax];
        }
    }
    let mut base =
        cell[0] as usize * strides[0] + cell[1] as usize * strides[1] + cell[2] as usize * strides[2];
    let mut t0 = start;
    loop {
        if t0 >= clear.from {
            return Walk::Clear;
        }
        let mut k = 0;
        for ax in 1..3 {
            if next[ax] < next[k] {
                k = ax;
            }
        }
        let t1 = if next[k] < tb { next[k] } else { tb };
        if t1 > t0 && t1 > clear.until {
            let v = corners(values, base, strides);
            let span = t1 - t0;
            let local: [Linear; 3] =
                std::array::from_fn(|ax| Linear(a[ax] + b[ax] * t0 - node[ax], b[ax] * span));
            let mut cubic = Cubic::trilinear(&v, local[0], local[1], local[2]);
            cubic.0[0] -= level;
            if let Some(s) = cubic.first_nonpositive_within(tolerance) {
                return Walk::Hit(Hit {
                    time: t0 + s * span,
                    cell: Some(HitCell {
                        base,
                        node: cell.map(|c| c as usize),
                        corners: v,
                        local,
                        t0,
                        t1,
                        s,
                        cubic,
                    }),
                });
            }
            // The cubic at the cell's far end is the field where the path leaves it.
            let [c0, c1, c2, c3] = cubic.0;
            clear.above(t1, c0 + c1 + c2 + c3 + level);
            if clear.done() {
                return Walk::Clear;
            }
        }
        if next[k] >= tb {
            return Walk::Open;
        }
        // Step into the neighbour along axis k. Rounding may put the last crossing just
        // before tb; then the cell stays and the walk finishes in it, leaving no gap. A path
        // strictly inside the node box never reaches its faces, so it always steps.
        let up = b[k] > 0.0;
        if up && (INSIDE || cell[k] + 2 < dims[k] as i64) {
            cell[k] += 1;
            node[k] += 1.0;
            base += strides[k];
            next[k] = (node[k] + face[k]) * inv_b[k];
        } else if !up && (INSIDE || cell[k] > 0) {
            cell[k] -= 1;
            node[k] -= 1.0;
            base -= strides[k];
            next[k] = (node[k] + face[k]) * inv_b[k];
        } else {
            next[k] = Real::INFINITY;
        }
        if t1 > t0 {
            t0 = t1;
        }
    }
}

/// The 8 corners of the cell at `base`, x fastest; one bounds check for all.
#[inline(always)]
fn corners(v: &[Real], base: usize, s: [usize; 3]) -> [Real; 8] {
    let (sx, sy, sz) = (s[0], s[1], s[2]);
    let v = &v[base..base + sz + sy + sx + 1];
    [
        v[0],
        v[sx],
        v[sy],
        v[sy + sx],
        v[sz],
        v[sz + sx],
        v[sz + sy],
        v[sz + sy + sx],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use collide_core::math::Aabb;
    use rand::{Rng, SeedableRng};
    use rstest::rstest;
    use sdf_grid::{FieldKind, GridSpec, Shape, generate::sample_shape};

    fn sphere() -> SdfGrid {
        let s = Shape::Sphere {
            center: Point::new(0.03, -0.01, 0.02),
            radius: 0.5,
        };
        sample_shape(
            &s,
            GridSpec::new(Point::new(-1.0, -1.0, -1.0), 2.0 / 40.0, [41, 41, 41]).unwrap(),
        )
        .unwrap()
    }

    /// Brute force: sample the path densely and find the first sample at or below level.
    fn sampled(grid: &SdfGrid, p: &Point, v: &Vector, tmax: Real, level: Real) -> Option<Real> {
        let n = 20_000;
        (0..=n)
            .map(|i| tmax * i as Real / n as Real)
            .find(|t| grid.distance(&(p + v * *t)) <= level)
    }

    #[test]
    fn agrees_with_dense_sampling() {
        let grid = sphere();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for _ in 0..400 {
            let p = Point::new(
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
            );
            let v = Vector::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            );
            let level = rng.random_range(0.0..0.2);
            let got = time_of_impact(&grid, &p, &v, 1.0, level);
            let want = sampled(&grid, &p, &v, 1.0, level);
            match (got, want) {
                (None, None) => {}
                (Some(g), Some(w)) => assert!(g <= w + 1e-12 && g >= w - 1e-4 - 1e-12, "{g} vs {w}"),
                (Some(g), None) => {
                    // A dip between samples: the point found must be on the level set.
                    assert!((grid.distance(&(p + v * g)) - level).abs() < 1e-6, "{g}");
                }
                (None, Some(w)) => panic!("missed a root at {w} from {p:?} along {v:?}"),
            }
            if let Some(g) = got
                && g > 0.0
            {
                assert!(grid.distance(&(p + v * g)) >= level - 1e-12);
            }
        }
    }

    #[test]
    fn known_end_distances_change_only_rounding() {
        // The distances at the ends only let the walk leave out cells that cannot hold a
        // root, and start in the cell where the path is first not known to be clear: the
        // answer is the one of the walk that reads every cell, up to the rounding of that
        // cell's parameter (and the tolerance the root is narrowed to).
        let grid = sphere();
        let h = grid.cell_size();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20_000 {
            let p = Point::new(
                rng.random_range(-1.2..1.2),
                rng.random_range(-1.2..1.2),
                rng.random_range(-1.2..1.2),
            );
            let v = Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ) * rng.random_range(0.01..2.0);
            let level = rng.random_range(0.0..0.1);
            let tmax = rng.random_range(0.0..1.0);
            let ends = [grid.distance(&p), grid.distance(&(p + v * tmax))];
            for tolerance in [0.0, 1e-4] {
                let unknown = [Real::NEG_INFINITY; 2];
                let all = time_of_impact_within(&grid, &p, &v, v.norm(), tmax, level, tolerance, unknown);
                let known = time_of_impact_within(&grid, &p, &v, v.norm(), tmax, level, tolerance, ends);
                let gap = |t: Real| grid.distance(&(p + v * t)) - level;
                match (all, known) {
                    (Some(a), Some(b)) => {
                        let apart = (a - b).abs() * v.norm();
                        assert!(apart <= (4.0 * tolerance + 1e-9) * h, "{p:?} {v:?}: {a} vs {b}");
                        // On the free side, unless the start itself is not (time 0).
                        let free = |t: Real| t == 0.0 || gap(t) >= -1e-12;
                        assert!(free(a) && free(b), "{p:?} {v:?}: {a} {b}");
                        hits += 1;
                    }
                    (None, None) => misses += 1,
                    // Only a path that touches the level to rounding may be seen by one.
                    (Some(t), None) | (None, Some(t)) => assert!(gap(t).abs() < 1e-12, "{p:?} {v:?}: {t}"),
                }
            }
        }
        assert!(hits > 2_000 && misses > 2_000, "{hits} {misses}");
    }

    #[rstest]
    #[case(1.0)]
    #[case(10.0)]
    #[case(100.0)]
    #[case(1000.0)]
    fn thin_shell_is_never_stepped_over(#[case] cells: Real) {
        // Unsigned field of the plane x = 0.013 (between nodes); level just above the blur.
        let h = 0.02;
        let spec = GridSpec::new(Point::new(-0.5, -0.5, -0.5), h, [51, 51, 51]).unwrap();
        let [nx, ny, nz] = spec.dims();
        let mut values = Vec::with_capacity(nx * ny * nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    values.push((spec.node_position(i, j, k).x - 0.013).abs());
                }
            }
        }
        let grid = SdfGrid::from_values(spec, FieldKind::Unsigned, values).unwrap();
        let level = 0.87 * h;
        let dir = Vector::new(1.0, 0.3, 0.2).normalize();
        let target = Point::new(0.013 - level, 0.1, -0.05);
        // The level set is met half way along a step of `cells` cells.
        let start = target - dir * (0.5 * cells * h);
        let speed = cells * h;
        let t = time_of_impact(&grid, &start, &(dir * speed), 1.0, level).unwrap();
        let hit = start + dir * speed * t;
        assert!((t - 0.5).abs() < 1e-9, "{t}");
        assert!((hit.x - target.x).abs() < 1e-12, "{hit:?}");
    }

    #[test]
    fn paths_outside_the_grid_see_the_clamped_field() {
        // A floor y = 0 in a small box; a path that starts outside the box in x and z.
        let floor = Shape::Plane {
            point: Point::origin(),
            normal: Vector::y(),
        };
        let spec = GridSpec::covering(
            &Aabb::new(Point::new(-0.2, -0.2, -0.2), Point::new(0.2, 0.2, 0.2)),
            0.05,
        )
        .unwrap();
        let grid = sample_shape(&floor, spec).unwrap();
        let start = Point::new(-3.0, 1.0, 2.0);
        let v = Vector::new(2.0, -1.0, -1.0);
        let t = time_of_impact(&grid, &start, &v, 2.0, 0.0).unwrap();
        assert!((t - 1.0).abs() < 1e-12, "{t}");
        assert!(time_of_impact(&grid, &start, &v, 0.9, 0.0).is_none());
        // Starting inside: time 0.
        assert_eq!(
            time_of_impact(&grid, &Point::new(0.0, -0.1, 0.0), &v, 1.0, 0.0),
            Some(0.0)
        );
        // Standing still above the floor.
        assert!(time_of_impact(&grid, &Point::new(0.0, 0.1, 0.0), &Vector::zeros(), 1.0, 0.0).is_none());
    }
}
