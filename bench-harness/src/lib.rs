//! Shared setup for the benchmarks and accuracy checks: the reference mesh and grids, seeded
//! point sets, and error measurement against the exact sphere.
//!
//! Every benchmark in `benches/` and every check in `src/bin/` builds its inputs through
//! these helpers, so that the numbers in `docs/benchmarks.md` all refer to the same mesh,
//! the same grids and the same points. Inputs are deterministic: point sets come from a
//! seeded [`ChaCha8Rng`], never from the operating system's entropy.
//!
//! The reference case is a closed icosphere of 20,480 triangles (radius 1 m, centred at
//! the origin) on grids of `n³` nodes spanning `[-1.5, 1.5]³` m. Its true-sphere distance
//! `|p| - 1` is known in closed form, which is what makes accuracy measurable without a
//! second implementation to trust.
//!
//! With the `peers` feature, the `peer` module adapts the same case to other crates' APIs.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sdf_grid::math::{Point, Real};
use sdf_grid::{GridSpec, TriMesh};

#[cfg(feature = "peers")]
pub mod peer;

/// Radius of the reference sphere, metres.
pub const SPHERE_RADIUS: Real = 1.0;

/// Subdivisions of the reference icosphere: `20 * 4^5 = 20,480` triangles.
pub const ICOSPHERE_SUBDIVISIONS: u32 = 5;

/// Half the edge of the cube the reference grids span, metres: nodes cover `[-1.5, 1.5]³`.
pub const HALF_EXTENT: Real = 1.5;

/// The reference mesh: a closed, outward-wound icosphere of 20,480 triangles, radius
/// [`SPHERE_RADIUS`] about the origin, vertices exactly on the sphere.
pub fn icosphere() -> sdf_grid::Result<TriMesh> {
    TriMesh::icosphere(Point::origin(), SPHERE_RADIUS, ICOSPHERE_SUBDIVISIONS)
}

/// A grid of `n` nodes per axis spanning `[-HALF_EXTENT, HALF_EXTENT]³` (first and last
/// node on the cube's faces), so the cell size is `h = 2 * HALF_EXTENT / (n - 1)` metres.
pub fn cube_spec(n: usize) -> sdf_grid::Result<GridSpec> {
    let h = 2.0 * HALF_EXTENT / (n.max(2) - 1) as Real;
    GridSpec::new(Point::new(-HALF_EXTENT, -HALF_EXTENT, -HALF_EXTENT), h, [n; 3])
}

/// Exact signed distance from `p` to the reference sphere (not to its icosphere), metres.
pub fn sphere_distance(p: &Point) -> Real {
    p.coords.norm() - SPHERE_RADIUS
}

/// `count` points drawn uniformly from the node box of `spec`, from a [`ChaCha8Rng`]
/// seeded with `seed`.
pub fn random_points(spec: &GridSpec, count: usize, seed: u64) -> Vec<Point> {
    let b = spec.bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            Point::new(
                rng.random_range(b.min.x..b.max.x),
                rng.random_range(b.min.y..b.max.y),
                rng.random_range(b.min.z..b.max.z),
            )
        })
        .collect()
}

/// Linear index of the cell of `spec` that holds `p`, in the grid's own x-fastest order
/// (points outside are clamped to the nearest cell).
pub fn cell_index(spec: &GridSpec, p: &Point) -> usize {
    let dims = spec.dims();
    let origin = spec.origin();
    let inv_h = 1.0 / spec.cell_size();
    let mut ijk = [0usize; 3];
    for a in 0..3 {
        let u = ((p[a] - origin[a]) * inv_h).max(0.0);
        ijk[a] = (u as usize).min(dims[a] - 2);
    }
    ijk[0] + dims[0] * (ijk[1] + dims[1] * ijk[2])
}

/// Sorts `points` by the index of their cell in `spec` ([`cell_index`]), so that
/// consecutive queries read neighbouring node values, as a simulation with particles
/// sorted by cell does.
pub fn sort_by_cell(spec: &GridSpec, points: &mut [Point]) {
    points.sort_by_cached_key(|p| cell_index(spec, p));
}

/// How far a field on a reference grid is from the exact sphere distance, from
/// [`sphere_error`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereError {
    /// Nodes whose exact distance is below the band half-width.
    pub band_nodes: usize,
    /// Largest |value - exact| over the band nodes, metres.
    pub band_max: Real,
    /// Mean |value - exact| over the band nodes, metres.
    pub band_mean: Real,
    /// Largest |value - exact| over every node, metres.
    pub all_max: Real,
    /// Nodes at least one cell from the sphere whose value has the wrong sign.
    pub wrong_sign: usize,
}

/// Compares the node values of a field on `spec` (read through `value(i, j, k)`, metres)
/// with the exact distance to the reference sphere. The band is the set of nodes whose
/// exact distance is below `band` metres in magnitude.
pub fn sphere_error(spec: &GridSpec, band: Real, value: impl Fn(usize, usize, usize) -> Real) -> SphereError {
    let [nx, ny, nz] = spec.dims();
    let h = spec.cell_size();
    let mut e = SphereError {
        band_nodes: 0,
        band_max: 0.0,
        band_mean: 0.0,
        all_max: 0.0,
        wrong_sign: 0,
    };
    let mut band_sum = 0.0;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let exact = sphere_distance(&spec.node_position(i, j, k));
                let v = value(i, j, k);
                let err = (v - exact).abs();
                e.all_max = e.all_max.max(err);
                if exact.abs() < band {
                    e.band_nodes += 1;
                    e.band_max = e.band_max.max(err);
                    band_sum += err;
                }
                if exact.abs() >= h && (v < 0.0) != (exact < 0.0) {
                    e.wrong_sign += 1;
                }
            }
        }
    }
    e.band_mean = band_sum / e.band_nodes.max(1) as Real;
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_spec_spans_the_cube() {
        let s = cube_spec(128).unwrap();
        let b = s.bounds();
        assert!((b.min.x + HALF_EXTENT).abs() < 1e-12);
        assert!((b.max.z - HALF_EXTENT).abs() < 1e-12);
    }

    #[test]
    fn points_are_seeded_and_sorting_keeps_them() {
        let s = cube_spec(16).unwrap();
        let a = random_points(&s, 500, 3);
        assert_eq!(a, random_points(&s, 500, 3));
        let mut sorted = a.clone();
        sort_by_cell(&s, &mut sorted);
        assert!(
            sorted
                .windows(2)
                .all(|w| cell_index(&s, &w[0]) <= cell_index(&s, &w[1]))
        );
        assert_eq!(sorted.len(), a.len());
    }

    #[test]
    fn exact_field_has_no_error() {
        let s = cube_spec(9).unwrap();
        let e = sphere_error(&s, 3.0 * s.cell_size(), |i, j, k| {
            sphere_distance(&s.node_position(i, j, k))
        });
        assert_eq!(e.band_max, 0.0);
        assert_eq!(e.wrong_sign, 0);
        assert!(e.band_nodes > 0);
    }
}
