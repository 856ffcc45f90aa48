//! Pass behaviour: refusals, culling, determinism across thread counts, thin shells at
//! long steps, particles that start inside, and the bound on bounces.

use collide_core::math::{Point, Real, Vector};
use collide_core::{Body, CollideError, CollisionMode, Particles, PassOptions};
use collide_predictive::{Predictive, PredictiveOptions, Variant};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rstest::rstest;
use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape, generate::sample_shape};

use super::common::{grid_from, run, unit};

const H: Real = 0.02;

fn spec() -> GridSpec {
    GridSpec::new(Point::new(-24.0 * H, -24.0 * H, -24.0 * H), H, [49, 49, 49]).unwrap()
}

fn container() -> SdfGrid {
    let s = Shape::Sphere {
        center: Point::new(0.003, -0.002, 0.001),
        radius: 20.0 * H,
    };
    sample_shape(&s.inverted(), spec()).unwrap()
}

fn membrane() -> SdfGrid {
    grid_from(spec(), FieldKind::Unsigned, |p| (p.y - 0.0037).abs())
}

fn random_batch(seed: u64, n: usize, reach: Real) -> (Vec<Point>, Vec<Vector>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let lim = 18.0 * H;
    let p = (0..n)
        .map(|_| {
            Point::new(
                rng.random_range(-lim..lim),
                rng.random_range(-lim..lim),
                rng.random_range(-lim..lim),
            )
        })
        .collect();
    let v = (0..n)
        .map(|_| unit(&mut rng) * rng.random_range(0.0..reach))
        .collect();
    (p, v)
}

#[test]
fn refuses_what_it_cannot_do() {
    let shell = membrane();
    let (mut p, mut v) = (vec![Point::origin()], vec![Vector::zeros()]);
    let e = Predictive::default()
        .resolve(
            &Body::new(&shell).with_thickness(0.5 * H),
            Particles::new(&mut p, &mut v),
            0.01,
        )
        .unwrap_err();
    assert!(matches!(e, CollideError::ThicknessBelowResolution { .. }), "{e}");
    let solid = container();
    let body = Body::new(&solid);
    let zero = Predictive::new(PredictiveOptions::default().with_max_bounces(0));
    assert!(matches!(
        zero.resolve(&body, Particles::new(&mut p, &mut v), 0.01),
        Err(CollideError::InvalidOption { .. })
    ));
    let margin = Predictive::new(PredictiveOptions::default().with_contact_margin(0.5));
    assert!(matches!(
        margin.resolve(&body, Particles::new(&mut p, &mut v), 0.01),
        Err(CollideError::InvalidOption { .. })
    ));
    let e = Predictive::default()
        .resolve(&body, Particles::new(&mut p, &mut v), f64::NAN)
        .unwrap_err();
    assert!(matches!(e, CollideError::InvalidTimeStep(_)));
}

#[rstest]
fn one_and_two_threads_agree_bitwise(#[values(Variant::Paper, Variant::Exact)] variant: Variant) {
    let grid = container();
    let body = Body::new(&grid)
        .with_thickness(0.5 * H)
        .with_restitution(0.6)
        .with_friction(0.3);
    let (p0, v0) = random_batch(41, 30_000, 40.0 * H / 0.01);
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (mut p, mut v) = (p0.clone(), v0.clone());
            let mut h = vec![0u32; p.len()];
            let r = Predictive::variant(variant)
                .resolve(&body, Particles::new(&mut p, &mut v).with_hits(&mut h), 0.01)
                .unwrap();
            (p, v, h, r)
        })
    };
    let (a, b) = (go(1), go(2));
    assert!(a.3.hits > 1000, "{:?}", a.3);
    let bits = |p: &[Point], v: &[Vector]| {
        p.iter()
            .flat_map(|q| q.coords.iter().copied())
            .chain(v.iter().flat_map(|w| w.iter().copied()))
            .map(f64::to_bits)
            .collect::<Vec<_>>()
    };
    assert!(bits(&a.0, &a.1) == bits(&b.0, &b.1));
    assert_eq!(a.2, b.2);
    assert_eq!(a.3, b.3);
}

/// Culling must not change any result: the paper variant exactly, and the exact variant
/// as well, since it keeps the free move of a particle without contact bit for bit.
#[rstest]
fn culling_changes_nothing(#[values(Variant::Paper, Variant::Exact)] variant: Variant) {
    let grid = container();
    let body = Body::new(&grid)
        .with_thickness(0.5 * H)
        .with_restitution(0.8)
        .with_friction(0.1);
    let (p0, v0) = random_batch(43, 30_000, 5.0 * H / 0.01);
    let go = |cull: bool| {
        let (mut p, mut v) = (p0.clone(), v0.clone());
        let mut h = vec![0u32; p.len()];
        let r = Predictive::variant(variant)
            .resolve_with(
                &body,
                Particles::new(&mut p, &mut v).with_hits(&mut h),
                0.01,
                &PassOptions::default().with_cull(cull),
            )
            .unwrap();
        (p, v, h, r)
    };
    let (a, b) = (go(true), go(false));
    assert!(a.3.culled > 10_000, "{:?}", a.3);
    assert_eq!(b.3.culled, 0);
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
    assert_eq!(a.2, b.2);
    assert_eq!(a.3.bounces, b.3.bounces);
}

/// Steps of up to 100 cells straight at an unsigned membrane one blur thick: the exact
/// variant keeps every particle on its side.
#[rstest]
#[case(1.0)]
#[case(10.0)]
#[case(100.0)]
fn membrane_holds_at_long_steps(#[case] cells: Real) {
    let grid = membrane();
    let t = 0.9 * H;
    let body = Body::new(&grid)
        .with_thickness(t)
        .with_restitution(0.0)
        .with_friction(0.5);
    let mut rng = ChaCha8Rng::seed_from_u64(47);
    let n = 5000;
    let dt = 0.01;
    let mut p = Vec::new();
    let mut v = Vec::new();
    for i in 0..n {
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        let start = Point::new(
            rng.random_range(-0.3..0.3),
            0.0037 + side * rng.random_range(1.0..4.0) * H,
            rng.random_range(-0.3..0.3),
        );
        let mut d = unit(&mut rng);
        d.y = -side * d.y.abs().max(0.2);
        p.push(start);
        v.push(d.normalize() * (cells * H / dt));
    }
    let sides: Vec<Real> = p.iter().map(|q| (q.y - 0.0037).signum()).collect();
    let mut hits = vec![0; n];
    let r = run(PredictiveOptions::default(), &body, &mut p, &mut v, &mut hits, dt);
    for (q, s) in p.iter().zip(&sides) {
        assert!((q.y - 0.0037) * s >= t - 1e-9, "crossed: {q:?}");
    }
    if cells >= 100.0 {
        assert_eq!(r.hits, n, "{r:?}");
    }
}

#[test]
fn particles_starting_inside_are_projected_and_counted() {
    let s = Shape::Sphere {
        center: Point::new(0.003, -0.002, 0.001),
        radius: 12.0 * H,
    };
    let grid = sample_shape(&s, spec()).unwrap();
    let t = 0.5 * H;
    let body = Body::new(&grid).with_thickness(t).with_restitution(0.5);
    let mut rng = ChaCha8Rng::seed_from_u64(53);
    let n = 2000;
    let mut p: Vec<Point> = (0..n)
        .map(|_| s_center() + unit(&mut rng) * rng.random_range(1.0..12.0) * H)
        .collect();
    let mut v: Vec<Vector> = (0..n)
        .map(|_| unit(&mut rng) * rng.random_range(0.0..3.0))
        .collect();
    let mut hits = vec![0; n];
    let r = run(
        PredictiveOptions::default(),
        &body,
        &mut p,
        &mut v,
        &mut hits,
        0.01,
    );
    assert_eq!(r.started_inside, n);
    assert_eq!(r.projected, n);
    for q in &p {
        assert!(grid.distance(q) >= t - 1e-9 * H, "{q:?}");
        assert!(s.distance(q) >= t - 0.02 * H, "{q:?}");
    }
    assert!(r.max_residual_penetration <= 1e-9 * H, "{r:?}");
}

fn s_center() -> Point {
    Point::new(0.003, -0.002, 0.001)
}

/// Between two floors 1 cell apart (a slot), a step of 100 cells bounces far more than
/// the bound allows: the particle stops at its last contact, still outside both.
#[test]
fn bounce_bound_stops_at_the_last_contact() {
    let grid = grid_from(spec(), FieldKind::Signed, |p| (0.5 * H - p.y.abs()).min(24.0 * H));
    let body = Body::new(&grid).with_thickness(0.1 * H);
    let mut p = vec![Point::new(0.0, 0.0, 0.0)];
    let mut v = vec![Vector::new(0.05, 1.0, 0.0).normalize() * (100.0 * H / 0.01)];
    let mut hits = vec![0; 1];
    let r = run(
        PredictiveOptions::default().with_max_bounces(8),
        &body,
        &mut p,
        &mut v,
        &mut hits,
        0.01,
    );
    assert_eq!(hits[0], 8);
    assert_eq!(r.bounce_limit_reached, 1);
    assert!(grid.distance(&p[0]) >= 0.1 * H);
    assert!((p[0].y.abs() - 0.4 * H).abs() < 1e-6, "{:?}", p[0]);
}
