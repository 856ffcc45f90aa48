//! Sampling an analytic shape's exact distance at every node.

use rayon::prelude::*;

use crate::error::Result;
use crate::grid::{DEFAULT_MEMORY_LIMIT, FieldKind, GridSpec, SdfGrid, try_filled};
use crate::shape::Shape;

/// A signed grid whose node values are `shape`'s exact distance at each node (so they
/// match it to rounding). No sweeping is needed: the distance is known in closed form.
pub fn sample_shape(shape: &Shape, spec: GridSpec) -> Result<SdfGrid> {
    shape.validate()?;
    spec.check_memory(8, DEFAULT_MEMORY_LIMIT)?;
    let [nx, ny, _] = spec.dims();
    let mut values = try_filled(spec.node_count(), 0.0, spec.dims())?;
    values.par_chunks_mut(nx * ny).enumerate().for_each(|(k, slab)| {
        for j in 0..ny {
            for i in 0..nx {
                slab[i + nx * j] = shape.distance(&spec.node_position(i, j, k));
            }
        }
    });
    SdfGrid::from_values(spec, FieldKind::Signed, values)
}
