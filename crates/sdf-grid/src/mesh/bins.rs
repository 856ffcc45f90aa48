//! A uniform grid of bins over triangles, so that a query near a mesh looks at the few
//! triangles around it rather than all of them.

use std::num::NonZeroUsize;

use crate::error::{Result, SdfError};
use crate::grid::DEFAULT_MEMORY_LIMIT;
use crate::math::{Aabb, Point, Real, Vector};

/// Cubic bins over a box, each listing the triangles whose bounding box touches it (a
/// triangle may be listed in many bins). Triangles are named by their index in the slice
/// given to [`TriangleBins::new`].
#[derive(Clone, Debug)]
pub struct TriangleBins {
    /// Lowest corner of bin `(0, 0, 0)`, metres.
    origin: Point,
    /// Edge length of a bin, metres.
    size: Real,
    /// Bins per axis.
    dims: [usize; 3],
    /// The box the bins cover, metres.
    bounds: Aabb,
    /// Offsets into `items` per bin (`start[b]..start[b + 1]`), bins x-fastest.
    start: Vec<usize>,
    items: Vec<u32>,
}

/// The bins (lowest and highest per axis, inclusive) that a box touches.
type BinRange = ([usize; 3], [usize; 3]);

impl TriangleBins {
    /// Bins over `bounds` (world frame, metres) at least `min_bin_size` metres wide and at
    /// most `max_bins_per_axis` per axis; the bins start at `bounds.min` and may reach a
    /// little past `bounds.max` ([`TriangleBins::bounds`] is the box they cover). A
    /// triangle whose bounding box misses the bins is listed nowhere.
    ///
    /// # Errors
    /// [`SdfError::InvalidCellSize`] for a `min_bin_size` that is not positive and finite,
    /// [`SdfError::NonFinite`] for `bounds` with a non-finite corner,
    /// [`SdfError::TooLarge`] when the bins' offsets alone would take more than
    /// [`DEFAULT_MEMORY_LIMIT`], and [`SdfError::InvalidShape`] for more than `u32::MAX`
    /// triangles.
    pub fn new(
        triangles: &[[Point; 3]],
        bounds: &Aabb,
        min_bin_size: Real,
        max_bins_per_axis: NonZeroUsize,
    ) -> Result<Self> {
        if !(min_bin_size.is_finite() && min_bin_size > 0.0) {
            return Err(SdfError::InvalidCellSize(min_bin_size));
        }
        if !bounds.is_finite() {
            return Err(SdfError::NonFinite {
                what: "bin bounds",
                value: format!("{:?}..{:?}", bounds.min, bounds.max),
            });
        }
        if u32::try_from(triangles.len()).is_err() {
            return Err(SdfError::InvalidShape(format!(
                "{} triangles, more than the {} that can be binned",
                triangles.len(),
                u32::MAX
            )));
        }
        let ext = bounds.extents();
        let size = min_bin_size.max(ext.max() / max_bins_per_axis.get() as Real);
        let dims = [0, 1, 2].map(|a| ((ext[a] / size).ceil() as usize).max(1));
        let bytes = dims
            .iter()
            .try_fold(1usize, |n, &d| n.checked_mul(d))
            .and_then(|n| n.checked_add(1))
            .and_then(|n| (n as u64).checked_mul(size_of::<usize>() as u64))
            .unwrap_or(u64::MAX);
        if bytes > DEFAULT_MEMORY_LIMIT {
            return Err(SdfError::TooLarge {
                dims,
                needed_bytes: bytes,
                limit_bytes: DEFAULT_MEMORY_LIMIT,
            });
        }
        let count = dims[0] * dims[1] * dims[2];
        let mut bins = Self {
            origin: bounds.min,
            size,
            dims,
            bounds: Aabb {
                min: bounds.min,
                max: bounds.min + Vector::from(dims.map(|n| n as Real * size)),
            },
            start: vec![0; count + 1],
            items: Vec::new(),
        };
        let ranges: Vec<_> = triangles
            .iter()
            .map(|tri| Aabb::from_points(tri).and_then(|b| bins.range(&b)))
            .collect();
        // Two passes, counting then filling, so each bin's list is contiguous.
        let mut counts = vec![0usize; count];
        for r in ranges.iter().flatten() {
            for_each_bin(dims, r, |b| counts[b] += 1);
        }
        for b in 0..count {
            bins.start[b + 1] = bins.start[b] + counts[b];
        }
        let mut fill = bins.start[..count].to_vec();
        bins.items = vec![0; bins.start[count]];
        for (t, r) in ranges.iter().enumerate() {
            if let Some(r) = r {
                for_each_bin(dims, r, |b| {
                    bins.items[fill[b]] = t as u32;
                    fill[b] += 1;
                });
            }
        }
        Ok(bins)
    }

    /// The box the bins cover (world frame, metres).
    pub fn bounds(&self) -> &Aabb {
        &self.bounds
    }

    /// Edge length of a bin, metres.
    pub fn bin_size(&self) -> Real {
        self.size
    }

    /// Bins per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Calls `f` on the triangles listed in the bins that `aabb` (world frame, metres)
    /// touches, in bin order (x fastest), each bin's in ascending index, until `f` returns
    /// true; whether it did. A triangle listed in several of those bins comes once per bin.
    #[inline]
    pub fn visit(&self, aabb: &Aabb, mut f: impl FnMut(u32) -> bool) -> bool {
        let Some(r) = self.range(aabb) else {
            return false;
        };
        let mut found = false;
        for_each_bin(self.dims, &r, |b| {
            if !found {
                found = self.items[self.start[b]..self.start[b + 1]].iter().any(|&t| f(t));
            }
        });
        found
    }

    /// The bins that `aabb` touches, or `None` when it misses them all.
    #[inline]
    fn range(&self, aabb: &Aabb) -> Option<BinRange> {
        if (0..3).any(|a| aabb.max[a] < self.bounds.min[a] || aabb.min[a] > self.bounds.max[a]) {
            return None;
        }
        let index = |x: Real, a: usize| {
            (((x - self.origin[a]) / self.size).floor().max(0.0) as usize).min(self.dims[a] - 1)
        };
        Some((
            [0, 1, 2].map(|a| index(aabb.min[a], a)),
            [0, 1, 2].map(|a| index(aabb.max[a], a)),
        ))
    }
}

/// Calls `f` with the linear index of every bin in the inclusive range `r`.
#[inline]
fn for_each_bin(dims: [usize; 3], r: &BinRange, mut f: impl FnMut(usize)) {
    let (lo, hi) = r;
    for k in lo[2]..=hi[2] {
        for j in lo[1]..=hi[1] {
            let row = dims[0] * (j + dims[1] * k);
            for i in lo[0]..=hi[0] {
                f(i + row);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn p(x: Real, y: Real, z: Real) -> Point {
        Point::new(x, y, z)
    }

    fn most(n: usize) -> NonZeroUsize {
        NonZeroUsize::new(n).unwrap()
    }

    /// Small random triangles in the unit cube.
    fn triangles(n: usize) -> Vec<[Point; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut q = || p(rng.random(), rng.random(), rng.random());
        (0..n)
            .map(|_| {
                let a = q();
                let (b, c) = (q(), q());
                [a, a + (b - a) * 0.1, a + (c - a) * 0.1]
            })
            .collect()
    }

    #[test]
    fn a_box_visits_every_triangle_whose_bounds_it_touches() {
        let tris = triangles(500);
        let bins = TriangleBins::new(
            &tris,
            &Aabb::new(p(0.0, 0.0, 0.0), p(1.0, 1.0, 1.0)),
            0.05,
            most(128),
        )
        .unwrap();
        assert_eq!(bins.dims(), [20, 20, 20]);
        assert!(bins.bounds().max.x >= 1.0 - 1e-12);
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for _ in 0..200 {
            let c = p(rng.random(), rng.random(), rng.random());
            let query = Aabb::new(c, c).expanded(rng.random_range(0.0..0.1));
            let mut seen = vec![false; tris.len()];
            bins.visit(&query, |t| {
                seen[t as usize] = true;
                false
            });
            for (t, tri) in tris.iter().enumerate() {
                let b = Aabb::from_points(tri).unwrap();
                let touches = (0..3).all(|a| b.min[a] <= query.max[a] && b.max[a] >= query.min[a]);
                assert!(!touches || seen[t], "triangle {t} missed");
            }
        }
    }

    #[test]
    fn visiting_stops_at_the_first_true_and_misses_outside() {
        let tris = triangles(50);
        let bins = TriangleBins::new(
            &tris,
            &Aabb::new(p(0.0, 0.0, 0.0), p(1.0, 1.0, 1.0)),
            0.1,
            most(4),
        )
        .unwrap();
        // At most 4 bins per axis: the bins grow past the least size.
        assert_eq!(bins.dims(), [4, 4, 4]);
        assert_eq!(bins.bin_size(), 0.25);
        let all = Aabb::new(p(0.0, 0.0, 0.0), p(1.0, 1.0, 1.0));
        let mut calls = 0;
        assert!(bins.visit(&all, |_| {
            calls += 1;
            true
        }));
        assert_eq!(calls, 1);
        let far = Aabb::new(p(2.0, 2.0, 2.0), p(3.0, 3.0, 3.0));
        assert!(!bins.visit(&far, |_| panic!("nothing lies out there")));
    }

    #[test]
    fn bad_sizes_are_refused() {
        let tris = triangles(3);
        let unit = Aabb::new(p(0.0, 0.0, 0.0), p(1.0, 1.0, 1.0));
        for size in [0.0, -1.0, Real::NAN, Real::INFINITY] {
            assert!(matches!(
                TriangleBins::new(&tris, &unit, size, most(8)),
                Err(SdfError::InvalidCellSize(_))
            ));
        }
        let open = Aabb {
            min: p(0.0, 0.0, 0.0),
            max: p(Real::INFINITY, 1.0, 1.0),
        };
        assert!(matches!(
            TriangleBins::new(&tris, &open, 0.1, most(8)),
            Err(SdfError::NonFinite { .. })
        ));
        assert!(matches!(
            TriangleBins::new(&tris, &unit, 1e-9, most(usize::MAX)),
            Err(SdfError::TooLarge { .. })
        ));
    }
}
