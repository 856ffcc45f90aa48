//! The leak counter against each kind of body, and its tests against brute force and
//! against each other; `moving` has those of moving bodies.

mod moving;

use super::*;
use crate::body::{BodyDesc, LoadedBody, build_body, parse_body};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rstest::rstest;
use sdf_grid::generate::sample_shape;
use sdf_grid::{GridSpec, TriMesh};
use std::path::Path;

/// A step length for bodies that do not move, whose verdicts it does not change, seconds.
const DT: Real = 1e-3;

fn p(x: Real, y: Real, z: Real) -> Point {
    Point::new(x, y, z)
}

fn body_in(json: &str, base: &Path) -> LoadedBody {
    let src = base.join("body.json");
    build_body(parse_body(json, &src).unwrap(), base, &src).unwrap()
}

fn body(json: &str) -> LoadedBody {
    body_in(json, Path::new("."))
}

fn counter(bodies: &[LoadedBody]) -> LeakCounter {
    let names: Vec<String> = (0..bodies.len()).map(|k| format!("body{k}")).collect();
    let bodies: Vec<LeakBody> = bodies.iter().zip(&names).map(|(b, n)| b.leak_body(n)).collect();
    LeakCounter::new(&bodies, LeakOptions::default()).unwrap()
}

/// Records one step of particles 0, 1, ... moving along `segments`.
fn step(c: &mut LeakCounter, segments: &[(Point, Point)]) -> usize {
    let ids: Vec<u32> = (0..segments.len() as u32).collect();
    let previous: Vec<Point> = segments.iter().map(|s| s.0).collect();
    let current: Vec<Point> = segments.iter().map(|s| s.1).collect();
    c.record(&ids, &previous, &current, 0.0, DT).unwrap()
}

/// A fresh directory under the system's temporary directory.
fn temp_dir(tag: &str) -> std::path::PathBuf {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("thinwall-leaks-{tag}-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_obj(dir: &Path, name: &str, vertices: &[[Real; 3]], faces: &[[u32; 3]]) {
    let mut text = String::new();
    for v in vertices {
        text += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in faces {
        text += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    std::fs::write(dir.join(name), text).unwrap();
}

/// The corners of the box `min..max`, index `x + 2 y + 4 z` (each bit: low or high).
fn corners(min: [Real; 3], max: [Real; 3]) -> Vec<[Real; 3]> {
    (0..8)
        .map(|i| {
            let pick = |a: usize| if i >> a & 1 == 0 { min[a] } else { max[a] };
            [pick(0), pick(1), pick(2)]
        })
        .collect()
}

/// The six faces of a box over [`corners`], two outward triangles each, lid (+y) last.
const BOX_FACES: [[u32; 3]; 12] = [
    [0, 4, 6],
    [0, 6, 2],
    [1, 3, 7],
    [1, 7, 5],
    [0, 1, 5],
    [0, 5, 4],
    [0, 2, 3],
    [0, 3, 1],
    [4, 5, 7],
    [4, 7, 6],
    [2, 6, 7],
    [2, 7, 3],
];

const MEMBRANE: &str = r#"{"shape": {"kind": "box", "min": [-0.5, 0, -0.5], "max": [0.5, 0, 0.5]},
    "shell": true, "thickness": 0.01, "cell_size": 0.02}"#;

/// The membrane y = 0, |x|, |z| <= 0.5 m, on its own grid (the body's default domain
/// would be the rectangle plus a margin; this one is fixed so the tests do not depend on it).
fn membrane() -> LoadedBody {
    let desc = parse_body(MEMBRANE, Path::new("membrane.json")).unwrap();
    let rect = Shape::Cuboid {
        min: p(-0.5, 0.0, -0.5),
        max: p(0.5, 0.0, 0.5),
    };
    let spec = GridSpec::covering(&Aabb::new(p(-0.7, -0.2, -0.7), p(0.7, 0.2, 0.7)), 0.02).unwrap();
    let [nx, ny, nz] = spec.dims();
    let mut values = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                values.push(rect.distance(&spec.node_position(i, j, k)).abs());
            }
        }
    }
    LoadedBody {
        desc,
        geometry: Geometry::new(Surface::Shape(rect), Side::Shell).unwrap(),
        grid: SdfGrid::from_values(spec, FieldKind::Unsigned, values).unwrap(),
        mesh_file: None,
    }
}

#[test]
fn point_types_agree() {
    // The runner passes `sph_core::Point`s: the same nalgebra type.
    let q: sph_core::Point = sph_core::Point::new(1.0, 2.0, 3.0);
    let r: Point = q;
    assert_eq!(r.y, 2.0);
}

#[test]
fn a_flat_box_builds_as_a_shell_only() {
    let desc = parse_body(MEMBRANE, Path::new("membrane.json")).unwrap();
    let built = build_body(desc.clone(), Path::new("."), Path::new("membrane.json")).unwrap();
    assert_eq!(built.grid.kind(), FieldKind::Unsigned);
    let mut counter = LeakCounter::new(&[built.leak_body("m")], LeakOptions::default()).unwrap();
    let n = counter
        .record(&[0], &[p(0.0, 0.05, 0.0)], &[p(0.0, -0.05, 0.0)], 0.0, DT)
        .unwrap();
    assert_eq!(n, 1);
    let solid = BodyDesc { shell: false, ..desc };
    let e = build_body(solid, Path::new("."), Path::new("membrane.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("shell"), "{e}");
}

#[rstest]
#[case::through_the_middle(p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0), 1)]
#[case::through_near_the_edge(p(0.499, 0.05, 0.2), p(0.499, -0.05, 0.2), 1)]
#[case::upwards(p(0.1, -0.01, 0.1), p(0.1, 0.01, 0.1), 1)]
#[case::long_and_oblique(p(-0.9, 0.3, 0.0), p(0.9, -0.3, 0.1), 1)]
#[case::ends_on_it(p(0.0, 0.05, 0.0), p(0.0, 0.0, 0.0), 1)]
#[case::slides_onto_it_in_its_plane(p(0.6, 0.0, 0.0), p(0.4, 0.0, 0.0), 1)]
#[case::beside_the_edge(p(0.501, 0.05, 0.0), p(0.501, -0.05, 0.0), 0)]
#[case::around_the_edge(p(0.45, 0.05, 0.0), p(0.65, -0.05, 0.0), 0)]
#[case::around_a_corner(p(0.45, 0.05, 0.45), p(0.6, -0.05, 0.6), 0)]
#[case::resting_at_thickness_above(p(0.1, 0.01, 0.0), p(0.102, 0.01, 0.001), 0)]
#[case::resting_at_thickness_below(p(0.1, -0.01, 0.0), p(0.1, -0.0099, 0.0), 0)]
#[case::still(p(0.1, 0.01, 0.0), p(0.1, 0.01, 0.0), 0)]
#[case::slides_beside_it_in_its_plane(p(0.6, 0.0, 0.0), p(0.7, 0.0, 0.0), 0)]
fn membrane_segments(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
    let mut c = counter(&[membrane()]);
    assert_eq!(step(&mut c, &[(a, b)]), leaks);
    // The same particle crossing again is not counted again.
    assert_eq!(step(&mut c, &[(b, a)]), 0);
    assert_eq!(step(&mut c, &[(a, b)]), 0);
    assert_eq!(c.leaked(), vec![("body0".to_string(), leaks)]);
    assert_eq!(c.leaked_ids(), vec![if leaks == 1 { vec![0] } else { vec![] }]);
}

#[test]
fn going_around_the_membrane_in_steps_is_no_leak() {
    let mut c = counter(&[membrane()]);
    let path = [
        p(0.3, 0.01, 0.0),
        p(0.45, 0.03, 0.0),
        p(0.55, 0.01, 0.0),
        p(0.56, -0.02, 0.0),
        p(0.45, -0.03, 0.0),
        p(0.3, -0.01, 0.0),
    ];
    for w in path.windows(2) {
        assert_eq!(step(&mut c, &[(w[0], w[1])]), 0);
    }
    assert_eq!(step(&mut c, &[(path[5], path[0])]), 1);
}

const PLATE: &str = r#"{"shape": {"kind": "box", "min": [-0.5, -0.005, -0.5], "max": [0.5, 0.005, 0.5]},
    "cell_size": 0.02}"#;

/// A solid plate 0.01 m thick on a 2 cm grid (tolerance 5 mm, the plate's half
/// thickness: no depth inside it exceeds the tolerance, so only passages count).
#[rstest]
#[case::tunnels(p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0), 1)]
#[case::tunnels_upwards(p(0.2, -0.03, 0.1), p(0.21, 0.03, 0.1), 1)]
#[case::tunnels_obliquely(p(-0.1, 0.03, 0.0), p(0.1, -0.03, 0.05), 1)]
#[case::ends_past_the_middle(p(0.0, 0.02, 0.0), p(0.0, -0.001, 0.0), 1)]
#[case::stops_short_of_the_middle(p(0.0, 0.02, 0.0), p(0.0, 0.001, 0.0), 0)]
#[case::dips_in(p(0.0, 0.01, 0.0), p(0.01, 0.001, 0.0), 0)]
#[case::rests_on_top(p(0.0, 0.005, 0.0), p(0.003, 0.005, 0.001), 0)]
#[case::slides_just_inside(p(0.0, 0.0049, 0.0), p(0.003, 0.0049, 0.0), 0)]
#[case::beside_the_edge(p(0.51, 0.05, 0.0), p(0.51, -0.05, 0.0), 0)]
#[case::clips_the_corner(p(0.49, 0.006, 0.0), p(0.52, -0.004, 0.0), 0)]
#[case::down_the_side_face(p(-0.5, 0.1, 0.0), p(-0.5, -0.1, 0.0), 0)]
#[case::along_the_top_edge(p(-0.6, 0.005, 0.5), p(0.6, 0.005, 0.5), 0)]
#[case::across_the_top_face(p(-0.6, 0.005, 0.0), p(0.6, 0.005, 0.0), 0)]
fn thin_plate(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
    let mut c = counter(&[body(PLATE)]);
    assert_eq!(step(&mut c, &[(a, b)]), leaks);
}

#[rstest]
#[case::within_tolerance(0.0, p(0.0, 0.02, 0.0), p(0.0, -0.004, 0.0), 0)]
#[case::deeper_than_tolerance(0.0, p(0.0, 0.02, 0.0), p(0.0, -0.006, 0.0), 1)]
#[case::resting_within_tolerance(0.0, p(0.0, 0.0, -0.004), p(0.001, 0.0, -0.004), 0)]
#[case::ends_deep_inside(0.0, p(0.0, 0.02, 0.0), p(0.0, -0.3, 0.0), 1)]
#[case::container_resting(1.0, p(0.499, 0.0, 0.0), p(0.5001, 0.001, 0.0), 0)]
#[case::container_escape(1.0, p(0.49, 0.0, 0.0), p(0.51, 0.0, 0.0), 1)]
#[case::container_inside(1.0, p(0.0, 0.0, 0.0), p(0.3, 0.3, 0.0), 0)]
fn spheres_solid_and_container(
    #[case] invert: Real,
    #[case] a: Point,
    #[case] b: Point,
    #[case] leaks: usize,
) {
    // A ball of radius 0.5 m (or a container: solid outside it), h = 2 cm, tol = 5 mm;
    // for the ball the cases sit at its top (y = 0.5) shifted down by 0.5.
    let json = format!(
        r#"{{"shape": {{"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}}, "invert": {}}}"#,
        invert == 1.0
    );
    let up = Vector::new(0.0, if invert == 1.0 { 0.0 } else { 0.5 }, 0.0);
    let mut c = counter(&[body(&json)]);
    assert_eq!(step(&mut c, &[(a + up, b + up)]), leaks);
}

#[test]
fn resting_on_the_grid_surface_of_a_sphere_is_no_leak() {
    let ball = body(r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}}"#);
    // Points on the grid's interpolated surface (grid value 0), by bisection outwards.
    let on_surface = |dir: Vector| {
        let (mut lo, mut hi) = (0.3, 0.7);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if ball.grid.distance(&(Point::origin() + dir * mid)) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Point::origin() + dir * lo
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut segments = Vec::new();
    let mut worst: Real = 0.0;
    for _ in 0..2000 {
        let dir = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize();
        let tangent = dir.cross(&Vector::new(0.3, 0.5, 0.7)).normalize();
        // Sliding up to 1 cm (half a cell) along the surface.
        let moved = (dir + tangent * rng.random_range(0.0..0.02)).normalize();
        let (a, b) = (on_surface(dir), on_surface(moved));
        worst = worst.max(0.5 - a.coords.norm());
        segments.push((a, b));
    }
    assert!(worst > 0.0, "some grid surface points lie inside the true sphere");
    let mut c = counter(&[ball]);
    assert_eq!(step(&mut c, &segments), 0);
    // The same particles pushed 6 mm in (beyond the 5 mm tolerance) all count.
    let pushed: Vec<_> = segments
        .iter()
        .map(|(a, b)| (*a, b + (Point::origin() - b) * 0.012))
        .collect();
    assert_eq!(step(&mut c, &pushed), segments.len());
}

#[rstest]
#[case::inside_to_outside(p(0.0, 0.0, 0.0), p(0.6, 0.0, 0.0), 1)]
#[case::outside_to_inside(p(0.0, 0.7, 0.0), p(0.0, 0.45, 0.0), 1)]
#[case::chord_through_both_sides(p(-0.7, 0.1, 0.0), p(0.7, 0.1, 0.0), 1)]
#[case::chord_through_a_cap(p(-0.2, 0.49, 0.0), p(0.2, 0.49, 0.0), 1)]
#[case::inside(p(0.0, 0.0, 0.0), p(0.3, 0.3, 0.0), 0)]
#[case::outside_missing(p(-0.7, 0.51, 0.0), p(0.7, 0.51, 0.0), 0)]
#[case::long_chord_inside(p(0.49, 0.0, 0.0), p(0.0, 0.49, 0.0), 0)]
#[case::resting_at_thickness_outside(p(0.51, 0.0, 0.0), p(0.5099, 0.01, 0.0), 0)]
#[case::resting_inside(p(0.49, 0.0, 0.0), p(0.489, 0.01, 0.0), 0)]
fn sphere_shell(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
    let shell = body(
        r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}, "shell": true, "thickness": 0.01}"#,
    );
    let mut c = counter(&[shell]);
    assert_eq!(step(&mut c, &[(a, b)]), leaks);
}

/// An open box without lid, x and z in [-0.5, 0.5], y in [0, 1] (metres).
fn cup_dir() -> std::path::PathBuf {
    let dir = temp_dir("cup");
    write_obj(
        &dir,
        "cup.obj",
        &corners([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5]),
        &BOX_FACES[..10],
    );
    dir
}

#[rstest]
#[case::through_a_side(p(0.45, 0.5, 0.0), p(0.55, 0.5, 0.0), 1)]
#[case::in_through_a_side(p(0.1, 0.3, 0.55), p(0.1, 0.3, 0.45), 1)]
#[case::through_the_bottom(p(0.1, 0.02, 0.1), p(0.1, -0.02, 0.1), 1)]
#[case::through_a_vertical_edge(p(0.45, 0.5, 0.45), p(0.55, 0.5, 0.55), 1)]
#[case::over_the_rim(p(0.45, 1.0, 0.0), p(0.55, 1.1, 0.0), 0)]
#[case::in_over_the_rim(p(0.55, 1.02, 0.2), p(0.45, 1.01, 0.2), 0)]
#[case::inside(p(0.0, 0.5, 0.0), p(0.2, 0.9, 0.1), 0)]
#[case::resting_on_the_bottom(p(0.0, 0.01, 0.0), p(0.002, 0.01, 0.0), 0)]
fn open_mesh_cup(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
    let dir = cup_dir();
    let cup = body_in(
        r#"{"shape": {"kind": "mesh", "path": "cup.obj"}, "shell": true, "thickness": 0.01, "cell_size": 0.05}"#,
        &dir,
    );
    let mut c = counter(&[cup]);
    assert_eq!(step(&mut c, &[(a, b)]), leaks);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A closed mesh plate 0.01 m thick (the same as [`PLATE`]), as a solid.
#[rstest]
#[case::tunnels(p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0), 1)]
#[case::tunnels_obliquely(p(-0.1, 0.03, 0.0), p(0.1, -0.03, 0.05), 1)]
#[case::ends_past_the_middle(p(0.0, 0.02, 0.0), p(0.0, -0.001, 0.0), 1)]
#[case::stops_short_of_the_middle(p(0.0, 0.02, 0.0), p(0.0, 0.003, 0.0), 0)]
#[case::rests_on_top(p(0.0, 0.005, 0.0), p(0.003, 0.005, 0.001), 0)]
#[case::beside_the_edge(p(0.51, 0.05, 0.0), p(0.51, -0.05, 0.0), 0)]
#[case::far(p(2.0, 2.0, 2.0), p(2.1, 2.0, 2.0), 0)]
fn closed_mesh_plate(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
    let dir = temp_dir("plate");
    write_obj(
        &dir,
        "plate.obj",
        &corners([-0.5, -0.005, -0.5], [0.5, 0.005, 0.5]),
        &BOX_FACES,
    );
    let plate = body_in(
        r#"{"shape": {"kind": "mesh", "path": "plate.obj"}, "cell_size": 0.02}"#,
        &dir,
    );
    let mut c = counter(&[plate]);
    assert_eq!(step(&mut c, &[(a, b)]), leaks);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn closed_mesh_ball_depth_comes_from_the_grid() {
    let dir = temp_dir("ball");
    let mesh = TriMesh::icosphere(Point::origin(), 0.5, 3).unwrap();
    mesh.write_obj(std::fs::File::create(dir.join("ball.obj")).unwrap())
        .unwrap();
    let ball = body_in(
        r#"{"shape": {"kind": "mesh", "path": "ball.obj"}, "cell_size": 0.02}"#,
        &dir,
    );
    let mut c = counter(&[ball]);
    let segments = [
        // Resting on top, in deep, deep inside all along, far away.
        (p(0.0, 0.5, 0.0), p(0.005, 0.5, 0.0)),
        (p(0.0, 0.52, 0.0), p(0.0, 0.49, 0.0)),
        (p(0.0, 0.0, 0.0), p(0.01, 0.0, 0.0)),
        (p(3.0, 0.0, 0.0), p(3.01, 0.0, 0.0)),
    ];
    assert_eq!(step(&mut c, &segments), 2);
    assert_eq!(c.leaked_ids(), vec![vec![1, 2]]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Brute force: whether the closed surface of `phi` is met, from the signs of dense
/// samples; `None` when the samples cannot tell (the segment comes within a sample
/// spacing of the surface without a sign change).
fn dense_meets(phi: &impl Fn(&Point) -> Real, a: &Point, b: &Point) -> Option<bool> {
    const N: usize = 5_000;
    let spacing = (b - a).norm() / N as Real;
    let mut sides = (false, false);
    let mut closest = Real::INFINITY;
    for i in 0..=N {
        let f = phi(&(a + (b - a) * (i as Real / N as Real)));
        closest = closest.min(f.abs());
        if f <= 0.0 {
            sides.0 = true;
        }
        if f >= 0.0 {
            sides.1 = true;
        }
    }
    if sides.0 && sides.1 {
        Some(true)
    } else if closest <= spacing {
        None
    } else {
        Some(false)
    }
}

/// 2000 segments up to 0.3 m long, starting in the cube of half-width 0.8 m.
fn random_segments(seed: u64) -> Vec<(Point, Point)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..2000)
        .map(|_| {
            let a = p(
                rng.random_range(-0.8..0.8),
                rng.random_range(-0.8..0.8),
                rng.random_range(-0.8..0.8),
            );
            let d = Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            (a, a + d * rng.random_range(0.0..0.3))
        })
        .collect()
}

#[rstest]
#[case::box_(r#"{"kind": "box", "min": [-0.5, -0.3, -0.4], "max": [0.5, 0.3, 0.4]}"#)]
#[case::sphere(r#"{"kind": "sphere", "center": [0.1, 0, 0], "radius": 0.45}"#)]
#[case::capsule(r#"{"kind": "capsule", "a": [-0.4, 0, 0], "b": [0.3, 0.2, 0.1], "radius": 0.2}"#)]
#[case::cylinder(r#"{"kind": "cylinder", "a": [0, -0.4, 0], "b": [0.1, 0.4, 0.2], "radius": 0.3}"#)]
#[case::torus(r#"{"kind": "torus", "center": [0, 0, 0], "axis": [0, 1, 0.3], "major_radius": 0.5, "minor_radius": 0.1}"#)]
fn random_segments_against_shells_match_dense_sampling(#[case] shape: &str) {
    let json = format!(r#"{{"shape": {shape}, "shell": true, "thickness": 0.01, "cell_size": 0.05}}"#);
    let shell = body(&json);
    let exact = match Check::new(&shell.leak_body("s"), &LeakOptions::default())
        .unwrap()
        .kernel
    {
        Kernel::Faces { cuboid, .. } => cuboid,
        Kernel::Field { shape, .. } => shape,
        Kernel::Sphere { center, radius } => Shape::Sphere { center, radius },
        other => panic!("unexpected {other:?}"),
    };
    let segments = random_segments(42);
    let mut c = counter(&[shell]);
    let total = step(&mut c, &segments);
    let leaked = &c.leaked_ids()[0];
    let (mut met, mut unclear) = (0, 0);
    for (i, (a, b)) in segments.iter().enumerate() {
        let counted = leaked.binary_search(&(i as u32)).is_ok();
        match dense_meets(&|q: &Point| exact.distance(q), a, b) {
            Some(m) => assert_eq!(counted, m, "segment {i}: {a:?} -> {b:?}"),
            None => unclear += 1,
        }
        met += usize::from(counted);
    }
    assert_eq!(met, total);
    assert!(met > 40 && unclear < 10, "met {met}, unclear {unclear}");
}

/// Shapes that no description makes, an oriented box and a union, are marched like the
/// others: a shell leaks where dense sampling meets it; a solid where the samples go
/// deeper than the tolerance, and never where they stay outside.
#[rstest]
#[case::oriented_box(Shape::OrientedBox {
    center: p(0.05, 0.0, 0.0),
    half_extents: Vector::new(0.4, 0.25, 0.3),
    rotation: sdf_grid::math::na::UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
})]
#[case::union(Shape::Union(vec![
    Shape::Sphere { center: p(-0.2, 0.0, 0.0), radius: 0.35 },
    Shape::Capsule { a: p(0.0, -0.3, 0.0), b: p(0.4, 0.3, 0.1), radius: 0.15 },
]))]
fn shapes_beyond_the_descriptions_are_marched(#[case] shape: Shape) {
    let h = 0.05;
    let spec = GridSpec::covering(&shape.bounds().unwrap().expanded(0.3), h).unwrap();
    let signed = sample_shape(&shape, spec).unwrap();
    let values = signed.values().iter().map(|v| v.abs()).collect();
    let unsigned = SdfGrid::from_values(spec, FieldKind::Unsigned, values).unwrap();
    let shell = Geometry::new(Surface::Shape(shape.clone()), Side::Shell).unwrap();
    let solid = Geometry::new(Surface::Shape(shape.clone()), Side::Solid).unwrap();
    let bodies = [
        LeakBody::new("shell", &shell, &unsigned),
        LeakBody::new("solid", &solid, &signed),
    ];
    let mut c = LeakCounter::new(&bodies, LeakOptions::default()).unwrap();
    let segments = random_segments(43);
    step(&mut c, &segments);
    let leaked = c.leaked_ids();
    let counted = |body: usize, i: usize| leaked[body].binary_search(&(i as u32)).is_ok();
    let tol = LeakOptions::default().solid_tolerance_cells * h;
    let (mut unclear, mut deep) = (0, 0);
    for (i, (a, b)) in segments.iter().enumerate() {
        match dense_meets(&|q: &Point| shape.distance(q), a, b) {
            Some(m) => assert_eq!(counted(0, i), m, "shell, segment {i}: {a:?} -> {b:?}"),
            None => unclear += 1,
        }
        let spacing = (b - a).norm() / 5000.0;
        let least = (0..=5000)
            .map(|k| shape.distance(&(a + (b - a) * (k as Real / 5000.0))))
            .fold(Real::INFINITY, Real::min);
        if least < -tol - spacing {
            assert!(counted(1, i), "solid, segment {i} reaches {least}");
            deep += 1;
        } else if least > spacing {
            assert!(!counted(1, i), "solid, segment {i} stays {least} outside");
        }
    }
    assert!(leaked[0].len() > 40 && unclear < 10 && deep > 40, "{leaked:?}");
}

#[test]
fn marched_distances_are_one_lipschitz() {
    let shapes = [
        Shape::Capsule {
            a: p(-0.4, 0.0, 0.0),
            b: p(0.3, 0.2, 0.1),
            radius: 0.2,
        },
        Shape::Cylinder {
            a: p(0.0, -0.4, 0.0),
            b: p(0.1, 0.4, 0.2),
            radius: 0.3,
        },
        Shape::Torus {
            center: Point::origin(),
            axis: Vector::new(0.0, 1.0, 0.3),
            major_radius: 0.5,
            minor_radius: 0.1,
        },
        Shape::Cuboid {
            min: p(-0.5, -0.3, -0.4),
            max: p(0.5, 0.3, 0.4),
        },
        Shape::OrientedBox {
            center: p(0.05, 0.0, 0.0),
            half_extents: Vector::new(0.4, 0.25, 0.3),
            rotation: sdf_grid::math::na::UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
        },
        Shape::Union(vec![
            Shape::Sphere {
                center: p(-0.2, 0.0, 0.0),
                radius: 0.35,
            },
            Shape::Capsule {
                a: p(0.0, -0.3, 0.0),
                b: p(0.4, 0.3, 0.1),
                radius: 0.15,
            },
        ]),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for s in &shapes {
        for _ in 0..20_000 {
            let a = p(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let b = a + Vector::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
            );
            assert!((s.distance(&a) - s.distance(&b)).abs() <= (a - b).norm() * (1.0 + 1e-12) + 1e-15);
        }
    }
}

/// A segment that ends exactly on the mid-plane of a plate thinner than twice the
/// tolerance has not passed, from either side.
#[test]
fn ending_on_the_mid_plane_is_no_passage() {
    let thin = r#"{"shape": {"kind": "box", "min": [-0.5, -0.003, -0.5], "max": [0.5, 0.003, 0.5]},
        "cell_size": 0.02}"#;
    let mut c = counter(&[body(thin)]);
    assert_eq!(step(&mut c, &[(p(0.0, 0.1, 0.0), p(0.0, 0.0, 0.0))]), 0);
    assert_eq!(step(&mut c, &[(p(0.0, -0.1, 0.0), p(0.0, 0.0, 0.0))]), 0);
    assert_eq!(step(&mut c, &[(p(0.0, 0.1, 0.0), p(0.0, -0.001, 0.0))]), 1);
}

/// The closed form for a solid box agrees with the march that every other solid takes
/// (depth by sphere tracing, passages by stepping and bisection), on random segments
/// around a plate thinner than twice the tolerance and a thick block.
#[rstest]
#[case::thin_plate(PLATE, 0.02)]
#[case::block(
    r#"{"shape": {"kind": "box", "min": [-0.3, -0.2, -0.1], "max": [0.3, 0.2, 0.1]}, "cell_size": 0.02}"#,
    0.3
)]
fn solid_boxes_in_closed_form_match_the_march(#[case] json: &str, #[case] reach: Real) {
    let solid = body(json);
    let check = Check::new(&solid.leak_body("box"), &LeakOptions::default()).unwrap();
    let Kernel::Cuboid { min, max } = check.kernel else {
        panic!("a solid box is tested in closed form");
    };
    let shape = Shape::Cuboid { min, max };
    let phi = |p: &Point| shape.distance(p);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut leaks, mut agree) = (0, 0);
    let n = 20_000;
    for k in 0..n {
        let a = p(
            rng.random_range(min.x - reach..max.x + reach),
            rng.random_range(min.y - reach..max.y + reach),
            rng.random_range(min.z - reach..max.z + reach),
        );
        // Every fourth segment slides along the top face, where resting particles are.
        let b = if k % 4 == 0 {
            let a = p(a.x, max.y, a.z);
            let b = a + Vector::new(rng.random_range(-0.05..0.05), 0.0, rng.random_range(-0.05..0.05));
            assert!(!check.leaks(&a, &b), "{a:?} {b:?}");
            continue;
        } else {
            a + Vector::new(
                rng.random_range(-reach..reach),
                rng.random_range(-reach..reach),
                rng.random_range(-reach..reach),
            )
        };
        let closed = check.leaks(&a, &b);
        let marched = check.solid_leaks(&phi, &a, &b, (b - a).norm(), false);
        leaks += usize::from(closed);
        agree += usize::from(closed == marched);
    }
    let tested = n - n / 4;
    assert!(
        leaks > tested / 20,
        "{leaks} of {tested} leak: too few to compare"
    );
    assert_eq!(agree, tested, "{} of {tested} disagree", tested - agree);
}

#[test]
fn capsule_cylinder_torus_solids() {
    let mut c = counter(&[
        body(
            r#"{"shape": {"kind": "capsule", "a": [0, 0, 0], "b": [1, 0, 0], "radius": 0.004}, "cell_size": 0.02}"#,
        ),
        body(
            r#"{"shape": {"kind": "cylinder", "a": [0, 2, 0], "b": [0, 2.006, 0], "radius": 0.3}, "cell_size": 0.02}"#,
        ),
        body(
            r#"{"shape": {"kind": "torus", "center": [0, 4, 0], "axis": [0, 1, 0], "major_radius": 0.5, "minor_radius": 0.1}, "cell_size": 0.02}"#,
        ),
    ]);
    let segments = [
        // Through the thin capsule (radius below the tolerance), beside it, resting on it.
        (p(0.5, 0.02, 0.0), p(0.5, -0.02, 0.0)),
        (p(1.01, 0.02, 0.0), p(1.01, -0.02, 0.0)),
        (p(0.5, 0.004, 0.0), p(0.51, 0.004, 0.0)),
        // Through the coin-like cylinder 6 mm thick, and onto its face.
        (p(0.1, 2.02, 0.0), p(0.1, 1.98, 0.0)),
        (p(0.1, 2.02, 0.0), p(0.1, 2.005, 0.0)),
        // Into the torus tube 8 mm deep, resting on it, through its hole.
        (p(0.5, 4.12, 0.0), p(0.5, 4.092, 0.0)),
        (p(0.5, 4.1, 0.0), p(0.5, 4.1, 0.01)),
        (p(0.0, 4.5, 0.0), p(0.0, 3.5, 0.0)),
    ];
    assert_eq!(step(&mut c, &segments), 3);
    assert_eq!(c.leaked_ids(), vec![vec![0], vec![3], vec![5]]);
}

#[test]
fn restore_continues_counting() {
    let mut c = counter(&[membrane(), body(PLATE)]);
    let through = (p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0));
    let ids = [3, 9];
    assert_eq!(
        c.record(&ids, &[through.0; 2], &[through.1; 2], 0.0, DT).unwrap(),
        4
    );
    let saved = c.leaked_ids();
    assert_eq!(saved, vec![vec![3, 9], vec![3, 9]]);
    let mut resumed = counter(&[membrane(), body(PLATE)]);
    resumed.restore(saved).unwrap();
    assert_eq!(
        resumed
            .record(&[3, 9, 4], &[through.0; 3], &[through.1; 3], 0.0, DT)
            .unwrap(),
        2
    );
    assert_eq!(
        resumed.leaked(),
        vec![("body0".to_string(), 3), ("body1".to_string(), 3)]
    );
    assert!(resumed.restore(vec![vec![]]).is_err());
}

#[test]
fn bad_input_is_refused_without_panics() {
    let (plate, sheet) = (body(PLATE), membrane());
    let mut c = LeakCounter::new(&[plate.leak_body("plate")], LeakOptions::default()).unwrap();
    let a = p(0.0, 0.05, 0.0);
    assert!(c.record(&[0, 1], &[a], &[a], 0.0, DT).is_err());
    let nan = p(Real::NAN, 0.0, 0.0);
    assert_eq!(c.record(&[0, 1], &[nan, a], &[a, nan], 0.0, DT).unwrap(), 0);
    // A time that is not finite, a step that is not positive and finite.
    let through = (p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0));
    for (time, dt) in [
        (Real::NAN, DT),
        (Real::INFINITY, DT),
        (0.0, 0.0),
        (0.0, -DT),
        (0.0, Real::NAN),
    ] {
        let e = c
            .record(&[0], &[through.0], &[through.1], time, dt)
            .unwrap_err()
            .to_string();
        assert!(e.contains(if time.is_finite() { "dt" } else { "time" }), "{e}");
    }
    assert_eq!(c.total(), 0);
    let bad = LeakOptions {
        solid_tolerance_cells: -1.0,
    };
    assert!(LeakCounter::new(&[plate.leak_body("plate")], bad).is_err());
    // A solid's depth needs a sign: an unsigned grid is refused.
    let unsigned = LeakBody {
        grid: &sheet.grid,
        ..plate.leak_body("plate")
    };
    let e = LeakCounter::new(&[unsigned], LeakOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("signed grid") && e.contains("plate"), "{e}");
}

#[test]
fn counts_do_not_depend_on_the_thread_count() {
    let dir = cup_dir();
    let bodies = [
        membrane(),
        body(PLATE),
        body(r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.6}, "invert": true}"#),
        body(
            r#"{"shape": {"kind": "torus", "center": [0, 0, 0], "axis": [0, 1, 0], "major_radius": 0.4, "minor_radius": 0.05}, "shell": true, "thickness": 0.01}"#,
        ),
        body_in(
            r#"{"shape": {"kind": "mesh", "path": "cup.obj"}, "shell": true, "thickness": 0.01, "cell_size": 0.05}"#,
            &dir,
        ),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let n = 20_000;
    let ids: Vec<u32> = (0..n as u32).rev().collect();
    let previous: Vec<Point> = (0..n)
        .map(|_| {
            p(
                rng.random_range(-0.7..0.7),
                rng.random_range(-0.7..0.7),
                rng.random_range(-0.7..0.7),
            )
        })
        .collect();
    let current: Vec<Point> = previous
        .iter()
        .map(|a| {
            a + Vector::new(
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
            )
        })
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut c = counter(&bodies);
            let new = c.record(&ids, &previous, &current, 0.0, DT).unwrap();
            (new, c.leaked_ids())
        })
    };
    let one = run(1);
    assert!(
        one.0 > 0 && one.1.iter().all(|ids| !ids.is_empty()),
        "{:?}",
        one.0
    );
    assert_eq!(one, run(2));
    std::fs::remove_dir_all(&dir).unwrap();
}
