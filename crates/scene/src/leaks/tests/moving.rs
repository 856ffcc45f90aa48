//! The leak counter against moving bodies: each step judged in the body's frame, along the
//! particle's path relative to a translating or a rotating body.

use super::*;
use collide_core::{Pose, StepMotion, Trajectory, rotation_vector, validate_time_step};
use std::f64::consts::PI;
use std::sync::Arc;

/// A body moving from the pose `start` at time 0 with its pivot (body frame) at the
/// constant velocity `linear` (m/s) and turning at the constant `angular` velocity (axis
/// times rad/s) about it, both world: a screw motion, which every step follows exactly.
#[derive(Debug)]
struct Steady {
    start: Pose,
    pivot: Point,
    linear: Vector,
    angular: Vector,
}

impl Steady {
    /// Translating at `linear` m/s from the pose of the body as generated.
    fn translating(linear: Vector) -> Self {
        Self {
            start: Pose::identity(),
            pivot: Point::origin(),
            linear,
            angular: Vector::zeros(),
        }
    }

    /// Turning about the world z axis at `rate` rad/s, from `angle` radians at time 0.
    fn spinning(angle: Real, rate: Real) -> Self {
        Self {
            start: Pose::new(rotation_vector(&(Vector::z() * angle)), Vector::zeros()),
            pivot: Point::origin(),
            linear: Vector::zeros(),
            angular: Vector::z() * rate,
        }
    }

    fn motion(&self) -> collide_core::Result<StepMotion> {
        StepMotion::new(self.start, self.pivot, self.linear, self.angular)
    }
}

impl Trajectory for Steady {
    fn pose_at(&self, t: Real) -> Pose {
        self.motion().map_or(self.start, |m| m.pose_at(t))
    }

    fn pivot(&self) -> Point {
        self.pivot
    }

    fn step_motion(&self, t: Real, dt: Real) -> collide_core::Result<StepMotion> {
        validate_time_step(dt)?;
        StepMotion::new(self.pose_at(t), self.pivot, self.linear, self.angular)
    }

    fn velocity_at(&self, _t: Real) -> (Vector, Vector) {
        (self.linear, self.angular)
    }
}

/// A counter over `body` moving along `trajectory`, with a solid tolerance of
/// `tolerance_cells` cell sizes.
fn moving_counter(body: &LoadedBody, trajectory: Steady, tolerance_cells: Real) -> LeakCounter {
    let moving = body.leak_body("moving").with_trajectory(Arc::new(trajectory));
    let options = LeakOptions {
        solid_tolerance_cells: tolerance_cells,
    };
    LeakCounter::new(&[moving], options).unwrap()
}

/// Records one step, from `time` to `time + dt` seconds, of particles 0, 1, ... moving
/// along `segments` (world).
fn step_at(c: &mut LeakCounter, segments: &[(Point, Point)], time: Real, dt: Real) -> usize {
    let ids: Vec<u32> = (0..segments.len() as u32).collect();
    let previous: Vec<Point> = segments.iter().map(|s| s.0).collect();
    let current: Vec<Point> = segments.iter().map(|s| s.1).collect();
    c.record(&ids, &previous, &current, time, dt).unwrap()
}

/// The membrane's speed up its normal, m/s: 6 cm, 3 of its cells, in a step of
/// [`RISE_DT`].
const RISE: Real = 3.0;
/// The step the membrane rises in, seconds.
const RISE_DT: Real = 0.02;
/// When the step starts, seconds: the membrane is then at `y = RISE * RISE_TIME`.
const RISE_TIME: Real = 0.37;

/// The membrane y = 0 rising at 3 cells a step. The segments are given relative to where
/// the membrane is when the step starts (it is 6 cm higher at the end); `still` is the
/// verdict against the membrane held there, which the moving one must not give.
#[rstest]
#[case::at_rest_above_is_swept(p(0.0, 0.02, 0.0), p(0.0, 0.02, 0.0), 1, 0)]
#[case::pushed_too_little(p(0.0, 0.02, 0.0), p(0.0, 0.05, 0.0), 1, 0)]
#[case::falling_through(p(0.1, 0.02, 0.1), p(0.1, -0.02, 0.1), 1, 1)]
#[case::pushed_ahead(p(0.0, 0.02, 0.0), p(0.0, 0.072, 0.0), 0, 0)]
#[case::carried_at_the_thickness(p(0.1, 0.012, 0.0), p(0.1, 0.072, 0.0), 0, 0)]
#[case::overtaken_from_below(p(0.0, -0.02, 0.0), p(0.0, 0.01, 0.0), 0, 1)]
#[case::at_rest_below_is_left_behind(p(0.0, -0.02, 0.0), p(0.0, -0.02, 0.0), 0, 0)]
#[case::at_rest_beside_the_edge(p(0.52, 0.02, 0.0), p(0.52, 0.02, 0.0), 0, 0)]
fn a_rising_membrane(#[case] a: Point, #[case] b: Point, #[case] leaks: usize, #[case] still: usize) {
    let up = Vector::y() * (RISE * RISE_TIME);
    let sheet = membrane();
    let mut c = moving_counter(&sheet, Steady::translating(Vector::y() * RISE), 0.25);
    assert_eq!(step_at(&mut c, &[(a + up, b + up)], RISE_TIME, RISE_DT), leaks);
    assert_eq!(step(&mut counter(&[sheet]), &[(a, b)]), still);
}

/// A body that translates, tilted, judges the segment between a particle's places in its
/// frame at the step's two ends as a still body judges that segment.
#[rstest]
#[case::membrane(MEMBRANE)]
#[case::thin_plate(PLATE)]
#[case::sphere_shell(
    r#"{"shape": {"kind": "sphere", "center": [0.1, 0, 0], "radius": 0.45}, "shell": true, "thickness": 0.01}"#
)]
#[case::torus(
    r#"{"shape": {"kind": "torus", "center": [0, 0, 0], "axis": [0, 1, 0.3], "major_radius": 0.5, "minor_radius": 0.1}, "cell_size": 0.02}"#
)]
fn a_translating_body_judges_the_segment_in_its_frame(#[case] json: &str) {
    let solid = body(json);
    let trajectory = Steady {
        start: Pose::new(
            rotation_vector(&Vector::new(0.3, -0.2, 0.5)),
            Vector::new(0.1, 0.2, 0.3),
        ),
        pivot: p(0.2, 0.1, 0.0),
        linear: Vector::new(0.75, -0.5, 0.25),
        angular: Vector::zeros(),
    };
    let (time, dt) = (0.5, 0.25);
    let (start, end) = (trajectory.pose_at(time), trajectory.pose_at(time + dt));
    let in_frame = random_segments(44);
    let world: Vec<_> = in_frame
        .iter()
        .map(|(a, b)| (start.to_world(a), end.to_world(b)))
        .collect();
    let mut moving = moving_counter(&solid, trajectory, 0.25);
    let mut still = counter(&[solid]);
    let n = step_at(&mut moving, &world, time, dt);
    assert_eq!(n, step(&mut still, &in_frame));
    assert_eq!(moving.leaked_ids(), still.leaked_ids());
    assert!(n > 10, "{n} leaked: too few to compare");
}

/// A blade: the rectangle y = 0, 0 <= x <= 0.5 m, |z| <= 0.1 m, a shell on a 2 cm grid.
const BLADE: &str = r#"{"shape": {"kind": "box", "min": [0, 0, -0.1], "max": [0.5, 0, 0.1]},
    "shell": true, "thickness": 0.01, "cell_size": 0.02}"#;
/// How far a body turns about z in a step of [`SPIN_DT`], radians: 50 rad/s, the tip of
/// the blade moving 25 cm (12.5 cells) a step.
const TURN: Real = 0.5;
/// The step of a turning body, seconds.
const SPIN_DT: Real = 0.01;
/// When the step starts, seconds.
const SPIN_TIME: Real = 0.123;
/// The body's angle about z at time 0, radians.
const START_ANGLE: Real = 0.3;

/// A particle at rest, in the world, at radius `r` from the z axis and height `z`, `angle`
/// radians ahead of where a body turning by [`TURN`] a step lies when the step starts;
/// and the body's motion.
fn at_rest_ahead(r: Real, angle: Real, z: Real) -> (Point, Steady) {
    let spin = Steady::spinning(START_ANGLE, TURN / SPIN_DT);
    let at = START_ANGLE + TURN / SPIN_DT * SPIN_TIME + angle;
    (p(r * at.cos(), r * at.sin(), z), spin)
}

/// The blade turning past particles at rest: in its frame each moves back along an arc
/// of radius `r` by [`TURN`]. `chord` is the verdict on the straight chord between the
/// arc's ends: beyond the tip it crosses the blade, which the arc never reaches.
#[rstest]
#[case::swept(0.3, 0.25, 0.0, 1, 1)]
#[case::swept_near_the_tip(0.49, 0.1, 0.0, 1, 1)]
#[case::swept_just_after_the_start(0.2, 0.01, 0.05, 1, 1)]
#[case::beyond_the_tip(0.51, 0.25, 0.0, 0, 1)]
#[case::not_reached(0.3, 0.6, 0.0, 0, 0)]
#[case::behind_it(0.3, -0.1, 0.0, 0, 0)]
#[case::above_it(0.3, 0.25, 0.12, 0, 0)]
#[case::opposite_it(0.3, PI + 0.25, 0.0, 0, 0)]
#[case::far(2.0, 0.25, 0.0, 0, 0)]
fn a_rotating_blade(
    #[case] r: Real,
    #[case] angle: Real,
    #[case] z: Real,
    #[case] leaks: usize,
    #[case] chord: usize,
) {
    let blade = body(BLADE);
    let (x, spin) = at_rest_ahead(r, angle, z);
    let (a, b) = (
        spin.pose_at(SPIN_TIME).to_body(&x),
        spin.pose_at(SPIN_TIME + SPIN_DT).to_body(&x),
    );
    assert_eq!(step(&mut counter(std::slice::from_ref(&blade)), &[(a, b)]), chord);
    let mut c = moving_counter(&blade, spin, 0.25);
    assert_eq!(step_at(&mut c, &[(x, x)], SPIN_TIME, SPIN_DT), leaks);
}

/// The solid plate of [`PLATE`] (1 cm thick) turning about z, judged with a tolerance
/// of 0.5 cells (1 cm), more than its half thickness: no depth counts, only passages,
/// which span several of the chords of a particle's arc (about 7 mm each at r = 0.3 m).
/// The other half of the plate sweeps the opposite side.
#[rstest]
#[case::swept(0.3, 0.25, 1)]
#[case::swept_by_the_other_half(0.3, PI + 0.25, 1)]
#[case::stopped_past_the_middle(0.3, TURN - 0.0083, 1)]
#[case::stopped_short_of_the_middle(0.3, TURN + 0.0083, 0)]
#[case::not_reached(0.3, TURN + 0.05, 0)]
#[case::beyond_the_edge(0.51, 0.25, 0)]
fn a_rotating_thin_solid(#[case] r: Real, #[case] angle: Real, #[case] leaks: usize) {
    let (x, spin) = at_rest_ahead(r, angle, 0.0);
    let mut c = moving_counter(&body(PLATE), spin, 0.5);
    assert_eq!(step_at(&mut c, &[(x, x)], SPIN_TIME, SPIN_DT), leaks);
}

#[test]
fn a_trajectory_without_a_motion_records_nothing() {
    let (sheet, blade) = (membrane(), body(BLADE));
    let broken = Steady::translating(Vector::new(Real::NAN, 0.0, 0.0));
    let bodies = [
        sheet.leak_body("sheet"),
        blade.leak_body("blade").with_trajectory(Arc::new(broken)),
    ];
    let mut c = LeakCounter::new(&bodies, LeakOptions::default()).unwrap();
    let through = (p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0));
    let e = c
        .record(&[0], &[through.0], &[through.1], 0.0, DT)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`blade`") && e.contains("not finite"), "{e}");
    assert_eq!(c.total(), 0);
}

#[test]
fn moving_counts_do_not_depend_on_the_thread_count() {
    let (blade, plate) = (body(BLADE), body(PLATE));
    let bodies = [
        blade
            .leak_body("blade")
            .with_trajectory(Arc::new(Steady::spinning(START_ANGLE, TURN / SPIN_DT))),
        plate
            .leak_body("plate")
            .with_trajectory(Arc::new(Steady::translating(Vector::new(0.0, 2.0, 0.5)))),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let n = 20_000;
    let ids: Vec<u32> = (0..n as u32).rev().collect();
    let previous: Vec<Point> = (0..n)
        .map(|_| {
            p(
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.2..0.2),
            )
        })
        .collect();
    let current: Vec<Point> = previous
        .iter()
        .map(|a| a + Vector::new(rng.random_range(-0.02..0.02), 0.0, rng.random_range(-0.02..0.02)))
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut c = LeakCounter::new(&bodies, LeakOptions::default()).unwrap();
            let new = c.record(&ids, &previous, &current, 0.0, SPIN_DT).unwrap();
            (new, c.leaked_ids())
        })
    };
    let one = run(1);
    assert!(one.1.iter().all(|ids| ids.len() > 100), "{:?}", one.0);
    assert_eq!(one, run(2));
}
