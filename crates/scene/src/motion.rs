//! A body's prescribed motion as written in `BODY.json` and scene files, turned into a
//! `collide_core` [`Trajectory`], and the check that a scene's moving body stays in the
//! scene's domain.
//!
//! `"motion"` holds exactly one of three kinds (times in seconds of scene time, lengths
//! in metres, angles in radians, all in the world frame; axes need not be unit length):
//!
//! ```json
//! {"constant": {"linear_velocity": [0, 0.5, 0], "angular_velocity": [0, 0, 3.1], "center": [0, 0, 0]}}
//! {"oscillation": {"translation": {"amplitude": 0.05, "frequency": 2, "phase": 0, "axis": [1, 0, 0]},
//!                  "rotation": {"amplitude": 0.3, "frequency": 1, "axis": [0, 0, 1], "center": [0, 0.2, 0]}}}
//! {"keyframes": [{"time": 0, "position": [0, 0, 0]},
//!                {"time": 1, "position": [0.2, 0, 0], "rotation": {"axis": [0, 1, 0], "angle": 0.5}},
//!                {"time": 2, "position": [0.2, 0.1, 0], "rotation": {"quaternion": [1, 0, 0, 0]}}]}
//! ```
//!
//! * `constant` ([`collide_core::Constant`]): the body point `x` is at `c + V t + Rot(w t)(x -
//!   c)` at time `t` (`V` = `linear_velocity`, m/s; `w` = `angular_velocity`, axis times
//!   rad/s; `c` = `center`). Each field defaults to zeros.
//! * `oscillation` ([`collide_core::Oscillation`]): a `translation` of `amplitude sin(2 pi
//!   frequency t + phase)` metres along `axis`, and/or a `rotation` of as many radians about
//!   `axis` through `center` (default the origin). `frequency` is in Hz, above zero;
//!   `phase` defaults to 0, which puts the body at its generated pose at `t = 0`.
//! * `keyframes` ([`collide_core::Keyframes`]): at least one `{"time", "position",
//!   "rotation"}`, times strictly increasing; each is the body's pose then, `X = R x +
//!   position`, with `rotation` (default none) as `{"axis", "angle"}` or `{"quaternion": [w,
//!   x, y, z]}` (any non-zero length). The position follows a smooth cubic through the keys,
//!   the rotation turns at a constant rate from key to key (the shorter way); before the
//!   first key and after the last the body rests. The first key need not be the identity.
//!
//! Numbers that are not finite (JSON has no NaN; `1e999` is refused as out of range),
//! a frequency that is not above zero, an axis of zero length, a quaternion of zero
//! length and keys out of time order are refused with the file, line and field.

use std::sync::Arc;

use collide_core::math::na::Quaternion;
use collide_core::math::{Aabb, Point, Real, Vector};
use collide_core::{Constant, Keyframe, Keyframes, Oscillation, Sinusoid, Trajectory};

use crate::body::{Positive, Vec3};

/// A finite number.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "f64")]
pub struct Finite(pub Real);

impl TryFrom<f64> for Finite {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v.is_finite() {
            Ok(Self(v))
        } else {
            Err(format!("expected a finite number, got {v}"))
        }
    }
}

/// A direction: three finite numbers, not all zero (any length).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "[f64; 3]")]
pub struct Axis(pub [Real; 3]);

impl TryFrom<[f64; 3]> for Axis {
    type Error = String;
    fn try_from(v: [f64; 3]) -> Result<Self, String> {
        let norm = Vector::from(v).norm();
        if !v.iter().all(|c| c.is_finite()) {
            Err(format!("expected three finite numbers, got {v:?}"))
        } else if !(norm > 0.0 && norm.is_finite()) {
            Err(format!("an axis needs a non-zero length, got {v:?}"))
        } else {
            Ok(Self(v))
        }
    }
}

impl Axis {
    /// As a vector (its length as written).
    pub fn vector(&self) -> Vector {
        Vector::from(self.0)
    }
}

/// A quaternion `[w, x, y, z]`: four finite numbers, not all zero (any length; it is
/// normalised).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "[f64; 4]")]
pub struct QuaternionDesc(pub [Real; 4]);

impl TryFrom<[f64; 4]> for QuaternionDesc {
    type Error = String;
    fn try_from(v: [f64; 4]) -> Result<Self, String> {
        let norm = v.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !v.iter().all(|c| c.is_finite()) {
            Err(format!("expected four finite numbers [w, x, y, z], got {v:?}"))
        } else if !(norm > 0.0 && norm.is_finite()) {
            Err(format!(
                "a rotation quaternion needs a non-zero length, got {v:?}"
            ))
        } else {
            Ok(Self(v))
        }
    }
}

impl QuaternionDesc {
    /// As a quaternion `w + x i + y j + z k` (its length as written).
    pub fn quaternion(&self) -> Quaternion<Real> {
        let [w, x, y, z] = self.0;
        Quaternion::new(w, x, y, z)
    }
}

fn zeros() -> Vec3 {
    Vec3([0.0; 3])
}

fn no_phase() -> Finite {
    Finite(0.0)
}

/// A body's motion: exactly one of the three kinds. A record of three optional kinds
/// rather than a tagged enum, so that a fault inside one is reported at its own line.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionDesc {
    /// A constant linear and angular velocity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constant: Option<ConstantDesc>,
    /// A sinusoidal translation and/or rotation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oscillation: Option<OscillationDesc>,
    /// Poses at given times.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub keyframes: Option<Vec<KeyframeDesc>>,
}

/// `X(t) = center + linear_velocity t + Rot(angular_velocity t)(x - center)`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstantDesc {
    /// The centre's velocity, m/s.
    #[serde(default = "zeros")]
    pub linear_velocity: Vec3,
    /// Axis times rad/s.
    #[serde(default = "zeros")]
    pub angular_velocity: Vec3,
    /// The body point it turns about, metres.
    #[serde(default = "zeros")]
    pub center: Vec3,
}

/// A translation and/or a rotation, each a sinusoid; at least one.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillationDesc {
    /// `amplitude sin(2 pi frequency t + phase)` metres along `axis`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translation: Option<TranslationDesc>,
    /// `amplitude sin(2 pi frequency t + phase)` radians about `axis` through `center`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<RotationDesc>,
}

/// A sinusoidal translation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TranslationDesc {
    /// Metres.
    pub amplitude: Finite,
    /// Hz, above zero.
    pub frequency: Positive,
    /// Radians.
    #[serde(default = "no_phase")]
    pub phase: Finite,
    /// The direction it moves along.
    pub axis: Axis,
}

/// A sinusoidal rotation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationDesc {
    /// Radians.
    pub amplitude: Finite,
    /// Hz, above zero.
    pub frequency: Positive,
    /// Radians.
    #[serde(default = "no_phase")]
    pub phase: Finite,
    /// The axis it turns about.
    pub axis: Axis,
    /// A point of the axis, metres (body frame).
    #[serde(default = "zeros")]
    pub center: Vec3,
}

/// The body's pose at a time.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeDesc {
    /// Seconds.
    pub time: Finite,
    /// The translation, metres.
    pub position: Vec3,
    /// The rotation; none if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<KeyRotationDesc>,
}

/// A key's rotation: `axis` and `angle`, or `quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyRotationDesc {
    /// The axis of an axis-angle rotation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<Axis>,
    /// The angle of an axis-angle rotation, radians.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle: Option<Finite>,
    /// A quaternion `[w, x, y, z]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quaternion: Option<QuaternionDesc>,
}

/// A fault inside a motion: the field (a path below `motion`) and what is wrong.
pub type MotionFault = (String, String);

fn fault(field: impl Into<String>, message: impl Into<String>) -> MotionFault {
    (field.into(), message.into())
}

/// What `collide_core` refused, placed at `field`.
fn core(field: &str) -> impl Fn(collide_core::CollideError) -> MotionFault + '_ {
    move |e| fault(field, e.to_string())
}

impl MotionDesc {
    /// Builds the trajectory the description stands for.
    ///
    /// # Errors
    /// The field at fault, as a path below the motion (`keyframes[2].time`), and what is
    /// wrong: not exactly one kind, an oscillation with neither a translation nor a
    /// rotation, a key rotation that is neither `axis` with `angle` nor `quaternion`, keys
    /// out of time order, or a value `collide_core` refuses.
    pub fn trajectory(&self) -> Result<Arc<dyn Trajectory>, MotionFault> {
        let kinds: Vec<&str> = [
            ("constant", self.constant.is_some()),
            ("oscillation", self.oscillation.is_some()),
            ("keyframes", self.keyframes.is_some()),
        ]
        .iter()
        .filter_map(|(name, set)| set.then_some(*name))
        .collect();
        if kinds.len() != 1 {
            let found = if kinds.is_empty() {
                "none".to_string()
            } else {
                format!("`{}`", kinds.join("` and `"))
            };
            return Err(fault(
                "",
                format!("give exactly one of `constant`, `oscillation` or `keyframes`, found {found}"),
            ));
        }
        if let Some(c) = &self.constant {
            let m = Constant::new(
                c.linear_velocity.vector(),
                c.angular_velocity.vector(),
                c.center.point(),
            )
            .map_err(core("constant"))?;
            return Ok(Arc::new(m));
        }
        if let Some(o) = &self.oscillation {
            let translation = o
                .translation
                .map(|s| Sinusoid::new(s.amplitude.0, s.frequency.0, s.phase.0, s.axis.vector()))
                .transpose()
                .map_err(core("oscillation.translation"))?;
            let rotation = o
                .rotation
                .map(|s| Sinusoid::new(s.amplitude.0, s.frequency.0, s.phase.0, s.axis.vector()))
                .transpose()
                .map_err(core("oscillation.rotation"))?;
            if translation.is_none() && rotation.is_none() {
                return Err(fault("oscillation", "give a `translation`, a `rotation` or both"));
            }
            let center = o.rotation.map_or_else(Point::origin, |r| r.center.point());
            let m = Oscillation::new(translation, rotation, center).map_err(core("oscillation"))?;
            return Ok(Arc::new(m));
        }
        let keys = self.keyframes.as_deref().unwrap_or_default();
        if keys.is_empty() {
            return Err(fault("keyframes", "give at least one key"));
        }
        let mut built = Vec::with_capacity(keys.len());
        for (i, k) in keys.iter().enumerate() {
            let path = format!("keyframes[{i}]");
            if i > 0 && k.time.0 <= keys[i - 1].time.0 {
                return Err(fault(
                    format!("{path}.time"),
                    format!(
                        "{} s is not after the time of the key before it ({} s): keys must be in \
                         increasing time order",
                        k.time.0,
                        keys[i - 1].time.0
                    ),
                ));
            }
            let position = k.position.vector();
            let key = match k.rotation {
                None => Keyframe::with_axis_angle(k.time.0, position, Vector::z(), 0.0),
                Some(KeyRotationDesc {
                    axis: Some(axis),
                    angle: Some(angle),
                    quaternion: None,
                }) => Keyframe::with_axis_angle(k.time.0, position, axis.vector(), angle.0),
                Some(KeyRotationDesc {
                    axis: None,
                    angle: None,
                    quaternion: Some(q),
                }) => Keyframe::with_quaternion(k.time.0, position, q.quaternion()),
                Some(r) => {
                    let field = match (r.axis, r.angle, r.quaternion) {
                        (Some(_), None, None) => "angle",
                        (None, Some(_), None) => "axis",
                        (_, _, Some(_)) => "quaternion",
                        _ => "",
                    };
                    let field = format!(
                        "{path}.rotation{}{field}",
                        if field.is_empty() { "" } else { "." }
                    );
                    return Err(fault(
                        field,
                        "give `axis` and `angle`, or `quaternion`, but not both",
                    ));
                }
            }
            .map_err(core(&path))?;
            built.push(key);
        }
        let m = Keyframes::new(built).map_err(core("keyframes"))?;
        Ok(Arc::new(m))
    }

    /// The times at which the domain check looks at the body over a run of `duration`
    /// seconds: every hundredth of the run, or closer where the motion is faster (16 a
    /// period of an oscillation, one every 5 degrees of a constant turn, 16 between two
    /// keys), at most [`MAX_SAMPLES`] evenly spaced, plus every key in the run.
    pub fn sample_times(&self, duration: Real) -> Vec<Real> {
        let mut intervals: Real = 100.0;
        if let Some(c) = &self.constant {
            let turn = c.angular_velocity.vector().norm() * duration;
            intervals = intervals.max(turn / Real::to_radians(5.0));
        }
        if let Some(o) = &self.oscillation {
            let fastest = [
                o.translation.map(|s| s.frequency.0),
                o.rotation.map(|s| s.frequency.0),
            ]
            .into_iter()
            .flatten()
            .fold(0.0, Real::max);
            intervals = intervals.max(16.0 * fastest * duration);
        }
        let n = intervals.ceil().min(MAX_SAMPLES as Real) as usize;
        let mut times: Vec<Real> = (0..=n).map(|i| duration * i as Real / n as Real).collect();
        if let Some(keys) = &self.keyframes {
            for w in keys.windows(2) {
                let (a, b) = (w[0].time.0, w[1].time.0);
                times.extend((0..16).map(|j| a + (b - a) * j as Real / 16.0));
            }
            times.extend(keys.iter().map(|k| k.time.0));
            times.retain(|t| (0.0..=duration).contains(t));
        }
        times.sort_by(Real::total_cmp);
        times.dedup();
        times
    }
}

/// The most evenly spaced times the domain check samples a run at.
pub const MAX_SAMPLES: usize = 100_000;

/// Where a moving body first leaves the domain: the time, the side of the domain and how
/// far beyond it (metres) the body then reaches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exit {
    /// Seconds.
    pub time: Real,
    /// The axis (0, 1, 2 for x, y, z) of the side crossed.
    pub axis: usize,
    /// Whether it is the side at the domain's largest coordinate.
    pub high: bool,
    /// How far beyond that side the body reaches then, metres.
    pub beyond: Real,
}

/// The first of `times` at which `trajectory` carries the body `points` (metres, body
/// frame) more than `tolerance` metres further beyond a side of `domain` (world) than it
/// reaches at `t = 0`: a body inside the domain at the start must stay inside, and one
/// that starts reaching past a side (a wall that closes the domain) may reach no
/// further. `None` if it never does.
pub fn first_exit(
    points: &[Point],
    trajectory: &dyn Trajectory,
    times: &[Real],
    domain: &Aabb,
    tolerance: Real,
) -> Option<Exit> {
    // Per side (-x, +x, -y, +y, -z, +z): the most any point reaches beyond it.
    let reach = |t: Real| {
        let pose = trajectory.pose_at(t);
        let mut r = [Real::NEG_INFINITY; 6];
        for p in points {
            let x = pose.to_world(p);
            for a in 0..3 {
                r[2 * a] = r[2 * a].max(domain.min[a] - x[a]);
                r[2 * a + 1] = r[2 * a + 1].max(x[a] - domain.max[a]);
            }
        }
        r
    };
    let start = reach(0.0).map(|r| r.max(0.0));
    times.iter().find_map(|&t| {
        let r = reach(t);
        (0..6).find(|&s| r[s] > start[s] + tolerance).map(|s| Exit {
            time: t,
            axis: s / 2,
            high: s % 2 == 1,
            beyond: r[s],
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::parse_json;
    use rstest::rstest;
    use std::path::Path;

    fn parse(json: &str) -> crate::Result<MotionDesc> {
        parse_json(json, Path::new("motion.json"))
    }

    #[rstest]
    #[case::constant(r#"{"constant": {"linear_velocity": [1, 0, 0]}}"#, 1.0, [1.5, 0.0, 0.0])]
    #[case::turning(
        r#"{"constant": {"angular_velocity": [0, 0, 3.141592653589793], "center": [1, 0, 0]}}"#,
        1.0,
        [1.5, 0.0, 0.0]
    )]
    #[case::shake(
        r#"{"oscillation": {"translation": {"amplitude": 0.5, "frequency": 0.25, "axis": [0, 2, 0]}}}"#,
        1.0,
        [0.5, 0.5, 0.0]
    )]
    #[case::swing(
        r#"{"oscillation": {"rotation": {"amplitude": 1.5707963267948966, "frequency": 0.25, "phase": 0,
            "axis": [0, 0, 1], "center": [0, 0, 0]}}}"#,
        1.0,
        [0.0, 0.5, 0.0]
    )]
    #[case::keys(
        r#"{"keyframes": [{"time": 0, "position": [0, 0, 0]},
            {"time": 2, "position": [1, 0, 0], "rotation": {"axis": [0, 0, 5], "angle": 1.5707963267948966}}]}"#,
        3.0,
        [1.0, 0.5, 0.0]
    )]
    #[case::quaternion(
        r#"{"keyframes": [{"time": 0, "position": [0, 0, 1], "rotation": {"quaternion": [0, 0, 0, 2]}}]}"#,
        0.0,
        [-0.5, 0.0, 1.0]
    )]
    fn each_kind_moves_the_body(#[case] json: &str, #[case] t: Real, #[case] expected: [Real; 3]) {
        let m = parse(json).unwrap().trajectory().unwrap();
        let x = m.pose_at(t).to_world(&Point::new(0.5, 0.0, 0.0));
        assert!((x - Point::from(expected)).norm() < 1e-12, "{x:?}");
    }

    #[rstest]
    #[case::two_kinds(
        r#"{"constant": {}, "keyframes": [{"time": 0, "position": [0, 0, 0]}]}"#,
        "",
        "`constant` and `keyframes`"
    )]
    #[case::no_kind("{}", "", "found none")]
    #[case::empty_oscillation(r#"{"oscillation": {}}"#, "oscillation", "translation")]
    #[case::no_keys(r#"{"keyframes": []}"#, "keyframes", "at least one")]
    #[case::order(
        r#"{"keyframes": [{"time": 1, "position": [0, 0, 0]}, {"time": 1, "position": [1, 0, 0]}]}"#,
        "keyframes[1].time",
        "increasing time order"
    )]
    #[case::angle_missing(
        r#"{"keyframes": [{"time": 0, "position": [0, 0, 0], "rotation": {"axis": [1, 0, 0]}}]}"#,
        "keyframes[0].rotation.angle",
        "`axis` and `angle`"
    )]
    #[case::both_forms(
        r#"{"keyframes": [{"time": 0, "position": [0, 0, 0],
            "rotation": {"axis": [1, 0, 0], "angle": 1, "quaternion": [1, 0, 0, 0]}}]}"#,
        "keyframes[0].rotation.quaternion",
        "not both"
    )]
    fn faults_after_parsing_name_the_field(#[case] json: &str, #[case] field: &str, #[case] words: &str) {
        let (f, m) = parse(json).unwrap().trajectory().unwrap_err();
        assert_eq!(f, field);
        assert!(m.contains(words), "{m}");
    }

    /// A body description with `motion` on its own lines, starting at line 3.
    fn body_with(motion: &str) -> String {
        format!(
            "{{\"name\": \"paddle\",\n \"shape\": {{\"kind\": \"sphere\", \"center\": [0, 0, 0], \"radius\": 0.1}},\n \"motion\": {motion}\n}}"
        )
    }

    #[rstest]
    #[case::constant(r#"{"constant": {"linear_velocity": [0, 1, 0], "angular_velocity": [0, 0, 2]}}"#)]
    #[case::oscillation(
        r#"{"oscillation": {"translation": {"amplitude": 0.1, "frequency": 2, "axis": [1, 0, 0]},
         "rotation": {"amplitude": 0.2, "frequency": 0.5, "phase": 1, "axis": [0, 1, 0], "center": [0, 0, 0.1]}}}"#
    )]
    #[case::keyframes(
        r#"{"keyframes": [{"time": 0, "position": [0, 0, 0]},
         {"time": 0.5, "position": [0.1, 0, 0], "rotation": {"axis": [0, 1, 0], "angle": 0.3}},
         {"time": 1, "position": [0.1, 0, 0], "rotation": {"quaternion": [0.9, 0, 0.1, 0]}}]}"#
    )]
    fn each_kind_parses_in_a_body(#[case] motion: &str) {
        let desc = crate::body::parse_body(&body_with(motion), Path::new("BODY.json")).unwrap();
        let body = crate::body::build_body(desc, Path::new("."), Path::new("BODY.json")).unwrap();
        assert!(body.is_moving());
        let t = body.trajectory().unwrap().unwrap();
        assert!(t.pose_at(0.7).is_finite());
        assert!(body.wall().unwrap().trajectory.is_some());
    }

    #[rstest]
    #[case::zero_frequency(
        r#"{"oscillation": {"translation": {"amplitude": 0.1,
            "frequency": 0, "axis": [1, 0, 0]}}}"#,
        4,
        "motion.oscillation.translation.frequency",
        "> 0"
    )]
    #[case::negative_frequency(
        r#"{"oscillation": {"rotation": {"amplitude": 0.1, "axis": [1, 0, 0],
            "frequency": -3}}}"#,
        4,
        "motion.oscillation.rotation.frequency",
        "> 0"
    )]
    #[case::infinite_velocity(
        r#"{"constant": {
            "linear_velocity": [1e999, 0, 0]}}"#,
        4,
        "motion.constant.linear_velocity",
        "out of range"
    )]
    #[case::infinite_amplitude(
        r#"{"oscillation": {"translation": {"amplitude": -1e999, "frequency": 1, "axis": [1, 0, 0]}}}"#,
        3,
        "motion.oscillation.translation.amplitude",
        "out of range"
    )]
    #[case::zero_axis(
        r#"{"oscillation": {"rotation": {"amplitude": 0.1, "frequency": 1,
            "axis": [0, 0, 0]}}}"#,
        4,
        "motion.oscillation.rotation.axis",
        "non-zero length"
    )]
    #[case::key_order(
        r#"{"keyframes": [{"time": 0.5, "position": [0, 0, 0]},
            {"time": 0.25, "position": [0, 0, 0]}]}"#,
        4,
        "motion.keyframes[1].time",
        "increasing time order"
    )]
    #[case::key_axis(
        r#"{"keyframes": [{"time": 0, "position": [0, 0, 0]},
            {"time": 1, "position": [0, 0, 0], "rotation": {"axis": [0, 0, 0], "angle": 1}}]}"#,
        4,
        "motion.keyframes[1].rotation.axis",
        "non-zero length"
    )]
    #[case::zero_quaternion(
        r#"{"keyframes": [
            {"time": 0, "position": [0, 0, 0], "rotation": {"quaternion": [0, 0, 0, 0]}}]}"#,
        4,
        "motion.keyframes[0].rotation.quaternion",
        "non-zero length"
    )]
    #[case::half_axis_angle(
        r#"{"keyframes": [
            {"time": 0, "position": [0, 0, 0], "rotation": {"angle": 1}}]}"#,
        4,
        "motion.keyframes[0].rotation.axis",
        "`axis` and `angle`"
    )]
    #[case::two_kinds(
        r#"{"constant": {},
            "oscillation": {"translation": {"amplitude": 0.1, "frequency": 1, "axis": [1, 0, 0]}}}"#,
        3,
        "motion",
        "exactly one"
    )]
    #[case::unknown_kind(r#"{"spin": {}}"#, 3, "motion", "spin")]
    #[case::unknown_key(
        r#"{"constant": {"linear_velocity": [0, 1, 0],
            "speed": 3}}"#,
        4,
        "motion.constant",
        "speed"
    )]
    fn bad_motion_is_refused_at_its_line_and_field(
        #[case] motion: &str,
        #[case] line: usize,
        #[case] field: &str,
        #[case] words: &str,
    ) {
        let e = crate::body::parse_body(&body_with(motion), Path::new("BODY.json")).unwrap_err();
        let m = e.to_string();
        assert!(m.starts_with(&format!("BODY.json:{line}:")), "{m}");
        assert!(m.contains(&format!("field `{field}")) && m.contains(words), "{m}");
    }

    #[test]
    fn samples_cover_the_run_and_its_keys() {
        let m = parse(
            r#"{"keyframes": [{"time": -1, "position": [0, 0, 0]}, {"time": 0.123, "position": [1, 0, 0]},
                {"time": 9, "position": [1, 0, 0]}]}"#,
        )
        .unwrap();
        let t = m.sample_times(2.0);
        assert!(t.contains(&0.123) && t.contains(&0.0) && t.contains(&2.0));
        assert!(t.windows(2).all(|w| w[0] < w[1]) && t.iter().all(|t| (0.0..=2.0).contains(t)));
        let fast = parse(
            r#"{"oscillation": {"translation": {"amplitude": 1, "frequency": 50, "axis": [1, 0, 0]}}}"#,
        )
        .unwrap();
        assert_eq!(fast.sample_times(2.0).len(), 1601);
    }

    #[test]
    fn a_body_carried_out_of_the_domain_is_found_when_it_leaves() {
        let domain = Aabb::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0));
        let cube: Vec<Point> = (0..8)
            .map(|i| {
                Point::new(
                    (i & 1) as Real - 0.5,
                    ((i >> 1) & 1) as Real - 0.5,
                    ((i >> 2) & 1) as Real - 0.5,
                ) * 0.2
            })
            .collect();
        let m = parse(r#"{"constant": {"linear_velocity": [0, 1, 0]}}"#)
            .unwrap()
            .trajectory()
            .unwrap();
        let times: Vec<Real> = (0..=100).map(|i| i as Real * 0.01).collect();
        let exit = first_exit(&cube, &*m, &times, &domain, 0.005).unwrap();
        // The top at 0.1 + t passes 1 + 0.005 first at t = 0.91.
        assert!(
            (exit.time - 0.91).abs() < 1e-9 && exit.axis == 1 && exit.high,
            "{exit:?}"
        );
        assert!(first_exit(&cube, &*m, &times[..90], &domain, 0.005).is_none());
        // A body that starts reaching 0.5 m past the bottom may go on doing so, not further.
        let low: Vec<Point> = cube.iter().map(|p| p - Vector::new(0.0, 1.4, 0.0)).collect();
        let sink = parse(r#"{"constant": {"linear_velocity": [0, -1, 0]}}"#)
            .unwrap()
            .trajectory()
            .unwrap();
        assert!(first_exit(&low, &*m, &times[..50], &domain, 0.005).is_none());
        let e = first_exit(&low, &*sink, &times, &domain, 0.005).unwrap();
        assert!(e.axis == 1 && !e.high && e.time == 0.01, "{e:?}");
    }
}
