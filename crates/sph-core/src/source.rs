//! Where fluid comes from: a block of particles on a lattice, and a circular nozzle that
//! emits layers of particles at a spacing.

use crate::error::{Result, SphError, non_negative, positive};
use crate::math::{Bounds, Point, Real, Vector};

/// Particles on a cubic lattice of `spacing` (metres) filling `bounds`: the first particle
/// half a spacing inside the low corner, as many as fit at least half a spacing inside the
/// high corner.
///
/// # Errors
/// [`SphError::InvalidParameter`] for a bad spacing or box, [`SphError::TooLarge`] for
/// more than `limit` particles (checked before allocating).
pub fn block(bounds: &Bounds, spacing: Real, limit: u64) -> Result<Vec<Point>> {
    positive("spacing", spacing)?;
    if !bounds.is_valid() {
        return Err(SphError::InvalidParameter {
            name: "block",
            value: bounds.extent().min(),
            reason: "must be finite with positive extent on every axis",
        });
    }
    let e = bounds.extent();
    // A tiny tolerance so a box of exactly n spacings holds n particles per axis.
    let counts: Vec<u64> = (0..3)
        .map(|k| ((e[k] / spacing) * (1.0 + 1e-9)).floor().max(0.0) as u64)
        .collect();
    let total = counts
        .iter()
        .try_fold(1u64, |a, &c| a.checked_mul(c))
        .unwrap_or(u64::MAX);
    if total > limit {
        return Err(SphError::TooLarge {
            what: "particles in the block",
            requested: total,
            limit,
        });
    }
    let mut out = Vec::with_capacity(total as usize);
    for z in 0..counts[2] {
        for y in 0..counts[1] {
            for x in 0..counts[0] {
                out.push(
                    bounds.min + Vector::new(x as Real + 0.5, y as Real + 0.5, z as Real + 0.5) * spacing,
                );
            }
        }
    }
    Ok(out)
}

/// A circular nozzle: every time the fluid it emits has travelled one spacing it adds a
/// disc of particles on a square lattice, so the jet has the rest spacing along and across
/// the flow. Its flow rate follows from its speed and radius (see [`Emitter::rate`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Emitter {
    /// Centre of the nozzle's exit disc, metres.
    pub center: Point,
    /// Direction of the jet (normalised on use).
    pub direction: Vector,
    /// Disc radius, metres.
    pub radius: Real,
    /// Jet speed, m/s.
    pub speed: Real,
    /// Simulated time the nozzle opens, seconds.
    pub start: Real,
    /// Simulated time the nozzle closes, seconds (`f64::INFINITY` for never).
    pub stop: Real,
}

/// An emitter's running state: the disc layout and the distance travelled since the last layer.
#[derive(Clone, Debug)]
pub(crate) struct EmitterState {
    pub emitter: Emitter,
    direction: Vector,
    disc: Vec<Vector>,
    travelled: Real,
}

impl Emitter {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if !self.center.iter().all(|c| c.is_finite()) {
            return Err(SphError::InvalidParameter {
                name: "emitter center",
                value: Real::NAN,
                reason: "must be finite",
            });
        }
        let n = self.direction.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(SphError::InvalidParameter {
                name: "emitter direction",
                value: n,
                reason: "must be a finite non-zero vector",
            });
        }
        positive("emitter radius", self.radius)?;
        positive("emitter speed", self.speed)?;
        non_negative("emitter start", self.start)?;
        // NaN fails this test too.
        if self.stop.is_nan() || self.stop < self.start {
            return Err(SphError::InvalidParameter {
                name: "emitter stop",
                value: self.stop,
                reason: "must not be before the start",
            });
        }
        Ok(())
    }

    /// Checks the fields and that the nozzle's disc can be laid out at `spacing`
    /// (metres): what a simulation checks when the nozzle is added.
    ///
    /// # Errors
    /// As [`Emitter::validate`], and [`SphError::TooLarge`] for a radius of more than
    /// ten thousand spacings.
    pub fn validate_at(&self, spacing: Real) -> Result<()> {
        self.validate()?;
        if self.radius / spacing > MAX_DISC_STEPS {
            return Err(SphError::TooLarge {
                what: "nozzle radius in particle spacings",
                requested: (self.radius / spacing) as u64,
                limit: MAX_DISC_STEPS as u64,
            });
        }
        Ok(())
    }

    /// Particles per disc at `spacing` (metres; 0 for a spacing that is not positive or
    /// is below a ten-thousandth of the radius).
    pub fn disc_size(&self, spacing: Real) -> usize {
        disc(self.radius, spacing, &self.direction.normalize()).len()
    }

    /// Particles emitted per second at `spacing` (metres): one disc per spacing travelled.
    pub fn rate(&self, spacing: Real) -> Real {
        self.disc_size(spacing) as Real * self.speed / spacing
    }
}

/// The most lattice steps across a nozzle's radius (a 2·10⁴-wide disc is 3·10⁸ particles).
const MAX_DISC_STEPS: Real = 1e4;

/// Offsets of a square lattice of `spacing` inside a disc of `radius` normal to `dir`;
/// empty for a spacing that is not positive or is too small for the radius.
fn disc(radius: Real, spacing: Real, dir: &Vector) -> Vec<Vector> {
    if !(spacing > 0.0 && radius / spacing <= MAX_DISC_STEPS) {
        return Vec::new();
    }
    // Any unit vector not parallel to dir gives the disc's in-plane axes.
    let helper = if dir.x.abs() < 0.9 {
        Vector::x()
    } else {
        Vector::y()
    };
    let u = dir.cross(&helper).normalize();
    let w = dir.cross(&u);
    let n = (radius / spacing).floor() as i64;
    let mut out = Vec::new();
    for j in -n..=n {
        for i in -n..=n {
            let (a, b) = (i as Real * spacing, j as Real * spacing);
            if a * a + b * b <= radius * radius {
                out.push(u * a + w * b);
            }
        }
    }
    out
}

impl EmitterState {
    /// Distance travelled since the last layer, metres (the state a snapshot keeps).
    pub(crate) fn travelled(&self) -> Real {
        self.travelled
    }

    /// Restores [`travelled`](Self::travelled).
    pub(crate) fn set_travelled(&mut self, travelled: Real) {
        self.travelled = travelled;
    }

    pub(crate) fn new(emitter: Emitter, spacing: Real) -> Result<Self> {
        emitter.validate_at(spacing)?;
        let direction = emitter.direction.normalize();
        Ok(Self {
            emitter,
            direction,
            disc: disc(emitter.radius, spacing, &direction),
            travelled: spacing,
        })
    }

    /// Layers due over the step `[t, t + dt]`, placed where they are at the start of the
    /// step: the step's move then carries each to the distance it has travelled since it
    /// left the nozzle (a layer may start up to `speed dt` behind the nozzle's disc).
    pub(crate) fn emit(&mut self, t: Real, dt: Real, spacing: Real, out: &mut Vec<Point>) -> Vector {
        let e = &self.emitter;
        let open = (t + dt).min(e.stop) - t.max(e.start);
        if open > 0.0 {
            self.travelled += e.speed * open;
            while self.travelled >= spacing {
                self.travelled -= spacing;
                let base = e.center + self.direction * (self.travelled - e.speed * dt);
                out.extend(self.disc.iter().map(|o| base + o));
            }
        }
        self.direction * e.speed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_counts_and_places_particles() {
        let b = Bounds::new(Point::origin(), Point::new(0.4, 0.2, 0.12));
        let p = block(&b, 0.04, 1_000_000).unwrap();
        assert_eq!(p.len(), 10 * 5 * 3);
        assert!((p[0] - Point::new(0.02, 0.02, 0.02)).norm() < 1e-15);
        assert!(p.iter().all(|q| b.contains(q)));
        assert!(matches!(block(&b, 1e-5, 1000), Err(SphError::TooLarge { .. })));
        assert!(block(&b, -1.0, 1000).is_err());
    }

    #[test]
    fn emitter_keeps_the_rest_spacing_along_the_jet() {
        let e = Emitter {
            center: Point::new(0.0, 1.0, 0.0),
            direction: Vector::new(0.0, -2.0, 0.0),
            radius: 0.105,
            speed: 1.0,
            start: 0.0,
            stop: 0.5,
        };
        let s = 0.02;
        let mut st = EmitterState::new(e, s).unwrap();
        let n = e.disc_size(s);
        // Rows of the disc of radius 5.25 spacings: 11, 11, 9, 9, 7, 3 points from the middle out.
        assert_eq!(n, 11 + 2 * (11 + 9 + 9 + 7 + 3));
        let mut out = Vec::new();
        let mut t = 0.0;
        let dt = 0.003;
        while t < 1.0 {
            st.emit(t, dt, s, &mut out);
            t += dt;
        }
        // 0.5 s at 1 m/s is 25 spacings; the first layer leaves at t = 0.
        let layers = out.len() / n;
        assert_eq!(out.len() % n, 0);
        assert!((25..=26).contains(&layers), "{layers} layers");
        assert!((e.rate(s) - n as Real / s).abs() < 1e-9);
        assert!(Emitter { speed: 0.0, ..e }.validate().is_err());
        assert!(Emitter { stop: -1.0, ..e }.validate().is_err());
    }
}
