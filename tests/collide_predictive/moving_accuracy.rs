//! One step against moving bodies, at least 10^5 seeded paths per case, against the
//! analytic answers in the body's frame that `harness::moving_accuracy` draws (the
//! study's cases, another seed): translating flat surfaces within 1e-9 m, turning flat
//! surfaces within the chord tolerance of the curved relative path, the translating
//! sphere at the static sphere's accuracy, and never a particle inside a solid or across
//! a plate. Run with `--nocapture` to print the figures.

use collide_core::math::Real;
use collide_predictive::PredictiveOptions;
use harness::moving_accuracy::{MIN_INCIDENCE_COSINE, MovingAccuracyConfig, MovingCase, run};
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
            // The chords stay within the tolerance of the curved path, so a contact is at
            // most that far off the true surface, and `tolerance / cos` of incidence in
            // time along the path: the plane has turned by `w` times that, which turns the
            // reflected path and moves its end by twice the turn over the rest of the step.
            //
            // The exception: a particle pinned against the advancing plane, bouncing off it
            // again and again with a separation per bounce below the chord tolerance, meets
            // chords that the curved path does not, runs into the bound on contacts per
            // step and is left on the surface (no leak, but far from the answer). That is
            // at most one path in 10^4 here.
            let cos = if case.starts_at_rest() {
                0.99
            } else {
                MIN_INCIDENCE_COSINE
            };
            let bound = tolerance * (2.0 + 2.0 * r.turn / cos);
            assert!(r.median_error_h <= 2.0 * tolerance, "median: {r:?}");
            assert!(r.p99_error_h <= bound, "p99 beyond {bound:.1e} h: {r:?}");
            assert!(r.stopped * 10_000 <= r.paths, "{r:?}");
            assert!(
                r.max_error_h <= bound || r.stopped > 0,
                "beyond {bound:.1e} h: {r:?}"
            );
            assert_eq!(r.missed, 0, "{r:?}");
        } else {
            assert!(r.max_error_m <= 1e-9, "off by more than 1e-9 m: {r:?}");
            assert_eq!(r.mode_contacts, r.analytic_contacts, "{r:?}");
        }
    }
}

/// The error against a turning body is the chords': walked a hundred times closer to the
/// curved path, every path ends within 1e-3 h of the analytic answer.
#[test]
fn a_finer_chord_tolerance_brings_turning_bodies_within_a_thousandth_of_a_cell() {
    let config = MovingAccuracyConfig {
        cases: vec![MovingCase::RotatingPlane, MovingCase::RotatingPlate],
        modes: vec![Mode::Predictive],
        steps_cells: vec![10.0, 100.0],
        paths: 5000,
        curve_tolerance: 1e-5,
        seed: 15,
        ..MovingAccuracyConfig::default()
    };
    for r in run(&config).unwrap().rows {
        assert_eq!(r.leaked, 0, "{r:?}");
        assert!(r.max_error_h <= 1e-3, "{r:?}");
    }
}
