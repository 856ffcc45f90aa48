//! A body's surface as triangles in its own frame (metres), for viewers and for the
//! check that a moving body stays in its scene's domain.
//!
//! A mesh body is its mesh. An analytic shape is tessellated with its vertices on the true
//! surface: a box by its faces (a flat box, a rectangle, by one face), a sphere, capsule,
//! cylinder or torus as a surface of revolution with [`SEGMENTS`] segments around its
//! axis (a chord then lies within `r (1 - cos(pi / SEGMENTS))`, 0.2% of the radius, of the
//! surface), and a plane, which has no bounds, by the polygon where it crosses the body's
//! grid box: the only part of it the grid knows. The winding makes the normals point out
//! of the shape.

use std::path::Path;

use sdf_grid::Shape;
use sdf_grid::math::{Aabb, Point, Real, Vector};
use sdf_grid::{Surface, TriMesh};

use vtkio::model::{ByteOrder, DataSet, PolyDataPiece, Version, VertexNumbers, Vtk};

use crate::error::{Result, SceneError};

/// Segments around the axis of a surface of revolution.
pub const SEGMENTS: usize = 48;

/// Triangles: vertices (metres, body frame) and corner indices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Triangles {
    /// Vertices.
    pub vertices: Vec<Point>,
    /// Each triangle's corners, indices into `vertices`, counter-clockwise seen from
    /// outside.
    pub triangles: Vec<[u32; 3]>,
}

impl Triangles {
    fn append(&mut self, other: Triangles) {
        let base = self.vertices.len() as u32;
        self.vertices.extend(other.vertices);
        self.triangles
            .extend(other.triangles.into_iter().map(|t| t.map(|v| v + base)));
    }

    fn from_mesh(mesh: &TriMesh) -> Self {
        Self {
            vertices: mesh.vertices().to_vec(),
            triangles: mesh.triangles().to_vec(),
        }
    }

    /// Writes them as a Wavefront OBJ file (ASCII, full precision, 1-based indices),
    /// atomically; ParaView and Blender both read it.
    ///
    /// # Errors
    /// [`SceneError::Io`] naming `path` when it cannot be written.
    pub fn write_obj(&self, path: &Path, header: &str) -> Result<()> {
        crate::io::write_atomic(path, |w| {
            let io = |error| SceneError::Io {
                path: path.to_path_buf(),
                error,
            };
            for line in header.lines() {
                writeln!(w, "# {line}").map_err(io)?;
            }
            for p in &self.vertices {
                writeln!(w, "v {:?} {:?} {:?}", p.x, p.y, p.z).map_err(io)?;
            }
            for t in &self.triangles {
                writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).map_err(io)?;
            }
            Ok(())
        })
    }
}

impl Triangles {
    /// Writes them as a legacy VTK file (POLYDATA, one polygon per triangle, points in
    /// double precision), atomically; ParaView reads it.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming `path` when there are more triangles than the
    /// format indexes, [`SceneError::Io`] when it cannot be written.
    pub fn write_vtk(&self, path: &Path, title: &str) -> Result<()> {
        let invalid = |message: String| SceneError::Invalid {
            input: path.display().to_string(),
            line: None,
            field: None,
            message,
        };
        let count = u32::try_from(self.triangles.len())
            .ok()
            .filter(|&n| n <= u32::MAX / 4)
            .ok_or_else(|| {
                invalid(format!(
                    "{} triangles are more than a VTK file can index",
                    self.triangles.len()
                ))
            })?;
        let mut vertices = Vec::with_capacity(4 * self.triangles.len());
        for t in &self.triangles {
            vertices.extend([3, t[0], t[1], t[2]]);
        }
        let points: Vec<Real> = self.vertices.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let vtk = Vtk {
            version: Version::new_legacy(4, 2),
            // The legacy title is one line.
            title: title.lines().next().unwrap_or_default().to_string(),
            byte_order: ByteOrder::BigEndian,
            file_path: None,
            data: DataSet::inline(PolyDataPiece {
                points: points.into(),
                polys: (count > 0).then_some(VertexNumbers::Legacy {
                    num_cells: count,
                    vertices,
                }),
                ..Default::default()
            }),
        };
        let mut bytes = Vec::new();
        vtk.write_legacy(&mut bytes)
            .map_err(|e| invalid(format!("cannot encode VTK: {e}")))?;
        crate::io::write_atomic(path, |w| {
            w.write_all(&bytes).map_err(|error| SceneError::Io {
                path: path.to_path_buf(),
                error,
            })
        })
    }
}

/// The triangles of `surface`; `grid_box` (the body's grid bounds) clips a plane.
pub fn triangulate(surface: &Surface, grid_box: &Aabb) -> Triangles {
    match surface {
        Surface::Mesh(mesh) => Triangles::from_mesh(mesh),
        Surface::Shape(shape) => shape_triangles(shape, grid_box),
    }
}

fn shape_triangles(shape: &Shape, grid_box: &Aabb) -> Triangles {
    match shape {
        Shape::Plane { point, normal } => plane_in_box(point, normal, grid_box),
        Shape::Sphere { center, radius } => {
            let r = *radius;
            let profile = (0..=SEGMENTS / 2)
                .map(|i| {
                    let a = std::f64::consts::PI * i as Real / (SEGMENTS / 2) as Real;
                    (r * a.sin(), -r * a.cos())
                })
                .collect::<Vec<_>>();
            lathe(center, &Vector::z(), &profile, false)
        }
        Shape::Cuboid { min, max } => {
            let half = (max - min) * 0.5;
            cuboid(&sdf_grid::math::na::center(min, max), &half, &|v| v)
        }
        Shape::OrientedBox {
            center,
            half_extents,
            rotation,
        } => cuboid(&Point::origin(), half_extents, &|v| center + rotation * v.coords),
        Shape::Capsule { a, b, radius } => {
            let (axis, len) = axis_of(a, b);
            let r = *radius;
            let quarter = SEGMENTS / 4;
            let mut profile = Vec::with_capacity(2 * quarter + 2);
            for i in 0..=quarter {
                let t = std::f64::consts::FRAC_PI_2 * i as Real / quarter as Real;
                profile.push((r * t.sin(), -0.5 * len - r * t.cos()));
            }
            for i in 0..=quarter {
                let t = std::f64::consts::FRAC_PI_2 * i as Real / quarter as Real;
                profile.push((r * t.cos(), 0.5 * len + r * t.sin()));
            }
            lathe(&sdf_grid::math::na::center(a, b), &axis, &profile, false)
        }
        Shape::Cylinder { a, b, radius } => {
            let (axis, len) = axis_of(a, b);
            let (r, h) = (*radius, 0.5 * len);
            let profile = [(0.0, -h), (r, -h), (r, h), (0.0, h)];
            lathe(&sdf_grid::math::na::center(a, b), &axis, &profile, false)
        }
        Shape::Torus {
            center,
            axis,
            major_radius,
            minor_radius,
        } => {
            let profile = (0..SEGMENTS / 2)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as Real / (SEGMENTS / 2) as Real;
                    (major_radius + minor_radius * a.cos(), minor_radius * a.sin())
                })
                .collect::<Vec<_>>();
            lathe(center, &axis.normalize(), &profile, true)
        }
        Shape::Invert(inner) => shape_triangles(inner, grid_box),
        Shape::Union(members) => {
            let mut all = Triangles::default();
            for m in members {
                all.append(shape_triangles(m, grid_box));
            }
            all
        }
    }
}

/// The unit direction from `a` to `b` (the z axis for a point) and the distance.
fn axis_of(a: &Point, b: &Point) -> (Vector, Real) {
    let d = b - a;
    let len = d.norm();
    if len > 0.0 {
        (d / len, len)
    } else {
        (Vector::z(), 0.0)
    }
}

/// Two unit vectors that make a right-handed frame with the unit `axis`.
fn perpendiculars(axis: &Vector) -> (Vector, Vector) {
    let helper = if axis.x.abs() < 0.9 {
        Vector::x()
    } else {
        Vector::y()
    };
    let e1 = axis.cross(&helper).normalize();
    (e1, axis.cross(&e1))
}

/// The surface swept by the `profile` (radius from the axis, position along it) turned
/// about `axis` (unit) through `center`. A point at radius 0 is one vertex (a pole); a
/// `closed` profile joins its last point to its first.
fn lathe(center: &Point, axis: &Vector, profile: &[(Real, Real)], closed: bool) -> Triangles {
    let (e1, e2) = perpendiculars(axis);
    let mut out = Triangles::default();
    // A radius that is rounding off zero (`r sin(pi)`) is a pole too.
    let scale = profile
        .iter()
        .fold(0.0, |m: Real, (r, s)| m.max(r.abs()).max(s.abs()));
    // Each profile point's ring: its first vertex and how many it has (1 for a pole).
    let mut rings = Vec::with_capacity(profile.len());
    for &(r, s) in profile {
        let first = out.vertices.len() as u32;
        let count = if r > 1e-12 * scale { SEGMENTS } else { 1 };
        for j in 0..count {
            let phi = std::f64::consts::TAU * j as Real / SEGMENTS as Real;
            out.vertices
                .push(center + axis * s + (e1 * phi.cos() + e2 * phi.sin()) * r);
        }
        rings.push((first, count));
    }
    let pairs = if closed { rings.len() } else { rings.len() - 1 };
    for k in 0..pairs {
        let (a, na) = rings[k];
        let (b, nb) = rings[(k + 1) % rings.len()];
        let at = |first: u32, count: usize, j: usize| first + (j % count) as u32;
        for j in 0..SEGMENTS {
            // Around the axis (e1 towards e2) cross along the profile points outwards.
            let (a0, a1) = (at(a, na, j), at(a, na, j + 1));
            let (b0, b1) = (at(b, nb, j), at(b, nb, j + 1));
            if na > 1 {
                out.triangles.push([a0, a1, b0]);
            }
            if nb > 1 {
                out.triangles.push([a1, b1, b0]);
            }
        }
    }
    out
}

/// The box of half extents `half` about `center`, each corner mapped by `place`; one
/// rectangle for a box that is flat on an axis.
fn cuboid(center: &Point, half: &Vector, place: &dyn Fn(Point) -> Point) -> Triangles {
    let mut out = Triangles::default();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let flat = half[axis] == 0.0;
        for sign in [-1.0, 1.0] {
            // A flat box has one face, across its flat axis, and no sides.
            if (flat && sign > 0.0) || half[u] == 0.0 || half[v] == 0.0 {
                continue;
            }
            // The face at `sign` along `axis`, its corners counter-clockwise seen from
            // outside.
            let corner = |cu: Real, cv: Real| {
                let mut p = *center;
                p[axis] += sign * half[axis];
                p[u] += cu * half[u];
                p[v] += cv * half[v];
                place(p)
            };
            let first = out.vertices.len() as u32;
            let quad = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
            for (cu, cv) in quad {
                out.vertices.push(corner(cu, cv));
            }
            let [a, b, c, d] = [first, first + 1, first + 2, first + 3];
            if sign > 0.0 {
                out.triangles.extend([[a, b, c], [a, c, d]]);
            } else {
                out.triangles.extend([[a, c, b], [a, d, c]]);
            }
        }
    }
    out
}

/// The polygon where the plane through `point` with `normal` crosses `bounds`, as a fan
/// of triangles counter-clockwise about the normal; none if it misses the box.
fn plane_in_box(point: &Point, normal: &Vector, bounds: &Aabb) -> Triangles {
    let n = normal.normalize();
    let corner = |i: usize| {
        Point::new(
            if i & 1 == 0 { bounds.min.x } else { bounds.max.x },
            if i & 2 == 0 { bounds.min.y } else { bounds.max.y },
            if i & 4 == 0 { bounds.min.z } else { bounds.max.z },
        )
    };
    let mut hits: Vec<Point> = Vec::new();
    for i in 0..8 {
        for bit in [1, 2, 4] {
            let j = i | bit;
            if j == i {
                continue;
            }
            let (a, b) = (corner(i), corner(j));
            let (da, db) = ((a - point).dot(&n), (b - point).dot(&n));
            if (da <= 0.0 && db >= 0.0) || (da >= 0.0 && db <= 0.0) {
                let p = if da == db {
                    a
                } else {
                    a + (b - a) * (da / (da - db))
                };
                if !hits
                    .iter()
                    .any(|q| (q - p).norm() <= 1e-12 * (1.0 + p.coords.norm()))
                {
                    hits.push(p);
                }
            }
        }
    }
    if hits.len() < 3 {
        return Triangles::default();
    }
    let mid = Point::from(hits.iter().map(|p| p.coords).sum::<Vector>() / hits.len() as Real);
    let (e1, e2) = perpendiculars(&n);
    hits.sort_by(|p, q| {
        let angle = |x: &Point| (x - mid).dot(&e2).atan2((x - mid).dot(&e1));
        angle(p).total_cmp(&angle(q))
    });
    let mut out = Triangles {
        vertices: vec![mid],
        triangles: Vec::new(),
    };
    out.vertices.extend(&hits);
    let m = hits.len() as u32;
    for k in 0..m {
        out.triangles.push([0, 1 + k, 1 + (k + 1) % m]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rstest::rstest;

    fn big_box() -> Aabb {
        Aabb::new(Point::new(-2.0, -2.0, -2.0), Point::new(2.0, 2.0, 2.0))
    }

    /// The enclosed volume by the divergence theorem: positive when the normals point out.
    fn volume(t: &Triangles) -> Real {
        t.triangles
            .iter()
            .map(|[a, b, c]| {
                let [a, b, c] = [a, b, c].map(|&i| t.vertices[i as usize].coords);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    #[rstest]
    #[case::sphere(Shape::Sphere { center: Point::new(0.1, 0.2, 0.3), radius: 0.5 }, 4.0 / 3.0 * std::f64::consts::PI * 0.125)]
    #[case::cuboid(Shape::Cuboid { min: Point::new(-0.1, 0.0, 0.2), max: Point::new(0.3, 0.5, 0.4) }, 0.4 * 0.5 * 0.2)]
    #[case::cylinder(
        Shape::Cylinder { a: Point::new(0.0, 0.0, 0.0), b: Point::new(0.3, 0.4, 0.0), radius: 0.2 },
        std::f64::consts::PI * 0.04 * 0.5
    )]
    #[case::capsule(
        Shape::Capsule { a: Point::new(0.0, 0.0, 0.0), b: Point::new(0.0, 0.0, 1.0), radius: 0.25 },
        std::f64::consts::PI * 0.0625 + 4.0 / 3.0 * std::f64::consts::PI * 0.015625
    )]
    #[case::torus(
        Shape::Torus { center: Point::origin(), axis: Vector::new(1.0, 1.0, 0.0), major_radius: 0.6, minor_radius: 0.1 },
        2.0 * std::f64::consts::PI.powi(2) * 0.6 * 0.01
    )]
    fn closed_shapes_enclose_their_volume_with_outward_normals(#[case] shape: Shape, #[case] exact: Real) {
        let t = shape_triangles(&shape, &big_box());
        let v = volume(&t);
        // Chords cut inside a curved surface: a little less, never more (boxes: exact).
        assert!(
            v <= exact * (1.0 + 1e-12) && v > exact * 0.98,
            "{v} against {exact}"
        );
        for p in &t.vertices {
            assert!(shape.distance(p).abs() < 1e-12, "{p:?} is off the surface");
        }
    }

    #[test]
    fn a_flat_box_is_one_rectangle() {
        let t = shape_triangles(
            &Shape::Cuboid {
                min: Point::new(-0.5, 0.2, -0.5),
                max: Point::new(0.5, 0.2, 0.5),
            },
            &big_box(),
        );
        assert_eq!(t.triangles.len(), 2);
        assert!(t.vertices.iter().all(|p| p.y == 0.2));
    }

    #[test]
    fn a_plane_is_clipped_to_the_grid_box() {
        let b = Aabb::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0));
        let t = plane_in_box(&Point::new(0.0, 0.25, 0.0), &Vector::new(0.0, 2.0, 0.0), &b);
        assert_eq!(t.triangles.len(), 4);
        let area: Real = t
            .triangles
            .iter()
            .map(|[a, b, c]| {
                let [a, b, c] = [a, b, c].map(|&i| t.vertices[i as usize]);
                (b - a).cross(&(c - a)).dot(&Vector::y()) / 2.0
            })
            .sum();
        assert!(
            (area - 4.0).abs() < 1e-12,
            "{area}: counter-clockwise about the normal"
        );
        // A diagonal plane through the centre cuts a hexagon.
        let hex = plane_in_box(&Point::origin(), &Vector::new(1.0, 1.0, 1.0), &b);
        assert_eq!(hex.triangles.len(), 6);
        assert!(
            plane_in_box(&Point::new(0.0, 5.0, 0.0), &Vector::y(), &b)
                .triangles
                .is_empty()
        );
    }

    #[test]
    fn obj_files_hold_every_vertex_and_triangle() {
        let dir = std::env::temp_dir().join(format!("thinwall-surface-{}", std::process::id()));
        let t = shape_triangles(
            &Shape::Sphere {
                center: Point::origin(),
                radius: 1.0,
            },
            &big_box(),
        );
        let path = dir.join("ball.obj");
        t.write_obj(&path, "a ball\nbody frame").unwrap();
        let mesh = TriMesh::read_obj(std::io::BufReader::new(std::fs::File::open(&path).unwrap())).unwrap();
        assert_eq!(mesh.triangles().len(), t.triangles.len());
        assert!(mesh.report().is_closed(), "{:?}", mesh.report());
        assert!(
            std::fs::read_to_string(&path)
                .unwrap()
                .starts_with("# a ball\n# body frame\n")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
