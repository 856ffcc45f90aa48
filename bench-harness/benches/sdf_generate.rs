//! Generation time of the 20,480-triangle icosphere's field at 64³, 128³ and 256³ nodes:
//! full and band-limited `sdf_grid::generate::mesh_to_grid`, and with `--features peers`
//! the `mesh_to_sdf` crate on the same mesh and nodes.
//!
//! `cargo bench -p bench-harness --features peers --bench sdf_generate`. The peer's 256³
//! case takes over half a minute per run, so it only runs with `THINWALL_BENCH_FULL=1`.

use std::hint::black_box;
use std::time::Duration;

use bench_harness::{cube_spec, icosphere};
use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use sdf_grid::generate::{MeshSdfOptions, mesh_to_grid};

/// Node counts per axis.
const SIZES: [usize; 3] = [64, 128, 256];

/// Band-limited variants: `max_distance` in cells.
const BANDS: [f64; 2] = [4.0, 8.0];

/// Whether to run the slowest peer cases too (`THINWALL_BENCH_FULL=1`).
fn full_run() -> bool {
    std::env::var("THINWALL_BENCH_FULL").is_ok_and(|v| v == "1")
}

/// Ten one-run samples (criterion's minimum), with a measurement time that fits ten runs
/// of about `secs` seconds each.
fn configure(group: &mut BenchmarkGroup<'_, WallTime>, secs: f64) {
    group.sample_size(10);
    group.sampling_mode(SamplingMode::Flat);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs_f64((11.0 * secs).max(1.0)));
}

fn generate(c: &mut Criterion) {
    let mesh = icosphere().expect("reference icosphere");
    let mut group = c.benchmark_group("sdf_generate/icosphere_20480");
    for n in SIZES {
        let spec = cube_spec(n).expect("reference grid");
        let h = spec.cell_size();
        // Rough run times on two cores, seconds.
        configure(&mut group, 2.5 * (n as f64 / 256.0).powi(3) + 0.05);
        let full = MeshSdfOptions::default();
        group.bench_with_input(BenchmarkId::new("thinwall", n), &spec, |b, &spec| {
            b.iter(|| black_box(mesh_to_grid(&mesh, spec, &full).expect("generation")));
        });
        if n >= 128 {
            for cells in BANDS {
                let opts = MeshSdfOptions::default().with_max_distance(cells * h);
                let id = BenchmarkId::new(format!("thinwall_band{cells}h"), n);
                group.bench_with_input(id, &spec, |b, &spec| {
                    b.iter(|| black_box(mesh_to_grid(&mesh, spec, &opts).expect("generation")));
                });
            }
        }
        #[cfg(feature = "peers")]
        {
            use bench_harness::peer::{MeshToSdfCase, mesh_to_sdf::SignMethod};
            let case = MeshToSdfCase::new(&mesh, &spec);
            configure(&mut group, 36.0 * (n as f64 / 256.0).powi(3));
            // Both sign methods where that is cheap; at 256³ only the faster one, and only
            // on request.
            let signs: &[(&str, SignMethod)] = match n {
                ..256 => &[
                    ("mesh_to_sdf_raycast", SignMethod::Raycast),
                    ("mesh_to_sdf_normal", SignMethod::Normal),
                ],
                _ if full_run() => &[("mesh_to_sdf_raycast", SignMethod::Raycast)],
                _ => &[],
            };
            for &(name, sign) in signs {
                group.bench_function(BenchmarkId::new(name, n), |b| {
                    b.iter(|| black_box(case.generate(sign)));
                });
            }
        }
    }
    if !cfg!(feature = "peers") || !full_run() {
        eprintln!(
            "note: the mesh_to_sdf cases need `--features peers`, and its 256³ case THINWALL_BENCH_FULL=1"
        );
    }
    group.finish();
}

criterion_group!(benches, generate);
criterion_main!(benches);
