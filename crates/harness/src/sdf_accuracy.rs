//! The `sdf-grid` accuracy study: analytic sampling, mesh fields against the true sphere,
//! fast-sweeping error beyond the band, signs, and normals from the gradient, per cell size.

use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use sdf_grid::generate::{MeshSdfOptions, mesh_to_grid, sample_shape};
use sdf_grid::math::{Aabb, Point, Real, Vector, na};
use sdf_grid::{GridSpec, SdfGrid, Shape, TriMesh};

use crate::error::Result;
use crate::reference;
use crate::table::Table;

/// What to measure.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SdfAccuracyConfig {
    /// Sphere radius over cell size, one study row each.
    pub cells_per_radius: Vec<Real>,
    /// Icosphere subdivisions (5 gives 20,480 triangles).
    pub subdivisions: u32,
    /// Band nodes checked against a brute-force distance to every triangle.
    pub brute_force_samples: usize,
    /// Surface points at which normals are compared.
    pub normal_samples: usize,
}

impl Default for SdfAccuracyConfig {
    fn default() -> Self {
        Self {
            cells_per_radius: vec![8.0, 16.0, 32.0, 64.0],
            subdivisions: 5,
            brute_force_samples: 1000,
            normal_samples: 20_000,
        }
    }
}

impl SdfAccuracyConfig {
    /// A size that runs in seconds, for CI.
    pub fn quick() -> Self {
        Self {
            cells_per_radius: vec![8.0, 16.0],
            subdivisions: 3,
            brute_force_samples: 200,
            normal_samples: 2000,
        }
    }
}

/// Interpolation error of one sampled analytic shape. (Node values are the exact
/// distance by construction; the integration tests check them against independent
/// formulas to 1e-12 m.)
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AnalyticRow {
    /// Shape name.
    pub shape: String,
    /// Random points compared (within 3 cells of the surface).
    pub points: usize,
    /// Largest |trilinear value - exact distance| at those points, metres.
    pub max_error: Real,
    /// Median of the same, metres.
    pub median_error: Real,
}

/// The icosphere's field at one cell size, against the true sphere (radius 1 m).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeshRow {
    /// Radius over cell size.
    pub cells_per_radius: Real,
    /// Nodes per axis.
    pub nodes_per_axis: usize,
    /// Triangles.
    pub triangles: usize,
    /// The mesh's chordal error (largest gap to the true sphere), in cells.
    pub chordal_error_h: Real,
    /// Largest error against the true sphere within the band, in cells.
    pub band_error_h: Real,
    /// Largest error against a brute-force distance to every triangle, on sampled band
    /// nodes, in cells.
    pub band_vs_brute_force_h: Real,
    /// Largest error beyond the band, outside the solid, in cells.
    pub beyond_band_outside_h: Real,
    /// Median error beyond the band, outside the solid, in cells.
    pub beyond_band_outside_median_h: Real,
    /// Largest error beyond the band, inside the solid (near the medial axis), in cells.
    pub beyond_band_inside_h: Real,
    /// Nodes whose sign differs from the true sphere's, of all nodes.
    pub sign_errors: usize,
}

/// Angle errors of surface normals from the gradient, degrees.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NormalRow {
    /// Radius over cell size.
    pub cells_per_radius: Real,
    /// Which field: `sampled sphere` or `icosphere`.
    pub field: String,
    /// Which gradient: `analytic` (of the trilinear interpolant) or `central`.
    pub gradient: String,
    /// Mean angle error.
    pub mean_deg: Real,
    /// 99th percentile.
    pub p99_deg: Real,
    /// Largest.
    pub max_deg: Real,
}

/// All results of the study.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SdfAccuracy {
    /// What was measured.
    pub config: SdfAccuracyConfig,
    /// Analytic shapes.
    pub analytic: Vec<AnalyticRow>,
    /// Mesh fields.
    pub mesh: Vec<MeshRow>,
    /// Normals.
    pub normals: Vec<NormalRow>,
}

/// Runs the study.
pub fn run(config: &SdfAccuracyConfig) -> Result<SdfAccuracy> {
    let analytic = analytic_rows()?;
    let mesh = TriMesh::icosphere(Point::origin(), 1.0, config.subdivisions)?;
    let mut mesh_rows = Vec::new();
    let mut normals = Vec::new();
    for &cpr in &config.cells_per_radius {
        let h = 1.0 / cpr;
        let spec = GridSpec::covering(
            &Aabb::new(Point::new(-1.5, -1.5, -1.5), Point::new(1.5, 1.5, 1.5)),
            h,
        )?;
        let (grid, _) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default())?;
        mesh_rows.push(mesh_row(&mesh, &grid, cpr, config.brute_force_samples));
        let sphere = Shape::Sphere {
            center: Point::origin(),
            radius: 1.0,
        };
        let sampled = sample_shape(&sphere, spec)?;
        for (field, g) in [("sampled sphere", &sampled), ("icosphere", &grid)] {
            for gradient in ["analytic", "central"] {
                normals.push(normal_row(g, cpr, field, gradient, config.normal_samples));
            }
        }
    }
    Ok(SdfAccuracy {
        config: config.clone(),
        analytic,
        mesh: mesh_rows,
        normals,
    })
}

fn analytic_rows() -> Result<Vec<AnalyticRow>> {
    let c = Point::new(0.05, -0.1, 0.02);
    let shapes = [
        (
            "plane",
            Shape::Plane {
                point: c,
                normal: Vector::new(0.3, 1.0, -0.2),
            },
        ),
        (
            "sphere",
            Shape::Sphere {
                center: c,
                radius: 0.6,
            },
        ),
        (
            "box",
            Shape::Cuboid {
                min: Point::new(-0.5, -0.3, -0.4),
                max: Point::new(0.4, 0.6, 0.2),
            },
        ),
        (
            "oriented box",
            Shape::OrientedBox {
                center: c,
                half_extents: Vector::new(0.5, 0.2, 0.3),
                rotation: na::UnitQuaternion::from_euler_angles(0.3, -0.5, 0.9),
            },
        ),
        (
            "capsule",
            Shape::Capsule {
                a: Point::new(-0.4, 0.1, 0.0),
                b: Point::new(0.3, -0.2, 0.25),
                radius: 0.2,
            },
        ),
        (
            "cylinder",
            Shape::Cylinder {
                a: Point::new(0.1, 0.0, -0.5),
                b: Point::new(0.1, 0.0, 0.4),
                radius: 0.35,
            },
        ),
        (
            "torus",
            Shape::Torus {
                center: c,
                axis: Vector::y(),
                major_radius: 0.55,
                minor_radius: 0.2,
            },
        ),
        (
            "sphere container",
            Shape::Sphere {
                center: c,
                radius: 0.8,
            }
            .inverted(),
        ),
    ];
    let spec = GridSpec::new(Point::new(-1.0, -0.9, -1.1), 0.02, [101, 91, 111])?;
    let h = spec.cell_size();
    let b = spec.bounds();
    shapes
        .into_iter()
        .map(|(name, shape)| {
            let grid = sample_shape(&shape, spec)?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
            let mut errs = Vec::new();
            while errs.len() < 10_000 {
                let p = Point::new(
                    rng.random_range(b.min.x..b.max.x),
                    rng.random_range(b.min.y..b.max.y),
                    rng.random_range(b.min.z..b.max.z),
                );
                let exact = shape.distance(&p);
                if exact.abs() <= 3.0 * h {
                    errs.push((grid.distance(&p) - exact).abs());
                }
            }
            errs.sort_by(Real::total_cmp);
            Ok(AnalyticRow {
                shape: name.into(),
                points: errs.len(),
                max_error: *errs.last().expect("points"),
                median_error: errs[errs.len() / 2],
            })
        })
        .collect()
}

fn point_triangle(p: &Point, t: [Point; 3]) -> Real {
    reference::triangle_distance(p, &t[0], &t[1], &t[2])
}

fn mesh_row(mesh: &TriMesh, grid: &SdfGrid, cpr: Real, samples: usize) -> MeshRow {
    let spec = grid.spec();
    let h = spec.cell_size();
    let band = 3.0 * h;
    let chordal = 1.0
        - (0..mesh.triangles().len())
            .map(|t| point_triangle(&Point::origin(), mesh.triangle(t)))
            .fold(Real::INFINITY, Real::min);
    let [nx, ny, nz] = spec.dims();
    let mut band_err = 0.0f64;
    let mut inside = 0.0f64;
    let mut outside = Vec::new();
    let mut sign_errors = 0;
    let mut band_nodes = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = spec.node_position(i, j, k);
                let exact = p.coords.norm() - 1.0;
                let v = grid.node_value(i, j, k);
                let e = (v - exact).abs();
                if exact.abs() > chordal && (v < 0.0) != (exact < 0.0) {
                    sign_errors += 1;
                }
                if exact.abs() <= band - chordal {
                    band_err = band_err.max(e);
                    band_nodes.push((p, v));
                } else if exact.abs() > band + chordal {
                    if exact > 0.0 {
                        outside.push(e);
                    } else {
                        inside = inside.max(e);
                    }
                }
            }
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let picks: Vec<(Point, Real)> = (0..samples.min(band_nodes.len()))
        .map(|_| band_nodes[rng.random_range(0..band_nodes.len())])
        .collect();
    let brute = picks
        .par_iter()
        .map(|(p, v)| {
            let d = (0..mesh.triangles().len())
                .map(|t| point_triangle(p, mesh.triangle(t)))
                .fold(Real::INFINITY, Real::min);
            (v.abs() - d).abs()
        })
        .reduce(|| 0.0, Real::max);
    outside.sort_by(Real::total_cmp);
    MeshRow {
        cells_per_radius: cpr,
        nodes_per_axis: nx,
        triangles: mesh.triangles().len(),
        chordal_error_h: chordal / h,
        band_error_h: band_err / h,
        band_vs_brute_force_h: brute / h,
        beyond_band_outside_h: outside.last().copied().unwrap_or(0.0) / h,
        beyond_band_outside_median_h: outside.get(outside.len() / 2).copied().unwrap_or(0.0) / h,
        beyond_band_inside_h: inside / h,
        sign_errors,
    }
}

fn normal_row(grid: &SdfGrid, cpr: Real, field: &str, gradient: &str, samples: usize) -> NormalRow {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut errs = Vec::with_capacity(samples);
    while errs.len() < samples {
        let d = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let len = d.norm();
        if !(1e-3..=1.0).contains(&len) {
            continue;
        }
        let n = d / len;
        let p = Point::from(n);
        let g = if gradient == "analytic" {
            grid.gradient(&p)
        } else {
            grid.gradient_central(&p)
        };
        errs.push(g.angle(&n).to_degrees());
    }
    errs.sort_by(Real::total_cmp);
    NormalRow {
        cells_per_radius: cpr,
        field: field.into(),
        gradient: gradient.into(),
        mean_deg: errs.iter().sum::<Real>() / errs.len() as Real,
        p99_deg: errs[(errs.len() * 99) / 100],
        max_deg: *errs.last().expect("samples > 0"),
    }
}

impl SdfAccuracy {
    /// The study as Markdown, for `docs/accuracy.md`.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let mut t = Table::new(["shape", "points", "median error (m)", "max error (m)"]);
        for r in &self.analytic {
            t.row([
                r.shape.clone(),
                r.points.to_string(),
                format!("{:.1e}", r.median_error),
                format!("{:.1e}", r.max_error),
            ]);
        }
        s += "### Analytic shapes sampled at h = 0.02 m: trilinear value within 3 cells of the surface\n\n";
        s += &t.to_markdown();
        let mut t = Table::new([
            "R/h",
            "nodes/axis",
            "triangles",
            "chordal error (h)",
            "band error vs sphere (h)",
            "band vs brute force (h)",
            "beyond band, outside: max (h)",
            "median (h)",
            "beyond band, inside: max (h)",
            "sign errors",
        ]);
        for r in &self.mesh {
            t.row([
                format!("{}", r.cells_per_radius),
                r.nodes_per_axis.to_string(),
                r.triangles.to_string(),
                format!("{:.4}", r.chordal_error_h),
                format!("{:.4}", r.band_error_h),
                format!("{:.1e}", r.band_vs_brute_force_h),
                format!("{:.3}", r.beyond_band_outside_h),
                format!("{:.3}", r.beyond_band_outside_median_h),
                format!("{:.3}", r.beyond_band_inside_h),
                r.sign_errors.to_string(),
            ]);
        }
        s += "\n### Icosphere of radius 1 m over [-1.5, 1.5]³ (band: 3 cells)\n\n";
        s += &t.to_markdown();
        let mut t = Table::new(["R/h", "field", "gradient", "mean (°)", "p99 (°)", "max (°)"]);
        for r in &self.normals {
            t.row([
                format!("{}", r.cells_per_radius),
                r.field.clone(),
                r.gradient.clone(),
                format!("{:.3}", r.mean_deg),
                format!("{:.3}", r.p99_deg),
                format!("{:.3}", r.max_deg),
            ]);
        }
        s += "\n### Normals from the gradient on the surface, against the exact sphere normal\n\n";
        s += &t.to_markdown();
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quick_study_meets_the_documented_bounds() {
        let r = run(&SdfAccuracyConfig::quick()).unwrap();
        let plane = r.analytic.iter().find(|a| a.shape == "plane").unwrap();
        assert!(
            plane.max_error <= 1e-14,
            "a linear field is interpolated exactly: {plane:?}"
        );
        // Curved shapes: second order in h; edges and corners of boxes are first order.
        assert!(
            r.analytic.iter().all(|a| a.median_error <= 0.02 * 0.02),
            "{:?}",
            r.analytic
        );
        for m in &r.mesh {
            assert!(m.band_error_h <= m.chordal_error_h + 1e-9, "{m:?}");
            assert!(m.band_vs_brute_force_h <= 1e-9, "{m:?}");
            assert_eq!(m.sign_errors, 0);
        }
        assert!(r.to_markdown().contains("| 16 |"));
    }
}
