//! Query throughput on the icosphere's 128³ field, one thread: distance, distance with the
//! trilinear gradient, and the central-difference gradient, for a million seeded random
//! points in their drawn order and sorted by cell.
//!
//! `cargo bench -p bench-harness --bench sdf_query`; criterion reports elements (queries)
//! per second, which is per core because every loop runs on the calling thread.

use std::hint::black_box;
use std::time::Duration;

use bench_harness::{cube_spec, icosphere, random_points, sort_by_cell};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use sdf_grid::generate::{MeshSdfOptions, mesh_to_grid};
use sdf_grid::math::{Point, Real};

/// Queries per iteration.
const POINTS: usize = 1_000_000;

/// Seed of the query points.
const SEED: u64 = 0x5DF_0128;

fn queries(c: &mut Criterion) {
    let mesh = icosphere().expect("reference icosphere");
    let spec = cube_spec(128).expect("reference grid");
    let (grid, _) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default()).expect("generation");
    let random = random_points(&spec, POINTS, SEED);
    let mut sorted = random.clone();
    sort_by_cell(&spec, &mut sorted);
    let orders: [(&str, &[Point]); 2] = [("random", &random), ("sorted", &sorted)];

    let mut group = c.benchmark_group("sdf_query/grid128");
    group.throughput(Throughput::Elements(POINTS as u64));
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    group.sample_size(30);
    for (order, points) in orders {
        group.bench_with_input(BenchmarkId::new("distance", order), points, |b, points| {
            b.iter(|| {
                let mut sum: Real = 0.0;
                for p in points {
                    sum += grid.distance(p);
                }
                black_box(sum)
            });
        });
        group.bench_with_input(
            BenchmarkId::new("distance_and_gradient", order),
            points,
            |b, points| {
                b.iter(|| {
                    let mut sum: Real = 0.0;
                    for p in points {
                        let dg = grid.distance_and_gradient(p);
                        sum += dg.distance + dg.gradient.x + dg.gradient.y + dg.gradient.z;
                    }
                    black_box(sum)
                });
            },
        );
        group.bench_with_input(
            BenchmarkId::new("gradient_central", order),
            points,
            |b, points| {
                b.iter(|| {
                    let mut sum: Real = 0.0;
                    for p in points {
                        let g = grid.gradient_central(p);
                        sum += g.x + g.y + g.z;
                    }
                    black_box(sum)
                });
            },
        );
    }
    group.finish();
}

criterion_group!(benches, queries);
criterion_main!(benches);
