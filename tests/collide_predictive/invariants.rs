//! Invariants of the exact variant over 10^5 seeded random trajectories per shape, with
//! random restitution and friction in [0, 1]: no particle ends inside a solid or on the far
//! side of a shell it did not go around, speed never grows, no NaN comes out.

use collide_core::Body;
use collide_core::math::{Point, Real, Vector};
use collide_predictive::PredictiveOptions;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rstest::rstest;
use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape, generate::sample_shape};

use super::common::{grid_from, run, unit};

const H: Real = 0.02;
const HALF: Real = 24.0 * H;

#[derive(Clone, Copy, Debug)]
enum Kind {
    Plane,
    TiltedPlane,
    Sphere,
    Container,
    Box,
    Membrane,
}

/// The open square membrane: the patch `|x - X0| <= A`, `|z - Z0| <= A` of the plane
/// `y = Y0`.
const PATCH: (Real, Real, Real, Real) = (0.011, 0.0037, -0.007, 12.0 * H);

fn patch_distance(p: &Point) -> Real {
    let (x0, y0, z0, a) = PATCH;
    let dx = ((p.x - x0).abs() - a).max(0.0);
    let dz = ((p.z - z0).abs() - a).max(0.0);
    (dx * dx + (p.y - y0).powi(2) + dz * dz).sqrt()
}

/// The exact distance to a test body, metres.
type Truth = Box<dyn Fn(&Point) -> Real>;

/// The grid, the thickness, the true distance, and how far the interpolated level set
/// may lie inside the true body (the field's own interpolation error near it).
fn setup(kind: Kind) -> (SdfGrid, Real, Truth, Real) {
    let spec = GridSpec::new(Point::new(-HALF, -HALF, -HALF), H, [49, 49, 49]).unwrap();
    let shape = match kind {
        Kind::Plane => Shape::Plane {
            point: Point::new(0.0, 0.0071, 0.0),
            normal: Vector::y(),
        },
        Kind::TiltedPlane => Shape::Plane {
            point: Point::new(0.003, -0.01, 0.002),
            normal: Vector::new(0.3, 0.9, 0.2),
        },
        Kind::Sphere => Shape::Sphere {
            center: Point::new(0.003, -0.002, 0.001),
            radius: 16.0 * H,
        },
        Kind::Container => Shape::Sphere {
            center: Point::new(0.003, -0.002, 0.001),
            radius: 20.0 * H,
        }
        .inverted(),
        Kind::Box => Shape::Cuboid {
            min: Point::new(-10.0 * H + 0.003, -6.0 * H - 0.004, -8.0 * H + 0.001),
            max: Point::new(10.0 * H + 0.003, 6.0 * H - 0.004, 8.0 * H + 0.001),
        },
        Kind::Membrane => {
            let grid = grid_from(spec, FieldKind::Unsigned, patch_distance);
            return (grid, 1.0 * H, Box::new(patch_distance), 0.25 * H);
        }
    };
    let grid = sample_shape(&shape, spec).unwrap();
    let (t, tol) = match kind {
        Kind::Plane | Kind::TiltedPlane => (0.25 * H, 1e-9),
        Kind::Sphere | Kind::Container => (0.5 * H, 0.02 * H),
        // Near edges and corners the trilinear field overstates the distance by up to
        // about 0.15 h.
        _ => (0.25 * H, 0.25 * H),
    };
    (grid, t, Box::new(move |p: &Point| shape.distance(p)), tol)
}

/// The shortest length of a path from `s` to `e` on opposite sides of the membrane's
/// plane that crosses the plane outside the open patch.
fn way_around(s: &Point, e: &Point) -> Real {
    let (x0, y0, z0, a) = PATCH;
    let f = (s.y - y0) / (s.y - e.y);
    let q = s + (e - s) * f;
    if (q.x - x0).abs() >= a || (q.z - z0).abs() >= a {
        return (e - s).norm();
    }
    let corners = [(-a, -a), (a, -a), (a, a), (-a, a)].map(|(dx, dz)| Point::new(x0 + dx, y0, z0 + dz));
    let mut best = Real::INFINITY;
    for i in 0..4 {
        let (c0, c1) = (corners[i], corners[(i + 1) % 4]);
        let len = |u: Real| {
            let q = c0 + (c1 - c0) * u;
            (q - s).norm() + (e - q).norm()
        };
        // Golden-section search: the length is convex along the edge.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..80 {
            let m1 = hi - (hi - lo) * 0.618_033_988_749_895;
            let m2 = lo + (hi - lo) * 0.618_033_988_749_895;
            if len(m1) < len(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        best = best.min(len(0.5 * (lo + hi)));
    }
    best
}

#[rstest]
fn exact_variant_invariants(
    #[values(
        Kind::Plane,
        Kind::TiltedPlane,
        Kind::Sphere,
        Kind::Container,
        Kind::Box,
        Kind::Membrane
    )]
    kind: Kind,
) {
    let (grid, t, truth, tol) = setup(kind);
    let mut rng = ChaCha8Rng::seed_from_u64(31 + kind as u64);
    let dt = 0.01;
    let (batches, per_batch) = (100, 1000);
    let (mut hit_particles, mut contacts, mut limited) = (0, 0, 0);
    let mut worst_true: Real = Real::INFINITY;
    for _ in 0..batches {
        let e: Real = rng.random_range(0.0..=1.0);
        let mu: Real = rng.random_range(0.0..=1.0);
        let body = Body::new(&grid)
            .with_thickness(t)
            .with_restitution(e)
            .with_friction(mu);
        let (mut p, mut v) = (Vec::with_capacity(per_batch), Vec::with_capacity(per_batch));
        while p.len() < per_batch {
            let lim = HALF - H;
            let s = Point::new(
                rng.random_range(-lim..lim),
                rng.random_range(-lim..lim),
                rng.random_range(-lim..lim),
            );
            if truth(&s) < t + 0.05 * H || grid.distance(&s) < t {
                continue;
            }
            // Half the starts within 4 h of the body, where contacts happen.
            if p.len() % 2 == 0 && truth(&s) > t + 4.0 * H {
                continue;
            }
            // Step lengths log-uniform from 0.01 to 100 cells, cut so the path stays in the grid.
            let room = (0..3).map(|a| HALF - s[a].abs()).fold(Real::INFINITY, Real::min) - 0.5 * H;
            let len = (H * 10f64.powf(rng.random_range(-2.0..2.0))).min(room);
            p.push(s);
            v.push(unit(&mut rng) * (len / dt));
        }
        let (p0, v0) = (p.clone(), v.clone());
        let mut hits = vec![0; per_batch];
        let r = run(PredictiveOptions::default(), &body, &mut p, &mut v, &mut hits, dt);
        hit_particles += r.hits;
        contacts += r.bounces;
        limited += r.bounce_limit_reached;
        assert_eq!(r.started_inside, 0);
        for i in 0..per_batch {
            let (q, w) = (p[i], v[i]);
            assert!(
                q.coords.iter().chain(w.iter()).all(|c| c.is_finite()),
                "NaN from {:?} {:?}",
                p0[i],
                v0[i]
            );
            assert!(
                w.norm() <= v0[i].norm() * (1.0 + 1e-12),
                "speed grew: {:?} -> {w:?}",
                v0[i]
            );
            let phi = grid.distance(&q);
            assert!(
                phi >= t - 1e-9 * H,
                "{kind:?}: ends at phi {phi} < {t}, from {:?} along {:?}",
                p0[i],
                v0[i]
            );
            let d = truth(&q);
            worst_true = worst_true.min(d - t);
            assert!(
                d >= t - tol,
                "{kind:?}: true distance {d} below {t} - {tol}, from {:?} along {:?}",
                p0[i],
                v0[i]
            );
            if matches!(kind, Kind::Membrane) {
                let y0 = PATCH.1;
                if (p0[i].y - y0) * (q.y - y0) < 0.0 {
                    let path = v0[i].norm() * dt;
                    let need = way_around(&p0[i], &q);
                    assert!(
                        need <= path * (1.0 + 1e-9),
                        "went through the membrane: {:?} -> {q:?}",
                        p0[i]
                    );
                }
            }
        }
    }
    println!(
        "{kind:?}: {} paths, {hit_particles} with contact, {contacts} contacts, {limited} at the bounce bound, \
         worst true clearance {:.4} h",
        batches * per_batch,
        worst_true / H
    );
    // The sample must exercise contacts.
    assert!(hit_particles > batches * per_batch / 20, "{hit_particles}");
}
