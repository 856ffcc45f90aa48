//! Tricubic Lagrange interpolation of the node values, for contact normals and contact
//! points more accurate than the trilinear field gives, where the field is smooth.

use collide_core::math::{Point, Real, Vector};
use sdf_grid::SdfGrid;

/// Value (metres) and gradient (world frame, dimensionless) of the tricubic Lagrange
/// interpolant through the 4x4x4 nodes around `p`'s cell, or `None` when that stencil
/// leaves the grid.
///
/// Its error is third order in `h` (for a sphere of radius `r`, of order `(h/r)^3`),
/// against second order for interpolated central differences, which matters because a
/// normal error turns into a position error growing with the rest of the step.
pub(crate) fn tricubic(grid: &SdfGrid, p: &Point) -> Option<(Real, Vector)> {
    let spec = grid.spec();
    let dims = spec.dims();
    let h = spec.cell_size();
    let o = spec.origin();
    let mut base = [0usize; 3];
    let mut w = [[0.0; 4]; 3];
    let mut dw = [[0.0; 4]; 3];
    for a in 0..3 {
        let u = (p[a] - o[a]) / h;
        if !(u >= 1.0 && u <= (dims[a] - 2) as Real) {
            return None;
        }
        let i = (u as usize).min(dims[a] - 3);
        let t = u - i as Real;
        base[a] = i - 1;
        (w[a], dw[a]) = lagrange4(t);
    }
    let [nx, ny, _] = dims;
    let v = grid.values();
    let mut g = Vector::zeros();
    let mut value = 0.0;
    // Separable: blend each row of 4 along x first (value and x-derivative), then weight
    // the 16 row sums by y and z.
    for k in 0..4 {
        for j in 0..4 {
            let row = base[0] + nx * (base[1] + j + ny * (base[2] + k));
            let f = &v[row..row + 4];
            let r0 = w[0][0] * f[0] + w[0][1] * f[1] + w[0][2] * f[2] + w[0][3] * f[3];
            let r1 = dw[0][0] * f[0] + dw[0][1] * f[1] + dw[0][2] * f[2] + dw[0][3] * f[3];
            let (wj, dwj, wk, dwk) = (w[1][j], dw[1][j], w[2][k], dw[2][k]);
            let wjk = wj * wk;
            value += wjk * r0;
            g.x += wjk * r1;
            g.y += dwj * wk * r0;
            g.z += wj * dwk * r0;
        }
    }
    Some((value, g / h))
}

/// Cubic Lagrange weights on nodes -1, 0, 1, 2 at `t` in [0, 1], and their derivatives.
#[inline]
fn lagrange4(t: Real) -> ([Real; 4], [Real; 4]) {
    let (a, b, c, d) = (t + 1.0, t, t - 1.0, t - 2.0);
    let w = [
        -b * c * d / 6.0,
        a * c * d / 2.0,
        -a * b * d / 2.0,
        a * b * c / 6.0,
    ];
    let dw = [
        -(c * d + b * d + b * c) / 6.0,
        (c * d + a * d + a * c) / 2.0,
        -(b * d + a * d + a * b) / 2.0,
        (b * c + a * c + a * b) / 6.0,
    ];
    (w, dw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use sdf_grid::{GridSpec, Shape, generate::sample_shape};

    #[test]
    fn weights_reproduce_cubics() {
        for &t in &[0.0, 0.3, 0.5, 0.99] {
            let (w, dw) = lagrange4(t);
            let f = |x: Real| 2.0 - x + 0.5 * x * x - 0.25 * x * x * x;
            let df = |x: Real| -1.0 + x - 0.75 * x * x;
            let nodes = [-1.0, 0.0, 1.0, 2.0];
            let v: Real = (0..4).map(|i| w[i] * f(nodes[i])).sum();
            let d: Real = (0..4).map(|i| dw[i] * f(nodes[i])).sum();
            assert!((v - f(t)).abs() < 1e-14 && (d - df(t)).abs() < 1e-14);
        }
    }

    #[test]
    fn sphere_normals_beat_central_differences() {
        let h = 0.02;
        let center = Point::new(0.003, -0.002, 0.001);
        let s = Shape::Sphere {
            center,
            radius: 24.0 * h,
        };
        let grid = sample_shape(
            &s,
            GridSpec::new(Point::new(-0.64, -0.64, -0.64), h, [65, 65, 65]).unwrap(),
        )
        .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let (mut worst_cubic, mut worst_central) = (0.0f64, 0.0f64);
        for _ in 0..2000 {
            let dir = Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize();
            let p = center + dir * (24.0 * h + rng.random_range(-h..h));
            let cubic = tricubic(&grid, &p).unwrap().1.normalize();
            let central = grid.gradient_central(&p).normalize();
            worst_cubic = worst_cubic.max(cubic.angle(&dir));
            worst_central = worst_central.max(central.angle(&dir));
            let (value, _) = tricubic(&grid, &p).unwrap();
            assert!((value - s.distance(&p)).abs() < 2e-4 * h, "{value}");
        }
        assert!(
            worst_cubic < 2e-4 && worst_cubic < 0.5 * worst_central,
            "{worst_cubic} vs {worst_central}"
        );
    }

    #[test]
    fn no_stencil_at_the_border() {
        let s = Shape::Sphere {
            center: Point::origin(),
            radius: 0.3,
        };
        let grid = sample_shape(
            &s,
            GridSpec::new(Point::new(-0.5, -0.5, -0.5), 0.05, [21, 21, 21]).unwrap(),
        )
        .unwrap();
        assert!(tricubic(&grid, &Point::new(-0.47, 0.0, 0.0)).is_none());
        assert!(tricubic(&grid, &Point::new(-0.44, 0.0, 0.0)).is_some());
        assert!(tricubic(&grid, &Point::new(0.5, 0.0, 0.0)).is_none());
    }
}
