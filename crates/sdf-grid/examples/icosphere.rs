//! Generates the field of a 20,480-triangle icosphere and prints time and error against
//! the exact sphere, in and beyond the band: `cargo run --release -p sdf-grid --example icosphere -- 128`.

use std::time::Instant;

use sdf_grid::generate::{MeshSdfOptions, mesh_to_grid};
use sdf_grid::math::Point;
use sdf_grid::{GridSpec, TriMesh};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(128);
    let mesh = TriMesh::icosphere(Point::origin(), 1.0, 5)?;
    let h = 3.0 / (n - 1) as f64;
    let spec = GridSpec::new(Point::new(-1.5, -1.5, -1.5), h, [n; 3])?;
    let t = Instant::now();
    let (grid, report) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default())?;
    let secs = t.elapsed().as_secs_f64();
    // Chordal error of the icosphere: the largest gap between a flat triangle and the sphere.
    let mut max_band = 0.0f64;
    let mut max_far = 0.0f64;
    let mut max_out = 0.0f64;
    let (mut over, mut under, mut rel) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = spec.node_position(i, j, k);
                let exact = p.coords.norm() - 1.0;
                let e = (grid.node_value(i, j, k) - exact).abs();
                if exact.abs() <= 3.0 * h {
                    max_band = max_band.max(e);
                } else {
                    max_far = max_far.max(e);
                    if exact > 0.0 {
                        max_out = max_out.max(e);
                    }
                    let s = grid.node_value(i, j, k).abs() - exact.abs();
                    over = over.max(s);
                    under = under.max(-s);
                    rel = rel.max(e / exact.abs());
                }
            }
        }
    }
    println!(
        "{n}^3 h={h:.5}: {secs:.3} s; band error {max_band:.2e} m = {:.4} h; beyond the band: max error {:.3} h ({:.3} h outside), \
         over {:.3} h, under {:.3} h, at most {:.2}% of the true distance; {report:?}",
        max_band / h,
        max_far / h,
        max_out / h,
        over / h,
        under / h,
        100.0 * rel
    );
    Ok(())
}
