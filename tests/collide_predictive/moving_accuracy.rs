//! One step against moving bodies, at least 10^5 seeded paths per case, against the
//! analytic answers in the body's frame that `harness::moving_accuracy` draws (the
//! study's cases, another seed): translating flat surfaces within 1e-9 m, turning flat
//! surfaces within the chord tolerance (their contacts refined onto the curved relative path), the translating
//! sphere at the static sphere's accuracy, and never a particle inside a solid or across
//! a plate. Run with `--nocapture` to print the figures.

use collide_core::math::Real;
use collide_predictive::PredictiveOptions;
use harness::moving_accuracy::{MovingAccuracyConfig, MovingCase, run};
use rstest::rstest;
use scene::Mode;

/// Paths per case, spread over the steps.
const PATHS: usize = 100_000;

/// The steps, in cells: from under a cell to thirty (the study goes on to 100).
const STEPS: [Real; 4] = [0.5, 2.0, 10.0, 30.0];

#[rstest]
#[case::translating_plane(MovingCase::TranslatingPlane)]
#[case::translating_sphere(MovingCase::TranslatingSphere)]
#[case::translating_plate(MovingCase::TranslatingPlate)]
#[case::rotating_plane(MovingCase::RotatingPlane)]
#[case::rotating_plane_at_rest(MovingCase::RotatingPlaneAtRest)]
#[case::rotating_plate(MovingCase::RotatingPlate)]
fn one_step_against_a_moving_body_meets_the_targets(#[case] case: MovingCase) {
    let config = MovingAccuracyConfig {
        cases: vec![case],
        modes: vec![Mode::Predictive],
        steps_cells: STEPS.to_vec(),
        paths: PATHS / STEPS.len(),
        seed: 14,
        ..MovingAccuracyConfig::default()
    };
    let study = run(&config).unwrap();
    assert_eq!(study.rows.iter().map(|r| r.paths).sum::<usize>(), PATHS);
    let tolerance = PredictiveOptions::default().curve_tolerance;
    for r in &study.rows {
        eprintln!(
            "{} at {} cells: median {:.2e} h, p99 {:.2e} h, max {:.2e} h ({:.1e} m), {} missed, {} stopped, {} left out",
            case.name(),
            r.step_cells,
            r.median_error_h,
            r.p99_error_h,
            r.max_error_h,
            r.max_error_m,
            r.missed,
            r.stopped,
            r.left_out
        );
        assert_eq!(r.leaked, 0, "inside the solid or across the plate: {r:?}");
        if !case.is_flat() {
            assert!(r.median_error_h <= 0.03, "median above 0.03 h: {r:?}");
            assert!(r.p99_error_h <= 0.25, "p99 above 0.25 h: {r:?}");
        } else if case.is_rotating() {
            // The chords stay within the tolerance of the curved path and each contact
            // found on one is moved onto the curve itself, so the only error left is the
            // Newton steps' and the contact margin's.
            assert!(r.max_error_h <= tolerance, "beyond the curve tolerance: {r:?}");
            assert_eq!((r.missed, r.stopped), (0, 0), "{r:?}");
        } else {
            assert!(r.max_error_m <= 1e-9, "off by more than 1e-9 m: {r:?}");
            assert_eq!(r.mode_contacts, r.analytic_contacts, "{r:?}");
        }
    }
}

/// Contacts are refined onto the curved path, so even chords as coarse as the options
/// allow (0.1 h from the curve) leave the turning plane's and plate's typical paths on
/// the analytic answer; only paths that graze the surface by less than the chords'
/// distance from the curve can be missed or met early.
#[test]
fn contacts_are_refined_onto_the_curved_path() {
    let config = MovingAccuracyConfig {
        cases: vec![MovingCase::RotatingPlane, MovingCase::RotatingPlate],
        modes: vec![Mode::Predictive],
        steps_cells: vec![10.0, 100.0],
        paths: 5000,
        curve_tolerance: 0.1,
        seed: 15,
        ..MovingAccuracyConfig::default()
    };
    for r in run(&config).unwrap().rows {
        eprintln!("{r:?}");
        assert_eq!(r.leaked, 0, "{r:?}");
        assert!(r.median_error_h <= 1e-6, "{r:?}");
    }
}
