//! Accuracy of the exact variant after one step against the analytic answer: the straight
//! path reflected elastically off the true surface offset by the thickness. Run with
//! `--nocapture` to print the figures.

use collide_core::Body;
use collide_core::math::{Point, Real, Vector};
use collide_predictive::PredictiveOptions;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rstest::rstest;
use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape, generate::sample_shape};

use super::common::{PlaneSurface, SphereSurface, grid_from, quantile, reflect_path, run, unit};

const H: Real = 0.02;
const SPEED: Real = 2.0;

#[derive(Clone, Copy, Debug)]
enum Flat {
    Floor,
    Tilted,
    BoxTop,
    BoxSide,
    Membrane,
}

/// Where contacts are drawn on one face: the offset plane, a centre and radius on it, and
/// how far sideways the incoming path may run while the field stays exactly linear.
struct Face {
    plane: PlaneSurface,
    radius: Real,
    lateral: Option<Real>,
}

fn flat_case(case: Flat) -> (SdfGrid, Real, Vec<Face>) {
    let y0 = 0.0137;
    let face = |point: Point, normal: Vector, radius: Real, lateral: Option<Real>| Face {
        plane: PlaneSurface { point, normal },
        radius,
        lateral,
    };
    match case {
        Flat::Floor => {
            let spec = GridSpec::new(Point::new(-8.0 * H, -16.0 * H, -8.0 * H), H, [17, 33, 17]).unwrap();
            let grid = grid_from(spec, FieldKind::Signed, |p| p.y - y0);
            (
                grid,
                0.0,
                vec![face(Point::new(0.0, y0, 0.0), Vector::y(), 6.0 * H, None)],
            )
        }
        Flat::Tilted => {
            // Normal in the xy plane: the field does not depend on z, so the grid is thin in z
            // and wide enough in x and y to hold every path.
            let a = 25f64.to_radians();
            let n = Vector::new(a.sin(), a.cos(), 0.0);
            let q = Point::new(0.011, -0.007, 0.0);
            let t = 0.3 * H;
            let spec = GridSpec::new(Point::new(-104.0 * H, -104.0 * H, -H), H, [209, 209, 3]).unwrap();
            let grid = grid_from(spec, FieldKind::Signed, |p| (p - q).dot(&n));
            (grid, t, vec![face(q + n * t, n, 4.0 * H, None)])
        }
        Flat::BoxTop | Flat::BoxSide => {
            let a = 20.0 * H;
            let cube = Shape::Cuboid {
                min: Point::new(-a, -a, -a),
                max: Point::new(a, a, a),
            };
            let spec = GridSpec::new(Point::new(-32.0 * H, -32.0 * H, -32.0 * H), H, [65, 65, 65]).unwrap();
            let grid = sample_shape(&cube, spec).unwrap();
            let t = 0.25 * H;
            let n = if matches!(case, Flat::BoxTop) {
                Vector::y()
            } else {
                Vector::x()
            };
            // Contacts within 8 h of the face centre, incoming paths within 10 h sideways:
            // the field above the face stays the plain distance to it.
            (
                grid,
                t,
                vec![face(Point::origin() + n * (a + t), n, 8.0 * H, Some(10.0 * H))],
            )
        }
        Flat::Membrane => {
            let spec = GridSpec::new(Point::new(-8.0 * H, -24.0 * H, -8.0 * H), H, [17, 49, 17]).unwrap();
            let grid = grid_from(spec, FieldKind::Unsigned, |p| (p.y - y0).abs());
            // Above the h sqrt(3)/2 blur, and with both level sets in cells the surface
            // does not cross.
            let t = 1.2 * H;
            (
                grid,
                t,
                vec![
                    face(Point::new(0.0, y0 + t, 0.0), Vector::y(), 6.0 * H, None),
                    face(Point::new(0.0, y0 - t, 0.0), -Vector::y(), 6.0 * H, None),
                ],
            )
        }
    }
}

use harness::reference::random_tangent as tangent;

#[rstest]
fn flat_surfaces_to_a_nanometre(
    #[values(Flat::Floor, Flat::Tilted, Flat::BoxTop, Flat::BoxSide, Flat::Membrane)] case: Flat,
    #[values(0.5, 2.0, 10.0, 30.0, 100.0)] cells: Real,
) {
    let (grid, t, faces) = flat_case(case);
    let body = Body::new(&grid).with_thickness(t);
    let len = cells * H;
    let dt = len / SPEED;
    let mut rng = ChaCha8Rng::seed_from_u64(17 + cells as u64);
    let n = 1000;
    let (mut p, mut v, mut expected) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        let f = &faces[i % faces.len()];
        let nrm = f.plane.normal;
        let c = f.plane.point + tangent(&nrm, &mut rng) * (f.radius * rng.random_range(0.0..1.0f64).sqrt());
        let u: Real = rng.random_range(0.05..0.95);
        let max_sin = f.lateral.map_or(1.0, |b| (b / (u * len)).min(1.0));
        let s: Real = rng.random_range(0.0..max_sin).min(0.9998);
        let d = -nrm * (1.0 - s * s).sqrt() + tangent(&nrm, &mut rng) * s;
        let start = c - d * (u * len);
        let (end, bounces) = reflect_path(&f.plane, start, d, len, 4).unwrap();
        assert_eq!(bounces, 1);
        p.push(start);
        v.push(d * SPEED);
        expected.push(end);
    }
    let mut hits = vec![0; n];
    let r = run(PredictiveOptions::default(), &body, &mut p, &mut v, &mut hits, dt);
    let max_err = p
        .iter()
        .zip(&expected)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, Real::max);
    println!(
        "flat {case:?} step {cells} h: max position error {max_err:.2e} m, hits {}/{n}",
        r.hits
    );
    assert_eq!(r.hits, n, "{r:?}");
    assert!(max_err <= 1e-9, "{case:?} at {cells} cells: {max_err:e} m");
}

#[derive(Clone, Copy, Debug)]
enum Round {
    Outside,
    Container,
}

#[rstest]
fn sphere_position_error(
    #[values(Round::Outside, Round::Container)] case: Round,
    #[values(0.5, 2.0, 10.0, 30.0, 100.0)] cells: Real,
) {
    let center = Point::new(0.003, -0.002, 0.001);
    let radius = 24.0 * H;
    let ball = Shape::Sphere { center, radius };
    let shape = match case {
        Round::Outside => ball,
        Round::Container => ball.inverted(),
    };
    let spec = GridSpec::new(Point::new(-32.0 * H, -32.0 * H, -32.0 * H), H, [65, 65, 65]).unwrap();
    let grid = sample_shape(&shape, spec).unwrap();
    let t = 0.5 * H;
    let body = Body::new(&grid).with_thickness(t);
    let inside = matches!(case, Round::Container);
    let surface = SphereSurface {
        center,
        radius: if inside { radius - t } else { radius + t },
        inside,
    };
    let len = cells * H;
    let dt = len / SPEED;
    let max_bounces = 64;
    let mut rng = ChaCha8Rng::seed_from_u64(23 + cells as u64 + 1000 * u64::from(inside));
    // Starts spread uniformly in volume within reach of the surface (at least 0.05 h
    // clear of it), directions uniform: the hits are those of uniformly spread rays.
    let clear = 0.05 * H;
    let band = len.min(7.0 * H);
    let (lo, hi) = if inside {
        ((surface.radius - clear - len).max(0.0), surface.radius - clear)
    } else {
        (surface.radius + clear, surface.radius + clear + band)
    };
    let n = 4000;
    let (mut p, mut v, mut expected) = (Vec::new(), Vec::new(), Vec::new());
    let mut too_many = 0;
    while p.len() < n {
        let r3: Real = rng.random_range(lo.powi(3)..hi.powi(3));
        let start = center + unit(&mut rng) * r3.cbrt();
        let d = unit(&mut rng);
        match reflect_path(&surface, start, d, len, max_bounces) {
            Some((_, 0)) => {}
            Some((end, _)) => {
                p.push(start);
                v.push(d * SPEED);
                expected.push(end);
            }
            None => too_many += 1,
        }
    }
    let mut hits = vec![0; n];
    let opts = PredictiveOptions::default().with_max_bounces(max_bounces);
    let r = run(opts, &body, &mut p, &mut v, &mut hits, dt);
    let mut err: Vec<Real> = p.iter().zip(&expected).map(|(a, b)| (a - b).norm() / H).collect();
    let median = quantile(&mut err, 0.5);
    let p99 = quantile(&mut err, 0.99);
    let max = quantile(&mut err, 1.0);
    println!(
        "sphere {case:?} step {cells} h: median {median:.4} h, p99 {p99:.4} h, max {max:.3} h \
         ({n} paths, {} contacts, {} over {max_bounces} bounces left out)",
        r.bounces, too_many
    );
    // Paths that touch the true surface in the last hundredth of a cell may end just short
    // of the interpolated one; they still count, with their error.
    assert!(r.hits as Real >= 0.95 * n as Real, "{r:?}");
    assert!(median <= 0.03, "{case:?} at {cells} cells: median {median} h");
    assert!(p99 <= 0.25, "{case:?} at {cells} cells: p99 {p99} h");
}
