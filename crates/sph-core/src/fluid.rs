//! The fluid: its parameters, derived from one particle spacing, and its particles stored
//! as structure-of-arrays.

use crate::error::{Result, SphError, positive};
use crate::math::{Point, Real, Vector};

/// Material and discretisation of a fluid. Everything derives from the particle spacing.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FluidParams {
    /// Distance between neighbouring particles at rest, metres (twice the particle radius).
    pub spacing: Real,
    /// Rest density `rho0`, kg/m³.
    pub rest_density: Real,
    /// Support radius in spacings (2 gives SPlisHSPlasH's default of four particle radii).
    pub support_factor: Real,
}

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            spacing: 0.04,
            rest_density: 1000.0,
            support_factor: 2.0,
        }
    }
}

impl FluidParams {
    /// Water at the given spacing (metres).
    pub fn with_spacing(spacing: Real) -> Self {
        Self {
            spacing,
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        positive("spacing", self.spacing)?;
        positive("rest_density", self.rest_density)?;
        positive("support_factor", self.support_factor)?;
        if self.support_factor < 1.0 {
            return Err(SphError::InvalidParameter {
                name: "support_factor",
                value: self.support_factor,
                reason: "must be at least 1 (a particle must reach its nearest neighbours)",
            });
        }
        Ok(())
    }

    /// Particle mass, kg: the rest density times the spacing cubed.
    pub fn mass(&self) -> Real {
        self.rest_density * self.spacing.powi(3)
    }

    /// Particle volume at rest, m³.
    pub fn volume(&self) -> Real {
        self.spacing.powi(3)
    }

    /// Kernel support radius `h`, metres.
    pub fn support(&self) -> Real {
        self.support_factor * self.spacing
    }

    /// Particle radius, metres: half the spacing.
    pub fn radius(&self) -> Real {
        0.5 * self.spacing
    }
}

/// Particle state, one array per attribute, all of the same length.
///
/// The solver reorders particles by neighbour-grid cell every step; `ids` follow them, so
/// a particle keeps its id for its whole life.
#[derive(Clone, Debug, Default)]
pub struct Fluid {
    /// Positions, metres, world frame.
    pub positions: Vec<Point>,
    /// Velocities, m/s, world frame.
    pub velocities: Vec<Vector>,
    /// Densities from the last step, kg/m³.
    pub densities: Vec<Real>,
    /// Stable particle ids, unique, assigned in order of creation.
    pub ids: Vec<u32>,
    next_id: u32,
}

impl Fluid {
    /// An empty fluid.
    pub fn new() -> Self {
        Self::default()
    }

    /// A fluid from saved arrays (see [`Simulation::snapshot`](crate::Simulation::snapshot)):
    /// all of one length, finite, with unique ids below `next_id`.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] naming the first array or value that breaks those rules.
    pub fn from_parts(
        positions: Vec<Point>,
        velocities: Vec<Vector>,
        densities: Vec<Real>,
        ids: Vec<u32>,
        next_id: u32,
    ) -> Result<Self> {
        let n = positions.len();
        let bad = |name, value: Real, reason| SphError::InvalidParameter { name, value, reason };
        for (name, len) in [
            ("velocities", velocities.len()),
            ("densities", densities.len()),
            ("ids", ids.len()),
        ] {
            if len != n {
                return Err(bad(name, len as Real, "must have one entry a particle"));
            }
        }
        if let Some(p) = positions.iter().find(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(bad(
                "position",
                p.iter().copied().find(|c| !c.is_finite()).unwrap_or(Real::NAN),
                "must be finite",
            ));
        }
        if let Some(v) = velocities.iter().find(|v| !v.iter().all(|c| c.is_finite())) {
            return Err(bad(
                "velocity",
                v.iter().copied().find(|c| !c.is_finite()).unwrap_or(Real::NAN),
                "must be finite",
            ));
        }
        if let Some(d) = densities.iter().find(|d| !d.is_finite()) {
            return Err(bad("density", *d, "must be finite"));
        }
        let mut seen = vec![false; next_id as usize];
        for &id in &ids {
            match seen.get_mut(id as usize) {
                None => return Err(bad("id", id as Real, "must be below the next id")),
                Some(true) => return Err(bad("id", id as Real, "must be unique")),
                Some(s) => *s = true,
            }
        }
        Ok(Self {
            positions,
            velocities,
            densities,
            ids,
            next_id,
        })
    }

    /// The id the next particle added will get (one more than any id handed out).
    pub fn next_id(&self) -> u32 {
        self.next_id
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Checks that `count` more particles can be given ids.
    ///
    /// # Errors
    /// [`SphError::TooLarge`] when ids would run out (2³² - 1 particles ever created).
    pub fn check_room(&self, count: usize) -> Result<()> {
        let end = self.next_id as u64 + count as u64;
        if end >= u32::MAX as u64 {
            return Err(SphError::TooLarge {
                what: "particles created",
                requested: end,
                limit: u32::MAX as u64 - 1,
            });
        }
        Ok(())
    }

    /// Adds particles with one velocity; returns the first new id.
    ///
    /// # Errors
    /// [`SphError::TooLarge`] when ids would run out (2³² - 1 particles ever created), and
    /// [`SphError::InvalidParameter`] for a non-finite position or velocity.
    pub fn add(&mut self, positions: &[Point], velocity: Vector) -> Result<u32> {
        let first = self.next_id;
        self.check_room(positions.len())?;
        let end = first as u64 + positions.len() as u64;
        if let Some(p) = positions.iter().find(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(SphError::InvalidParameter {
                name: "position",
                value: p.iter().copied().find(|c| !c.is_finite()).unwrap_or(Real::NAN),
                reason: "must be finite",
            });
        }
        if !velocity.iter().all(|c| c.is_finite()) {
            return Err(SphError::InvalidParameter {
                name: "velocity",
                value: velocity
                    .iter()
                    .copied()
                    .find(|c| !c.is_finite())
                    .unwrap_or(Real::NAN),
                reason: "must be finite",
            });
        }
        self.positions.extend_from_slice(positions);
        self.velocities
            .extend(std::iter::repeat_n(velocity, positions.len()));
        self.densities.extend(std::iter::repeat_n(0.0, positions.len()));
        self.ids.extend(first..end as u32);
        self.next_id = end as u32;
        Ok(first)
    }

    /// Keeps the particles for which `keep[i]` is true, preserving order.
    ///
    /// # Panics
    /// If `keep` is shorter than the fluid (a broken caller invariant).
    pub fn retain(&mut self, keep: &[bool]) {
        let mut w = 0;
        for r in 0..self.len() {
            if keep[r] {
                self.positions[w] = self.positions[r];
                self.velocities[w] = self.velocities[r];
                self.densities[w] = self.densities[r];
                self.ids[w] = self.ids[r];
                w += 1;
            }
        }
        self.positions.truncate(w);
        self.velocities.truncate(w);
        self.densities.truncate(w);
        self.ids.truncate(w);
    }
}
