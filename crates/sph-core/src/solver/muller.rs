//! The paper's fluid model (Müller, Charypar and Gross 2003): an ideal-gas pressure, the
//! symmetrised pressure force with the spiky kernel, and viscosity with its own kernel.

use rayon::prelude::*;

use super::{Solver, SolverContext, SolverStats};
use crate::error::{Result, non_negative, positive};
use crate::fluid::FluidParams;
use crate::kernel::{DensityKernel, Kernel, Spiky, Viscosity};
use crate::math::{Real, Vector};

/// Parameters of [`Muller2003`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Muller2003Params {
    /// Gas stiffness `k` in `p = k (rho - rho0)`, m²/s² (its square root is the speed of sound).
    pub stiffness: Real,
    /// Dynamic viscosity `mu`, Pa·s; 0 skips the viscosity pass. The model needs strong
    /// damping: at 1 Pa·s a settling column at the default stiffness keeps splashing (peak
    /// speeds of 5 m/s after 1 s), at 10 Pa·s it comes to rest.
    pub viscosity: Real,
    /// Clamps negative pressures to zero. The printed model lets a free surface, whose
    /// density is deficient, pull with negative pressure; that pull clumps particles and
    /// ejects them at the stiffnesses a dam break needs, so the default clamps.
    pub clamp_negative: bool,
}

impl Default for Muller2003Params {
    fn default() -> Self {
        Self {
            stiffness: 1000.0,
            viscosity: 10.0,
            clamp_negative: true,
        }
    }
}

/// The explicit solver of Müller et al. 2003 (the paper's eq. (2)).
///
/// `p_i = k (rho_i - rho0)` (clamped at 0 unless disabled); `a_i = -(1/rho_i) Σ m (p_i + p_j) / (2 rho_j) ∇W_spiky
/// + (mu/rho_i) Σ m (v_j - v_i) / rho_j ∇²W_visc + g`, plus the wall's pressure
/// `-(max(p_i, 0)/rho_i) ∇Z` (walls push, they never pull).
#[derive(Clone, Debug)]
pub struct Muller2003 {
    params: Muller2003Params,
    pressure: Vec<Real>,
    accel: Vec<Vector>,
}

impl Muller2003 {
    /// A solver with the given parameters.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`](crate::SphError::InvalidParameter) naming the field.
    pub fn new(params: Muller2003Params) -> Result<Self> {
        positive("stiffness", params.stiffness)?;
        non_negative("viscosity", params.viscosity)?;
        Ok(Self {
            params,
            pressure: Vec::new(),
            accel: Vec::new(),
        })
    }
}

impl Solver for Muller2003 {
    fn name(&self) -> &'static str {
        "muller2003"
    }

    fn density_kernel(&self) -> DensityKernel {
        DensityKernel::Poly6
    }

    fn pressure_kernel(&self) -> DensityKernel {
        DensityKernel::Spiky
    }

    fn sound_speed(&self) -> Option<Real> {
        Some(self.params.stiffness.sqrt())
    }

    fn max_time_step(&self, params: &FluidParams, max_speed: Real) -> Real {
        0.4 * params.support() / (self.params.stiffness.sqrt() + max_speed)
    }

    fn update_velocities(&mut self, ctx: SolverContext<'_>) -> Result<SolverStats> {
        let n = ctx.positions.len();
        let rho0 = ctx.params.rest_density;
        let m = ctx.params.mass();
        let h = ctx.params.support();
        let k = self.params.stiffness;
        let mu = self.params.viscosity;
        let floor = if self.params.clamp_negative {
            0.0
        } else {
            Real::NEG_INFINITY
        };
        let spiky = Spiky::new(h);
        let visc = Viscosity::new(h);
        self.pressure.resize(n, 0.0);
        self.accel.resize(n, Vector::zeros());
        self.pressure
            .par_iter_mut()
            .zip(ctx.densities.par_iter())
            .with_min_len(1024)
            .for_each(|(p, &rho)| *p = (k * (rho - rho0)).max(floor));
        let pressure = &self.pressure;
        let x = ctx.positions;
        let rho = ctx.densities;
        let v: &[Vector] = ctx.velocities;
        let walls = !ctx.wall_gradient.is_empty();
        let g = ctx.gravity;
        self.accel
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, a)| {
                let xi = x[i];
                let pi = pressure[i];
                let mut fp = Vector::zeros();
                let mut fv = Vector::zeros();
                for &j in ctx.neighbours.neighbours(i) {
                    let j = j as usize;
                    let d = xi - x[j];
                    let r = d.norm();
                    if r > 0.0 {
                        fp += d * ((pi + pressure[j]) / (2.0 * rho[j]) * spiky.derivative(r) / r);
                    }
                    if mu > 0.0 {
                        fv += (v[j] - v[i]) * (visc.laplacian(r) / rho[j]);
                    }
                }
                let inv_rho = 1.0 / rho[i];
                let mut acc = g - fp * (m * inv_rho) + fv * (mu * m * inv_rho);
                if walls {
                    acc -= ctx.wall_gradient[i] * (pi.max(0.0) * inv_rho);
                }
                *a = acc;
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
                .zip(pressure.par_iter().zip(rho.par_iter()))
                .with_min_len(1024)
                .for_each(|(s, (&p, &rho))| *s = p.max(0.0) / rho * dt);
        }
        Ok(SolverStats::default())
    }
}
