//! Mesh codecs over `std::io` streams: OBJ (via `tobj`) and STL, ASCII or binary (via
//! `stl_io`). Opening files is left to the caller.

use std::io::{BufRead, Read, Seek};

use super::TriMesh;
use crate::error::{Result, SdfError};
use crate::math::{Point, Real, Vector};

impl TriMesh {
    /// Reads every object of a Wavefront OBJ stream into one mesh; polygons are fanned into
    /// triangles, materials are ignored.
    pub fn read_obj(mut reader: impl BufRead) -> Result<Self> {
        let opts = tobj::LoadOptions {
            triangulate: true,
            ignore_points: true,
            ignore_lines: true,
            ..Default::default()
        };
        let (models, _materials) = tobj::load_obj_buf(&mut reader, &opts, |_| Ok(Default::default()))
            .map_err(|e| SdfError::MalformedMesh {
                format: "OBJ",
                message: e.to_string(),
            })?;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for m in models {
            let base = vertices.len() as u32;
            vertices.extend(
                m.mesh
                    .positions
                    .chunks_exact(3)
                    .map(|c| Point::new(c[0], c[1], c[2])),
            );
            triangles.extend(
                m.mesh
                    .indices
                    .chunks_exact(3)
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
        }
        Self::new(vertices, triangles)
    }

    /// Reads an STL stream, ASCII or binary (detected from its content).
    pub fn read_stl(mut reader: impl Read + Seek) -> Result<Self> {
        let m = stl_io::read_stl(&mut reader).map_err(|e| SdfError::MalformedMesh {
            format: "STL",
            message: e.to_string(),
        })?;
        let vertices = m
            .vertices
            .iter()
            .map(|v| Point::new(v.0[0] as Real, v.0[1] as Real, v.0[2] as Real))
            .collect();
        let mut triangles = Vec::with_capacity(m.faces.len());
        for (t, f) in m.faces.iter().enumerate() {
            let mut tri = [0u32; 3];
            for (slot, &v) in tri.iter_mut().zip(&f.vertices) {
                *slot = u32::try_from(v).map_err(|_| SdfError::VertexIndex {
                    triangle: t,
                    vertex: v as u64,
                    vertex_count: m.vertices.len(),
                })?;
            }
            triangles.push(tri);
        }
        Self::new(vertices, triangles)
    }

    /// Writes the mesh as an ASCII OBJ stream (full `f64` precision, 1-based indices).
    pub fn write_obj(&self, mut w: impl std::io::Write) -> Result<()> {
        for p in &self.vertices {
            writeln!(w, "v {:?} {:?} {:?}", p.x, p.y, p.z)?;
        }
        for t in &self.triangles {
            writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
        }
        Ok(())
    }

    /// Writes the mesh as a binary STL stream (`f32` coordinates, as the format defines).
    pub fn write_stl(&self, mut w: impl std::io::Write) -> Result<()> {
        let tris: Vec<stl_io::Triangle> = (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle(t);
                let n = self.face_normals[t];
                let v = |p: Point| stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32]);
                stl_io::Triangle {
                    normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                    vertices: [v(a), v(b), v(c)],
                }
            })
            .collect();
        stl_io::write_stl(&mut w, tris.iter())?;
        Ok(())
    }

    /// An icosphere: an icosahedron subdivided `subdivisions` times (20·4^s triangles,
    /// closed, outward winding), vertices on the sphere of `radius` metres about `center`.
    pub fn icosphere(center: Point, radius: Real, subdivisions: u32) -> Result<Self> {
        if !(radius.is_finite() && radius > 0.0) || subdivisions > 9 {
            return Err(SdfError::InvalidShape(format!(
                "icosphere needs a positive radius and at most 9 subdivisions, got {radius} and {subdivisions}"
            )));
        }
        let g = (1.0 + 5.0f64.sqrt()) / 2.0;
        let mut v: Vec<Vector> = [
            [-1.0, g, 0.0],
            [1.0, g, 0.0],
            [-1.0, -g, 0.0],
            [1.0, -g, 0.0],
            [0.0, -1.0, g],
            [0.0, 1.0, g],
            [0.0, -1.0, -g],
            [0.0, 1.0, -g],
            [g, 0.0, -1.0],
            [g, 0.0, 1.0],
            [-g, 0.0, -1.0],
            [-g, 0.0, 1.0],
        ]
        .iter()
        .map(|c| Vector::from(*c).normalize())
        .collect();
        let mut f: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..subdivisions {
            let mut mid = std::collections::HashMap::new();
            let mut next = Vec::with_capacity(f.len() * 4);
            let mut midpoint = |a: u32, b: u32, v: &mut Vec<Vector>| -> u32 {
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                    (v.len() - 1) as u32
                })
            };
            for [a, b, c] in f {
                let ab = midpoint(a, b, &mut v);
                let bc = midpoint(b, c, &mut v);
                let ca = midpoint(c, a, &mut v);
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            f = next;
        }
        Self::new(v.into_iter().map(|d| center + d * radius).collect(), f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_counts_and_closure() {
        let m = TriMesh::icosphere(Point::origin(), 2.0, 3).unwrap();
        assert_eq!(m.triangles().len(), 20 * 64);
        assert!(m.report().is_closed());
        assert!(m.signed_volume() > 0.0);
        assert!(m.vertices().iter().all(|p| (p.coords.norm() - 2.0).abs() < 1e-12));
    }

    #[test]
    fn obj_and_stl_round_trip() {
        let m = TriMesh::icosphere(Point::new(0.1, 0.2, 0.3), 1.0, 1).unwrap();
        let mut obj = Vec::new();
        m.write_obj(&mut obj).unwrap();
        let back = TriMesh::read_obj(&obj[..]).unwrap();
        assert_eq!(back.triangles().len(), m.triangles().len());
        for t in 0..m.triangles().len() {
            assert_eq!(back.triangle(t), m.triangle(t));
        }
        let mut stl = Vec::new();
        m.write_stl(&mut stl).unwrap();
        let back = TriMesh::read_stl(std::io::Cursor::new(stl)).unwrap();
        assert_eq!(back.triangles().len(), m.triangles().len());
        assert!(back.report().is_closed());
        let ascii = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let t = TriMesh::read_stl(std::io::Cursor::new(&ascii[..])).unwrap();
        assert_eq!(t.triangles().len(), 1);
    }

    #[test]
    fn malformed_streams_are_errors() {
        assert!(matches!(
            TriMesh::read_stl(std::io::Cursor::new(b"solid x\nfacet banana\n".to_vec())),
            Err(SdfError::MalformedMesh { format: "STL", .. })
        ));
        assert!(TriMesh::read_obj(&b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"[..]).is_err());
        assert!(matches!(
            TriMesh::read_obj(&b"# nothing\n"[..]),
            Err(SdfError::EmptyMesh(_))
        ));
    }
}
