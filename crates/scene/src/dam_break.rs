//! The dam break: a block of fluid released in the corner of a closed box, the scene the
//! stability tests, the solver benchmarks and the comparison with SPlisHSPlasH share.

use fluid_walls::{SdfWalls, Wall};
use sdf_grid::generate::sample_shape;
use sdf_grid::math::{Aabb, Point, Real, Vector};
use sdf_grid::{GridSpec, Shape};
use sph_core::{Bounds, FluidParams, Limits, Simulation, SimulationConfig, TimeStep, WcsphParams};

use crate::error::{Result, SceneError};
use crate::mode::Mode;
use crate::solver::SolverChoice;

/// A dam break, SPlisHSPlasH's particle layout: a block of `block[k]` particles per axis
/// at `spacing`, in the low corner of a box container from the origin to `container`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamBreak {
    /// Particle spacing, metres (twice the particle radius).
    pub spacing: Real,
    /// Particles per axis in the block.
    pub block: [usize; 3],
    /// The container's far corner, metres (its near corner is the origin).
    pub container: Vector,
    /// The solver.
    pub solver: SolverChoice,
    /// The step policy.
    pub time_step: TimeStep,
    /// The collision mode against the container.
    pub mode: Mode,
    /// The container grid's cell size, metres.
    pub cell_size: Real,
    /// Blow-up bounds.
    pub limits: Limits,
    /// The container's restitution: 0 (the default) stops the normal velocity at a wall,
    /// as a fluid at a no-penetration wall should; the wall's pressure does the pushing.
    pub restitution: Real,
    /// Where the block's low corner sits, metres (the container's corner by default).
    pub block_origin: Point,
    /// The container's collision thickness, metres: particle centres stay this far from
    /// the walls (0 by default: the wall term keeps them off).
    pub thickness: Real,
}

impl DamBreak {
    /// `n³` particles of radius 0.02 m in a 4 m x 3 m x 1.6 m box, WCSPH at a fixed 5e-4 s,
    /// the predictive mode.
    pub fn cube(n: usize) -> Self {
        Self {
            spacing: 0.04,
            block: [n; 3],
            container: Vector::new(4.0, 3.0, 1.6),
            solver: SolverChoice::Wcsph(WcsphParams::default()),
            time_step: TimeStep::Fixed(5e-4),
            mode: Mode::Predictive,
            cell_size: 0.04,
            limits: Limits::default(),
            restitution: 0.0,
            block_origin: Point::origin(),
            thickness: 0.0,
        }
    }

    /// The container's inside, metres.
    pub fn container_bounds(&self) -> Bounds {
        Bounds::new(Point::origin(), Point::from(self.container))
    }

    /// Particles in the block.
    pub fn particles(&self) -> usize {
        self.block.iter().product()
    }

    /// Builds the simulation, with the block in place and at rest.
    ///
    /// # Errors
    /// A block that does not fit the container, or any parameter a crate refuses.
    pub fn build(&self) -> Result<Simulation> {
        self.build_with(Vec::new())
    }

    /// Builds the simulation with `extra` walls besides the container's six (a membrane
    /// across it, an obstacle).
    ///
    /// # Errors
    /// As [`DamBreak::build`].
    pub fn build_with(&self, extra: Vec<Wall>) -> Result<Simulation> {
        let s = self.spacing;
        let extent = Vector::new(
            self.block[0] as Real,
            self.block[1] as Real,
            self.block[2] as Real,
        ) * s;
        let far = self.block_origin.coords + extent;
        if (0..3).any(|k| self.block_origin[k] < 0.0 || far[k] > self.container[k]) {
            return Err(SceneError::Invalid {
                input: "dam break".into(),
                line: None,
                field: None,
                message: format!(
                    "a block of {extent:?} m does not fit the container {:?} m",
                    self.container
                ),
            });
        }
        let inside = Aabb::new(Point::origin(), Point::from(self.container));
        // A few cells of field outside the walls, so the far side reads a true distance.
        let margin = 4.0 * self.cell_size;
        let field_box = Aabb::new(
            inside.min - Vector::repeat(margin),
            inside.max + Vector::repeat(margin),
        );
        // Six walls, one field each, rather than one field of the box's inside: a field
        // holds the distance to the nearest face only, so near an edge or a corner the wall
        // density term would see one wall of two or three, and the deficit pushes fluid
        // out of corners. Separate walls each add their share.
        let c = inside.max;
        let mut list = Vec::with_capacity(6);
        for (point, normal) in [
            (Point::origin(), Vector::x()),
            (Point::origin(), Vector::y()),
            (Point::origin(), Vector::z()),
            (c, -Vector::x()),
            (c, -Vector::y()),
            (c, -Vector::z()),
        ] {
            let grid = sample_shape(
                &Shape::Plane { point, normal },
                GridSpec::covering(&field_box, self.cell_size)?,
            )?;
            list.push(Wall {
                restitution: self.restitution,
                thickness: self.thickness,
                ..Wall::new(grid)
            });
        }
        list.extend(extra);
        let walls = SdfWalls::new(list, self.mode.build())?;
        let domain = Bounds::new(
            Point::from(field_box.min.coords),
            Point::from(field_box.max.coords),
        );
        let config = SimulationConfig {
            fluid: FluidParams::with_spacing(s),
            gravity: Vector::new(0.0, -9.81, 0.0),
            time_step: self.time_step,
            domain,
            limits: self.limits,
            // Room for particles a user adds; the bound only guards memory.
            max_particles: self.particles() as u64 + 1_000_000,
        };
        let mut sim = Simulation::new(config, self.solver.build()?, Box::new(walls))?;
        let block = Bounds::new(self.block_origin, self.block_origin + extent);
        sim.add_block(&block, Vector::zeros())?;
        Ok(sim)
    }
}
