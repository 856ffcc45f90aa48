//! The reference case in the form the `mesh_to_sdf` crate takes, so that both generators
//! see the same mesh and the same nodes (feature `peers`).
//!
//! `mesh_to_sdf` works in `f32`, places grid "cells" by their centres and stores values
//! z-fastest. A [`MeshToSdfCase`] puts its cell centres on the nodes of our [`GridSpec`]
//! and converts its output back to our x-fastest order outside any timed section.

pub use mesh_to_sdf;

use mesh_to_sdf::{Grid, SignMethod, Topology};
use sdf_grid::math::Real;
use sdf_grid::{GridSpec, TriMesh};

/// A mesh and a grid converted once for `mesh_to_sdf`.
#[derive(Clone, Debug)]
pub struct MeshToSdfCase {
    vertices: Vec<[f32; 3]>,
    indices: Vec<u32>,
    grid: Grid<[f32; 3]>,
    dims: [usize; 3],
}

impl MeshToSdfCase {
    /// Converts `mesh` and `spec`: vertices to `f32`, one `mesh_to_sdf` cell centred on
    /// every node of `spec`.
    pub fn new(mesh: &TriMesh, spec: &GridSpec) -> Self {
        let vertices = mesh
            .vertices()
            .iter()
            .map(|v| [v.x as f32, v.y as f32, v.z as f32])
            .collect();
        let indices = mesh.triangles().iter().flatten().copied().collect();
        let o = spec.origin();
        let h = spec.cell_size() as f32;
        let grid = Grid::new([o.x as f32, o.y as f32, o.z as f32], [h; 3], spec.dims());
        Self {
            vertices,
            indices,
            grid,
            dims: spec.dims(),
        }
    }

    /// Runs `mesh_to_sdf::generate_grid_sdf` with `sign`; values in its own z-fastest order.
    pub fn generate(&self, sign: SignMethod) -> Vec<f32> {
        mesh_to_sdf::generate_grid_sdf(
            &self.vertices,
            Topology::TriangleList(Some(&self.indices)),
            &self.grid,
            sign,
        )
    }

    /// The value at our node `(i, j, k)` in an output of [`MeshToSdfCase::generate`], metres.
    pub fn value(&self, values: &[f32], i: usize, j: usize, k: usize) -> Real {
        let [_, ny, nz] = self.dims;
        values[k + nz * (j + ny * i)] as Real
    }
}
