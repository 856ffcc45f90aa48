//! Neighbour search: a uniform grid of cells one support radius wide, particles sorted by
//! cell with a counting sort, and per-particle neighbour lists built in parallel.
//!
//! Sorting by cell keeps neighbours close in memory, so the force loops read mostly
//! cached data. Lists are stored per chunk of particles and reused between steps, so a
//! rebuild allocates only when a chunk outgrows its buffers.

use rayon::prelude::*;

use crate::error::{Result, SphError};
use crate::math::{Bounds, Point, Real};

/// Particles per chunk of neighbour lists (a power of two).
const CHUNK_SHIFT: usize = 9;
pub(crate) const CHUNK: usize = 1 << CHUNK_SHIFT;

/// The most cells a neighbour grid may have (its index table is 4 bytes a cell).
pub const MAX_CELLS: u64 = 1 << 28;

/// A uniform grid over a domain with cells of the support radius `h`.
///
/// Points outside the domain are clamped into its border cells: clamping keeps any two
/// points closer than `h` in the same or adjacent cells, so no neighbour is missed.
#[derive(Clone, Debug)]
pub struct NeighbourGrid {
    origin: Point,
    h: Real,
    inv_h: Real,
    dims: [usize; 3],
    /// `cell_start[c]..cell_start[c + 1]` are the sorted indices of cell `c`.
    cell_start: Vec<u32>,
    cells: Vec<u32>,
    order: Vec<u32>,
    lists: Vec<ChunkLists>,
    /// Pairs before each chunk, so a pair has one flat index across chunks.
    chunk_base: Vec<usize>,
}

#[derive(Clone, Debug, Default)]
struct ChunkLists {
    offsets: Vec<u32>,
    indices: Vec<u32>,
    /// Candidate indices and coordinates of the current cell's neighbourhood.
    cand: Vec<u32>,
    /// Scratch for one particle's hits and squared distances, as long as `cand`.
    hits: Vec<u32>,
    d2: Vec<Real>,
    cx: Vec<Real>,
    cy: Vec<Real>,
    cz: Vec<Real>,
}

impl ChunkLists {
    /// Collects the particles of the 3x3x3 cells around cell `c` that lie within `sqrt(h2)`
    /// of the bounding box of `run` (the particles about to be scanned), in ascending order.
    /// The box test drops about a quarter of the candidates, the far parts of corner cells.
    fn gather(&mut self, grid: &NeighbourGrid, c: [usize; 3], positions: &[Point], run: &[Point], h2: Real) {
        self.cand.clear();
        self.cx.clear();
        self.cy.clear();
        self.cz.clear();
        let (mut lo, mut hi) = (run[0], run[0]);
        for p in &run[1..] {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let x0 = c[0].saturating_sub(1);
        let x1 = (c[0] + 1).min(grid.dims[0] - 1);
        for z in c[2].saturating_sub(1)..=(c[2] + 1).min(grid.dims[2] - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(grid.dims[1] - 1) {
                // A row of three cells is one contiguous range of sorted particles.
                let a = grid.cell_start[grid.linear([x0, y, z])] as usize;
                let b = grid.cell_start[grid.linear([x1, y, z]) + 1] as usize;
                for j in a..b {
                    let p = &positions[j];
                    let gap = |k: usize| (lo[k] - p[k]).max(p[k] - hi[k]).max(0.0);
                    let (gx, gy, gz) = (gap(0), gap(1), gap(2));
                    if gx * gx + gy * gy + gz * gz < h2 {
                        self.cand.push(j as u32);
                        self.cx.push(p.x);
                        self.cy.push(p.y);
                        self.cz.push(p.z);
                    }
                }
            }
        }
    }

    /// Appends the candidates within `sqrt(h2)` of particle `i` at `p` to the lists.
    #[inline]
    fn scan(&mut self, i: usize, p: &Point, h2: Real) {
        let m = self.cand.len();
        if self.hits.len() < m {
            self.hits.resize(m, 0);
            self.d2.resize(m, 0.0);
        }
        let (cx, cy, cz) = (&self.cx[..m], &self.cy[..m], &self.cz[..m]);
        // Distances first, in a loop the compiler vectorises, then a branch-free
        // compaction: write every candidate, advance only on a hit.
        let d2 = &mut self.d2[..m];
        for k in 0..m {
            let (dx, dy, dz) = (cx[k] - p.x, cy[k] - p.y, cz[k] - p.z);
            d2[k] = dx * dx + dy * dy + dz * dz;
        }
        let (cand, out) = (&self.cand[..m], &mut self.hits[..m]);
        let mut len = 0;
        for k in 0..m {
            let j = cand[k];
            out[len] = j;
            len += usize::from(d2[k] < h2 && j as usize != i);
        }
        self.indices.extend_from_slice(&self.hits[..len]);
        self.offsets.push(self.indices.len() as u32);
    }
}

impl NeighbourGrid {
    /// The cells per axis of a grid over `domain` (metres) for support radius `h`
    /// (metres), without allocating it: what [`NeighbourGrid::new`] would build, so a
    /// caller can refuse a domain before building anything.
    ///
    /// # Errors
    /// As [`NeighbourGrid::new`].
    pub fn cell_dims(domain: &Bounds, h: Real) -> Result<[usize; 3]> {
        crate::error::positive("support radius", h)?;
        if !domain.is_valid() {
            return Err(SphError::InvalidParameter {
                name: "domain",
                value: domain.extent().min(),
                reason: "must be finite with positive extent on every axis",
            });
        }
        let e = domain.extent();
        let mut dims = [0usize; 3];
        let mut total: u64 = 1;
        for k in 0..3 {
            let n = (e[k] / h).ceil().max(1.0);
            if n > MAX_CELLS as Real {
                total = u64::MAX;
                break;
            }
            dims[k] = n as usize;
            total = total.saturating_mul(n as u64);
        }
        if total > MAX_CELLS {
            return Err(SphError::TooLarge {
                what: "neighbour grid cells",
                requested: total,
                limit: MAX_CELLS,
            });
        }
        Ok(dims)
    }

    /// A grid over `domain` (metres) for support radius `h` (metres).
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] for a non-positive `h` or an empty domain, and
    /// [`SphError::TooLarge`] when the grid would have more than [`MAX_CELLS`] cells.
    pub fn new(domain: &Bounds, h: Real) -> Result<Self> {
        let dims = Self::cell_dims(domain, h)?;
        Ok(Self {
            origin: domain.min,
            h,
            inv_h: 1.0 / h,
            dims,
            cell_start: vec![0; dims.iter().product::<usize>() + 1],
            cells: Vec::new(),
            order: Vec::new(),
            lists: Vec::new(),
            chunk_base: Vec::new(),
        })
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    #[inline]
    fn cell_coords(&self, p: &Point) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let x = ((p[k] - self.origin[k]) * self.inv_h).floor();
            // NaN lands in cell 0 (the cast saturates); blow-up checks catch it later.
            c[k] = (x.max(0.0) as usize).min(self.dims[k] - 1);
        }
        c
    }

    #[inline]
    fn cells_sorted_key(&self, p: &Point) -> usize {
        self.linear(self.cell_coords(p))
    }

    #[inline]
    fn linear(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Sorts particles by cell (a stable counting sort, O(n + cells)) and returns the
    /// permutation: sorted slot `k` takes the particle that was at `order[k]`. The caller
    /// applies it to every per-particle array (see [`permute`]) before building lists.
    ///
    /// # Errors
    /// [`SphError::TooLarge`] for more than `u32::MAX - 1` particles.
    pub fn sort(&mut self, positions: &[Point]) -> Result<&[u32]> {
        let n = positions.len();
        if n as u64 >= u32::MAX as u64 {
            return Err(SphError::TooLarge {
                what: "particles",
                requested: n as u64,
                limit: u32::MAX as u64 - 1,
            });
        }
        let mut cells = std::mem::take(&mut self.cells);
        cells.resize(n, 0);
        cells
            .par_iter_mut()
            .zip(positions.par_iter())
            .with_min_len(4096)
            .for_each(|(c, p)| *c = self.linear(self.cell_coords(p)) as u32);
        self.cell_start.fill(0);
        for &c in &cells {
            self.cell_start[c as usize + 1] += 1;
        }
        for i in 1..self.cell_start.len() {
            self.cell_start[i] += self.cell_start[i - 1];
        }
        self.order.resize(n, 0);
        // `cell_start[c]` is used as the insertion cursor of cell `c`, then restored.
        for (i, &c) in cells.iter().enumerate() {
            let slot = &mut self.cell_start[c as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        for i in (1..self.cell_start.len()).rev() {
            self.cell_start[i] = self.cell_start[i - 1];
        }
        self.cell_start[0] = 0;
        self.cells = cells;
        Ok(&self.order)
    }

    /// Builds the neighbour lists of sorted `positions` (the order of the last
    /// [`sort`](Self::sort)): every `j != i` with `|x_i - x_j| < h`, in ascending index
    /// order, so every sum over neighbours runs in the same order for any thread count.
    ///
    /// # Panics
    /// If `positions` is not the array the last sort was computed for (a broken caller
    /// invariant: its length differs).
    pub fn build_lists(&mut self, positions: &[Point]) {
        assert_eq!(
            positions.len(),
            self.order.len(),
            "positions must be the sorted array"
        );
        let n = positions.len();
        let chunks = n.div_ceil(CHUNK);
        self.lists.resize_with(chunks, ChunkLists::default);
        let h2 = self.h * self.h;
        let mut lists = std::mem::take(&mut self.lists);
        let this = &*self;
        lists.par_iter_mut().enumerate().for_each(|(ci, chunk)| {
            chunk.offsets.clear();
            chunk.indices.clear();
            chunk.offsets.push(0);
            let end = ((ci + 1) * CHUNK).min(n);
            let mut i = ci * CHUNK;
            while i < end {
                // Particles are sorted by cell: gather the candidates of a run of particles
                // in one cell once, into contiguous coordinate arrays the scan reads fast.
                let cell = this.cells_sorted_key(&positions[i]);
                let mut run_end = i + 1;
                while run_end < end && this.cells_sorted_key(&positions[run_end]) == cell {
                    run_end += 1;
                }
                let c = this.cell_coords(&positions[i]);
                chunk.gather(this, c, positions, &positions[i..run_end], h2);
                for k in i..run_end {
                    chunk.scan(k, &positions[k], h2);
                }
                i = run_end;
            }
        });
        self.lists = lists;
        self.chunk_base.clear();
        let mut base = 0;
        for c in &self.lists {
            self.chunk_base.push(base);
            base += c.indices.len();
        }
    }

    /// The neighbours of sorted particle `i` from the last [`build_lists`](Self::build_lists).
    #[inline]
    pub fn neighbours(&self, i: usize) -> &[u32] {
        let c = &self.lists[i >> CHUNK_SHIFT];
        let k = i & (CHUNK - 1);
        &c.indices[c.offsets[k] as usize..c.offsets[k + 1] as usize]
    }

    /// The flat indices of sorted particle `i`'s pairs: pair `k` of
    /// [`neighbours(i)`](Self::neighbours) is `pair_range(i).start + k`, and pairs are
    /// numbered particle after particle, so per-pair data can live in one array of
    /// [`pair_count`](Self::pair_count) entries.
    #[inline]
    pub fn pair_range(&self, i: usize) -> std::ops::Range<usize> {
        let c = i >> CHUNK_SHIFT;
        let k = i & (CHUNK - 1);
        let base = self.chunk_base[c];
        let offsets = &self.lists[c].offsets;
        base + offsets[k] as usize..base + offsets[k + 1] as usize
    }

    /// Splits a per-pair array (of [`pair_count`](Self::pair_count) entries) into one
    /// slice per chunk of particles, with the first particle of each, so per-pair data
    /// can be filled in parallel: the slice of the chunk starting at particle `i0` begins
    /// at pair `pair_range(i0).start`.
    ///
    /// # Panics
    /// If `pairs` does not have [`pair_count`](Self::pair_count) entries.
    pub fn split_pairs<'a, T>(&self, pairs: &'a mut [T]) -> Vec<(usize, &'a mut [T])> {
        assert_eq!(pairs.len(), self.pair_count(), "per-pair array length");
        let mut out = Vec::with_capacity(self.lists.len());
        let mut rest = pairs;
        for (c, lists) in self.lists.iter().enumerate() {
            let (head, tail) = rest.split_at_mut(lists.indices.len());
            out.push((c * CHUNK, head));
            rest = tail;
        }
        out
    }

    /// The total number of neighbour pairs (each counted from both sides).
    pub fn pair_count(&self) -> usize {
        self.lists.iter().map(|c| c.indices.len()).sum()
    }
}

/// Reorders `data` by `order` like [`permute`], through `scratch` (reused between calls,
/// so a step allocates nothing once the buffers have grown).
///
/// # Panics
/// If the lengths differ (a broken caller invariant).
pub fn permute_with<T: Copy + Default + Send + Sync>(data: &mut Vec<T>, order: &[u32], scratch: &mut Vec<T>) {
    assert_eq!(data.len(), order.len(), "permutation length");
    scratch.resize(order.len(), T::default());
    scratch
        .par_iter_mut()
        .zip(order.par_iter())
        .with_min_len(4096)
        .for_each(|(out, &o)| *out = data[o as usize]);
    std::mem::swap(data, scratch);
}

/// Reorders `data` by `order` (sorted slot `k` takes `data[order[k]]`).
///
/// # Panics
/// If the lengths differ (a broken caller invariant).
pub fn permute<T: Copy + Send + Sync>(data: &mut Vec<T>, order: &[u32]) {
    assert_eq!(data.len(), order.len(), "permutation length");
    let sorted: Vec<T> = order
        .par_iter()
        .with_min_len(4096)
        .map(|&o| data[o as usize])
        .collect();
    *data = sorted;
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rstest::rstest;

    use super::*;

    fn cloud(n: usize, seed: u64, spread: Real) -> Vec<Point> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                Point::new(
                    rng.random_range(-spread..1.0 + spread),
                    rng.random_range(-spread..1.0 + spread),
                    rng.random_range(-spread..1.0 + spread),
                )
            })
            .collect()
    }

    #[rstest]
    #[case(3000, 0.1, 0.0, 1)]
    #[case(3000, 0.05, 0.3, 2)] // some particles outside the domain
    #[case(1500, 0.3, 0.0, 3)]
    fn lists_match_brute_force(#[case] n: usize, #[case] h: Real, #[case] spread: Real, #[case] seed: u64) {
        let domain = Bounds::new(Point::origin(), Point::new(1.0, 1.0, 1.0));
        let mut grid = NeighbourGrid::new(&domain, h).unwrap();
        let mut pos = cloud(n, seed, spread);
        let order = grid.sort(&pos).unwrap().to_vec();
        permute(&mut pos, &order);
        grid.build_lists(&pos);
        let mut pairs = 0;
        for i in 0..n {
            let expected: Vec<u32> = (0..n)
                .filter(|&j| j != i && (pos[j] - pos[i]).norm_squared() < h * h)
                .map(|j| j as u32)
                .collect();
            let mut got = grid.neighbours(i).to_vec();
            got.sort_unstable();
            assert_eq!(got, expected, "particle {i}");
            assert_eq!(grid.pair_range(i), pairs..pairs + expected.len());
            pairs += expected.len();
        }
        assert_eq!(grid.pair_count(), pairs);
    }

    #[test]
    fn sorting_is_a_stable_permutation_by_cell() {
        let domain = Bounds::new(Point::origin(), Point::new(1.0, 1.0, 1.0));
        let mut grid = NeighbourGrid::new(&domain, 0.1).unwrap();
        let pos = cloud(5000, 7, 0.0);
        let order = grid.sort(&pos).unwrap().to_vec();
        let mut seen = vec![false; pos.len()];
        for &o in &order {
            assert!(!seen[o as usize]);
            seen[o as usize] = true;
        }
        let key = |p: &Point| grid.linear(grid.cell_coords(p));
        for w in order.windows(2) {
            let (a, b) = (key(&pos[w[0] as usize]), key(&pos[w[1] as usize]));
            assert!(a < b || (a == b && w[0] < w[1]));
        }
    }

    #[test]
    fn refuses_absurd_grids() {
        let domain = Bounds::new(Point::origin(), Point::new(1e3, 1e3, 1e3));
        assert!(matches!(
            NeighbourGrid::new(&domain, 1e-3),
            Err(SphError::TooLarge { .. })
        ));
        assert!(NeighbourGrid::new(&domain, 0.0).is_err());
        assert!(NeighbourGrid::new(&domain, Real::NAN).is_err());
        let flat = Bounds::new(Point::origin(), Point::new(1.0, 0.0, 1.0));
        assert!(NeighbourGrid::new(&flat, 0.1).is_err());
    }
}
