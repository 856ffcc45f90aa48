//! Divergence-free SPH (Bender and Koschier 2015, 2017): an implicit pressure solver that
//! enforces constant density and a divergence-free velocity field each step, so the step is
//! bounded by a CFL number rather than by a speed of sound.

use rayon::prelude::*;

use super::{Solver, SolverContext, SolverStats};
use crate::error::{Result, SphError, non_negative, positive};
use crate::fluid::FluidParams;
use crate::kernel::{CubicSpline, DensityKernel, Kernel};
use crate::math::{Real, Vector};
use crate::neighbour::NeighbourGrid;

/// Particles with fewer neighbours than this take no part in the divergence solve: at a
/// free surface the velocity divergence is not a compression error.
const MIN_NEIGHBOURS_FOR_DIVERGENCE: usize = 20;

/// Parameters of [`Dfsph`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DfsphParams {
    /// Tolerance of the constant-density solve: the mean predicted compression, relative
    /// to the rest density (1e-3 is 0.1%).
    pub density_tolerance: Real,
    /// Tolerance of the divergence-free solve: the mean compression rate times `dt`,
    /// relative to the rest density; 0 skips the solve.
    pub divergence_tolerance: Real,
    /// Iteration cap of each solve.
    pub max_iterations: usize,
    /// Iterations each solve runs at least.
    pub min_iterations: usize,
    /// XSPH velocity smoothing (dimensionless, 0 skips it): `v_i += eps Σ m/rho_j (v_j - v_i) W`.
    /// DFSPH has no other viscosity; at 0.05 a dam break at dt = 5e-4 s shoots jets of
    /// 16-30 m/s along the container's edges within 0.1 s, at 0.5 (the default) its front
    /// runs at a few m/s.
    pub xsph: Real,
}

impl Default for DfsphParams {
    fn default() -> Self {
        Self {
            density_tolerance: 1e-3,
            divergence_tolerance: 1e-2,
            max_iterations: 100,
            min_iterations: 2,
            xsph: 0.5,
        }
    }
}

/// The DFSPH solver. Per step, on the velocities `v` of the driver's state:
///
/// 1. the divergence-free solve corrects `v` until `mean(max(Dρ/Dt, 0)) dt / rho0` is
///    below its tolerance;
/// 2. gravity and XSPH smoothing give the predicted velocity `v*`;
/// 3. the constant-density solve corrects `v*` until the density predicted at the end of
///    the step, `rho* = rho + dt Σ m (v*_i - v*_j)·∇W`, is within tolerance of `rho0` on
///    average.
///
/// Both solves are relaxed Jacobi iterations on the pressure-like unknowns
/// `k_i = (rho*_i - rho0) / (dt² D_i)`, `D_i = |Σ m ∇W_ij + rho0 ∇Z_i|² + Σ |m ∇W_ij|²`,
/// applied as `v_i -= dt (Σ m (k_i + k_j) ∇W_ij + rho0 k_i ∇Z_i)`; both are warm-started
/// from the previous step's total. A solve that misses its tolerance within
/// `max_iterations` stops the run with [`SphError::NotConverged`] (the policy: a step is
/// never silently taken with an unconverged pressure).
#[derive(Clone, Debug)]
pub struct Dfsph {
    params: DfsphParams,
    /// `1 / D_i` (0 where `D_i` vanishes).
    factor: Vec<Real>,
    /// The current iteration's unknowns.
    k: Vec<Real>,
    /// Warm starts: the previous step's totals times `dt²` (density) and `dt` (divergence).
    warm_density: Vec<Real>,
    warm_divergence: Vec<Real>,
    /// Accumulated unknowns of this step.
    total: Vec<Real>,
    residual: Vec<Real>,
    scratch: Vec<Vector>,
}

impl Dfsph {
    /// A solver with the given parameters.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] naming the field.
    pub fn new(params: DfsphParams) -> Result<Self> {
        positive("density_tolerance", params.density_tolerance)?;
        non_negative("divergence_tolerance", params.divergence_tolerance)?;
        non_negative("xsph", params.xsph)?;
        if params.max_iterations == 0 || params.min_iterations > params.max_iterations {
            return Err(SphError::InvalidParameter {
                name: "max_iterations",
                value: params.max_iterations as Real,
                reason: "must be positive and at least min_iterations",
            });
        }
        Ok(Self {
            params,
            factor: Vec::new(),
            k: Vec::new(),
            warm_density: Vec::new(),
            warm_divergence: Vec::new(),
            total: Vec::new(),
            residual: Vec::new(),
            scratch: Vec::new(),
        })
    }
}

/// Read-only state shared by the solves of one step.
struct Step<'a> {
    x: &'a [crate::math::Point],
    rho: &'a [Real],
    wall_gradient: &'a [Vector],
    grid: &'a NeighbourGrid,
    kernel: CubicSpline,
    m: Real,
    rho0: Real,
    dt: Real,
}

impl Step<'_> {
    #[inline]
    fn wall(&self, i: usize) -> Vector {
        if self.wall_gradient.is_empty() {
            Vector::zeros()
        } else {
            self.wall_gradient[i]
        }
    }

    /// `Σ_j m (v_i - v_j)·∇W_ij + rho0 v_i·∇Z_i`: the rate of compression, kg/(m³ s).
    #[inline]
    fn compression_rate(&self, i: usize, v: &[Vector]) -> Real {
        let xi = self.x[i];
        let vi = v[i];
        let mut s = 0.0;
        for &j in self.grid.neighbours(i) {
            let j = j as usize;
            s += (vi - v[j]).dot(&self.kernel.gradient(&(xi - self.x[j])));
        }
        // The wall's gradient points into the wall, so moving towards it compresses.
        self.m * s + self.rho0 * vi.dot(&self.wall(i))
    }

    /// `Σ_j m (k_i + k_j) ∇W_ij + rho0 k_i ∇Z_i`.
    #[inline]
    fn pressure_gradient(&self, i: usize, k: &[Real]) -> Vector {
        let xi = self.x[i];
        let ki = k[i];
        let mut g = Vector::zeros();
        for &j in self.grid.neighbours(i) {
            let j = j as usize;
            g += self.kernel.gradient(&(xi - self.x[j])) * (ki + k[j]);
        }
        g * self.m + self.wall(i) * (self.rho0 * ki)
    }

    /// Applies `v -= dt ∇k`.
    fn apply(&self, v: &mut [Vector], k: &[Real], scratch: &mut Vec<Vector>) {
        scratch.resize(v.len(), Vector::zeros());
        scratch
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, g)| *g = self.pressure_gradient(i, k));
        let dt = self.dt;
        v.par_iter_mut()
            .zip(scratch.par_iter())
            .with_min_len(1024)
            .for_each(|(v, g)| *v -= g * dt);
    }
}

/// Sums fixed chunks in order, so the result is the same for any thread count.
fn ordered_sum(values: &[Real]) -> Real {
    let parts: Vec<Real> = values.par_chunks(4096).map(|c| c.iter().sum()).collect();
    parts.iter().sum()
}

impl Solver for Dfsph {
    fn name(&self) -> &'static str {
        "dfsph"
    }

    fn density_kernel(&self) -> DensityKernel {
        DensityKernel::CubicSpline
    }

    fn sound_speed(&self) -> Option<Real> {
        None
    }

    fn max_time_step(&self, _params: &FluidParams, _max_speed: Real) -> Real {
        Real::INFINITY
    }

    fn update_velocities(&mut self, ctx: SolverContext<'_>) -> Result<SolverStats> {
        let n = ctx.positions.len();
        let p = self.params;
        let step = Step {
            x: ctx.positions,
            rho: ctx.densities,
            wall_gradient: ctx.wall_gradient,
            grid: ctx.neighbours,
            kernel: CubicSpline::new(ctx.params.support()),
            m: ctx.params.mass(),
            rho0: ctx.params.rest_density,
            dt: ctx.dt,
        };
        let dt = ctx.dt;
        let v = ctx.velocities;
        for a in [&mut self.factor, &mut self.k, &mut self.total, &mut self.residual] {
            a.resize(n, 0.0);
        }
        self.warm_density.resize(n, 0.0);
        self.warm_divergence.resize(n, 0.0);

        // The diagonal of the pressure system.
        self.factor
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, f)| {
                let xi = step.x[i];
                let mut sum = step.wall(i) * step.rho0;
                let mut sq = 0.0;
                for &j in step.grid.neighbours(i) {
                    let g = step.kernel.gradient(&(xi - step.x[j as usize])) * step.m;
                    sum += g;
                    sq += g.norm_squared();
                }
                let d = sum.norm_squared() + sq;
                *f = if d > 1e-9 * step.m * step.m { 1.0 / d } else { 0.0 };
            });

        let mut stats = SolverStats::default();
        if p.divergence_tolerance > 0.0 {
            let (it, res) = self.solve(&step, v, Solve::Divergence, ctx.step)?;
            stats.divergence_iterations = it;
            stats.divergence_residual = res;
        }

        // Gravity and XSPH smoothing, from the divergence-free velocities.
        let g = ctx.gravity;
        if p.xsph > 0.0 {
            let v_old: &[Vector] = v;
            self.scratch.resize(n, Vector::zeros());
            self.scratch
                .par_iter_mut()
                .enumerate()
                .with_min_len(256)
                .for_each(|(i, out)| {
                    let xi = step.x[i];
                    let mut s = Vector::zeros();
                    for &j in step.grid.neighbours(i) {
                        let j = j as usize;
                        let w = step.kernel.value_r2((xi - step.x[j]).norm_squared());
                        s += (v_old[j] - v_old[i]) * (w / step.rho[j]);
                    }
                    *out = v_old[i] + s * (p.xsph * step.m) + g * dt;
                });
            v.copy_from_slice(&self.scratch);
        } else {
            v.par_iter_mut().with_min_len(1024).for_each(|v| *v += g * dt);
        }

        let (it, res) = self.solve(&step, v, Solve::Density, ctx.step)?;
        stats.iterations = it;
        stats.residual = res;
        Ok(stats)
    }

    fn reorder(&mut self, order: &[u32]) {
        for a in [&mut self.warm_density, &mut self.warm_divergence] {
            if a.len() == order.len() {
                crate::neighbour::permute(a, order);
            } else {
                // Particles were added since the last step: start them cold.
                a.resize(order.len(), 0.0);
                crate::neighbour::permute(a, order);
            }
        }
    }

    fn retain(&mut self, keep: &[bool]) {
        for a in [&mut self.warm_density, &mut self.warm_divergence] {
            if a.len() == keep.len() {
                let mut w = 0;
                for r in 0..keep.len() {
                    if keep[r] {
                        a[w] = a[r];
                        w += 1;
                    }
                }
                a.truncate(w);
            }
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Solve {
    Divergence,
    Density,
}

impl Dfsph {
    /// Runs one pressure solve on `v`; returns (iterations, final residual).
    fn solve(
        &mut self,
        step: &Step<'_>,
        v: &mut [Vector],
        which: Solve,
        step_index: u64,
    ) -> Result<(usize, Real)> {
        let n = v.len();
        let dt = step.dt;
        let rho0 = step.rho0;
        let p = self.params;
        let (tolerance, name) = match which {
            Solve::Divergence => (p.divergence_tolerance, "divergence-free"),
            Solve::Density => (p.density_tolerance, "constant-density"),
        };
        // The unknowns scale as 1/dt² (density) or 1/dt (divergence); warm starts are
        // stored scaled so a change of step keeps them meaningful.
        let scale = match which {
            Solve::Divergence => dt,
            Solve::Density => dt * dt,
        };
        {
            let warm = match which {
                Solve::Divergence => &self.warm_divergence,
                Solve::Density => &self.warm_density,
            };
            self.k
                .par_iter_mut()
                .zip(warm.par_iter())
                .for_each(|(k, w)| *k = w / scale);
        }
        step.apply(v, &self.k, &mut self.scratch);
        self.total.copy_from_slice(&self.k);

        let mut iterations = 0;
        let mut residual;
        loop {
            // The residual per particle and this iteration's unknowns.
            let vv: &[Vector] = v;
            let factor = &self.factor;
            self.residual
                .par_iter_mut()
                .zip(self.k.par_iter_mut())
                .enumerate()
                .with_min_len(256)
                .for_each(|(i, (r, k))| {
                    let rate = step.compression_rate(i, vv);
                    let e = match which {
                        Solve::Divergence => {
                            if step.grid.neighbours(i).len() < MIN_NEIGHBOURS_FOR_DIVERGENCE {
                                0.0
                            } else {
                                rate.max(0.0)
                            }
                        }
                        // Predicted density error; only compression is corrected.
                        Solve::Density => (step.rho[i] + dt * rate - rho0).max(0.0),
                    };
                    *r = e;
                    *k = match which {
                        Solve::Divergence => e / dt * factor[i],
                        Solve::Density => e / (dt * dt) * factor[i],
                    };
                });
            let mean = ordered_sum(&self.residual) / n.max(1) as Real;
            residual = match which {
                Solve::Divergence => mean * dt / rho0,
                Solve::Density => mean / rho0,
            };
            if (residual <= tolerance && iterations >= p.min_iterations) || n == 0 {
                break;
            }
            if iterations >= p.max_iterations {
                return Err(SphError::NotConverged {
                    step: step_index,
                    solve: name,
                    iterations,
                    residual,
                });
            }
            step.apply(v, &self.k, &mut self.scratch);
            self.total
                .par_iter_mut()
                .zip(self.k.par_iter())
                .for_each(|(t, k)| *t += k);
            iterations += 1;
        }
        let warm = match which {
            Solve::Divergence => &mut self.warm_divergence,
            Solve::Density => &mut self.warm_density,
        };
        warm.par_iter_mut()
            .zip(self.total.par_iter())
            .for_each(|(w, t)| *w = t * scale);
        Ok((iterations, residual))
    }
}
