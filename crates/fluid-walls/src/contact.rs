//! Contact of a dynamic body with the still walls: points on the body's surface tested
//! against the walls' fields, and impulses that keep them out, found before the body steps.
//!
//! The method is a speculative contact solve. Points on the body's surface (taken once,
//! in its own frame, from its grid) are placed at the body's pose at the start of the
//! step. A point whose gap `g = φ(x) - thickness` to a still wall could close within the
//! step at its velocity becomes a contact with the wall's normal `n = ∇φ / |∇φ|` there.
//! Each contact asks that the point's normal velocity over the step be at least `-g / dt`
//! (it may close the gap, not pass it), or, for a point already inside by `-g`, at least
//! `β (-g) / dt`, so that a small overlap is undone over a few steps rather than flung
//! out at once. Projected Gauss-Seidel over the contacts finds non-negative normal
//! impulses meeting those bounds, with Coulomb friction (the wall's coefficient) bounding
//! each tangential impulse; the impulses are then gathered on the body at their points
//! and the walls take the opposite. With no restitution, a body resting on a floor meets
//! `u_n ≥ 0` at each contact and stays at rest.
//!
//! The bound is linear in the step's velocities, so a body that turns over the step can
//! end its step slightly inside a wall (the chord's deviation from the turning path, of
//! order `|ω|² r dt²`); [`ContactReport::deepest`] measures it after each step.

use rigid::RigidBody;
use sdf_grid::SdfGrid;
use sdf_grid::math::{Matrix3, Point, Real, Vector};

/// Fraction of an overlap undone per step.
const BAUMGARTE: Real = 0.2;

/// Sweeps of the projected Gauss-Seidel solve.
const SWEEPS: usize = 40;

/// At most this many surface points per body: enough for a point every cell on a body
/// of 60 cells across; more are thinned evenly.
const MAX_SAMPLES: usize = 20_000;

/// Points within this many cell sizes of the body's surface are moved onto it and kept.
const BAND_CELLS: Real = 0.5;

/// Points on the surface of a body's contact region (`φ = thickness`), in its own frame,
/// from the nodes of its grid next to that surface, each moved onto it along the
/// gradient. Deterministic: the nodes are taken in storage order and thinned by a fixed
/// stride.
pub(crate) fn surface_samples(grid: &SdfGrid, thickness: Real) -> Vec<Point> {
    let spec = grid.spec();
    let [nx, ny, nz] = spec.dims();
    let h = spec.cell_size();
    let mut points = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let g = grid.node_value(i, j, k) - thickness;
                if g.abs() > BAND_CELLS * h {
                    continue;
                }
                let x = spec.node_position(i, j, k);
                let n = grid.gradient_central(&x);
                let len = n.norm();
                if len > 1e-6 {
                    points.push(x - n * (g / len));
                }
            }
        }
    }
    let stride = points.len().div_ceil(MAX_SAMPLES).max(1);
    points.into_iter().step_by(stride).collect()
}

/// A still wall as a dynamic body's contacts see it.
#[derive(Clone, Copy)]
pub(crate) struct StillWall<'a> {
    /// Its index among the boundary's walls.
    pub index: usize,
    /// Its field (world frame: a still wall's grid frame is the world's).
    pub grid: &'a SdfGrid,
    /// Its contact thickness, metres.
    pub thickness: Real,
    /// Its friction coefficient.
    pub friction: Real,
}

/// What a contact solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactReport {
    /// Contacts that took an impulse.
    pub active: usize,
    /// The deepest overlap of a surface point with a still wall at the end of the step,
    /// metres (0 for none).
    pub deepest: Real,
}

/// A still wall's share of a contact solve: its index, the impulse on the body (N s,
/// world) and the impulse's moment about the world origin (N m s).
pub(crate) type Share = (usize, Vector, Vector);

/// One contact of the solve.
struct Contact {
    wall: usize,
    point: Point,
    /// Offset from the centre of mass, world.
    r: Vector,
    normal: Vector,
    /// The least normal velocity the point may have, m/s.
    bound: Real,
    /// `1 / (1/m + (r×n)·I⁻¹(r×n))`.
    normal_mass: Real,
    friction: Real,
    normal_impulse: Real,
    tangent_impulse: Vector,
}

/// The impulses on `body` (world, N s) that keep its surface points `samples` (body
/// frame) out of the still `walls` over the coming step of `dt` seconds under the loads
/// it has gathered and `gravity`, gathered on the body. Returns each wall's share as
/// `(wall index, impulse on the body, its moment about the world origin)`, and how many
/// contacts took an impulse.
///
/// # Errors
/// An impulse the body refuses (not finite).
pub(crate) fn resolve(
    body: &mut RigidBody,
    samples: &[Point],
    walls: &[StillWall<'_>],
    dt: Real,
    gravity: Vector,
) -> rigid::Result<(Vec<Share>, usize)> {
    if walls.is_empty() || samples.is_empty() {
        return Ok((Vec::new(), 0));
    }
    // The velocities the step would take without contacts.
    let m = body.mass();
    let loads = *body.loads();
    let inverse: Matrix3 = body.world_inverse_inertia();
    let mut v = (body.linear_momentum() + loads.impulse + (loads.force + gravity * m) * dt) / m;
    let mut w = inverse * (body.angular_momentum() + loads.angular_impulse + loads.torque * dt);
    let pose = body.pose();
    let c = body.position();

    let mut contacts = Vec::new();
    for s in samples {
        let x = pose.to_world(s);
        let r = x - c;
        let speed = (v + w.cross(&r)).norm();
        for wall in walls {
            let gap = wall.grid.distance(&x) - wall.thickness;
            // Only points that could reach the wall this step; a cell of slack covers
            // the turning path's departure from its chord.
            if gap > speed * dt + wall.grid.cell_size() {
                continue;
            }
            let n = wall.grid.gradient_central(&x);
            let len = n.norm();
            if len < 1e-6 {
                continue;
            }
            let normal = n / len;
            let bound = if gap >= 0.0 {
                -gap / dt
            } else {
                -BAUMGARTE * gap / dt
            };
            let rn = r.cross(&normal);
            contacts.push(Contact {
                wall: wall.index,
                point: x,
                r,
                normal,
                bound,
                normal_mass: 1.0 / (1.0 / m + rn.dot(&(inverse * rn))),
                friction: wall.friction,
                normal_impulse: 0.0,
                tangent_impulse: Vector::zeros(),
            });
        }
    }
    if contacts.is_empty() {
        return Ok((Vec::new(), 0));
    }
    let apply = |v: &mut Vector, w: &mut Vector, r: &Vector, j: &Vector| {
        *v += j / m;
        *w += inverse * r.cross(j);
    };
    for _ in 0..SWEEPS {
        for ct in &mut contacts {
            let u = v + w.cross(&ct.r);
            let un = u.dot(&ct.normal);
            let total = (ct.normal_impulse + (ct.bound - un) * ct.normal_mass).max(0.0);
            let dj = total - ct.normal_impulse;
            ct.normal_impulse = total;
            apply(&mut v, &mut w, &ct.r, &(ct.normal * dj));
            if ct.friction > 0.0 {
                let u = v + w.cross(&ct.r);
                let ut = u - ct.normal * u.dot(&ct.normal);
                let speed = ut.norm();
                if speed > 0.0 {
                    let t = ut / speed;
                    let rt = ct.r.cross(&t);
                    let tangent_mass = 1.0 / (1.0 / m + rt.dot(&(inverse * rt)));
                    let mut f = ct.tangent_impulse - t * (speed * tangent_mass);
                    let limit = ct.friction * ct.normal_impulse;
                    if f.norm() > limit {
                        f *= limit / f.norm();
                    }
                    let df = f - ct.tangent_impulse;
                    ct.tangent_impulse = f;
                    apply(&mut v, &mut w, &ct.r, &df);
                }
            }
        }
    }
    let mut shares: Vec<Share> = Vec::new();
    let mut active = 0;
    for ct in &contacts {
        let j = ct.normal * ct.normal_impulse + ct.tangent_impulse;
        if j == Vector::zeros() {
            continue;
        }
        active += 1;
        body.apply_impulse_at(j, ct.point)?;
        let moment = ct.point.coords.cross(&j);
        match shares.iter_mut().find(|s| s.0 == ct.wall) {
            Some(s) => {
                s.1 += j;
                s.2 += moment;
            }
            None => shares.push((ct.wall, j, moment)),
        }
    }
    Ok((shares, active))
}

/// How many contacts of the last solve took an impulse and how deep the body's surface
/// points lie in the still walls at its present pose.
pub(crate) fn report(
    body: &RigidBody,
    samples: &[Point],
    walls: &[StillWall<'_>],
    active: usize,
) -> ContactReport {
    let pose = body.pose();
    let mut deepest: Real = 0.0;
    for s in samples {
        let x = pose.to_world(s);
        for wall in walls {
            deepest = deepest.max(wall.thickness - wall.grid.distance(&x));
        }
    }
    ContactReport { active, deepest }
}

#[cfg(test)]
mod tests {
    use collide_core::Pose;
    use collide_predictive::{Predictive, Variant};
    use rstest::rstest;
    use sdf_grid::generate::sample_shape;
    use sdf_grid::math::Aabb;
    use sdf_grid::math::na::UnitQuaternion;
    use sdf_grid::{GridSpec, Shape, mass};
    use sph_core::Boundary;

    use super::*;
    use crate::{SdfWalls, Wall};
    use rigid::STATE_LEN;

    fn grid(shape: &Shape, min: [Real; 3], max: [Real; 3], h: Real) -> SdfGrid {
        let spec = GridSpec::covering(&Aabb::new(Point::from(min), Point::from(max)), h).unwrap();
        sample_shape(shape, spec).unwrap()
    }

    /// A tank floor at y = 0 and a side wall at x = 0.5, both solid half-spaces.
    fn floor_and_side(friction: Real) -> Vec<Wall> {
        let floor = Shape::Plane {
            point: Point::origin(),
            normal: Vector::y(),
        };
        let side = Shape::Plane {
            point: Point::new(0.5, 0.0, 0.0),
            normal: -Vector::x(),
        };
        [floor, side]
            .iter()
            .map(|s| {
                let mut w = Wall::new(grid(s, [-1.0, -0.5, -1.0], [1.0, 1.5, 1.0], 0.02));
                w.friction = friction;
                w
            })
            .collect()
    }

    /// A dynamic wall of `shape` (body frame = world at the start) of 500 kg/m³, with its
    /// start velocities and a turn about its centre of mass.
    fn dynamic(shape: Shape, turn: Vector, v: Vector, w: Vector) -> Wall {
        let b = shape.bounds().unwrap();
        let g = grid(
            &shape,
            (b.min - Vector::repeat(0.05)).into(),
            (b.max + Vector::repeat(0.05)).into(),
            0.01,
        );
        let m = mass::solid_from_shape(&shape)
            .unwrap()
            .with_density(500.0)
            .unwrap();
        let c = Point::from(m.center_of_mass);
        let rotation = UnitQuaternion::from_scaled_axis(turn);
        // Turned about its centre of mass: X = R (x - c) + c.
        let pose = Pose::new(rotation, c.coords - rotation * c.coords);
        let body = RigidBody::new(m, pose).unwrap().with_velocity(v, w).unwrap();
        Wall::new(g).with_body(body)
    }

    /// Step `s` of `dt` seconds of the walls under gravity, with the particles `p`, `v`
    /// of `particle_mass` kg each and no wall pressure.
    fn step(
        walls: &mut SdfWalls,
        s: usize,
        dt: Real,
        particle_mass: Real,
        p: &mut [Point],
        v: &mut [Vector],
    ) {
        walls.set_time(s as Real * dt).unwrap();
        walls
            .push(&sph_core::FluidPush {
                loads: &[],
                dt,
                gravity: Vector::new(0.0, -9.81, 0.0),
                particle_mass,
            })
            .unwrap();
        walls.advance(p, v, dt).unwrap();
    }

    /// Steps the walls with no fluid for `seconds` at `dt`, returning the body's height
    /// at each step.
    fn fall(walls: &mut SdfWalls, dt: Real, seconds: Real) -> Vec<(Real, Vector)> {
        let steps = (seconds / dt).round() as usize;
        let mut track = Vec::with_capacity(steps);
        for s in 0..steps {
            step(walls, s, dt, 0.0, &mut [], &mut []);
            let b = walls.bodies().flatten().next().unwrap();
            track.push((b.position().y, b.linear_velocity()));
        }
        track
    }

    /// Dropped, thrown sideways into the wall and spinning: each comes to rest on the
    /// floor without sinking in by more than a tenth of its cell, and stays there.
    #[rstest]
    #[case::sphere_dropped(
        Shape::Sphere { center: Point::new(0.0, 0.3, 0.0), radius: 0.1 },
        Vector::zeros(), Vector::zeros(), Vector::zeros(), 0.0, 0.1
    )]
    #[case::box_tilted_with_friction(
        Shape::Cuboid { min: Point::new(-0.1, 0.2, -0.05), max: Point::new(0.1, 0.3, 0.05) },
        Vector::new(0.3, 0.2, 0.4), Vector::zeros(), Vector::zeros(), 0.5, 0.05
    )]
    #[case::box_thrown_into_the_side(
        Shape::Cuboid { min: Point::new(0.0, 0.05, -0.05), max: Point::new(0.2, 0.15, 0.05) },
        Vector::zeros(), Vector::new(2.0, 0.0, 0.0), Vector::new(0.0, 3.0, 0.0), 0.3, 0.05
    )]
    fn a_body_comes_to_rest_on_the_floor_without_sinking_in(
        #[case] shape: Shape,
        #[case] turn: Vector,
        #[case] v: Vector,
        #[case] w: Vector,
        #[case] friction: Real,
        #[case] resting_height: Real,
    ) {
        let mut walls = floor_and_side(friction);
        walls.push(dynamic(shape, turn, v, w));
        let mut walls = SdfWalls::new(walls, Box::new(Predictive::variant(Variant::Exact))).unwrap();
        let dt = 0.005;
        let track = fall(&mut walls, dt, 3.0);
        let tolerance = 0.1 * 0.01;
        assert!(
            walls.deepest_contact() < tolerance,
            "sank {} m into a wall",
            walls.deepest_contact()
        );
        // The last second: at rest, on its face (or its bottom), not creeping.
        let rest = &track[track.len() - 200..];
        let (lo, hi) = rest.iter().fold((Real::MAX, Real::MIN), |(lo, hi), (y, _)| {
            (lo.min(*y), hi.max(*y))
        });
        assert!(hi - lo < tolerance, "the height wanders by {} m at rest", hi - lo);
        assert!(
            (lo - resting_height).abs() < 2.0 * tolerance,
            "rests at {lo} m, not {resting_height}"
        );
        let speed = rest.iter().map(|(_, v)| v.norm()).fold(0.0, Real::max);
        assert!(speed < 0.02, "still moving at {speed} m/s");
        let b = walls.bodies().flatten().next().unwrap();
        assert!(b.position().x < 0.5, "passed the side wall: {}", b.position());
        // The walls took what stopped the body: the floor holds its weight.
        let floor = walls.taken()[0].impulse.y;
        assert!(floor < 0.0, "{floor}");
    }

    /// A body saved after the pass in which particles struck it, and before the step that
    /// takes their impulse, goes on as the body that was never saved.
    #[test]
    fn a_body_saved_with_impulses_pending_resumes_bitwise() {
        let build = || {
            let mut walls = floor_and_side(0.2);
            let sphere = Shape::Sphere {
                center: Point::new(0.0, 0.3, 0.0),
                radius: 0.1,
            };
            walls.push(dynamic(sphere, Vector::zeros(), Vector::zeros(), Vector::zeros()));
            SdfWalls::new(walls, Box::new(Predictive::variant(Variant::Exact))).unwrap()
        };
        // A rain falling onto the sphere from just above it.
        let mut p: Vec<Point> = (0..25)
            .map(|i| Point::new(0.02 * (i % 5) as Real - 0.04, 0.42, 0.02 * (i / 5) as Real - 0.04))
            .collect();
        let mut v = vec![Vector::new(0.0, -3.0, 0.0); p.len()];
        let mut straight = build();
        for s in 0..2 {
            step(&mut straight, s, 0.005, 1e-3, &mut p, &mut v);
        }
        let pending = straight.bodies().flatten().next().unwrap().loads().impulse;
        assert!(pending.y < 0.0, "the rain's impulse waits on the body: {pending}");
        let mut resumed = build();
        resumed.set_state(&straight.state()).unwrap();
        let (mut q, mut u) = (p.clone(), v.clone());
        for s in 2..12 {
            step(&mut straight, s, 0.005, 1e-3, &mut p, &mut v);
            step(&mut resumed, s, 0.005, 1e-3, &mut q, &mut u);
        }
        assert_eq!(straight.state(), resumed.state());
        assert_eq!((p, v), (q, u));
        // A saved state of the wrong length, or with a load that is not finite, is refused.
        let mut state = straight.state();
        assert!(resumed.set_state(&state[1..]).is_err());
        state[STATE_LEN] = Real::NAN;
        assert!(resumed.set_state(&state).is_err());
    }
}
