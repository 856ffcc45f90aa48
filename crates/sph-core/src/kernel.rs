//! Smoothing kernels: Müller et al. 2003 (poly6, spiky, viscosity) and the cubic spline.
//!
//! Every kernel has compact support `h` (metres) and integrates to one over space. Values
//! are in 1/m³, gradients (with respect to the first point of `d = x_i - x_j`) in 1/m⁴.

use std::f64::consts::PI;

use crate::math::{Real, Vector};

/// A radially symmetric smoothing kernel with support radius `h`.
pub trait Kernel: Copy + Send + Sync {
    /// The support radius `h`, metres.
    fn support(&self) -> Real;

    /// `W(r)` at distance `r >= 0` (1/m³); zero for `r >= h`. ([`Viscosity`] is singular
    /// at `r = 0`, like `1/r`, and returns a huge or infinite value there.)
    fn value(&self, r: Real) -> Real;

    /// `W` from the squared distance, for loops that have `r²` already.
    #[inline]
    fn value_r2(&self, r2: Real) -> Real {
        self.value(r2.sqrt())
    }

    /// `dW/dr` at distance `r >= 0` (1/m⁴); zero for `r >= h`.
    fn derivative(&self, r: Real) -> Real;

    /// `∇_i W(x_i - x_j)` for `d = x_i - x_j` (1/m⁴): points from `x_i` towards `x_j`
    /// where the kernel falls with distance; zero at `d = 0` and outside the support.
    #[inline]
    fn gradient(&self, d: &Vector) -> Vector {
        let r2 = d.norm_squared();
        let h = self.support();
        if r2 >= h * h || r2 == 0.0 {
            return Vector::zeros();
        }
        let r = r2.sqrt();
        d * (self.derivative(r) / r)
    }
}

/// Müller et al.'s poly6 kernel, used for densities: `315/(64 π h⁹) (h² - r²)³`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poly6 {
    h: Real,
    h2: Real,
    coef: Real,
}

impl Poly6 {
    /// A poly6 kernel with support `h` (metres, positive).
    pub fn new(h: Real) -> Self {
        Self {
            h,
            h2: h * h,
            coef: 315.0 / (64.0 * PI * h.powi(9)),
        }
    }
}

impl Kernel for Poly6 {
    fn support(&self) -> Real {
        self.h
    }

    fn value(&self, r: Real) -> Real {
        self.value_r2(r * r)
    }

    #[inline]
    fn value_r2(&self, r2: Real) -> Real {
        if r2 >= self.h2 {
            return 0.0;
        }
        let x = self.h2 - r2;
        self.coef * x * x * x
    }

    fn derivative(&self, r: Real) -> Real {
        if r >= self.h {
            return 0.0;
        }
        let x = self.h2 - r * r;
        -6.0 * self.coef * r * x * x
    }
}

/// Müller et al.'s spiky kernel, whose gradient does not vanish at `r = 0`, for pressure:
/// `15/(π h⁶) (h - r)³`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spiky {
    h: Real,
    coef: Real,
}

impl Spiky {
    /// A spiky kernel with support `h` (metres, positive).
    pub fn new(h: Real) -> Self {
        Self {
            h,
            coef: 15.0 / (PI * h.powi(6)),
        }
    }
}

impl Kernel for Spiky {
    fn support(&self) -> Real {
        self.h
    }

    fn value(&self, r: Real) -> Real {
        if r >= self.h {
            return 0.0;
        }
        let x = self.h - r;
        self.coef * x * x * x
    }

    #[inline]
    fn derivative(&self, r: Real) -> Real {
        if r >= self.h {
            return 0.0;
        }
        let x = self.h - r;
        -3.0 * self.coef * x * x
    }
}

/// Müller et al.'s viscosity kernel, whose Laplacian is positive everywhere in the
/// support: `15/(2 π h³) (-r³/(2h³) + r²/h² + h/(2r) - 1)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viscosity {
    h: Real,
    coef: Real,
    lap: Real,
}

impl Viscosity {
    /// A viscosity kernel with support `h` (metres, positive).
    pub fn new(h: Real) -> Self {
        Self {
            h,
            coef: 15.0 / (2.0 * PI * h.powi(3)),
            lap: 45.0 / (PI * h.powi(6)),
        }
    }

    /// `∇²W(r)` (1/m⁵): `45/(π h⁶) (h - r)`, positive inside the support.
    #[inline]
    pub fn laplacian(&self, r: Real) -> Real {
        if r >= self.h { 0.0 } else { self.lap * (self.h - r) }
    }
}

impl Kernel for Viscosity {
    fn support(&self) -> Real {
        self.h
    }

    fn value(&self, r: Real) -> Real {
        if r >= self.h {
            return 0.0;
        }
        // The kernel is singular at the origin, like 1/r; the singularity integrates.
        let q = r / self.h;
        self.coef * (-0.5 * q * q * q + q * q + 0.5 / q.max(Real::MIN_POSITIVE) - 1.0)
    }

    fn derivative(&self, r: Real) -> Real {
        if r >= self.h {
            return 0.0;
        }
        let h = self.h;
        let r = r.max(Real::MIN_POSITIVE.sqrt());
        self.coef * (-1.5 * r * r / (h * h * h) + 2.0 * r / (h * h) - 0.5 * h / (r * r))
    }
}

/// The cubic B-spline kernel with support `h` (as in SPlisHSPlasH: `q = r/h`,
/// `8/(π h³) (6q³ - 6q² + 1)` for `q <= 1/2`, `16/(π h³) (1 - q)³` for `q <= 1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicSpline {
    h: Real,
    inv_h: Real,
    k: Real,
    l: Real,
}

impl CubicSpline {
    /// A cubic spline with support `h` (metres, positive).
    pub fn new(h: Real) -> Self {
        let k = 8.0 / (PI * h.powi(3));
        Self {
            h,
            inv_h: 1.0 / h,
            k,
            l: 6.0 * k,
        }
    }
}

impl Kernel for CubicSpline {
    fn support(&self) -> Real {
        self.h
    }

    #[inline]
    fn value(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        if q >= 1.0 {
            0.0
        } else if q <= 0.5 {
            self.k * (6.0 * q * q * (q - 1.0) + 1.0)
        } else {
            let x = 1.0 - q;
            2.0 * self.k * x * x * x
        }
    }

    #[inline]
    fn derivative(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        if q >= 1.0 {
            0.0
        } else if q <= 0.5 {
            self.l * self.inv_h * q * (3.0 * q - 2.0)
        } else {
            let x = 1.0 - q;
            -self.l * self.inv_h * x * x
        }
    }
}

/// A kernel by name: what a solver uses for densities and for pressure gradients, so the
/// wall tables match it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityKernel {
    /// [`Poly6`].
    Poly6,
    /// [`CubicSpline`].
    CubicSpline,
    /// [`Spiky`] (for pressure gradients only).
    Spiky,
}

/// `s³ Σ W(|x|)` over the cubic lattice of spacing `s` (metres): what a particle in a
/// fluid at rest spacing counts as its volume fraction. The continuous integral is 1; the
/// lattice sum differs by the kernel's quadrature error (about +1% for poly6 at `h = 2s`),
/// and densities are divided by it so that the rest lattice has the rest density.
///
/// Returns NaN for a spacing that is not positive or is below a thousandth of the support
/// (which no fluid the driver accepts has: its support is a small multiple of the spacing).
pub fn lattice_sum<K: Kernel>(kernel: &K, s: Real) -> Real {
    if !(s > 0.0 && kernel.support() / s <= 1e3) {
        return Real::NAN;
    }
    let n = (kernel.support() / s).ceil() as i64;
    let mut sum = 0.0;
    for z in -n..=n {
        for y in -n..=n {
            for x in -n..=n {
                let r2 = ((x * x + y * y + z * z) as Real) * s * s;
                sum += kernel.value_r2(r2);
            }
        }
    }
    sum * s * s * s
}

/// Integrates `f` over `[a, b]` with composite Simpson's rule on `n` (even) intervals.
#[cfg(test)]
pub(crate) fn simpson(a: Real, b: Real, n: usize, f: impl Fn(Real) -> Real) -> Real {
    let n = n + n % 2;
    let dx = (b - a) / n as Real;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(a + dx * i as Real);
    }
    s * dx / 3.0
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rstest::rstest;

    use super::*;

    fn all(h: Real) -> (Poly6, Spiky, Viscosity, CubicSpline) {
        (
            Poly6::new(h),
            Spiky::new(h),
            Viscosity::new(h),
            CubicSpline::new(h),
        )
    }

    /// `4π ∫ W r² dr` over the support.
    fn mass<K: Kernel>(k: &K) -> Real {
        // The viscosity kernel is singular like 1/r at the origin; r² W(r) still tends to zero.
        4.0 * PI
            * simpson(0.0, k.support(), 20_000, |r| {
                if r == 0.0 { 0.0 } else { k.value(r) * r * r }
            })
    }

    #[rstest]
    #[case(0.01)]
    #[case(0.08)]
    #[case(0.5)]
    #[case(2.0)]
    fn kernels_integrate_to_one(#[case] h: Real) {
        let (p, s, v, c) = all(h);
        for (name, m) in [
            ("poly6", mass(&p)),
            ("spiky", mass(&s)),
            ("viscosity", mass(&v)),
            ("cubic", mass(&c)),
        ] {
            assert!((m - 1.0).abs() < 1e-6, "{name} at h = {h}: {m}");
        }
    }

    #[rstest]
    #[case(1.0097751668946853, true)]
    #[case(0.9999724660910431, false)]
    fn lattice_sums_at_twice_the_spacing(#[case] expected: Real, #[case] poly6: bool) {
        // Reference values summed independently (in double precision) at h = 2s.
        let s = 0.04;
        let got = if poly6 {
            lattice_sum(&Poly6::new(2.0 * s), s)
        } else {
            lattice_sum(&CubicSpline::new(2.0 * s), s)
        };
        assert!((got - expected).abs() < 1e-12, "{got}");
    }

    #[rstest]
    #[case(0.01)]
    #[case(0.08)]
    #[case(2.0)]
    fn kernels_vanish_at_and_beyond_the_support(#[case] h: Real) {
        let (p, s, v, c) = all(h);
        for r in [h, 1.5 * h] {
            assert_eq!(p.value(r), 0.0);
            assert_eq!(s.value(r), 0.0);
            assert_eq!(v.value(r), 0.0);
            assert_eq!(c.value(r), 0.0);
            assert_eq!(v.laplacian(r), 0.0);
        }
        // And continuously: just inside, the value is tiny against the peak.
        let r = h * (1.0 - 1e-6);
        assert!(p.value(r) < 1e-12 * p.value(0.0));
        assert!(c.value(r) < 1e-12 * c.value(0.0));
    }

    fn check_symmetry_and_sign<K: Kernel>(k: &K, name: &str, rng: &mut ChaCha8Rng) {
        let h = k.support();
        for _ in 0..2000 {
            let d = Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ) * h;
            let r = d.norm();
            assert_eq!(k.value(r), k.value((-d).norm()), "{name}: W must be even");
            let g = k.gradient(&d);
            let gm = k.gradient(&-d);
            assert!(
                (g + gm).norm() <= 1e-12 * g.norm().max(1e-300),
                "{name}: gradient must be odd"
            );
            // The kernel falls with distance, so the gradient points back towards j.
            assert!(g.dot(&d) <= 0.0, "{name}: gradient sign at r = {r}");
            if r < h * 0.98 && r > h * 0.02 {
                assert!(
                    g.dot(&d) < 0.0,
                    "{name}: gradient must not vanish inside at r = {r}"
                );
            }
        }
    }

    #[rstest]
    #[case(0.02, 1)]
    #[case(0.08, 2)]
    #[case(1.0, 3)]
    fn gradients_are_odd_and_point_inwards(#[case] h: Real, #[case] seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (p, s, v, c) = all(h);
        check_symmetry_and_sign(&p, "poly6", &mut rng);
        check_symmetry_and_sign(&s, "spiky", &mut rng);
        check_symmetry_and_sign(&v, "viscosity", &mut rng);
        check_symmetry_and_sign(&c, "cubic", &mut rng);
    }

    fn check_derivative<K: Kernel>(k: &K, name: &str) {
        let h = k.support();
        for i in 1..40 {
            let r = h * i as Real / 40.0;
            let e = 1e-6 * h;
            let fd = (k.value(r + e) - k.value(r - e)) / (2.0 * e);
            let an = k.derivative(r);
            assert!(
                (fd - an).abs() <= 1e-5 * an.abs().max(k.value(0.1 * h) / h),
                "{name} at r/h = {}: {fd} vs {an}",
                r / h
            );
        }
    }

    #[rstest]
    #[case(0.03)]
    #[case(0.08)]
    #[case(1.5)]
    fn derivatives_match_finite_differences(#[case] h: Real) {
        let (p, s, v, c) = all(h);
        check_derivative(&p, "poly6");
        check_derivative(&s, "spiky");
        check_derivative(&v, "viscosity");
        check_derivative(&c, "cubic");
    }

    #[rstest]
    #[case(0.02)]
    #[case(0.08)]
    #[case(1.0)]
    fn viscosity_laplacian_is_positive_and_consistent(#[case] h: Real) {
        let v = Viscosity::new(h);
        for i in 1..50 {
            let r = h * i as Real / 50.0;
            assert!(v.laplacian(r) > 0.0);
            if i < 5 {
                // W' grows like 1/r² at the origin; finite differences lose all digits.
                continue;
            }
            // The Laplacian of a radial function: W'' + 2 W' / r.
            let e = 1e-5 * h;
            let d2 = (v.derivative(r + e) - v.derivative(r - e)) / (2.0 * e);
            let lap = d2 + 2.0 * v.derivative(r) / r;
            assert!(
                (lap - v.laplacian(r)).abs() <= 1e-4 * v.laplacian(0.0),
                "r/h = {}",
                r / h
            );
        }
    }
}
