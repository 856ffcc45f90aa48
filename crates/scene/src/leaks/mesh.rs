//! The tests of a triangle mesh: a shell by segment-triangle hits; a closed solid by its
//! grid's depth and the order of its hits along the segment.

use std::num::NonZeroUsize;

use sdf_grid::math::{Aabb, Point, Real, Vector};
use sdf_grid::mesh::{TriangleBins, closest_point_on_triangle, segment_triangle_hit};
use sdf_grid::{SdfGrid, Side, TriMesh};

use super::Check;
use crate::error::Result;

/// Most triangle bins per axis.
const MAX_BINS_PER_AXIS: NonZeroUsize = NonZeroUsize::new(128).unwrap();
/// Spacing of the grid samples of a mesh solid's depth along a segment, in cell sizes.
const DEPTH_SAMPLE_CELLS: Real = 0.5;
/// Distance beyond `tol` within which a mesh solid looks at triangles, in cell sizes.
const MESH_SOLID_PAD_CELLS: Real = 2.0;

/// A mesh's triangles, binned.
#[derive(Clone, Debug)]
pub(super) struct MeshSurface {
    triangles: Vec<[Point; 3]>,
    /// Unit face normals, out of the solid (as wound, for a shell).
    normals: Vec<Vector>,
    bins: TriangleBins,
    /// For a solid: the body's signed grid (negative inside the solid).
    grid: Option<SdfGrid>,
}

impl MeshSurface {
    /// The triangles of `mesh` with their normals out of the solid of `side`, binned by
    /// the cell size `h`; a solid keeps a copy of `grid`.
    pub(super) fn new(mesh: &TriMesh, side: Side, grid: &SdfGrid, h: Real) -> Result<Self> {
        let solid = side.is_solid();
        // Out of the solid: as wound for a closed mesh of positive volume, flipped for one
        // wound inside out, and flipped again for a container.
        let mut flip = solid && mesh.signed_volume() < 0.0;
        if side == Side::Inverted {
            flip = !flip;
        }
        let triangles: Vec<[Point; 3]> = (0..mesh.triangles().len()).map(|t| mesh.triangle(t)).collect();
        let normals = triangles
            .iter()
            .map(|[a, b, c]| {
                let n = (b - a).cross(&(c - a)).normalize();
                if flip { -n } else { n }
            })
            .collect();
        Ok(Self {
            bins: TriangleBins::new(&triangles, &mesh.bounds().expanded(0.5 * h), h, MAX_BINS_PER_AXIS)?,
            triangles,
            normals,
            grid: solid.then(|| grid.clone()),
        })
    }

    /// Whether the segment `p0`-`p1` (of length `len`) leaks, with the constants of `check`.
    pub(super) fn leaks(&self, p0: &Point, p1: &Point, len: Real, check: &Check) -> bool {
        let d = p1 - p0;
        let Some(grid) = &self.grid else {
            let near = Aabb::new(*p0, *p1).expanded(check.eps);
            return self.bins.visit(&near, |t| {
                segment_triangle_hit(p0, &d, &self.triangles[t as usize]).is_some()
            });
        };
        let h = check.h;
        let near = Aabb::new(*p0, *p1).expanded(check.tol + MESH_SOLID_PAD_CELLS * h);
        let mut candidates = Vec::new();
        self.bins.visit(&near, |t| {
            candidates.push(t);
            false
        });
        if candidates.is_empty() {
            // No surface within the pad: one side all along, and inside means deep.
            return grid.distance(p0) < 0.0;
        }
        // Depth from the grid, sampled along the segment.
        let n = ((len / (DEPTH_SAMPLE_CELLS * h)).ceil() as usize).max(1);
        if (0..=n).any(|i| grid.distance(&(p0 + d * (i as Real / n as Real))) < -check.tol) {
            return true;
        }
        // Passage: an entering hit followed by a leaving one whose normals oppose.
        candidates.sort_unstable();
        candidates.dedup();
        let mut hits: Vec<(Real, u32)> = candidates
            .iter()
            .filter_map(|&t| segment_triangle_hit(p0, &d, &self.triangles[t as usize]).map(|s| (s, t)))
            .collect();
        if hits.is_empty() {
            return false;
        }
        hits.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // (normal, entering) in order along the segment; an end inside the solid stands in
        // with the normal of its nearest triangle.
        let entering = |t: u32| d.dot(&self.normals[t as usize]) < 0.0;
        let mut seq: Vec<(Vector, bool)> = Vec::with_capacity(hits.len() + 2);
        if !entering(hits[0].1) {
            seq.push((self.normals[self.nearest(p0, &candidates) as usize], true));
        }
        seq.extend(hits.iter().map(|&(_, t)| (self.normals[t as usize], entering(t))));
        if entering(hits[hits.len() - 1].1) {
            seq.push((self.normals[self.nearest(p1, &candidates) as usize], false));
        }
        // Runs of hits in one direction (a hit on a shared edge shows up in both
        // triangles); each entering run against the leaving run after it.
        let mut i = 0;
        while i < seq.len() {
            let run_end = |from: usize| {
                let dir = seq[from].1;
                (from..seq.len()).find(|&k| seq[k].1 != dir).unwrap_or(seq.len())
            };
            let j = run_end(i);
            if seq[i].1 && j < seq.len() {
                let k = run_end(j);
                let opposed = seq[i..j]
                    .iter()
                    .any(|(ni, _)| seq[j..k].iter().any(|(nk, _)| ni.dot(nk) < 0.0));
                if opposed {
                    return true;
                }
            }
            i = j;
        }
        false
    }

    /// The box the bins cover: every triangle lies in it (world frame, metres).
    pub(super) fn bounds(&self) -> &Aabb {
        self.bins.bounds()
    }

    /// The candidate triangle nearest to `p` (ties to the lower index).
    fn nearest(&self, p: &Point, candidates: &[u32]) -> u32 {
        let mut best = (Real::INFINITY, candidates[0]);
        for &t in candidates {
            let [a, b, c] = &self.triangles[t as usize];
            let d2 = closest_point_on_triangle(p, a, b, c).distance_squared;
            if d2 < best.0 {
                best = (d2, t);
            }
        }
        best.1
    }
}
