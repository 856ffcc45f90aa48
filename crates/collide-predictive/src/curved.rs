//! A contact on a curved solid from its cell alone: the trilinear field of the contact
//! cell corrected by the cell's second differences, which reproduces every quadratic.
//!
//! Trilinear interpolation misses `t (1 - t) f_aa h^2 / 2` along each axis `a` (`t` the
//! cell-local coordinate), and nothing of the mixed terms, which it reproduces. Taking
//! `f_aa h^2` as the mean second difference of the cell's four edges along `a` gives a
//! field exact for quadratics (so third order in `h`) that along a straight path is still
//! a cubic: its root is the trilinear cubic's root moved by a few Newton steps, and its
//! gradient (second order) is the contact normal. This costs 24 node reads where the
//! tricubic stencil costs 64 and a second-order pass over them, and is meant for contacts
//! whose remaining path is short, where a normal error `d` moves the end by only about
//! `2 d` times that path.

use collide_core::math::{Point, Real, Vector};
use sdf_grid::SdfGrid;

use crate::cubic::Cubic;
use crate::toi::HitCell;

/// One cell's corrected field: its corners and, per axis, half the mean second difference
/// `k`, so that the field at cell-local `t` is the trilinear blend of the corners minus
/// `sum_a k_a t_a (1 - t_a)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CorrectedCell {
    /// The cell's lowest node per axis.
    pub node: [usize; 3],
    /// The 8 corner values, x fastest, metres.
    pub corners: [Real; 8],
    /// Half the mean second difference per axis, metres.
    pub k: [Real; 3],
}

impl CorrectedCell {
    /// The corrected field of the cell with lowest node `node` (linear index `base`) and
    /// corner values `corners`; `None` where the second differences need nodes beyond the
    /// grid.
    pub(crate) fn new(grid: &SdfGrid, base: usize, node: [usize; 3], corners: [Real; 8]) -> Option<Self> {
        let dims = grid.spec().dims();
        for a in 0..3 {
            if node[a] == 0 || node[a] + 3 > dims[a] {
                return None;
            }
        }
        let (sx, sy, sz) = (1, dims[0], dims[0] * dims[1]);
        let values = grid.values();
        // Every node read below lies in this window, which is checked once.
        let lo = base - sz;
        let w = &values[lo..base + 2 * sz + sy + sx + 1];
        let at = |offset: usize| w[offset + sz];
        let v = &corners;
        // Per axis, the sum over the cell's four edges along it of
        // `f(-1) - f(0) - f(1) + f(2)`, twice the mean of the second differences at its ends.
        let edge = |s: usize, off: usize, c0: Real, c1: Real| w[sz + off - s] - c0 - c1 + at(off + 2 * s);
        let dxx = edge(sx, 0, v[0], v[1])
            + edge(sx, sy, v[2], v[3])
            + edge(sx, sz, v[4], v[5])
            + edge(sx, sz + sy, v[6], v[7]);
        let dyy = edge(sy, 0, v[0], v[2])
            + edge(sy, sx, v[1], v[3])
            + edge(sy, sz, v[4], v[6])
            + edge(sy, sz + sx, v[5], v[7]);
        let dzz = edge(sz, 0, v[0], v[4])
            + edge(sz, sx, v[1], v[5])
            + edge(sz, sy, v[2], v[6])
            + edge(sz, sy + sx, v[3], v[7]);
        // Half the mean second difference per axis: the correction is `-k t (1 - t)`.
        let k = [dxx * 0.0625, dyy * 0.0625, dzz * 0.0625];
        Some(Self { node, corners, k })
    }

    /// The cell-local coordinates of `q` (see [`cell_local`]).
    #[inline]
    pub(crate) fn local(&self, origin: &Point, inv_h: Real, q: &Point) -> Option<[Real; 3]> {
        cell_local(origin, inv_h, &self.node, q)
    }

    /// The corrected field at cell-local `t`, metres.
    #[inline]
    pub(crate) fn value(&self, t: [Real; 3]) -> Real {
        let k = &self.k;
        let [tx, ty, tz] = t;
        trilinear(&self.corners, t)
            - k[0] * (tx * (1.0 - tx))
            - k[1] * (ty * (1.0 - ty))
            - k[2] * (tz * (1.0 - tz))
    }

    /// The corrected field's gradient at cell-local `t` (world frame, dimensionless);
    /// `inv_h` is `1 / h`.
    #[inline]
    pub(crate) fn gradient(&self, t: [Real; 3], inv_h: Real) -> Vector {
        let v = &self.corners;
        let k = &self.k;
        let l = |a: Real, b: Real, u: Real| a + u * (b - a);
        let [tx, ty, tz] = t;
        let gx = l(
            l(v[1] - v[0], v[3] - v[2], ty),
            l(v[5] - v[4], v[7] - v[6], ty),
            tz,
        );
        let gy = l(
            l(v[2] - v[0], v[3] - v[1], tx),
            l(v[6] - v[4], v[7] - v[5], tx),
            tz,
        );
        let gz = l(
            l(v[4] - v[0], v[5] - v[1], tx),
            l(v[6] - v[2], v[7] - v[3], tx),
            ty,
        );
        let g = Vector::new(
            gx - k[0] * (1.0 - 2.0 * tx),
            gy - k[1] * (1.0 - 2.0 * ty),
            gz - k[2] * (1.0 - 2.0 * tz),
        );
        g * inv_h
    }
}

/// The coordinates of `q` (metres, the grid's frame) local to the cell whose lowest node
/// is `node`, each in `[0, 1)`; `None` where `q` lies outside the cell. `origin` is the
/// grid's origin and `inv_h` is `1 / h`. The subtraction is exact (the two are within a
/// factor of two), so `t < 1` puts `q`'s coordinate below the next node, and the grid's
/// own lookup in this same cell.
#[inline]
pub(crate) fn cell_local(origin: &Point, inv_h: Real, node: &[usize; 3], q: &Point) -> Option<[Real; 3]> {
    let mut t = [0.0; 3];
    for a in 0..3 {
        t[a] = (q[a] - origin[a]) * inv_h - node[a] as Real;
        if !(0.0..1.0).contains(&t[a]) {
            return None;
        }
    }
    Some(t)
}

/// The trilinear blend of a cell's 8 corner values (x fastest) at cell-local `t`, in the
/// order the grid's own query blends them, so bitwise its value.
#[inline]
pub(crate) fn trilinear(v: &[Real; 8], t: [Real; 3]) -> Real {
    let l = |a: Real, b: Real, t: Real| a + t * (b - a);
    let [tx, ty, tz] = t;
    let (c00, c10) = (l(v[0], v[1], tx), l(v[2], v[3], tx));
    let (c01, c11) = (l(v[4], v[5], tx), l(v[6], v[7], tx));
    l(l(c00, c10, ty), l(c01, c11, ty), tz)
}

/// The contact in `cell` on the corrected field's level set: the span parameter there
/// (see [`HitCell`]) and the corrected field's gradient (world frame). `None` where the
/// second differences need nodes beyond the grid, the path does not enter the corrected
/// field near the trilinear root, or the Newton steps do not settle within `reach` metres
/// of it along the path (a kink, where the correction means nothing). `span` is the
/// length of the cell's span in metres, `inv_h` is `1 / h`.
pub(crate) fn corrected_contact(
    grid: &SdfGrid,
    cell: &HitCell,
    reach: Real,
    span: Real,
    inv_h: Real,
) -> Option<(Real, Vector)> {
    let field = CorrectedCell::new(grid, cell.base, cell.node, cell.corners)?;
    let k = field.k;
    let mut c = cell.cubic.0;
    for a in 0..3 {
        let (x0, dx) = (cell.local[a].0, cell.local[a].1);
        c[0] -= k[a] * (x0 * (1.0 - x0));
        c[1] -= k[a] * (dx * (1.0 - 2.0 * x0));
        c[2] += k[a] * (dx * dx);
    }
    let cubic = Cubic(c);
    let mut s = cell.s;
    let mut settled = false;
    for _ in 0..4 {
        let c = &cubic.0;
        let (f, slope, curvature) = (cubic.eval(s), cubic.slope(s), 2.0 * c[2] + 6.0 * c[3] * s);
        if slope.is_nan() || slope >= 0.0 {
            return None;
        }
        let inv = 1.0 / slope;
        let ds = -f * inv;
        s += ds;
        let moved = (s - cell.s).abs() * span;
        if moved.is_nan() || moved > reach {
            return None;
        }
        // Newton's error after a step is about `f'' ds^2 / (2 f')`: stop once that is
        // below 1e-5 of the span, below the corrected field's own error (on a linear
        // field the cubic is linear and the first step is exact).
        if (curvature * inv).abs() * (ds * ds) <= 2e-5 {
            settled = true;
            break;
        }
    }
    if !settled {
        return None;
    }
    let t: [Real; 3] = std::array::from_fn(|a| cell.local[a].0 + cell.local[a].1 * s);
    Some((s, field.gradient(t, inv_h)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::toi::first_hit;
    use rand::{Rng, SeedableRng};
    use sdf_grid::{FieldKind, GridSpec, Shape, generate::sample_shape};

    fn random_vector(rng: &mut impl Rng, r: Real) -> Vector {
        Vector::new(
            rng.random_range(-r..r),
            rng.random_range(-r..r),
            rng.random_range(-r..r),
        )
    }

    #[test]
    fn quadratic_fields_are_exact() {
        let h = 0.05;
        let spec = GridSpec::new(Point::new(-0.5, -0.5, -0.5), h, [21, 21, 21]).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let mut checked = 0;
        for _ in 0..200 {
            // f(p) = c + g.p + p.A p / 2 with a symmetric A of moderate curvature.
            let g = Vector::new(0.2, 1.0, -0.3).normalize();
            let m = random_vector(&mut rng, 0.8);
            let n = random_vector(&mut rng, 0.8);
            let f = move |p: &Point| {
                let q = p.coords;
                0.01 + g.dot(&q) + 0.5 * (m.dot(&q) * n.dot(&q) + 0.3 * q.norm_squared())
            };
            let grad = move |p: &Point| {
                let q = p.coords;
                g + (m * n.dot(&q) + n * m.dot(&q)) * 0.5 + q * 0.3
            };
            let [nx, ny, nz] = spec.dims();
            let mut values = Vec::with_capacity(nx * ny * nz);
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        values.push(f(&spec.node_position(i, j, k)));
                    }
                }
            }
            let grid = SdfGrid::from_values(spec, FieldKind::Signed, values).unwrap();
            let start = Point::from(random_vector(&mut rng, 0.05)) + Vector::y() * 0.15;
            let v = -Vector::y() + random_vector(&mut rng, 0.4);
            let Some(hit) = first_hit(
                &grid,
                &start,
                &v,
                v.norm(),
                0.4,
                0.0,
                1e-2,
                [Real::NEG_INFINITY; 2],
            ) else {
                continue;
            };
            let cell = hit.cell.unwrap();
            let Some((s, n_c)) = corrected_contact(&grid, &cell, 1.0, 1.0, 1.0 / grid.cell_size()) else {
                continue;
            };
            let t = cell.t0 + s * (cell.t1 - cell.t0);
            let c = start + v * t;
            // On the level set to the Newton steps' stop (1e-5 of the span), and with the
            // field's own gradient there, to rounding.
            let settled = 2e-5 * v.norm() * (cell.t1 - cell.t0) * grad(&c).norm();
            assert!(f(&c).abs() < settled, "{} against {settled}", f(&c));
            assert!((n_c - grad(&c)).norm() < 1e-10, "{n_c:?} vs {:?}", grad(&c));
            checked += 1;
        }
        assert!(checked > 150, "{checked}");
    }

    #[test]
    fn sphere_contacts_and_normals() {
        let h = 0.02;
        let center = Point::new(0.003, -0.002, 0.001);
        let radius = 24.0 * h;
        let sphere = Shape::Sphere { center, radius };
        let grid = sample_shape(
            &sphere,
            GridSpec::new(Point::new(-0.64, -0.64, -0.64), h, [65, 65, 65]).unwrap(),
        )
        .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        let (mut worst_point, mut worst_angle): (Real, Real) = (0.0, 0.0);
        for _ in 0..2000 {
            let dir = random_vector(&mut rng, 1.0).normalize();
            let start = center + dir * (radius + 1.5 * h);
            let v = (-dir + random_vector(&mut rng, 0.5)).normalize() * (3.0 * h);
            let hit = first_hit(
                &grid,
                &start,
                &v,
                v.norm(),
                1.0,
                0.0,
                1e-2,
                [Real::NEG_INFINITY; 2],
            )
            .unwrap();
            let cell = hit.cell.unwrap();
            let (s, g) = corrected_contact(&grid, &cell, 1.0, 1.0, 1.0 / grid.cell_size()).unwrap();
            let c = start + v * (cell.t0 + s * (cell.t1 - cell.t0));
            worst_point = worst_point.max(sphere.distance(&c).abs() / h);
            worst_angle = worst_angle.max(g.normalize().angle(&(c - center).normalize()));
        }
        // Against up to h^2 / (4 r) = 0.01 h and 0.04 rad for the trilinear field.
        assert!(
            worst_point < 1e-3 && worst_angle < 2e-3,
            "{worst_point} h, {worst_angle} rad"
        );
    }
}
