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

mod cg;

/// Particles with fewer neighbours than this take no part in the divergence solve: at a
/// free surface the velocity divergence is not a compression error. Walls count with the
/// neighbours they stand for ([`BULK_NEIGHBOURS`] times the wall volume fraction), so a
/// particle against a wall is not mistaken for one at a free surface.
const MIN_NEIGHBOURS_FOR_DIVERGENCE: Real = 20.0;

/// Particles per chunk of the neighbour lists (see [`NeighbourGrid::split_pairs`]).
const NEIGHBOUR_CHUNK: usize = crate::neighbour::CHUNK;

/// Relaxation of the projected Jacobi iterations: 1 diverges on the dam break's first
/// step, 0.35 needs over 100 iterations at a plate impact, 0.5 converges on both.
const RELAXATION: Real = 0.5;

/// Neighbours of a particle inside a rest lattice at `h = 2s`: 6 + 12 + 8 within `2s`.
const BULK_NEIGHBOURS: Real = 26.0;

/// Parameters of [`Dfsph`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DfsphParams {
    /// Tolerance of the constant-density solve: the mean predicted density error relative
    /// to the rest density (1e-3 is 0.1%), counting compression, and expansion where
    /// pressure remains that could be lowered.
    pub density_tolerance: Real,
    /// Tolerance of the divergence-free solve: the mean compression rate times `dt`,
    /// relative to the rest density; 0 skips the solve.
    pub divergence_tolerance: Real,
    /// Iteration cap of each solve.
    pub max_iterations: usize,
    /// Iterations each solve runs at least.
    pub min_iterations: usize,
    /// How the two pressure systems are solved.
    pub pressure_solver: PressureSolver,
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
            pressure_solver: PressureSolver::Jacobi,
            xsph: 0.5,
        }
    }
}

/// The method of DFSPH's pressure solves.
///
/// Both solve the same system: with `G(k)_i = Σ m (k_i + k_j) ∇W_ij + rho0 k_i ∇Z_i` and
/// the divergence `D(u)_i = Σ m (u_i - u_j)·∇W_ij + rho0 u_i·∇Z_i`, the velocity
/// correction `v -= dt G(k)` removes the error `b` when `s D(G(k)) = b` (`s = dt²` for the
/// density, `dt` for the divergence). `D` is the transpose of `G`, so the operator is
/// symmetric positive semi-definite on the particles being corrected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureSolver {
    /// Projected Jacobi iterations on the operator's diagonal, relaxed by
    /// 0.5 (unrelaxed iterations diverge once pressure may also fall), with
    /// the relaxation halved for a particle whose increment changes sign; each iteration
    /// also updates which particles are compressed.
    #[default]
    Jacobi,
    /// `faer`'s matrix-free conjugate gradient with a Jacobi preconditioner, on the
    /// particles compressed at the start of the solve; then Jacobi iterations if the set
    /// of compressed particles changed enough to leave the tolerance unmet.
    ConjugateGradient,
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
/// Both solves work on the pressure-like unknowns
/// `k_i = (rho*_i - rho0) / (dt² D_i)`, `D_i = |Σ m ∇W_ij + rho0 ∇Z_i|² + Σ |m ∇W_ij|²`,
/// applied as `v_i -= dt (Σ m (k_i + k_j) ∇W_ij + rho0 k_i ∇Z_i)`, by projected Jacobi
/// iterations or by conjugate gradients ([`PressureSolver`]). The unknowns are kept at
/// `k >= 0` (pressure pushes, never pulls) but may fall as well as rise within a solve,
/// so the warm start, the previous step's total, is undone where it no longer fits:
/// with increments clamped at zero instead, a particle's total could only grow, and an
/// impact's pressure was applied again every later step (a lone particle was thrown at
/// 6000 m/s). A solve that misses its tolerance within `max_iterations` stops the run
/// with [`SphError::NotConverged`] (the policy: a step is never silently taken with an
/// unconverged pressure; the driver restores the step's start velocities).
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
    /// Per-particle relaxation of the current solve.
    relax: Vec<Real>,
    scratch: Vec<Vector>,
    grads: Vec<Vector>,
    /// The unknowns applied this step, summed over both solves, while the walls' reaction
    /// is measured (empty otherwise): the wall term moved particle `i` by
    /// `-dt rho0 applied_i ∇Z_i`.
    applied: Vec<Real>,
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
            relax: Vec::new(),
            scratch: Vec::new(),
            grads: Vec::new(),
            applied: Vec::new(),
        })
    }
}

/// Read-only state shared by the solves of one step.
struct Step<'a> {
    x: &'a [crate::math::Point],
    rho: &'a [Real],
    wall_volume: &'a [Real],
    wall_gradient: &'a [Vector],
    wall_motion: &'a [Real],
    grid: &'a NeighbourGrid,
    /// `∇W_ij` per pair, in the grid's flat pair order: every sweep of both solves reads
    /// these instead of evaluating the kernel again.
    grads: &'a [Vector],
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

    /// `Σ_j m (v_i - v_j)·∇W_ij + rho0 (v_i - v_wall)·∇Z_i`: the rate of compression,
    /// kg/(m³ s). A wall moving into the fluid compresses it as the fluid moving into the
    /// wall does.
    #[inline]
    fn compression_rate(&self, i: usize, v: &[Vector]) -> Real {
        let vi = v[i];
        let grads = &self.grads[self.grid.pair_range(i)];
        // Summed per component: three independent additions a pair instead of one chain.
        let mut s = Vector::zeros();
        for (&j, g) in self.grid.neighbours(i).iter().zip(grads) {
            s += (vi - v[j as usize]).component_mul(g);
        }
        // The wall's gradient points into the wall, so moving towards it compresses.
        let wall = vi.dot(&self.wall(i));
        let wall = if self.wall_motion.is_empty() {
            wall
        } else {
            wall - self.wall_motion[i]
        };
        self.m * s.sum() + self.rho0 * wall
    }

    /// `Σ_j m (k_i + k_j) ∇W_ij + rho0 k_i ∇Z_i`.
    #[inline]
    fn pressure_gradient(&self, i: usize, k: &[Real]) -> Vector {
        let ki = k[i];
        let grads = &self.grads[self.grid.pair_range(i)];
        let mut g = Vector::zeros();
        for (&j, gw) in self.grid.neighbours(i).iter().zip(grads) {
            g += gw * (ki + k[j as usize]);
        }
        g * self.m + self.wall(i) * (self.rho0 * ki)
    }

    /// Applies `v -= dt ∇k`, and adds `k` to `total` if one is given: one pass, since the
    /// gradient reads `k` alone.
    fn apply(&self, v: &mut [Vector], k: &[Real], total: Option<&mut [Real]>) {
        let dt = self.dt;
        match total {
            Some(total) => v
                .par_iter_mut()
                .zip(total.par_iter_mut())
                .enumerate()
                .with_min_len(256)
                .for_each(|(i, (v, t))| {
                    *v -= self.pressure_gradient(i, k) * dt;
                    // Clamped against rounding: `t - t` may come out a hair below zero.
                    *t = (*t + k[i]).max(0.0);
                }),
            None => v
                .par_iter_mut()
                .enumerate()
                .with_min_len(256)
                .for_each(|(i, v)| *v -= self.pressure_gradient(i, k) * dt),
        }
    }
}

/// Particles per chunk of the residual sum: fixed, so the sum is the same for any thread
/// count.
const SUM_CHUNK: usize = 256;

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
        let kernel = CubicSpline::new(ctx.params.support());
        let (x, grid) = (ctx.positions, ctx.neighbours);
        // Taken out of `self` while the solves borrow it mutably; put back after.
        let mut grads = std::mem::take(&mut self.grads);
        grads.resize(grid.pair_count(), Vector::zeros());
        grid.split_pairs(&mut grads)
            .into_par_iter()
            .for_each(|(first, out)| {
                let mut k = 0;
                for i in first..(first + NEIGHBOUR_CHUNK).min(n) {
                    for &j in grid.neighbours(i) {
                        out[k] = kernel.gradient(&(x[i] - x[j as usize]));
                        k += 1;
                    }
                }
            });
        let step = Step {
            x,
            rho: ctx.densities,
            wall_volume: ctx.wall_volume,
            wall_gradient: ctx.wall_gradient,
            wall_motion: ctx.wall_motion,
            grid,
            grads: &grads,
            kernel,
            m: ctx.params.mass(),
            rho0: ctx.params.rest_density,
            dt: ctx.dt,
        };
        let track = !ctx.wall_gradient.is_empty() && !ctx.wall_impulse.is_empty();
        self.applied.clear();
        if track {
            self.applied.resize(n, 0.0);
        }
        let result = self.solve_step(&step, ctx.velocities, ctx.gravity, ctx.step);
        self.grads = grads;
        if track && result.is_ok() {
            let scale = ctx.dt * ctx.params.rest_density;
            ctx.wall_impulse
                .par_iter_mut()
                .zip(self.applied.par_iter())
                .with_min_len(1024)
                .for_each(|(s, a)| *s = scale * a);
        }
        result
    }

    fn reorder(&mut self, order: &[u32]) {
        for a in [&mut self.warm_density, &mut self.warm_divergence] {
            // Particles added since the last step start cold.
            a.resize(order.len(), 0.0);
            crate::neighbour::permute(a, order);
        }
    }

    fn state(&self) -> Vec<Vec<Real>> {
        vec![self.warm_density.clone(), self.warm_divergence.clone()]
    }

    fn set_state(&mut self, state: Vec<Vec<Real>>, particles: usize) -> Result<()> {
        let bad = |value: Real, reason| SphError::InvalidParameter {
            name: "dfsph state",
            value,
            reason,
        };
        let [density, divergence]: [Vec<Real>; 2] = state.try_into().map_err(|s: Vec<Vec<Real>>| {
            bad(s.len() as Real, "must hold two arrays (density, divergence)")
        })?;
        for a in [&density, &divergence] {
            if !a.is_empty() && a.len() != particles {
                return Err(bad(
                    a.len() as Real,
                    "arrays must be empty or one value a particle",
                ));
            }
            if let Some(v) = a.iter().find(|v| !v.is_finite()) {
                return Err(bad(*v, "must be finite"));
            }
        }
        self.warm_density = density;
        self.warm_divergence = divergence;
        Ok(())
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
    /// The step after the pair gradients: the diagonal, both solves and the non-pressure
    /// update in between.
    fn solve_step(
        &mut self,
        step: &Step<'_>,
        v: &mut [Vector],
        g: Vector,
        step_index: u64,
    ) -> Result<SolverStats> {
        let n = v.len();
        let p = self.params;
        let dt = step.dt;
        for a in [&mut self.factor, &mut self.k, &mut self.total, &mut self.relax] {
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
                let mut sum = step.wall(i) * step.rho0;
                let mut sq = 0.0;
                for g in &step.grads[step.grid.pair_range(i)] {
                    let g = g * step.m;
                    sum += g;
                    sq += g.norm_squared();
                }
                let d = sum.norm_squared() + sq;
                // D vanishes only for a particle with neither neighbours nor walls.
                *f = if d > 0.0 && d.is_finite() { 1.0 / d } else { 0.0 };
            });

        let mut stats = SolverStats::default();
        if p.divergence_tolerance > 0.0 {
            let (it, res) = self.solve(step, v, Solve::Divergence, step_index)?;
            stats.divergence_iterations = it;
            stats.divergence_residual = res;
        }

        // Gravity and XSPH smoothing, from the divergence-free velocities.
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

        let (it, res) = self.solve(step, v, Solve::Density, step_index)?;
        stats.iterations = it;
        stats.residual = res;
        Ok(stats)
    }

    /// Runs one pressure solve on `v`; returns (iterations, final residual).
    ///
    /// Projected Jacobi on the total unknowns `k >= 0`: each iteration moves `k_i` by
    /// `RELAXATION * e_i / (s D_i)`, where `e_i` is the predicted error, taken whole where
    /// the particle is compressed and, where it expands, only down to `k_i = 0`. Pressure
    /// can thus fall as well as rise: a warm start or an iteration that overshoots is
    /// undone rather than applied again every later step.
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
            let factor = &self.factor;
            self.total
                .par_iter_mut()
                .zip(warm.par_iter())
                .enumerate()
                .with_min_len(1024)
                .for_each(|(i, (t, w))| {
                    *t = if factor[i] > 0.0 && takes_part(step, which, i) {
                        (w / scale).max(0.0)
                    } else {
                        0.0
                    };
                });
        }
        let mut iterations = 0;
        if p.pressure_solver == PressureSolver::ConjugateGradient {
            iterations = self.conjugate_gradient(step, v, which, tolerance, step_index)?;
        }
        step.apply(v, &self.total, None);
        add_applied(&mut self.applied, &self.total);

        let mut residual;
        let mut sweeps = 0;
        loop {
            // The residual per particle and this iteration's increments, summed by chunk.
            let vv: &[Vector] = v;
            let factor = &self.factor;
            let total = &self.total;
            // Conjugate gradients may have counted iterations already.
            let first = sweeps == 0;
            sweeps += 1;
            let sums: Vec<Real> = self
                .k
                .par_chunks_mut(SUM_CHUNK)
                .zip(self.relax.par_chunks_mut(SUM_CHUNK))
                .enumerate()
                .map(|(c, (ks, ws))| {
                    let mut sum = 0.0;
                    for (o, (k, w)) in ks.iter_mut().zip(ws.iter_mut()).enumerate() {
                        let i = c * SUM_CHUNK + o;
                        let f = factor[i];
                        let e = match error_of(step, vv, which, i) {
                            // Expansion is removed only as far as the pressure it came from.
                            Some(e) if f > 0.0 => e.max(-total[i] * scale / f),
                            _ => 0.0,
                        };
                        sum += e.abs();
                        if first {
                            *w = RELAXATION;
                        } else if e * *k < 0.0 {
                            // The increment flipped sign: this particle overshoots
                            // (particles nearly on top of one another each correct the
                            // same error).
                            *w *= 0.5;
                        }
                        *k = *w * e / scale * f;
                    }
                    sum
                })
                .collect();
            let mean = sums.iter().sum::<Real>() / n.max(1) as Real;
            residual = match which {
                Solve::Divergence => mean * dt / rho0,
                Solve::Density => mean / rho0,
            };
            // Conjugate gradients have iterated already; Jacobi runs at least its minimum.
            let enough =
                iterations >= p.min_iterations || p.pressure_solver == PressureSolver::ConjugateGradient;
            if (residual <= tolerance && enough) || n == 0 {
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
            step.apply(v, &self.k, Some(&mut self.total));
            add_applied(&mut self.applied, &self.k);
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

/// Adds the unknowns just applied to `applied`, when the walls' reaction is measured
/// (`applied` is empty otherwise).
fn add_applied(applied: &mut [Real], k: &[Real]) {
    if !applied.is_empty() {
        applied
            .par_iter_mut()
            .zip(k.par_iter())
            .with_min_len(1024)
            .for_each(|(a, k)| *a += k);
    }
}

/// Whether particle `i` takes part in the solve: all do in the density solve; in the
/// divergence solve only those with enough neighbours (walls counting with the neighbours
/// they stand for), since at a free surface the velocity divergence is no compression.
fn takes_part(step: &Step<'_>, which: Solve, i: usize) -> bool {
    match which {
        Solve::Density => true,
        Solve::Divergence => {
            let wall = if step.wall_volume.is_empty() {
                0.0
            } else {
                step.wall_volume[i]
            };
            (step.grid.neighbours(i).len() as Real) + BULK_NEIGHBOURS * wall >= MIN_NEIGHBOURS_FOR_DIVERGENCE
        }
    }
}

/// Per-particle error of a solve, signed: the predicted compression (density, kg/m³) or
/// the compression rate (divergence, kg/(m³ s)); `None` for a particle the solve leaves
/// alone (see [`takes_part`]).
fn error_of(step: &Step<'_>, v: &[Vector], which: Solve, i: usize) -> Option<Real> {
    if !takes_part(step, which, i) {
        return None;
    }
    let rate = step.compression_rate(i, v);
    Some(match which {
        Solve::Divergence => rate,
        Solve::Density => step.rho[i] + step.dt * rate - step.rho0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Bounds, Point};
    use crate::{Simulation, SimulationConfig};

    /// A fluid at rest given the warm start of a long-past impact: the projected iterations
    /// undo it within the step instead of applying it again (a total that can only grow
    /// kept such a pressure for good).
    #[test]
    fn a_warm_start_that_no_longer_fits_is_undone() {
        let mut config = SimulationConfig::new(
            Bounds::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0)),
            0.01,
        );
        config.gravity = Vector::zeros();
        let solver = Dfsph::new(DfsphParams::default()).unwrap();
        let mut sim = Simulation::without_walls(config, Box::new(solver)).unwrap();
        let block = Bounds::new(Point::new(0.0, 0.0, 0.0), Point::new(0.2, 0.2, 0.2));
        sim.add_block(&block, Vector::zeros()).unwrap();
        let n = sim.fluid().len();
        let mut snapshot = sim.snapshot();
        // Stored as k dt² (density) and k dt (divergence): some 10⁵ Pa at dt = 0.01 s.
        snapshot.solver_state = vec![vec![1e-3; n], vec![1e-1; n]];
        sim.restore(snapshot).unwrap();
        let report = sim.step().unwrap();
        let state = sim.snapshot().solver_state;
        let largest = state.iter().flatten().fold(0.0, |a: Real, w| a.max(*w));
        assert!(largest < 1e-4, "warm start kept: {largest}");
        assert!(report.max_speed < 0.5, "{} m/s", report.max_speed);
    }
}
