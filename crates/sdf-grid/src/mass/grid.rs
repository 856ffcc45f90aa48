//! Mass properties from the solid cells of a signed grid, for a body known only by its
//! field.

use rayon::prelude::*;

use super::{MassProperties, Moments};
use crate::error::{Result, SdfError};
use crate::grid::{FieldKind, SdfGrid};
use crate::math::{Real, Vector, na};

/// Options for [`solid_from_grid`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridMassOptions {
    /// Sub-cells per axis that a cell crossed by the surface is split into (1 to 64); the
    /// error at the surface falls with the square of the sub-cell size.
    pub subdivisions: usize,
}

impl Default for GridMassOptions {
    fn default() -> Self {
        Self { subdivisions: 8 }
    }
}

impl GridMassOptions {
    /// Sets [`GridMassOptions::subdivisions`].
    pub fn with_subdivisions(mut self, subdivisions: usize) -> Self {
        self.subdivisions = subdivisions;
        self
    }
}

/// The mass properties of the solid of unit density where a signed grid's trilinear
/// field is negative.
///
/// A cell whose corners are all negative is solid throughout and one whose corners are all
/// non-negative is empty (the interpolant is a convex blend of its corners); a cell the
/// surface crosses is split into `subdivisions`³ sub-cells, each solid by a fraction taken
/// from the field and its gradient at its centre. Every solid cell or part of a sub-cell
/// adds the moments of a cube.
///
/// Accuracy. The sub-cells leave an error second order in their size: on a field the
/// interpolant reproduces exactly (an octahedron about a node), 8 subdivisions of cells a
/// ninth of its radius meet the closed form to 0.03% in volume and 0.12% in inertia. What
/// remains is the interpolant itself: on a convex body it lies above the true distance,
/// so the solid comes out smaller, by `h²/(2R²)` in volume for a ball of radius `R` and
/// cell size `h`. With 15 to 40 cells across the thinnest part of a box, ball, cylinder,
/// capsule or torus, the closed forms are met to 0.12%–0.22% in volume, 0.2%–0.45% in
/// inertia and 0.03% of the size in centre (`cargo test -p sdf-grid mass::`).
///
/// The sum runs over slabs of cells in parallel and adds them in order, so the result is
/// bitwise the same for any number of threads.
///
/// # Errors
/// [`SdfError::Unsupported`] for an unsigned field (a shell has no inside: see
/// [`super::shell_from_mesh`]) and for a solid that reaches a face of the grid's box, whose
/// mass beyond the grid is unknown; [`SdfError::InvalidShape`] for a subdivision count
/// outside 1 to 64; [`SdfError::NoVolume`] for a grid with no solid in it.
pub fn solid_from_grid(grid: &SdfGrid, opts: &GridMassOptions) -> Result<MassProperties> {
    if grid.kind() != FieldKind::Signed {
        return Err(SdfError::Unsupported {
            what: "the solid mass of an unsigned grid",
            why: "an unsigned field has no inside; give a shell its mass from its mesh's area",
        });
    }
    let n = opts.subdivisions;
    if !(1..=64).contains(&n) {
        return Err(SdfError::InvalidShape(format!(
            "grid mass needs 1 to 64 subdivisions per cell, got {n}"
        )));
    }
    let spec = grid.spec();
    let [nx, ny, nz] = spec.dims();
    let on_face = |i: usize, j: usize, k: usize| {
        i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1
    };
    let reaches_edge =
        (0..nz).any(|k| (0..ny).any(|j| (0..nx).any(|i| on_face(i, j, k) && grid.node_value(i, j, k) < 0.0)));
    if reaches_edge {
        return Err(SdfError::Unsupported {
            what: "the mass of a solid cut by its grid",
            why: "the solid reaches a face of the grid's box, and its mass beyond is unknown \
                  (a container or a plane is unbounded)",
        });
    }
    let bounds = spec.bounds();
    let reference = na::center(&bounds.min, &bounds.max);
    let h = spec.cell_size();
    let slabs: Vec<Moments> = (0..nz - 1)
        .into_par_iter()
        .map(|k| {
            let mut slab = Moments::ZERO;
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let low = spec.node_position(i, j, k) - reference;
                    let v = [0, 1, 2, 3, 4, 5, 6, 7]
                        .map(|c| grid.node_value(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2)));
                    let min = v.iter().copied().fold(Real::INFINITY, Real::min);
                    let max = v.iter().copied().fold(Real::NEG_INFINITY, Real::max);
                    if min >= 0.0 {
                        continue;
                    }
                    if max <= 0.0 {
                        slab.add(&Moments::cube(&(low + Vector::repeat(0.5 * h)), h));
                    } else {
                        slab.add(&crossed_cell(&v, &low, h, n));
                    }
                }
            }
            slab
        })
        .collect();
    let mut moments = Moments::ZERO;
    for slab in &slabs {
        moments.add(slab);
    }
    if moments.volume <= 0.0 {
        return Err(SdfError::NoVolume {
            what: "the grid's solid",
            volume: moments.volume,
        });
    }
    Ok(moments.into_properties(&reference))
}

/// The solid part of one cell the surface crosses (corners `v`, x fastest; lowest corner
/// `low` relative to the reference point; size `h` metres), over `n`³ sub-cells.
///
/// A sub-cell's solid fraction is that of a cube under the plane that matches the
/// trilinear field and its gradient at the cube's centre, taken as a ramp across the
/// cube's width along the gradient: `clamp(1/2 - phi / (s |grad|₁), 0, 1)` for a cube of
/// side `s`. The ramp is exact for a plane along an axis, where counting centres would be
/// wrong by up to half a sub-cell over the whole face, and it leaves the error at the
/// surface second order in `s`.
fn crossed_cell(v: &[Real; 8], low: &Vector, h: Real, n: usize) -> Moments {
    let lerp = |a: Real, b: Real, t: Real| a + t * (b - a);
    let step = 1.0 / n as Real;
    // Differences along z, for the z-derivative at any (x, y).
    let dz = [0, 1, 2, 3].map(|e| v[e + 4] - v[e]);
    let mut weight = 0.0;
    let mut sum = Vector::zeros();
    let mut outer = na::Matrix3::zeros();
    for c in 0..n {
        let tz = (c as Real + 0.5) * step;
        let face = [0, 1, 2, 3].map(|e| lerp(v[e], v[e + 4], tz));
        for b in 0..n {
            let ty = (b as Real + 0.5) * step;
            let (y0, y1) = (lerp(face[0], face[2], ty), lerp(face[1], face[3], ty));
            let (gy0, gy1) = (face[2] - face[0], face[3] - face[1]);
            let (z0, z1) = (lerp(dz[0], dz[2], ty), lerp(dz[1], dz[3], ty));
            for a in 0..n {
                let tx = (a as Real + 0.5) * step;
                let phi = lerp(y0, y1, tx);
                // The gradient in metres per cell, so that `step` is the cube's side.
                let width = step * ((y1 - y0).abs() + lerp(gy0, gy1, tx).abs() + lerp(z0, z1, tx).abs());
                let fraction = if width > 0.0 {
                    (0.5 - phi / width).clamp(0.0, 1.0)
                } else if phi < 0.0 {
                    1.0
                } else {
                    0.0
                };
                if fraction > 0.0 {
                    // Sub-cell centres in units of the cell, offsets from `low`.
                    let t = Vector::new(tx, ty, tz);
                    weight += fraction;
                    sum += t * fraction;
                    outer += t * t.transpose() * fraction;
                }
            }
        }
    }
    if weight == 0.0 {
        return Moments::ZERO;
    }
    // The weighted sub-cubes' moments about `low` in cell units, scaled and shifted; a part
    // cube's own spread is taken as a whole one's.
    let s = step * h;
    let volume = weight * s * s * s;
    let mean = sum * (h / weight);
    let spread =
        outer * (h * h / weight) - mean * mean.transpose() + na::Matrix3::from_diagonal_element(s * s / 12.0);
    let center = low + mean;
    Moments {
        volume,
        first: center * volume,
        second: (spread + center * center.transpose()) * volume,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{MeshSdfOptions, mesh_to_grid, sample_shape};
    use crate::grid::GridSpec;
    use crate::mass::solid_from_mesh;
    use crate::math::{Aabb, Point};
    use crate::mesh::TriMesh;
    use crate::shape::Shape;
    use rstest::rstest;

    fn ball() -> Shape {
        Shape::Sphere {
            center: Point::new(0.1, 0.0, -0.2),
            radius: 0.5,
        }
    }

    fn ball_grid(margin: Real) -> SdfGrid {
        let spec = GridSpec::covering(&ball().bounds().unwrap().expanded(margin), 0.05).unwrap();
        sample_shape(&ball(), spec).unwrap()
    }

    /// The octahedron `|x| + |y| + |z| <= r` about a node: its field is linear in every
    /// cell, so the interpolant is exact and the sub-cells alone make the error.
    fn octahedron(center: Point, r: Real, h: Real) -> SdfGrid {
        let m = (r / h).ceil() as usize + 2;
        let spec = GridSpec::new(center - Vector::repeat(m as Real * h), h, [2 * m + 1; 3]).unwrap();
        let mut values = Vec::with_capacity(spec.node_count());
        for k in 0..2 * m + 1 {
            for j in 0..2 * m + 1 {
                for i in 0..2 * m + 1 {
                    let d = spec.node_position(i, j, k) - center;
                    values.push((d.abs().sum() - r) / 3f64.sqrt());
                }
            }
        }
        SdfGrid::from_values(spec, FieldKind::Signed, values).unwrap()
    }

    #[rstest]
    #[case(1, 1e-1)]
    #[case(4, 5e-3)]
    #[case(8, 1.5e-3)]
    #[case(32, 1.5e-4)]
    fn sub_cells_set_the_error_where_the_field_is_exact(#[case] n: usize, #[case] tolerance: Real) {
        let (center, r) = (Point::new(0.3, -0.1, 0.2), 0.437);
        let grid = octahedron(center, r, 0.05);
        let got = solid_from_grid(&grid, &GridMassOptions::default().with_subdivisions(n)).unwrap();
        let volume = 4.0 / 3.0 * r.powi(3);
        // Each axis carries r²/10 of the mean square distance: I = 2 V r² / 10.
        let inertia = na::Matrix3::from_diagonal_element(0.2 * volume * r * r);
        let gaps = [
            (got.volume - volume).abs() / volume,
            (got.center - center).norm() / r,
            (got.inertia - inertia).norm() / inertia.norm(),
        ];
        assert!(gaps.iter().all(|&g| g <= tolerance), "{gaps:?}");
    }

    #[test]
    fn a_grid_from_a_mesh_meets_the_mesh() {
        let mesh = TriMesh::icosphere(Point::new(0.05, -0.1, 0.2), 0.5, 4).unwrap();
        let spec = GridSpec::covering(&mesh.bounds().expanded(0.1), 0.025).unwrap();
        let (grid, _) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default()).unwrap();
        let got = solid_from_grid(&grid, &GridMassOptions::default()).unwrap();
        let want = solid_from_mesh(&mesh).unwrap();
        assert!((got.volume - want.volume).abs() < 3e-3 * want.volume);
        assert!((got.center - want.center).norm() < 1e-3);
        assert!((got.inertia - want.inertia).norm() < 5e-3 * want.inertia.norm());
    }

    #[test]
    fn the_result_is_the_same_for_any_thread_count() {
        let grid = ball_grid(0.1);
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| solid_from_grid(&grid, &GridMassOptions::default()).unwrap())
        };
        assert_eq!(on(1), on(2));
    }

    #[test]
    fn refuses_what_it_cannot_weigh() {
        let cut = ball_grid(-0.1);
        let e = solid_from_grid(&cut, &GridMassOptions::default()).unwrap_err();
        assert!(e.to_string().contains("reaches a face"), "{e}");

        let grid = ball_grid(0.1);
        let unsigned = SdfGrid::from_values(
            *grid.spec(),
            FieldKind::Unsigned,
            grid.values().iter().map(|v| v.abs()).collect(),
        )
        .unwrap();
        let e = solid_from_grid(&unsigned, &GridMassOptions::default()).unwrap_err();
        assert!(e.to_string().contains("unsigned"), "{e}");

        for n in [0, 65] {
            let opts = GridMassOptions::default().with_subdivisions(n);
            assert!(matches!(
                solid_from_grid(&grid, &opts),
                Err(SdfError::InvalidShape(_))
            ));
        }

        let far = Shape::Sphere {
            center: Point::new(5.0, 0.0, 0.0),
            radius: 0.5,
        };
        let spec = GridSpec::covering(&Aabb::new(Point::origin(), Point::new(1.0, 1.0, 1.0)), 0.1).unwrap();
        let empty = sample_shape(&far, spec).unwrap();
        assert!(matches!(
            solid_from_grid(&empty, &GridMassOptions::default()),
            Err(SdfError::NoVolume { .. })
        ));
    }
}
