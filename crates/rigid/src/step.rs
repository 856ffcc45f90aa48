//! The step of a rigid body: semi-implicit (symplectic) Euler, momenta first and then the
//! pose with the new velocities, returning the body's screw motion over the step.

use collide_core::{StepMotion, rotation_vector};
use sdf_grid::math::{Real, Vector};

use crate::body::{Loads, RigidBody};
use crate::error::{Result, RigidError, finite};

/// Relative change of the step's angular velocity at which its iteration has settled.
const SETTLED: Real = 1e-14;

/// Iterations after which the step's angular velocity is taken not to settle.
const MAX_ITERATIONS: usize = 100;

impl RigidBody {
    /// Advances the body by `dt` seconds under the loads gathered since the last step and
    /// the uniform `gravity` (m/s², world), and returns its motion over the step.
    ///
    /// Semi-implicit (symplectic) Euler. The momenta are updated first:
    /// `p' = p + J + (F + m g) dt` and `L' = L + H + τ dt`, with the gathered impulse `J`,
    /// angular impulse `H`, force `F` and torque `τ` ([`Loads`]). Then the pose moves with
    /// the new velocities, held constant over the step: the centre of mass by `v' dt` with
    /// `v' = p' / m`, and the orientation by the exact rotation `exp(w' dt)`, a quaternion
    /// from the axis-angle `w' dt`, renormalised. The loads are consumed.
    ///
    /// The step's angular velocity `w'` is that of `L'` at the step's midpoint
    /// orientation: `w' = R½ I⁻¹ R½ᵀ L'` with `R½ = exp(w' dt / 2) R`, solved by fixed-point
    /// iteration from the value at the start orientation. For a body whose inertia is not
    /// isotropic a constant angular velocity cannot carry a constant angular momentum over
    /// a step, so one of the two has to give. Here the angular momentum is the stored
    /// state: it changes only by applied torques and impulses, so without them `L` is
    /// bitwise constant. The energy `L·w / 2` then wanders but does not drift, because the
    /// midpoint choice makes the step symmetric in time; taken at the start orientation
    /// instead, `w'` would pump energy into the body step after step (the crate's
    /// documentation quotes both).
    ///
    /// The returned [`StepMotion`] starts at the pose before the step, turns about the
    /// centre of mass (body frame, [`RigidBody::mass_properties`]), and carries the new
    /// linear velocity `v'` (the [`RigidBody::linear_velocity`] after the step) and the
    /// step's angular velocity `w'`. That `w'` is not [`RigidBody::angular_velocity`] at
    /// either end of the step, which takes the inertia of the orientation there; they all
    /// agree when `L'` lies along a principal axis or the inertia is isotropic. The pose
    /// the motion reaches after `dt`, `motion.pose_at(dt)`, is the [`RigidBody::pose`]
    /// after the step, to rounding (the renormalisation), so a collision pass over the
    /// same interval resolves particles against the body exactly where it goes.
    ///
    /// # Errors
    /// [`RigidError::InvalidTimeStep`] for a `dt` that is not positive and finite;
    /// [`RigidError::NotFinite`] for a gravity that is not finite or a momentum, angular
    /// velocity or position after the step that overflows; [`RigidError::Unsettled`] when
    /// the step's angular velocity does not settle (a body that turns far over one step for
    /// its inertia). Nothing changes then, and the loads are kept.
    pub fn step(&mut self, dt: Real, gravity: Vector) -> Result<StepMotion> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RigidError::InvalidTimeStep(dt));
        }
        finite("gravity (m/s^2, world)", gravity.as_slice())?;
        let Loads {
            impulse,
            angular_impulse,
            force,
            torque,
        } = self.loads;
        let p = self.linear_momentum + impulse + (force + gravity * self.mass.mass) * dt;
        let l = self.angular_momentum + angular_impulse + torque * dt;
        finite("linear momentum after the step (kg m/s, world)", p.as_slice())?;
        finite("angular momentum after the step (kg m^2/s, world)", l.as_slice())?;
        let v = p / self.mass.mass;
        let (w, _) = self.step_angular_velocity(&l, dt)?;
        let position = self.position + v * dt;
        finite("position after the step (m, world)", position.coords.as_slice())?;
        let mut orientation = rotation_vector(&(w * dt)) * self.orientation;
        orientation.renormalize();
        let motion = StepMotion::new(self.pose(), self.mass.center_of_mass, v, w)?;
        self.linear_momentum = p;
        self.angular_momentum = l;
        self.position = position;
        self.orientation = orientation;
        self.loads = Loads::default();
        Ok(motion)
    }

    /// The angular velocity (world) of the angular momentum `l` (world) at the midpoint
    /// orientation of a step of `dt` seconds turning at it, and the iterations it took.
    fn step_angular_velocity(&self, l: &Vector, dt: Real) -> Result<(Vector, usize)> {
        let mut w = self.angular_velocity_at(&self.orientation, l);
        for iteration in 1..=MAX_ITERATIONS {
            let midpoint = rotation_vector(&(w * (0.5 * dt))) * self.orientation;
            let next = self.angular_velocity_at(&midpoint, l);
            finite("angular velocity of the step (rad/s, world)", next.as_slice())?;
            let change = (next - w).norm();
            w = next;
            // A zero angular momentum settles at once, on a zero change.
            if change <= SETTLED * w.norm() {
                return Ok((w, iteration));
            }
        }
        Err(RigidError::Unsettled {
            iterations: MAX_ITERATIONS,
            turn: w.norm() * dt,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{asymmetric_box, placed_box, random_pose, random_vector};
    use collide_core::Pose;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rstest::rstest;
    use sdf_grid::RigidMass;
    use sdf_grid::math::Point;
    use sdf_grid::math::na::{Isometry3, UnitQuaternion};

    const G: Vector = Vector::new(0.0, -9.81, 0.0);

    /// A box of edges 0.1, 0.2 and 0.3 m, turned and moved in its body frame so that its
    /// inertia tensor is full, spinning at (1, 2, 3) rad/s in its principal frame: a
    /// tumble well away from every principal axis.
    fn tumbling_box() -> RigidBody {
        let turn = UnitQuaternion::from_scaled_axis(Vector::new(0.4, -0.7, 0.2));
        let placement = Isometry3::from_parts(Vector::new(0.05, -0.1, 0.02).into(), turn);
        let mass = placed_box(Vector::new(0.1, 0.2, 0.3), &placement);
        let start = Pose::new(
            UnitQuaternion::from_scaled_axis(Vector::new(1.0, 0.5, -0.3)),
            Vector::zeros(),
        );
        let w = start.rotation * (turn * Vector::new(1.0, 2.0, 3.0));
        RigidBody::new(mass, start)
            .unwrap()
            .with_velocity(Vector::zeros(), w)
            .unwrap()
    }

    /// The relative departures of the kinetic energy from its start over `steps`
    /// torque-free steps of `dt`, checking on the way that the angular momentum stays
    /// bitwise what it was.
    fn energy_errors(body: &mut RigidBody, dt: Real, steps: usize) -> Vec<Real> {
        let (l, e) = (body.angular_momentum(), body.kinetic_energy());
        (0..steps)
            .map(|_| {
                body.step(dt, Vector::zeros()).unwrap();
                assert_eq!(body.angular_momentum(), l);
                (body.kinetic_energy() - e) / e
            })
            .collect()
    }

    #[rstest]
    #[case::coarse(1e-2)]
    #[case::fine(1e-3)]
    #[case::finer(1e-4)]
    fn free_fall_follows_the_recurrence_and_the_parabola_to_first_order(#[case] dt: Real) {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let pose = random_pose(&mut rng);
        let v0 = Vector::new(1.0, 2.0, -0.5);
        let mut body = RigidBody::new(asymmetric_box(&mut rng), pose)
            .unwrap()
            .with_velocity(v0, Vector::zeros())
            .unwrap();
        let (x0, steps) = (body.position(), (1.0 / dt).round() as usize);
        let (mut x, mut v) = (x0, v0);
        for _ in 0..steps {
            body.step(dt, G).unwrap();
            v += G * dt;
            x += v * dt;
            assert!((body.linear_velocity() - v).norm() < 1e-12);
            assert!((body.position() - x).norm() < 1e-12);
        }
        assert_eq!(body.orientation(), pose.rotation);
        assert_eq!(body.angular_momentum(), Vector::zeros());
        // Closed form of the recurrence: the parabola plus g dt t / 2, first order in dt.
        let t = steps as Real * dt;
        let parabola = x0 + v0 * t + G * (0.5 * t * t);
        let lead = G * (0.5 * dt * t);
        assert!((body.position() - parabola - lead).norm() < 1e-12, "dt = {dt}");
    }

    #[test]
    fn an_impulse_through_the_centre_of_mass_moves_only_the_linear_momentum() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..20 {
            let mut body = RigidBody::new(asymmetric_box(&mut rng), random_pose(&mut rng)).unwrap();
            let (before, c) = (body.orientation(), body.position());
            let j = random_vector(&mut rng, 5.0);
            body.apply_impulse_at(j, c).unwrap();
            let motion = body.step(0.01, Vector::zeros()).unwrap();
            assert_eq!(body.linear_momentum(), j);
            assert_eq!(body.angular_momentum(), Vector::zeros());
            assert_eq!(body.orientation(), before);
            assert_eq!(motion.angular_velocity(), Vector::zeros());
            assert!((body.position() - (c + j / body.mass() * 0.01)).norm() < 1e-15);
        }
    }

    #[test]
    fn an_off_centre_impulse_gives_its_moment_about_the_centre_of_mass() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let mut body = RigidBody::new(asymmetric_box(&mut rng), random_pose(&mut rng)).unwrap();
            let (j, r) = (random_vector(&mut rng, 5.0), random_vector(&mut rng, 0.3));
            body.apply_impulse_at(j, body.position() + r).unwrap();
            body.step(0.01, Vector::zeros()).unwrap();
            assert_eq!(body.linear_momentum(), j);
            assert!((body.angular_momentum() - r.cross(&j)).norm() < 1e-15);
        }
    }

    #[test]
    fn opposite_impulses_at_two_points_give_a_pure_couple() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..20 {
            let mut body = RigidBody::new(asymmetric_box(&mut rng), random_pose(&mut rng))
                .unwrap()
                .with_velocity(random_vector(&mut rng, 1.0), random_vector(&mut rng, 2.0))
                .unwrap();
            let (p, l) = (body.linear_momentum(), body.angular_momentum());
            let j = random_vector(&mut rng, 5.0);
            let (a, b) = (
                body.position() + random_vector(&mut rng, 0.3),
                body.position() + random_vector(&mut rng, 0.3),
            );
            body.apply_impulse_at(j, a).unwrap();
            body.apply_impulse_at(-j, b).unwrap();
            body.step(1e-3, Vector::zeros()).unwrap();
            assert_eq!(body.linear_momentum(), p, "no change in linear momentum");
            assert!((body.angular_momentum() - l - (a - b).cross(&j)).norm() < 1e-14);
        }
    }

    #[test]
    fn a_force_acts_over_the_step_and_the_loads_are_consumed() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut body = RigidBody::new(asymmetric_box(&mut rng), random_pose(&mut rng)).unwrap();
        let (f, r, dt) = (Vector::new(2.0, 0.0, -1.0), Vector::new(0.0, 0.1, 0.0), 0.02);
        body.apply_force_at(f, body.position() + r).unwrap();
        body.step(dt, G).unwrap();
        assert!((body.linear_momentum() - (f + G * body.mass()) * dt).norm() < 1e-14);
        assert!((body.angular_momentum() - r.cross(&f) * dt).norm() < 1e-15);
        assert_eq!(body.loads(), &Loads::default());
    }

    /// Torque-free tumbling keeps the angular momentum bitwise (it is the stored state),
    /// and the energy stays within a band that shrinks as `dt²`. Measured with
    /// `cargo test -p rigid torque_free -- --nocapture`.
    #[rstest]
    #[case::coarse(1e-2, 2e-5)]
    #[case::fine(1e-3, 2e-7)]
    fn torque_free_tumbling_keeps_the_angular_momentum_and_bounds_the_energy(
        #[case] dt: Real,
        #[case] bound: Real,
    ) {
        let mut body = tumbling_box();
        let (l, rotation) = (body.angular_momentum(), body.orientation());
        let body_l = rotation.inverse_transform_vector(&l).norm();
        let turn = body.angular_velocity().norm() * dt;
        let errors = energy_errors(&mut body, dt, 10_000);
        let worst = |e: &[Real]| e.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
        let (first, second) = (worst(&errors[..5_000]), worst(&errors[5_000..]));
        println!(
            "torque-free box, dt = {dt} s, w dt = {turn:.4}: energy within {:.3e} over the first \
             5000 steps, {:.3e} over the next, {:.3e} at the end",
            first, second, errors[9_999]
        );
        assert!(
            first.max(second) < bound,
            "energy drift {} at dt = {dt}",
            first.max(second)
        );
        // Bounded, not growing: the second half strays no further than the first.
        assert!(second <= 1.01 * first, "{first} then {second}");
        assert_eq!(body.angular_momentum().norm(), l.norm());
        let body_l_end = body.orientation().inverse_transform_vector(&l).norm();
        assert!((body_l_end - body_l).abs() < 1e-12 * body_l);
        assert!((body.orientation().norm() - 1.0).abs() < 1e-15);
    }

    /// Taking the step's angular velocity at the start orientation instead keeps `|L|` as
    /// well but pumps energy into the tumble: the reason for the midpoint. Measured with
    /// `cargo test -p rigid torque_free -- --nocapture`.
    #[test]
    fn torque_free_start_orientation_velocity_would_drift() {
        let mut body = tumbling_box();
        let (l, e, dt) = (body.angular_momentum(), body.kinetic_energy(), 1e-2);
        for _ in 0..10_000 {
            let w = body.angular_velocity();
            body.orientation = rotation_vector(&(w * dt)) * body.orientation;
            body.orientation.renormalize();
        }
        let drift = (body.kinetic_energy() - e) / e;
        println!("start-orientation variant, dt = {dt} s: energy drift {drift:.3e}");
        assert!(drift > 0.1, "{drift}");
        assert_eq!(body.angular_momentum(), l);
    }

    #[test]
    fn a_spin_about_a_principal_axis_is_exact() {
        let mass = placed_box(Vector::new(0.1, 0.2, 0.3), &Isometry3::identity());
        let start = Pose::new(
            UnitQuaternion::from_scaled_axis(Vector::new(0.3, 0.2, 0.1)),
            Vector::zeros(),
        );
        let w = start.rotation * Vector::new(0.0, 5.0, 0.0);
        let mut body = RigidBody::new(mass, start)
            .unwrap()
            .with_velocity(Vector::zeros(), w)
            .unwrap();
        let dt = 1e-3;
        for _ in 0..1000 {
            let motion = body.step(dt, Vector::zeros()).unwrap();
            assert!((motion.angular_velocity() - w).norm() < 1e-12);
        }
        let exact = rotation_vector(&w) * start.rotation;
        assert!(body.orientation().angle_to(&exact) < 1e-12);
        assert!((body.angular_velocity() - w).norm() < 1e-12);
    }

    #[test]
    fn the_motion_ends_at_the_stepped_pose() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for _ in 0..200 {
            let mut body = RigidBody::new(asymmetric_box(&mut rng), random_pose(&mut rng))
                .unwrap()
                .with_velocity(random_vector(&mut rng, 2.0), random_vector(&mut rng, 10.0))
                .unwrap();
            let dt = rng.random_range(1e-4..2e-2);
            for _ in 0..3 {
                let point = body.position() + random_vector(&mut rng, 0.3);
                body.apply_impulse_at(random_vector(&mut rng, 1.0), point)
                    .unwrap();
                let before = body.pose();
                let motion = body.step(dt, G).unwrap();
                assert_eq!(motion.start(), &before);
                assert_eq!(motion.pivot(), body.mass_properties().center_of_mass);
                assert_eq!(motion.linear_velocity(), body.linear_velocity());
                let (end, after) = (motion.pose_at(dt), body.pose());
                assert!((end.translation - after.translation).norm() < 1e-12);
                assert!((end.rotation.coords - after.rotation.coords).norm() < 1e-12);
                let x = Point::from(random_vector(&mut rng, 0.5));
                assert!((end.to_world(&x) - after.to_world(&x)).norm() < 1e-12);
            }
        }
    }

    #[test]
    fn the_step_angular_velocity_settles_in_a_few_iterations() {
        let body = tumbling_box();
        let l = body.angular_momentum();
        let (_, coarse) = body.step_angular_velocity(&l, 1e-2).unwrap();
        let (_, fine) = body.step_angular_velocity(&l, 1e-3).unwrap();
        println!("step angular velocity settled in {coarse} iterations at 10 ms, {fine} at 1 ms");
        assert!(coarse <= 12 && fine <= 7, "{coarse} and {fine} iterations");
    }

    #[rstest]
    #[case::zero(0.0)]
    #[case::negative(-1e-3)]
    #[case::nan(Real::NAN)]
    #[case::infinite(Real::INFINITY)]
    fn a_bad_time_step_is_refused(#[case] dt: Real) {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut body = RigidBody::new(asymmetric_box(&mut rng), random_pose(&mut rng)).unwrap();
        body.apply_impulse_at(Vector::x(), body.position()).unwrap();
        let before = body.clone();
        let message = body.step(dt, G).unwrap_err().to_string();
        assert!(message.starts_with("time step must be a positive finite number of seconds"));
        assert_eq!(body, before, "nothing changes, the loads are kept");
    }

    #[test]
    fn bad_gravity_overflow_and_an_unsettled_turn_are_refused() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut body = RigidBody::new(asymmetric_box(&mut rng), random_pose(&mut rng)).unwrap();
        let before = body.clone();
        let message = body
            .step(0.01, Vector::new(0.0, Real::NAN, 0.0))
            .unwrap_err()
            .to_string();
        assert!(
            message.starts_with("gravity (m/s^2, world) must be finite"),
            "{message}"
        );
        body.apply_impulse_at(Vector::x() * Real::MAX, body.position())
            .unwrap();
        body.apply_impulse_at(Vector::x() * Real::MAX, body.position())
            .unwrap();
        let message = body.step(0.01, G).unwrap_err().to_string();
        assert!(message.contains("momentum after the step"), "{message}");
        body.clear_loads();
        assert_eq!(body, before);

        // A thin rod tumbling at 100 rad/s off its axes, stepped 0.1 s: ten radians a step.
        let rod: RigidMass = placed_box(Vector::new(1.0, 0.02, 0.05), &Isometry3::identity());
        let spin = Vector::new(30.0, 80.0, 50.0);
        let mut rod = RigidBody::new(rod, Pose::identity())
            .unwrap()
            .with_velocity(Vector::zeros(), spin)
            .unwrap();
        let before = rod.clone();
        let error = rod.step(0.1, G).unwrap_err();
        assert!(matches!(error, RigidError::Unsettled { .. }), "{error}");
        assert!(error.to_string().contains("take a shorter step"));
        assert_eq!(rod, before);
        assert!(rod.step(1e-4, G).is_ok());
    }
}
