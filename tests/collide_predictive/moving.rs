//! Moving bodies: translating and turning walls against analytic answers in the moving
//! frame, culling that changes nothing, and walls that sweep resting particles ahead.

use collide_core::math::{Aabb, Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles, PassOptions, Pose, StepMotion, rotation_vector};
use collide_penetration::Penetration;
use collide_predictive::{Predictive, Variant};
use rand::{Rng, SeedableRng};
use sdf_grid::generate::sample_shape;
use sdf_grid::{GridSpec, SdfGrid, Shape};

const H: Real = 0.02;

fn grid(shape: &Shape, lo: Point, hi: Point) -> SdfGrid {
    sample_shape(shape, GridSpec::covering(&Aabb::new(lo, hi), H).unwrap()).unwrap()
}

/// The half-space `x < 0` (a solid wall whose face holds the z axis).
fn wall_through_z_axis() -> SdfGrid {
    let s = Shape::Plane {
        point: Point::origin(),
        normal: Vector::x(),
    };
    grid(&s, Point::new(-1.0, -1.0, -0.1), Point::new(1.0, 1.0, 0.1))
}

fn floor() -> SdfGrid {
    let s = Shape::Plane {
        point: Point::origin(),
        normal: Vector::y(),
    };
    grid(&s, Point::new(-1.0, -1.0, -0.1), Point::new(1.0, 1.0, 0.1))
}

fn translating(v: Vector) -> StepMotion {
    StepMotion::new(Pose::identity(), Point::origin(), v, Vector::zeros()).unwrap()
}

#[test]
fn a_rising_floor_reflects_in_its_own_frame() {
    // Floor rising at 2 m/s, particle falling at 3 m/s: relative speed 5 m/s, contact
    // after 0.02 s, relative velocity reflected, then the floor's velocity added back.
    let g = floor();
    let body = Body::new(&g).with_motion(translating(Vector::new(0.0, 2.0, 0.0)));
    let mut p = vec![Point::new(0.0, 0.1, 0.0)];
    let mut v = vec![Vector::new(1.0, -3.0, 0.0)];
    let r = Predictive::default()
        .resolve(&body, Particles::new(&mut p, &mut v), 0.1)
        .unwrap();
    assert_eq!(r.hits, 1);
    assert!((p[0] - Point::new(0.1, 0.6, 0.0)).norm() < 1e-9, "{}", p[0]);
    assert!((v[0] - Vector::new(1.0, 7.0, 0.0)).norm() < 1e-9, "{}", v[0]);
}

#[test]
fn culling_changes_nothing_against_moving_bodies() {
    let g = wall_through_z_axis();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let motions = [
        translating(Vector::new(-3.0, 1.0, 0.0)),
        StepMotion::new(
            Pose::identity(),
            Point::origin(),
            Vector::zeros(),
            Vector::new(0.0, 0.0, 6.0),
        )
        .unwrap(),
        StepMotion::new(
            Pose::new(
                rotation_vector(&Vector::new(0.0, 0.0, 0.3)),
                Vector::new(0.05, 0.0, 0.0),
            ),
            Point::new(0.0, 0.2, 0.0),
            Vector::new(0.5, 0.0, 0.0),
            Vector::new(0.0, 0.0, -4.0),
        )
        .unwrap(),
    ];
    let n = 20_000;
    let p0: Vec<Point> = (0..n)
        .map(|_| Point::new(rng.random_range(0.0..0.8), rng.random_range(-0.8..0.8), 0.0))
        .collect();
    let v0: Vec<Vector> = (0..n)
        .map(|_| Vector::new(rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0), 0.0))
        .collect();
    let modes: [Box<dyn CollisionMode>; 3] = [
        Box::new(Predictive::default()),
        Box::new(Predictive::variant(Variant::Paper)),
        Box::new(Penetration::default()),
    ];
    for m in &motions {
        let body = Body::new(&g).with_motion(*m);
        for mode in &modes {
            let (mut pa, mut va) = (p0.clone(), v0.clone());
            let (mut pb, mut vb) = (p0.clone(), v0.clone());
            let ra = mode
                .resolve(&body, Particles::new(&mut pa, &mut va), 0.05)
                .unwrap();
            let rb = mode
                .resolve_with(
                    &body,
                    Particles::new(&mut pb, &mut vb),
                    0.05,
                    &PassOptions::default().with_cull(false),
                )
                .unwrap();
            assert!(ra.culled > 0, "{} culled nothing", mode.name());
            assert_eq!(rb.culled, 0);
            assert_eq!(pa, pb, "{}", mode.name());
            assert_eq!(va, vb, "{}", mode.name());
            assert_eq!(ra.hits, rb.hits);
        }
    }
}

#[test]
fn a_turning_wall_meets_a_resting_particle_when_the_trigonometry_says() {
    // The wall x < 0 turns about the z axis at w: a resting particle at (a, b) with b < 0
    // is met when a cos(wt) - b sin(wt)... i.e. when a cos(wt) + b sin(wt) = 0. With
    // restitution 1 its velocity relative to the surface, -w x x_c, is reversed, so it
    // leaves at 2 w x x_c from the contact.
    let g = wall_through_z_axis();
    let w = 3.0;
    let motion = StepMotion::new(
        Pose::identity(),
        Point::origin(),
        Vector::zeros(),
        Vector::z() * w,
    )
    .unwrap();
    let body = Body::new(&g).with_motion(motion);
    let dt = 0.05;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut worst: Real = 0.0;
    let mut starts = Vec::new();
    for _ in 0..2000 {
        let b = -rng.random_range(0.1..0.9);
        // Met within the step: angle atan(a / -b) below w dt.
        let a = -b * (rng.random_range(0.01..0.95) * w * dt).tan();
        starts.push(Point::new(a, b, 0.0));
    }
    let mut p = starts.clone();
    let mut v = vec![Vector::zeros(); p.len()];
    let r = Predictive::default()
        .resolve(&body, Particles::new(&mut p, &mut v), dt)
        .unwrap();
    assert_eq!(r.hits, starts.len());
    for (i, s) in starts.iter().enumerate() {
        let tc = (s.x / -s.y).atan() / w;
        let out = Vector::z().cross(&s.coords) * (2.0 * w);
        let expected = s + out * (dt - tc);
        worst = worst.max((p[i] - expected).norm() / H);
        // A contact within the chord tolerance (1e-3 h) of the true one meets a surface
        // velocity within w times that of the true one, counted twice by the reflection.
        assert!((v[i] - out).norm() < 4.0 * w * 1e-3 * H, "{} vs {}", v[i], out);
    }
    eprintln!("turning wall: worst end error {worst:.2e} h");
    assert!(worst < 2e-3, "worst end error {worst} h");
}

/// A plate 2 cells thick, as an open shell: the unsigned field of a square.
fn plate_shell() -> SdfGrid {
    let s = Shape::Cuboid {
        min: Point::new(-0.001, -0.3, -0.3),
        max: Point::new(0.001, 0.3, 0.3),
    };
    let g = grid(&s, Point::new(-1.0, -0.5, -0.5), Point::new(1.0, 0.5, 0.5));
    let spec = *g.spec();
    let values = g.into_values().into_iter().map(Real::abs).collect();
    SdfGrid::from_values(spec, sdf_grid::FieldKind::Unsigned, values).unwrap()
}

#[test]
fn a_swept_plate_pushes_resting_particles_ahead_and_never_past_itself() {
    // The plate moves 5 cells a step along +x, or turns about the y axis with its tip
    // moving about 5 cells a step, through particles at rest in front of it.
    let g = plate_shell();
    let thickness = 1.2 * H;
    let dt = 0.01;
    let cases = [
        translating(Vector::new(10.0, 0.0, 0.0)),
        StepMotion::new(
            Pose::identity(),
            Point::origin(),
            Vector::zeros(),
            Vector::new(0.0, -35.0, 0.0),
        )
        .unwrap(),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let n = 20_000;
    let starts: Vec<Point> = (0..n)
        .map(|_| {
            Point::new(
                rng.random_range(thickness + 1e-6..0.12),
                rng.random_range(-0.25..0.25),
                rng.random_range(0.02..0.25),
            )
        })
        .collect();
    for motion in cases {
        for restitution in [0.0, 0.5, 1.0] {
            let body = Body::new(&g)
                .with_thickness(thickness)
                .with_restitution(restitution)
                .with_motion(motion);
            let mut p = starts.clone();
            let mut v = vec![Vector::zeros(); n];
            Predictive::default()
                .resolve(&body, Particles::new(&mut p, &mut v), dt)
                .unwrap();
            let end = motion.pose_at(dt);
            for (i, (s, e)) in starts.iter().zip(&p).enumerate() {
                let (qs, qe) = (motion.start().to_body(s), end.to_body(e));
                // On the side it started, and clear of the layer.
                assert!(
                    qe.x > 0.0,
                    "particle {i} from {s} went past the plate to {qe} (body)"
                );
                assert!(qs.x > 0.0);
                assert!(
                    g.distance(&qe) >= thickness - 1e-9,
                    "particle {i} inside the layer"
                );
            }
        }
    }
}

#[test]
fn the_baseline_pushes_out_at_the_end_pose() {
    // A floor rising 3 cells in a step past a resting particle 1 cell above it: the
    // baseline sees the particle 2 cells inside at the end and pushes it onto the floor.
    let g = floor();
    let body = Body::new(&g).with_motion(translating(Vector::new(0.0, 6.0, 0.0)));
    let mut p = vec![Point::new(0.0, H, 0.0)];
    let mut v = vec![Vector::zeros()];
    let r = Penetration::default()
        .resolve(&body, Particles::new(&mut p, &mut v), 0.01)
        .unwrap();
    assert_eq!(r.hits, 1);
    assert!((p[0].y - 0.06).abs() < 1e-9, "{}", p[0]);
    assert!((v[0].y - 12.0).abs() < 1e-9, "{}", v[0]);
}
