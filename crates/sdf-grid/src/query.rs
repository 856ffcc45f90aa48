//! Point queries on an [`SdfGrid`]: trilinear distance, its analytic gradient, and a
//! smoother central-difference gradient.
//!
//! Inside the node box the distance is the trilinear interpolant of the node values, so a
//! field that is linear in space is reproduced exactly up to rounding. Outside the box a
//! point is clamped onto it and the value there is returned: the field is extended
//! constantly along the box's outward normal. That value is never NaN, and for surfaces
//! stored inside the box it never overstates the clearance: projecting onto a convex box
//! only shortens the distance to anything inside it. (Adding the distance to the box, the
//! other common choice, would overstate it for a surface that is cut by the box, such as a
//! plane.) A solid that touches the box, like the walls of a container, stays solid beyond
//! it.

use crate::grid::SdfGrid;
use crate::math::{Point, Real, Vector};

/// A distance and its gradient, from one cell lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistanceGradient {
    /// Interpolated distance, metres (negative inside a solid for signed fields).
    pub distance: Real,
    /// Gradient of the distance (dimensionless; close to unit length for a true distance
    /// field, world frame).
    pub gradient: Vector,
}

/// The cell a point falls in and its local coordinates.
#[derive(Clone, Copy, Debug)]
struct Cell {
    /// Linear index of the cell's lowest node.
    base: usize,
    /// Lowest node per axis.
    ijk: [usize; 3],
    /// Local coordinates in [0, 1].
    t: [Real; 3],
    /// Whether the point lay within the node box along each axis (else it was clamped).
    within: [bool; 3],
}

#[inline(always)]
fn lerp(a: Real, b: Real, t: Real) -> Real {
    a + t * (b - a)
}

impl SdfGrid {
    #[inline(always)]
    fn locate(&self, p: &Point) -> Cell {
        let dims = self.spec.dims();
        let origin = self.spec.origin();
        let inv_h = self.inv_h;
        let strides = [1, dims[0], dims[0] * dims[1]];
        let mut cell = Cell {
            base: 0,
            ijk: [0; 3],
            t: [0.0; 3],
            within: [true; 3],
        };
        for a in 0..3 {
            let max = (dims[a] - 1) as Real;
            let u = (p[a] - origin[a]) * inv_h;
            // NaN falls through both comparisons and stays NaN; its cast to usize is 0,
            // so a NaN coordinate yields a NaN value and never an out-of-bounds read.
            let uc = if u < 0.0 {
                cell.within[a] = false;
                0.0
            } else if u > max {
                cell.within[a] = false;
                max
            } else {
                u
            };
            let i = (uc as usize).min(dims[a] - 2);
            cell.ijk[a] = i;
            cell.t[a] = uc - i as Real;
            cell.base += i * strides[a];
        }
        cell
    }

    #[inline(always)]
    fn corners(&self, base: usize) -> [Real; 8] {
        let [nx, ny, _] = self.spec.dims();
        let v = &self.values;
        let (sy, sz) = (nx, nx * ny);
        [
            v[base],
            v[base + 1],
            v[base + sy],
            v[base + sy + 1],
            v[base + sz],
            v[base + sz + 1],
            v[base + sz + sy],
            v[base + sz + sy + 1],
        ]
    }

    /// Interpolated distance at `p` (world, metres). See the module doc for points outside
    /// the grid.
    #[inline(always)]
    pub fn distance(&self, p: &Point) -> Real {
        let c = self.locate(p);
        let v = self.corners(c.base);
        let [tx, ty, tz] = c.t;
        let c00 = lerp(v[0], v[1], tx);
        let c10 = lerp(v[2], v[3], tx);
        let c01 = lerp(v[4], v[5], tx);
        let c11 = lerp(v[6], v[7], tx);
        lerp(lerp(c00, c10, ty), lerp(c01, c11, ty), tz)
    }

    /// A lower bound on [`SdfGrid::distance`] at `p` (metres): the smallest node value of
    /// the block of 8³ cells around `p`'s cell, from a summary 1/512 the size of the grid
    /// that stays in cache. The interpolant is a convex blend of its cell's corners, so it
    /// never drops below this; far from every surface the bound alone can show that a
    /// particle cannot reach one, without touching the grid.
    #[inline(always)]
    pub fn lower_bound(&self, p: &Point) -> Real {
        let dims = self.spec.dims();
        let origin = self.spec.origin();
        let b = &self.blocks;
        let mut idx = 0;
        let mut stride = 1;
        for a in 0..3 {
            let u = (p[a] - origin[a]) * self.inv_h;
            // The cast saturates: NaN and negative values give cell 0.
            let cell = (u as usize).min(dims[a] - 2);
            idx += (cell / crate::grid::BLOCK) * stride;
            stride *= b.dims[a];
        }
        b.min[idx]
    }

    /// The exact gradient of the trilinear interpolant at `p` (world frame, dimensionless).
    /// It is continuous across faces only in the tangential components; zero along an axis
    /// on which `p` lies outside the grid, where the field is constant.
    #[inline]
    pub fn gradient(&self, p: &Point) -> Vector {
        self.distance_and_gradient(p).gradient
    }

    /// Distance and analytic gradient from one cell lookup.
    #[inline]
    pub fn distance_and_gradient(&self, p: &Point) -> DistanceGradient {
        let c = self.locate(p);
        let v = self.corners(c.base);
        let [tx, ty, tz] = c.t;
        let inv_h = self.inv_h;
        let c00 = lerp(v[0], v[1], tx);
        let c10 = lerp(v[2], v[3], tx);
        let c01 = lerp(v[4], v[5], tx);
        let c11 = lerp(v[6], v[7], tx);
        let c0 = lerp(c00, c10, ty);
        let c1 = lerp(c01, c11, ty);
        let dx = lerp(
            lerp(v[1] - v[0], v[3] - v[2], ty),
            lerp(v[5] - v[4], v[7] - v[6], ty),
            tz,
        );
        let dy = lerp(c10 - c00, c11 - c01, tz);
        let dz = c1 - c0;
        let mut g = Vector::new(dx, dy, dz) * inv_h;
        for a in 0..3 {
            if !c.within[a] {
                g[a] = 0.0;
            }
        }
        DistanceGradient {
            distance: lerp(c0, c1, tz),
            gradient: g,
        }
    }

    /// Central-difference gradient at a node (one-sided on the grid's faces), world frame.
    #[inline]
    fn nodal_gradient(&self, ijk: [usize; 3]) -> Vector {
        let dims = self.spec.dims();
        let inv_h = self.inv_h;
        let mut g = Vector::zeros();
        for a in 0..3 {
            let mut lo = ijk;
            let mut hi = ijk;
            if ijk[a] > 0 {
                lo[a] -= 1;
            }
            if ijk[a] + 1 < dims[a] {
                hi[a] += 1;
            }
            // One cell on the grid's faces, two inside; a multiply, not a divide, per axis.
            let inv_span = if hi[a] - lo[a] == 2 { 0.5 * inv_h } else { inv_h };
            g[a] = (self.node_value(hi[0], hi[1], hi[2]) - self.node_value(lo[0], lo[1], lo[2])) * inv_span;
        }
        g
    }

    /// Gradient from central differences of the node values, interpolated trilinearly to
    /// `p` (world frame). Unlike [`SdfGrid::gradient`] it is continuous everywhere and
    /// second-order accurate for smooth fields, so it is the better surface normal; it
    /// reads 32 nodes instead of 8. Outside the grid it is the value at the clamped point.
    pub fn gradient_central(&self, p: &Point) -> Vector {
        let c = self.locate(p);
        let [i, j, k] = c.ijk;
        let [tx, ty, tz] = c.t;
        let g = |di: usize, dj: usize, dk: usize| self.nodal_gradient([i + di, j + dj, k + dk]);
        let l = |a: Vector, b: Vector, t: Real| a + (b - a) * t;
        let c00 = l(g(0, 0, 0), g(1, 0, 0), tx);
        let c10 = l(g(0, 1, 0), g(1, 1, 0), tx);
        let c01 = l(g(0, 0, 1), g(1, 0, 1), tx);
        let c11 = l(g(0, 1, 1), g(1, 1, 1), tx);
        l(l(c00, c10, ty), l(c01, c11, ty), tz)
    }

    /// Distance (trilinear) and central-difference gradient at `p`.
    pub fn distance_and_central_gradient(&self, p: &Point) -> DistanceGradient {
        DistanceGradient {
            distance: self.distance(p),
            gradient: self.gradient_central(p),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::grid::{FieldKind, GridSpec, SdfGrid};
    use crate::math::{Point, Vector};
    use rand::{Rng, SeedableRng};
    use rstest::rstest;

    fn linear_grid(h: f64, g: Vector, c: f64) -> SdfGrid {
        let spec = GridSpec::new(Point::new(-1.3, -0.7, 0.2), h, [9, 7, 8]).unwrap();
        let mut v = Vec::new();
        let [nx, ny, nz] = spec.dims();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    v.push(g.dot(&spec.node_position(i, j, k).coords) + c);
                }
            }
        }
        SdfGrid::from_values(spec, FieldKind::Signed, v).unwrap()
    }

    #[rstest]
    #[case(0.1, Vector::new(0.0, 1.0, 0.0), -4.0)]
    #[case(0.25, Vector::new(0.6, -0.8, 0.0), 0.3)]
    #[case(0.037, Vector::new(0.48, 0.6, 0.64), 1.1)]
    fn linear_fields_are_exact(#[case] h: f64, #[case] g: Vector, #[case] c: f64) {
        let grid = linear_grid(h, g, c);
        let b = grid.spec().bounds();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            let p = Point::new(
                rng.random_range(b.min.x..b.max.x),
                rng.random_range(b.min.y..b.max.y),
                rng.random_range(b.min.z..b.max.z),
            );
            let exact = g.dot(&p.coords) + c;
            let dg = grid.distance_and_gradient(&p);
            assert!((dg.distance - exact).abs() < 1e-13, "{} vs {exact}", dg.distance);
            assert!((dg.gradient - g).norm() < 1e-12);
            assert!((grid.gradient_central(&p) - g).norm() < 1e-12);
            assert_eq!(grid.distance(&p), dg.distance);
        }
    }

    #[test]
    fn outside_points_clamp_and_never_nan() {
        let g = Vector::new(0.0, 1.0, 0.0);
        let grid = linear_grid(0.1, g, 0.0);
        let b = grid.spec().bounds();
        let far = Point::new(b.max.x + 50.0, -0.3, b.min.z - 3.0);
        let d = grid.distance(&far);
        assert!((d + 0.3).abs() < 1e-13);
        let dg = grid.distance_and_gradient(&far);
        assert_eq!(dg.gradient.x, 0.0);
        assert!((dg.gradient.y - 1.0).abs() < 1e-12);
        assert_eq!(dg.gradient.z, 0.0);
        let huge = Point::new(1e300, -1e300, f64::INFINITY);
        assert!(grid.distance(&huge).is_finite());
        assert!(grid.gradient_central(&huge).iter().all(|c| c.is_finite()));
    }

    #[test]
    fn lower_bound_never_exceeds_the_distance() {
        let spec = GridSpec::new(Point::new(-1.0, -1.0, -1.0), 0.05, [41, 23, 37]).unwrap();
        let mut v = Vec::new();
        for k in 0..37 {
            for j in 0..23 {
                for i in 0..41 {
                    v.push(spec.node_position(i, j, k).coords.norm() - 0.4);
                }
            }
        }
        let grid = SdfGrid::from_values(spec, FieldKind::Signed, v).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut tight = 0;
        for _ in 0..20_000 {
            let p = Point::new(
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..0.5),
                rng.random_range(-1.5..1.5),
            );
            let (lb, d) = (grid.lower_bound(&p), grid.distance(&p));
            assert!(lb <= d, "{lb} > {d} at {p:?}");
            if d - lb < 0.6 {
                tight += 1;
            }
        }
        assert!(
            tight > 10_000,
            "the bound is within a block's reach of the distance"
        );
    }

    #[test]
    fn lipschitz_bounds_differences() {
        let grid = linear_grid(0.1, Vector::new(0.48, 0.6, 0.64), 0.0);
        assert!((grid.lipschitz() - 1.0).abs() < 1e-9);
    }
}
