//! Velocity response at a contact: restitution on the normal part, Coulomb friction on the
//! tangential part.

use sdf_grid::math::{Real, Vector};

/// The velocity after a contact with unit `normal` (world frame, pointing to the free
/// side), in m/s.
///
/// A velocity that does not approach the surface (`v . n >= 0`) is returned unchanged.
/// Otherwise the normal part is reversed and scaled by `restitution`, and the tangential
/// part loses at most `friction` times the normal impulse per unit mass, `(1 + e)|v_n|`,
/// stopping at zero (Coulomb: sticking, never reversing). For `restitution <= 1` the speed
/// never grows.
#[inline]
pub fn contact_response(velocity: &Vector, normal: &Vector, restitution: Real, friction: Real) -> Vector {
    let vn = velocity.dot(normal);
    if vn >= 0.0 {
        return *velocity;
    }
    let tangential = velocity - normal * vn;
    if friction == 0.0 {
        // The same value as below (`keep` is 1, or the tangent is zero), without the
        // square root and the division that only friction needs.
        return tangential - normal * (restitution * vn);
    }
    let impulse = (1.0 + restitution) * -vn;
    let vt = tangential.norm();
    let keep = if vt > 0.0 {
        (1.0 - friction * impulse / vt).max(0.0)
    } else {
        0.0
    };
    tangential * keep - normal * (restitution * vn)
}

/// A unit vector along `g`, or `None` when `g` is too short to have a direction or is not
/// finite.
#[inline]
pub fn unit_or_none(g: &Vector) -> Option<Vector> {
    let n = g.norm();
    if n > 1e-12 && n.is_finite() {
        Some(g / n)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rstest::rstest;

    #[rstest]
    #[case(1.0, 0.0, Vector::new(5.0, 5.0, 0.0))]
    #[case(0.0, 0.0, Vector::new(5.0, 0.0, 0.0))]
    #[case(0.5, 0.0, Vector::new(5.0, 2.5, 0.0))]
    #[case(0.0, 1.0, Vector::new(0.0, 0.0, 0.0))]
    #[case(1.0, 0.25, Vector::new(2.5, 5.0, 0.0))]
    fn reflects_off_a_floor(#[case] e: Real, #[case] mu: Real, #[case] expected: Vector) {
        let v = contact_response(&Vector::new(5.0, -5.0, 0.0), &Vector::y(), e, mu);
        assert!((v - expected).norm() < 1e-14, "{v:?}");
    }

    #[test]
    fn receding_velocity_is_untouched() {
        let v = Vector::new(1.0, 0.5, -2.0);
        assert_eq!(contact_response(&v, &Vector::y(), 0.3, 0.7), v);
    }

    #[test]
    fn speed_never_grows() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..10_000 {
            let v = Vector::new(
                rng.random_range(-9.0..9.0),
                rng.random_range(-9.0..9.0),
                rng.random_range(-9.0..9.0),
            );
            let n = unit_or_none(&Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ))
            .unwrap();
            let out = contact_response(&v, &n, rng.random_range(0.0..=1.0), rng.random_range(0.0..=2.0));
            assert!(out.norm() <= v.norm() * (1.0 + 1e-14));
            assert!(out.dot(&n) >= -1e-12 * v.norm() || v.dot(&n) >= 0.0);
        }
    }

    #[test]
    fn no_direction_from_zero() {
        assert!(unit_or_none(&Vector::zeros()).is_none());
        assert!(unit_or_none(&Vector::new(f64::NAN, 0.0, 0.0)).is_none());
    }
}
