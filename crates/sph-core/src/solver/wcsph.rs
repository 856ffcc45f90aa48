//! Weakly compressible SPH (Becker and Teschner 2007): the Tait equation of state with a
//! stiffness from a speed of sound, the symmetric pressure force and artificial viscosity.

use rayon::prelude::*;

use super::{Solver, SolverContext, SolverStats};
use crate::error::{Result, SphError, non_negative, positive};
use crate::fluid::FluidParams;
use crate::kernel::{CubicSpline, DensityKernel, Kernel};
use crate::math::{Real, Vector};

/// Parameters of [`Wcsph`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WcsphParams {
    /// Speed of sound `c`, m/s: the stiffness is `B = rho0 c² / gamma`. About ten times
    /// the fastest flow keeps density errors near 1%.
    pub sound_speed: Real,
    /// Tait exponent `gamma` (7 for water).
    pub exponent: Real,
    /// Artificial viscosity `alpha` (Monaghan); 0 skips it.
    pub viscosity: Real,
}

impl Default for WcsphParams {
    fn default() -> Self {
        Self {
            sound_speed: 40.0,
            exponent: 7.0,
            viscosity: 0.2,
        }
    }
}

/// The weakly compressible solver.
///
/// `p_i = B ((rho_i/rho0)^gamma - 1)`, clamped at 0 so a free surface never pulls;
/// `a_i = -Σ m (p_i/rho_i² + p_j/rho_j²) ∇W - Σ m Π_ij ∇W - rho0 (p_i/rho_i²) ∇Z + g`
/// with `Π_ij = -2 alpha h c / (rho_i + rho_j) · (v_ij·x_ij) / (|x_ij|² + 0.01 h²)` for
/// approaching pairs, the cubic spline kernel throughout.
#[derive(Clone, Debug)]
pub struct Wcsph {
    params: WcsphParams,
    dp: Vec<Real>,
    accel: Vec<Vector>,
}

impl Wcsph {
    /// A solver with the given parameters.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] naming the field.
    pub fn new(params: WcsphParams) -> Result<Self> {
        positive("sound_speed", params.sound_speed)?;
        positive("exponent", params.exponent)?;
        if params.exponent < 1.0 {
            return Err(SphError::InvalidParameter {
                name: "exponent",
                value: params.exponent,
                reason: "must be at least 1",
            });
        }
        non_negative("viscosity", params.viscosity)?;
        Ok(Self {
            params,
            dp: Vec::new(),
            accel: Vec::new(),
        })
    }
}

impl Solver for Wcsph {
    fn name(&self) -> &'static str {
        "wcsph"
    }

    fn density_kernel(&self) -> DensityKernel {
        DensityKernel::CubicSpline
    }

    fn sound_speed(&self) -> Option<Real> {
        Some(self.params.sound_speed)
    }

    fn max_time_step(&self, params: &FluidParams, max_speed: Real) -> Real {
        // Monaghan's acoustic condition, with the artificial viscosity's share.
        0.4 * params.support() / (self.params.sound_speed * (1.0 + 0.6 * self.params.viscosity) + max_speed)
    }

    fn update_velocities(&mut self, ctx: SolverContext<'_>) -> Result<SolverStats> {
        let n = ctx.positions.len();
        let rho0 = ctx.params.rest_density;
        let m = ctx.params.mass();
        let h = ctx.params.support();
        let c = self.params.sound_speed;
        let gamma = self.params.exponent;
        let b = rho0 * c * c / gamma;
        let alpha = self.params.viscosity;
        let kernel = CubicSpline::new(h);
        self.dp.resize(n, 0.0);
        self.accel.resize(n, Vector::zeros());
        let integer_gamma = gamma == gamma.round() && gamma <= 16.0;
        self.dp
            .par_iter_mut()
            .zip(ctx.densities.par_iter())
            .with_min_len(1024)
            .for_each(|(dp, &rho)| {
                let ratio = (rho / rho0).max(1.0);
                let pow = if integer_gamma {
                    ratio.powi(gamma as i32)
                } else {
                    ratio.powf(gamma)
                };
                *dp = b * (pow - 1.0) / (rho * rho);
            });
        let dp = &self.dp;
        let x = ctx.positions;
        let rho = ctx.densities;
        let v: &[Vector] = ctx.velocities;
        let walls = !ctx.wall_gradient.is_empty();
        let g = ctx.gravity;
        let visc_coef = 2.0 * alpha * h * c;
        let eps = 0.01 * h * h;
        self.accel
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, a)| {
                let xi = x[i];
                let vi = v[i];
                let dpi = dp[i];
                let mut acc = Vector::zeros();
                for &j in ctx.neighbours.neighbours(i) {
                    let j = j as usize;
                    let d = xi - x[j];
                    let r2 = d.norm_squared();
                    if r2 == 0.0 {
                        continue;
                    }
                    let r = r2.sqrt();
                    let grad = d * (kernel.derivative(r) / r);
                    let mut s = dpi + dp[j];
                    if alpha > 0.0 {
                        let vx = (vi - v[j]).dot(&d);
                        if vx < 0.0 {
                            s -= visc_coef / (rho[i] + rho[j]) * vx / (r2 + eps);
                        }
                    }
                    acc -= grad * s;
                }
                acc *= m;
                if walls {
                    acc -= ctx.wall_gradient[i] * (rho0 * dpi);
                }
                *a = acc + g;
            });
        let dt = ctx.dt;
        ctx.velocities
            .par_iter_mut()
            .zip(self.accel.par_iter())
            .with_min_len(1024)
            .for_each(|(v, a)| *v += a * dt);
        if walls && !ctx.wall_impulse.is_empty() {
            ctx.wall_impulse
                .par_iter_mut()
                .zip(dp.par_iter())
                .with_min_len(1024)
                .for_each(|(s, &dpi)| *s = rho0 * dpi * dt);
        }
        Ok(SolverStats::default())
    }
}
