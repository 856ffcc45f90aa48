//! A rigid body's state (centre of mass, orientation and momenta, world frame), what it
//! answers about itself, and the loads gathered on it until its next step.

use collide_core::Pose;
use sdf_grid::RigidMass;
use sdf_grid::math::na::{SymmetricEigen, UnitQuaternion};
use sdf_grid::math::{Matrix3, Point, Real, Vector};

use crate::error::{Result, RigidError, finite};

/// Relative asymmetry of an inertia tensor that is taken for rounding and symmetrised.
const SYMMETRY_TOLERANCE: Real = 1e-9;

/// How far from 1 a pose's rotation quaternion may be and still be renormalised.
const UNIT_TOLERANCE: Real = 1e-9;

/// How many numbers [`RigidBody::state`] holds.
pub const STATE_LEN: usize = 13;

/// The loads gathered on a body since its last step, world frame, all about the centre
/// of mass where it was when each was applied. [`RigidBody::step`] consumes them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Loads {
    /// Sum of the impulses, N s.
    pub impulse: Vector,
    /// Sum of the impulses' moments about the centre of mass, N m s.
    pub angular_impulse: Vector,
    /// Sum of the forces held over the coming step, N.
    pub force: Vector,
    /// Sum of the forces' moments about the centre of mass, N m.
    pub torque: Vector,
}

/// One dynamic rigid body.
///
/// Its mass properties stay in the body frame (the frame its geometry was generated in,
/// as [`sdf_grid::mass`] gives them); its state is in the world frame: the position of
/// the centre of mass (m), the orientation (a unit quaternion, the rotation of
/// [`RigidBody::pose`]), the linear momentum (kg m/s) and the angular momentum about the
/// centre of mass (kg m²/s). Velocities are derived from the momenta, never stored.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBody {
    pub(crate) mass: RigidMass,
    // The body-frame inverse inertia (1/(kg m²)), computed once.
    pub(crate) inverse_inertia: Matrix3,
    pub(crate) position: Point,
    pub(crate) orientation: UnitQuaternion<Real>,
    pub(crate) linear_momentum: Vector,
    pub(crate) angular_momentum: Vector,
    pub(crate) loads: Loads,
}

impl RigidBody {
    /// The body of `mass` (body frame) at rest, placed by `pose` (the map from the body as
    /// generated to the world).
    ///
    /// # Errors
    /// [`RigidError::InvalidMass`] for a mass that is not positive and finite;
    /// [`RigidError::NotFinite`] for a centre of mass or a pose that is not finite;
    /// [`RigidError::InvalidInertia`] for an inertia tensor that is not finite, not
    /// symmetric (to a relative 1e-9) or not positive definite;
    /// [`RigidError::NotUnitRotation`] for a rotation quaternion whose norm is not 1 to
    /// 1e-9 (one within it is renormalised).
    pub fn new(mass: RigidMass, pose: Pose) -> Result<Self> {
        let (mass, inverse_inertia) = validate_mass(mass)?;
        finite("pose translation (m, world)", pose.translation.as_slice())?;
        finite("pose rotation quaternion", pose.rotation.coords.as_slice())?;
        let norm = pose.rotation.coords.norm();
        if (norm - 1.0).abs() > UNIT_TOLERANCE {
            return Err(RigidError::NotUnitRotation(norm));
        }
        let orientation = UnitQuaternion::new_normalize(pose.rotation.into_inner());
        Ok(Self {
            mass,
            inverse_inertia,
            position: orientation * mass.center_of_mass + pose.translation,
            orientation,
            linear_momentum: Vector::zeros(),
            angular_momentum: Vector::zeros(),
            loads: Loads::default(),
        })
    }

    /// The body moving with the centre of mass's velocity `linear` (m/s) and the angular
    /// velocity `angular` (axis times rad/s), world frame: momenta `m v` and `I w`, with
    /// `I` the inertia at the current orientation.
    ///
    /// # Errors
    /// [`RigidError::NotFinite`] for a velocity that is not finite.
    pub fn with_velocity(mut self, linear: Vector, angular: Vector) -> Result<Self> {
        finite("linear velocity (m/s, world)", linear.as_slice())?;
        finite("angular velocity (rad/s, world)", angular.as_slice())?;
        self.linear_momentum = linear * self.mass.mass;
        self.angular_momentum = self.world_inertia() * angular;
        Ok(self)
    }

    /// The mass properties, body frame, with the inertia symmetrised.
    pub fn mass_properties(&self) -> &RigidMass {
        &self.mass
    }

    /// Mass, kg.
    pub fn mass(&self) -> Real {
        self.mass.mass
    }

    /// Position of the centre of mass, metres (world).
    pub fn position(&self) -> Point {
        self.position
    }

    /// Orientation: the rotation from the body frame to the world, of unit norm.
    pub fn orientation(&self) -> UnitQuaternion<Real> {
        self.orientation
    }

    /// Linear momentum, kg m/s (world).
    pub fn linear_momentum(&self) -> Vector {
        self.linear_momentum
    }

    /// Angular momentum about the centre of mass, kg m²/s (world).
    pub fn angular_momentum(&self) -> Vector {
        self.angular_momentum
    }

    /// The loads gathered since the last step.
    pub fn loads(&self) -> &Loads {
        &self.loads
    }

    /// Drops the loads gathered since the last step.
    pub fn clear_loads(&mut self) {
        self.loads = Loads::default();
    }

    /// Puts back loads saved from [`RigidBody::loads`], bitwise, in place of those gathered:
    /// a body saved between the pass that gathers an impulse and the step that consumes it
    /// is restored with that impulse still pending.
    ///
    /// # Errors
    /// [`RigidError::NotFinite`] for a value that is not finite; the body is unchanged then.
    pub fn set_loads(&mut self, loads: Loads) -> Result<()> {
        finite("saved impulse (N s, world)", loads.impulse.as_slice())?;
        finite(
            "saved angular impulse (N m s, world)",
            loads.angular_impulse.as_slice(),
        )?;
        finite("saved force (N, world)", loads.force.as_slice())?;
        finite("saved torque (N m, world)", loads.torque.as_slice())?;
        self.loads = loads;
        Ok(())
    }

    /// The map from the body as generated to the world, `X = R x + T`: the body-frame
    /// centre of mass maps to [`RigidBody::position`].
    pub fn pose(&self) -> Pose {
        Pose::new(
            self.orientation,
            self.position - self.orientation * self.mass.center_of_mass,
        )
    }

    /// Velocity of the centre of mass, m/s (world): `p / m`.
    pub fn linear_velocity(&self) -> Vector {
        self.linear_momentum / self.mass.mass
    }

    /// Angular velocity, axis times rad/s (world): `R I⁻¹ Rᵀ L`, with the inverse inertia
    /// of the current orientation `R`.
    pub fn angular_velocity(&self) -> Vector {
        self.angular_velocity_at(&self.orientation, &self.angular_momentum)
    }

    /// The angular velocity (world) of angular momentum `l` (world) at `orientation`.
    #[inline]
    pub(crate) fn angular_velocity_at(&self, orientation: &UnitQuaternion<Real>, l: &Vector) -> Vector {
        orientation * (self.inverse_inertia * orientation.inverse_transform_vector(l))
    }

    /// Velocity of the body's material point at world position `x` (m), m/s (world):
    /// `v + w × (x - c)` with `c` the centre of mass.
    pub fn point_velocity(&self, x: &Point) -> Vector {
        self.linear_velocity() + self.angular_velocity().cross(&(x - self.position))
    }

    /// Kinetic energy, J: `p·v / 2 + L·w / 2`.
    pub fn kinetic_energy(&self) -> Real {
        0.5 * (self.linear_momentum.dot(&self.linear_velocity())
            + self.angular_momentum.dot(&self.angular_velocity()))
    }

    /// Inertia tensor about the centre of mass at the current orientation, kg m² (world):
    /// `R I Rᵀ`.
    pub fn world_inertia(&self) -> Matrix3 {
        let r = self.orientation.to_rotation_matrix().into_inner();
        r * self.mass.inertia * r.transpose()
    }

    /// Inverse of [`RigidBody::world_inertia`], 1/(kg m²) (world): `R I⁻¹ Rᵀ`.
    pub fn world_inverse_inertia(&self) -> Matrix3 {
        let r = self.orientation.to_rotation_matrix().into_inner();
        r * self.inverse_inertia * r.transpose()
    }

    /// Gathers the impulse `impulse` (N s, world) applied at the world point `point` (m):
    /// the next step adds it to the linear momentum and its moment `(point - c) × impulse`
    /// about the centre of mass `c` (where it is now) to the angular momentum.
    ///
    /// # Errors
    /// [`RigidError::NotFinite`] for an impulse or a point that is not finite; nothing is
    /// gathered then.
    pub fn apply_impulse_at(&mut self, impulse: Vector, point: Point) -> Result<()> {
        finite("impulse (N s, world)", impulse.as_slice())?;
        finite("point of application (m, world)", point.coords.as_slice())?;
        self.loads.impulse += impulse;
        self.loads.angular_impulse += (point - self.position).cross(&impulse);
        Ok(())
    }

    /// Gathers the impulse `impulse` (N s, world) whose moment about the world origin is
    /// `moment` (N m s): the sum of many impulses `J_i` at points `x_i` gathered as
    /// `Σ J_i` and `Σ x_i × J_i`, which is how a pass over many particles reports them.
    /// The next step adds `impulse` to the linear momentum and `moment - c × impulse`, the
    /// moment about the centre of mass `c` (where it is now), to the angular momentum, so
    /// the body's angular momentum about the origin changes by exactly `moment`.
    ///
    /// # Errors
    /// [`RigidError::NotFinite`] for an impulse or a moment that is not finite; nothing is
    /// gathered then.
    pub fn apply_impulse_with_moment(&mut self, impulse: Vector, moment: Vector) -> Result<()> {
        finite("impulse (N s, world)", impulse.as_slice())?;
        finite(
            "moment of the impulse about the origin (N m s, world)",
            moment.as_slice(),
        )?;
        self.loads.impulse += impulse;
        self.loads.angular_impulse += moment - self.position.coords.cross(&impulse);
        Ok(())
    }

    /// The state between steps as 13 numbers, world frame: the centre of mass (m), the
    /// orientation quaternion `[w, x, y, z]`, the linear momentum (kg m/s) and the angular
    /// momentum about the centre of mass (kg m²/s). Loads are not part of it: a body is
    /// saved between steps, when none are gathered.
    pub fn state(&self) -> [Real; STATE_LEN] {
        let q = self.orientation.quaternion();
        let (c, p, l) = (self.position, self.linear_momentum, self.angular_momentum);
        [c.x, c.y, c.z, q.w, q.i, q.j, q.k, p.x, p.y, p.z, l.x, l.y, l.z]
    }

    /// Puts the body in the state `state` of [`RigidBody::state`], bitwise, and drops any
    /// gathered loads.
    ///
    /// # Errors
    /// [`RigidError::NotFinite`] for a value that is not finite;
    /// [`RigidError::NotUnitRotation`] for a quaternion whose norm is not 1 to 1e-9. The
    /// body is unchanged then.
    pub fn set_state(&mut self, state: &[Real; STATE_LEN]) -> Result<()> {
        finite("saved rigid-body state", state)?;
        let q = sdf_grid::math::na::Quaternion::new(state[3], state[4], state[5], state[6]);
        if (q.norm() - 1.0).abs() > UNIT_TOLERANCE {
            return Err(RigidError::NotUnitRotation(q.norm()));
        }
        self.position = Point::new(state[0], state[1], state[2]);
        self.orientation = UnitQuaternion::new_unchecked(q);
        self.linear_momentum = Vector::new(state[7], state[8], state[9]);
        self.angular_momentum = Vector::new(state[10], state[11], state[12]);
        self.loads = Loads::default();
        Ok(())
    }

    /// Gathers the force `force` (N, world) applied at the world point `point` (m) and held
    /// over the next step: that step adds `force dt` to the linear momentum and its moment
    /// `(point - c) × force dt` about the centre of mass `c` (where it is now) to the
    /// angular momentum.
    ///
    /// # Errors
    /// [`RigidError::NotFinite`] for a force or a point that is not finite; nothing is
    /// gathered then.
    pub fn apply_force_at(&mut self, force: Vector, point: Point) -> Result<()> {
        finite("force (N, world)", force.as_slice())?;
        finite("point of application (m, world)", point.coords.as_slice())?;
        self.loads.force += force;
        self.loads.torque += (point - self.position).cross(&force);
        Ok(())
    }
}

/// `mass` with its inertia symmetrised, and the body-frame inverse inertia.
fn validate_mass(mass: RigidMass) -> Result<(RigidMass, Matrix3)> {
    if !(mass.mass.is_finite() && mass.mass > 0.0) {
        return Err(RigidError::InvalidMass(mass.mass));
    }
    finite(
        "centre of mass (m, body frame)",
        mass.center_of_mass.coords.as_slice(),
    )?;
    let inertia = mass.inertia;
    if !inertia.iter().all(|c| c.is_finite()) {
        return Err(RigidError::InvalidInertia(format!(
            "has an entry that is not finite: {inertia:?}"
        )));
    }
    let asymmetry = (inertia - inertia.transpose()).norm();
    if asymmetry > SYMMETRY_TOLERANCE * inertia.norm() {
        return Err(RigidError::InvalidInertia(format!(
            "is not symmetric: I - Iᵀ has norm {asymmetry} against {} for I",
            inertia.norm()
        )));
    }
    let inertia = (inertia + inertia.transpose()) * 0.5;
    let eigen = SymmetricEigen::new(inertia);
    let smallest = eigen.eigenvalues.min();
    if !(smallest.is_finite() && smallest > 0.0) {
        return Err(RigidError::InvalidInertia(format!(
            "is not positive definite: its smallest principal moment is {smallest} kg m^2"
        )));
    }
    let a = eigen.eigenvectors;
    let inverse = a * Matrix3::from_diagonal(&eigen.eigenvalues.map(|m| 1.0 / m)) * a.transpose();
    Ok((
        RigidMass { inertia, ..mass },
        (inverse + inverse.transpose()) * 0.5,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{asymmetric_box, placed_box, random_pose, random_vector};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rstest::rstest;
    use sdf_grid::math::na::Isometry3;

    #[test]
    fn the_pose_maps_the_centre_of_mass_to_the_position() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let mass = asymmetric_box(&mut rng);
            let pose = random_pose(&mut rng);
            let body = RigidBody::new(mass, pose).unwrap();
            assert!((body.pose().to_world(&mass.center_of_mass) - body.position()).norm() < 1e-12);
            assert!((body.pose().translation - pose.translation).norm() < 1e-12);
            assert!(body.pose().rotation.angle_to(&pose.rotation) < 1e-12);
        }
    }

    #[test]
    fn a_saved_state_restores_the_body_bitwise() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for _ in 0..50 {
            let mass = asymmetric_box(&mut rng);
            let mut body = RigidBody::new(mass, random_pose(&mut rng))
                .unwrap()
                .with_velocity(Vector::new(0.3, -1.0, 2.0), Vector::new(-4.0, 1.5, 0.5))
                .unwrap();
            body.step(0.01, Vector::new(0.0, -9.81, 0.0)).unwrap();
            let saved = body.state();
            let mut other = RigidBody::new(mass, Pose::identity()).unwrap();
            other.apply_impulse_at(Vector::x(), Point::origin()).unwrap();
            other.set_state(&saved).unwrap();
            assert_eq!(other.state().map(Real::to_bits), saved.map(Real::to_bits));
            assert_eq!(other.loads(), &Loads::default());
            // Both go on the same way.
            body.step(0.01, Vector::zeros()).unwrap();
            other.step(0.01, Vector::zeros()).unwrap();
            assert_eq!(other.state().map(Real::to_bits), body.state().map(Real::to_bits));
        }
    }

    #[rstest]
    #[case::not_finite(0, Real::NAN)]
    #[case::not_unit(3, 2.0)]
    fn a_bad_saved_state_is_refused(#[case] index: usize, #[case] value: Real) {
        let mut body = RigidBody::new(
            placed_box(Vector::new(0.1, 0.2, 0.3), &Isometry3::identity()),
            Pose::identity(),
        )
        .unwrap();
        let before = body.state();
        let mut bad = before;
        bad[index] = value;
        assert!(body.set_state(&bad).is_err());
        assert_eq!(body.state().map(Real::to_bits), before.map(Real::to_bits));
    }

    /// Impulses gathered with their moment about the origin act as the same impulses at
    /// their points.
    #[test]
    fn an_impulse_with_its_moment_is_the_impulse_at_its_point() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..50 {
            let mass = asymmetric_box(&mut rng);
            let pose = random_pose(&mut rng);
            let mut at_points = RigidBody::new(mass, pose).unwrap();
            let mut summed = at_points.clone();
            let (mut impulse, mut moment) = (Vector::zeros(), Vector::zeros());
            for _ in 0..5 {
                let j = random_vector(&mut rng, 2.0);
                let x = Point::from(random_vector(&mut rng, 1.0));
                at_points.apply_impulse_at(j, x).unwrap();
                impulse += j;
                moment += x.coords.cross(&j);
            }
            summed.apply_impulse_with_moment(impulse, moment).unwrap();
            at_points.step(0.01, Vector::zeros()).unwrap();
            summed.step(0.01, Vector::zeros()).unwrap();
            let (a, b) = (at_points.state(), summed.state());
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-12 * (1.0 + x.abs()), "{a:?} vs {b:?}");
            }
        }
        let cube = placed_box(Vector::new(0.1, 0.1, 0.1), &Isometry3::identity());
        let mut body = RigidBody::new(cube, Pose::identity()).unwrap();
        assert!(
            body.apply_impulse_with_moment(Vector::x(), Vector::new(Real::INFINITY, 0.0, 0.0))
                .is_err()
        );
        assert_eq!(body.loads(), &Loads::default());
    }

    #[test]
    fn velocities_invert_the_momenta() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..50 {
            let mass = asymmetric_box(&mut rng);
            let (v, w) = (Vector::new(0.3, -1.0, 2.0), Vector::new(-4.0, 1.5, 0.5));
            let body = RigidBody::new(mass, random_pose(&mut rng))
                .unwrap()
                .with_velocity(v, w)
                .unwrap();
            assert!((body.linear_velocity() - v).norm() < 1e-12);
            assert!((body.angular_velocity() - w).norm() < 1e-12 * w.norm());
            let unit = body.world_inertia() * body.world_inverse_inertia();
            assert!((unit - Matrix3::identity()).norm() < 1e-12);
            let energy = 0.5 * mass.mass * v.norm_squared() + 0.5 * w.dot(&(body.world_inertia() * w));
            assert!((body.kinetic_energy() - energy).abs() < 1e-12 * energy);
            // A point one unit off the centre along x moves with v + w × x.
            let x = body.position() + Vector::x();
            assert!((body.point_velocity(&x) - (v + w.cross(&Vector::x()))).norm() < 1e-12);
        }
    }

    #[rstest]
    #[case::zero_mass(0.0, Matrix3::identity(), "mass must be a positive finite number")]
    #[case::negative_mass(-1.0, Matrix3::identity(), "got -1")]
    #[case::infinite_mass(Real::INFINITY, Matrix3::identity(), "got inf")]
    #[case::nan_inertia(1.0, Matrix3::from_diagonal_element(Real::NAN), "not finite")]
    #[case::asymmetric(
        1.0,
        Matrix3::new(1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        "not symmetric"
    )]
    #[case::singular(1.0, Matrix3::from_diagonal(&Vector::new(1.0, 1.0, 0.0)), "not positive definite")]
    #[case::indefinite(
        1.0,
        Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        "moment is -1"
    )]
    fn bad_mass_properties_are_refused(#[case] mass: Real, #[case] inertia: Matrix3, #[case] says: &str) {
        let mass = RigidMass {
            mass,
            center_of_mass: Point::origin(),
            inertia,
        };
        let message = RigidBody::new(mass, Pose::identity()).unwrap_err().to_string();
        assert!(message.contains(says), "{message}");
    }

    #[test]
    fn bad_placements_and_loads_are_refused() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mass = asymmetric_box(&mut rng);
        let off_centre = RigidMass {
            center_of_mass: Point::new(Real::NAN, 0.0, 0.0),
            ..mass
        };
        let message = RigidBody::new(off_centre, Pose::identity())
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("centre of mass (m, body frame) must be finite"),
            "{message}"
        );
        let far = Pose::new(UnitQuaternion::identity(), Vector::new(0.0, Real::INFINITY, 0.0));
        assert!(matches!(
            RigidBody::new(mass, far),
            Err(RigidError::NotFinite { .. })
        ));
        let long = UnitQuaternion::new_unchecked(sdf_grid::math::na::Quaternion::new(1.1, 0.0, 0.0, 0.0));
        assert_eq!(
            RigidBody::new(mass, Pose::new(long, Vector::zeros())),
            Err(RigidError::NotUnitRotation(1.1))
        );

        let mut body = RigidBody::new(mass, Pose::identity()).unwrap();
        let nan = Vector::new(0.0, Real::NAN, 0.0);
        let message = body
            .apply_impulse_at(nan, Point::origin())
            .unwrap_err()
            .to_string();
        assert!(
            message.starts_with("impulse (N s, world) must be finite, got (0, NaN, 0)"),
            "{message}"
        );
        assert!(body.apply_impulse_at(Vector::x(), Point::from(nan)).is_err());
        assert!(body.apply_force_at(nan, Point::origin()).is_err());
        assert!(body.apply_force_at(Vector::x(), Point::from(nan)).is_err());
        assert!(body.clone().with_velocity(nan, Vector::zeros()).is_err());
        assert!(body.clone().with_velocity(Vector::zeros(), nan).is_err());
        assert_eq!(body.loads(), &Loads::default(), "a refused load is not gathered");
    }

    #[test]
    fn loads_are_gathered_about_the_centre_of_mass() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut body = RigidBody::new(asymmetric_box(&mut rng), random_pose(&mut rng)).unwrap();
        let c = body.position();
        let (j, a) = (Vector::new(1.0, 2.0, -0.5), Vector::new(0.1, 0.0, 0.3));
        let (f, b) = (Vector::new(0.0, -3.0, 1.0), Vector::new(-0.2, 0.1, 0.0));
        body.apply_impulse_at(j, c + a).unwrap();
        body.apply_force_at(f, c + b).unwrap();
        assert_eq!(body.loads().impulse, j);
        assert!((body.loads().angular_impulse - a.cross(&j)).norm() < 1e-15);
        assert_eq!(body.loads().force, f);
        assert!((body.loads().torque - b.cross(&f)).norm() < 1e-15);

        // Saved loads come back bitwise, and a step from them is the step they would give.
        let saved = *body.loads();
        let mut restored = body.clone();
        restored.clear_loads();
        let bad = Loads {
            torque: Vector::new(0.0, Real::INFINITY, 0.0),
            ..saved
        };
        assert!(matches!(
            restored.set_loads(bad),
            Err(RigidError::NotFinite { .. })
        ));
        assert_eq!(restored.loads(), &Loads::default(), "a refused load is not kept");
        restored.set_loads(saved).unwrap();
        body.step(1e-3, Vector::new(0.0, -9.81, 0.0)).unwrap();
        restored.step(1e-3, Vector::new(0.0, -9.81, 0.0)).unwrap();
        assert_eq!(body.state(), restored.state());

        body.clear_loads();
        assert_eq!(body.loads(), &Loads::default());
    }
}
