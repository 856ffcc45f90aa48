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
    let inv_h = 1.0 / spec.cell_size();
    let o = spec.origin();
    let mut base = [0usize; 3];
    let mut w = [[0.0; 4]; 3];
    let mut dw = [[0.0; 4]; 3];
    for a in 0..3 {
        let u = (p[a] - o[a]) * inv_h;
        // Signed integers: their conversions from and to floats are single instructions.
        let top = dims[a] as i64 - 3;
        if !(u >= 1.0 && u <= (top + 1) as Real) {
            return None;
        }
        let i = (u as i64).min(top);
        base[a] = (i - 1) as usize;
        (w[a], dw[a]) = lagrange4(u - i as Real);
    }
    let [nx, ny, _] = dims;
    let v = grid.values();
    let first = base[0] + nx * (base[1] + ny * base[2]);
    // The whole stencil, so that the row reads below need no further bounds checks.
    let stencil = &v[first..first + 3 * (nx * ny + nx) + 4];
    // Separable: blend each row of 4 along x (value and x-derivative), then the row sums
    // along y (value, x- and y-derivatives), then along z. The x blends are summed in two
    // lanes (nodes 0, 2 and 1, 3), so that each row is read in two pairs.
    let (wx, dwx) = (&w[0], &dw[0]);
    let mut a = [0.0; 4];
    let mut bx = [0.0; 4];
    let mut by = [0.0; 4];
    for k in 0..4 {
        let (mut sa, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for j in 0..4 {
            let row = nx * (j + ny * k);
            let f = &stencil[row..row + 4];
            let v0 = [wx[0] * f[0] + wx[2] * f[2], wx[1] * f[1] + wx[3] * f[3]];
            let v1 = [dwx[0] * f[0] + dwx[2] * f[2], dwx[1] * f[1] + dwx[3] * f[3]];
            let (r0, r1) = (v0[0] + v0[1], v1[0] + v1[1]);
            sa += w[1][j] * r0;
            sx += w[1][j] * r1;
            sy += dw[1][j] * r0;
        }
        (a[k], bx[k], by[k]) = (sa, sx, sy);
    }
    let dot = |x: &[Real; 4], y: &[Real; 4]| (x[0] * y[0] + x[1] * y[1]) + (x[2] * y[2] + x[3] * y[3]);
    let value = dot(&w[2], &a);
    let g = Vector::new(dot(&w[2], &bx), dot(&w[2], &by), dot(&dw[2], &a));
    Some((value, g * inv_h))
}

/// Value, gradient and Hessian of the tricubic interpolant (see [`tricubic`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Jet {
    /// Value, metres.
    pub value: Real,
    /// Gradient, world frame (dimensionless).
    pub gradient: Vector,
    /// Hessian, row by row (1/m), symmetric.
    pub hessian: [Vector; 3],
}

impl Jet {
    /// The Hessian applied to `v`.
    #[inline]
    pub fn hessian_times(&self, v: &Vector) -> Vector {
        let h = &self.hessian;
        Vector::new(h[0].dot(v), h[1].dot(v), h[2].dot(v))
    }
}

/// [`tricubic`] with second derivatives: one stencil pass gives the value, gradient and
/// Hessian, so that a contact can be polished by a second-order step and its normal moved
/// to the polished point to first order. `None` when the stencil leaves the grid.
pub(crate) fn tricubic_jet(grid: &SdfGrid, p: &Point) -> Option<Jet> {
    let spec = grid.spec();
    let dims = spec.dims();
    let inv_h = 1.0 / spec.cell_size();
    let o = spec.origin();
    let mut base = [0usize; 3];
    let mut w = [[0.0; 4]; 3];
    let mut dw = [[0.0; 4]; 3];
    let mut ddw = [[0.0; 4]; 3];
    for a in 0..3 {
        let u = (p[a] - o[a]) * inv_h;
        let top = dims[a] as i64 - 3;
        if !(u >= 1.0 && u <= (top + 1) as Real) {
            return None;
        }
        let i = (u as i64).min(top);
        base[a] = (i - 1) as usize;
        let t = u - i as Real;
        (w[a], dw[a]) = lagrange4(t);
        ddw[a] = [1.0 - t, 3.0 * t - 2.0, 1.0 - 3.0 * t, t];
    }
    let [nx, ny, _] = dims;
    let v = grid.values();
    let first = base[0] + nx * (base[1] + ny * base[2]);
    let stencil = &v[first..first + 3 * (nx * ny + nx) + 4];
    // Separable as in `tricubic`: rows along x (value, first and second x-derivative),
    // then along y, then along z.
    let (wx, dwx, ddwx) = (&w[0], &dw[0], &ddw[0]);
    let (wy, dwy, ddwy) = (&w[1], &dw[1], &ddw[1]);
    let mut a = [0.0; 4];
    let mut bx = [0.0; 4];
    let mut bxx = [0.0; 4];
    let mut by = [0.0; 4];
    let mut bxy = [0.0; 4];
    let mut byy = [0.0; 4];
    for k in 0..4 {
        let (mut sa, mut sx, mut sxx, mut sy, mut sxy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for j in 0..4 {
            let row = nx * (j + ny * k);
            let f = &stencil[row..row + 4];
            let blend = |w: &[Real; 4]| (w[0] * f[0] + w[2] * f[2]) + (w[1] * f[1] + w[3] * f[3]);
            let (r0, r1, r2) = (blend(wx), blend(dwx), blend(ddwx));
            sa += wy[j] * r0;
            sx += wy[j] * r1;
            sxx += wy[j] * r2;
            sy += dwy[j] * r0;
            sxy += dwy[j] * r1;
            syy += ddwy[j] * r0;
        }
        (a[k], bx[k], bxx[k], by[k], bxy[k], byy[k]) = (sa, sx, sxx, sy, sxy, syy);
    }
    let dot = |x: &[Real; 4], y: &[Real; 4]| (x[0] * y[0] + x[1] * y[1]) + (x[2] * y[2] + x[3] * y[3]);
    let (wz, dwz, ddwz) = (&w[2], &dw[2], &ddw[2]);
    let g = Vector::new(dot(wz, &bx), dot(wz, &by), dot(dwz, &a)) * inv_h;
    let h2 = inv_h * inv_h;
    let (hxy, hxz, hyz) = (dot(wz, &bxy) * h2, dot(dwz, &bx) * h2, dot(dwz, &by) * h2);
    let hessian = [
        Vector::new(dot(wz, &bxx) * h2, hxy, hxz),
        Vector::new(hxy, dot(wz, &byy) * h2, hyz),
        Vector::new(hxz, hyz, dot(ddwz, &a) * h2),
    ];
    Some(Jet {
        value: dot(wz, &a),
        gradient: g,
        hessian,
    })
}

/// Cubic Lagrange weights on nodes -1, 0, 1, 2 at `t` in [0, 1], and their derivatives.
#[inline]
fn lagrange4(t: Real) -> ([Real; 4], [Real; 4]) {
    const SIXTH: Real = 1.0 / 6.0;
    let (a, b, c, d) = (t + 1.0, t, t - 1.0, t - 2.0);
    let (ab, cd) = (a * b, c * d);
    let w = [-b * cd * SIXTH, a * cd * 0.5, -ab * d * 0.5, ab * c * SIXTH];
    let dw = [
        -(cd + b * (c + d)) * SIXTH,
        (cd + a * (c + d)) * 0.5,
        -(ab + d * (a + b)) * 0.5,
        (ab + c * (a + b)) * SIXTH,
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
    fn jet_matches_tricubic_and_differences() {
        let s = Shape::Sphere {
            center: Point::new(0.01, -0.02, 0.015),
            radius: 0.3,
        };
        let h = 0.025;
        let grid = sample_shape(
            &s,
            GridSpec::new(Point::new(-0.5, -0.5, -0.5), h, [41, 41, 41]).unwrap(),
        )
        .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..500 {
            let p = Point::new(
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.4..0.4),
            );
            let (value, g) = tricubic(&grid, &p).unwrap();
            let jet = tricubic_jet(&grid, &p).unwrap();
            assert!((jet.value - value).abs() < 1e-15 && (jet.gradient - g).norm() < 1e-13);
            // Inside one cell the interpolant is a polynomial: central differences of the
            // gradient give the Hessian to rounding and O(e^2).
            let e = 1e-6 * h;
            for a in 0..3 {
                let mut d = Vector::zeros();
                d[a] = e;
                let (lo, hi) = (
                    tricubic(&grid, &(p - d)).unwrap().1,
                    tricubic(&grid, &(p + d)).unwrap().1,
                );
                let fd = (hi - lo) / (2.0 * e);
                assert!(
                    (fd - jet.hessian[a]).norm() < 1e-6 / h,
                    "{fd:?} vs {:?}",
                    jet.hessian[a]
                );
            }
        }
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
