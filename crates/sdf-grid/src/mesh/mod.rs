//! Triangle meshes: validation, topology (welding, closedness), angle-weighted
//! pseudonormals for the inside test, and the generalized winding number; and the
//! per-triangle queries: closest point, segment hit, and bins to find the triangles near a
//! point.

mod bins;
mod closest;
mod io;
mod segment;

pub use bins::TriangleBins;
pub use closest::{ClosestPoint, Feature, closest_point_on_triangle};
pub use segment::{BARYCENTRIC_SLACK, segment_triangle_hit};

use std::collections::HashMap;

use crate::error::{Result, SdfError};
use crate::math::{Aabb, Point, Real, Vector};

/// What [`TriMesh::new`] found while cleaning its input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MeshReport {
    /// Triangles dropped for zero area or a repeated vertex.
    pub degenerate_triangles: usize,
    /// Vertices merged because they had identical coordinates (typical of STL files).
    pub welded_vertices: usize,
    /// Edges used by one triangle only (the rim of a hole or of an open surface).
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges whose two triangles traverse it in the same direction (inconsistent winding).
    pub misoriented_edges: usize,
}

impl MeshReport {
    /// Whether the surface is closed and consistently oriented, so that it bounds a solid.
    pub fn is_closed(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

/// An indexed triangle mesh in world coordinates (metres), cleaned and with the normals
/// needed for a robust inside test.
#[derive(Clone, Debug)]
pub struct TriMesh {
    vertices: Vec<Point>,
    triangles: Vec<[u32; 3]>,
    report: MeshReport,
    /// Unit face normals, pointing out of the solid.
    face_normals: Vec<Vector>,
    /// Angle-weighted vertex pseudonormals (not normalised: only their direction matters).
    vertex_normals: Vec<Vector>,
    /// Per triangle and local edge `i` (from corner `i` to `i + 1`): the sum of the normals
    /// of the triangles sharing that edge.
    edge_normals: Vec<[Vector; 3]>,
    /// Whether the input winding was inside out and the normals were flipped.
    flipped: bool,
}

impl TriMesh {
    /// A mesh from vertices and triangles (indices into `vertices`).
    ///
    /// Refuses NaN or infinite vertices, out-of-range indices and meshes with no usable
    /// triangle. Drops degenerate triangles and welds vertices with identical coordinates,
    /// counting both in [`TriMesh::report`]. If the mesh is closed but wound inside out
    /// (negative volume), its normals are flipped so the outside is where they point.
    pub fn new(vertices: Vec<Point>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        if triangles.is_empty() {
            return Err(SdfError::EmptyMesh(""));
        }
        if let Some((index, p)) = vertices
            .iter()
            .enumerate()
            .find(|(_, p)| !p.iter().all(|c| c.is_finite()))
        {
            return Err(SdfError::NonFiniteVertex {
                index,
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&v) = tri.iter().find(|&&v| v as usize >= vertices.len()) {
                return Err(SdfError::VertexIndex {
                    triangle: t,
                    vertex: v as u64,
                    vertex_count: vertices.len(),
                });
            }
        }
        let mut report = MeshReport::default();
        let (vertices, remap) = weld(vertices);
        report.welded_vertices = remap.len() - vertices.len();
        let mut kept = Vec::with_capacity(triangles.len());
        for tri in &triangles {
            let t = tri.map(|v| remap[v as usize]);
            let [a, b, c] = t.map(|v| vertices[v as usize]);
            let cross = (b - a).cross(&(c - a));
            let scale = (b - a)
                .norm_squared()
                .max((c - a).norm_squared())
                .max((c - b).norm_squared());
            // Zero area relative to the edge lengths: no normal can be defined.
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || cross.norm() <= 1e-14 * scale {
                report.degenerate_triangles += 1;
            } else {
                kept.push(t);
            }
        }
        if kept.is_empty() {
            return Err(SdfError::EmptyMesh(" left after dropping degenerate ones"));
        }
        let mut mesh = Self {
            vertices,
            triangles: kept,
            report,
            face_normals: Vec::new(),
            vertex_normals: Vec::new(),
            edge_normals: Vec::new(),
            flipped: false,
        };
        mesh.build_normals();
        Ok(mesh)
    }

    /// Vertices, world frame, metres.
    pub fn vertices(&self) -> &[Point] {
        &self.vertices
    }

    /// Triangles as vertex indices.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// What cleaning found; [`MeshReport::is_closed`] decides whether a field can be signed.
    pub fn report(&self) -> &MeshReport {
        &self.report
    }

    /// Corners of triangle `t`.
    #[inline]
    pub fn triangle(&self, t: usize) -> [Point; 3] {
        self.triangles[t].map(|v| self.vertices[v as usize])
    }

    /// Bounding box of the vertices.
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(&self.vertices).expect("a TriMesh has at least one triangle")
    }

    /// Signed volume enclosed by the surface (positive when normals point outwards), m³.
    pub fn signed_volume(&self) -> Real {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle(t);
                a.coords.dot(&b.coords.cross(&c.coords))
            })
            .sum::<Real>()
            / 6.0
    }

    /// Exact distance from `p` to triangle `t`, with the closest point and feature.
    #[inline]
    pub fn closest_on_triangle(&self, p: &Point, t: usize) -> ClosestPoint {
        let [a, b, c] = self.triangle(t);
        closest_point_on_triangle(p, &a, &b, &c)
    }

    /// Whether `p` lies inside, judged by the angle-weighted pseudonormal of the closest
    /// feature (Bærentzen & Aanæs 2005): exact for a closed, consistently oriented mesh.
    /// `closest` must be the closest point of triangle `t` to `p`.
    #[inline]
    pub fn is_inside_by_pseudonormal(&self, p: &Point, t: usize, closest: &ClosestPoint) -> bool {
        let n = match closest.feature {
            Feature::Face => self.face_normals[t],
            Feature::Edge(e) => self.edge_normals[t][e as usize],
            Feature::Vertex(v) => self.vertex_normals[self.triangles[t][v as usize] as usize],
        };
        (p - closest.point).dot(&n) < 0.0
    }

    /// The generalized winding number at `p` (Jacobson et al. 2013): the signed solid angle
    /// of the surface seen from `p` over 4π. About 1 inside a closed surface, 0 outside,
    /// and in between near a hole; it degrades gracefully on open or seamed meshes.
    /// Costs one `atan2` per triangle.
    pub fn winding_number(&self, p: &Point) -> Real {
        let mut sum = 0.0;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangle(t).map(|q| q - p);
            let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
            let num = a.dot(&b.cross(&c));
            let den = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
            sum += 2.0 * num.atan2(den);
        }
        let w = sum / (4.0 * std::f64::consts::PI);
        if self.flipped { -w } else { w }
    }

    fn build_normals(&mut self) {
        let nt = self.triangles.len();
        let mut face_normals: Vec<Vector> = (0..nt)
            .map(|t| {
                let [a, b, c] = self.triangle(t);
                (b - a).cross(&(c - a)).normalize()
            })
            .collect();

        // Edge use: key is the sorted vertex pair, value the (triangle, local edge, forward) uses.
        let mut edges: HashMap<(u32, u32), Vec<EdgeUse>> = HashMap::with_capacity(nt * 3 / 2);
        for (t, tri) in self.triangles.iter().enumerate() {
            for e in 0..3 {
                let (u, v) = (tri[e], tri[(e + 1) % 3]);
                edges
                    .entry((u.min(v), u.max(v)))
                    .or_default()
                    .push((t as u32, e as u8, u < v));
            }
        }
        for uses in edges.values() {
            match uses.len() {
                1 => self.report.boundary_edges += 1,
                2 => {
                    if uses[0].2 == uses[1].2 {
                        self.report.misoriented_edges += 1;
                    }
                }
                _ => self.report.non_manifold_edges += 1,
            }
        }

        // A closed mesh wound inside out would invert every sign: flip it.
        self.flipped = self.report.is_closed() && self.signed_volume() < 0.0;
        if self.flipped {
            for n in &mut face_normals {
                *n = -*n;
            }
        }

        let mut vertex_normals = vec![Vector::zeros(); self.vertices.len()];
        for (t, tri) in self.triangles.iter().enumerate() {
            let p = tri.map(|v| self.vertices[v as usize]);
            for corner in 0..3 {
                let e1 = p[(corner + 1) % 3] - p[corner];
                let e2 = p[(corner + 2) % 3] - p[corner];
                let angle = e1.angle(&e2);
                vertex_normals[tri[corner] as usize] += face_normals[t] * angle;
            }
        }
        let mut edge_normals = vec![[Vector::zeros(); 3]; nt];
        for uses in edges.values() {
            let sum: Vector = uses.iter().map(|&(t, _, _)| face_normals[t as usize]).sum();
            for &(t, e, _) in uses {
                edge_normals[t as usize][e as usize] = sum;
            }
        }
        self.face_normals = face_normals;
        self.vertex_normals = vertex_normals;
        self.edge_normals = edge_normals;
    }
}

/// One triangle's use of an edge: triangle index, local edge, and whether it runs from
/// the lower vertex index to the higher.
type EdgeUse = (u32, u8, bool);

/// Merges vertices with bit-identical coordinates; returns the unique vertices and the map
/// from old to new index. Exact equality is the only safe automatic rule: a tolerance
/// would collapse genuinely separate thin features.
fn weld(vertices: Vec<Point>) -> (Vec<Point>, Vec<u32>) {
    let mut map: HashMap<[u64; 3], u32> = HashMap::with_capacity(vertices.len());
    let mut unique = Vec::with_capacity(vertices.len());
    let remap = vertices
        .iter()
        .map(|p| {
            // Treat -0.0 and 0.0 as the same coordinate.
            let key = [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f64::to_bits);
            *map.entry(key).or_insert_with(|| {
                unique.push(*p);
                (unique.len() - 1) as u32
            })
        })
        .collect();
    (unique, remap)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A unit cube from (0,0,0) to (1,1,1), outward winding.
    pub(crate) fn cube() -> TriMesh {
        let v: Vec<Point> = (0..8)
            .map(|i| Point::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        TriMesh::new(v, t).unwrap()
    }

    #[test]
    fn cube_is_closed_with_positive_volume() {
        let m = cube();
        assert!(m.report().is_closed(), "{:?}", m.report());
        assert!((m.signed_volume() - 1.0).abs() < 1e-12);
        assert!((m.winding_number(&Point::new(0.5, 0.5, 0.5)) - 1.0).abs() < 1e-12);
        assert!(m.winding_number(&Point::new(1.5, 0.5, 0.5)).abs() < 1e-12);
    }

    #[test]
    fn inside_out_cube_is_flipped() {
        let m = cube();
        let flipped: Vec<[u32; 3]> = m.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
        let f = TriMesh::new(m.vertices().to_vec(), flipped).unwrap();
        let p = Point::new(0.5, 0.5, 0.2);
        let (t, c) = (0..f.triangles().len())
            .map(|t| (t, f.closest_on_triangle(&p, t)))
            .min_by(|a, b| a.1.distance_squared.total_cmp(&b.1.distance_squared))
            .unwrap();
        assert!(f.is_inside_by_pseudonormal(&p, t, &c));
        assert!((f.winding_number(&p) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn refuses_bad_input() {
        let p = vec![
            Point::origin(),
            Point::new(1.0, 0.0, 0.0),
            Point::new(0.0, f64::NAN, 0.0),
        ];
        assert!(matches!(
            TriMesh::new(p, vec![[0, 1, 2]]),
            Err(SdfError::NonFiniteVertex { index: 2, .. })
        ));
        let p = vec![
            Point::origin(),
            Point::new(1.0, 0.0, 0.0),
            Point::new(0.0, 1.0, 0.0),
        ];
        assert!(matches!(
            TriMesh::new(p.clone(), vec![[0, 1, 7]]),
            Err(SdfError::VertexIndex { vertex: 7, .. })
        ));
        assert!(matches!(
            TriMesh::new(p.clone(), vec![]),
            Err(SdfError::EmptyMesh(_))
        ));
        assert!(matches!(
            TriMesh::new(p.clone(), vec![[0, 1, 1]]),
            Err(SdfError::EmptyMesh(_))
        ));
        let m = TriMesh::new(p, vec![[0, 1, 2], [0, 0, 2]]).unwrap();
        assert_eq!(m.report().degenerate_triangles, 1);
        assert_eq!(m.report().boundary_edges, 3);
    }
}
