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
    /// Largest |difference| between neighbouring nodes along each axis, divided by `h`.
    pub(crate) slopes: [Real; 3],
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
        let slopes = axis_slopes(&spec, &values);
        Ok(Self {
            spec,
            kind,
            values,
            slopes,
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
    /// Inside a cell each partial derivative is a blend of that axis's node differences,
    /// so it is bounded by the largest difference over `h`; outside the grid the field is
    /// extended without growing. For an exact distance field this is at most `sqrt(3)`.
    pub fn lipschitz(&self) -> Real {
        let [a, b, c] = self.slopes;
        (a * a + b * b + c * c).sqrt()
    }
}

/// Largest neighbour difference along each axis, over `h`.
fn axis_slopes(spec: &GridSpec, values: &[Real]) -> [Real; 3] {
    use rayon::prelude::*;
    let [nx, ny, _] = spec.dims;
    let plane = nx * ny;
    let h = spec.cell_size;
    let per_plane: Vec<[Real; 3]> = values
        .par_chunks(plane)
        .enumerate()
        .map(|(k, slab)| {
            let mut m = [0.0 as Real; 3];
            for j in 0..ny {
                let row = &slab[j * nx..(j + 1) * nx];
                for i in 0..nx - 1 {
                    m[0] = m[0].max((row[i + 1] - row[i]).abs());
                }
                if j + 1 < ny {
                    let next = &slab[(j + 1) * nx..(j + 2) * nx];
                    for i in 0..nx {
                        m[1] = m[1].max((next[i] - row[i]).abs());
                    }
                }
            }
            let up = (k + 1) * plane;
            if up < values.len() {
                let next = &values[up..up + plane];
                for (a, b) in slab.iter().zip(next) {
                    m[2] = m[2].max((b - a).abs());
                }
            }
            m
        })
        .collect();
    let mut m = [0.0 as Real; 3];
    for p in per_plane {
        for a in 0..3 {
            m[a] = m[a].max(p[a]);
        }
    }
    m.map(|d| d / h)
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
    fn slopes_of_a_linear_field() {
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
        assert!((g.slopes[0] - 2.0).abs() < 1e-12);
        assert!((g.slopes[1] - 1.0).abs() < 1e-12);
        assert!((g.slopes[2] - 0.5).abs() < 1e-12);
    }
}
