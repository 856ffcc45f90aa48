//! Table 1 of the paper: both predictive variants reproduce column A (the exact answer)
//! on the setup reconstructed from the paper's text (`harness::table1::Setup`).

use collide_core::math::{Aabb, Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles};
use collide_predictive::{Predictive, Variant};
use rstest::rstest;
use sdf_grid::{GridSpec, Shape, generate::sample_shape};

#[rstest]
#[case(0.4, Point::new(-2.0, 5.9, 0.0))]
#[case(0.3, Point::new(-2.5, 5.4, 0.0))]
#[case(0.1, Point::new(-3.5, 4.4, 0.0))]
#[case(0.05, Point::new(-3.75, 4.15, 0.0))]
#[case(0.03, Point::new(-3.85, 4.05, 0.0))]
#[case(0.01, Point::new(-3.95, 4.05, 0.0))]
fn table1_exact_column(
    #[case] dt: Real,
    #[case] exact: Point,
    #[values(Variant::Paper, Variant::Exact)] variant: Variant,
) {
    let floor = Shape::Plane {
        point: Point::new(0.0, 4.0, 0.0),
        normal: Vector::y(),
    };
    let spec = GridSpec::covering(
        &Aabb::new(Point::new(-6.0, 0.0, -1.0), Point::new(2.0, 8.0, 1.0)),
        0.05,
    )
    .unwrap();
    let grid = sample_shape(&floor, spec).unwrap();
    let mut p = vec![Point::new(-4.0, 4.1, 0.0)];
    let mut v = vec![Vector::new(5.0, -5.0, 0.0)];
    let r = Predictive::variant(variant)
        .resolve(&Body::new(&grid), Particles::new(&mut p, &mut v), dt)
        .unwrap();
    let err = (p[0] - exact).norm();
    println!(
        "{variant:?} dt {dt}: ({:.6}, {:.6}), error {err:.2e}",
        p[0].x, p[0].y
    );
    assert!(err < 1e-9, "{:?}", p[0]);
    assert_eq!(r.hits, usize::from(dt > 0.02));
}
