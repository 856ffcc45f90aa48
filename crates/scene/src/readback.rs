//! Reads back what a run writes for viewers: its particle frames (exactly the VTK and PLY
//! files [`crate::frames::write_frame`] writes) and the moving bodies' poses
//! (`bodies.jsonl`, [`crate::run`]).
//!
//! The readers hold a file to its writer's layout and refuse anything else by name: a
//! file cut short, a section with the wrong count or type, a time that is missing, a value
//! that is not finite. A frame read back has the written values to single precision, the
//! precision the files store.

use std::path::{Path, PathBuf};

use ply_rs_bw::ply::{PropertyType, ScalarType};
use sph_core::{Point, Real, Vector};
use vtkio::model::{Attribute, DataSet, ElementType, IOBuffer, Piece, VertexNumbers};

use crate::error::{Result, SceneError};
use crate::frames::{FrameData, FrameFormat, PLY_FLOATS, PlyVertex};
use crate::run::{BODIES_FILE, BodyPose};

/// One frame's particle data, owned: slot `i` of every vector is particle `i`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// Simulated time of the frame (s).
    pub time: Real,
    /// Positions in the world frame (m).
    pub positions: Vec<Point>,
    /// Velocities in the world frame (m/s).
    pub velocities: Vec<Vector>,
    /// Densities (kg/m³).
    pub densities: Vec<Real>,
    /// Stable particle ids.
    pub ids: Vec<u32>,
}

impl Frame {
    /// The frame as [`write_frame`](crate::frames::write_frame) takes it.
    pub fn data(&self) -> FrameData<'_> {
        FrameData {
            time: self.time,
            positions: &self.positions,
            velocities: &self.velocities,
            densities: &self.densities,
            ids: &self.ids,
        }
    }

    /// The number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the frame holds no particle.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Refuses a time, position, velocity or density that is not finite, naming the
    /// particle.
    fn check_finite(&self, path: &Path) -> Result<()> {
        let bad = |message: String| SceneError::invalid(path.display(), message);
        if !self.time.is_finite() {
            return Err(bad(format!("the frame's time {} is not finite", self.time)));
        }
        for i in 0..self.len() {
            let p = &self.positions[i];
            let v = &self.velocities[i];
            let (what, finite) = if !p.iter().all(|c| c.is_finite()) {
                ("position", false)
            } else if !v.iter().all(|c| c.is_finite()) {
                ("velocity", false)
            } else {
                ("density", self.densities[i].is_finite())
            };
            if !finite {
                return Err(bad(format!(
                    "particle {i} (id {}) has a {what} that is not finite",
                    self.ids[i]
                )));
            }
        }
        Ok(())
    }
}

/// Reads a frame file, VTK or PLY by its extension, as
/// [`write_frame`](crate::frames::write_frame) writes it.
///
/// # Errors
/// [`SceneError::Io`] naming the file when it cannot be read; [`SceneError::Invalid`]
/// naming it for another extension, a file that is truncated or not the writer's layout
/// (a missing or mistyped section, counts that disagree), a missing time or a value that
/// is not finite.
pub fn read_frame(path: &Path) -> Result<Frame> {
    let format = match path.extension().and_then(|e| e.to_str()) {
        Some("vtk") => FrameFormat::Vtk,
        Some("ply") => FrameFormat::Ply,
        _ => {
            return Err(SceneError::invalid(
                path.display(),
                "not a frame file (expected a .vtk or .ply file)",
            ));
        }
    };
    let bytes = std::fs::read(path).map_err(|error| SceneError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let frame = match format {
        FrameFormat::Vtk => parse_vtk(&bytes, path)?,
        FrameFormat::Ply => parse_ply(&bytes, path)?,
    };
    frame.check_finite(path)?;
    Ok(frame)
}

/// The frame files of the run directory `dir`, one per frame index in index order: the
/// `.vtk` file where there is one, else the `.ply`.
///
/// # Errors
/// [`SceneError::Io`] naming `dir` when it cannot be listed; [`SceneError::Invalid`]
/// naming it when the frame indices have a gap (a frame file is missing).
pub fn frame_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|error| SceneError::Io {
        path: dir.to_path_buf(),
        error,
    })?;
    let mut found: Vec<(usize, FrameFormat)> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|error| SceneError::Io {
            path: dir.to_path_buf(),
            error,
        })?;
        let name = entry.file_name();
        let Some((index, format)) = name.to_str().and_then(parse_frame_name) else {
            continue;
        };
        found.push((index, format));
    }
    // VTK sorts before PLY, so the first of each index is the one kept.
    found.sort_by_key(|&(i, f)| (i, f != FrameFormat::Vtk));
    found.dedup_by_key(|(i, _)| *i);
    for (k, &(index, format)) in found.iter().enumerate() {
        if index != k {
            return Err(SceneError::invalid(
                dir.display(),
                format!(
                    "frame {k} is missing (the next frame file is {})",
                    crate::frames::frame_file_name(index, format)
                ),
            ));
        }
    }
    Ok(found
        .into_iter()
        .map(|(i, f)| dir.join(crate::frames::frame_file_name(i, f)))
        .collect())
}

/// The index and format of a file named as [`crate::frames::frame_file_name`] names one.
fn parse_frame_name(name: &str) -> Option<(usize, FrameFormat)> {
    let rest = name.strip_prefix("frame_")?;
    let (digits, extension) = rest.split_once('.')?;
    let format = match extension {
        "vtk" => FrameFormat::Vtk,
        "ply" => FrameFormat::Ply,
        _ => return None,
    };
    if digits.len() < 5 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((digits.parse().ok()?, format))
}

/// Reads `bodies.jsonl` (the file a run writes beside its frames, named by
/// [`BODIES_FILE`]): one pose a line.
///
/// # Errors
/// [`SceneError::Io`] naming the file when it cannot be read; [`SceneError::Json`] at
/// the line and column of a line that is not a pose, and [`SceneError::Invalid`] at the
/// line of a pose whose numbers are not finite or whose rotation is not a unit
/// quaternion.
pub fn read_poses(path: &Path) -> Result<Vec<BodyPose>> {
    let text = std::fs::read_to_string(path).map_err(|error| SceneError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let mut poses = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let pose: BodyPose = crate::body::parse_json(line, path).map_err(|e| match e {
            SceneError::Json {
                path,
                column,
                field,
                message,
                ..
            } => SceneError::Json {
                path,
                line: k + 1,
                column,
                field,
                message,
            },
            other => other,
        })?;
        let at = |message: String| SceneError::Invalid {
            input: path.display().to_string(),
            line: Some(k + 1),
            field: None,
            message,
        };
        let numbers = pose.translation.iter().chain(&pose.rotation);
        if !pose.time.is_finite() || !numbers.clone().all(|c| c.is_finite()) {
            return Err(at(format!(
                "the pose of `{}` holds a number that is not finite",
                pose.body
            )));
        }
        let norm = pose.rotation.iter().map(|c| c * c).sum::<Real>().sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(at(format!(
                "the rotation of `{}` is not a unit quaternion (its length is {norm})",
                pose.body
            )));
        }
        poses.push(pose);
    }
    Ok(poses)
}

/// The path of `bodies.jsonl` in the run directory `dir`.
pub fn poses_file(dir: &Path) -> PathBuf {
    dir.join(BODIES_FILE)
}

/// The time written into a frame's VTK title or PLY comment: the number after `prefix`,
/// followed by ` s`.
fn time_after(text: &str, prefix: &str) -> Option<Real> {
    let rest = &text[text.find(prefix)? + prefix.len()..];
    rest.strip_suffix(" s")?.trim().parse().ok()
}

fn f32_triples<T>(values: &[f32], make: impl Fn(Real, Real, Real) -> T) -> Vec<T> {
    values
        .chunks_exact(3)
        .map(|c| make(c[0] as Real, c[1] as Real, c[2] as Real))
        .collect()
}

fn parse_vtk(bytes: &[u8], path: &Path) -> Result<Frame> {
    let bad = |message: String| SceneError::invalid(path.display(), message);
    let vtk = vtkio::Vtk::parse_legacy_be(bytes)
        .map_err(|e| bad(format!("not a frame's legacy VTK file, or truncated: {e}")))?;
    let time = time_after(&vtk.title, "t = ")
        .ok_or_else(|| bad(format!("no `t = ... s` time in the title `{}`", vtk.title)))?;
    let DataSet::PolyData { pieces, .. } = vtk.data else {
        return Err(bad("not POLYDATA".into()));
    };
    let [Piece::Inline(piece)] =
        <[Piece<_>; 1]>::try_from(pieces).map_err(|p| bad(format!("{} pieces; a frame has one", p.len())))?
    else {
        return Err(bad("the frame's data is not inline".into()));
    };
    let piece = *piece;
    let IOBuffer::F32(points) = piece.points else {
        return Err(bad("POINTS are not `float`".into()));
    };
    if points.len() % 3 != 0 {
        return Err(bad(format!(
            "{} point coordinates, not a multiple of 3",
            points.len()
        )));
    }
    let n = points.len() / 3;
    match piece.verts {
        None if n == 0 => {}
        Some(VertexNumbers::Legacy {
            num_cells,
            ref vertices,
        }) => {
            let expected = (0..n as u32).flat_map(|i| [1, i]);
            if num_cells as usize != n || vertices.len() != 2 * n || !vertices.iter().copied().eq(expected) {
                return Err(bad(format!(
                    "VERTICES do not hold one vertex cell per point ({num_cells} cells for {n} points)"
                )));
            }
        }
        _ => return Err(bad(format!("no VERTICES section for {n} points"))),
    }
    let (mut velocity, mut density, mut ids) = (None, None, None);
    for attribute in piece.data.point {
        match attribute {
            Attribute::DataArray(a) if a.name == "velocity" && a.elem == ElementType::Vectors => {
                velocity = Some(a.data);
            }
            Attribute::DataArray(a)
                if a.name == "density" && matches!(a.elem, ElementType::Scalars { .. }) =>
            {
                density = Some(a.data);
            }
            Attribute::Field { data_array, .. } => {
                ids = data_array
                    .into_iter()
                    .find(|f| f.name == "id" && f.elem == 1)
                    .map(|f| f.data);
            }
            _ => {}
        }
    }
    let velocity = match velocity {
        Some(IOBuffer::F32(v)) if v.len() == 3 * n => v,
        Some(IOBuffer::F32(v)) => return Err(bad(format!("{} velocity components for {n} points", v.len()))),
        Some(_) => return Err(bad("the velocity VECTORS are not `float`".into())),
        None => return Err(bad("no `velocity` VECTORS in the POINT_DATA".into())),
    };
    let density = match density {
        Some(IOBuffer::F32(d)) if d.len() == n => d,
        Some(IOBuffer::F32(d)) => return Err(bad(format!("{} densities for {n} points", d.len()))),
        Some(_) => return Err(bad("the density SCALARS are not `float`".into())),
        None => return Err(bad("no `density` SCALARS in the POINT_DATA".into())),
    };
    let ids = match ids {
        Some(IOBuffer::U32(i)) if i.len() == n => i,
        Some(IOBuffer::U32(i)) => return Err(bad(format!("{} ids for {n} points", i.len()))),
        Some(_) => return Err(bad("the `id` field array is not `unsigned_int`".into())),
        None => return Err(bad("no `id` array in the point FIELD".into())),
    };
    Ok(Frame {
        time,
        positions: f32_triples(&points, Point::new),
        velocities: f32_triples(&velocity, Vector::new),
        densities: density.into_iter().map(Real::from).collect(),
        ids,
    })
}

fn parse_ply(bytes: &[u8], path: &Path) -> Result<Frame> {
    let bad = |message: String| SceneError::invalid(path.display(), message);
    let mut reader = bytes;
    let ply = ply_rs_bw::parser::Parser::<PlyVertex>::new()
        .read_ply(&mut reader)
        .map_err(|e| bad(format!("not a frame's PLY file, or truncated: {e}")))?;
    if ply.header.encoding != ply_rs_bw::ply::Encoding::BinaryLittleEndian {
        return Err(bad("not binary little endian".into()));
    }
    let time = ply
        .header
        .comments
        .iter()
        .find_map(|c| time_after(c, "time "))
        .ok_or_else(|| bad("no `comment time ... s` in the header".into()))?;
    let Some(element) = ply.header.elements.get("vertex") else {
        return Err(bad("no `vertex` element".into()));
    };
    let wanted = PLY_FLOATS
        .iter()
        .map(|&name| (name, ScalarType::Float))
        .chain([("id", ScalarType::UInt)]);
    let found: Vec<(&str, &PropertyType)> = element
        .properties
        .iter()
        .map(|(name, p)| (name.as_str(), &p.data_type))
        .collect();
    let same = found.len() == PLY_FLOATS.len() + 1
        && wanted
            .zip(&found)
            .all(|((name, ty), (n, t))| name == *n && **t == PropertyType::Scalar(ty));
    if !same {
        let names: Vec<&str> = found.iter().map(|(n, _)| *n).collect();
        return Err(bad(format!(
            "vertex properties {names:?}; a frame has float x, y, z, vx, vy, vz, density and uint id"
        )));
    }
    let vertices = ply.payload.get("vertex").map(Vec::as_slice).unwrap_or_default();
    if vertices.len() != element.count {
        return Err(bad(format!(
            "{} vertices for a header of {}",
            vertices.len(),
            element.count
        )));
    }
    let r = |c: f32| c as Real;
    Ok(Frame {
        time,
        positions: vertices.iter().map(|v| Point::from(v.position.map(r))).collect(),
        velocities: vertices.iter().map(|v| Vector::from(v.velocity.map(r))).collect(),
        densities: vertices.iter().map(|v| r(v.density)).collect(),
        ids: vertices.iter().map(|v| v.id).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names_parse_as_written() {
        assert_eq!(parse_frame_name("frame_00042.vtk"), Some((42, FrameFormat::Vtk)));
        assert_eq!(
            parse_frame_name("frame_123456.ply"),
            Some((123_456, FrameFormat::Ply))
        );
        for name in [
            "frame_0042.vtk",
            "frame_00042.vtk.tmp3",
            "frame_0004x.ply",
            "body_a.vtk",
        ] {
            assert_eq!(parse_frame_name(name), None, "{name}");
        }
    }

    #[test]
    fn times_are_read_from_titles_and_comments() {
        assert_eq!(
            time_after("thinwall frame 00003, t = 1.250000000000e-1 s", "t = "),
            Some(0.125)
        );
        assert_eq!(time_after("time 2.5e0 s", "time "), Some(2.5));
        assert_eq!(time_after("thinwall frame 00003", "t = "), None);
        assert_eq!(time_after("time soon s", "time "), None);
    }
}
