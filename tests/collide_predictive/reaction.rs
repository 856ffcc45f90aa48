//! The body's reaction in a pass: the particles' change of momentum and of angular
//! momentum, against the impulses of analytic contacts.

use collide_core::math::{Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles};
use collide_penetration::Penetration;
use collide_predictive::Predictive;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sdf_grid::{FieldKind, GridSpec, SdfGrid};

use super::common::grid_from;

/// The solid half-space `z < 0` on a grid of 41^3 nodes, 0.05 m apart.
fn plane() -> SdfGrid {
    let spec = GridSpec::new(Point::new(-1.0, -1.0, -1.0), 0.05, [41, 41, 41]).unwrap();
    grid_from(spec, FieldKind::Signed, |p| p.z)
}

/// Particles above the solid half-space `z < 0`, falling at 1-3 m/s with a sideways drift;
/// about half reach the plane within `dt`.
fn falling(rng: &mut ChaCha8Rng, n: usize) -> (Vec<Point>, Vec<Vector>) {
    (0..n)
        .map(|_| {
            let p = Point::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(0.01..0.4),
            );
            let v = Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                -rng.random_range(1.0..3.0),
            );
            (p, v)
        })
        .unzip()
}

#[test]
fn reaction_is_the_moment_of_the_contact_impulses() {
    let grid = plane();
    let body = Body::new(&grid);
    let dt = 0.1;
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (mut p, mut v) = falling(&mut rng, 20_000);
    // The elastic bounce off `z = 0`: at `c = p + v t` with `t = z / |v_z|` the normal
    // velocity turns, an impulse of `2 |v_z|` along `z` per unit mass.
    let (mut momentum, mut moment, mut scale, mut hits) = (Vector::zeros(), Vector::zeros(), 0.0, 0);
    for (p, v) in p.iter().zip(&v) {
        let t = p.z / -v.z;
        if t < dt {
            let dv = Vector::z() * (-2.0 * v.z);
            let c = p + v * t;
            momentum += dv;
            moment += c.coords.cross(&dv);
            scale += c.coords.norm() * dv.norm();
            hits += 1;
        }
    }
    let report = Predictive::default()
        .resolve(&body, Particles::new(&mut p, &mut v), dt)
        .unwrap();
    assert_eq!(report.hits, hits);
    assert!(hits > 5_000 && hits < 15_000, "{hits}");
    // The particles leave their contacts 1e-9 h above the plane: a moment of that arm.
    let tolerance = 1e-9 * scale;
    assert!(
        (report.momentum_change - momentum).norm() <= tolerance,
        "{}",
        report.momentum_change - momentum
    );
    assert!(
        (report.angular_momentum_change - moment).norm() <= tolerance,
        "{}",
        report.angular_momentum_change - moment
    );
}

#[test]
fn particles_without_contact_and_culled_ones_exchange_nothing() {
    let grid = plane();
    let body = Body::new(&grid);
    let mut rng = ChaCha8Rng::seed_from_u64(32);
    let (mut p, mut v) = falling(&mut rng, 2_000);
    // A step too short for any particle to reach the plane.
    let report = Penetration::default()
        .resolve(&body, Particles::new(&mut p, &mut v), 1e-3)
        .unwrap();
    assert_eq!(report.hits, 0);
    assert_eq!(report.momentum_change, Vector::zeros());
    assert_eq!(report.angular_momentum_change, Vector::zeros());
}

#[test]
fn the_penetration_baseline_books_its_push_outs() {
    let grid = plane();
    let body = Body::new(&grid);
    let dt = 0.1;
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    let (p0, v0) = falling(&mut rng, 5_000);
    let (mut p, mut v) = (p0.clone(), v0.clone());
    let report = Penetration::default()
        .resolve(&body, Particles::new(&mut p, &mut v), dt)
        .unwrap();
    assert!(report.hits > 1_000, "{}", report.hits);
    // What every particle gained, summed independently of the pass.
    let mut momentum = Vector::zeros();
    let mut moment = Vector::zeros();
    for i in 0..p.len() {
        if v[i] != v0[i] || p[i] != p0[i] + v0[i] * dt {
            momentum += v[i] - v0[i];
            moment += p[i].coords.cross(&v[i]) - p0[i].coords.cross(&v0[i]);
        }
    }
    let scale: Real = v0.iter().map(|v| v.norm()).sum();
    assert!((report.momentum_change - momentum).norm() <= 1e-12 * scale);
    assert!((report.angular_momentum_change - moment).norm() <= 1e-12 * scale);
}
