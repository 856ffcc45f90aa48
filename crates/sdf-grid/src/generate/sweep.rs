//! The fast sweeping method for the Eikonal equation |∇u| = 1 (Zhao 2005): Gauss-Seidel
//! updates in the 8 alternating axis orders, repeated until nothing changes.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

use crate::grid::GridSpec;
use crate::math::Real;

/// Options for [`fast_sweep`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepOptions {
    /// Most rounds of 8 sweeps. One round solves a single convex front exactly; concave
    /// fronts may need a second.
    pub max_rounds: usize,
    /// A round that lowers no node by more than `tolerance * h` ends the iteration.
    pub tolerance: Real,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            max_rounds: 4,
            tolerance: 1e-9,
        }
    }
}

impl SweepOptions {
    /// Sets [`SweepOptions::max_rounds`].
    pub fn with_max_rounds(mut self, rounds: usize) -> Self {
        self.max_rounds = rounds;
        self
    }
}

/// What [`fast_sweep`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepReport {
    /// Rounds of 8 sweeps run.
    pub rounds: usize,
    /// Node updates that lowered a value, over all rounds.
    pub updates: u64,
    /// Largest decrease in the last round, metres.
    pub last_change: Real,
    /// Whether the last round changed nothing beyond the tolerance.
    pub converged: bool,
}

/// Solves |∇u| = 1 on the grid for every node not marked `frozen`, keeping frozen values.
///
/// `values` (metres, non-negative, x-fastest) hold the known distances at frozen nodes and
/// an upper bound elsewhere (`f64::INFINITY`, or a cap for band-limited fields: a node
/// never rises above its starting value, so a cap stops the sweep where it is reached).
/// The upwind update is first-order accurate; `docs/accuracy.md` gives the measured error.
///
/// Runs on as many threads as the current rayon pool has; the result is bitwise the same
/// for any thread count.
pub fn fast_sweep(spec: &GridSpec, values: &mut [Real], frozen: &[bool], opts: &SweepOptions) -> SweepReport {
    let n = spec.node_count();
    assert_eq!(values.len(), n, "one value per node");
    assert_eq!(frozen.len(), n, "one flag per node");
    let threads = rayon::current_num_threads().clamp(1, spec.dims()[2]);
    let u: Vec<AtomicU64> = values.iter().map(|v| AtomicU64::new(v.to_bits())).collect();
    // Locking (Bak, McLaughlin & Renzi 2010): a node is revisited only after a neighbour
    // dropped, so later sweeps and the confirming round cost little.
    let active: Vec<AtomicBool> = frozen.iter().map(|f| AtomicBool::new(!f)).collect();
    let progress: Vec<Progress> = (0..spec.dims()[2])
        .map(|_| Progress(AtomicUsize::new(0)))
        .collect();
    let field = Field {
        spec,
        u: &u,
        active: &active,
        frozen,
        progress: &progress,
        unlock: opts.tolerance * spec.cell_size(),
    };
    let mut report = SweepReport::default();
    for _ in 0..opts.max_rounds {
        let mut change: Real = 0.0;
        for dir in 0..8 {
            let (c, n) = field.sweep([dir & 1 == 0, dir & 2 == 0, dir & 4 == 0], threads);
            change = change.max(c);
            report.updates += n;
        }
        report.rounds += 1;
        report.last_change = change;
        if change <= opts.tolerance * spec.cell_size() {
            report.converged = true;
            break;
        }
    }
    for (v, a) in values.iter_mut().zip(&u) {
        *v = Real::from_bits(a.load(Ordering::Relaxed));
    }
    report
}

/// A plane's progress counter, alone on its cache line so that the thread publishing it
/// and the one waiting on the next plane's do not contend.
#[repr(align(128))]
struct Progress(AtomicUsize);

/// Rows of one z-plane updated together; see [`Field::sweep_plane`].
const ROWS_IN_FLIGHT: usize = 4;

/// The sweep's shared state. Values live in atomics so that two threads can work on
/// neighbouring planes at once without `unsafe`; relaxed loads and stores compile to
/// plain moves, and each plane's progress counter orders the hand-over between threads.
struct Field<'a> {
    spec: &'a GridSpec,
    u: &'a [AtomicU64],
    active: &'a [AtomicBool],
    frozen: &'a [bool],
    /// Rows of each plane (in sweep order) finished in the current sweep.
    progress: &'a [Progress],
    /// Decrease that wakes the neighbours, metres.
    unlock: Real,
}

impl Field<'_> {
    #[inline(always)]
    fn get(&self, i: usize) -> Real {
        Real::from_bits(self.u[i].load(Ordering::Relaxed))
    }

    /// One Gauss-Seidel pass in the given axis directions; returns the largest decrease
    /// and the number of lowered nodes.
    ///
    /// Planes are dealt round-robin to `threads` threads. A plane's row block waits until
    /// the plane before it has finished the same rows, the only new values it reads there;
    /// the plane after it is behind, so it still holds the old values. Every node thus
    /// sees exactly what the single-threaded lexicographic sweep would show it.
    fn sweep(&self, forward: [bool; 3], threads: usize) -> (Real, u64) {
        let nz = self.spec.dims()[2];
        for p in self.progress {
            p.0.store(0, Ordering::Relaxed);
        }
        if threads == 1 {
            return (0..nz).fold((0.0 as Real, 0u64), |(c, n), kk| {
                let (c2, n2) = self.sweep_plane(kk, forward);
                (c.max(c2), n + n2)
            });
        }
        std::thread::scope(|s| {
            let workers: Vec<_> = (0..threads)
                .map(|t| {
                    s.spawn(move || {
                        (t..nz).step_by(threads).fold((0.0 as Real, 0u64), |(c, n), kk| {
                            let (c2, n2) = self.sweep_plane(kk, forward);
                            (c.max(c2), n + n2)
                        })
                    })
                })
                .collect();
            workers.into_iter().fold((0.0 as Real, 0u64), |(c, n), w| {
                let (c2, n2) = w.join().expect("sweep worker panicked");
                (c.max(c2), n + n2)
            })
        })
    }

    /// Sweeps plane `kk` (in sweep order).
    ///
    /// Each update depends on the one just before it in the row, and that chain of square
    /// roots, not memory, bounds a plain row loop. So blocks of [`ROWS_IN_FLIGHT`] rows are
    /// walked as a skewed wavefront: at step `s`, row `r` of the block updates its node
    /// `s - r`. Those nodes are independent of each other, and each still sees the
    /// neighbour values of the lexicographic order.
    fn sweep_plane(&self, kk: usize, forward: [bool; 3]) -> (Real, u64) {
        let [nx, ny, nz] = self.spec.dims();
        let h = self.spec.cell_size();
        let (sy, sz) = (nx, nx * ny);
        let ord = |i: usize, n: usize, f: bool| if f { i } else { n - 1 - i };
        let k = ord(kk, nz, forward[2]);
        let has_zm = k > 0;
        let has_zp = k + 1 < nz;
        let inf = Real::INFINITY;
        let mut change: Real = 0.0;
        let mut updates = 0u64;
        let mut jj0 = 0;
        while jj0 < ny {
            let rows = ROWS_IN_FLIGHT.min(ny - jj0);
            if kk > 0 {
                let mut spins = 0u32;
                while self.progress[kk - 1].0.load(Ordering::Acquire) < jj0 + rows {
                    spins += 1;
                    if spins < 64 {
                        std::hint::spin_loop();
                    } else {
                        std::thread::yield_now();
                    }
                }
            }
            let mut base = [0usize; ROWS_IN_FLIGHT];
            let mut has_ym = [false; ROWS_IN_FLIGHT];
            let mut has_yp = [false; ROWS_IN_FLIGHT];
            for r in 0..rows {
                let j = ord(jj0 + r, ny, forward[1]);
                base[r] = j * sy + k * sz;
                has_ym[r] = j > 0;
                has_yp[r] = j + 1 < ny;
            }
            for step in 0..nx + rows - 1 {
                for r in 0..rows {
                    let Some(ii) = step.checked_sub(r).filter(|&ii| ii < nx) else {
                        continue;
                    };
                    let i = ord(ii, nx, forward[0]);
                    let idx = base[r] + i;
                    if !self.active[idx].load(Ordering::Relaxed) {
                        continue;
                    }
                    self.active[idx].store(false, Ordering::Relaxed);
                    let cur = self.get(idx);
                    let xm = if i > 0 { self.get(idx - 1) } else { inf };
                    let xp = if i + 1 < nx { self.get(idx + 1) } else { inf };
                    let ym = if has_ym[r] { self.get(idx - sy) } else { inf };
                    let yp = if has_yp[r] { self.get(idx + sy) } else { inf };
                    let zm = if has_zm { self.get(idx - sz) } else { inf };
                    let zp = if has_zp { self.get(idx + sz) } else { inf };
                    let (a, b, c) = (xm.min(xp), ym.min(yp), zm.min(zp));
                    // The solution is never below the smallest neighbour, so this node cannot drop.
                    if a.min(b).min(c) >= cur {
                        continue;
                    }
                    let x = eikonal_update(a, b, c, h);
                    if x < cur {
                        change = change.max(cur - x);
                        updates += 1;
                        self.u[idx].store(x.to_bits(), Ordering::Relaxed);
                        if cur - x > self.unlock {
                            let wake = |m: usize| {
                                if !self.frozen[m] {
                                    self.active[m].store(true, Ordering::Relaxed);
                                }
                            };
                            if i > 0 {
                                wake(idx - 1);
                            }
                            if i + 1 < nx {
                                wake(idx + 1);
                            }
                            if has_ym[r] {
                                wake(idx - sy);
                            }
                            if has_yp[r] {
                                wake(idx + sy);
                            }
                            if has_zm {
                                wake(idx - sz);
                            }
                            if has_zp {
                                wake(idx + sz);
                            }
                        }
                    }
                }
            }
            jj0 += rows;
            self.progress[kk].0.store(jj0, Ordering::Release);
        }
        (change, updates)
    }
}

/// Upwind solution of (x-a)² + (x-b)² + (x-c)² = h² using only neighbours below x.
#[inline]
fn eikonal_update(a: Real, b: Real, c: Real, h: Real) -> Real {
    // Sort so that a <= b <= c.
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    let (b, c) = if b <= c { (b, c) } else { (c, b) };
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    let x = a + h;
    if x <= b {
        return x;
    }
    let d = a - b;
    let x = 0.5 * (a + b + (2.0 * h * h - d * d).max(0.0).sqrt());
    if x <= c {
        return x;
    }
    let s = a + b + c;
    let q = a * a + b * b + c * c - h * h;
    (s + (s * s - 3.0 * q).max(0.0).sqrt()) / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Point;
    use rstest::rstest;

    #[rstest]
    #[case(0.0, Real::INFINITY, Real::INFINITY, 1.0)]
    #[case(0.0, 0.0, Real::INFINITY, 0.5f64.sqrt())]
    #[case(0.0, 0.0, 0.0, (1.0f64 / 3.0).sqrt())]
    #[case(2.0, 0.0, 5.0, 1.0)]
    fn update_solves_the_quadratic(#[case] a: Real, #[case] b: Real, #[case] c: Real, #[case] x: Real) {
        assert!((eikonal_update(a, b, c, 1.0) - x).abs() < 1e-15);
    }

    /// A plane front is reproduced exactly by the upwind scheme.
    #[test]
    fn plane_front_is_exact() {
        let spec = GridSpec::new(Point::origin(), 0.5, [12, 9, 7]).unwrap();
        let n = spec.node_count();
        let mut v = vec![Real::INFINITY; n];
        let mut frozen = vec![false; n];
        for k in 0..7 {
            for j in 0..9 {
                let idx = spec.index(0, j, k);
                v[idx] = 0.0;
                frozen[idx] = true;
            }
        }
        let r = fast_sweep(&spec, &mut v, &frozen, &SweepOptions::default());
        assert!(r.converged);
        assert!(r.rounds <= 2);
        for k in 0..7 {
            for j in 0..9 {
                for i in 0..12 {
                    assert!((v[spec.index(i, j, k)] - 0.5 * i as Real).abs() < 1e-14);
                }
            }
        }
    }

    /// A cap is never exceeded and nodes beyond it are left alone.
    #[test]
    fn cap_limits_values() {
        let spec = GridSpec::new(Point::origin(), 1.0, [20, 3, 3]).unwrap();
        let n = spec.node_count();
        let mut v = vec![4.0; n];
        let mut frozen = vec![false; n];
        for k in 0..3 {
            for j in 0..3 {
                v[spec.index(0, j, k)] = 0.0;
                frozen[spec.index(0, j, k)] = true;
            }
        }
        fast_sweep(&spec, &mut v, &frozen, &SweepOptions::default());
        assert_eq!(v[spec.index(3, 1, 1)], 3.0);
        assert_eq!(v[spec.index(10, 1, 1)], 4.0);
    }
}
