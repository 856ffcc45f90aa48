//! Rigid motion of a body: its pose (the map from the body as generated to the world) and
//! how it moves over one step, and the path of a particle seen from the moving body.
//!
//! A body's grid never moves: it stays in the frame the body was generated in, and a
//! [`Pose`] maps that frame to the world, `X = R x + T`. Over one step a moving body
//! follows a [`StepMotion`]: one point of the body (the pivot) moves at a constant
//! velocity and the body turns at a constant angular velocity about it (a screw motion).
//! That is exact for a body with a constant linear and angular velocity; a body on any
//! other path is given the screw motion between its poses at the step's two ends, exact
//! at both ends and of second order in between.
//!
//! A particle that moves in a straight line in the world follows a curve in the frame of
//! a rotating body ([`RelativePath`]); the modes walk it as straight chords, as many as
//! [`RelativePath::pieces`] proves enough for a stated tolerance.

use sdf_grid::math::na::{Matrix3, UnitQuaternion};
use sdf_grid::math::{Point, Real, Vector};

use crate::error::{CollideError, Result};

/// A rigid map from a body's own frame (its grid's) to the world: `X = rotation * x +
/// translation`, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The rotation, a unit quaternion.
    pub rotation: UnitQuaternion<Real>,
    /// The translation, metres (world).
    pub translation: Vector,
}

impl Default for Pose {
    fn default() -> Self {
        Self::identity()
    }
}

impl Pose {
    /// The body as generated.
    pub fn identity() -> Self {
        Self {
            rotation: UnitQuaternion::identity(),
            translation: Vector::zeros(),
        }
    }

    /// The pose `X = rotation * x + translation`.
    pub fn new(rotation: UnitQuaternion<Real>, translation: Vector) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// The world position of the body point `x`, metres.
    #[inline]
    pub fn to_world(self, x: &Point) -> Point {
        self.rotation * x + self.translation
    }

    /// The body point at world position `x`, metres.
    #[inline]
    pub fn to_body(self, x: &Point) -> Point {
        self.rotation.inverse_transform_point(&(x - self.translation))
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.rotation
            .coords
            .iter()
            .chain(self.translation.iter())
            .all(|c| c.is_finite())
    }
}

/// The rotation by `|theta|` radians about `theta / |theta|` (identity for zero).
#[inline]
pub fn rotation_vector(theta: &Vector) -> UnitQuaternion<Real> {
    UnitQuaternion::from_scaled_axis(*theta)
}

/// How a body moves over one step: starting at `start`, the body point `pivot` moves at
/// `linear_velocity` and the body turns at `angular_velocity` about it (world frame, m/s
/// and rad/s, constant over the step).
///
/// At `s` seconds into the step the pose is `R(s) = Rot(angular_velocity s) R0` with the
/// pivot at `R0 pivot + T0 + linear_velocity s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepMotion {
    start: Pose,
    pivot: Point,
    pivot_start: Point,
    linear_velocity: Vector,
    angular_velocity: Vector,
    // Derived once, because every particle of a pass maps its path with them: the start
    // rotation's inverse as a matrix, and the rotation's unit axis and speed (rad/s).
    start_inverse: Matrix3<Real>,
    axis: Vector,
    angular_speed: Real,
}

impl StepMotion {
    /// The motion from `start`, with the body point `pivot` (body frame, metres) moving at
    /// `linear_velocity` (m/s) and the body turning at `angular_velocity` (axis times rad/s)
    /// about it, both in the world frame.
    ///
    /// # Errors
    /// [`CollideError::InvalidMotion`] when a value is not finite or the rotation is not a
    /// unit quaternion to 1e-9.
    pub fn new(start: Pose, pivot: Point, linear_velocity: Vector, angular_velocity: Vector) -> Result<Self> {
        let finite = start.is_finite()
            && pivot
                .iter()
                .chain(linear_velocity.iter())
                .chain(angular_velocity.iter())
                .all(|c| c.is_finite());
        if !finite {
            return Err(CollideError::InvalidMotion(
                "a pose or velocity that is not finite".into(),
            ));
        }
        let norm = start.rotation.coords.norm();
        if (norm - 1.0).abs() > 1e-9 {
            return Err(CollideError::InvalidMotion(format!(
                "the rotation quaternion has norm {norm}, not 1"
            )));
        }
        let angular_speed = angular_velocity.norm();
        let axis = if angular_speed > 0.0 {
            angular_velocity / angular_speed
        } else {
            Vector::zeros()
        };
        Ok(Self {
            start,
            pivot,
            pivot_start: start.to_world(&pivot),
            linear_velocity,
            angular_velocity,
            start_inverse: start.rotation.inverse().to_rotation_matrix().into_inner(),
            axis,
            angular_speed,
        })
    }

    /// The screw motion that carries the body from `start` to `end` in `dt` seconds, about
    /// the body point `pivot`: the pivot moves on the straight line between its two world
    /// positions, and the body turns by the shorter rotation between the two orientations
    /// (at most half a turn a step).
    ///
    /// # Errors
    /// [`CollideError::InvalidTimeStep`] for a `dt` that is not positive and finite, and
    /// [`CollideError::InvalidMotion`] for a pose that is not finite.
    pub fn between(start: Pose, end: Pose, pivot: Point, dt: Real) -> Result<Self> {
        crate::body::validate_time_step(dt)?;
        if !end.is_finite() {
            return Err(CollideError::InvalidMotion(
                "an end pose that is not finite".into(),
            ));
        }
        let linear = (end.to_world(&pivot) - start.to_world(&pivot)) / dt;
        let turn = end.rotation * start.rotation.inverse();
        Self::new(start, pivot, linear, turn.scaled_axis() / dt)
    }

    /// The pose at the step's start.
    pub fn start(&self) -> &Pose {
        &self.start
    }

    /// The body point whose world position moves in a straight line, metres (body frame).
    pub fn pivot(&self) -> Point {
        self.pivot
    }

    /// The velocity of the pivot, m/s (world).
    pub fn linear_velocity(&self) -> Vector {
        self.linear_velocity
    }

    /// The angular velocity, axis times rad/s (world).
    pub fn angular_velocity(&self) -> Vector {
        self.angular_velocity
    }

    /// Whether the body turns during the step. A body that only translates sees every
    /// particle's path as a straight line in its frame.
    #[inline]
    pub fn is_rotating(&self) -> bool {
        self.angular_speed > 0.0
    }

    /// The world vector `u` turned back by the rotation of the first `s` seconds:
    /// `Rot(-angular_velocity s) u`, by Rodrigues' formula about the unit axis.
    #[inline]
    fn unturn(&self, u: &Vector, s: Real) -> Vector {
        if self.angular_speed == 0.0 || s == 0.0 {
            *u
        } else {
            self.turn_back(u, s)
        }
    }

    // Out of line: the pass's cull inlines `unturn` at the step's start, where it is the
    // identity, and should not carry the trigonometry with it.
    #[inline(never)]
    fn turn_back(&self, u: &Vector, s: Real) -> Vector {
        self.rotate(u, Turn::by(-self.angular_speed * s))
    }

    /// `u` rotated by `turn` about the unit axis, by Rodrigues' formula.
    #[inline]
    fn rotate(&self, u: &Vector, turn: Turn) -> Vector {
        let n = &self.axis;
        u * turn.cos + n.cross(u) * turn.sin + n * (n.dot(u) * (1.0 - turn.cos))
    }

    /// The body-frame image of the world vector `u` relative to the pivot at `s` seconds
    /// into the step: `R(s)^T u`.
    #[inline]
    fn body_vector(&self, u: &Vector, s: Real) -> Vector {
        self.start_inverse * self.unturn(u, s)
    }

    /// The body point (body frame, metres) at world position `x` at `s` seconds into the
    /// step: `R(s)^T (x - pivot(s)) + pivot`, the map [`StepMotion::pose_at`] gives
    /// without building the pose.
    #[inline]
    pub fn body_point_at(&self, x: &Point, s: Real) -> Point {
        Point::from(self.body_vector(&(x - self.pivot_at(s)), s) + self.pivot.coords)
    }

    /// The world position of the pivot at `s` seconds into the step, metres.
    #[inline]
    pub fn pivot_at(&self, s: Real) -> Point {
        self.pivot_start + self.linear_velocity * s
    }

    /// The rotation at `s` seconds into the step.
    #[inline]
    pub fn rotation_at(&self, s: Real) -> UnitQuaternion<Real> {
        if self.is_rotating() {
            rotation_vector(&(self.angular_velocity * s)) * self.start.rotation
        } else {
            self.start.rotation
        }
    }

    /// The pose at `s` seconds into the step.
    pub fn pose_at(&self, s: Real) -> Pose {
        let rotation = self.rotation_at(s);
        let translation = self.pivot_at(s) - rotation * self.pivot;
        Pose {
            rotation,
            translation,
        }
    }

    /// The velocity of the body's material point at world position `x` at `s` seconds
    /// into the step, m/s: `V + w x (x - pivot(s))`.
    #[inline]
    pub fn point_velocity(&self, x: &Point, s: Real) -> Vector {
        self.linear_velocity + self.angular_velocity.cross(&(x - self.pivot_at(s)))
    }
}

/// A body's pose as a function of time: the map from the body as generated to the world
/// at `t` seconds of scene time.
pub trait Trajectory: Send + Sync + std::fmt::Debug {
    /// The pose at `t` seconds.
    fn pose_at(&self, t: Real) -> Pose;

    /// The body point (body frame, metres) about which a step's screw motion is taken.
    fn pivot(&self) -> Point;

    /// The motion over the step from `t` to `t + dt` seconds. The provided method is the
    /// screw motion between the poses at the two ends ([`StepMotion::between`]); a
    /// trajectory that is itself a screw motion returns it exactly.
    ///
    /// # Errors
    /// [`CollideError::InvalidTimeStep`] or [`CollideError::InvalidMotion`] as
    /// [`StepMotion::between`].
    fn step_motion(&self, t: Real, dt: Real) -> Result<StepMotion> {
        StepMotion::between(self.pose_at(t), self.pose_at(t + dt), self.pivot(), dt)
    }

    /// The pivot's velocity (m/s) and the angular velocity (axis times rad/s), world
    /// frame, at `t` seconds. The provided method differentiates the pose numerically
    /// over a microsecond about `t`; a trajectory that knows its velocity returns it.
    fn velocity_at(&self, t: Real) -> (Vector, Vector) {
        let d = 1e-6;
        match StepMotion::between(
            self.pose_at(t - 0.5 * d),
            self.pose_at(t + 0.5 * d),
            self.pivot(),
            d,
        ) {
            Ok(m) => (m.linear_velocity(), m.angular_velocity()),
            Err(_) => (Vector::zeros(), Vector::zeros()),
        }
    }
}

/// Angles up to which [`small_sin_cos`] sums the series, radians.
const SERIES_ANGLE: Real = 0.8;

/// `1 / (k (k + 1))` for the sine's series, `k = 2, 4, .., 16`.
const SIN_RATIOS: [Real; 8] = [
    1.0 / 6.0,
    1.0 / 20.0,
    1.0 / 42.0,
    1.0 / 72.0,
    1.0 / 110.0,
    1.0 / 156.0,
    1.0 / 210.0,
    1.0 / 272.0,
];

/// `1 / (k (k + 1))` for the cosine's series, `k = 1, 3, .., 15`.
const COS_RATIOS: [Real; 8] = [
    1.0 / 2.0,
    1.0 / 12.0,
    1.0 / 30.0,
    1.0 / 56.0,
    1.0 / 90.0,
    1.0 / 132.0,
    1.0 / 182.0,
    1.0 / 240.0,
];

/// `(sin x, cos x)` for `x` in radians. Where `|x| <= 0.8` by their Taylor series through
/// `x^17` and `x^16`, whose first omitted terms are below 2e-18 of the values there (so
/// the result is the library's to a few units in the last place); elsewhere by the
/// library. The turns within one step are small, and the series costs a fraction of the
/// library's argument reduction and call.
#[inline]
fn small_sin_cos(x: Real) -> (Real, Real) {
    if x.abs() > SERIES_ANGLE {
        return x.sin_cos();
    }
    let x2 = x * x;
    // Below 0.02 rad (a chord's turn, mostly) the series through `x^7` and `x^8` leave
    // out under 1e-20 of the values.
    let (sin, cos) = if x.abs() <= 0.02 {
        (horner::<4>(x2, &SIN_RATIOS), horner::<4>(x2, &COS_RATIOS))
    } else {
        (horner::<8>(x2, &SIN_RATIOS), horner::<8>(x2, &COS_RATIOS))
    };
    (x * sin, cos)
}

/// `1 - x2 r_0 (1 - x2 r_1 (1 - ...))` over the first `N` ratios: the series whose
/// successive terms have the ratios `-x2 r_k`, by Horner's rule (a fixed count, which
/// the compiler unrolls).
#[inline(always)]
fn horner<const N: usize>(x2: Real, ratios: &[Real; 8]) -> Real {
    let mut sum = 1.0;
    for k in (0..N).rev() {
        sum = 1.0 - x2 * ratios[k] * sum;
    }
    sum
}

/// A turn about a [`StepMotion`]'s axis, kept as its sine and cosine: a walk along a
/// [`RelativePath`] steps its turn by angle addition where each point would cost a sine
/// and a cosine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turn {
    sin: Real,
    cos: Real,
}

impl Turn {
    /// No turn.
    pub const IDENTITY: Turn = Turn { sin: 0.0, cos: 1.0 };

    /// The turn by `angle` radians (right-handed about the axis).
    #[inline]
    pub fn by(angle: Real) -> Self {
        let (sin, cos) = small_sin_cos(angle);
        Self { sin, cos }
    }

    /// This turn followed by `other`: the turn by the sum of their angles, to rounding.
    #[inline]
    #[must_use]
    pub fn then(self, other: Turn) -> Self {
        Self {
            sin: self.sin * other.cos + self.cos * other.sin,
            cos: self.cos * other.cos - self.sin * other.sin,
        }
    }

    /// The opposite turn.
    #[inline]
    #[must_use]
    pub fn inverse(self) -> Self {
        Self {
            sin: -self.sin,
            cos: self.cos,
        }
    }
}

/// A particle's straight world path, from `start` (world, metres) at `time` seconds into
/// the step with `velocity` (m/s), for `duration` seconds, seen from the frame of a body
/// moving by `motion`.
///
/// In the body's frame the path is `q(s) = R(time + s)^T (d + r s) + pivot`, with
/// `d = start - pivot(time)` and `r = velocity - linear_velocity`: a straight line when
/// the body does not turn, a curve when it does.
#[derive(Clone, Copy, Debug)]
pub struct RelativePath<'m> {
    motion: &'m StepMotion,
    time: Real,
    duration: Real,
    offset: Vector,
    relative_velocity: Vector,
}

impl<'m> RelativePath<'m> {
    /// The path of a particle at `start` with `velocity` from `time` seconds into the step,
    /// for `duration` seconds.
    #[inline]
    pub fn new(motion: &'m StepMotion, start: &Point, velocity: &Vector, time: Real, duration: Real) -> Self {
        Self {
            motion,
            time,
            duration,
            offset: start - motion.pivot_at(time),
            relative_velocity: velocity - motion.linear_velocity,
        }
    }

    /// Seconds the path lasts.
    pub fn duration(&self) -> Real {
        self.duration
    }

    /// The body-frame point at `s` seconds along the path, metres.
    #[inline]
    pub fn at(&self, s: Real) -> Point {
        let u = self.offset + self.relative_velocity * s;
        Point::from(self.motion.body_vector(&u, self.time + s) + self.motion.pivot.coords)
    }

    /// The path's velocity in the body's frame at `s` seconds along it, m/s:
    /// `R^T (r - w x (d + r s))`.
    #[inline]
    pub fn velocity_at(&self, s: Real) -> Vector {
        let u = self.offset + self.relative_velocity * s;
        let m = self.motion;
        m.body_vector(
            &(self.relative_velocity - m.angular_velocity.cross(&u)),
            self.time + s,
        )
    }

    /// The turn that takes world vectors at `s` seconds along the path back to the step's
    /// start: by `-|w| (time + s)` radians.
    #[inline]
    pub fn turn_at(&self, s: Real) -> Turn {
        Turn::by(-self.motion.angular_speed * (self.time + s))
    }

    /// The turn of [`RelativePath::turn_at`] over `span` seconds: `turn_at(s + span)` is
    /// `turn_at(s).then(turn_over(span))` to rounding.
    #[inline]
    pub fn turn_over(&self, span: Real) -> Turn {
        Turn::by(-self.motion.angular_speed * span)
    }

    /// [`RelativePath::at`], given `turn = turn_at(s)` (or the same turn to rounding).
    #[inline]
    pub fn at_turned(&self, s: Real, turn: Turn) -> Point {
        let m = self.motion;
        let u = self.offset + self.relative_velocity * s;
        Point::from(m.start_inverse * m.rotate(&u, turn) + m.pivot.coords)
    }

    /// [`RelativePath::at`] and [`RelativePath::velocity_at`] together, given
    /// `turn = turn_at(s)` (or the same turn to rounding).
    #[inline]
    pub fn at_with_velocity_turned(&self, s: Real, turn: Turn) -> (Point, Vector) {
        let m = self.motion;
        let u = self.offset + self.relative_velocity * s;
        let w = self.relative_velocity - m.angular_velocity.cross(&u);
        (
            Point::from(m.start_inverse * m.rotate(&u, turn) + m.pivot.coords),
            m.start_inverse * m.rotate(&w, turn),
        )
    }

    /// The world position, `s` seconds along the path, of the body point `q` (body frame,
    /// metres) and the world image of the body-frame vector `n`, given `turn = turn_at(s)`:
    /// the maps of [`StepMotion::pose_at`] at `time + s` without building the pose.
    #[inline]
    pub fn to_world_turned(&self, s: Real, turn: Turn, q: &Point, n: &Vector) -> (Point, Vector) {
        let m = self.motion;
        let back = turn.inverse();
        let a = m.rotate(&m.start_inverse.tr_mul(&(q - m.pivot)), back);
        let b = m.rotate(&m.start_inverse.tr_mul(n), back);
        (m.pivot_at(self.time + s) + a, b)
    }

    /// The body-frame velocity of a body that does not turn, m/s: the path is then the
    /// straight line `at(0) + s * straight_velocity()`.
    #[inline]
    pub fn straight_velocity(&self) -> Vector {
        self.motion.start_inverse * self.relative_velocity
    }

    /// A bound on the path's length in the body's frame, metres:
    /// `duration (|r| + |w| (|d| + |r| duration))`, since its speed there is
    /// `|r - w x (d + r s)|`.
    pub fn length_bound(&self) -> Real {
        let r = self.relative_velocity.norm();
        let w = self.motion.angular_speed;
        self.duration * (r + w * (self.offset.norm() + r * self.duration))
    }

    /// A bound on the path's speed in the body's frame over its duration, m/s:
    /// `|r - w x d| + |w x r| duration`, since the speed at `s` is
    /// `|r - w x d - s w x r|`. Exact at the start (up to a relative 1e-12 added for
    /// rounding), where the bound of [`RelativePath::length_bound`] adds the speeds'
    /// magnitudes.
    pub fn speed_bound(&self) -> Real {
        self.bounds().0
    }

    /// Whether `clearance` (metres) exceeds [`RelativePath::length_bound`], decided
    /// without square roots: with `a = duration (1 + |w| duration)` and
    /// `b = |w| duration` the bound is `a |r| + b |d|`, and `c > a |r| + b |d|` holds
    /// exactly when `c^2 > b^2 |d|^2` and `c^2 + b^2 |d|^2 - a^2 |r|^2` is positive with a
    /// square above `4 c^2 b^2 |d|^2`. False for a clearance that is not positive, and
    /// where the squares overflow.
    #[inline]
    pub fn shorter_than(&self, clearance: Real) -> bool {
        if clearance.is_nan() || clearance <= 0.0 {
            return false;
        }
        let w = self.motion.angular_speed;
        let b = w * self.duration;
        let a = self.duration + b * self.duration;
        let aa = a * a * self.relative_velocity.norm_squared();
        let bb = b * b * self.offset.norm_squared();
        let cc = clearance * clearance;
        let l = cc + bb - aa;
        cc > bb && l > 0.0 && l * l > 4.0 * cc * bb
    }

    /// An upper bound on the square of [`RelativePath::length_bound`] without square
    /// roots, m^2: `(a^2 + b^2)(|r|^2 + |d|^2)` with `a = duration (1 + |w| duration)`
    /// and `b = |w| duration` (Cauchy-Schwarz on `a |r| + b |d|`). For a body that does
    /// not turn it is the square itself, `duration^2 |r|^2`.
    #[inline]
    pub fn length_bound_squared_upper(&self) -> Real {
        let r2 = self.relative_velocity.norm_squared();
        let w = self.motion.angular_speed;
        if w == 0.0 {
            return self.duration * self.duration * r2;
        }
        let b = w * self.duration;
        let a = self.duration + b * self.duration;
        (a * a + b * b) * (r2 + self.offset.norm_squared())
    }

    /// A bound on the path's curvature term `|q''|`, m/s^2:
    /// `|w x (w x d) - 2 w x r| + |w| |w x r| duration`, from
    /// `q'' = R^T (w x (w x u) - 2 w x r)` with `u = d + r s`. Exact at the start (up to
    /// a relative 1e-12 added for rounding): only the motion across the axis bends the
    /// path.
    pub fn acceleration_bound(&self) -> Real {
        self.bounds().1
    }

    /// [`RelativePath::speed_bound`] (m/s) and [`RelativePath::acceleration_bound`]
    /// (m/s^2) together, sharing their cross products.
    #[inline]
    pub fn bounds(&self) -> (Real, Real) {
        let w = &self.motion.angular_velocity;
        let r = &self.relative_velocity;
        let across = w.cross(r);
        let turning = w.cross(&self.offset);
        let across_norm = across.norm();
        let speed = (r - turning).norm() + across_norm * self.duration;
        let acceleration = (w.cross(&turning) - across * 2.0).norm()
            + self.motion.angular_speed * across_norm * self.duration;
        // A relative 1e-12 for rounding.
        (speed * (1.0 + 1e-12), acceleration * (1.0 + 1e-12))
    }

    /// The number of equal pieces whose chords stay within `tolerance` metres of the path:
    /// a chord over `delta` seconds deviates from the curve by at most
    /// `acceleration_bound() delta^2 / 8`. 1 for a body that does not turn.
    ///
    /// # Panics
    /// When `tolerance` is not positive: a broken invariant of the caller.
    pub fn pieces(&self, tolerance: Real) -> usize {
        self.pieces_under(self.acceleration_bound(), tolerance)
    }

    /// [`RelativePath::pieces`] given the path's [`RelativePath::acceleration_bound`] `a`
    /// (m/s^2), or any larger bound.
    ///
    /// # Panics
    /// As [`RelativePath::pieces`].
    pub fn pieces_under(&self, a: Real, tolerance: Real) -> usize {
        assert!(
            tolerance > 0.0,
            "chord tolerance must be positive, got {tolerance}"
        );
        if a == 0.0 {
            return 1;
        }
        let n = self.duration * (a / (8.0 * tolerance)).sqrt();
        // Saturates: a path needing more pieces than that cannot be walked at all.
        (n.ceil() as usize).max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    fn random_vector(rng: &mut impl Rng, scale: Real) -> Vector {
        Vector::new(
            rng.random_range(-scale..scale),
            rng.random_range(-scale..scale),
            rng.random_range(-scale..scale),
        )
    }

    /// A motion from a random start pose, pivot and linear velocity, drawn in that order,
    /// with the angular velocity `angular` draws last.
    fn random_motion<R: Rng>(rng: &mut R, angular: impl FnOnce(&mut R) -> Vector) -> StepMotion {
        let start = Pose::new(rotation_vector(&random_vector(rng, 2.0)), random_vector(rng, 1.0));
        let pivot = Point::from(random_vector(rng, 1.0));
        let linear = random_vector(rng, 2.0);
        let angular = angular(rng);
        StepMotion::new(start, pivot, linear, angular).unwrap()
    }

    #[test]
    fn constant_motion_matches_its_formula() {
        // X(t) = c + V t + Rot(w t)(x - c).
        let c = Point::new(0.3, -0.2, 0.1);
        let vel = Vector::new(0.5, 0.0, -1.0);
        let w = Vector::new(0.0, 2.0, 1.0);
        let m = StepMotion::new(Pose::identity(), c, vel, w).unwrap();
        let x = Point::new(1.0, 2.0, 3.0);
        for t in [0.0, 0.1, 0.7, 3.0] {
            let expected = c + vel * t + rotation_vector(&(w * t)) * (x - c);
            assert!((m.pose_at(t).to_world(&x) - expected).norm() < 1e-12, "t = {t}");
        }
    }

    #[test]
    fn between_recovers_the_screw_motion() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let start = Pose::new(
                rotation_vector(&random_vector(&mut rng, 2.0)),
                random_vector(&mut rng, 1.0),
            );
            let pivot = Point::from(random_vector(&mut rng, 1.0));
            let w = random_vector(&mut rng, 1.0);
            let m = StepMotion::new(start, pivot, random_vector(&mut rng, 3.0), w).unwrap();
            let dt = 0.5;
            let again = StepMotion::between(start, m.pose_at(dt), pivot, dt).unwrap();
            assert!((again.angular_velocity() - w).norm() < 1e-9);
            let x = Point::from(random_vector(&mut rng, 1.0));
            for s in [0.0, 0.2, 0.5] {
                assert!((again.pose_at(s).to_world(&x) - m.pose_at(s).to_world(&x)).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn series_sine_and_cosine_match_the_library() {
        let mut worst: Real = 0.0;
        for k in -4000..=4000 {
            // Dense about the switch at 0.02 rad as well.
            let x = 0.9 * k as Real / 4000.0
                + if k % 2 == 0 {
                    0.0
                } else {
                    0.02 * k as Real / 4000.0
                };
            let (s, c) = small_sin_cos(x);
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        }
        assert!(worst <= 4.0 * Real::EPSILON, "{worst}");
        assert_eq!(small_sin_cos(0.0), (0.0, 1.0));
        assert_eq!(small_sin_cos(2.0), 2.0_f64.sin_cos());
    }

    #[test]
    fn relative_path_is_the_body_frame_image_of_the_world_path() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..200 {
            let m = random_motion(&mut rng, |rng| random_vector(rng, 5.0));
            let p = Point::from(random_vector(&mut rng, 1.0));
            let v = random_vector(&mut rng, 3.0);
            let t0 = rng.random_range(0.0..0.05);
            let path = RelativePath::new(&m, &p, &v, t0, 0.1);
            for s in [0.0, 0.03, 0.1] {
                let pose = m.pose_at(t0 + s);
                let q = pose.to_body(&(p + v * s));
                assert!((path.at(s) - q).norm() < 1e-12);
                // The shortcuts a walk maps its contacts with.
                assert!((m.body_point_at(&(p + v * s), t0 + s) - q).norm() < 1e-12);
                let n = random_vector(&mut rng, 1.0);
                let turn = path.turn_at(s);
                let (x, world_n) = path.to_world_turned(s, turn, &q, &n);
                assert!((x - pose.to_world(&q)).norm() < 1e-12);
                assert!((world_n - pose.rotation * n).norm() < 1e-12);
                // A turn stepped by angle addition, and the evaluations that take it.
                let stepped = path.turn_at(0.0).then(path.turn_over(s));
                assert!((stepped.sin - turn.sin).abs() < 1e-15 && (stepped.cos - turn.cos).abs() < 1e-15);
                assert_eq!(path.at_turned(s, turn), path.at(s));
                assert_eq!(
                    path.at_with_velocity_turned(s, turn),
                    (path.at(s), path.velocity_at(s))
                );
                assert_eq!(turn.then(turn.inverse()).sin.abs(), 0.0);
            }
        }
    }

    #[test]
    fn chords_stay_within_the_tolerance_and_the_length_bound_holds() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        for _ in 0..300 {
            let m = random_motion(&mut rng, |rng| random_vector(rng, 10.0));
            let p = Point::from(random_vector(&mut rng, 1.0));
            let v = random_vector(&mut rng, 4.0);
            let dt = rng.random_range(0.001..0.2);
            let path = RelativePath::new(&m, &p, &v, 0.0, dt);
            let tol = 1e-4;
            let n = path.pieces(tol);
            let mut worst: Real = 0.0;
            let mut length = 0.0;
            for k in 0..n {
                let (s0, s1) = (dt * k as Real / n as Real, dt * (k + 1) as Real / n as Real);
                let (a, b) = (path.at(s0), path.at(s1));
                for j in 1..16 {
                    let f = j as Real / 16.0;
                    let on_curve = path.at(s0 + f * (s1 - s0));
                    worst = worst.max((on_curve - (a + (b - a) * f)).norm());
                    length += (on_curve - path.at(s0 + (f - 1.0 / 16.0) * (s1 - s0))).norm();
                }
                length += (b - path.at(s0 + 15.0 / 16.0 * (s1 - s0))).norm();
            }
            assert!(worst <= tol * (1.0 + 1e-9), "{worst} with {n} pieces");
            assert!(length <= path.length_bound() * (1.0 + 1e-9) + 1e-15);
        }
    }

    #[test]
    fn path_velocity_and_squared_bound() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        for _ in 0..300 {
            let rotating = rng.random_bool(0.8);
            let w = if rotating {
                random_vector(&mut rng, 8.0)
            } else {
                Vector::zeros()
            };
            let m = random_motion(&mut rng, |_| w);
            let p = Point::from(random_vector(&mut rng, 1.0));
            let v = random_vector(&mut rng, 4.0);
            let (t0, dt) = (rng.random_range(0.0..0.05), rng.random_range(0.001..0.2));
            let path = RelativePath::new(&m, &p, &v, t0, dt);
            let e = 1e-6;
            for s in [e, 0.5 * dt, dt - e] {
                let numeric = (path.at(s + e) - path.at(s - e)) / (2.0 * e);
                let exact = path.velocity_at(s);
                assert!(
                    (numeric - exact).norm() <= 1e-6 * (1.0 + exact.norm()),
                    "{numeric} vs {exact}"
                );
                assert!(exact.norm() <= path.speed_bound() * (1.0 + 1e-12));
                let c = 1e-4;
                let curvature = (path.at(s + c) - path.at(s) * 2.0 + path.at(s - c).coords) / (c * c);
                let a = path.acceleration_bound();
                assert!(
                    curvature.norm() <= a * (1.0 + 1e-3) + 1e-3,
                    "{} above {a}",
                    curvature.norm()
                );
            }
            let l = path.length_bound();
            for f in [0.5, 0.99, 1.01, 2.0] {
                assert_eq!(path.shorter_than(f * l), f > 1.0, "{f} times {l}");
            }
            let upper = path.length_bound_squared_upper();
            assert!(upper >= l * l * (1.0 - 1e-12), "{upper} below {}", l * l);
            if !rotating {
                assert!((upper - l * l).abs() <= 1e-12 * upper);
            }
        }
    }

    #[test]
    fn a_half_turn_a_step_is_found_the_short_way() {
        let start = Pose::identity();
        let end = Pose::new(rotation_vector(&(Vector::z() * (0.9 * PI))), Vector::zeros());
        let m = StepMotion::between(start, end, Point::origin(), 1.0).unwrap();
        assert!((m.angular_velocity() - Vector::z() * (0.9 * PI)).norm() < 1e-12);
    }

    #[test]
    fn refuses_bad_motion() {
        let bad = Vector::new(Real::NAN, 0.0, 0.0);
        assert!(StepMotion::new(Pose::identity(), Point::origin(), bad, Vector::zeros()).is_err());
        let q = UnitQuaternion::new_unchecked(sdf_grid::math::na::Quaternion::new(2.0, 0.0, 0.0, 0.0));
        assert!(
            StepMotion::new(
                Pose::new(q, Vector::zeros()),
                Point::origin(),
                Vector::zeros(),
                Vector::zeros()
            )
            .is_err()
        );
        assert!(StepMotion::between(Pose::identity(), Pose::identity(), Point::origin(), 0.0).is_err());
    }
}
