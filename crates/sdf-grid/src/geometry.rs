//! A body's true geometry, converted once from its description: an analytic shape or a
//! shared triangle mesh, and which side of it is solid. Data only: grids are generated
//! from its shape or mesh by [`crate::generate`], and tests of particles against it live
//! with the particles.

use std::sync::Arc;

use crate::error::{Result, SdfError};
use crate::math::Aabb;
use crate::mesh::TriMesh;
use crate::shape::Shape;

/// The surface of a body, world frame, metres.
#[derive(Clone, Debug)]
pub enum Surface {
    /// An analytic shape, with its exact signed distance ([`Shape::distance`]). Never a
    /// [`Shape::Invert`] at the top: a container says [`Side::Inverted`] instead.
    Shape(Shape),
    /// A triangle mesh, shared by all that use the body (a mesh file is read once).
    Mesh(Arc<TriMesh>),
}

impl Surface {
    /// Checks the surface on its own: a shape whose parameters describe one (see
    /// [`Shape::validate`]), not a complement at the top, and for a plane a normal whose
    /// length is finite as well as non-zero (it is normalised). A mesh was checked when it
    /// was built.
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] saying what is wrong.
    pub fn validate(&self) -> Result<()> {
        let Surface::Shape(shape) = self else {
            return Ok(());
        };
        shape.validate()?;
        match shape {
            Shape::Invert(_) => Err(SdfError::InvalidShape(
                "a complement is a container: give the shape itself with Side::Inverted".into(),
            )),
            Shape::Plane { normal, .. } if !normal.norm().is_finite() => Err(SdfError::InvalidShape(
                format!("plane needs a normal of finite length, got {normal:?}"),
            )),
            _ => Ok(()),
        }
    }

    /// A box holding the surface (world frame, metres), or `None` for an unbounded one (a
    /// plane, or a shape that holds one).
    pub fn bounds(&self) -> Option<Aabb> {
        match self {
            Surface::Shape(shape) => shape.bounds(),
            Surface::Mesh(mesh) => Some(mesh.bounds()),
        }
    }
}

/// Which side of a [`Surface`] is solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// Solid inside the shape: behind a plane, inside a closed mesh.
    Solid,
    /// Solid outside the shape: a container.
    Inverted,
    /// No solid: a surface of zero thickness with free space on both sides, such as a
    /// membrane or an open mesh. Its distance field is unsigned.
    Shell,
}

impl Side {
    /// Whether the surface bounds a solid (on either side), so that its distance is signed.
    pub fn is_solid(self) -> bool {
        self != Side::Shell
    }
}

/// A body's geometry: a surface and its solid side, in the world frame (metres).
///
/// Built only by [`Geometry::new`], so every value describes a body that can exist; the
/// grid generation and the tests against particles take it as it is.
#[derive(Clone, Debug)]
pub struct Geometry {
    surface: Surface,
    side: Side,
}

impl Geometry {
    /// The geometry of `surface` with `side` solid, once both make sense together.
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] for a surface that [`Surface::validate`] refuses, and
    /// for one that has no inside to be solid: a flat box (a rectangle) or a mesh that is
    /// not closed and consistently oriented ([`crate::MeshReport::is_closed`]), unless it is
    /// a [`Side::Shell`].
    pub fn new(surface: Surface, side: Side) -> Result<Self> {
        surface.validate()?;
        if side.is_solid() {
            match &surface {
                Surface::Shape(Shape::Cuboid { min, max }) if (0..3).any(|a| min[a] == max[a]) => {
                    return Err(SdfError::InvalidShape(
                        "a flat box (a rectangle) has no inside and cannot bound a solid".into(),
                    ));
                }
                Surface::Mesh(mesh) if !mesh.report().is_closed() => {
                    let r = mesh.report();
                    return Err(SdfError::InvalidShape(format!(
                        "the mesh is open ({} boundary edges, {} non-manifold, {} misoriented) and \
                         cannot bound a solid",
                        r.boundary_edges, r.non_manifold_edges, r.misoriented_edges
                    )));
                }
                _ => {}
            }
        }
        Ok(Self { surface, side })
    }

    /// The surface.
    pub fn surface(&self) -> &Surface {
        &self.surface
    }

    /// Which side of the surface is solid.
    pub fn side(&self) -> Side {
        self.side
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Point, Vector};

    fn p(x: f64, y: f64, z: f64) -> Point {
        Point::new(x, y, z)
    }

    fn cuboid(max: Point) -> Surface {
        Surface::Shape(Shape::Cuboid {
            min: p(0.0, 0.0, 0.0),
            max,
        })
    }

    #[test]
    fn a_rectangle_is_a_shell_only_and_a_line_nothing() {
        let rectangle = p(1.0, 0.0, 1.0);
        assert!(Geometry::new(cuboid(rectangle), Side::Shell).is_ok());
        for side in [Side::Solid, Side::Inverted] {
            let e = Geometry::new(cuboid(rectangle), side).unwrap_err().to_string();
            assert!(e.contains("flat box"), "{e}");
        }
        let line = p(1.0, 0.0, 0.0);
        for side in [Side::Solid, Side::Inverted, Side::Shell] {
            assert!(matches!(
                Geometry::new(cuboid(line), side),
                Err(SdfError::InvalidShape(_))
            ));
        }
    }

    #[test]
    fn an_open_mesh_is_a_shell_only() {
        let ball = TriMesh::icosphere(Point::origin(), 1.0, 1).unwrap();
        let mut triangles = ball.triangles().to_vec();
        triangles.pop();
        let open = Arc::new(TriMesh::new(ball.vertices().to_vec(), triangles).unwrap());
        let closed = Arc::new(ball);
        for side in [Side::Solid, Side::Inverted, Side::Shell] {
            assert!(Geometry::new(Surface::Mesh(closed.clone()), side).is_ok());
        }
        assert!(Geometry::new(Surface::Mesh(open.clone()), Side::Shell).is_ok());
        let e = Geometry::new(Surface::Mesh(open), Side::Solid)
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 boundary edges"), "{e}");
    }

    #[test]
    fn planes_need_a_usable_normal_and_complements_a_side() {
        let plane = |normal: Vector| {
            Surface::Shape(Shape::Plane {
                point: Point::origin(),
                normal,
            })
        };
        assert!(Geometry::new(plane(Vector::y()), Side::Inverted).is_ok());
        assert!(Geometry::new(plane(Vector::zeros()), Side::Solid).is_err());
        let e = Geometry::new(plane(Vector::repeat(1e300)), Side::Solid)
            .unwrap_err()
            .to_string();
        assert!(e.contains("finite length"), "{e}");
        let ball = Shape::Sphere {
            center: Point::origin(),
            radius: 1.0,
        };
        assert!(Geometry::new(Surface::Shape(ball.clone().inverted()), Side::Solid).is_err());
        let container = Geometry::new(Surface::Shape(ball), Side::Inverted).unwrap();
        assert_eq!(container.side(), Side::Inverted);
        assert!(container.surface().bounds().is_some());
    }
}
