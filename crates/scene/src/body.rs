//! The body description shared by `thinwall collide` and the scene files: a shape or a
//! mesh file, solid or shell, the collision parameters and an optional motion (see
//! [`crate::motion`]), read from JSON with every fault reported at its line and column.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use collide_core::Trajectory;
use sdf_grid::generate::{MeshSdfOptions, SignMode, mesh_to_grid, sample_shape};
use sdf_grid::math::{Aabb, Point, Real, Vector};
use sdf_grid::{FieldKind, Geometry, GridSpec, SdfError, SdfGrid, Shape, Side, Surface};

use crate::dynamic::DynamicDesc;
use crate::error::{Result, SceneError};
use crate::leaks::LeakBody;
use crate::motion::{MotionDesc, MotionFault};

/// A finite number of metres, zero or more.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "f64")]
pub struct NonNegative(pub Real);

impl TryFrom<f64> for NonNegative {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v.is_finite() && v >= 0.0 {
            Ok(Self(v))
        } else {
            Err(format!("expected a finite number >= 0, got {v}"))
        }
    }
}

/// A finite number of metres, above zero.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "f64")]
pub struct Positive(pub Real);

impl TryFrom<f64> for Positive {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v.is_finite() && v > 0.0 {
            Ok(Self(v))
        } else {
            Err(format!("expected a finite number > 0, got {v}"))
        }
    }
}

/// A number in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "f64")]
pub struct UnitInterval(pub Real);

impl TryFrom<f64> for UnitInterval {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if (0.0..=1.0).contains(&v) {
            Ok(Self(v))
        } else {
            Err(format!("expected a number in [0, 1], got {v}"))
        }
    }
}

/// Three finite coordinates.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "[f64; 3]")]
pub struct Vec3(pub [Real; 3]);

impl TryFrom<[f64; 3]> for Vec3 {
    type Error = String;
    fn try_from(v: [f64; 3]) -> Result<Self, String> {
        if v.iter().all(|c| c.is_finite()) {
            Ok(Self(v))
        } else {
            Err(format!("expected three finite numbers, got {v:?}"))
        }
    }
}

impl Vec3 {
    /// As a point, metres.
    pub fn point(&self) -> Point {
        Point::from(self.0)
    }
    /// As a vector.
    pub fn vector(&self) -> Vector {
        Vector::from(self.0)
    }
}

/// An axis-aligned box, metres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxDesc {
    /// Lowest corner.
    pub min: Vec3,
    /// Highest corner.
    pub max: Vec3,
}

/// Which geometry a [`ShapeDesc`] describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// A half-space behind a plane (`point`, outward `normal`).
    Plane,
    /// A ball (`center`, `radius`).
    Sphere,
    /// An axis-aligned box (`min`, `max`).
    Box,
    /// A capsule around the segment `a`-`b` (`radius`).
    Capsule,
    /// A capped cylinder from `a` to `b` (`radius`).
    Cylinder,
    /// A torus (`center`, `axis`, `major_radius`, `minor_radius`).
    Torus,
    /// A triangle mesh file, OBJ or STL (`path`, relative to the JSON file).
    Mesh,
}

/// The geometry of a body: a `kind` and that kind's fields, all in metres. A flat record
/// rather than a tagged enum so that a fault inside it is reported at its own line.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeDesc {
    /// Which geometry.
    pub kind: ShapeKind,
    /// Plane: a point on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<Vec3>,
    /// Plane: outward normal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<Vec3>,
    /// Sphere, torus: centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<Vec3>,
    /// Sphere, capsule, cylinder: radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<Positive>,
    /// Box: lowest corner.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<Vec3>,
    /// Box: highest corner.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<Vec3>,
    /// Capsule, cylinder: one end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a: Option<Vec3>,
    /// Capsule, cylinder: the other end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<Vec3>,
    /// Torus: axis of symmetry.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<Vec3>,
    /// Torus: ring radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub major_radius: Option<Positive>,
    /// Torus: tube radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub minor_radius: Option<Positive>,
    /// Mesh: the file, relative to the JSON file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathBuf>,
}

impl ShapeDesc {
    /// Names of the fields that are set.
    fn present(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        let mut add = |name, set: bool| {
            if set {
                v.push(name)
            }
        };
        add("point", self.point.is_some());
        add("normal", self.normal.is_some());
        add("center", self.center.is_some());
        add("radius", self.radius.is_some());
        add("min", self.min.is_some());
        add("max", self.max.is_some());
        add("a", self.a.is_some());
        add("b", self.b.is_some());
        add("axis", self.axis.is_some());
        add("major_radius", self.major_radius.is_some());
        add("minor_radius", self.minor_radius.is_some());
        add("path", self.path.is_some());
        v
    }

    /// The fields a kind takes.
    fn fields(kind: ShapeKind) -> &'static [&'static str] {
        match kind {
            ShapeKind::Plane => &["point", "normal"],
            ShapeKind::Sphere => &["center", "radius"],
            ShapeKind::Box => &["min", "max"],
            ShapeKind::Capsule | ShapeKind::Cylinder => &["a", "b", "radius"],
            ShapeKind::Torus => &["center", "axis", "major_radius", "minor_radius"],
            ShapeKind::Mesh => &["path"],
        }
    }

    /// Checks that exactly the kind's fields are set; the message names the field.
    pub(crate) fn check(&self) -> std::result::Result<(), (String, String)> {
        let wanted = Self::fields(self.kind);
        let present = self.present();
        if let Some(extra) = present.iter().find(|f| !wanted.contains(f)) {
            return Err((
                format!("shape.{extra}"),
                format!("not a field of a {:?} shape", self.kind),
            ));
        }
        if let Some(missing) = wanted.iter().find(|f| !present.contains(f)) {
            return Err((
                format!("shape.{missing}"),
                format!("required for a {:?} shape", self.kind),
            ));
        }
        Ok(())
    }
}

fn default_restitution() -> UnitInterval {
    UnitInterval(1.0)
}

fn default_cell_size() -> Positive {
    Positive(0.02)
}

/// A body as written in `BODY.json`. Defaults match the paper: elastic and frictionless.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyDesc {
    /// A name for reports (scenes count leaks per body by it); optional.
    #[serde(default)]
    pub name: Option<String>,
    /// The geometry.
    pub shape: ShapeDesc,
    /// Solid outside the shape (a container).
    #[serde(default)]
    pub invert: bool,
    /// A zero-thickness surface with fluid on both sides, never crossed (unsigned field).
    #[serde(default)]
    pub shell: bool,
    /// Contact at this distance from the surface, metres.
    #[serde(default = "NonNegative::zero")]
    pub thickness: NonNegative,
    /// Grid cell size, metres.
    #[serde(default = "default_cell_size")]
    pub cell_size: Positive,
    /// Grid bounds; by default the shape's bounds plus a margin.
    #[serde(default)]
    pub domain: Option<BoxDesc>,
    /// Restitution in [0, 1] (1: elastic).
    #[serde(default = "default_restitution")]
    pub restitution: UnitInterval,
    /// Coulomb friction coefficient.
    #[serde(default = "NonNegative::zero")]
    pub friction: NonNegative,
    /// Band-limited generation: distances beyond this are clamped (metres).
    #[serde(default)]
    pub max_distance: Option<Positive>,
    /// How the body moves (see [`crate::motion`]); still if absent. The shape and the
    /// grid are in the body's own frame, which the motion carries through the world.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionDesc>,
    /// A body that the fluid pushes (see [`crate::dynamic`]); a body has a `motion` or is
    /// `dynamic`, not both. Its shape is placed in the world as generated at time 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic: Option<DynamicDesc>,
}

/// The field path of a fault inside a motion, below the body's `motion` key.
pub(crate) fn motion_field((field, message): MotionFault) -> (String, String) {
    let path = if field.is_empty() {
        "motion".to_string()
    } else {
        format!("motion.{field}")
    };
    (path, message)
}

impl NonNegative {
    pub(crate) fn zero() -> Self {
        Self(0.0)
    }
}

/// A body with its geometry converted and its grid built.
#[derive(Clone, Debug)]
pub struct LoadedBody {
    /// The description it came from.
    pub desc: BodyDesc,
    /// Its true geometry, converted once from `desc` (a mesh file read once); the grid
    /// and the leak counter both come from it.
    pub geometry: Geometry,
    /// The distance field.
    pub grid: SdfGrid,
    /// The mesh file it was read from, if it is a mesh.
    pub mesh_file: Option<MeshFile>,
}

/// A mesh file a body was read from: the path it was found at and the CRC-32 of the bytes
/// read, so that a resumed run can tell whether the file changed since.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshFile {
    /// The file, as found from the description's directory.
    pub path: PathBuf,
    /// CRC-32 of its bytes.
    pub crc: u32,
}

impl LoadedBody {
    /// The body as the leak counter takes it, labelled `name`, with its trajectory when it
    /// moves (so that its leaks are judged in its own frame).
    pub fn leak_body<'a>(&'a self, name: &'a str) -> LeakBody<'a> {
        LeakBody {
            name,
            geometry: &self.geometry,
            grid: &self.grid,
            // Parsing built the trajectory once already and refused a motion it could
            // not build, so a loaded body's motion always builds.
            trajectory: self.trajectory().ok().flatten(),
        }
    }
}

/// Margin added around a shape's bounds when no domain is given: room for the contact
/// offset and a few cells of field beyond it.
fn default_margin(desc: &BodyDesc) -> Real {
    desc.thickness.0 + 8.0 * desc.cell_size.0
}

/// Parses a body description; `source` names it in errors. A motion is checked here, its
/// faults placed at their line like the parser's.
pub fn parse_body(text: &str, source: &Path) -> Result<BodyDesc> {
    let desc: BodyDesc = parse_json(text, source)?;
    desc.shape
        .check()
        .map_err(|(field, message)| SceneError::invalid_field(source.display(), field, message))?;
    if let Some(motion) = &desc.motion {
        motion.trajectory().map_err(|f| {
            let (field, message) = motion_field(f);
            crate::locate::located(text, source, &field, message)
        })?;
    }
    Ok(desc)
}

/// Deserializes a JSON object, reporting a fault with the file, line, column and field
/// path. A leading byte-order mark (which some editors write) is skipped; columns count
/// from after it.
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, source: &Path) -> Result<T> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let de = &mut serde_json::Deserializer::from_str(text);
    let value: T = serde_path_to_error::deserialize(de).map_err(|e| json_error(source, text, e))?;
    Ok(value)
}

fn json_error(path: &Path, text: &str, e: serde_path_to_error::Error<serde_json::Error>) -> SceneError {
    let field = e.path().to_string();
    let inner = e.into_inner();
    // Serde's words for a top-level value of the wrong kind ("invalid length 2") name the
    // struct's insides, not the file's fault: say what the file holds instead.
    if inner.is_data()
        && let Some((found, line, column)) = top_level_non_object(text)
    {
        return SceneError::Json {
            path: path.to_path_buf(),
            line,
            column,
            field: None,
            message: format!("expected a JSON object (`{{...}}`) at the top level, found {found}"),
        };
    }
    let message = inner.to_string();
    let message = message.split(" at line ").next().unwrap_or_default();
    SceneError::Json {
        path: path.to_path_buf(),
        line: inner.line(),
        column: inner.column(),
        field: (field != ".").then_some(field),
        message: message.to_string(),
    }
}

/// What the top-level value of `text` is, with its 1-based line and column, when it is
/// not an object.
fn top_level_non_object(text: &str) -> Option<(&'static str, usize, usize)> {
    let start = text.find(|c: char| !c.is_ascii_whitespace())?;
    let found = match text[start..].chars().next()? {
        '{' => return None,
        '[' => "an array",
        '"' => "a string",
        't' | 'f' => "a boolean",
        'n' => "null",
        '-' | '0'..='9' => "a number",
        _ => return None,
    };
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap_or_default().chars().count() + 1;
    Some((found, line, column))
}

/// Reads `path` and builds its grid (meshes are found relative to the file).
pub fn load_body(path: &Path) -> Result<LoadedBody> {
    let text = std::fs::read_to_string(path).map_err(|error| SceneError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let desc = parse_body(&text, path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    build_body(desc, base, path)
}

/// Converts a parsed description into its geometry and builds its grid from that; `base`
/// resolves mesh paths and `source` names the description in errors.
///
/// # Errors
/// [`SceneError::Invalid`] naming the field for a motion that describes none (see
/// [`MotionDesc::trajectory`]), for a description that lacks a field its
/// kind needs or makes no body (see [`Geometry::new`]; an inverted shell, an unbounded
/// shape without a domain, a domain under a cell wide); [`SceneError::Io`] and the
/// errors of [`crate::io::load_mesh`] for a mesh file that cannot be read;
/// [`SceneError::Sdf`] naming the mesh file, or else `source`, when its grid cannot be
/// built (too large, or with distances that overflow).
pub fn build_body(desc: BodyDesc, base: &Path, source: &Path) -> Result<LoadedBody> {
    let invalid = |field: &str, message: String| SceneError::invalid_field(source.display(), field, message);
    // A grid fault of an analytic shape is still the description's: say which file.
    let named = |error| SceneError::Sdf {
        path: source.to_path_buf(),
        error,
    };
    if let Some(motion) = &desc.motion {
        motion.trajectory().map_err(|f| {
            let (field, message) = motion_field(f);
            invalid(&field, message)
        })?;
    }
    let (geometry, mesh_file) = geometry(&desc, base, &invalid)?;
    if let Some(dynamic) = &desc.dynamic {
        if desc.motion.is_some() {
            return Err(invalid(
                "dynamic",
                "a body moves by its \"motion\" or by the fluid's push (\"dynamic\"), not both".into(),
            ));
        }
        dynamic
            .rigid_body(&desc, &geometry)
            .map_err(|(field, message)| invalid(&field, message))?;
    }
    let h = desc.cell_size.0;
    let margin = default_margin(&desc);
    let domain = match (&desc.domain, geometry.surface().bounds()) {
        (Some(d), _) => {
            let b = Aabb::new(d.min.point(), d.max.point());
            if (0..3).any(|a| b.max[a] - b.min[a] < h) {
                return Err(invalid(
                    "domain",
                    "must be at least one cell wide on every axis".into(),
                ));
            }
            b
        }
        (None, Some(b)) => b.expanded(margin),
        (None, None) => {
            return Err(invalid(
                "domain",
                "an unbounded shape (a plane) needs a domain".into(),
            ));
        }
    };
    let spec = GridSpec::covering(&domain, h).map_err(named)?;
    let side = geometry.side();
    let grid = match geometry.surface() {
        Surface::Mesh(mesh) => {
            let sign = if side.is_solid() {
                SignMode::Signed
            } else {
                SignMode::Unsigned
            };
            let mut opts = MeshSdfOptions::default().with_sign(sign);
            opts.max_distance = desc.max_distance.map(|d| d.0);
            let (grid, _) = mesh_to_grid(mesh, spec, &opts).map_err(|error| SceneError::Sdf {
                path: mesh_file
                    .as_ref()
                    .map_or_else(|| source.to_path_buf(), |m| m.path.clone()),
                error,
            })?;
            if side == Side::Inverted {
                let spec = *grid.spec();
                let values = grid.into_values().into_iter().map(|v| -v).collect();
                SdfGrid::from_values(spec, FieldKind::Signed, values).map_err(named)?
            } else {
                grid
            }
        }
        Surface::Shape(shape) => {
            let grid = if side == Side::Inverted {
                sample_shape(&shape.clone().inverted(), spec)
            } else {
                sample_shape(shape, spec)
            }
            .map_err(named)?;
            if side == Side::Shell {
                let values = grid.into_values().into_iter().map(Real::abs).collect();
                SdfGrid::from_values(spec, FieldKind::Unsigned, values).map_err(named)?
            } else {
                grid
            }
        }
    };
    Ok(LoadedBody {
        desc,
        geometry,
        grid,
        mesh_file,
    })
}

/// The one conversion of a description into its geometry: the analytic shape, or the mesh
/// read from `base` joined with its path (returned too, for messages about it).
fn geometry(
    desc: &BodyDesc,
    base: &Path,
    invalid: &impl Fn(&str, String) -> SceneError,
) -> Result<(Geometry, Option<MeshFile>)> {
    let s = &desc.shape;
    // A hand-built description may lack a field that parsing would have required.
    let missing = |field: &str| {
        invalid(
            &format!("shape.{field}"),
            format!("required for a {:?} shape", s.kind),
        )
    };
    let p = |v: Option<Vec3>, field: &str| v.map(|v| v.point()).ok_or_else(|| missing(field));
    let v = |v: Option<Vec3>, field: &str| v.map(|v| v.vector()).ok_or_else(|| missing(field));
    let r = |v: Option<Positive>, field: &str| v.map(|v| v.0).ok_or_else(|| missing(field));
    let mut mesh_file = None;
    let surface = match s.kind {
        ShapeKind::Plane => Surface::Shape(Shape::Plane {
            point: p(s.point, "point")?,
            normal: v(s.normal, "normal")?,
        }),
        ShapeKind::Sphere => Surface::Shape(Shape::Sphere {
            center: p(s.center, "center")?,
            radius: r(s.radius, "radius")?,
        }),
        ShapeKind::Box => Surface::Shape(Shape::Cuboid {
            min: p(s.min, "min")?,
            max: p(s.max, "max")?,
        }),
        ShapeKind::Capsule => Surface::Shape(Shape::Capsule {
            a: p(s.a, "a")?,
            b: p(s.b, "b")?,
            radius: r(s.radius, "radius")?,
        }),
        ShapeKind::Cylinder => Surface::Shape(Shape::Cylinder {
            a: p(s.a, "a")?,
            b: p(s.b, "b")?,
            radius: r(s.radius, "radius")?,
        }),
        ShapeKind::Torus => Surface::Shape(Shape::Torus {
            center: p(s.center, "center")?,
            axis: v(s.axis, "axis")?,
            major_radius: r(s.major_radius, "major_radius")?,
            minor_radius: r(s.minor_radius, "minor_radius")?,
        }),
        ShapeKind::Mesh => {
            let full = base.join(s.path.as_ref().ok_or_else(|| missing("path"))?);
            let (mesh, crc) = crate::io::load_mesh_with_crc(&full)?;
            mesh_file = Some(MeshFile { path: full, crc });
            Surface::Mesh(Arc::new(mesh))
        }
    };
    surface.validate().map_err(|e| invalid("shape", e.to_string()))?;
    let side = match (desc.shell, desc.invert) {
        (true, true) => return Err(invalid("invert", "a shell has no inside to invert".into())),
        (true, false) => Side::Shell,
        (false, true) => Side::Inverted,
        (false, false) => Side::Solid,
    };
    // The surface is valid, so what is left is a solid without an inside.
    let geometry = Geometry::new(surface, side).map_err(|e| {
        let what = match &mesh_file {
            Some(file) => format!("mesh {}: ", file.path.display()),
            None => String::new(),
        };
        let why = match e {
            SdfError::InvalidShape(why) => why,
            other => other.to_string(),
        };
        invalid("shell", format!("{what}{why}; set \"shell\": true"))
    })?;
    Ok((geometry, mesh_file))
}

impl LoadedBody {
    /// The body's path through the world, built from its description's motion (a pure
    /// function of time, so building it again gives the same path); `None` for a still
    /// body.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the field, when `desc` was changed since the body
    /// was built to a motion that describes none.
    pub fn trajectory(&self) -> Result<Option<Arc<dyn Trajectory>>> {
        let Some(motion) = &self.desc.motion else {
            return Ok(None);
        };
        let trajectory = motion.trajectory().map_err(|f| {
            let (field, message) = motion_field(f);
            SceneError::invalid_field(self.desc.name.as_deref().unwrap_or("body"), field, message)
        })?;
        Ok(Some(trajectory))
    }

    /// Whether the body moves (along a prescribed motion or pushed by the fluid).
    pub fn is_moving(&self) -> bool {
        self.desc.motion.is_some() || self.desc.dynamic.is_some()
    }

    /// Whether the fluid pushes the body.
    pub fn is_dynamic(&self) -> bool {
        self.desc.dynamic.is_some()
    }

    /// The rigid body this body is when it is dynamic, at its generated pose with its
    /// start velocities; `None` otherwise.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the field, when `desc` was changed since the body
    /// was built to a `dynamic` key that describes no body.
    pub fn rigid_body(&self) -> Result<Option<rigid::RigidBody>> {
        let Some(dynamic) = &self.desc.dynamic else {
            return Ok(None);
        };
        let body = dynamic
            .rigid_body(&self.desc, &self.geometry)
            .map_err(|(field, message)| {
                SceneError::invalid_field(self.desc.name.as_deref().unwrap_or("body"), field, message)
            })?;
        Ok(Some(body))
    }

    /// The fluid wall this body stands for: its grid, contact parameters and path, or
    /// its rigid body when it is dynamic.
    ///
    /// # Errors
    /// As [`LoadedBody::trajectory`] and [`LoadedBody::rigid_body`].
    pub fn wall(&self) -> Result<fluid_walls::Wall> {
        Ok(fluid_walls::Wall {
            grid: self.grid.clone(),
            thickness: self.desc.thickness.0,
            restitution: self.desc.restitution.0,
            friction: self.desc.friction.0,
            trajectory: self.trajectory()?,
            dynamic: self.rigid_body()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sdf_grid::TriMesh;

    fn parse(s: &str) -> Result<BodyDesc> {
        parse_body(s, Path::new("BODY.json"))
    }

    #[test]
    fn defaults_match_the_paper() {
        let b = parse(r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}}"#).unwrap();
        assert_eq!(b.restitution.0, 1.0);
        assert_eq!(b.friction.0, 0.0);
        assert_eq!(b.thickness.0, 0.0);
        assert!(!b.invert && !b.shell);
        let loaded = build_body(b, Path::new("."), Path::new("BODY.json")).unwrap();
        assert!(loaded.grid.spec().bounds().min.x <= -0.5 - 8.0 * 0.02 + 1e-12);
    }

    #[test]
    fn faults_name_line_and_field() {
        let e = parse("{\n  \"shape\": {\"kind\": \"sphere\", \"center\": [0, 0, 0], \"radius\": -1}\n}")
            .unwrap_err();
        let m = e.to_string();
        assert!(m.starts_with("BODY.json:2:"), "{m}");
        assert!(m.contains("shape.radius") && m.contains("> 0"), "{m}");
        let e = parse(r#"{"shape": {"kind": "sphere", "center": [0, 0, 0]}}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("shape.radius") && e.contains("required"), "{e}");
        let e = parse(r#"{"shape": {"kind": "box", "min": [0, 0, 0], "max": [1, 1, 1], "radius": 1}}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("shape.radius") && e.contains("not a field"), "{e}");
        let e = parse(
            "{\"shape\": {\"kind\": \"sphere\", \"center\": [0, 0, 0], \"radius\": 1},\n \"thickness\": -2}",
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("BODY.json:2:") && e.contains("`thickness`"), "{e}");
        let e = parse(r#"{"shape": {"kind": "cone"}}"#).unwrap_err().to_string();
        assert!(e.contains("cone"), "{e}");
        let e = parse(r#"{"shape": {"kind": "sphere", "center": [0,0,0], "radius": 1}, "colour": 1}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("colour"), "{e}");
        let e = parse(r#"{"shape": {"kind": "sphere", "center": [0,0,0], "radius": 1}, "restitution": 2}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("[0, 1]"), "{e}");
        let plane = parse(r#"{"shape": {"kind": "plane", "point": [0,0,0], "normal": [0,1,0]}}"#).unwrap();
        let e = build_body(plane, Path::new("."), Path::new("BODY.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("domain"), "{e}");
        // Distances that overflow are the description's fault: it is named.
        let far = parse(
            r#"{"shape": {"kind": "sphere", "center": [1e308, 0, 0], "radius": 1}, "cell_size": 0.5,
                "domain": {"min": [-1, -1, -1], "max": [1, 1, 1]}}"#,
        )
        .unwrap();
        let e = build_body(far, Path::new("."), Path::new("BODY.json"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("BODY.json: ") && e.contains("finite"), "{e}");
    }

    #[test]
    fn shells_are_unsigned_and_containers_inverted() {
        let shell = parse(
            r#"{"shape": {"kind": "plane", "point": [0,4,0], "normal": [0,1,0]}, "shell": true, "thickness": 0.05,
                "cell_size": 0.1, "domain": {"min": [-5, 3, -1], "max": [5, 5, 1]}}"#,
        )
        .unwrap();
        let g = build_body(shell, Path::new("."), Path::new("b.json"))
            .unwrap()
            .grid;
        assert_eq!(g.kind(), FieldKind::Unsigned);
        assert!((g.distance(&Point::new(0.0, 3.5, 0.0)) - 0.5).abs() < 1e-12);
        let cup = parse(r#"{"shape": {"kind": "sphere", "center": [0,0,0], "radius": 1}, "invert": true}"#)
            .unwrap();
        let g = build_body(cup, Path::new("."), Path::new("b.json")).unwrap().grid;
        assert!((g.distance(&Point::origin()) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_hand_built_description_missing_a_field_is_an_error() {
        let mut desc =
            parse(r#"{"shape": {"kind": "torus", "center": [0,0,0], "axis": [0,1,0], "major_radius": 1, "minor_radius": 0.2}}"#)
                .unwrap();
        desc.shape.axis = None;
        let e = build_body(desc.clone(), Path::new("."), Path::new("b.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("shape.axis") && e.contains("required"), "{e}");
        desc.shape.kind = ShapeKind::Mesh;
        let e = build_body(desc, Path::new("."), Path::new("b.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("shape.path") && e.contains("required"), "{e}");
    }

    #[test]
    fn geometry_is_converted_once_and_refuses_what_makes_no_body() {
        let ball = build_body(
            parse(r#"{"shape": {"kind": "sphere", "center": [0,0,0], "radius": 1}, "invert": true}"#)
                .unwrap(),
            Path::new("."),
            Path::new("b.json"),
        )
        .unwrap();
        assert_eq!(ball.geometry.side(), Side::Inverted);
        assert!(matches!(
            ball.geometry.surface(),
            Surface::Shape(Shape::Sphere { .. })
        ));
        let refused = |json: &str, field: &str, words: &str| {
            let e = build_body(parse(json).unwrap(), Path::new("."), Path::new("b.json"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("field `{field}`")) && e.contains(words),
                "{e}"
            );
        };
        refused(
            r#"{"shape": {"kind": "sphere", "center": [0,0,0], "radius": 1}, "invert": true, "shell": true}"#,
            "invert",
            "no inside to invert",
        );
        refused(
            r#"{"shape": {"kind": "box", "min": [0,0,0], "max": [1,0,1]}}"#,
            "shell",
            "flat box",
        );
        refused(
            r#"{"shape": {"kind": "plane", "point": [0,0,0], "normal": [0,0,0]}, "domain": {"min": [-1,-1,-1], "max": [1,1,1]}}"#,
            "shape",
            "non-zero normal",
        );
    }

    #[test]
    fn a_mesh_is_read_once_and_an_open_one_bounds_no_solid() {
        let dir = std::env::temp_dir().join(format!("thinwall-body-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ball = TriMesh::icosphere(Point::origin(), 0.5, 1).unwrap();
        ball.write_obj(std::fs::File::create(dir.join("ball.obj")).unwrap())
            .unwrap();
        let mut faces = ball.triangles().to_vec();
        faces.pop();
        TriMesh::new(ball.vertices().to_vec(), faces)
            .unwrap()
            .write_obj(std::fs::File::create(dir.join("bowl.obj")).unwrap())
            .unwrap();
        let build = |json: &str| build_body(parse(json).unwrap(), &dir, &dir.join("b.json"));
        let solid = build(r#"{"shape": {"kind": "mesh", "path": "ball.obj"}, "cell_size": 0.1}"#).unwrap();
        let Surface::Mesh(mesh) = solid.geometry.surface() else {
            panic!("a mesh body has a mesh surface");
        };
        assert_eq!(mesh.triangles().len(), ball.triangles().len());
        // A clone shares the mesh rather than copying it.
        let copy = solid.clone();
        let Surface::Mesh(shared) = copy.geometry.surface() else {
            unreachable!()
        };
        assert!(Arc::ptr_eq(mesh, shared));
        let e = build(r#"{"shape": {"kind": "mesh", "path": "bowl.obj"}, "cell_size": 0.1}"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bowl.obj") && e.contains("open") && e.contains("`shell`"),
            "{e}"
        );
        assert!(
            build(r#"{"shape": {"kind": "mesh", "path": "bowl.obj"}, "shell": true, "cell_size": 0.1}"#)
                .is_ok()
        );
        let e = build(r#"{"shape": {"kind": "mesh", "path": "gone.obj"}, "shell": true}"#).unwrap_err();
        assert!(
            matches!(&e, SceneError::Io { path, .. } if path == &dir.join("gone.obj")),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
