//! The paper's predictive collision, eqs. (4)-(7) as printed.

use collide_core::math::{Point, Real, Vector};
use collide_core::{BodyKind, ParticleOutcome, StepContext, unit_or_none};

/// One particle by eqs. (4)-(7). `phi0 = phi(p_n)`.
///
/// * `N`: the unit central-difference normal at `p_n`; `phi_n = phi(p_n) - thickness`.
/// * Detection (4): `S_N = |v| cos(theta) dt = -(v . N) dt > phi_n`. The signed cosine is
///   kept, as printed, so a receding particle is never flagged.
/// * Contact time (5): `dt_c = phi_n / (phi_n + |phi_{n+1}|) dt` on a shell,
///   `phi_n / (phi_n - phi_{n+1}) dt` on a solid, with `phi_{n+1} = phi(p_n + v dt) -
///   thickness`. Guards the paper leaves out: a non-positive or non-finite denominator
///   (the linear model finds no crossing) means no contact, and `dt_c` is clamped to
///   `[0, dt]` (it leaves that range only for a particle that starts inside).
/// * Position (6) and velocity (7): `p' = p_n + v dt_c + v_r (dt - dt_c)`,
///   `v_r = v - 2 (N . v) N`: perfectly elastic and frictionless whatever the body's
///   coefficients, as in the paper.
pub(crate) fn resolve(
    ctx: &StepContext<'_>,
    phi0: Real,
    position: &mut Point,
    velocity: &mut Vector,
) -> ParticleOutcome {
    let (p, v, dt) = (*position, *velocity, ctx.dt);
    let free = p + v * dt;
    let phi_n = phi0 - ctx.thickness;
    let Some(n) = unit_or_none(&ctx.grid.gradient_central(&p)) else {
        *position = free;
        return ParticleOutcome::default();
    };
    let vn = v.dot(&n);
    if -vn * dt <= phi_n {
        *position = free;
        return ParticleOutcome::default();
    }
    let phi_1 = ctx.grid.distance(&free) - ctx.thickness;
    let denom = match ctx.body.kind() {
        BodyKind::Shell => phi_n + phi_1.abs(),
        BodyKind::Solid => phi_n - phi_1,
    };
    let dt_c = phi_n / denom * dt;
    if !(denom > 0.0 && dt_c.is_finite()) {
        *position = free;
        return ParticleOutcome::default();
    }
    let dt_c = dt_c.clamp(0.0, dt);
    let v_r = v - n * (2.0 * vn);
    *position = p + v * dt_c + v_r * (dt - dt_c);
    *velocity = v_r;
    ParticleOutcome {
        contacts: 1,
        residual_penetration: ctx.penetration_at(position),
        ..Default::default()
    }
}
