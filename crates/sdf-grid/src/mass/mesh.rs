//! Mass properties from a triangle mesh: of the solid a closed mesh bounds, by the
//! divergence theorem, and of a shell of given thickness over any mesh, from its area.

use super::{MassProperties, Moments};
use crate::error::{Result, SdfError};
use crate::math::{Matrix3, Real, na};
use crate::mesh::TriMesh;

/// The mass properties of the solid of unit density that a closed mesh bounds.
///
/// Exact for the polyhedron (to rounding): by the divergence theorem the solid is the sum
/// of the signed tetrahedra that join each triangle to a reference point, and each
/// tetrahedron's moments are known in closed form (Tonon 2004): over its corners `vᵢ`,
/// with `s = Σ vᵢ`, `∫ r rᵀ dV = V/20 (Σ vᵢ vᵢᵀ + s sᵀ)`. The reference point is the
/// centre of the mesh's bounding box, so that a body far from the origin loses no
/// precision.
///
/// A mesh wound inside out bounds the same solid ([`TriMesh::new`] accepts it and flips
/// its normals), and gives the same result.
///
/// # Errors
/// [`SdfError::OpenMesh`] for a mesh that is not closed and consistently oriented
/// ([`crate::MeshReport::is_closed`]); [`SdfError::NoVolume`] for a closed one whose
/// volume cancels to rounding, such as a surface folded back on itself.
pub fn solid_from_mesh(mesh: &TriMesh) -> Result<MassProperties> {
    let report = mesh.report();
    if !report.is_closed() {
        return Err(SdfError::OpenMesh {
            boundary_edges: report.boundary_edges,
            non_manifold_edges: report.non_manifold_edges,
            misoriented_edges: report.misoriented_edges,
        });
    }
    let bounds = mesh.bounds();
    let reference = na::center(&bounds.min, &bounds.max);
    let mut moments = Moments::ZERO;
    let mut unsigned = 0.0;
    for t in 0..mesh.triangles().len() {
        let [a, b, c] = mesh.triangle(t).map(|p| p - reference);
        let volume = a.dot(&b.cross(&c)) / 6.0;
        let s = a + b + c;
        let outer = a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose();
        moments.add(&Moments {
            volume,
            first: s * (volume / 4.0),
            second: outer * (volume / 20.0),
        });
        unsigned += volume.abs();
    }
    if moments.volume < 0.0 {
        moments = moments.scaled(-1.0);
    }
    // A volume this small against the tetrahedra it sums is cancellation, not a solid.
    if moments.volume <= 1e-12 * unsigned {
        return Err(SdfError::NoVolume {
            what: "the closed mesh",
            volume: moments.volume,
        });
    }
    Ok(moments.into_properties(&reference))
}

/// The mass properties of a shell of unit density and `thickness` metres laid over the
/// mesh as its mid-surface: volume `area × thickness`, so that a density times it is the
/// shell's mass and `density × thickness` its areal density (kg/m²).
///
/// Each triangle is a flat plate of its own: its area moments in closed form (over its
/// corners `vᵢ`, with `s = Σ vᵢ`, `∫ r rᵀ dA = A/12 (Σ vᵢ vᵢᵀ + s sᵀ)`) times the
/// thickness `t`, plus the plate's own moment through its thickness, `A t³/12 n nᵀ`. That
/// is exact for a flat mesh (a slab of that thickness). On a curved surface the terms odd
/// in the thickness cancel about the mid-surface, so the error is second order: on a ball
/// of radius `R`, `t²/(12 R²)` in volume and `5 t²/(12 R²)` in inertia. Any mesh will do,
/// open or closed: a closed one gives a hollow body.
///
/// # Errors
/// [`SdfError::NotPositive`] for a thickness that is not a positive finite number.
pub fn shell_from_mesh(mesh: &TriMesh, thickness: Real) -> Result<MassProperties> {
    if !(thickness.is_finite() && thickness > 0.0) {
        return Err(SdfError::NotPositive {
            what: "shell thickness (m)",
            value: thickness,
        });
    }
    let bounds = mesh.bounds();
    let reference = na::center(&bounds.min, &bounds.max);
    let mut moments = Moments::ZERO;
    for t in 0..mesh.triangles().len() {
        let [a, b, c] = mesh.triangle(t).map(|p| p - reference);
        let cross = (b - a).cross(&(c - a));
        let area = 0.5 * cross.norm();
        let n = cross.normalize();
        let volume = area * thickness;
        let s = a + b + c;
        let outer = a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose();
        let through: Matrix3 = n * n.transpose() * (thickness * thickness / 12.0);
        moments.add(&Moments {
            volume,
            first: s * (volume / 3.0),
            second: (outer / 12.0 + through) * volume,
        });
    }
    // TriMesh drops zero-area triangles and keeps at least one, so the volume is positive.
    Ok(moments.into_properties(&reference))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mass::solid_from_shape;
    use crate::math::{Point, Vector};
    use crate::mesh::tests::cube;
    use crate::shape::Shape;
    use rstest::rstest;
    use std::f64::consts::PI;

    #[test]
    fn an_open_mesh_is_refused() {
        let ball = TriMesh::icosphere(Point::origin(), 1.0, 2).unwrap();
        let mut triangles = ball.triangles().to_vec();
        triangles.pop();
        let open = TriMesh::new(ball.vertices().to_vec(), triangles).unwrap();
        let e = solid_from_mesh(&open).unwrap_err();
        assert!(
            matches!(
                e,
                SdfError::OpenMesh {
                    boundary_edges: 3,
                    non_manifold_edges: 0,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("3 boundary edges"), "{e}");
        // Its shell is still there.
        assert!(shell_from_mesh(&open, 0.01).unwrap().volume > 0.0);
    }

    #[test]
    fn a_closed_mesh_without_volume_is_refused() {
        let v = vec![
            Point::origin(),
            Point::new(1.0, 0.0, 0.0),
            Point::new(0.0, 1.0, 0.0),
        ];
        let folded = TriMesh::new(v, vec![[0, 1, 2], [0, 2, 1]]).unwrap();
        assert!(folded.report().is_closed());
        assert!(matches!(solid_from_mesh(&folded), Err(SdfError::NoVolume { .. })));
    }

    #[test]
    fn an_inside_out_mesh_bounds_the_same_solid() {
        let m = cube();
        let flipped: Vec<[u32; 3]> = m.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
        let f = TriMesh::new(m.vertices().to_vec(), flipped).unwrap();
        assert_eq!(solid_from_mesh(&f).unwrap(), solid_from_mesh(&m).unwrap());
    }

    /// A rectangle `a` by `b` metres in the z = 0 plane, centred at `center`, as two
    /// triangles.
    fn plate(center: Point, a: Real, b: Real) -> TriMesh {
        let v = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(x, y)| center + Vector::new(0.5 * a * x, 0.5 * b * y, 0.0))
            .to_vec();
        TriMesh::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
    }

    #[rstest]
    #[case::unit_square(1.0, 1.0, 1e-3)]
    #[case::long_strip(2.0, 0.25, 1e-2)]
    #[case::thick_square(1.0, 1.0, 0.2)]
    fn a_plate_shell_is_a_slab(#[case] a: Real, #[case] b: Real, #[case] t: Real) {
        let center = Point::new(0.3, -0.2, 1.5);
        let shell = shell_from_mesh(&plate(center, a, b), t).unwrap();
        let m = a * b * t;
        assert!((shell.volume - m).abs() < 1e-14 * m);
        assert!((shell.center - center).norm() < 1e-14);
        // The thin-plate moments with their thickness terms: m/12 (b² + t²), m/12 (a² + t²),
        // m/12 (a² + b²).
        let want = Vector::new(b * b + t * t, a * a + t * t, a * a + b * b) * (m / 12.0);
        let got = shell.inertia;
        assert!(
            (got - Matrix3::from_diagonal(&want)).norm() < 1e-13 * want.norm(),
            "{got}"
        );
        // Exactly the slab that the shell stands for.
        let slab = solid_from_shape(&Shape::Cuboid {
            min: center - Vector::new(0.5 * a, 0.5 * b, 0.5 * t),
            max: center + Vector::new(0.5 * a, 0.5 * b, 0.5 * t),
        })
        .unwrap();
        assert!((got - slab.inertia).norm() < 1e-11 * want.norm());
    }

    #[rstest]
    #[case::thin(0.01, 3e-4)]
    #[case::thick(0.1, 6e-3)]
    fn a_ball_shell_is_a_hollow_ball(#[case] t: Real, #[case] tolerance: Real) {
        let (r, center) = (1.0, Point::new(0.4, 0.1, -0.3));
        let shell = shell_from_mesh(&TriMesh::icosphere(center, r, 6).unwrap(), t).unwrap();
        let (outer, inner) = (r + 0.5 * t, r - 0.5 * t);
        let volume = 4.0 / 3.0 * PI * (outer.powi(3) - inner.powi(3));
        let inertia = Matrix3::from_diagonal_element(8.0 / 15.0 * PI * (outer.powi(5) - inner.powi(5)));
        let gaps = [
            (shell.volume - volume).abs() / volume,
            (shell.center - center).norm(),
            (shell.inertia - inertia).norm() / inertia.norm(),
        ];
        assert!(gaps.iter().all(|&g| g < tolerance), "{gaps:?}");
    }

    #[test]
    fn a_thickness_must_be_positive() {
        for bad in [0.0, -0.1, Real::NAN] {
            assert!(matches!(
                shell_from_mesh(&cube(), bad),
                Err(SdfError::NotPositive { .. })
            ));
        }
    }
}
