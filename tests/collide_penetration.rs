//! Integration tests of the push-out baseline: Table 1, the shell leak it is known for,
//! culling and determinism.

use collide_core::math::{Aabb, Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles, PassOptions};
use collide_penetration::{Penetration, PenetrationOptions, Response};
use rand::{Rng, SeedableRng};
use rstest::rstest;
use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape, generate::sample_shape};

fn table1_floor() -> SdfGrid {
    let floor = Shape::Plane {
        point: Point::new(0.0, 4.0, 0.0),
        normal: Vector::y(),
    };
    let spec = GridSpec::covering(
        &Aabb::new(Point::new(-6.0, 0.0, -1.0), Point::new(2.0, 8.0, 1.0)),
        0.05,
    )
    .unwrap();
    sample_shape(&floor, spec).unwrap()
}

/// Table 1 of the paper, column B: the baseline lands on the surface, wherever the exact
/// answer is. (The printed B values differ from these by up to 0.012 m, and dt = 0.01 has
/// a misprinted x, which these cases correct.)
#[rstest]
#[case(0.4, Point::new(-2.0, 4.0, 0.0), 1)]
#[case(0.3, Point::new(-2.5, 4.0, 0.0), 1)]
#[case(0.1, Point::new(-3.5, 4.0, 0.0), 1)]
#[case(0.05, Point::new(-3.75, 4.0, 0.0), 1)]
#[case(0.03, Point::new(-3.85, 4.0, 0.0), 1)]
#[case(0.01, Point::new(-3.95, 4.05, 0.0), 0)]
fn table1_baseline(#[case] dt: Real, #[case] expected: Point, #[case] hits: usize) {
    let grid = table1_floor();
    let body = Body::new(&grid);
    let mut p = vec![Point::new(-4.0, 4.1, 0.0)];
    let mut v = vec![Vector::new(5.0, -5.0, 0.0)];
    let r = Penetration::default()
        .resolve(&body, Particles::new(&mut p, &mut v), dt)
        .unwrap();
    assert_eq!(r.hits, hits);
    assert!((p[0] - expected).norm() < 1e-9, "{:?}", p[0]);
    let exact_y = if hits == 1 {
        4.0 + (5.0 * dt - 0.1)
    } else {
        4.1 - 5.0 * dt
    };
    println!(
        "dt {dt}: baseline ({:.3}, {:.3}), error vs exact {:.6}",
        p[0].x,
        p[0].y,
        (p[0].y - exact_y).abs()
    );
    if hits == 1 {
        assert!((v[0] - Vector::new(5.0, 5.0, 0.0)).norm() < 1e-9, "{:?}", v[0]);
    }
}

#[rstest]
#[case(Response::Reflect, 0.5, 0.0, Vector::new(5.0, 2.5, 0.0))]
#[case(Response::Reflect, 1.0, 0.2, Vector::new(3.0, 5.0, 0.0))]
#[case(Response::RemoveNormal, 1.0, 0.2, Vector::new(5.0, 0.0, 0.0))]
fn velocity_response(
    #[case] response: Response,
    #[case] e: Real,
    #[case] mu: Real,
    #[case] expected: Vector,
) {
    let grid = table1_floor();
    let body = Body::new(&grid).with_restitution(e).with_friction(mu);
    let mut p = vec![Point::new(-4.0, 4.1, 0.0)];
    let mut v = vec![Vector::new(5.0, -5.0, 0.0)];
    let mode = Penetration::new(PenetrationOptions::default().with_response(response));
    mode.resolve(&body, Particles::new(&mut p, &mut v), 0.1).unwrap();
    assert!((v[0] - expected).norm() < 1e-9, "{:?}", v[0]);
}

/// An unsigned membrane y = 0.37 (thickness 1.2 h): the baseline catches an end point
/// within the thickness on the near side, pushes one just past the middle out on the far
/// side, and misses one that lands beyond the shell.
#[test]
fn shell_leaks_as_documented() {
    let h = 0.05;
    let spec = GridSpec::new(Point::new(-1.0, -1.0, -1.0), h, [41, 41, 41]).unwrap();
    let [nx, ny, nz] = spec.dims();
    let mut values = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                values.push((spec.node_position(i, j, k).y - 0.37).abs());
            }
        }
    }
    let grid = SdfGrid::from_values(spec, FieldKind::Unsigned, values).unwrap();
    let t = 1.2 * h;
    let body = Body::new(&grid).with_thickness(t);
    let start = Point::new(0.0, 0.6, 0.0);
    let dt = 0.1;
    // End points: near side within the thickness, past the middle, beyond the shell.
    let ends = [0.37 + 0.5 * t, 0.37 - 0.5 * t, 0.37 - 3.0 * t];
    let mut p = vec![start; 3];
    let mut v: Vec<Vector> = ends
        .iter()
        .map(|&y| Vector::new(0.0, (y - start.y) / dt, 0.0))
        .collect();
    let mut hits = vec![0u32; 3];
    Penetration::default()
        .resolve(&body, Particles::new(&mut p, &mut v).with_hits(&mut hits), dt)
        .unwrap();
    assert_eq!(hits, [1, 1, 0]);
    assert!((p[0].y - (0.37 + t)).abs() < 1e-9, "{:?}", p[0]);
    assert!((p[1].y - (0.37 - t)).abs() < 1e-9, "{:?}", p[1]);
    assert!((p[2].y - ends[2]).abs() < 1e-12, "{:?}", p[2]);
}

fn random_batch(seed: u64, n: usize) -> (Vec<Point>, Vec<Vector>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let p = (0..n)
        .map(|_| {
            Point::new(
                rng.random_range(-0.9..0.9),
                rng.random_range(-0.9..0.9),
                rng.random_range(-0.9..0.9),
            )
        })
        .collect();
    let v = (0..n)
        .map(|_| {
            Vector::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
            )
        })
        .collect();
    (p, v)
}

fn sphere_grid() -> SdfGrid {
    let s = Shape::Sphere {
        center: Point::new(0.05, -0.02, 0.01),
        radius: 0.5,
    };
    let spec = GridSpec::new(Point::new(-1.0, -1.0, -1.0), 2.0 / 48.0, [49, 49, 49]).unwrap();
    sample_shape(&s, spec).unwrap()
}

#[test]
fn culling_changes_nothing() {
    let grid = sphere_grid();
    let body = Body::new(&grid)
        .with_thickness(0.01)
        .with_restitution(0.7)
        .with_friction(0.3);
    let (p0, v0) = random_batch(5, 50_000);
    let run = |cull: bool| {
        let (mut p, mut v) = (p0.clone(), v0.clone());
        let mut h = vec![0u32; p.len()];
        let r = Penetration::default()
            .resolve_with(
                &body,
                Particles::new(&mut p, &mut v).with_hits(&mut h),
                0.02,
                &PassOptions::default().with_cull(cull),
            )
            .unwrap();
        (p, v, h, r)
    };
    let (pa, va, ha, ra) = run(true);
    let (pb, vb, hb, rb) = run(false);
    assert!(ra.culled > 10_000, "{ra:?}");
    assert_eq!(rb.culled, 0);
    assert_eq!(pa, pb);
    assert_eq!(va, vb);
    assert_eq!(ha, hb);
    assert_eq!(ra.hits, rb.hits);
}

#[test]
fn one_and_two_threads_agree_bitwise() {
    let grid = sphere_grid();
    let body = Body::new(&grid)
        .with_thickness(0.01)
        .with_restitution(0.4)
        .with_friction(0.5);
    let (p0, v0) = random_batch(9, 20_000);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (mut p, mut v) = (p0.clone(), v0.clone());
            let mut h = vec![0u32; p.len()];
            let r = Penetration::default()
                .resolve(&body, Particles::new(&mut p, &mut v).with_hits(&mut h), 0.05)
                .unwrap();
            (p, v, h, r)
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a.3.hits > 100);
    let bits = |p: &[Point]| {
        p.iter()
            .flat_map(|q| q.coords.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a.0), bits(&b.0));
    assert_eq!(a.1, b.1);
    assert_eq!(a.2, b.2);
    assert_eq!(a.3, b.3);
}
