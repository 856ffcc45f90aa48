//! The kinds of prescribed motion a body can follow: a constant screw motion
//! ([`Constant`]), a sinusoidal shake or swing ([`Oscillation`]) and a path through poses
//! at given times ([`Keyframes`]). Each is a [`Trajectory`]: pure functions of time, no
//! state, no I/O.
//!
//! Every pose maps the body as generated (its grid's frame) to the world, `X = R x + T`
//! (metres); times are seconds of scene time. Each constructor checks its numbers and
//! refuses what describes no rigid motion with [`CollideError::InvalidMotion`] naming the
//! parameter at fault; axes are normalised there, so their length does not matter.

use std::f64::consts::TAU;

use sdf_grid::math::na::{Quaternion, UnitQuaternion};
use sdf_grid::math::{Point, Real, Vector};

use crate::body::validate_time_step;
use crate::error::{CollideError, Result};
use crate::motion::{Pose, StepMotion, Trajectory, rotation_vector};

fn invalid(message: String) -> CollideError {
    CollideError::InvalidMotion(message)
}

/// Refuses a value that is not finite, naming it.
fn finite(name: &str, value: Real) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(format!("{name} must be finite, got {value}")))
    }
}

/// Refuses a vector with a component that is not finite, naming it.
fn finite_vector(name: &str, v: &Vector) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(invalid(format!(
            "{name} must be three finite numbers, got [{}, {}, {}]",
            v.x, v.y, v.z
        )))
    }
}

/// The direction of `axis`, refused when it is not finite or has no length.
fn unit_axis(name: &str, axis: &Vector) -> Result<Vector> {
    finite_vector(name, axis)?;
    let norm = axis.norm();
    if !(norm > 0.0 && norm.is_finite()) {
        return Err(invalid(format!(
            "{name} must have a non-zero length, got [{}, {}, {}]",
            axis.x, axis.y, axis.z
        )));
    }
    Ok(axis / norm)
}

/// A constant screw motion: the body point `center` moves at `linear_velocity` and the
/// body turns at `angular_velocity` about it, so that the body point `x` is at
/// `X(t) = c + V t + Rot(w t)(x - c)` at `t` seconds (`c` = `center`, metres, body frame;
/// `V` in m/s and `w` in rad/s times the unit axis, world frame; `Rot(theta)` the
/// rotation by `|theta|` about `theta / |theta|`). The body is at its generated pose at
/// `t = 0`; before then it is where the same motion run backwards puts it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant {
    linear_velocity: Vector,
    angular_velocity: Vector,
    center: Point,
}

impl Constant {
    /// The motion with `linear_velocity` (m/s) of `center` (metres, body frame) and
    /// `angular_velocity` (axis times rad/s) about it.
    ///
    /// # Errors
    /// [`CollideError::InvalidMotion`] for a component that is not finite.
    pub fn new(linear_velocity: Vector, angular_velocity: Vector, center: Point) -> Result<Self> {
        finite_vector("linear_velocity", &linear_velocity)?;
        finite_vector("angular_velocity", &angular_velocity)?;
        finite_vector("center", &center.coords)?;
        Ok(Self {
            linear_velocity,
            angular_velocity,
            center,
        })
    }

    /// The centre's velocity, m/s (world).
    pub fn linear_velocity(&self) -> Vector {
        self.linear_velocity
    }

    /// The angular velocity, axis times rad/s (world).
    pub fn angular_velocity(&self) -> Vector {
        self.angular_velocity
    }

    /// The body point the body turns about, metres (body frame; it coincides with the
    /// world at `t = 0`).
    pub fn center(&self) -> Point {
        self.center
    }
}

impl Trajectory for Constant {
    fn pose_at(&self, t: Real) -> Pose {
        let rotation = rotation_vector(&(self.angular_velocity * t));
        // X = c + V t + R (x - c) = R x + (c + V t - R c).
        let translation = self.center.coords + self.linear_velocity * t - rotation * self.center.coords;
        Pose::new(rotation, translation)
    }

    fn pivot(&self) -> Point {
        self.center
    }

    /// Exactly this motion from its pose at `t`: the centre moves at the linear velocity
    /// and the body turns at the angular velocity, for a turn of any size.
    fn step_motion(&self, t: Real, dt: Real) -> Result<StepMotion> {
        validate_time_step(dt)?;
        StepMotion::new(
            self.pose_at(t),
            self.center,
            self.linear_velocity,
            self.angular_velocity,
        )
    }

    fn velocity_at(&self, _t: Real) -> (Vector, Vector) {
        (self.linear_velocity, self.angular_velocity)
    }
}

/// A sinusoid along or about a unit axis: `amplitude sin(2 pi frequency t + phase)`,
/// metres along the axis for a translation, radians about it for a rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid {
    amplitude: Real,
    frequency: Real,
    phase: Real,
    axis: Vector,
}

impl Sinusoid {
    /// `amplitude` (metres, or radians for a rotation) `sin(2 pi frequency t + phase)`
    /// along or about `axis` (any non-zero length; normalised here), `frequency` in Hz,
    /// `phase` in radians.
    ///
    /// # Errors
    /// [`CollideError::InvalidMotion`] for a value that is not finite, a frequency that
    /// is not above zero, or an axis of zero length.
    pub fn new(amplitude: Real, frequency: Real, phase: Real, axis: Vector) -> Result<Self> {
        finite("amplitude", amplitude)?;
        finite("phase", phase)?;
        if !(frequency.is_finite() && frequency > 0.0) {
            return Err(invalid(format!(
                "frequency must be a finite number of hertz above zero, got {frequency}"
            )));
        }
        let axis = unit_axis("axis", &axis)?;
        Ok(Self {
            amplitude,
            frequency,
            phase,
            axis,
        })
    }

    /// The amplitude, metres or radians.
    pub fn amplitude(&self) -> Real {
        self.amplitude
    }

    /// The frequency, Hz.
    pub fn frequency(&self) -> Real {
        self.frequency
    }

    /// The phase, radians.
    pub fn phase(&self) -> Real {
        self.phase
    }

    /// The unit axis (world).
    pub fn axis(&self) -> Vector {
        self.axis
    }

    /// The value at `t` seconds: metres or radians.
    #[inline]
    pub fn value(&self, t: Real) -> Real {
        self.amplitude * (TAU * self.frequency * t + self.phase).sin()
    }

    /// The rate of change at `t` seconds: m/s or rad/s.
    #[inline]
    pub fn rate(&self, t: Real) -> Real {
        self.amplitude * TAU * self.frequency * (TAU * self.frequency * t + self.phase).cos()
    }
}

/// A shake and/or a swing: the body is displaced by `translation` along its axis and
/// turned by `rotation` about its axis through `center` (metres, body frame), so that the
/// body point `x` is at `X(t) = c + Rot(a(t) u_r)(x - c) + d(t) u_t`, with `d(t)` and
/// `a(t)` the two sinusoids and `u_t`, `u_r` their unit axes.
///
/// The body is at its generated pose whenever both sinusoids are zero: with phase 0, at
/// `t = 0`. A phase of `pi / 2` starts it at the far end of its stroke instead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillation {
    translation: Option<Sinusoid>,
    rotation: Option<Sinusoid>,
    center: Point,
}

impl Oscillation {
    /// The oscillation with an optional `translation` (metres along its axis) and an
    /// optional `rotation` (radians about its axis through `center`, metres, body frame).
    ///
    /// # Errors
    /// [`CollideError::InvalidMotion`] when neither is given or `center` is not finite.
    pub fn new(translation: Option<Sinusoid>, rotation: Option<Sinusoid>, center: Point) -> Result<Self> {
        if translation.is_none() && rotation.is_none() {
            return Err(invalid(
                "an oscillation needs a translation, a rotation or both".into(),
            ));
        }
        finite_vector("center", &center.coords)?;
        Ok(Self {
            translation,
            rotation,
            center,
        })
    }

    /// The translation, if any.
    pub fn translation(&self) -> Option<&Sinusoid> {
        self.translation.as_ref()
    }

    /// The rotation, if any.
    pub fn rotation(&self) -> Option<&Sinusoid> {
        self.rotation.as_ref()
    }

    /// The centre of the rotation, metres (body frame).
    pub fn center(&self) -> Point {
        self.center
    }
}

impl Trajectory for Oscillation {
    fn pose_at(&self, t: Real) -> Pose {
        let offset = self
            .translation
            .map_or_else(Vector::zeros, |s| s.axis * s.value(t));
        let rotation = self.rotation.map_or_else(UnitQuaternion::identity, |s| {
            rotation_vector(&(s.axis * s.value(t)))
        });
        let c = self.center.coords;
        Pose::new(rotation, c - rotation * c + offset)
    }

    fn pivot(&self) -> Point {
        self.center
    }

    fn velocity_at(&self, t: Real) -> (Vector, Vector) {
        let linear = self
            .translation
            .map_or_else(Vector::zeros, |s| s.axis * s.rate(t));
        // A turn about a fixed axis: the angular velocity is the angle's rate about it.
        let angular = self.rotation.map_or_else(Vector::zeros, |s| s.axis * s.rate(t));
        (linear, angular)
    }
}

/// A pose at a time: the body as generated is mapped to the world by
/// `X = rotation * x + position` at `time` seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keyframe {
    /// Seconds.
    pub time: Real,
    /// The translation, metres (world).
    pub position: Vector,
    /// The rotation, a unit quaternion.
    pub rotation: UnitQuaternion<Real>,
}

impl Keyframe {
    /// The key with the rotation the quaternion `rotation` stands for (`w + x i + y j +
    /// z k`, any non-zero length; normalised here).
    ///
    /// # Errors
    /// [`CollideError::InvalidMotion`] for a value that is not finite or a quaternion of
    /// zero length.
    pub fn with_quaternion(time: Real, position: Vector, rotation: Quaternion<Real>) -> Result<Self> {
        finite("time", time)?;
        finite_vector("position", &position)?;
        let norm = rotation.norm();
        if !(rotation.coords.iter().all(|c| c.is_finite()) && norm > 0.0 && norm.is_finite()) {
            return Err(invalid(format!(
                "the rotation quaternion must be four finite numbers, not all zero, got [{}, {}, {}, {}]",
                rotation.w, rotation.i, rotation.j, rotation.k
            )));
        }
        Ok(Self {
            time,
            position,
            rotation: UnitQuaternion::from_quaternion(rotation),
        })
    }

    /// The key turned by `angle` radians about `axis` (any non-zero length; normalised
    /// here). A zero angle is no rotation, whatever the axis.
    ///
    /// # Errors
    /// [`CollideError::InvalidMotion`] for a value that is not finite, or an axis of zero
    /// length with a non-zero angle.
    pub fn with_axis_angle(time: Real, position: Vector, axis: Vector, angle: Real) -> Result<Self> {
        finite("time", time)?;
        finite_vector("position", &position)?;
        finite("angle", angle)?;
        let rotation = if angle == 0.0 {
            finite_vector("axis", &axis)?;
            UnitQuaternion::identity()
        } else {
            rotation_vector(&(unit_axis("axis", &axis)? * angle))
        };
        Ok(Self {
            time,
            position,
            rotation,
        })
    }

    /// The pose this key stands for.
    pub fn pose(&self) -> Pose {
        Pose::new(self.rotation, self.position)
    }
}

/// A path through poses at given times: the position follows a cubic Hermite curve
/// through the keys' positions, the rotation turns from key to key at a constant rate
/// (spherical linear interpolation, the shorter way: at most half a turn between two
/// keys). Before the first key the body rests at the first key's pose, after the last at
/// the last's.
///
/// The tangent at an inner key is the finite difference over its two neighbours
/// (`(p[i+1] - p[i-1]) / (t[i+1] - t[i-1])`, Catmull-Rom for uneven times), except that
/// it is zero at a key that shares its position with a neighbour (so a held position is
/// held, not overshot), and at the first and last keys (so the body starts and stops
/// without a jump in velocity). The position is continuous with its velocity; the
/// angular velocity is constant between keys and may jump at them.
///
/// The keys are poses of the body as generated (`X = rotation * x + position`), and the
/// pivot is that frame's origin. The first key need not be the identity: a body whose
/// first key is not is placed by it, not where it was generated, from the start.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframes {
    keys: Vec<Keyframe>,
    /// The position's tangent at each key, m/s.
    tangents: Vec<Vector>,
    /// Per segment `i` (from key `i` to `i + 1`): the turn `rotation[i+1] rotation[i]^-1`
    /// as axis times radians (world).
    turns: Vec<Vector>,
}

impl Keyframes {
    /// The path through `keys`, in strictly increasing time order (at least one).
    ///
    /// # Errors
    /// [`CollideError::InvalidMotion`] for no keys, a time, position or rotation that is
    /// not finite, a rotation that is not a unit quaternion (to 1e-9), or a key at or
    /// before the time of the key before it (the message names the key, from 0).
    pub fn new(keys: Vec<Keyframe>) -> Result<Self> {
        if keys.is_empty() {
            return Err(invalid("keyframes need at least one key".into()));
        }
        for (i, k) in keys.iter().enumerate() {
            finite(&format!("the time of key {i}"), k.time)?;
            finite_vector(&format!("the position of key {i}"), &k.position)?;
            let norm = k.rotation.coords.norm();
            if !norm.is_finite() || (norm - 1.0).abs() > 1e-9 {
                return Err(invalid(format!(
                    "the rotation of key {i} is not a unit quaternion (norm {norm})"
                )));
            }
            // Both times are finite by now.
            if i > 0 && k.time <= keys[i - 1].time {
                return Err(invalid(format!(
                    "key {i} is at {} s, not after key {} at {} s: keys must be in increasing time order",
                    k.time,
                    i - 1,
                    keys[i - 1].time
                )));
            }
        }
        let n = keys.len();
        let tangents = (0..n)
            .map(|i| {
                if i == 0 || i == n - 1 {
                    return Vector::zeros();
                }
                let (a, b, c) = (&keys[i - 1], &keys[i], &keys[i + 1]);
                if a.position == b.position || b.position == c.position {
                    return Vector::zeros();
                }
                (c.position - a.position) / (c.time - a.time)
            })
            .collect();
        let turns = keys
            .windows(2)
            .map(|w| (w[1].rotation * w[0].rotation.inverse()).scaled_axis())
            .collect();
        Ok(Self {
            keys,
            tangents,
            turns,
        })
    }

    /// The keys, in time order.
    pub fn keys(&self) -> &[Keyframe] {
        &self.keys
    }

    /// The segment that holds `t` (from key `i` to `i + 1`, with `t` at the fraction `u`
    /// of it), or `None` before the first key or at and after the last.
    fn segment(&self, t: Real) -> Option<(usize, Real)> {
        let first = self.keys.first()?.time;
        let last = self.keys.last()?.time;
        if !(t >= first && t < last) {
            return None;
        }
        // The last key whose time is at or before t; it is not the last key.
        let i = self.keys.partition_point(|k| k.time <= t) - 1;
        let (a, b) = (&self.keys[i], &self.keys[i + 1]);
        Some((i, ((t - a.time) / (b.time - a.time)).clamp(0.0, 1.0)))
    }

    /// The key the body rests at outside the keys' span.
    fn resting(&self, t: Real) -> &Keyframe {
        if t < self.keys[0].time {
            &self.keys[0]
        } else {
            &self.keys[self.keys.len() - 1]
        }
    }
}

impl Trajectory for Keyframes {
    fn pose_at(&self, t: Real) -> Pose {
        let Some((i, u)) = self.segment(t) else {
            return self.resting(t).pose();
        };
        let (a, b) = (&self.keys[i], &self.keys[i + 1]);
        let span = b.time - a.time;
        let (u2, u3) = (u * u, u * u * u);
        let position = a.position * (2.0 * u3 - 3.0 * u2 + 1.0)
            + self.tangents[i] * (span * (u3 - 2.0 * u2 + u))
            + b.position * (3.0 * u2 - 2.0 * u3)
            + self.tangents[i + 1] * (span * (u3 - u2));
        let rotation = rotation_vector(&(self.turns[i] * u)) * a.rotation;
        Pose::new(rotation, position)
    }

    fn pivot(&self) -> Point {
        Point::origin()
    }

    /// The derivative of the pose, from the right at a key; zero outside the keys' span.
    fn velocity_at(&self, t: Real) -> (Vector, Vector) {
        let Some((i, u)) = self.segment(t) else {
            return (Vector::zeros(), Vector::zeros());
        };
        let (a, b) = (&self.keys[i], &self.keys[i + 1]);
        let span = b.time - a.time;
        let u2 = u * u;
        let linear = (a.position - b.position) * ((6.0 * u2 - 6.0 * u) / span)
            + self.tangents[i] * (3.0 * u2 - 4.0 * u + 1.0)
            + self.tangents[i + 1] * (3.0 * u2 - 2.0 * u);
        (linear, self.turns[i] / span)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rstest::rstest;
    use std::f64::consts::PI;

    fn constant() -> Constant {
        Constant::new(
            Vector::new(0.5, -0.2, 1.0),
            Vector::new(0.3, 2.0, -1.0),
            Point::new(0.1, 0.2, -0.3),
        )
        .unwrap()
    }

    fn oscillation() -> Oscillation {
        Oscillation::new(
            Some(Sinusoid::new(0.05, 2.0, 0.3, Vector::new(1.0, 1.0, 0.0)).unwrap()),
            Some(Sinusoid::new(0.4, 0.7, -1.0, Vector::new(0.0, 0.0, 2.0)).unwrap()),
            Point::new(0.2, 0.0, 0.1),
        )
        .unwrap()
    }

    fn keyframes() -> Keyframes {
        let q = |axis: Vector, angle: Real| rotation_vector(&(axis.normalize() * angle));
        Keyframes::new(vec![
            Keyframe {
                time: 0.5,
                position: Vector::new(0.1, 0.0, 0.0),
                rotation: q(Vector::x(), 0.3),
            },
            Keyframe {
                time: 1.0,
                position: Vector::new(0.4, 0.2, 0.0),
                rotation: q(Vector::new(1.0, 1.0, 0.0), 1.2),
            },
            Keyframe {
                time: 1.25,
                position: Vector::new(0.4, 0.2, 0.0),
                rotation: q(Vector::z(), -0.5),
            },
            Keyframe {
                time: 2.0,
                position: Vector::new(-0.3, 0.5, 0.2),
                rotation: q(Vector::y(), 2.5),
            },
        ])
        .unwrap()
    }

    fn all() -> Vec<(&'static str, Box<dyn Trajectory>)> {
        vec![
            ("constant", Box::new(constant())),
            ("oscillation", Box::new(oscillation())),
            ("keyframes", Box::new(keyframes())),
        ]
    }

    /// How far apart two poses put the points of a unit ball about the origin, metres.
    fn pose_gap(a: &Pose, b: &Pose) -> Real {
        [
            Point::origin(),
            Point::new(1.0, 0.0, 0.0),
            Point::new(0.0, 1.0, 0.0),
            Point::new(0.0, 0.0, 1.0),
        ]
        .iter()
        .map(|x| (a.to_world(x) - b.to_world(x)).norm())
        .fold(0.0, Real::max)
    }

    #[test]
    fn constant_motion_matches_its_formula() {
        let m = constant();
        let x = Point::new(1.0, -2.0, 0.5);
        let (c, v, w) = (m.center(), m.linear_velocity(), m.angular_velocity());
        for t in [-0.4, 0.0, 0.1, 1.3, 7.0] {
            let expected = c + v * t + rotation_vector(&(w * t)) * (x - c);
            assert!((m.pose_at(t).to_world(&x) - expected).norm() < 1e-12, "t = {t}");
        }
        assert_eq!(m.pose_at(0.0), Pose::identity());
    }

    #[test]
    fn a_constant_step_is_exact_past_half_a_turn() {
        // 10 rad/s for 0.5 s: five radians, more than half a turn, in one step.
        let m = Constant::new(Vector::x(), Vector::z() * 10.0, Point::new(1.0, 0.0, 0.0)).unwrap();
        let step = m.step_motion(0.2, 0.5).unwrap();
        assert_eq!(step.angular_velocity(), Vector::z() * 10.0);
        let x = Point::new(0.3, -0.7, 0.2);
        for s in [0.0, 0.2, 0.5] {
            assert!((step.pose_at(s).to_world(&x) - m.pose_at(0.2 + s).to_world(&x)).norm() < 1e-12);
        }
        assert!(m.step_motion(0.0, 0.0).is_err());
    }

    #[test]
    fn oscillation_matches_its_formula_and_starts_at_rest_pose() {
        let m = oscillation();
        let (tr, rot) = (*m.translation().unwrap(), *m.rotation().unwrap());
        let c = m.center();
        let x = Point::new(-0.4, 0.9, 0.3);
        for t in [0.0, 0.13, 0.9, 2.2] {
            let d = 0.05 * (TAU * 2.0 * t + 0.3).sin();
            let a = 0.4 * (TAU * 0.7 * t - 1.0).sin();
            let expected = c
                + rotation_vector(&(Vector::z() * a)) * (x - c)
                + Vector::new(1.0, 1.0, 0.0).normalize() * d;
            assert!((m.pose_at(t).to_world(&x) - expected).norm() < 1e-12, "t = {t}");
            assert!((tr.value(t) - d).abs() < 1e-15 && (rot.value(t) - a).abs() < 1e-15);
        }
        let still = Oscillation::new(
            Some(Sinusoid::new(0.1, 3.0, 0.0, Vector::y()).unwrap()),
            Some(Sinusoid::new(0.2, 1.0, 0.0, Vector::x()).unwrap()),
            Point::new(1.0, 2.0, 3.0),
        )
        .unwrap();
        assert!(pose_gap(&still.pose_at(0.0), &Pose::identity()) < 1e-15);
        // Every period it comes back.
        assert!(pose_gap(&still.pose_at(1.0), &Pose::identity()) < 1e-12);
    }

    #[test]
    fn keyframes_pass_through_their_keys_and_rest_outside_them() {
        let m = keyframes();
        for k in m.keys() {
            assert!(
                pose_gap(&m.pose_at(k.time), &k.pose()) < 1e-12,
                "key at {}",
                k.time
            );
        }
        let (first, last) = (m.keys()[0], m.keys()[3]);
        for t in [-3.0, 0.0, 0.4999] {
            assert_eq!(m.pose_at(t), first.pose());
            assert_eq!(m.velocity_at(t), (Vector::zeros(), Vector::zeros()));
        }
        for t in [2.0, 2.5, 100.0] {
            assert_eq!(m.pose_at(t), last.pose());
            assert_eq!(m.velocity_at(t), (Vector::zeros(), Vector::zeros()));
        }
        // The held position (keys 1 and 2 share it) is held, not overshot.
        for t in [1.05, 1.1, 1.2] {
            assert!((m.pose_at(t).translation - Vector::new(0.4, 0.2, 0.0)).norm() < 1e-12);
        }
        // The rotation turns at a constant rate between keys: halfway is half the turn.
        let half = m.pose_at(0.75).rotation;
        let (a, b) = (first.rotation, m.keys()[1].rotation);
        assert!(((half * a.inverse()).angle() - 0.5 * (b * a.inverse()).angle()).abs() < 1e-12);
    }

    #[test]
    fn one_key_is_a_body_at_rest() {
        let key = Keyframe::with_axis_angle(1.0, Vector::new(1.0, 2.0, 3.0), Vector::y(), 0.5).unwrap();
        let m = Keyframes::new(vec![key]).unwrap();
        for t in [0.0, 1.0, 5.0] {
            assert_eq!(m.pose_at(t), key.pose());
            assert_eq!(m.velocity_at(t), (Vector::zeros(), Vector::zeros()));
        }
    }

    #[rstest]
    #[case::constant(0)]
    #[case::oscillation(1)]
    #[case::keyframes(2)]
    fn poses_are_continuous(#[case] which: usize) {
        let (name, m) = &all()[which];
        // No jump anywhere, keys included: a step of 1e-7 s moves no point of the unit
        // ball by more than its speed bound allows.
        let mut t = -0.25;
        while t < 2.5 {
            let gap = pose_gap(&m.pose_at(t), &m.pose_at(t + 1e-7));
            assert!(gap < 1e-5, "{name}: {gap} m at t = {t}");
            t += 0.0123;
        }
        for key in keyframes().keys() {
            let gap = pose_gap(&m.pose_at(key.time - 1e-9), &m.pose_at(key.time + 1e-9));
            assert!(gap < 1e-7, "{name}: {gap} m across {}", key.time);
        }
    }

    #[rstest]
    #[case::constant(0)]
    #[case::oscillation(1)]
    #[case::keyframes(2)]
    fn velocity_matches_a_numeric_derivative(#[case] which: usize) {
        let (name, m) = &all()[which];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21 + which as u64);
        for _ in 0..300 {
            let t = rng.random_range(-0.5..2.5);
            let (v, w) = m.velocity_at(t);
            let d = 1e-6;
            let numeric =
                StepMotion::between(m.pose_at(t - d), m.pose_at(t + d), m.pivot(), 2.0 * d).unwrap();
            let scale = 1.0 + v.norm() + w.norm();
            // Keys are corners of the angular velocity; the numeric one straddles them.
            if keyframes().keys().iter().any(|k| (k.time - t).abs() < 2.0 * d) {
                continue;
            }
            assert!(
                (numeric.linear_velocity() - v).norm() < 1e-6 * scale,
                "{name} at {t}: {v:?} against {:?}",
                numeric.linear_velocity()
            );
            assert!(
                (numeric.angular_velocity() - w).norm() < 1e-6 * scale,
                "{name} at {t}: {w:?} against {:?}",
                numeric.angular_velocity()
            );
        }
    }

    #[rstest]
    #[case::constant(0)]
    #[case::oscillation(1)]
    #[case::keyframes(2)]
    fn a_step_motion_ends_at_the_poses(#[case] which: usize) {
        let (name, m) = &all()[which];
        for (t, dt) in [(0.0, 0.01), (0.3, 0.05), (0.95, 0.1), (1.9, 0.2), (-0.2, 0.5)] {
            let step = m.step_motion(t, dt).unwrap();
            assert!(
                pose_gap(step.start(), &m.pose_at(t)) < 1e-12,
                "{name} start at {t}"
            );
            assert!(
                pose_gap(&step.pose_at(dt), &m.pose_at(t + dt)) < 1e-9,
                "{name} end at {t} + {dt}"
            );
        }
    }

    #[test]
    fn an_axis_angle_key_and_a_quaternion_key_agree() {
        let a =
            Keyframe::with_axis_angle(0.0, Vector::zeros(), Vector::new(0.0, 3.0, 0.0), PI / 2.0).unwrap();
        let h = (PI / 4.0).cos();
        let q = Keyframe::with_quaternion(0.0, Vector::zeros(), Quaternion::new(2.0 * h, 0.0, 2.0 * h, 0.0))
            .unwrap();
        assert!(pose_gap(&a.pose(), &q.pose()) < 1e-12);
        assert!((q.rotation.coords.norm() - 1.0).abs() < 1e-15);
        let none = Keyframe::with_axis_angle(0.0, Vector::zeros(), Vector::zeros(), 0.0).unwrap();
        assert_eq!(none.rotation, UnitQuaternion::identity());
    }

    fn message<T: std::fmt::Debug>(r: Result<T>) -> String {
        match r.unwrap_err() {
            CollideError::InvalidMotion(m) => m,
            other => panic!("{other}"),
        }
    }

    #[rstest]
    #[case::zero_frequency(Sinusoid::new(0.1, 0.0, 0.0, Vector::x()), "frequency")]
    #[case::negative_frequency(Sinusoid::new(0.1, -2.0, 0.0, Vector::x()), "frequency")]
    #[case::infinite_frequency(Sinusoid::new(0.1, Real::INFINITY, 0.0, Vector::x()), "frequency")]
    #[case::nan_amplitude(Sinusoid::new(Real::NAN, 1.0, 0.0, Vector::x()), "amplitude")]
    #[case::infinite_phase(Sinusoid::new(0.1, 1.0, Real::NEG_INFINITY, Vector::x()), "phase")]
    #[case::zero_axis(Sinusoid::new(0.1, 1.0, 0.0, Vector::zeros()), "axis")]
    #[case::nan_axis(Sinusoid::new(0.1, 1.0, 0.0, Vector::new(Real::NAN, 1.0, 0.0)), "axis")]
    fn refuses_bad_sinusoids(#[case] made: Result<Sinusoid>, #[case] names: &str) {
        let m = message(made);
        assert!(m.contains(names), "{m}");
    }

    #[test]
    fn refuses_bad_motions() {
        let m = message(Constant::new(
            Vector::new(Real::NAN, 0.0, 0.0),
            Vector::zeros(),
            Point::origin(),
        ));
        assert!(m.contains("linear_velocity"), "{m}");
        let m = message(Constant::new(
            Vector::zeros(),
            Vector::new(0.0, Real::INFINITY, 0.0),
            Point::origin(),
        ));
        assert!(m.contains("angular_velocity"), "{m}");
        let m = message(Oscillation::new(None, None, Point::origin()));
        assert!(m.contains("translation, a rotation"), "{m}");
        let m = message(Keyframe::with_quaternion(
            0.0,
            Vector::zeros(),
            Quaternion::new(0.0, 0.0, 0.0, 0.0),
        ));
        assert!(m.contains("quaternion") && m.contains("not all zero"), "{m}");
        let m = message(Keyframe::with_axis_angle(
            0.0,
            Vector::zeros(),
            Vector::zeros(),
            0.3,
        ));
        assert!(m.contains("axis") && m.contains("non-zero length"), "{m}");
        let m = message(Keyframe::with_axis_angle(
            Real::NAN,
            Vector::zeros(),
            Vector::x(),
            0.3,
        ));
        assert!(m.contains("time"), "{m}");
        let key = |t: Real| Keyframe::with_axis_angle(t, Vector::zeros(), Vector::x(), 0.0).unwrap();
        let m = message(Keyframes::new(vec![key(0.0), key(1.0), key(1.0)]));
        assert!(m.contains("key 2") && m.contains("increasing time order"), "{m}");
        let m = message(Keyframes::new(vec![key(0.0), key(-1.0)]));
        assert!(m.contains("key 1"), "{m}");
        let m = message(Keyframes::new(Vec::new()));
        assert!(m.contains("at least one"), "{m}");
        let mut bad = key(3.0);
        bad.rotation = UnitQuaternion::new_unchecked(Quaternion::new(2.0, 0.0, 0.0, 0.0));
        let m = message(Keyframes::new(vec![key(0.0), bad]));
        assert!(m.contains("key 1") && m.contains("unit quaternion"), "{m}");
    }
}
