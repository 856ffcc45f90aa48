//! Triangle mesh to grid: exact point-triangle distances in a narrow band around the
//! surface, the sign from angle-weighted pseudonormals, fast sweeping for the rest, and a
//! flood fill that carries the band's sign to every node.

use std::collections::VecDeque;

use rayon::prelude::*;

use super::sweep::{SweepOptions, SweepReport, fast_sweep};
use crate::error::{Result, SdfError};
use crate::grid::{DEFAULT_MEMORY_LIMIT, FieldKind, GridSpec, SdfGrid, try_filled};
use crate::math::Real;
use crate::mesh::{MeshReport, TriMesh};

/// How a mesh's field gets its sign.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SignMode {
    /// Signed if the mesh is closed and consistently oriented, unsigned otherwise.
    #[default]
    Auto,
    /// Signed even if the mesh has holes or seams (the sign is right away from them).
    Signed,
    /// Unsigned: an open surface with fluid on both sides.
    Unsigned,
}

/// Options for [`mesh_to_grid`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshSdfOptions {
    /// Width of the exact band around the surface, in cells (at least 1). Nodes within
    /// `band_cells * h` get the exact distance to the mesh; the rest are swept.
    pub band_cells: Real,
    /// Band-limited generation: distances beyond this many metres are clamped to it (with
    /// their sign), so the sweep stops there and the value stays a valid lower bound on
    /// the true distance. A scene needs no more than its fastest particle and its kernel
    /// can reach in one step.
    pub max_distance: Option<Real>,
    /// Signed, unsigned, or decided by the mesh's closedness.
    pub sign: SignMode,
    /// Refuse grids whose generation would take more memory than this, bytes.
    pub memory_limit: u64,
    /// Sweep iteration control.
    pub sweep: SweepOptions,
}

impl Default for MeshSdfOptions {
    fn default() -> Self {
        Self {
            band_cells: 3.0,
            max_distance: None,
            sign: SignMode::Auto,
            memory_limit: DEFAULT_MEMORY_LIMIT,
            sweep: SweepOptions::default(),
        }
    }
}

impl MeshSdfOptions {
    /// Sets [`MeshSdfOptions::band_cells`].
    pub fn with_band_cells(mut self, cells: Real) -> Self {
        self.band_cells = cells;
        self
    }

    /// Sets [`MeshSdfOptions::max_distance`] (metres).
    pub fn with_max_distance(mut self, d: Real) -> Self {
        self.max_distance = Some(d);
        self
    }

    /// Sets [`MeshSdfOptions::sign`].
    pub fn with_sign(mut self, sign: SignMode) -> Self {
        self.sign = sign;
        self
    }
}

/// What [`mesh_to_grid`] did.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeshSdfReport {
    /// Signed or unsigned, as decided.
    pub kind: FieldKind,
    /// Nodes given the exact distance.
    pub band_nodes: usize,
    /// Point-triangle distance evaluations.
    pub triangle_tests: u64,
    /// Nodes clamped to `max_distance`.
    pub clamped_nodes: usize,
    /// The sweep, if one ran (none is needed when the band reaches `max_distance`).
    pub sweep: Option<SweepReport>,
    /// What mesh cleaning found.
    pub mesh: MeshReport,
}

/// Bytes per node at the peak of generation: the value, the side and band flags, and the
/// sweep's working copy of the values with its wake flags.
const BYTES_PER_NODE: u64 = 8 + 1 + 1 + 8 + 1;

/// A distance field of `mesh` on the grid `spec`.
///
/// Nodes within `band_cells * h` of the surface get the exact distance to the nearest
/// triangle (every triangle whose fattened box holds the node is tested, so no nearer one
/// can be missed). Their sign comes from the angle-weighted pseudonormal of the nearest
/// feature. The fast sweeping method fills the rest; a breadth-first flood fill carries
/// the sign from the band outwards, which is sound because a band at least one cell wide
/// separates inside from outside.
pub fn mesh_to_grid(
    mesh: &TriMesh,
    spec: GridSpec,
    opts: &MeshSdfOptions,
) -> Result<(SdfGrid, MeshSdfReport)> {
    if !(opts.band_cells.is_finite() && opts.band_cells >= 1.0) {
        return Err(SdfError::InvalidShape(format!(
            "band width must be at least 1 cell, got {}",
            opts.band_cells
        )));
    }
    if let Some(d) = opts.max_distance
        && !(d.is_finite() && d > 0.0)
    {
        return Err(SdfError::InvalidShape(format!(
            "max distance must be a positive number of metres, got {d}"
        )));
    }
    spec.check_memory(BYTES_PER_NODE, opts.memory_limit)?;
    let kind = match opts.sign {
        SignMode::Signed => FieldKind::Signed,
        SignMode::Unsigned => FieldKind::Unsigned,
        SignMode::Auto if mesh.report().is_closed() => FieldKind::Signed,
        SignMode::Auto => FieldKind::Unsigned,
    };
    let h = spec.cell_size();
    let cap = opts.max_distance.unwrap_or(Real::INFINITY);
    let band = (opts.band_cells * h).min(cap);
    let n = spec.node_count();

    // Exact band: squared distances, and per node +1 (outside) or -1 (inside) once known.
    let mut d2 = try_filled(n, Real::INFINITY, spec.dims())?;
    let mut side = try_filled(n, 0i8, spec.dims())?;
    let triangle_tests = exact_band(mesh, &spec, band, &mut d2, &mut side);

    let band2 = band * band;
    let mut frozen = try_filled(n, false, spec.dims())?;
    let mut values = d2;
    let band_nodes = values
        .par_iter_mut()
        .zip(frozen.par_iter_mut())
        .map(|(v, f)| {
            if *v <= band2 {
                *v = v.sqrt();
                *f = true;
                1usize
            } else {
                *v = cap;
                0
            }
        })
        .sum::<usize>();
    if band_nodes == 0 {
        return Err(SdfError::InvalidShape(format!(
            "the mesh surface comes within {band} m of no grid node: the grid misses the mesh"
        )));
    }

    let sweep = (cap > band).then(|| fast_sweep(&spec, &mut values, &frozen, &opts.sweep));

    if kind == FieldKind::Signed {
        flood_sign(&spec, &mut side, &frozen);
        values.par_iter_mut().zip(side.par_iter()).for_each(|(v, &s)| {
            if s < 0 {
                *v = -*v;
            }
        });
    }
    let clamped_nodes = values.par_iter().filter(|v| v.abs() >= cap).count();
    let grid = SdfGrid::from_values(spec, kind, values)?;
    Ok((
        grid,
        MeshSdfReport {
            kind,
            band_nodes,
            triangle_tests,
            clamped_nodes,
            sweep,
            mesh: *mesh.report(),
        },
    ))
}

/// Node index ranges (inclusive) that lie within `band` of a triangle's bounding box.
fn node_range(spec: &GridSpec, lo: Real, hi: Real, axis: usize, band: Real) -> Option<(usize, usize)> {
    let o = spec.origin()[axis];
    let h = spec.cell_size();
    let n = spec.dims()[axis];
    let a = ((lo - band - o) / h).ceil().max(0.0);
    let b = ((hi + band - o) / h).floor().min((n - 1) as Real);
    (a <= b).then_some((a as usize, b as usize))
}

/// Fills `d2` with squared exact distances and `side` with the pseudonormal sign for every
/// node within `band` of the mesh. Parallel over z-planes; each plane owns its nodes, and
/// ties go to the lower triangle index, so the result does not depend on the thread count.
fn exact_band(mesh: &TriMesh, spec: &GridSpec, band: Real, d2: &mut [Real], side: &mut [i8]) -> u64 {
    let [nx, ny, nz] = spec.dims();
    // Each triangle's node box, and the triangles binned by the z-planes they touch.
    let mut boxes = Vec::with_capacity(mesh.triangles().len());
    let mut counts = vec![0usize; nz + 1];
    for t in 0..mesh.triangles().len() {
        let [a, b, c] = mesh.triangle(t);
        let lo = a.inf(&b).inf(&c);
        let hi = a.sup(&b).sup(&c);
        let r: Option<[(usize, usize); 3]> = (|| {
            Some([
                node_range(spec, lo.x, hi.x, 0, band)?,
                node_range(spec, lo.y, hi.y, 1, band)?,
                node_range(spec, lo.z, hi.z, 2, band)?,
            ])
        })();
        if let Some(r) = r {
            for k in r[2].0..=r[2].1 {
                counts[k + 1] += 1;
            }
        }
        boxes.push(r);
    }
    for k in 0..nz {
        counts[k + 1] += counts[k];
    }
    let mut bins = vec![0u32; counts[nz]];
    let mut fill = counts.clone();
    for (t, r) in boxes.iter().enumerate() {
        if let Some(r) = r {
            for k in r[2].0..=r[2].1 {
                bins[fill[k]] = t as u32;
                fill[k] += 1;
            }
        }
    }

    let band2 = band * band;
    let plane = nx * ny;
    d2.par_chunks_mut(plane)
        .zip(side.par_chunks_mut(plane))
        .enumerate()
        .map(|(k, (d2, side))| {
            let mut tests = 0u64;
            for &t in &bins[counts[k]..counts[k + 1]] {
                let t = t as usize;
                let r = boxes[t].expect("binned triangles have a box");
                let [a, b, c] = mesh.triangle(t);
                let normal = (b - a).cross(&(c - a)).normalize();
                for j in r[1].0..=r[1].1 {
                    for i in r[0].0..=r[0].1 {
                        let p = spec.node_position(i, j, k);
                        // Cheap reject: farther from the triangle's plane than the band.
                        let dp = (p - a).dot(&normal);
                        let idx = i + nx * j;
                        if dp * dp > band2 || dp * dp >= d2[idx] {
                            continue;
                        }
                        tests += 1;
                        let cp = mesh.closest_on_triangle(&p, t);
                        if cp.distance_squared < d2[idx] {
                            d2[idx] = cp.distance_squared;
                            side[idx] = if mesh.is_inside_by_pseudonormal(&p, t, &cp) {
                                -1
                            } else {
                                1
                            };
                        }
                    }
                }
            }
            tests
        })
        .sum()
}

/// Carries the band's sign (`side`, ±1 at frozen nodes) to every other node.
///
/// No surface crosses the edge between a node outside the band and any neighbour (the
/// band is at least a cell wide), so signs may be copied along edges. Rows along x that
/// meet the band are filled from their band nodes, in parallel; a row that meets no band
/// node has one sign throughout and takes it from a filled neighbouring row, by a
/// breadth-first search over the (y, z) grid of rows.
fn flood_sign(spec: &GridSpec, side: &mut [i8], frozen: &[bool]) {
    let [nx, ny, nz] = spec.dims();
    let mut done: Vec<bool> = side
        .par_chunks_mut(nx)
        .zip(frozen.par_chunks(nx))
        .map(|(row, frozen)| {
            let mut last = 0i8;
            for i in 0..nx {
                if frozen[i] {
                    last = row[i];
                } else {
                    row[i] = last;
                }
            }
            // Nodes before the first band node take its sign.
            match frozen.iter().position(|&f| f) {
                Some(first) => {
                    let s = row[first];
                    row[..first].fill(s);
                    true
                }
                None => false,
            }
        })
        .collect();
    let mut queue: VecDeque<usize> = (0..ny * nz).filter(|&r| done[r]).collect();
    while let Some(r) = queue.pop_front() {
        let s = side[r * nx];
        let (j, k) = (r % ny, r / ny);
        let mut visit = |m: usize| {
            if !done[m] {
                done[m] = true;
                side[m * nx..(m + 1) * nx].fill(s);
                queue.push_back(m);
            }
        };
        if j > 0 {
            visit(r - 1);
        }
        if j + 1 < ny {
            visit(r + 1);
        }
        if k > 0 {
            visit(r - ny);
        }
        if k + 1 < nz {
            visit(r + ny);
        }
    }
}
