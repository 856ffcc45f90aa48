//! The wall's share of a particle's density, as a function of its distance to the wall.
//!
//! A particle at distance `d` (metres) from a flat wall misses the neighbours the wall's
//! side of space would hold. As in Harada et al. 2007, the wall is taken to be the fluid's
//! own rest lattice continued beyond the surface: layers at depths `(k + 1/2) s` below it,
//! `s` the spacing. The missing volume fraction is then the lattice sum
//!
//! `Z(d) = (s³ / c) Σ_{k >= 0} Σ_{i,j} W(|(i s, j s, d + (k + 1/2) s)|)`
//!
//! with `c` the full lattice's sum (see [`lattice_sum`]), so a
//! fluid at rest spacing against a wall has exactly the rest density in its first layer
//! (the continuous half-space integral overestimates it by 2-4% for the usual kernels at
//! `h = 2s`, which pushes fluid off walls and out of corners). The wall adds `rho0 Z(d)`
//! to the density and `∇Z = -A(d) n` to the pressure sums, `A = -dZ/dd` and `n` the unit
//! normal into the fluid. Both are tabulated once per kernel and interpolated linearly.

use crate::error::{Result, SphError};
use crate::kernel::{Kernel, lattice_sum};
use crate::math::Real;

/// Table intervals over `[-h, h]`.
const SAMPLES: usize = 512;

/// `Z(d)` and `A(d)` of one kernel and spacing, tabulated on `d ∈ [-h, h]`.
#[derive(Clone, Debug)]
pub struct WallTable {
    h: Real,
    inv_step: Real,
    volume: Vec<Real>,
    slab: Vec<Real>,
}

impl WallTable {
    /// Tabulates the wall terms of `kernel` for particles at `spacing` (metres).
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] for a spacing that is not positive or is below a
    /// thousandth of the kernel's support.
    pub fn new<K: Kernel>(kernel: &K, spacing: Real) -> Result<Self> {
        let h = kernel.support();
        let s = spacing;
        if !(s > 0.0 && h / s <= 1e3) {
            return Err(SphError::InvalidParameter {
                name: "spacing",
                value: s,
                reason: "must be positive and at least a thousandth of the support radius",
            });
        }
        let step = 2.0 * h / SAMPLES as Real;
        let norm = s * s * s / lattice_sum(kernel, s);
        let lateral = (h / s).ceil() as i64;
        let mut volume = Vec::with_capacity(SAMPLES + 1);
        let mut slab = Vec::with_capacity(SAMPLES + 1);
        for t in 0..=SAMPLES {
            let d = -h + step * t as Real;
            let (mut z, mut a) = (0.0, 0.0);
            let mut k = 0;
            loop {
                let dz = d + (k as Real + 0.5) * s;
                if dz >= h {
                    break;
                }
                for j in -lateral..=lateral {
                    for i in -lateral..=lateral {
                        let r2 = ((i * i + j * j) as Real) * s * s + dz * dz;
                        if r2 >= h * h {
                            continue;
                        }
                        let r = r2.sqrt();
                        z += kernel.value(r);
                        if r > 0.0 {
                            a -= kernel.derivative(r) * dz / r;
                        }
                    }
                }
                k += 1;
            }
            volume.push(z * norm);
            slab.push(a * norm);
        }
        Ok(Self {
            h,
            inv_step: 1.0 / step,
            volume,
            slab,
        })
    }

    /// The support radius the table was built for, metres.
    pub fn support(&self) -> Real {
        self.h
    }

    /// `(Z(d), A(d))` at signed distance `d` (metres, positive on the fluid side):
    /// `Z` dimensionless, `A` in 1/m. Both are 0 beyond `h`; below `-h` they keep their
    /// values at `-h` (a particle that deep is projected out by the collision pass).
    #[inline]
    pub fn sample(&self, d: Real) -> (Real, Real) {
        if d >= self.h {
            return (0.0, 0.0);
        }
        if d.is_nan() || d <= -self.h {
            return (self.volume[0], self.slab[0]);
        }
        let x = (d + self.h) * self.inv_step;
        let i = (x as usize).min(SAMPLES - 1);
        let t = x - i as Real;
        (
            self.volume[i] + t * (self.volume[i + 1] - self.volume[i]),
            self.slab[i] + t * (self.slab[i + 1] - self.slab[i]),
        )
    }
}

#[cfg(test)]
mod tests {
    use rstest::rstest;

    use super::*;
    use crate::kernel::{CubicSpline, Poly6, Spiky};

    /// The first layers of a rest lattice against a wall, summed directly.
    fn layer_density<K: Kernel>(k: &K, s: Real, layer: i64) -> Real {
        let n = (k.support() / s).ceil() as i64;
        let mut sum = 0.0;
        for z in -n..=n {
            if layer + z < 0 {
                continue;
            }
            for y in -n..=n {
                for x in -n..=n {
                    sum += k.value_r2(((x * x + y * y + z * z) as Real) * s * s);
                }
            }
        }
        sum * s * s * s / lattice_sum(k, s)
    }

    #[rstest]
    #[case(0.04, 2.0)]
    #[case(0.02, 2.0)]
    #[case(0.04, 3.0)]
    fn a_rest_lattice_against_a_wall_has_rest_density(#[case] s: Real, #[case] factor: Real) {
        let h = factor * s;
        for (name, fluid0, fluid1, t) in [
            (
                "poly6",
                layer_density(&Poly6::new(h), s, 0),
                layer_density(&Poly6::new(h), s, 1),
                WallTable::new(&Poly6::new(h), s).unwrap(),
            ),
            (
                "cubic",
                layer_density(&CubicSpline::new(h), s, 0),
                layer_density(&CubicSpline::new(h), s, 1),
                WallTable::new(&CubicSpline::new(h), s).unwrap(),
            ),
        ] {
            let first = fluid0 + t.sample(0.5 * s).0;
            let second = fluid1 + t.sample(1.5 * s).0;
            assert!((first - 1.0).abs() < 1e-5, "{name}: first layer {first}");
            assert!((second - 1.0).abs() < 1e-5, "{name}: second layer {second}");
            assert!(fluid0 < 0.9, "{name}: the wall term must matter");
        }
    }

    #[test]
    fn refuses_bad_spacings() {
        for s in [0.0, -1.0, Real::NAN, 1e-9] {
            assert!(WallTable::new(&CubicSpline::new(0.08), s).is_err(), "{s}");
        }
    }

    #[rstest]
    #[case(0.08)]
    #[case(0.5)]
    fn slab_is_minus_the_derivative_of_volume(#[case] h: Real) {
        for t in [
            WallTable::new(&CubicSpline::new(h), h / 2.0).unwrap(),
            WallTable::new(&Spiky::new(h), h / 2.0).unwrap(),
        ] {
            let mut last = Real::INFINITY;
            for i in 1..200 {
                let d = -h + 2.0 * h * i as Real / 200.0;
                let (z, a) = t.sample(d);
                // Deeper than the first wall layer (s/2) a layer passes through the particle
                // and the spiky kernel's cusp breaks smoothness; particles never go there.
                if d < -0.2 * h {
                    continue;
                }
                assert!(z <= last + 1e-15, "Z must fall with distance");
                last = z;
                // Wider than a table interval, so the difference sees the interpolated slope.
                let e = 0.02 * h;
                let fd = -(t.sample(d + e).0 - t.sample(d - e).0) / (2.0 * e);
                assert!(
                    (fd - a).abs() < 5e-3 * t.sample(0.0).1,
                    "d/h = {}: {fd} vs {a}",
                    d / h
                );
            }
            assert_eq!(t.sample(h), (0.0, 0.0));
            assert_eq!(t.sample(Real::NAN), t.sample(-2.0 * h));
        }
    }
}
