//! `sdf-grid` through its public API: exactness of analytic sampling, mesh distances in
//! the band, fast-sweeping error beyond it, signs, normals, band limits and determinism.

use rstest::rstest;
use sdf_grid::generate::{MeshSdfOptions, SignMode, mesh_to_grid, sample_shape};
use sdf_grid::math::{Aabb, Point, Real, Vector, na};
use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape, TriMesh};

use harness::reference::{
    angle_deg, mesh_distance, segment_distance, square_distance, square_patch, torus_mesh,
};

fn cube_spec(half: Real, n: usize) -> GridSpec {
    let h = 2.0 * half / (n - 1) as Real;
    GridSpec::new(Point::new(-half, -half, -half), h, [n; 3]).unwrap()
}

fn nodes(spec: &GridSpec) -> impl Iterator<Item = ([usize; 3], Point)> + '_ {
    let [nx, ny, nz] = spec.dims();
    (0..nz).flat_map(move |k| {
        (0..ny).flat_map(move |j| (0..nx).map(move |i| ([i, j, k], spec.node_position(i, j, k))))
    })
}

/// Exact distances written independently of `Shape::distance`.
fn box_reference(p: &Point, min: &Point, max: &Point) -> Real {
    let q = Point::new(
        p.x.clamp(min.x, max.x),
        p.y.clamp(min.y, max.y),
        p.z.clamp(min.z, max.z),
    );
    if q != *p {
        return (p - q).norm();
    }
    let faces = [
        p.x - min.x,
        max.x - p.x,
        p.y - min.y,
        max.y - p.y,
        p.z - min.z,
        max.z - p.z,
    ];
    -faces.iter().copied().fold(Real::INFINITY, Real::min)
}

/// An exact distance function written independently of `Shape::distance`.
type Reference = Box<dyn Fn(&Point) -> Real>;

#[rstest]
#[case::plane("plane")]
#[case::sphere("sphere")]
#[case::cuboid("cuboid")]
#[case::oriented_box("oriented_box")]
#[case::capsule("capsule")]
#[case::cylinder("cylinder")]
#[case::torus("torus")]
#[case::container("container")]
#[case::union("union")]
fn analytic_nodes_match_exact_distance(#[case] name: &str) {
    let c = Point::new(0.05, -0.1, 0.02);
    let rot = na::UnitQuaternion::from_euler_angles(0.3, -0.5, 0.9);
    let (shape, reference): (Shape, Reference) = match name {
        "plane" => {
            let n = Vector::new(0.3, 1.0, -0.2).normalize();
            (
                Shape::Plane {
                    point: c,
                    normal: n * 3.0,
                },
                Box::new(move |p| (p - c).dot(&n)),
            )
        }
        "sphere" => (
            Shape::Sphere {
                center: c,
                radius: 0.6,
            },
            Box::new(move |p| (p - c).norm() - 0.6),
        ),
        "cuboid" => {
            let (a, b) = (Point::new(-0.5, -0.3, -0.4), Point::new(0.4, 0.6, 0.2));
            (
                Shape::Cuboid { min: a, max: b },
                Box::new(move |p| box_reference(p, &a, &b)),
            )
        }
        "oriented_box" => {
            let half = Vector::new(0.5, 0.2, 0.3);
            let shape = Shape::OrientedBox {
                center: c,
                half_extents: half,
                rotation: rot,
            };
            let r = move |p: &Point| {
                let local = Point::from(rot.inverse_transform_vector(&(p - c)));
                box_reference(&local, &Point::from(-half), &Point::from(half))
            };
            (shape, Box::new(r))
        }
        "capsule" => {
            let (a, b) = (Point::new(-0.4, 0.1, 0.0), Point::new(0.3, -0.2, 0.25));
            (
                Shape::Capsule { a, b, radius: 0.2 },
                Box::new(move |p| segment_distance(p, &a, &b) - 0.2),
            )
        }
        "cylinder" => {
            // Along z, so the reference is a 2D box distance in (radial, z).
            let (a, b) = (Point::new(0.1, 0.0, -0.5), Point::new(0.1, 0.0, 0.4));
            let r = move |p: &Point| {
                let dr = (p.x - 0.1).hypot(p.y) - 0.35;
                let dz = (p.z + 0.05).abs() - 0.45;
                dr.max(0.0).hypot(dz.max(0.0)) + dr.max(dz).min(0.0)
            };
            (Shape::Cylinder { a, b, radius: 0.35 }, Box::new(r))
        }
        "torus" => {
            let shape = Shape::Torus {
                center: c,
                axis: Vector::y(),
                major_radius: 0.55,
                minor_radius: 0.2,
            };
            let r = move |p: &Point| {
                let q = p - c;
                (q.x.hypot(q.z) - 0.55).hypot(q.y) - 0.2
            };
            (shape, Box::new(r))
        }
        "container" => (
            Shape::Sphere {
                center: c,
                radius: 0.8,
            }
            .inverted(),
            Box::new(move |p| 0.8 - (p - c).norm()),
        ),
        "union" => {
            let (c1, c2) = (Point::new(-0.5, 0.0, 0.0), Point::new(0.5, 0.0, 0.0));
            let shape = Shape::Union(vec![
                Shape::Sphere {
                    center: c1,
                    radius: 0.3,
                },
                Shape::Sphere {
                    center: c2,
                    radius: 0.3,
                },
            ]);
            (
                shape,
                Box::new(move |p| ((p - c1).norm() - 0.3).min((p - c2).norm() - 0.3)),
            )
        }
        _ => unreachable!(),
    };
    let spec = GridSpec::new(Point::new(-1.0, -0.9, -1.1), 0.05, [41, 37, 45]).unwrap();
    let grid = sample_shape(&shape, spec).unwrap();
    assert_eq!(grid.kind(), FieldKind::Signed);
    let worst = nodes(&spec)
        .map(|([i, j, k], p)| (grid.node_value(i, j, k) - reference(&p)).abs())
        .fold(0.0, Real::max);
    assert!(worst <= 1e-12, "{name}: node error {worst:e}");
}

/// The largest gap between a flat-faceted sphere and the true sphere: how far the
/// facet nearest the centre sits inside the radius.
fn chordal_error(mesh: &TriMesh, center: &Point, radius: Real) -> Real {
    radius - mesh_distance(mesh, center)
}

#[test]
fn band_values_are_exact_mesh_distances() {
    let meshes = [
        TriMesh::icosphere(Point::new(0.03, -0.02, 0.01), 0.7, 2).unwrap(),
        torus_mesh(0.6, 0.22, 24, 12),
    ];
    for mesh in &meshes {
        let spec = cube_spec(1.0, 33);
        let h = spec.cell_size();
        let (grid, report) = mesh_to_grid(mesh, spec, &MeshSdfOptions::default()).unwrap();
        assert_eq!(report.kind, FieldKind::Signed);
        let mut checked = 0;
        for ([i, j, k], p) in nodes(&spec) {
            let exact = mesh_distance(mesh, &p);
            if exact <= 3.0 * h {
                let got = grid.node_value(i, j, k).abs();
                assert!(
                    (got - exact).abs() <= 1e-9 * h,
                    "node {i},{j},{k}: {got} vs {exact}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, report.band_nodes);
    }
}

/// An icosphere of radius R at h = R/32 deviates from the true sphere by no more than its
/// own chordal error in the band; beyond the band the fast-sweeping error stays within the
/// bounds measured for `docs/accuracy.md`.
#[test]
fn icosphere_matches_the_true_sphere() {
    let r = 1.0;
    let c = Point::origin();
    let mesh = TriMesh::icosphere(c, r, 4).unwrap();
    let chordal = chordal_error(&mesh, &c, r);
    let h = r / 32.0;
    let spec = GridSpec::new(Point::new(-1.5, -1.5, -1.5), h, [97; 3]).unwrap();
    let (grid, _) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default()).unwrap();
    let (mut band, mut outside, mut inside) = (0.0f64, 0.0f64, 0.0f64);
    for ([i, j, k], p) in nodes(&spec) {
        let exact = (p - c).norm() - r;
        let e = (grid.node_value(i, j, k) - exact).abs();
        if exact.abs() <= 3.0 * h - chordal {
            band = band.max(e);
        } else if exact > 0.0 {
            outside = outside.max(e);
        } else {
            inside = inside.max(e);
        }
    }
    assert!(
        band <= chordal + 1e-12,
        "band error {band} > chordal error {chordal}"
    );
    assert!(outside <= 0.6 * h, "outside the band: {} h", outside / h);
    assert!(inside <= 1.5 * h, "inside the band: {} h", inside / h);
}

/// The sign of every node agrees with the generalized winding number, for a convex
/// mesh, a non-convex torus, and a cube with sharp edges and corners.
#[rstest]
#[case::icosphere(TriMesh::icosphere(Point::new(0.01, 0.02, -0.03), 0.8, 3).unwrap())]
#[case::torus(torus_mesh(0.6, 0.25, 32, 16))]
#[case::cube(cube_mesh(0.55))]
fn signs_follow_the_winding_number(#[case] mesh: TriMesh) {
    let spec = cube_spec(1.0, 29);
    let (grid, _) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default()).unwrap();
    for ([i, j, k], p) in nodes(&spec) {
        let v = grid.node_value(i, j, k);
        if v.abs() < 1e-9 {
            continue;
        }
        let inside = mesh.winding_number(&p) > 0.5;
        assert_eq!(v < 0.0, inside, "node {p:?}: value {v}");
    }
}

/// An axis-aligned cube of half edge `half`, as 12 triangles; its corners sit between
/// grid nodes so that nodes see edges and corners from every side.
fn cube_mesh(half: Real) -> TriMesh {
    let v: Vec<Point> = (0..8)
        .map(|i| {
            let s = |b: u32| if i & b != 0 { half } else { -half };
            Point::new(s(1) + 0.013, s(2) - 0.007, s(4) + 0.004)
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    TriMesh::new(v, t).unwrap()
}

/// A sphere with a small hole still gets the right sign away from the hole.
#[test]
fn small_hole_keeps_signs_away_from_it() {
    let full = TriMesh::icosphere(Point::origin(), 0.8, 3).unwrap();
    // Drop the triangles around the +x pole.
    let keep: Vec<[u32; 3]> = (0..full.triangles().len())
        .filter(|&t| {
            let [a, b, c] = full.triangle(t);
            let centroid = (a.coords + b.coords + c.coords) / 3.0;
            centroid.x < 0.78
        })
        .map(|t| full.triangles()[t])
        .collect();
    let dropped = full.triangles().len() - keep.len();
    assert!((1..=12).contains(&dropped), "dropped {dropped}");
    let holed = TriMesh::new(full.vertices().to_vec(), keep).unwrap();
    assert!(!holed.report().is_closed());
    let spec = cube_spec(1.0, 41);
    let h = spec.cell_size();
    let auto = mesh_to_grid(&holed, spec, &MeshSdfOptions::default()).unwrap();
    assert_eq!(
        auto.1.kind,
        FieldKind::Unsigned,
        "an open mesh defaults to unsigned"
    );
    let (grid, report) = mesh_to_grid(
        &holed,
        spec,
        &MeshSdfOptions::default().with_sign(SignMode::Signed),
    )
    .unwrap();
    assert_eq!(report.kind, FieldKind::Signed);
    let hole = Point::new(0.8, 0.0, 0.0);
    for ([i, j, k], p) in nodes(&spec) {
        let exact = p.coords.norm() - 0.8;
        if (p - hole).norm() > 0.4 + 3.0 * h && exact.abs() > 0.05 {
            assert_eq!(grid.node_value(i, j, k) < 0.0, exact < 0.0, "node {p:?}");
        }
    }
}

/// Open meshes give an unsigned field that is the exact distance in the band.
#[test]
fn open_patch_is_unsigned_and_exact_in_the_band() {
    let mesh = square_patch(0.013, 0.5, 6);
    let spec = cube_spec(1.0, 33);
    let h = spec.cell_size();
    let (grid, report) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default()).unwrap();
    assert_eq!(report.kind, FieldKind::Unsigned);
    assert!(report.mesh.boundary_edges > 0);
    let mut far = 0.0f64;
    for ([i, j, k], p) in nodes(&spec) {
        let v = grid.node_value(i, j, k);
        assert!(v >= 0.0);
        let exact = square_distance(&p, 0.013, 0.5);
        if exact <= 3.0 * h {
            assert!((v - exact).abs() <= 1e-9 * h, "{p:?}: {v} vs {exact}");
        } else {
            far = far.max((v - exact).abs());
        }
    }
    // First-order sweeping overestimates around the rim's convex edges and corners.
    assert!(far <= 1.0 * h, "beyond the band: {} h", far / h);
}

/// Band-limited generation: values equal the full field where it is below the cap, and
/// are clamped, never above the true distance, elsewhere.
#[test]
fn band_limit_clamps_to_a_lower_bound() {
    let mesh = TriMesh::icosphere(Point::origin(), 0.7, 3).unwrap();
    let spec = cube_spec(1.0, 41);
    let h = spec.cell_size();
    let (full, _) = mesh_to_grid(&mesh, spec, &MeshSdfOptions::default()).unwrap();
    for cap_cells in [2.0, 5.0] {
        let cap = cap_cells * h;
        let (lim, report) =
            mesh_to_grid(&mesh, spec, &MeshSdfOptions::default().with_max_distance(cap)).unwrap();
        assert!(report.clamped_nodes > 0);
        assert_eq!(
            report.sweep.is_none(),
            cap_cells <= 3.0,
            "no sweep is needed inside the band"
        );
        for (a, b) in full.values().iter().zip(lim.values()) {
            assert!(b.abs() <= cap);
            assert_eq!(a.signum(), b.signum());
            if a.abs() < cap {
                assert_eq!(a, b);
            } else {
                assert_eq!(b.abs(), cap);
            }
        }
    }
}

/// Surface normals from the gradient, against the exact sphere normal, per cell size.
/// The bounds are the measured maxima of `docs/accuracy.md` with a little room.
#[rstest]
#[case(16.0, 2.5, 1.0)]
#[case(32.0, 1.5, 0.5)]
#[case(64.0, 1.0, 0.3)]
fn normals_from_the_gradient(
    #[case] cells_per_radius: Real,
    #[case] analytic_deg: Real,
    #[case] central_deg: Real,
) {
    let r = 0.5;
    let h = r / cells_per_radius;
    let sphere = Shape::Sphere {
        center: Point::new(0.0011, -0.0007, 0.0003),
        radius: r,
    };
    let spec = GridSpec::covering(
        &Aabb::new(Point::new(-0.6, -0.6, -0.6), Point::new(0.6, 0.6, 0.6)),
        h,
    )
    .unwrap();
    let grid = sample_shape(&sphere, spec).unwrap();
    let (worst_a, worst_c) = surface_normal_errors(&grid, r, 4000);
    assert!(worst_a <= analytic_deg, "analytic gradient: {worst_a}°");
    assert!(worst_c <= central_deg, "central gradient: {worst_c}°");
    assert!(worst_c < worst_a);
}

/// Largest angle errors (degrees) of the analytic and central gradients at seeded points
/// on the sphere of radius `r` about the grid's sphere centre.
fn surface_normal_errors(grid: &SdfGrid, r: Real, samples: usize) -> (Real, Real) {
    use rand::{Rng, SeedableRng};
    let c = Point::new(0.0011, -0.0007, 0.0003);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut a, mut b) = (0.0f64, 0.0f64);
    for _ in 0..samples {
        let d = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if d.norm() < 1e-3 {
            continue;
        }
        let n = d.normalize();
        let p = c + n * r;
        a = a.max(angle_deg(&grid.gradient(&p), &n));
        b = b.max(angle_deg(&grid.gradient_central(&p), &n));
    }
    (a, b)
}

#[test]
fn generation_is_deterministic_across_thread_counts() {
    let mesh = torus_mesh(0.6, 0.25, 32, 16);
    let spec = cube_spec(1.0, 37);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| mesh_to_grid(&mesh, spec, &MeshSdfOptions::default()).unwrap().0)
    };
    let one = run(1);
    let two = run(2);
    assert!(
        one.values()
            .iter()
            .zip(two.values())
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let m = TriMesh::icosphere(Point::origin(), 0.5, 1).unwrap();
    let mut tris = m.triangles().to_vec();
    tris.push([0, 0, 1]);
    tris.push([2, 3, 3]);
    let mut verts = m.vertices().to_vec();
    // Three collinear points.
    verts.extend([
        Point::new(2.0, 0.0, 0.0),
        Point::new(2.5, 0.0, 0.0),
        Point::new(3.0, 0.0, 0.0),
    ]);
    let n = verts.len() as u32;
    tris.push([n - 3, n - 2, n - 1]);
    let mesh = TriMesh::new(verts, tris).unwrap();
    assert_eq!(mesh.report().degenerate_triangles, 3);
    assert!(mesh.report().is_closed());
}

#[test]
fn generation_refuses_bad_requests() {
    let mesh = TriMesh::icosphere(Point::origin(), 0.5, 1).unwrap();
    let huge = GridSpec::new(Point::origin(), 0.001, [5000, 5000, 5000]).unwrap();
    let e = mesh_to_grid(&mesh, huge, &MeshSdfOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("GiB") || e.to_string().contains("TiB"),
        "{e}"
    );
    let far = GridSpec::new(Point::new(10.0, 10.0, 10.0), 0.1, [8, 8, 8]).unwrap();
    assert!(mesh_to_grid(&mesh, far, &MeshSdfOptions::default()).is_err());
    let spec = cube_spec(1.0, 9);
    assert!(mesh_to_grid(&mesh, spec, &MeshSdfOptions::default().with_band_cells(0.5)).is_err());
    assert!(mesh_to_grid(&mesh, spec, &MeshSdfOptions::default().with_max_distance(-1.0)).is_err());
    assert!(
        sample_shape(
            &Shape::Sphere {
                center: Point::origin(),
                radius: f64::NAN
            },
            spec
        )
        .is_err()
    );
}

/// The Lipschitz constant bounds the interpolant's differences everywhere, including
/// outside the grid, and lies between 1 and sqrt(3) for sampled distance fields.
#[test]
fn lipschitz_bound_holds_and_is_tight() {
    use rand::{Rng, SeedableRng};
    let mesh = torus_mesh(0.6, 0.25, 32, 16);
    let (mesh_grid, _) = mesh_to_grid(&mesh, cube_spec(1.0, 33), &MeshSdfOptions::default()).unwrap();
    let sphere = sample_shape(
        &Shape::Sphere {
            center: Point::origin(),
            radius: 0.5,
        },
        cube_spec(1.0, 33),
    )
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
    for grid in [&mesh_grid, &sphere] {
        let l = grid.lipschitz();
        // Cells at a kink of the distance (the medial axis) carry the largest bound: next
        // to the centre of a sampled sphere the interpolant really is sqrt(3) steep.
        assert!(l >= 1.0 && l <= 3f64.sqrt() + 1e-12, "Lipschitz constant {l}");
        for _ in 0..20_000 {
            let mut p = || {
                Point::new(
                    rng.random_range(-1.3..1.3),
                    rng.random_range(-1.3..1.3),
                    rng.random_range(-1.3..1.3),
                )
            };
            let (a, b) = (p(), p());
            let (a, b) = (a, a + (b - a) * rng.random_range(0.0..0.2));
            assert!(
                (grid.distance(&a) - grid.distance(&b)).abs() <= l * (a - b).norm() * (1.0 + 1e-12) + 1e-15
            );
        }
    }
}

/// A triangle soup (every triangle with its own copies of its corners, as raw STL and
/// UV-seamed OBJ files have) is welded back into a closed mesh and gets a signed field.
#[test]
fn triangle_soup_is_welded_and_signed() {
    let m = TriMesh::icosphere(Point::origin(), 0.6, 2).unwrap();
    let mut verts = Vec::new();
    let mut tris = Vec::new();
    for t in 0..m.triangles().len() {
        let base = verts.len() as u32;
        verts.extend(m.triangle(t));
        tris.push([base, base + 1, base + 2]);
    }
    let soup = TriMesh::new(verts, tris).unwrap();
    assert_eq!(
        soup.report().welded_vertices,
        3 * m.triangles().len() - m.vertices().len()
    );
    assert!(soup.report().is_closed());
    let (grid, report) = mesh_to_grid(&soup, cube_spec(1.0, 17), &MeshSdfOptions::default()).unwrap();
    assert_eq!(report.kind, FieldKind::Signed);
    assert!(grid.distance(&Point::origin()) < -0.5);
}
