//! Shared helpers: grids from closures, analytic ray casts and reflections, batch runs.

use collide_core::math::{Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles, PassReport};
use collide_predictive::{Predictive, PredictiveOptions};
use rand::Rng;
use sdf_grid::{FieldKind, GridSpec, SdfGrid};

/// A grid whose node values are `f` at the nodes.
pub fn grid_from(spec: GridSpec, kind: FieldKind, f: impl Fn(&Point) -> Real) -> SdfGrid {
    let [nx, ny, nz] = spec.dims();
    let mut values = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                values.push(f(&spec.node_position(i, j, k)));
            }
        }
    }
    SdfGrid::from_values(spec, kind, values).unwrap()
}

/// A uniformly distributed unit vector.
pub fn unit(rng: &mut impl Rng) -> Vector {
    loop {
        let v = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

/// An analytic surface: the first hit of a ray and the free-side normal there.
pub trait Analytic {
    /// Smallest `s` in `(eps, max]` at which `p + d s` meets the surface, approaching it.
    fn cast(&self, p: &Point, d: &Vector, max: Real) -> Option<Real>;
    /// Unit normal at a surface point, toward the free side.
    fn normal(&self, q: &Point) -> Vector;
}

/// The free side of a plane through `point` with unit `normal`.
pub struct PlaneSurface {
    /// A point on the plane.
    pub point: Point,
    /// Unit normal toward the free side.
    pub normal: Vector,
}

impl Analytic for PlaneSurface {
    fn cast(&self, p: &Point, d: &Vector, max: Real) -> Option<Real> {
        let dn = d.dot(&self.normal);
        if dn >= 0.0 {
            return None;
        }
        let s = (self.point - p).dot(&self.normal) / dn;
        (s >= 0.0 && s <= max).then_some(s)
    }
    fn normal(&self, _: &Point) -> Vector {
        self.normal
    }
}

/// A sphere of `radius`: free outside (`inside == false`) or free inside (a container).
pub struct SphereSurface {
    /// Centre.
    pub center: Point,
    /// Radius, metres.
    pub radius: Real,
    /// Whether the free side is inside.
    pub inside: bool,
}

impl Analytic for SphereSurface {
    fn cast(&self, p: &Point, d: &Vector, max: Real) -> Option<Real> {
        let m = p - self.center;
        let b = m.dot(d);
        let c = m.norm_squared() - self.radius * self.radius;
        let disc = b * b - c;
        if disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let s = if self.inside { -b + root } else { -b - root };
        // From outside the near root with an approaching ray; from inside the far root.
        let ok = if self.inside {
            s > 1e-12
        } else {
            s >= 0.0 && b < 0.0
        };
        (ok && s <= max).then_some(s)
    }
    fn normal(&self, q: &Point) -> Vector {
        let n = (q - self.center).normalize();
        if self.inside { -n } else { n }
    }
}

/// The end of a straight path of length `len` from `p` along unit `d`, reflected
/// elastically off `surface` at most `max_bounces` times; `None` if it needs more.
pub fn reflect_path(
    surface: &impl Analytic,
    p: Point,
    d: Vector,
    len: Real,
    max_bounces: u32,
) -> Option<(Point, u32)> {
    let (mut p, mut d, mut left) = (p, d, len);
    let mut bounces = 0;
    while let Some(s) = surface.cast(&p, &d, left) {
        if bounces == max_bounces {
            return None;
        }
        p += d * s;
        let n = surface.normal(&p);
        d -= n * (2.0 * d.dot(&n));
        left -= s;
        bounces += 1;
    }
    Some((p + d * left, bounces))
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
    let i = ((xs.len() - 1) as Real * q).round() as usize;
    xs[i]
}
