//! Particle frames for viewers: legacy VTK for ParaView, PLY for Blender and Houdini.
//!
//! A frame is one state of the fluid: positions (m), velocities (m/s), densities (kg/m³)
//! and stable ids, at a simulated time (s). [`write_frame`] writes it as
//! `frame_{index:05}.vtk` and/or `frame_{index:05}.ply`, each atomically, so a viewer that
//! watches the folder never opens half a frame.
//!
//! Both formats store the floating-point fields as 32-bit floats: viewers (ParaView,
//! Blender, Houdini) work in single precision, it halves the file size, and a frame is for
//! looking at, not for restarting a run. Positions keep about seven significant digits,
//! a tenth of a micrometre for a metre-sized scene.
//!
//! * **VTK**: legacy binary (big endian, as the format requires), version 4.2, `POLYDATA`
//!   with one `VERTICES` cell per particle (none for an empty frame, which VTK's reader
//!   would refuse) and point data `velocity` (`VECTORS`), `density` (`SCALARS`) and `id`
//!   (`unsigned_int`) in a point-data `FIELD`: VTK's reader keeps only the first `SCALARS`
//!   unless told otherwise, but loads every field array. The legacy writer has no data-set
//!   field data, so the time is written into the title line (`t = … s`), not as a
//!   `TimeValue`.
//! * **PLY**: binary little endian, one `vertex` element with `float x, y, z, vx, vy, vz,
//!   density` and `uint id`, and the time in a header comment (`comment time … s`).

use std::path::{Path, PathBuf};

use ply_rs_bw::ply::{
    Addable, ElementDef, Encoding, Ply, PropertyAccess, PropertyAccessResult, PropertyDef, PropertyType,
    ScalarType,
};
use serde::{Deserialize, Serialize};
use sph_core::{Point, Vector};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataSet, FieldArray, PolyDataPiece, Version, VertexNumbers, Vtk,
};

use crate::error::{Result, SceneError};
use crate::io::write_atomic;

/// Which files a frame is written as.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum FrameFormat {
    /// Legacy binary VTK polydata (`.vtk`), for ParaView.
    Vtk,
    /// Binary little-endian PLY point cloud (`.ply`), for Blender and Houdini.
    Ply,
}

impl FrameFormat {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            FrameFormat::Vtk => "vtk",
            FrameFormat::Ply => "ply",
        }
    }
}

/// One frame's particle data, borrowed: slot `i` of every slice is particle `i`.
#[derive(Clone, Copy, Debug)]
pub struct FrameData<'a> {
    /// Simulated time of the frame (s).
    pub time: f64,
    /// Positions in the world frame (m).
    pub positions: &'a [Point],
    /// Velocities in the world frame (m/s).
    pub velocities: &'a [Vector],
    /// Densities (kg/m³).
    pub densities: &'a [f64],
    /// Stable particle ids.
    pub ids: &'a [u32],
}

impl FrameData<'_> {
    /// The number of particles, once all slices are checked to have the same length.
    fn len(&self, context: &Path) -> Result<usize> {
        let n = self.positions.len();
        let lengths = [
            ("velocities", self.velocities.len()),
            ("densities", self.densities.len()),
            ("ids", self.ids.len()),
        ];
        for (name, len) in lengths {
            if len != n {
                return Err(SceneError::Invalid {
                    input: context.display().to_string(),
                    line: None,
                    field: None,
                    message: format!(
                        "frame data has {n} positions but {len} {name}: every particle needs one of each"
                    ),
                });
            }
        }
        Ok(n)
    }
}

/// The file name of frame `index` in `format`: `frame_00042.vtk`.
pub fn frame_file_name(index: usize, format: FrameFormat) -> String {
    format!("frame_{index:05}.{}", format.extension())
}

/// Writes frame `index` into `dir` as `frame_{index:05}.vtk` and/or `.ply`, one file per
/// entry of `formats` (repeats are written once), and returns the paths written in that
/// order.
///
/// `dir` is created if it is missing. Each file is written atomically (a temporary file
/// renamed into place). Slices of different lengths are refused with
/// [`SceneError::Invalid`] before anything is written; a folder that cannot be created
/// or written gives [`SceneError::Io`] naming it.
pub fn write_frame(
    dir: &Path,
    index: usize,
    data: &FrameData,
    formats: &[FrameFormat],
) -> Result<Vec<PathBuf>> {
    data.len(dir)?;
    let mut written: Vec<(FrameFormat, PathBuf)> = Vec::with_capacity(formats.len());
    for &format in formats {
        if written.iter().any(|(f, _)| *f == format) {
            continue;
        }
        let path = dir.join(frame_file_name(index, format));
        match format {
            FrameFormat::Vtk => write_vtk(&path, index, data)?,
            FrameFormat::Ply => write_ply(&path, data)?,
        }
        written.push((format, path));
    }
    Ok(written.into_iter().map(|(_, p)| p).collect())
}

fn io_error(path: &Path, error: std::io::Error) -> SceneError {
    SceneError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn f32_triples<'a, T: 'a>(items: &'a [T], get: impl Fn(&T) -> [f64; 3]) -> Vec<f32> {
    let mut out = Vec::with_capacity(3 * items.len());
    for item in items {
        out.extend(get(item).map(|c| c as f32));
    }
    out
}

fn write_vtk(path: &Path, index: usize, data: &FrameData) -> Result<()> {
    let n = data.positions.len();
    let count = u32::try_from(n).map_err(|_| SceneError::Invalid {
        input: path.display().to_string(),
        line: None,
        field: None,
        message: format!("{n} particles are more than a VTK file can index"),
    })?;
    // One vertex cell per particle: `1 i` for particle `i`.
    let mut vertices = Vec::with_capacity(2 * n);
    for i in 0..count {
        vertices.extend([1, i]);
    }
    let attributes = Attributes {
        point: vec![
            Attribute::vectors("velocity").with_data(f32_triples(data.velocities, |v| [v.x, v.y, v.z])),
            Attribute::scalars("density", 1)
                .with_data(data.densities.iter().map(|&d| d as f32).collect::<Vec<f32>>()),
            // In a field, because VTK's legacy reader keeps only the first `SCALARS` unless
            // told otherwise; field arrays are always read.
            Attribute::field("FieldData").add_field_data(FieldArray {
                name: "id".to_string(),
                elem: 1,
                data: data.ids.to_vec().into(),
            }),
        ],
        cell: Vec::new(),
    };
    let vtk = Vtk {
        version: Version::new_legacy(4, 2),
        title: format!("thinwall frame {index:05}, t = {:.12e} s", data.time),
        byte_order: ByteOrder::BigEndian,
        file_path: None,
        data: DataSet::inline(PolyDataPiece {
            points: f32_triples(data.positions, |p| [p.x, p.y, p.z]).into(),
            // VTK's reader refuses an empty `VERTICES` section, so none is written for no particles.
            verts: (count > 0).then_some(VertexNumbers::Legacy {
                num_cells: count,
                vertices,
            }),
            data: attributes,
            ..Default::default()
        }),
    };
    // Encoded in memory first, so an I/O failure keeps its `std::io::Error` (vtkio's own
    // error would only say which section failed).
    let mut bytes = Vec::new();
    vtk.write_legacy(&mut bytes).map_err(|e| SceneError::Invalid {
        input: path.display().to_string(),
        line: None,
        field: None,
        message: format!("cannot encode VTK: {e}"),
    })?;
    write_atomic(path, |w| w.write_all(&bytes).map_err(|e| io_error(path, e)))
}

/// One particle as the PLY writer reads it and the PLY reader
/// ([`crate::readback::read_frame`]) fills it.
#[derive(Clone, Copy, Default)]
pub(crate) struct PlyVertex {
    pub(crate) position: [f32; 3],
    pub(crate) velocity: [f32; 3],
    pub(crate) density: f32,
    pub(crate) id: u32,
}

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        Self::default()
    }

    fn get_float(&self, name: &str) -> Option<f32> {
        match name {
            "x" => Some(self.position[0]),
            "y" => Some(self.position[1]),
            "z" => Some(self.position[2]),
            "vx" => Some(self.velocity[0]),
            "vy" => Some(self.velocity[1]),
            "vz" => Some(self.velocity[2]),
            "density" => Some(self.density),
            _ => None,
        }
    }

    fn get_uint(&self, name: &str) -> Option<u32> {
        (name == "id").then_some(self.id)
    }

    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        let slot = match name {
            "x" => &mut self.position[0],
            "y" => &mut self.position[1],
            "z" => &mut self.position[2],
            "vx" => &mut self.velocity[0],
            "vy" => &mut self.velocity[1],
            "vz" => &mut self.velocity[2],
            "density" => &mut self.density,
            _ => return PropertyAccessResult::Ignored,
        };
        *slot = value;
        PropertyAccessResult::Set
    }

    fn set_uint(&mut self, name: &str, value: u32) -> PropertyAccessResult {
        if name != "id" {
            return PropertyAccessResult::Ignored;
        }
        self.id = value;
        PropertyAccessResult::Set
    }
}

/// The PLY vertex properties besides `id` (a `uint`), all `float`, in file order.
pub(crate) const PLY_FLOATS: [&str; 7] = ["x", "y", "z", "vx", "vy", "vz", "density"];

fn write_ply(path: &Path, data: &FrameData) -> Result<()> {
    let mut ply = Ply::<PlyVertex>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    ply.header.comments.push("thinwall particle frame".to_string());
    ply.header.comments.push(format!("time {:.12e} s", data.time));
    ply.header
        .comments
        .push("units: position m, velocity m/s, density kg/m^3".to_string());
    let mut vertex = ElementDef::new("vertex".to_string());
    for name in PLY_FLOATS {
        vertex.properties.add(PropertyDef::new(
            name.to_string(),
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    vertex.properties.add(PropertyDef::new(
        "id".to_string(),
        PropertyType::Scalar(ScalarType::UInt),
    ));
    ply.header.elements.add(vertex);
    let particles = (0..data.positions.len())
        .map(|i| {
            let (p, v) = (data.positions[i], data.velocities[i]);
            PlyVertex {
                position: [p.x, p.y, p.z].map(|c| c as f32),
                velocity: [v.x, v.y, v.z].map(|c| c as f32),
                density: data.densities[i] as f32,
                id: data.ids[i],
            }
        })
        .collect();
    ply.payload.insert("vertex".to_string(), particles);
    let writer = ply_rs_bw::writer::Writer::<PlyVertex>::new();
    write_atomic(path, |mut w| {
        writer
            .write_ply(&mut w, &mut ply)
            .map(drop)
            .map_err(|e| io_error(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ply_rs_bw::ply::{DefaultElement, Property};
    use vtkio::model::{DataArray, ElementType, IOBuffer};

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("harness-frames-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    struct Owned {
        positions: Vec<Point>,
        velocities: Vec<Vector>,
        densities: Vec<f64>,
        ids: Vec<u32>,
    }

    impl Owned {
        fn new(n: usize) -> Self {
            let f = |i: usize| i as f64;
            Self {
                positions: (0..n)
                    .map(|i| Point::new(0.25 * f(i), -0.5, 1.0 + f(i)))
                    .collect(),
                velocities: (0..n).map(|i| Vector::new(f(i), 2.0, -0.125 * f(i))).collect(),
                densities: (0..n).map(|i| 1000.0 + f(i)).collect(),
                ids: (0..n).map(|i| 7 + 3 * i as u32).collect(),
            }
        }

        fn frame(&self, time: f64) -> FrameData<'_> {
            FrameData {
                time,
                positions: &self.positions,
                velocities: &self.velocities,
                densities: &self.densities,
                ids: &self.ids,
            }
        }
    }

    fn vtk_piece(path: &Path) -> (Vtk, PolyDataPiece) {
        let vtk = Vtk::parse_legacy_be(std::fs::File::open(path).unwrap()).unwrap();
        let DataSet::PolyData { pieces, .. } = vtk.data.clone() else {
            panic!("not polydata: {:?}", vtk.data);
        };
        let piece = pieces
            .into_iter()
            .next()
            .unwrap()
            .into_loaded_piece_data(None)
            .unwrap();
        (vtk, piece)
    }

    fn point_array(piece: &PolyDataPiece, name: &str) -> DataArray {
        piece
            .data
            .point
            .iter()
            .find_map(|a| match a {
                Attribute::DataArray(d) if d.name == name => Some(d.clone()),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no point array {name}"))
    }

    fn point_field(piece: &PolyDataPiece, name: &str) -> FieldArray {
        piece
            .data
            .point
            .iter()
            .find_map(|a| match a {
                Attribute::Field { data_array, .. } => data_array.iter().find(|f| f.name == name).cloned(),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no field array {name}"))
    }

    fn read_ply(path: &Path) -> Ply<DefaultElement> {
        let mut file = std::fs::File::open(path).unwrap();
        ply_rs_bw::parser::Parser::<DefaultElement>::new()
            .read_ply(&mut file)
            .unwrap()
    }

    fn float(e: &DefaultElement, key: &str) -> f32 {
        match e[key] {
            Property::Float(v) => v,
            ref p => panic!("{key} is {p:?}"),
        }
    }

    #[test]
    fn frames_read_back_with_their_values() {
        let d = scratch("values");
        let owned = Owned::new(4);
        let paths = write_frame(&d, 12, &owned.frame(0.375), &[FrameFormat::Vtk, FrameFormat::Ply]).unwrap();
        assert_eq!(paths, vec![d.join("frame_00012.vtk"), d.join("frame_00012.ply")]);

        let (vtk, piece) = vtk_piece(&paths[0]);
        assert!(vtk.title.contains("t = 3.75"), "{}", vtk.title);
        assert_eq!(piece.num_points(), 4);
        assert_eq!(
            piece.points,
            IOBuffer::F32(vec![
                0.0, -0.5, 1.0, 0.25, -0.5, 2.0, 0.5, -0.5, 3.0, 0.75, -0.5, 4.0
            ])
        );
        let Some(VertexNumbers::Legacy { num_cells, vertices }) = piece.verts.clone() else {
            panic!("no vertices: {:?}", piece.verts);
        };
        assert_eq!(num_cells, 4);
        assert_eq!(vertices, vec![1, 0, 1, 1, 1, 2, 1, 3]);
        let velocity = point_array(&piece, "velocity");
        assert_eq!(velocity.elem, ElementType::Vectors);
        assert_eq!(velocity.data.into_vec::<f32>().unwrap()[9..], [3.0, 2.0, -0.375]);
        let density = point_array(&piece, "density").data.into_vec::<f32>().unwrap();
        assert_eq!(density, vec![1000.0, 1001.0, 1002.0, 1003.0]);
        let ids = point_field(&piece, "id");
        assert_eq!(ids.elem, 1);
        assert_eq!(ids.data.into_vec::<u32>().unwrap(), vec![7, 10, 13, 16]);

        let ply = read_ply(&paths[1]);
        assert_eq!(ply.header.encoding, Encoding::BinaryLittleEndian);
        assert!(
            ply.header
                .comments
                .iter()
                .any(|c| c.starts_with("time 3.75") && c.ends_with(" s")),
            "{:?}",
            ply.header.comments
        );
        let names: Vec<&str> = ply.header.elements["vertex"]
            .properties
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(names, ["x", "y", "z", "vx", "vy", "vz", "density", "id"]);
        let vertices = &ply.payload["vertex"];
        assert_eq!(vertices.len(), 4);
        let last = &vertices[3];
        let got = PLY_FLOATS.map(|k| float(last, k));
        assert_eq!(got, [0.75, -0.5, 4.0, 3.0, 2.0, -0.375, 1003.0]);
        assert_eq!(last["id"], Property::UInt(16));
    }

    #[test]
    fn an_empty_frame_is_a_valid_file() {
        let d = scratch("empty");
        let owned = Owned::new(0);
        let paths = write_frame(&d, 0, &owned.frame(0.0), &[FrameFormat::Ply, FrameFormat::Vtk]).unwrap();
        assert_eq!(paths, vec![d.join("frame_00000.ply"), d.join("frame_00000.vtk")]);
        let ply = read_ply(&paths[0]);
        assert_eq!(ply.header.elements["vertex"].count, 0);
        assert!(ply.payload.get("vertex").is_none_or(Vec::is_empty));
        let (_, piece) = vtk_piece(&paths[1]);
        assert_eq!(piece.num_points(), 0);
        assert!(piece.verts.is_none(), "no empty VERTICES section");
        assert!(point_field(&piece, "id").data.is_empty());
    }

    #[test]
    fn repeated_formats_are_written_once() {
        let d = scratch("repeat");
        let owned = Owned::new(2);
        let paths = write_frame(&d, 3, &owned.frame(1.0), &[FrameFormat::Ply, FrameFormat::Ply]).unwrap();
        assert_eq!(paths, vec![d.join("frame_00003.ply")]);
        assert_eq!(
            std::fs::read_dir(&d).unwrap().count(),
            1,
            "no temporary file is left"
        );
        assert!(write_frame(&d, 4, &owned.frame(1.0), &[]).unwrap().is_empty());
    }

    #[test]
    fn a_missing_folder_is_created_and_an_unusable_one_is_named() {
        let d = scratch("dirs");
        let owned = Owned::new(1);
        let nested = d.join("run").join("frames");
        let paths = write_frame(&nested, 1, &owned.frame(0.5), &[FrameFormat::Vtk]).unwrap();
        assert!(paths[0].is_file());

        // A folder below a plain file can be neither created nor written (even by root).
        let file = d.join("not-a-folder");
        std::fs::write(&file, "x").unwrap();
        let below = file.join("frames");
        for format in [FrameFormat::Vtk, FrameFormat::Ply] {
            let e = write_frame(&below, 1, &owned.frame(0.5), &[format]).unwrap_err();
            assert!(matches!(e, SceneError::Io { .. }), "{e:?}");
            assert!(e.to_string().contains("not-a-folder"), "{e}");
        }
    }

    #[test]
    fn slices_of_different_lengths_are_refused() {
        let d = scratch("lengths");
        let owned = Owned::new(3);
        let frame = FrameData {
            densities: &owned.densities[..2],
            ..owned.frame(0.0)
        };
        let e = write_frame(&d, 0, &frame, &[FrameFormat::Vtk, FrameFormat::Ply]).unwrap_err();
        assert!(matches!(e, SceneError::Invalid { .. }), "{e:?}");
        let message = e.to_string();
        assert!(message.contains("3 positions but 2 densities"), "{message}");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0, "nothing is written");
    }

    #[test]
    fn formats_are_named_in_lowercase() {
        let formats: Vec<FrameFormat> = serde_json::from_str(r#"["vtk", "ply"]"#).unwrap();
        assert_eq!(formats, [FrameFormat::Vtk, FrameFormat::Ply]);
        assert_eq!(serde_json::to_string(&FrameFormat::Ply).unwrap(), r#""ply""#);
        assert_eq!(frame_file_name(42, FrameFormat::Vtk), "frame_00042.vtk");
    }
}
