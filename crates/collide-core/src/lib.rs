//! The contract shared by Thinwall's particle-versus-SDF collision modes.
//!
//! A collision pass takes a batch of particles at the start of a step (positions in
//! metres and velocities in m/s, world frame, as [`Particles`]), a [`Body`] (an
//! [`SdfGrid`](sdf_grid::SdfGrid), solid or shell, with a `thickness` in metres, a
//! `restitution` and a `friction`, and, when it moves, its [`StepMotion`] over the step)
//! and a step `dt` in seconds, and leaves every particle at its end-of-step state,
//! returning a [`PassReport`].
//!
//! # Moving bodies
//!
//! A body's grid stays in the body's own frame; its [`StepMotion`] says where that frame
//! is during the step. The driver reads the field at the particle's position relative to
//! the body and culls with a bound on the particle's path relative to the body
//! ([`RelativePath::length_bound`]), so culling stays exact. What is exact per mode:
//! against a body that only translates, the relative path is a straight line and every
//! mode resolves it as it resolves a still body's, with the response applied to the
//! velocity relative to the surface (the provided
//! [`CollisionMode::resolve_moving_particle`]); against a turning body the relative path
//! is a curve, which the provided method replaces by its chord from start to end (the
//! mode's method on the linearised relative motion), and which a mode may follow
//! instead (the exact predictive mode walks it as chords within a stated tolerance). A
//! still body takes none of these paths: its results are those of a body without motion.
//!
//! Where a body is over a whole run is a [`Trajectory`]: [`Constant`] (a constant screw
//! motion), [`Oscillation`] (a sinusoidal shake or swing) or [`Keyframes`] (a smooth path
//! through poses at given times), each giving its pose at any time and its
//! [`StepMotion`] over any step.
//!
//! # Design
//!
//! The [`CollisionMode`] trait lives here alone, and each mode lives in its own crate
//! (`collide-penetration`, `collide-predictive`) that depends on this one and never on the
//! other, so a user links only the modes they use and the two cannot drift into sharing
//! internals. A mode implements one per-particle kernel; the batch driver is written once,
//! here, so that every mode gets the same validation, culling and determinism:
//!
//! * the batch is split into fixed chunks of [`CHUNK_SIZE`] particles, run in parallel
//!   with rayon, and the chunk reports are summed in chunk order, so output and report are
//!   bitwise the same for any number of threads;
//! * particles whose one-sample clearance exceeds what they can travel are culled before
//!   the kernel runs (see [`PassOptions::cull`]); the bound uses the field's Lipschitz
//!   constant, so culling never changes a result;
//! * nothing is allocated per particle; particles with non-finite state are left as they
//!   are and counted, so no NaN is produced by a pass.
//!
//! ```
//! use collide_core::{Body, CollisionMode, NoCollision, Particles};
//! use sdf_grid::{GridSpec, Shape, generate::sample_shape, math::{Aabb, Point, Vector}};
//!
//! let floor = Shape::Plane { point: Point::origin(), normal: Vector::y() };
//! let spec = GridSpec::covering(&Aabb::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0)), 0.1)?;
//! let grid = sample_shape(&floor, spec)?;
//! let body = Body::new(&grid).with_restitution(0.5);
//!
//! let mut positions = vec![Point::new(0.0, 0.5, 0.0), Point::new(0.0, 0.05, 0.0)];
//! let mut velocities = vec![Vector::new(1.0, 0.0, 0.0), Vector::new(0.0, -1.0, 0.0)];
//! let report = NoCollision.resolve(&body, Particles::new(&mut positions, &mut velocities), 0.1)?;
//! assert_eq!(report.tested, 2);
//! assert_eq!(report.culled, 1); // the first particle is 0.5 m away and moves 0.1 m
//! assert!((positions[1].y + 0.05).abs() < 1e-12); // no collision in this mode
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod body;
pub mod error;
pub mod motion;
pub mod pass;
pub mod response;
pub mod trajectory;

pub use body::{Body, BodyKind, SHELL_BLUR_FACTOR, validate_time_step};
pub use error::{CollideError, Result};
pub use motion::{Pose, RelativePath, StepMotion, Trajectory, Turn, rotation_vector};
pub use pass::{
    CHUNK_SIZE, CollisionMode, NoCollision, ParticleOutcome, Particles, PassOptions, PassReport, StepContext,
    map_chunks, resolve_chord, resolve_one, run_pass,
};
pub use response::{contact_response, unit_or_none};
pub use sdf_grid::math;
pub use trajectory::{Constant, Keyframe, Keyframes, Oscillation, Sinusoid};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Aabb, Point, Real, Vector};
    use rand::{Rng, SeedableRng};
    use rstest::rstest;
    use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape, generate::sample_shape};

    fn floor() -> SdfGrid {
        let floor = Shape::Plane {
            point: Point::origin(),
            normal: Vector::y(),
        };
        let spec = GridSpec::covering(
            &Aabb::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0)),
            0.1,
        )
        .unwrap();
        sample_shape(&floor, spec).unwrap()
    }

    fn unsigned_floor() -> SdfGrid {
        let g = floor();
        let spec = *g.spec();
        let v = g.into_values().into_iter().map(Real::abs).collect();
        SdfGrid::from_values(spec, FieldKind::Unsigned, v).unwrap()
    }

    #[rstest]
    #[case(f64::NAN)]
    #[case(0.0)]
    #[case(-0.1)]
    #[case(f64::INFINITY)]
    fn refuses_bad_time_steps(#[case] dt: Real) {
        let g = floor();
        let (mut p, mut v) = (vec![Point::origin()], vec![Vector::zeros()]);
        let e = NoCollision
            .resolve(&Body::new(&g), Particles::new(&mut p, &mut v), dt)
            .unwrap_err();
        assert!(matches!(e, CollideError::InvalidTimeStep(_)), "{e}");
        assert_eq!(p[0], Point::origin());
    }

    #[test]
    fn refuses_bad_bodies() {
        let g = floor();
        let b = Body::new(&g);
        assert!(matches!(
            b.with_thickness(-1.0).validate(),
            Err(CollideError::InvalidThickness(_))
        ));
        assert!(matches!(
            b.with_thickness(f64::NAN).validate(),
            Err(CollideError::InvalidThickness(_))
        ));
        assert!(matches!(
            b.with_restitution(1.5).validate(),
            Err(CollideError::InvalidRestitution(_))
        ));
        assert!(matches!(
            b.with_friction(-0.1).validate(),
            Err(CollideError::InvalidFriction(_))
        ));
        assert!(b.validate().is_ok());
        assert_eq!(b.kind(), BodyKind::Solid);
    }

    #[test]
    fn shells_need_representable_thickness() {
        let g = unsigned_floor();
        let b = Body::new(&g);
        assert_eq!(b.kind(), BodyKind::Shell);
        let e = b.with_thickness(0.05).validate().unwrap_err();
        assert!(matches!(e, CollideError::ThicknessBelowResolution { .. }), "{e}");
        assert!(e.to_string().contains("0.0866"), "{e}");
        assert!(b.with_thickness(0.09).validate().is_ok());
    }

    #[test]
    fn refuses_mismatched_arrays() {
        let g = floor();
        let (mut p, mut v, mut h) = (vec![Point::origin(); 3], vec![Vector::zeros(); 2], vec![0u32; 3]);
        let e = NoCollision
            .resolve(&Body::new(&g), Particles::new(&mut p, &mut v), 0.1)
            .unwrap_err();
        assert!(matches!(
            e,
            CollideError::LengthMismatch {
                what: "velocities",
                ..
            }
        ));
        let mut v = vec![Vector::zeros(); 3];
        let mut h2 = vec![0u32; 2];
        let e = NoCollision
            .resolve(
                &Body::new(&g),
                Particles::new(&mut p, &mut v).with_hits(&mut h2),
                0.1,
            )
            .unwrap_err();
        assert!(matches!(e, CollideError::LengthMismatch { what: "hits", .. }));
        assert!(
            NoCollision
                .resolve(
                    &Body::new(&g),
                    Particles::new(&mut p, &mut v).with_hits(&mut h),
                    0.1
                )
                .is_ok()
        );
    }

    #[test]
    fn non_finite_particles_are_left_alone() {
        let g = floor();
        let mut p = vec![
            Point::new(f64::NAN, 0.5, 0.0),
            Point::new(0.0, 0.5, 0.0),
            Point::new(0.0, 0.5, 0.0),
        ];
        let mut v = vec![
            Vector::x(),
            Vector::new(f64::INFINITY, 0.0, 0.0),
            Vector::new(1e308, 0.0, 0.0),
        ];
        let r = NoCollision
            .resolve(&Body::new(&g), Particles::new(&mut p, &mut v), 10.0)
            .unwrap();
        assert_eq!(r.skipped_non_finite, 3);
        assert_eq!(r.tested, 0);
        assert_eq!(p[2], Point::new(0.0, 0.5, 0.0));
    }

    #[test]
    fn counts_and_culling() {
        let g = floor();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 5000;
        let mut p: Vec<Point> = (0..n)
            .map(|_| Point::new(0.0, rng.random_range(-0.5..0.9), 0.0))
            .collect();
        let mut v = vec![Vector::new(0.0, -1.0, 0.0); n];
        let inside = p.iter().filter(|q| q.y < 0.0).count();
        let reach = g.lipschitz() * 0.1;
        let far = p.iter().filter(|q| q.y > reach + 1e-9).count();
        let r = NoCollision
            .resolve(&Body::new(&g), Particles::new(&mut p, &mut v), 0.1)
            .unwrap();
        assert_eq!(r.tested, n);
        assert_eq!(r.started_inside, inside);
        assert_eq!(r.culled, far);
        assert_eq!(r.hits, 0);
    }
}
