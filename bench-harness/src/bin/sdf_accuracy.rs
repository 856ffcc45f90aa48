//! Accuracy of `sdf_grid::generate::mesh_to_grid` and of the `mesh_to_sdf` crate on the
//! same icosphere and nodes, against the exact sphere distance, with one timed run each.
//!
//! `cargo run --release -p bench-harness --features peers --bin sdf_accuracy -- 64 128`
//! (node counts per axis; 64 and 128 if none are given; each peer run at 256³ takes over
//! half a minute). The band is `|phi| < 3h`, with `phi = |p| - 1` the distance to the true
//! sphere; "all" is every node of the grid. The two fields are also compared with each
//! other, node by node, in the band.

use std::time::Instant;

use anyhow::{Context, bail};
use bench_harness::peer::MeshToSdfCase;
use bench_harness::peer::mesh_to_sdf::SignMethod;
use bench_harness::{SphereError, cube_spec, icosphere, sphere_distance, sphere_error};
use sdf_grid::generate::{MeshSdfOptions, mesh_to_grid};

/// Band half-width, cells.
const BAND_CELLS: f64 = 3.0;

fn main() -> anyhow::Result<()> {
    let mut sizes = std::env::args()
        .skip(1)
        .map(|a| {
            a.parse::<usize>()
                .with_context(|| format!("node count per axis, got {a:?}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    if sizes.is_empty() {
        sizes = vec![64, 128];
    }
    if let Some(&n) = sizes.iter().find(|&&n| n < 8) {
        bail!("need at least 8 nodes per axis, got {n}");
    }
    let mesh = icosphere()?;
    println!(
        "icosphere: {} triangles; band |phi| < {BAND_CELLS}h; errors in metres and in cells (h)",
        mesh.triangles().len()
    );
    println!(
        "| n | h (m) | generator | time (s) | band nodes | band max | band max / h | band mean | all max / h | wrong sign |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut versus = Vec::new();
    for n in sizes {
        let spec = cube_spec(n)?;
        let h = spec.cell_size();
        let band = BAND_CELLS * h;

        let t = Instant::now();
        let (ours, _) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default())?;
        let ours_s = t.elapsed().as_secs_f64();
        let ours_e = sphere_error(&spec, band, |i, j, k| ours.node_value(i, j, k));
        row(n, h, "sdf-grid", ours_s, &ours_e);

        let case = MeshToSdfCase::new(&mesh, &spec);
        for (name, sign) in [
            ("mesh_to_sdf Normal", SignMethod::Normal),
            ("mesh_to_sdf Raycast", SignMethod::Raycast),
        ] {
            let t = Instant::now();
            let peer = case.generate(sign);
            let peer_s = t.elapsed().as_secs_f64();
            let peer_e = sphere_error(&spec, band, |i, j, k| case.value(&peer, i, j, k));
            row(n, h, name, peer_s, &peer_e);

            // The two fields against each other, in the same band.
            let (mut diff, mut flips) = (0.0f64, 0usize);
            let [nx, ny, nz] = spec.dims();
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        if sphere_distance(&spec.node_position(i, j, k)).abs() < band {
                            let (a, b) = (ours.node_value(i, j, k), case.value(&peer, i, j, k));
                            diff = diff.max((a - b).abs());
                            flips += usize::from((a < 0.0) != (b < 0.0));
                        }
                    }
                }
            }
            versus.push(format!(
                "- {n}³, sdf-grid vs {name}, in the band: largest |difference| {diff:.2e} m = {:.4} h, \
                 {flips} sign disagreements",
                diff / h
            ));
        }
    }
    println!();
    for line in versus {
        println!("{line}");
    }
    Ok(())
}

/// One table row.
fn row(n: usize, h: f64, name: &str, secs: f64, e: &SphereError) {
    println!(
        "| {n}³ | {h:.5} | {name} | {secs:.3} | {} | {:.2e} | {:.4} | {:.2e} | {:.3} | {} |",
        e.band_nodes,
        e.band_max,
        e.band_max / h,
        e.band_mean,
        e.all_max / h,
        e.wrong_sign
    );
}
