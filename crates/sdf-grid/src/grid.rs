//! The grid itself: node layout, validation and memory accounting (no queries here).

use crate::error::{Result, SdfError};
use crate::math::{Aabb, Point, Real, Vector};

/// Default ceiling on the memory a grid may take while it is generated or loaded: 8 GiB.
pub const DEFAULT_MEMORY_LIMIT: u64 = 8 << 30;

/// Whether node values carry a sign.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldKind {
    /// Negative inside a solid, positive outside.
    Signed,
    /// Non-negative everywhere: the distance to an open surface (a membrane, a cup wall).
    Unsigned,
}

/// Where the nodes are: origin, cell size and node counts. Node `(i, j, k)` sits at
/// `origin + h * (i, j, k)`; values are stored x-fastest (`i + nx * (j + ny * k)`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GridSpec {
    origin: Point,
    cell_size: Real,
    dims: [usize; 3],
}

impl GridSpec {
    /// A grid with node 0 at `origin` (world, metres), cell size `cell_size` (metres) and
    /// `dims` nodes per axis (at least 2 each).
    pub fn new(origin: Point, cell_size: Real, dims: [usize; 3]) -> Result<Self> {
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(SdfError::InvalidCellSize(cell_size));
        }
        if !origin.iter().all(|c| c.is_finite()) {
            return Err(SdfError::NonFinite {
                what: "grid origin",
                value: format!("{:?}", origin.coords.as_slice()),
            });
        }
        if dims.iter().any(|&n| n < 2) {
            return Err(SdfError::TooFewNodes(dims));
        }
        // Node coordinates must stay finite and distinct.
        if dims.iter().any(|&n| !((n as Real) * cell_size).is_finite())
            || dims.iter().any(|&n| n > u32::MAX as usize)
        {
            return Err(SdfError::TooLarge {
                dims,
                needed_bytes: u64::MAX,
                limit_bytes: DEFAULT_MEMORY_LIMIT,
            });
        }
        Ok(Self {
            origin,
            cell_size,
            dims,
        })
    }

    /// The smallest grid of cell size `cell_size` whose nodes cover `bounds`; the grid
    /// starts at `bounds.min` and may reach up to one cell beyond `bounds.max`.
    pub fn covering(bounds: &Aabb, cell_size: Real) -> Result<Self> {
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(SdfError::InvalidCellSize(cell_size));
        }
        if !bounds.is_finite() {
            return Err(SdfError::NonFinite {
                what: "grid bounds",
                value: format!(
                    "{:?} .. {:?}",
                    bounds.min.coords.as_slice(),
                    bounds.max.coords.as_slice()
                ),
            });
        }
        let ext = bounds.extents();
        let mut dims = [0usize; 3];
        for a in 0..3 {
            let cells = (ext[a] / cell_size - 1e-9).ceil().max(1.0);
            if cells > (u32::MAX - 1) as Real {
                return Err(SdfError::TooLarge {
                    dims: [usize::MAX; 3],
                    needed_bytes: u64::MAX,
                    limit_bytes: DEFAULT_MEMORY_LIMIT,
                });
            }
            dims[a] = cells as usize + 1;
        }
        Self::new(bounds.min, cell_size, dims)
    }

    /// Position of node 0, metres.
    pub fn origin(&self) -> Point {
        self.origin
    }

    /// Cell size `h`, metres.
    pub fn cell_size(&self) -> Real {
        self.cell_size
    }

    /// Node counts per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Total node count, or `None` if it overflows `usize`.
    pub fn checked_node_count(&self) -> Option<usize> {
        self.dims[0].checked_mul(self.dims[1])?.checked_mul(self.dims[2])
    }

    /// Total node count. Panics only if the count overflows, which [`GridSpec::check_memory`]
    /// rules out for any grid that was allocated.
    pub fn node_count(&self) -> usize {
        self.checked_node_count().expect("node count overflows usize")
    }

    /// The box spanned by the nodes, metres.
    pub fn bounds(&self) -> Aabb {
        let h = self.cell_size;
        let far = Vector::new(
            (self.dims[0] - 1) as Real * h,
            (self.dims[1] - 1) as Real * h,
            (self.dims[2] - 1) as Real * h,
        );
        Aabb {
            min: self.origin,
            max: self.origin + far,
        }
    }

    /// Linear index of node `(i, j, k)`.
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// World position of node `(i, j, k)`, metres.
    #[inline]
    pub fn node_position(&self, i: usize, j: usize, k: usize) -> Point {
        let h = self.cell_size;
        Point::new(
            self.origin.x + i as Real * h,
            self.origin.y + j as Real * h,
            self.origin.z + k as Real * h,
        )
    }

    /// Refuses a grid that would need more than `limit_bytes` at `bytes_per_node`, before
    /// anything is allocated.
    pub fn check_memory(&self, bytes_per_node: u64, limit_bytes: u64) -> Result<()> {
        let needed = self
            .checked_node_count()
            .and_then(|n| (n as u64).checked_mul(bytes_per_node))
            .unwrap_or(u64::MAX);
        if needed > limit_bytes {
            return Err(SdfError::TooLarge {
                dims: self.dims,
                needed_bytes: needed,
                limit_bytes,
            });
        }
        Ok(())
    }
}

/// A sampled distance field: a [`GridSpec`], a [`FieldKind`] and one value per node (metres).
///
/// Queries live in [`crate::query`]; generators in [`crate::generate`].
#[derive(Clone, Debug, PartialEq)]
pub struct SdfGrid {
    pub(crate) spec: GridSpec,
    pub(crate) kind: FieldKind,
    pub(crate) values: Vec<Real>,
    /// Lipschitz constant of the trilinear interpolant (see [`SdfGrid::lipschitz`]).
    pub(crate) lipschitz: Real,
    /// `1 / h`, kept so that queries multiply instead of divide.
    pub(crate) inv_h: Real,
    /// Smallest node value of each block of `BLOCK`³ cells (see [`SdfGrid::lower_bound`]).
    pub(crate) blocks: Blocks,
}

impl SdfGrid {
    /// A grid from node values in x-fastest order. Every value must be finite.
    pub fn from_values(spec: GridSpec, kind: FieldKind, values: Vec<Real>) -> Result<Self> {
        let expected = spec.checked_node_count().unwrap_or(usize::MAX);
        if values.len() != expected {
            return Err(SdfError::ValueCount {
                dims: spec.dims,
                expected,
                actual: values.len(),
            });
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SdfError::NonFiniteValue { index, value });
        }
        let lipschitz = cell_lipschitz(&spec, &values);
        let blocks = Blocks::new(&spec, &values);
        Ok(Self {
            spec,
            kind,
            values,
            lipschitz,
            inv_h: 1.0 / spec.cell_size,
            blocks,
        })
    }

    /// Where the nodes are.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// Signed or unsigned.
    pub fn kind(&self) -> FieldKind {
        self.kind
    }

    /// Cell size `h`, metres.
    pub fn cell_size(&self) -> Real {
        self.spec.cell_size
    }

    /// Node values in x-fastest order, metres.
    pub fn values(&self) -> &[Real] {
        &self.values
    }

    /// Value at node `(i, j, k)`, metres.
    #[inline]
    pub fn node_value(&self, i: usize, j: usize, k: usize) -> Real {
        self.values[self.spec.index(i, j, k)]
    }

    /// Consumes the grid, returning its node values.
    pub fn into_values(self) -> Vec<Real> {
        self.values
    }

    /// A Lipschitz constant of the trilinear interpolant (dimensionless): for any two
    /// points `a`, `b`, `|distance(a) - distance(b)| <= lipschitz() * |a - b|`.
    ///
    /// Inside a cell each partial derivative is a convex blend of the cell's four node
    /// differences along that axis, so the gradient's length is bounded by the root sum of
    /// squares of the three largest ones over `h`; the constant is the largest such bound
    /// over all cells. Outside the grid the field is extended without growing. For a field
    /// sampled from a true distance it is 1 where the distance is smooth (exactly 1 for a
    /// plane) and up to `sqrt(3)` in cells at a kink, such as the centre of a sphere,
    /// where the interpolant is genuinely that steep.
    pub fn lipschitz(&self) -> Real {
        self.lipschitz
    }
}

/// The largest per-cell gradient bound of the trilinear interpolant (see
/// [`SdfGrid::lipschitz`]), computed plane by plane in parallel.
fn cell_lipschitz(spec: &GridSpec, values: &[Real]) -> Real {
    use rayon::prelude::*;
    let [nx, ny, nz] = spec.dims();
    let (sy, sz) = (nx, nx * ny);
    let worst = (0..nz - 1)
        .into_par_iter()
        .map(|k| {
            let mut worst: Real = 0.0;
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let b = i + sy * j + sz * k;
                    let v = |d: usize| values[b + d];
                    let c = [
                        v(0),
                        v(1),
                        v(sy),
                        v(sy + 1),
                        v(sz),
                        v(sz + 1),
                        v(sz + sy),
                        v(sz + sy + 1),
                    ];
                    let mx = (c[1] - c[0])
                        .abs()
                        .max((c[3] - c[2]).abs())
                        .max((c[5] - c[4]).abs())
                        .max((c[7] - c[6]).abs());
                    let my = (c[2] - c[0])
                        .abs()
                        .max((c[3] - c[1]).abs())
                        .max((c[6] - c[4]).abs())
                        .max((c[7] - c[5]).abs());
                    let mz = (c[4] - c[0])
                        .abs()
                        .max((c[5] - c[1]).abs())
                        .max((c[6] - c[2]).abs())
                        .max((c[7] - c[3]).abs());
                    worst = worst.max(mx * mx + my * my + mz * mz);
                }
            }
            worst
        })
        .reduce(|| 0.0, Real::max);
    worst.sqrt() / spec.cell_size()
}

/// Cells per block edge in the coarse summary behind [`SdfGrid::lower_bound`].
pub(crate) const BLOCK: usize = 8;

/// The smallest node value of every block of `BLOCK`³ cells (nodes `BLOCK b ..= BLOCK b +
/// BLOCK`), x-fastest: 1/512 of the grid, small enough to stay in cache.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Blocks {
    pub(crate) dims: [usize; 3],
    pub(crate) min: Vec<Real>,
}

impl Blocks {
    fn new(spec: &GridSpec, values: &[Real]) -> Self {
        use rayon::prelude::*;
        let [nx, ny, nz] = spec.dims();
        let dims = [nx, ny, nz].map(|n| (n - 2) / BLOCK + 1);
        let [bx, by, _] = dims;
        let min = (0..dims.iter().product::<usize>())
            .into_par_iter()
            .map(|b| {
                let (i, j, k) = (b % bx, (b / bx) % by, b / (bx * by));
                let range = |c: usize, n: usize| c * BLOCK..=(c * BLOCK + BLOCK).min(n - 1);
                let mut m = Real::INFINITY;
                for kk in range(k, nz) {
                    for jj in range(j, ny) {
                        let row = nx * (jj + ny * kk);
                        for ii in range(i, nx) {
                            m = m.min(values[row + ii]);
                        }
                    }
                }
                m
            })
            .collect();
        Self { dims, min }
    }
}

/// A zero-filled vector of `n` values, or [`SdfError::TooLarge`] if the allocator says no.
pub(crate) fn try_filled<T: Clone>(n: usize, value: T, dims: [usize; 3]) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| SdfError::TooLarge {
        dims,
        needed_bytes: (n as u64).saturating_mul(size_of::<T>() as u64),
        limit_bytes: DEFAULT_MEMORY_LIMIT,
    })?;
    v.resize(n, value);
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covering_reaches_the_far_corner() {
        let b = Aabb::new(Point::new(-1.0, 0.0, 0.0), Point::new(1.0, 0.5, 0.3));
        let s = GridSpec::covering(&b, 0.1).unwrap();
        assert_eq!(s.dims(), [21, 6, 4]);
        assert!(s.bounds().max.z >= 0.3 - 1e-12);
    }

    #[test]
    fn refuses_bad_specs() {
        let o = Point::origin();
        assert!(matches!(
            GridSpec::new(o, 0.0, [2, 2, 2]),
            Err(SdfError::InvalidCellSize(_))
        ));
        assert!(matches!(
            GridSpec::new(o, f64::NAN, [2, 2, 2]),
            Err(SdfError::InvalidCellSize(_))
        ));
        assert!(matches!(
            GridSpec::new(o, 1.0, [1, 2, 2]),
            Err(SdfError::TooFewNodes(_))
        ));
        let nan = Point::new(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            GridSpec::new(nan, 1.0, [2, 2, 2]),
            Err(SdfError::NonFinite { .. })
        ));
    }

    #[test]
    fn memory_check_names_the_size() {
        let s = GridSpec::new(Point::origin(), 1.0, [100_000, 100_000, 100_000]).unwrap();
        let e = s.check_memory(8, DEFAULT_MEMORY_LIMIT).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("TiB") || msg.contains("GiB"), "{msg}");
    }

    #[test]
    fn lipschitz_of_a_linear_field_is_its_slope() {
        let s = GridSpec::new(Point::origin(), 0.5, [4, 3, 5]).unwrap();
        let mut v = Vec::new();
        for k in 0..5 {
            for j in 0..3 {
                for i in 0..4 {
                    let p = s.node_position(i, j, k);
                    v.push(2.0 * p.x - p.y + 0.5 * p.z);
                }
            }
        }
        let g = SdfGrid::from_values(s, FieldKind::Signed, v).unwrap();
        assert!((g.lipschitz() - (4.0f64 + 1.0 + 0.25).sqrt()).abs() < 1e-12);
    }
}
