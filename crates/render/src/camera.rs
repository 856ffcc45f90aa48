//! The camera: what `--camera` says, and the perspective view it resolves to over a
//! scene's bounds.
//!
//! `--camera` takes `key=value` items separated by `:` (no character a shell treats
//! specially), vectors as three numbers separated by `,`:
//!
//! | key | value | default |
//! |---|---|---|
//! | `azimuth` | degrees about the world's `+y` axis, from `+z` towards `+x` | 30 |
//! | `elevation` | degrees above the horizontal plane, below 90 in size | 20 |
//! | `distance` | metres from the target to the eye | the nearest at which the bounds fill the view |
//! | `target` | the point looked at, metres (world) | the bounds' centre |
//! | `eye` | the eye, metres (world); instead of `azimuth`, `elevation` and `distance` | |
//! | `up` | the direction that is up in the image | `0,1,0` |
//! | `fov` | the vertical field of view, degrees, from 1 to 170 | 35 |
//!
//! So `azimuth=0:elevation=0` looks along `-z` with `x` to the right, and
//! `eye=2,1.5,2:target=0,0.3,0` looks from a given point. Whatever the items leave open
//! is framed: the target at the centre of the scene's bounds (its domain), the eye as
//! near as it can be with all eight corners of the bounds inside the image, plus a 4%
//! margin.

use std::str::FromStr;

use sdf_grid::math::{Aabb, Point, Real, Vector};

use crate::error::RenderError;

/// The default azimuth, degrees.
pub const DEFAULT_AZIMUTH: Real = 30.0;
/// The default elevation, degrees.
pub const DEFAULT_ELEVATION: Real = 20.0;
/// The default vertical field of view, degrees.
pub const DEFAULT_FOV: Real = 35.0;
/// The margin around framed bounds, as a fraction of the distance.
const MARGIN: Real = 1.04;

/// A camera as `--camera` describes it: every item optional, the rest framed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraSpec {
    /// Degrees about `+y`, from `+z` towards `+x`.
    pub azimuth: Option<Real>,
    /// Degrees above the horizontal.
    pub elevation: Option<Real>,
    /// Metres from the target to the eye.
    pub distance: Option<Real>,
    /// The point looked at, metres (world).
    pub target: Option<Point>,
    /// The eye, metres (world).
    pub eye: Option<Point>,
    /// Up in the image (world).
    pub up: Option<Vector>,
    /// Vertical field of view, degrees.
    pub fov: Option<Real>,
}

impl FromStr for CameraSpec {
    type Err = RenderError;

    /// Parses the `--camera` syntax of the module's documentation.
    ///
    /// # Errors
    /// [`RenderError::Invalid`] naming the camera and the item at fault: an unknown or
    /// repeated key, a number that does not parse or is out of range, a vector without
    /// three components, `eye` together with `azimuth`, `elevation` or `distance`, an eye
    /// at the target or an `up` along the line of sight.
    fn from_str(text: &str) -> Result<Self, RenderError> {
        let bad = |message: String| RenderError::Invalid {
            input: format!("camera `{text}`"),
            message,
        };
        let mut spec = CameraSpec::default();
        for item in text.split(':').map(str::trim).filter(|i| !i.is_empty()) {
            let (key, value) = item
                .split_once('=')
                .ok_or_else(|| bad(format!("`{item}` is not `key=value`")))?;
            let number = |v: &str| -> Result<Real, RenderError> {
                v.trim()
                    .parse::<Real>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| bad(format!("`{key}`: `{v}` is not a finite number")))
            };
            let vector = |v: &str| -> Result<Vector, RenderError> {
                let parts: Vec<&str> = v.split(',').collect();
                if parts.len() != 3 {
                    return Err(bad(format!("`{key}`: `{v}` is not three numbers `x,y,z`")));
                }
                Ok(Vector::new(
                    number(parts[0])?,
                    number(parts[1])?,
                    number(parts[2])?,
                ))
            };
            let repeated = || bad(format!("`{key}` is given twice"));
            match key.trim() {
                "azimuth" => set(&mut spec.azimuth, number(value)?, repeated)?,
                "elevation" => {
                    let e = number(value)?;
                    if e.abs() >= 90.0 {
                        return Err(bad(format!(
                            "`elevation`: {e} degrees; it must be below 90 in size (look from \
                             `eye=...` straight down)"
                        )));
                    }
                    set(&mut spec.elevation, e, repeated)?;
                }
                "distance" => {
                    let d = number(value)?;
                    if d <= 0.0 {
                        return Err(bad(format!("`distance`: {d} m; it must be positive")));
                    }
                    set(&mut spec.distance, d, repeated)?;
                }
                "fov" => {
                    let f = number(value)?;
                    if !(1.0..=170.0).contains(&f) {
                        return Err(bad(format!("`fov`: {f} degrees; it must be from 1 to 170")));
                    }
                    set(&mut spec.fov, f, repeated)?;
                }
                "target" => set(&mut spec.target, Point::from(vector(value)?), repeated)?,
                "eye" => set(&mut spec.eye, Point::from(vector(value)?), repeated)?,
                "up" => {
                    let u = vector(value)?;
                    if u.norm() == 0.0 {
                        return Err(bad("`up` is the zero vector".into()));
                    }
                    set(&mut spec.up, u, repeated)?;
                }
                other => {
                    return Err(bad(format!(
                        "unknown key `{other}` (expected azimuth, elevation, distance, target, eye, up or fov)"
                    )));
                }
            }
        }
        if spec.eye.is_some()
            && (spec.azimuth.is_some() || spec.elevation.is_some() || spec.distance.is_some())
        {
            return Err(bad(
                "`eye` places the camera itself: give it or azimuth, elevation and distance, not both".into(),
            ));
        }
        if let (Some(eye), Some(target)) = (spec.eye, spec.target)
            && (eye - target).norm() == 0.0
        {
            return Err(bad("`eye` and `target` are the same point".into()));
        }
        Ok(spec)
    }
}

fn set<T>(slot: &mut Option<T>, value: T, repeated: impl Fn() -> RenderError) -> Result<(), RenderError> {
    if slot.is_some() {
        return Err(repeated());
    }
    *slot = Some(value);
    Ok(())
}

/// A resolved perspective camera over an image of `width` x `height` pixels: pixel
/// `(0, 0)` is the top-left corner, `x` grows to the right and `y` downwards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The eye, metres (world).
    pub eye: Point,
    /// The point at the image's centre, metres (world).
    pub target: Point,
    /// Up in the image, a unit vector (world), square to the line of sight.
    pub up: Vector,
    /// The vertical field of view, degrees.
    pub fov: Real,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    right: Vector,
    forward: Vector,
    focal: Real,
}

/// A point as the camera sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// Pixels from the image's left edge.
    pub x: Real,
    /// Pixels from the image's top edge.
    pub y: Real,
    /// Distance in front of the eye along the line of sight, metres.
    pub depth: Real,
}

/// The nearest depth drawn, metres: anything closer to the eye is left out.
pub const NEAR: Real = 1e-3;

impl Camera {
    /// Resolves `spec` over `bounds` (the scene's domain, metres) for an image of
    /// `width` x `height` pixels, framing what `spec` leaves open (see the module's
    /// documentation).
    ///
    /// # Errors
    /// [`RenderError::Invalid`] naming the camera when `up` lies along the line of sight
    /// or the image has no pixels.
    pub fn framed(spec: &CameraSpec, bounds: &Aabb, width: u32, height: u32) -> Result<Self, RenderError> {
        let bad = |message: String| RenderError::Invalid {
            input: "camera".into(),
            message,
        };
        if width == 0 || height == 0 {
            return Err(bad(format!("an image of {width} x {height} pixels")));
        }
        let fov = spec.fov.unwrap_or(DEFAULT_FOV);
        let up_hint = spec.up.unwrap_or_else(Vector::y).normalize();
        let target = spec
            .target
            .unwrap_or_else(|| sdf_grid::math::na::center(&bounds.min, &bounds.max));
        let (eye, forward) = match spec.eye {
            Some(eye) => (eye, (target - eye).normalize()),
            None => {
                let az = spec.azimuth.unwrap_or(DEFAULT_AZIMUTH).to_radians();
                let el = spec.elevation.unwrap_or(DEFAULT_ELEVATION).to_radians();
                // From the target towards the eye.
                let back = Vector::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos());
                let forward = -back;
                let distance = match spec.distance {
                    Some(d) => d,
                    None => fit_distance(bounds, &target, &forward, &up_hint, fov, width, height)
                        .ok_or_else(|| bad("`up` lies along the line of sight".into()))?,
                };
                (target + back * distance, forward)
            }
        };
        let right = forward.cross(&up_hint);
        if right.norm() < 1e-9 {
            return Err(bad("`up` lies along the line of sight".into()));
        }
        let right = right.normalize();
        let up = right.cross(&forward);
        let focal = 0.5 * height as Real / (0.5 * fov.to_radians()).tan();
        Ok(Self {
            eye,
            target,
            up,
            fov,
            width,
            height,
            right,
            forward,
            focal,
        })
    }

    /// Where `p` (metres, world) lands in the image, `None` when it is behind the eye or
    /// nearer than [`NEAR`]. Points outside the image project outside `0..width` and
    /// `0..height`.
    pub fn project(&self, p: &Point) -> Option<Projected> {
        let r = p - self.eye;
        let depth = r.dot(&self.forward);
        if depth < NEAR {
            return None;
        }
        Some(Projected {
            x: 0.5 * self.width as Real + self.focal * r.dot(&self.right) / depth,
            y: 0.5 * self.height as Real - self.focal * r.dot(&self.up) / depth,
            depth,
        })
    }

    /// Pixels per metre at `depth` metres in front of the eye.
    pub fn scale_at(&self, depth: Real) -> Real {
        self.focal / depth
    }

    /// The line of sight, a unit vector (world).
    pub fn forward(&self) -> Vector {
        self.forward
    }

    /// The image's `x` direction, a unit vector (world).
    pub fn right(&self) -> Vector {
        self.right
    }
}

/// The smallest distance from `target` along `-forward` at which every corner of
/// `bounds` lies inside the view, with the margin; `None` when `up` lies along
/// `forward`.
fn fit_distance(
    bounds: &Aabb,
    target: &Point,
    forward: &Vector,
    up: &Vector,
    fov: Real,
    width: u32,
    height: u32,
) -> Option<Real> {
    let right = forward.cross(up);
    if right.norm() < 1e-9 {
        return None;
    }
    let right = right.normalize();
    let up = right.cross(forward);
    let tan_v = (0.5 * fov.to_radians()).tan();
    let tan_h = tan_v * width as Real / height as Real;
    let mut distance: Real = 0.0;
    for k in 0..8 {
        let corner = Point::new(
            if k & 1 == 0 { bounds.min.x } else { bounds.max.x },
            if k & 2 == 0 { bounds.min.y } else { bounds.max.y },
            if k & 4 == 0 { bounds.min.z } else { bounds.max.z },
        );
        let r = corner - target;
        // The corner's depth is `distance + r . forward`; it fits when its sideways and
        // upward offsets are within the half-angles' tangents of that depth.
        let along = r.dot(forward);
        distance = distance
            .max(r.dot(&right).abs() / tan_h - along)
            .max(r.dot(&up).abs() / tan_v - along);
    }
    // A point target with no extent still needs the eye somewhere in front of it.
    Some((distance * MARGIN).max(10.0 * NEAR))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Aabb {
        Aabb::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0))
    }

    #[test]
    fn the_syntax_parses_every_key() {
        let spec: CameraSpec = "azimuth=10:elevation=-5:distance=3:target=0,0.5,0:up=0,0,1:fov=50"
            .parse()
            .unwrap();
        assert_eq!(spec.azimuth, Some(10.0));
        assert_eq!(spec.elevation, Some(-5.0));
        assert_eq!(spec.distance, Some(3.0));
        assert_eq!(spec.target, Some(Point::new(0.0, 0.5, 0.0)));
        assert_eq!(spec.up, Some(Vector::z()));
        assert_eq!(spec.fov, Some(50.0));
        let spec: CameraSpec = "eye=2,1.5,2".parse().unwrap();
        assert_eq!(spec.eye, Some(Point::new(2.0, 1.5, 2.0)));
        assert_eq!("".parse::<CameraSpec>().unwrap(), CameraSpec::default());
    }

    #[test]
    fn bad_cameras_name_the_item() {
        for (text, expected) in [
            ("azimuth", "is not `key=value`"),
            ("zoom=2", "unknown key `zoom`"),
            ("azimuth=1:azimuth=2", "`azimuth` is given twice"),
            ("elevation=90", "below 90"),
            ("distance=-1", "must be positive"),
            ("fov=0", "from 1 to 170"),
            ("target=1,2", "three numbers"),
            ("azimuth=NaN", "not a finite number"),
            ("eye=1,1,1:azimuth=3", "not both"),
            ("eye=1,1,1:target=1,1,1", "same point"),
            ("up=0,0,0", "zero vector"),
        ] {
            let e = text.parse::<CameraSpec>().unwrap_err().to_string();
            assert!(e.contains(expected), "{text}: {e}");
            assert!(e.starts_with(&format!("camera `{text}`")), "{e}");
        }
    }

    #[test]
    fn the_target_lands_at_the_centre_and_axes_where_they_should() {
        let spec: CameraSpec = "azimuth=0:elevation=0".parse().unwrap();
        let cam = Camera::framed(&spec, &unit_box(), 400, 300).unwrap();
        let c = cam.project(&Point::origin()).unwrap();
        assert!((c.x - 200.0).abs() < 1e-9 && (c.y - 150.0).abs() < 1e-9, "{c:?}");
        // Looking along -z: +x is to the right, +y is up.
        let x = cam.project(&Point::new(0.5, 0.0, 0.0)).unwrap();
        let y = cam.project(&Point::new(0.0, 0.5, 0.0)).unwrap();
        assert!(x.x > c.x && (x.y - c.y).abs() < 1e-9);
        assert!(y.y < c.y && (y.x - c.x).abs() < 1e-9);
        assert!(cam.project(&Point::new(0.0, 0.0, cam.eye.z + 1.0)).is_none());
    }

    #[test]
    fn framing_puts_every_corner_inside_and_one_near_an_edge() {
        for text in [
            "",
            "azimuth=75:elevation=40",
            "elevation=-30:fov=20",
            "target=0.5,0,0",
        ] {
            let spec: CameraSpec = text.parse().unwrap();
            let (w, h) = (640, 360);
            let cam = Camera::framed(&spec, &unit_box(), w, h).unwrap();
            let mut slack = Real::INFINITY;
            for k in 0..8 {
                let p = Point::new(
                    if k & 1 == 0 { -1.0 } else { 1.0 },
                    if k & 2 == 0 { -1.0 } else { 1.0 },
                    if k & 4 == 0 { -1.0 } else { 1.0 },
                );
                let q = cam.project(&p).unwrap();
                assert!(
                    q.x >= 0.0 && q.x <= w as Real && q.y >= 0.0 && q.y <= h as Real,
                    "{text}: {q:?}"
                );
                slack = slack.min(q.x).min(w as Real - q.x).min(q.y).min(h as Real - q.y);
            }
            // The margin leaves a few percent, never much more.
            assert!(slack > 0.0 && slack < 0.06 * h as Real, "{text}: {slack}");
        }
    }

    #[test]
    fn an_up_along_the_line_of_sight_is_refused() {
        let spec: CameraSpec = "eye=0,2,0:target=0,0,0".parse().unwrap();
        let e = Camera::framed(&spec, &unit_box(), 10, 10).unwrap_err();
        assert!(e.to_string().contains("line of sight"), "{e}");
        let spec: CameraSpec = "eye=0,2,0:target=0,0,0:up=0,0,-1".parse().unwrap();
        let cam = Camera::framed(&spec, &unit_box(), 10, 10).unwrap();
        assert!((cam.up - Vector::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    }
}
