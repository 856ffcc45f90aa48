//! The walls' terms of a step: the wall volume and gradient each particle sees, how fast
//! moving walls sweep into it, and the reaction of the solver's wall term on the walls
//! that the fluid pushes.

use rayon::prelude::*;

use super::{REDUCE_CHUNK, Simulation};
use crate::boundary::{FluidPush, WallLoad};
use crate::error::{Result, SphError};
use crate::math::{Real, Vector};

impl Simulation {
    pub(super) fn compute_walls(&mut self) -> Result<()> {
        let n = self.fluid.len();
        if self.boundary.is_empty() {
            self.wall_volume.clear();
            self.wall_gradient.clear();
            self.wall_motion.clear();
            return Ok(());
        }
        self.boundary.set_time(self.time).map_err(SphError::Boundary)?;
        self.wall_volume.resize(n, 0.0);
        self.wall_gradient.resize(n, Vector::zeros());
        if self.boundary.wall_speed() > 0.0 {
            self.compute_wall_motion();
        } else {
            self.wall_motion.clear();
        }
        let h = self.config.fluid.support();
        let boundary = &*self.boundary;
        let wall = &self.wall;
        let same_tables = self.same_tables;
        let wall_pressure = &self.wall_pressure;
        self.wall_volume
            .par_iter_mut()
            .zip(self.wall_gradient.par_iter_mut())
            .zip(self.fluid.positions.par_iter())
            .with_min_len(512)
            .for_each(|((z, g), p)| {
                // Walls combine as a union, `Z = 1 - Π (1 - Z_k)`, not a sum: where two or
                // three walls meet, a sum counts the space beyond both twice (+2% density at
                // an edge, +6% in a corner of the rest lattice); the union is within 1%.
                let mut open = 1.0;
                let mut gs = Vector::zeros();
                boundary.for_each_wall(p, h, &mut |w| {
                    let (z, slab) = wall.sample(w.distance);
                    let z = z.min(1.0);
                    let slab = if same_tables {
                        slab
                    } else {
                        wall_pressure.sample(w.distance).1
                    };
                    let gk = -w.normal * slab;
                    gs = gs * (1.0 - z) + gk * open;
                    open *= 1.0 - z;
                });
                *z = 1.0 - open;
                *g = gs;
            });
        Ok(())
    }

    /// Hands the pushed walls the fluid's `loads` over the coming step of `dt` seconds.
    pub(super) fn push_walls(&mut self, loads: &[WallLoad], dt: Real) -> Result<()> {
        self.boundary
            .push(&FluidPush {
                loads,
                dt,
                gravity: self.config.gravity,
                particle_mass: self.config.fluid.mass(),
            })
            .map_err(SphError::Boundary)
    }

    /// The reaction of the solver's wall term on each wall, by [`WallSample::wall`]: the
    /// wall term changed particle `i`'s velocity by `-s_i ∇Z_i`, and `∇Z_i` is the union of
    /// the walls' terms (see `compute_walls`), wall `k`'s share `∇Z_k Π_{j≠k} (1 - Z_j)`.
    /// The wall takes the opposite of the particle's momentum change, at the particle.
    pub(super) fn wall_loads(&self) -> Vec<WallLoad> {
        if self.wall_push.is_empty() {
            return Vec::new();
        }
        let h = self.config.fluid.support();
        let m = self.config.fluid.mass();
        let boundary = &*self.boundary;
        let wall = &self.wall;
        let same_tables = self.same_tables;
        let wall_pressure = &self.wall_pressure;
        let x = &self.fluid.positions;
        // Summed by fixed chunks, so the loads are the same for any thread count.
        let parts: Vec<Vec<WallLoad>> = self
            .wall_push
            .par_chunks(REDUCE_CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                let mut loads: Vec<WallLoad> = Vec::new();
                let mut near: Vec<(usize, Real, Vector)> = Vec::new();
                for (o, &s) in chunk.iter().enumerate() {
                    if s == 0.0 {
                        continue;
                    }
                    let p = &x[c * REDUCE_CHUNK + o];
                    near.clear();
                    boundary.for_each_wall(p, h, &mut |w| {
                        let (z, slab) = wall.sample(w.distance);
                        let slab = if same_tables {
                            slab
                        } else {
                            wall_pressure.sample(w.distance).1
                        };
                        near.push((w.wall, z.min(1.0), -w.normal * slab));
                    });
                    for (k, &(index, _, g)) in near.iter().enumerate() {
                        let open: Real = near
                            .iter()
                            .enumerate()
                            .filter(|&(j, _)| j != k)
                            .map(|(_, &(_, z, _))| 1.0 - z)
                            .product();
                        let impulse = g * (m * s * open);
                        if loads.len() <= index {
                            loads.resize(index + 1, WallLoad::default());
                        }
                        loads[index].merge(&WallLoad {
                            impulse,
                            moment: p.coords.cross(&impulse),
                        });
                    }
                }
                loads
            })
            .collect();
        let mut total: Vec<WallLoad> = Vec::new();
        for part in &parts {
            if total.len() < part.len() {
                total.resize(part.len(), WallLoad::default());
            }
            for (t, l) in total.iter_mut().zip(part) {
                t.merge(l);
            }
        }
        total
    }

    /// `∇Z · v_wall` per particle, combined over walls as `∇Z` is (see `compute_walls`).
    fn compute_wall_motion(&mut self) {
        let n = self.fluid.len();
        self.wall_motion.resize(n, 0.0);
        let h = self.config.fluid.support();
        let boundary = &*self.boundary;
        let wall = &self.wall;
        let same_tables = self.same_tables;
        let wall_pressure = &self.wall_pressure;
        self.wall_motion
            .par_iter_mut()
            .zip(self.fluid.positions.par_iter())
            .with_min_len(512)
            .for_each(|(m, p)| {
                let mut open = 1.0;
                let mut flux = 0.0;
                boundary.for_each_wall(p, h, &mut |w| {
                    let z = wall.sample(w.distance).0.min(1.0);
                    let slab = if same_tables {
                        wall.sample(w.distance).1
                    } else {
                        wall_pressure.sample(w.distance).1
                    };
                    let gk = -w.normal * slab;
                    flux = flux * (1.0 - z) + gk.dot(&w.velocity) * open;
                    open *= 1.0 - z;
                });
                *m = flux;
            });
    }
}
