//! Shared helpers: grids from closures, analytic ray casts and reflections, batch runs.

use collide_core::math::{Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles, PassReport};
use collide_predictive::{Predictive, PredictiveOptions};
use harness::reference::AnalyticSurface;
use sdf_grid::{FieldKind, GridSpec, SdfGrid};

pub use harness::reference::{PlaneSurface, SphereSurface, random_unit_vector as unit};

/// A grid whose node values are `f` at the nodes.
pub fn grid_from(spec: GridSpec, kind: FieldKind, f: impl Fn(&Point) -> Real) -> SdfGrid {
    harness::reference::grid_from_fn(spec, kind, f).unwrap()
}

/// The end of a straight path of length `len` from `p` along unit `d`, reflected
/// elastically off `surface` at most `max_bounces` times, and the bounce count; `None` if
/// it needs more.
pub fn reflect_path(
    surface: &impl AnalyticSurface,
    p: Point,
    d: Vector,
    len: Real,
    max_bounces: u32,
) -> Option<(Point, u32)> {
    harness::reference::reflect_path(surface, p, d, len, max_bounces).map(|r| (r.end, r.bounces))
}

/// Runs one pass and returns its report.
pub fn run(
    options: PredictiveOptions,
    body: &Body<'_>,
    p: &mut [Point],
    v: &mut [Vector],
    hits: &mut [u32],
    dt: Real,
) -> PassReport {
    Predictive::new(options)
        .resolve(body, Particles::new(p, v).with_hits(hits), dt)
        .unwrap()
}

/// The `q`-quantile of `xs` (sorted in place).
pub fn quantile(xs: &mut [Real], q: Real) -> Real {
    xs.sort_by(Real::total_cmp);
    harness::reference::sorted_quantile(xs, q)
}
