//! Collision pass throughput per mode: 1M particles against a sphere on a 128³ grid, in
//! three mixes (all far from the body, 10% approaching it, all approaching it), with the
//! sphere still, translating, or turning about an axis through its centre.

use std::hint::black_box;

use collide_core::math::{Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles, Pose, StepMotion};
use collide_penetration::Penetration;
use collide_predictive::{Predictive, Variant};
use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use harness::reference::random_unit_vector as unit;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sdf_grid::generate::sample_shape;
use sdf_grid::{SdfGrid, Shape};

/// Particles per pass.
const PARTICLES: usize = 1_000_000;
/// Radius of the body, metres (the grid spans [-1.5, 1.5]³ m).
const RADIUS: Real = 0.75;
/// Distance a particle covers in one step, in cells.
const STEP_CELLS: Real = 2.0;
/// Time step, seconds.
const DT: Real = 0.01;
/// Distance a moving body's surface covers in one step, in cells: the translating
/// sphere's centre, or the turning sphere's equator.
const BODY_STEP_CELLS: Real = 1.0;

fn grid() -> SdfGrid {
    let sphere = Shape::Sphere {
        center: Point::origin(),
        radius: RADIUS,
    };
    sample_shape(&sphere, bench_harness::cube_spec(128).expect("spec")).expect("grid")
}

/// A seeded batch: `approaching` of every 10 particles start within one step of the
/// sphere and head into it; the rest sit well clear of it (more than their reach) and move
/// in random directions. Particles are ordered by grid cell, as a particle solver keeps
/// them for its neighbour search.
fn batch(grid: &SdfGrid, approaching_in_10: usize) -> (Vec<Point>, Vec<Vector>) {
    let h = grid.cell_size();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let speed = STEP_CELLS * h / DT;
    let mut p = Vec::with_capacity(PARTICLES);
    let mut v = Vec::with_capacity(PARTICLES);
    for i in 0..PARTICLES {
        let n = unit(&mut rng);
        if i % 10 < approaching_in_10 {
            // Within one step of the surface, heading inwards at up to 60° from the normal.
            let gap = rng.random_range(0.05..0.95) * STEP_CELLS * h;
            p.push(Point::from(n * (RADIUS + gap)));
            let d = (-n + unit(&mut rng) * 0.8).normalize();
            let d = if d.dot(&n) < -0.5 { d } else { -n };
            v.push(d * speed);
        } else {
            // Far: between 8 cells from the surface and the grid's faces.
            let r = rng.random_range(RADIUS + 8.0 * h..1.4);
            p.push(Point::from(n * r));
            v.push(unit(&mut rng) * speed);
        }
    }
    let mut order: Vec<usize> = (0..PARTICLES).collect();
    order.sort_by_cached_key(|&i| bench_harness::cell_index(grid.spec(), &p[i]));
    (
        order.iter().map(|&i| p[i]).collect(),
        order.iter().map(|&i| v[i]).collect(),
    )
}

/// The sphere's motions over the step, by name: still, translating along a diagonal, and
/// turning about a tilted axis through its centre; a moving surface covers
/// [`BODY_STEP_CELLS`] at most.
fn motions(grid: &SdfGrid) -> [(&'static str, Option<StepMotion>); 3] {
    let speed = BODY_STEP_CELLS * grid.cell_size() / DT;
    let motion = |linear: Vector, angular: Vector| {
        StepMotion::new(Pose::identity(), Point::origin(), linear, angular).expect("motion")
    };
    let axis = Vector::new(1.0, 2.0, 2.0) / 3.0;
    [
        ("", None),
        ("-translating", Some(motion(axis * speed, Vector::zeros()))),
        (
            "-rotating",
            Some(motion(Vector::zeros(), axis * (speed / RADIUS))),
        ),
    ]
}

fn passes(c: &mut Criterion) {
    let grid = grid();
    let modes: [(&str, Box<dyn CollisionMode>); 3] = [
        ("penetration", Box::new(Penetration::default())),
        ("predictive-paper", Box::new(Predictive::variant(Variant::Paper))),
        ("predictive", Box::new(Predictive::variant(Variant::Exact))),
    ];
    let mut group = c.benchmark_group("collide_1M_particles_128");
    group.throughput(Throughput::Elements(PARTICLES as u64));
    group.sample_size(20);
    for (mix, approaching) in [("far", 0), ("10pc_approaching", 1), ("all_approaching", 10)] {
        let (p0, v0) = batch(&grid, approaching);
        for (motion_name, motion) in motions(&grid) {
            let body = match motion {
                Some(m) => Body::new(&grid).with_motion(m),
                None => Body::new(&grid),
            };
            for (name, mode) in &modes {
                if approaching == 0 {
                    // Far particles are culled whether the body moves or not.
                    let (mut p, mut v) = (p0.clone(), v0.clone());
                    let r = mode
                        .resolve(&body, Particles::new(&mut p, &mut v), DT)
                        .expect("pass");
                    assert_eq!(
                        r.culled, PARTICLES,
                        "{name}{motion_name}: far particles not culled"
                    );
                }
                let id = BenchmarkId::new(format!("{name}{motion_name}"), mix);
                group.bench_with_input(id, &(), |b, _| {
                    b.iter_batched(
                        || (p0.clone(), v0.clone()),
                        |(mut p, mut v)| {
                            let r = mode
                                .resolve(&body, Particles::new(&mut p, &mut v), DT)
                                .expect("pass");
                            black_box((r, p, v))
                        },
                        BatchSize::LargeInput,
                    );
                });
            }
        }
        // The floor: read and write every position and velocity once.
        group.bench_with_input(BenchmarkId::new("free_move", mix), &(), |b, _| {
            b.iter_batched(
                || (p0.clone(), v0.clone()),
                |(mut p, v)| {
                    use rayon::prelude::*;
                    p.par_iter_mut().zip(v.par_iter()).for_each(|(p, v)| *p += v * DT);
                    black_box((p, v))
                },
                BatchSize::LargeInput,
            );
        });
    }
    group.finish();
}

criterion_group!(benches, passes);
criterion_main!(benches);
