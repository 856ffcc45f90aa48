//! The step driver: emit, sort, find neighbours, compute densities and wall terms, let the
//! solver set velocities, move through the boundary, check for blow-up.

use std::time::Instant;

use rayon::prelude::*;

use crate::boundary::{Boundary, NoBoundary};
use crate::config::{SimulationConfig, TimeStep};
use crate::error::{BlowUpReason, Result, SphError};
use crate::fluid::Fluid;
use crate::kernel::{CubicSpline, DensityKernel, Kernel, Poly6, Spiky, lattice_sum};
use crate::math::{Bounds, Point, Real, Vector};
use crate::neighbour::{NeighbourGrid, permute_with};
use crate::report::StepReport;
use crate::solver::{Solver, SolverContext};
use crate::source::{Emitter, EmitterState, block};
use crate::step_control::{Failure, Recovery, Step, StepController, Verdict, time_reached};
use crate::wall::WallTable;

mod snapshot;
mod walls;

pub use snapshot::Snapshot;

/// Particles per chunk in reductions, so sums do not depend on the thread count.
const REDUCE_CHUNK: usize = 4096;

/// A fluid, a solver and walls, advanced step by step.
pub struct Simulation {
    config: SimulationConfig,
    fluid: Fluid,
    solver: Box<dyn Solver>,
    boundary: Box<dyn Boundary>,
    emitters: Vec<EmitterState>,
    grid: NeighbourGrid,
    wall: WallTable,
    wall_pressure: WallTable,
    /// The density kernel's rest-lattice sum (see [`lattice_sum`]).
    lattice: Real,
    density_kernel: DensityKernel,
    wall_volume: Vec<Real>,
    wall_gradient: Vec<Vector>,
    /// `∇Z · v_wall` per particle; empty while every wall is still.
    wall_motion: Vec<Real>,
    /// The solver's wall term per particle (see `SolverContext::wall_impulse`); empty
    /// unless the fluid pushes some wall.
    wall_push: Vec<Real>,
    time: Real,
    steps: u64,
    prepared: bool,
    scratch: Vec<Point>,
    scratch_points: Vec<Point>,
    scratch_ids: Vec<u32>,
    saved_velocities: Vec<Vector>,
    /// Whether the density and pressure kernels are the same, so one table serves both.
    same_tables: bool,
    /// Positions at the start of the last step's move, in particle order, when tracked.
    motion_start: Option<Vec<Point>>,
    /// The step policy: halves of failed steps still to take, and the hold after them.
    control: StepController,
    /// Whether the particles are sorted and the neighbour lists, wall terms and densities
    /// are those of the current positions (the halving check at the end of a step
    /// computed them), so the next step need not compute them again.
    measured: bool,
}

impl Simulation {
    /// A simulation without particles.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] for a bad configuration, [`SphError::TooLarge`] for
    /// a domain whose neighbour grid would not fit.
    pub fn new(
        config: SimulationConfig,
        solver: Box<dyn Solver>,
        boundary: Box<dyn Boundary>,
    ) -> Result<Self> {
        config.validate()?;
        let h = config.fluid.support();
        let grid = NeighbourGrid::new(&config.domain, h)?;
        let density_kernel = solver.density_kernel();
        let s = config.fluid.spacing;
        let table = |k: DensityKernel| match k {
            DensityKernel::Poly6 => WallTable::new(&Poly6::new(h), s),
            DensityKernel::CubicSpline => WallTable::new(&CubicSpline::new(h), s),
            DensityKernel::Spiky => WallTable::new(&Spiky::new(h), s),
        };
        let wall = table(density_kernel)?;
        let lattice = match density_kernel {
            DensityKernel::Poly6 => lattice_sum(&Poly6::new(h), s),
            DensityKernel::CubicSpline => lattice_sum(&CubicSpline::new(h), s),
            DensityKernel::Spiky => lattice_sum(&Spiky::new(h), s),
        };
        let wall_pressure = table(solver.pressure_kernel())?;
        let same_tables = density_kernel == solver.pressure_kernel();
        Ok(Self {
            config,
            fluid: Fluid::new(),
            solver,
            boundary,
            emitters: Vec::new(),
            grid,
            wall,
            wall_pressure,
            lattice,
            density_kernel,
            wall_volume: Vec::new(),
            wall_gradient: Vec::new(),
            wall_motion: Vec::new(),
            wall_push: Vec::new(),
            time: 0.0,
            steps: 0,
            prepared: false,
            scratch: Vec::new(),
            scratch_points: Vec::new(),
            scratch_ids: Vec::new(),
            saved_velocities: Vec::new(),
            same_tables,
            motion_start: None,
            control: StepController::new(config.limits.max_step_halvings, config.limits.halve_above),
            measured: false,
        })
    }

    /// A simulation with no walls.
    ///
    /// # Errors
    /// As [`Simulation::new`].
    pub fn without_walls(config: SimulationConfig, solver: Box<dyn Solver>) -> Result<Self> {
        Self::new(config, solver, Box::new(NoBoundary))
    }

    /// The configuration.
    pub fn config(&self) -> &SimulationConfig {
        &self.config
    }

    /// The particles (in the neighbour grid's order after the first step).
    pub fn fluid(&self) -> &Fluid {
        &self.fluid
    }

    /// The solver's name.
    pub fn solver_name(&self) -> &'static str {
        self.solver.name()
    }

    /// The walls, as given to [`Simulation::new`]; [`Boundary::as_any`] reads back the
    /// concrete type.
    pub fn boundary(&self) -> &dyn Boundary {
        &*self.boundary
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> Real {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Keeps (or stops keeping) each particle's position at the start of the step's move,
    /// so that an observer can check the segment every particle travelled (leak counting).
    /// Costs one copy of the positions a step.
    pub fn track_motion(&mut self, on: bool) {
        self.motion_start = on.then(Vec::new);
    }

    /// Where each particle started the last step's move, metres, in the same order as
    /// [`fluid`](Self::fluid)'s arrays: `None` unless [`track_motion`](Self::track_motion)
    /// is on and a step has moved particles. Particles emitted in that step start at the
    /// nozzle.
    pub fn motion_start(&self) -> Option<&[Point]> {
        self.motion_start
            .as_deref()
            .filter(|m| m.len() == self.fluid.len() && !m.is_empty())
    }

    /// The speed bound of blow-up detection, m/s.
    pub fn speed_bound(&self) -> Real {
        self.config
            .limits
            .max_speed
            .or(self.solver.sound_speed())
            .unwrap_or(100.0)
    }

    fn check_capacity(&self, more: usize) -> Result<()> {
        let total = self.fluid.len() as u64 + more as u64;
        if total > self.config.max_particles {
            return Err(SphError::TooLarge {
                what: "particles",
                requested: total,
                limit: self.config.max_particles,
            });
        }
        Ok(())
    }

    /// Adds particles at rest spacing filling `bounds`, all with `velocity` (m/s); returns
    /// how many.
    ///
    /// # Errors
    /// As [`block`] and [`Fluid::add`], or [`SphError::TooLarge`] beyond `max_particles`.
    pub fn add_block(&mut self, bounds: &Bounds, velocity: Vector) -> Result<usize> {
        self.measured = false;
        let room = self.config.max_particles.saturating_sub(self.fluid.len() as u64);
        let points = block(bounds, self.config.fluid.spacing, room)?;
        self.add_particles(&points, velocity)
    }

    /// Adds particles at `positions`, all with `velocity` (m/s); returns how many.
    ///
    /// # Errors
    /// As [`Fluid::add`], or [`SphError::TooLarge`] beyond `max_particles`.
    pub fn add_particles(&mut self, positions: &[Point], velocity: Vector) -> Result<usize> {
        self.measured = false;
        self.check_capacity(positions.len())?;
        self.fluid.add(positions, velocity)?;
        Ok(positions.len())
    }

    /// Adds a nozzle.
    ///
    /// # Errors
    /// [`SphError::InvalidParameter`] for a bad emitter.
    pub fn add_emitter(&mut self, emitter: Emitter) -> Result<()> {
        self.emitters
            .push(EmitterState::new(emitter, self.config.fluid.spacing)?);
        Ok(())
    }

    /// Projects particles that start inside a wall out of it; returns how many moved.
    /// [`step`](Self::step) runs it before the first step; later calls do nothing.
    ///
    /// # Errors
    /// [`SphError::Boundary`] when the walls refuse.
    pub fn prepare(&mut self) -> Result<usize> {
        if self.prepared {
            return Ok(0);
        }
        self.prepared = true;
        self.measured = false;
        self.boundary.set_time(self.time).map_err(SphError::Boundary)?;
        self.boundary
            .project_out(&mut self.fluid.positions)
            .map_err(SphError::Boundary)
    }

    /// Computes the densities of the particles where they stand, as the next step would
    /// (which then reuses them), so that a frame shows the densities of its positions
    /// rather than those the last step started from; projects particles out of walls
    /// first, as [`prepare`](Self::prepare) does. Does nothing when they are measured
    /// already (an earlier call, or the end-of-step check of a step that may be halved).
    ///
    /// # Errors
    /// [`SphError::Boundary`] when the walls refuse; a neighbour grid error.
    pub fn measure(&mut self) -> Result<()> {
        self.prepare()?;
        if self.fluid.is_empty() || self.measured {
            return Ok(());
        }
        self.sort_and_build_lists()?;
        self.compute_walls()?;
        self.compute_densities();
        self.measured = true;
        Ok(())
    }

    fn next_dt(&self, max_speed: Real) -> Real {
        match self.config.time_step {
            TimeStep::Fixed(dt) => dt,
            TimeStep::Cfl { number, min, max } => {
                let s = self.config.fluid.spacing;
                // Moving walls limit the step as the fluid does (a NaN speed stays NaN).
                let walls = self.boundary.wall_speed();
                let max_speed = if walls > max_speed { walls } else { max_speed };
                let cfl = if max_speed > 0.0 {
                    number * s / max_speed
                } else {
                    max
                };
                let stable = self.solver.max_time_step(&self.config.fluid, max_speed);
                cfl.min(stable).clamp(min, max)
            }
        }
    }

    /// Advances one step.
    ///
    /// # Errors
    /// [`SphError::BlowUp`] naming the step, the particle and the CFL number; a solver's
    /// or the boundary's error. After an error the state is not advanced further.
    ///
    /// With [`Limits::max_step_halvings`](crate::Limits::max_step_halvings) above 0 a step
    /// that fails within itself is taken again as two halves (the report is the first
    /// half's; the second is the next call's).
    ///
    /// Called from outside rayon's pool, the step runs on one of its workers: its parallel
    /// passes (about a hundred a step with DFSPH) then share work among the workers
    /// directly, instead of each waking them from outside and waiting, which costs most
    /// where the passes are short (small scenes, many solver iterations).
    pub fn step(&mut self) -> Result<StepReport> {
        if rayon::current_thread_index().is_none() {
            return rayon::scope(|_| self.step_on_worker());
        }
        self.step_on_worker()
    }

    /// [`Simulation::step`] on a worker of rayon's pool: the controller plans the step,
    /// and says what follows its failure or its result.
    fn step_on_worker(&mut self) -> Result<StepReport> {
        let mut redone = 0;
        loop {
            let max_speed0 = max_speed(&self.fluid.velocities).0;
            let planned = self.control.plan(self.time);
            let step = planned.unwrap_or_else(|| Step::full(self.full_dt(max_speed0)));
            if !self.control.enabled() {
                return self.step_once(step, max_speed0);
            }
            let (start, saved) = (self.time, self.snapshot());
            match self.step_once(step, max_speed0) {
                Ok(mut report) => {
                    if self.judge(step, start, &mut report)? == Verdict::Keep {
                        report.redone = redone;
                        return Ok(report);
                    }
                }
                Err(e) => {
                    if self.control.on_failure(step, start, Failure::of(&e)) == Recovery::Stop {
                        return Err(e);
                    }
                }
            }
            self.roll_back(saved)?;
            redone += 1;
        }
    }

    /// The length of a step the controller leaves free, seconds; `max_speed0` is the
    /// largest speed at its start (m/s).
    fn full_dt(&self, max_speed0: Real) -> Real {
        // The speed the step may reach, so the CFL step accounts for this step's gravity.
        let g_reach = self.config.gravity.norm();
        self.next_dt(max_speed0 + g_reach * self.next_dt(max_speed0))
    }

    /// Measures the result of `step`, taken from `start` (seconds), as the next step would
    /// (which then reuses the measurement), for the controller to judge.
    fn judge(&mut self, step: Step, start: Real, report: &mut StepReport) -> Result<Verdict> {
        if self.fluid.is_empty() {
            return Ok(Verdict::Keep);
        }
        let t0 = Instant::now();
        self.sort_and_build_lists()?;
        self.compute_walls()?;
        self.compute_densities();
        let after = self.density_error().0;
        let before = report.density_error;
        let verdict = self.control.after_step(step, start, self.time, before, after);
        self.measured = verdict == Verdict::Keep;
        report.timings.other += t0.elapsed().as_secs_f64();
        Ok(verdict)
    }

    /// Puts the state back to `saved`, taken at the start of a step that is to be taken
    /// again in halves. The controller's state is kept: it has queued the halves.
    fn roll_back(&mut self, mut saved: Snapshot) -> Result<()> {
        (saved.pending_steps, saved.hold) = self.control.state();
        self.restore(saved)
    }

    /// One step; `max_speed0` is the largest speed at its start (m/s).
    fn step_once(&mut self, step: Step, max_speed0: Real) -> Result<StepReport> {
        let Step { dt, halvings } = step;
        let mut report = StepReport {
            projected: if self.prepared { 0 } else { self.prepare()? },
            halvings,
            ..StepReport::default()
        };
        let t0 = Instant::now();
        let spacing = self.config.fluid.spacing;

        report.emitted_momentum = self.emit(dt)?;
        report.emitted = self.scratch.len();
        let n = self.fluid.len();
        let t_sort = Instant::now();
        report.timings.other += (t_sort - t0).as_secs_f64();
        let pushed = self.boundary.pushed_walls() > 0;
        if n == 0 {
            if pushed {
                // Pushed walls fall and move on with no fluid about them.
                self.boundary.set_time(self.time).map_err(SphError::Boundary)?;
                self.push_walls(&[], dt)?;
                let (mut p, mut v) = (Vec::new(), Vec::new());
                report.boundary = self
                    .boundary
                    .advance(&mut p, &mut v, dt)
                    .map_err(SphError::Boundary)?;
            }
            self.time += dt;
            self.steps += 1;
            report.step = self.steps;
            report.time = self.time;
            report.dt = dt;
            return Ok(report);
        }

        // The end-of-step check of the last step measured these positions already, unless
        // particles were added since.
        let measured = std::mem::take(&mut self.measured) && report.emitted == 0;
        if !measured {
            self.sort_and_build_lists()?;
        }
        let t_density = Instant::now();
        report.timings.neighbours = (t_density - t_sort).as_secs_f64();

        if !measured {
            self.compute_walls()?;
            self.compute_densities();
        }
        let (err, max_err, densest) = self.density_error();
        report.density_error = err;
        report.max_density_error = max_err;
        let t_forces = Instant::now();
        report.timings.density = (t_forces - t_density).as_secs_f64();
        if err > self.config.limits.max_density_error {
            return Err(self.blow_up(
                dt,
                max_speed0 * dt / spacing,
                densest,
                BlowUpReason::DensityError {
                    error: err,
                    bound: self.config.limits.max_density_error,
                },
            ));
        }

        // A solver error must leave the state as it was at the start of the step.
        self.saved_velocities.clone_from(&self.fluid.velocities);
        self.wall_push.clear();
        if pushed && !self.wall_gradient.is_empty() {
            self.wall_push.resize(n, 0.0);
        }
        let stats = self.solver.update_velocities(SolverContext {
            params: &self.config.fluid,
            gravity: self.config.gravity,
            dt,
            step: self.steps,
            positions: &self.fluid.positions,
            velocities: &mut self.fluid.velocities,
            densities: &self.fluid.densities,
            wall_volume: &self.wall_volume,
            wall_gradient: &self.wall_gradient,
            wall_motion: &self.wall_motion,
            wall_impulse: &mut self.wall_push,
            neighbours: &self.grid,
        });
        let stats = match stats {
            Ok(s) => s,
            Err(e) => {
                std::mem::swap(&mut self.fluid.velocities, &mut self.saved_velocities);
                return Err(e);
            }
        };
        report.solver = stats;
        let (vmax, fastest, non_finite) = max_speed(&self.fluid.velocities);
        report.max_speed = vmax;
        // A wall's surface moving through the fluid limits the step as a particle does.
        report.cfl = vmax.max(self.boundary.wall_speed()) * dt / spacing;
        self.check_speed(dt, report.cfl, vmax, fastest, non_finite)?;
        let t_collide = Instant::now();
        report.timings.forces = (t_collide - t_forces).as_secs_f64();

        if pushed {
            let loads = self.wall_loads();
            self.push_walls(&loads, dt)?;
        }
        if let Some(m) = &mut self.motion_start {
            m.clone_from(&self.fluid.positions);
        }
        report.boundary = self
            .boundary
            .advance(&mut self.fluid.positions, &mut self.fluid.velocities, dt)
            .map_err(SphError::Boundary)?;
        let t_after = Instant::now();
        report.timings.collision = (t_after - t_collide).as_secs_f64();

        if let Some(i) = self
            .fluid
            .positions
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(self.blow_up(dt, report.cfl, i, BlowUpReason::NonFinite));
        }
        let (vmax, fastest, non_finite) = max_speed(&self.fluid.velocities);
        self.check_speed(dt, report.cfl, vmax, fastest, non_finite)?;
        (report.escaped, report.escaped_momentum) = self.remove_escaped();
        self.time += dt;
        self.steps += 1;
        report.step = self.steps;
        report.time = self.time;
        report.dt = dt;
        report.particles = self.fluid.len();
        report.timings.other += t_after.elapsed().as_secs_f64();
        Ok(report)
    }

    /// Sorts the particles by cell, permuting every per-particle array (the motion
    /// starts too, which stay paired with the particles), and builds the neighbour lists.
    fn sort_and_build_lists(&mut self) -> Result<()> {
        let order = self.grid.sort(&self.fluid.positions)?;
        permute_with(&mut self.fluid.positions, order, &mut self.scratch_points);
        permute_with(&mut self.fluid.velocities, order, &mut self.saved_velocities);
        permute_with(&mut self.fluid.ids, order, &mut self.scratch_ids);
        if let Some(m) = &mut self.motion_start
            && m.len() == order.len()
        {
            permute_with(m, order, &mut self.scratch_points);
        }
        self.solver.reorder(order);
        self.grid.build_lists(&self.fluid.positions);
        Ok(())
    }

    /// Steps until the simulated time reaches `t_end` seconds (within the slack of
    /// [`time_reached`]), calling `observe` after each step; returns the number of steps.
    ///
    /// # Errors
    /// The first step's error, or `observe`'s.
    pub fn run_until(
        &mut self,
        t_end: Real,
        mut observe: impl FnMut(&Self, &StepReport) -> Result<()>,
    ) -> Result<u64> {
        let start = self.steps;
        while !time_reached(self.time, t_end) {
            let r = self.step()?;
            observe(self, &r)?;
        }
        Ok(self.steps - start)
    }

    /// Emits this step's layers of every nozzle, all or none: on an error neither the
    /// fluid nor any nozzle's state has changed.
    /// Adds this step's particles of the nozzles, and returns the momentum they bring
    /// (kg m/s).
    fn emit(&mut self, dt: Real) -> Result<Vector> {
        self.scratch.clear();
        if self.emitters.is_empty() {
            return Ok(Vector::zeros());
        }
        let s = self.config.fluid.spacing;
        let saved = self.emitters.clone();
        let mut batches = Vec::with_capacity(self.emitters.len());
        for e in &mut self.emitters {
            let before = self.scratch.len();
            let velocity = e.emit(self.time, dt, s, &mut self.scratch);
            batches.push((before..self.scratch.len(), velocity));
        }
        // Both checks before any particle is added; nozzle positions are finite by
        // validation, so the adds below cannot fail.
        let room = self
            .check_capacity(self.scratch.len())
            .and_then(|()| self.fluid.check_room(self.scratch.len()));
        if let Err(e) = room {
            self.emitters = saved;
            self.scratch.clear();
            return Err(e);
        }
        let mut momentum = Vector::zeros();
        for (range, velocity) in &batches {
            self.fluid.add(&self.scratch[range.clone()], *velocity)?;
            momentum += *velocity * (range.len() as Real * self.config.fluid.mass());
        }
        Ok(momentum)
    }

    fn compute_densities(&mut self) {
        let h = self.config.fluid.support();
        match self.density_kernel {
            DensityKernel::Poly6 => self.densities_with(Poly6::new(h)),
            DensityKernel::CubicSpline => self.densities_with(CubicSpline::new(h)),
            DensityKernel::Spiky => self.densities_with(Spiky::new(h)),
        }
    }

    fn densities_with<K: Kernel>(&mut self, kernel: K) {
        let n = self.fluid.len();
        // Calibrated so that the rest lattice has the rest density exactly.
        let m = self.config.fluid.mass() / self.lattice;
        let rho0 = self.config.fluid.rest_density;
        let w0 = kernel.value(0.0);
        let x = &self.fluid.positions;
        let grid = &self.grid;
        let wall = &self.wall_volume;
        self.fluid.densities.resize(n, 0.0);
        self.fluid
            .densities
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, rho)| {
                let xi = x[i];
                let mut s = w0;
                for &j in grid.neighbours(i) {
                    s += kernel.value_r2((xi - x[j as usize]).norm_squared());
                }
                *rho = m * s + if wall.is_empty() { 0.0 } else { rho0 * wall[i] };
            });
    }

    /// (mean compression, largest compression, index of the densest particle).
    fn density_error(&self) -> (Real, Real, usize) {
        let rho0 = self.config.fluid.rest_density;
        let parts: Vec<(Real, Real, usize)> = self
            .fluid
            .densities
            .par_chunks(REDUCE_CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                let mut sum = 0.0;
                let mut best = (Real::NEG_INFINITY, 0);
                for (k, &rho) in chunk.iter().enumerate() {
                    let e = (rho - rho0) / rho0;
                    sum += e.max(0.0);
                    if e > best.0 {
                        best = (e, c * REDUCE_CHUNK + k);
                    }
                }
                (sum, best.0, best.1)
            })
            .collect();
        let mut sum = 0.0;
        let mut best = (Real::NEG_INFINITY, 0);
        for (s, e, i) in parts {
            sum += s;
            if e > best.0 {
                best = (e, i);
            }
        }
        let n = self.fluid.len().max(1) as Real;
        (sum / n, best.0.max(0.0), best.1)
    }

    fn check_speed(
        &self,
        dt: Real,
        cfl: Real,
        vmax: Real,
        fastest: usize,
        non_finite: Option<usize>,
    ) -> Result<()> {
        if let Some(i) = non_finite {
            return Err(self.blow_up(dt, cfl, i, BlowUpReason::NonFinite));
        }
        let bound = self.speed_bound();
        if vmax > bound {
            return Err(self.blow_up(dt, cfl, fastest, BlowUpReason::Speed { speed: vmax, bound }));
        }
        Ok(())
    }

    fn blow_up(&self, dt: Real, cfl: Real, index: usize, reason: BlowUpReason) -> SphError {
        SphError::BlowUp {
            step: self.steps,
            time: self.time,
            dt,
            cfl,
            particle: self.fluid.ids.get(index).copied().unwrap_or(u32::MAX),
            reason,
        }
    }

    /// Removes the particles outside the domain; returns how many, with the momentum
    /// they take (kg m/s).
    fn remove_escaped(&mut self) -> (usize, Vector) {
        let domain = self.config.domain;
        // Counted first: most steps lose nothing and need no mask.
        let gone = self
            .fluid
            .positions
            .par_iter()
            .with_min_len(4096)
            .filter(|p| !domain.contains(p))
            .count();
        let mut momentum = Vector::zeros();
        if gone > 0 {
            let keep: Vec<bool> = self.fluid.positions.iter().map(|p| domain.contains(p)).collect();
            for (v, _) in self.fluid.velocities.iter().zip(&keep).filter(|(_, k)| !**k) {
                momentum += *v;
            }
            momentum *= self.config.fluid.mass();
            self.fluid.retain(&keep);
            self.solver.retain(&keep);
            if let Some(m) = &mut self.motion_start {
                let mut k = keep.iter();
                m.retain(|_| *k.next().expect("one flag a particle"));
            }
        }
        (gone, momentum)
    }
}

/// (largest speed, its index, first index with a non-finite velocity).
fn max_speed(v: &[Vector]) -> (Real, usize, Option<usize>) {
    let parts: Vec<(Real, usize, Option<usize>)> = v
        .par_chunks(REDUCE_CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut best = (0.0, 0, None);
            for (k, u) in chunk.iter().enumerate() {
                let s2 = u.norm_squared();
                if !s2.is_finite() {
                    best.2.get_or_insert(c * REDUCE_CHUNK + k);
                } else if s2 > best.0 {
                    best.0 = s2;
                    best.1 = c * REDUCE_CHUNK + k;
                }
            }
            best
        })
        .collect();
    let mut best = (0.0, 0, None);
    for (s2, i, bad) in parts {
        if best.2.is_none() {
            best.2 = bad;
        }
        if s2 > best.0 {
            best.0 = s2;
            best.1 = i;
        }
    }
    (Real::sqrt(best.0), best.1, best.2)
}
