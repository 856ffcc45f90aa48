//! The ranges a scene's physical parameters must fall in: far wider than any real scene
//! needs, narrow enough that no value overflows densities, forces or step counts.

use sph_core::Real;

use crate::spec::{Scene, TimeStepDesc};

/// Nothing, or the field out of range and what is wrong with it.
type Checked = Result<(), (String, String)>;

/// Spacings a scene may use, metres.
pub const SPACING_RANGE: (Real, Real) = (1e-6, 10.0);
/// Rest densities a scene may use, kg/m³ (from a thin gas to far past any metal).
pub const REST_DENSITY_RANGE: (Real, Real) = (1e-3, 1e6);
/// The largest magnitude of gravity, m/s².
pub const MAX_GRAVITY: Real = 1e4;
/// The longest step, seconds; a step may not exceed the duration either.
pub const MAX_TIME_STEP: Real = 10.0;
/// The largest CFL number.
pub const MAX_CFL: Real = 10.0;
/// The largest speed a scene may give a block, a nozzle or the blow-up bound, m/s.
pub const MAX_SPEED: Real = 1e4;
/// The largest relative density error a limit or a solver tolerance may name.
pub const MAX_RELATIVE_ERROR: Real = 10.0;

/// The first physical parameter of `sc` outside its range, as its field and a message
/// with the value and the accepted range. Serde has checked that each is finite and of
/// the right sign; these bounds catch values that would overflow densities or forces.
pub(crate) fn check_ranges(sc: &Scene) -> Checked {
    let duration = sc.duration.0;
    let max_step = MAX_TIME_STEP.min(duration);
    let step_unit = if duration < MAX_TIME_STEP {
        "s (the duration)"
    } else {
        "s"
    };
    within("spacing", sc.spacing.0, SPACING_RANGE, "m")?;
    within("rest_density", sc.rest_density.0, REST_DENSITY_RANGE, "kg/m³")?;
    at_most("gravity", norm(&sc.gravity.0), MAX_GRAVITY, "m/s² in magnitude")?;
    match sc.time_step {
        TimeStepDesc::Fixed(dt) => at_most("time_step.fixed", dt.0, max_step, step_unit)?,
        TimeStepDesc::Cfl(c) => {
            at_most("time_step.cfl.number", c.number.0, MAX_CFL, "")?;
            at_most("time_step.cfl.max", c.max.0, max_step, step_unit)?;
        }
    }
    for (k, b) in sc.fluid.iter().enumerate() {
        let v = norm(&b.velocity.0);
        at_most(&format!("fluid[{k}].velocity"), v, MAX_SPEED, "m/s in magnitude")?;
    }
    for (k, e) in sc.emitters.iter().enumerate() {
        at_most(&format!("emitters[{k}].speed"), e.speed.0, MAX_SPEED, "m/s")?;
    }
    if let Some(v) = sc.limits.max_speed {
        at_most("limits.max_speed", v.0, MAX_SPEED, "m/s")?;
    }
    let e = sc.limits.max_density_error.0;
    at_most("limits.max_density_error", e, MAX_RELATIVE_ERROR, "")?;
    at_most(
        "limits.halve_above",
        sc.limits.halve_above.0,
        MAX_RELATIVE_ERROR,
        "",
    )?;
    for (field, value, max, unit) in sc.solver.ranges() {
        at_most(&format!("solver.{field}"), value, max, unit)?;
    }
    Ok(())
}

/// A number as people write it: plain near one, with an exponent far from it.
fn num(v: Real) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The length of `v`, scaled so that components near the largest float do not overflow.
fn norm(v: &[Real; 3]) -> Real {
    let m = v.iter().fold(0.0, |m: Real, c| m.max(c.abs()));
    if m == 0.0 {
        return 0.0;
    }
    m * v.iter().map(|c| (c / m) * (c / m)).sum::<Real>().sqrt()
}

fn within(field: &str, value: Real, (lo, hi): (Real, Real), unit: &str) -> Checked {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err((
            field.to_string(),
            format!(
                "{} is out of range: accepted {} to {} {unit}",
                num(value),
                num(lo),
                num(hi)
            )
            .trim_end()
            .to_string(),
        ))
    }
}

fn at_most(field: &str, value: Real, max: Real, unit: &str) -> Checked {
    if value <= max {
        Ok(())
    } else {
        Err((
            field.to_string(),
            format!(
                "{} is out of range: accepted at most {} {unit}",
                num(value),
                num(max)
            )
            .trim_end()
            .to_string(),
        ))
    }
}
