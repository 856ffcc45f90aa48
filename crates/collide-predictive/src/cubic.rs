//! The first root of a cubic on [0, 1]: the trilinear field along a straight path through
//! one cell is a cubic in the path parameter.

use collide_core::math::Real;

/// `c[0] + c[1] s + c[2] s^2 + c[3] s^3`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cubic(pub [Real; 4]);

/// `a + b s`, a linear polynomial.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Linear(pub Real, pub Real);

impl Cubic {
    /// The trilinear interpolant of the 8 corner values `v` (x fastest, as stored in the
    /// grid) along `x(s), y(s), z(s)` in cell-local coordinates.
    ///
    /// Nested like the interpolation itself: the four edges along x are linear in `s`,
    /// their blends along y quadratic, the blend of those along z cubic; 48 operations.
    #[inline]
    pub(crate) fn trilinear(v: &[Real; 8], x: Linear, y: Linear, z: Linear) -> Self {
        // An edge along x from `a` to `b`, as a linear polynomial in `s`.
        let edge = |a: Real, b: Real| {
            let d = b - a;
            [a + d * x.0, d * x.1]
        };
        // The blend of two of them along y, quadratic in `s`.
        let face = |e0: [Real; 2], e1: [Real; 2]| {
            let d = [e1[0] - e0[0], e1[1] - e0[1]];
            [e0[0] + d[0] * y.0, e0[1] + (d[0] * y.1 + d[1] * y.0), d[1] * y.1]
        };
        let g0 = face(edge(v[0], v[1]), edge(v[2], v[3]));
        let g1 = face(edge(v[4], v[5]), edge(v[6], v[7]));
        let d = [g1[0] - g0[0], g1[1] - g0[1], g1[2] - g0[2]];
        Cubic([
            g0[0] + d[0] * z.0,
            g0[1] + (d[0] * z.1 + d[1] * z.0),
            g0[2] + (d[1] * z.1 + d[2] * z.0),
            d[2] * z.1,
        ])
    }

    #[inline]
    pub(crate) fn eval(&self, s: Real) -> Real {
        let c = &self.0;
        ((c[3] * s + c[2]) * s + c[1]) * s + c[0]
    }

    /// The smallest `s` in [0, 1] at which the cubic is `<= 0`, returned as the last
    /// parameter found where it is still positive (so the point stays outside), or 0 when
    /// it is not positive at 0. `None` when it stays positive on all of [0, 1].
    ///
    /// The interval is cut at the roots of the derivative into monotone pieces; the first
    /// piece whose end is not positive brackets the root, which safeguarded Newton steps
    /// then narrow to rounding. No root can be stepped over: each piece is monotone.
    #[cfg(test)]
    pub(crate) fn first_nonpositive(&self) -> Option<Real> {
        self.first_nonpositive_within(0.0)
    }

    /// [`Cubic::first_nonpositive`], but the root is only narrowed until a Newton step
    /// from the positive side is at most `tolerance` (0: to rounding); the parameter
    /// returned is then still positive and within about `tolerance` of the root.
    #[inline(always)]
    pub(crate) fn first_nonpositive_within(&self, tolerance: Real) -> Option<Real> {
        // f(0) is c[0] (Horner's form at 0 would cost a dependent chain of 6 operations).
        let flo = self.0[0];
        if flo <= 0.0 {
            return Some(0.0);
        }
        let [c0, c1, c2, c3] = self.0;
        // Bernstein coefficients on [0, 1]: the cubic lies within their convex hull, so if
        // all are positive it has no root there, and most cells near (not at) a surface
        // are settled here, inlined into the walk, without the derivative's roots. The
        // first two are tested times 3.
        let b1 = 3.0 * c0 + c1;
        let b2 = 3.0 * c0 + (2.0 * c1 + c2);
        let b3 = c0 + c1 + c2 + c3;
        if b1 > 0.0 && b2 > 0.0 && b3 > 0.0 {
            return None;
        }
        self.first_root(flo, tolerance)
    }

    /// [`Cubic::first_nonpositive`] past its quick tests; `flo = f(0) > 0`.
    #[inline(never)]
    fn first_root(&self, mut flo: Real, tolerance: Real) -> Option<Real> {
        let [_, c1, c2, c3] = self.0;
        // A derivative whose Bernstein coefficients are all negative keeps the cubic falling
        // on all of [0, 1]: one monotone piece, without the derivative's roots (most cells
        // where a path enters a body).
        if c1 < 0.0 && c1 + c2 < 0.0 && c1 + 2.0 * c2 + 3.0 * c3 < 0.0 {
            let fhi = self.eval(1.0);
            return (fhi <= 0.0).then(|| self.refine(0.0, 1.0, flo, fhi, tolerance));
        }
        let mut lo = 0.0;
        let mut cuts = [1.0; 3];
        let mut n = 0;
        // Roots of c1 + 2 c2 s + 3 c3 s^2, in the cancellation-free form.
        let (a, b, c) = (3.0 * c3, 2.0 * c2, c1);
        let mut push = |r: Real| {
            if r > 0.0 && r < 1.0 {
                cuts[n] = r;
                n += 1;
            }
        };
        if a == 0.0 {
            if b != 0.0 {
                push(-c / b);
            }
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                let q = -0.5 * (b + b.signum() * disc.sqrt());
                if q != 0.0 {
                    push(q / a);
                    push(c / q);
                }
            }
        }
        if n == 2 && cuts[1] < cuts[0] {
            cuts.swap(0, 1);
        }
        for &hi in &cuts[..n + 1] {
            let fhi = self.eval(hi);
            if fhi <= 0.0 {
                return Some(self.refine(lo, hi, flo, fhi, tolerance));
            }
            (lo, flo) = (hi, fhi);
        }
        None
    }

    /// `c[1] + 2 c[2] s + 3 c[3] s^2`, the derivative.
    #[inline]
    pub(crate) fn slope(&self, s: Real) -> Real {
        let c = &self.0;
        (3.0 * c[3] * s + 2.0 * c[2]) * s + c[1]
    }

    /// Narrows `[lo, hi]` with `flo = f(lo) > 0 >= fhi = f(hi)` on a monotone piece to a
    /// width of `TOLERANCE`, or until a Newton step from the positive side is at most
    /// `tolerance`; returns `lo`, where the cubic is still positive.
    ///
    /// Newton steps from a secant start, kept inside the bracket (bisection where a step
    /// leaves it), converge quadratically where regula falsi stalls on one side. Newton
    /// approaches a root from one side only, so once its step is below the tolerance it is
    /// pushed just past the root, which closes the bracket from the other side.
    fn refine(&self, mut lo: Real, mut hi: Real, flo: Real, fhi: Real, tolerance: Real) -> Real {
        /// Bracket width at which to stop, in units of the cell-local path parameter (the
        /// contact is then known to a few rounding units of the cell size).
        const TOLERANCE: Real = 1e-15;
        let mut x = (lo * fhi - hi * flo) / (fhi - flo);
        for _ in 0..100 {
            if !(x > lo && x < hi) {
                x = 0.5 * (lo + hi);
                if !(x > lo && x < hi) {
                    break;
                }
            }
            let fx = self.eval(x);
            if fx > 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            if hi - lo <= TOLERANCE {
                break;
            }
            let step = -fx / self.slope(x);
            if fx > 0.0 && step.abs() <= tolerance {
                break;
            }
            x = if step.abs() < 0.25 * TOLERANCE {
                x + step + if fx > 0.0 { 0.5 } else { -0.5 } * TOLERANCE
            } else {
                x + step
            };
        }
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rstest::rstest;

    #[rstest]
    #[case([0.5, -1.0, 0.0, 0.0], Some(0.5))]
    #[case([0.5, 1.0, 0.0, 0.0], None)]
    #[case([-0.1, 1.0, 0.0, 0.0], Some(0.0))]
    // Dips below zero between 0.4 and 0.6 and comes back: both ends positive.
    #[case([0.24, -1.0, 1.0, 0.0], Some(0.4))]
    // Touches zero at its minimum 0.5 exactly: a contact.
    #[case([0.25, -1.0, 1.0, 0.0], Some(0.5))]
    #[case([0.2500001, -1.0, 1.0, 0.0], None)]
    // (s - 0.2)(s - 0.5)(s - 0.9) shifted up: first root of the cubic.
    #[case([-0.09 + 0.1, 0.73, -1.6, 1.0], None)]
    fn first_roots(#[case] c: [Real; 4], #[case] expected: Option<Real>) {
        let got = Cubic(c).first_nonpositive();
        match (got, expected) {
            (None, None) => {}
            (Some(g), Some(e)) => assert!((g - e).abs() < 1e-7, "{g} vs {e}"),
            _ => panic!("{got:?} vs {expected:?}"),
        }
    }

    #[test]
    fn finds_the_first_of_three_roots() {
        // -(s - 0.2)(s - 0.5)(s - 0.9): positive before 0.2.
        let c = Cubic([0.09, -0.73, 1.6, -1.0]);
        let s = c.first_nonpositive().unwrap();
        assert!((s - 0.2).abs() < 1e-14, "{s}");
        assert!(c.eval(s) > 0.0);
    }

    #[test]
    fn never_misses_a_sampled_sign_change() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..20_000 {
            let c = Cubic([
                rng.random_range(0.0..1.0),
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
            ]);
            let first_sampled = (0..=2000).map(|i| i as Real / 2000.0).find(|&s| c.eval(s) <= 0.0);
            match (c.first_nonpositive(), first_sampled) {
                (Some(r), Some(s)) => assert!(r <= s + 1e-12, "{c:?}: {r} after {s}"),
                (Some(r), None) => assert!(c.eval(r + 1e-9).min(c.eval(r)) < 1e-6, "{c:?}: {r}"),
                (None, Some(s)) => panic!("{c:?}: missed the root near {s}"),
                (None, None) => {}
            }
        }
    }

    #[test]
    fn trilinear_matches_direct_interpolation() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for _ in 0..1000 {
            let v: [Real; 8] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let x = Linear(rng.random_range(0.0..1.0), rng.random_range(-1.0..1.0));
            let y = Linear(rng.random_range(0.0..1.0), rng.random_range(-1.0..1.0));
            let z = Linear(rng.random_range(0.0..1.0), rng.random_range(-1.0..1.0));
            let c = Cubic::trilinear(&v, x, y, z);
            let s: Real = rng.random_range(0.0..1.0);
            let (px, py, pz) = (x.0 + x.1 * s, y.0 + y.1 * s, z.0 + z.1 * s);
            let l = |a: Real, b: Real, t: Real| a + t * (b - a);
            let direct = l(
                l(l(v[0], v[1], px), l(v[2], v[3], px), py),
                l(l(v[4], v[5], px), l(v[6], v[7], px), py),
                pz,
            );
            assert!((c.eval(s) - direct).abs() < 1e-12);
        }
    }
}
