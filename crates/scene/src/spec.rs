//! Scene files: a fluid, its solver, its walls and its output, as one JSON document, checked
//! before anything large is allocated.
//!
//! ```json
//! {
//!   "name": "block onto a membrane",
//!   "solver": {"name": "dfsph", "density_tolerance": 0.001},
//!   "spacing": 0.02,
//!   "time_step": {"fixed": 0.005},
//!   "duration": 1.0,
//!   "collision": "predictive",
//!   "domain": {"min": [-0.6, -0.3, -0.6], "max": [0.6, 1.2, 0.6]},
//!   "fluid": [{"min": [-0.2, 0.5, -0.2], "max": [0.2, 0.9, 0.2]}],
//!   "bodies": [{"name": "membrane", "shape": {"kind": "box", "min": [-0.5, 0.3, -0.5], "max": [0.5, 0.3, 0.5]},
//!               "shell": true, "thickness": 0.012, "cell_size": 0.01}],
//!   "limits": {"max_step_halvings": 2},
//!   "output": {"frame_rate": 30, "formats": ["vtk", "ply"]}
//! }
//! ```
//!
//! Bodies take the same description as `thinwall collide`'s `BODY.json` (see
//! [`crate::body`]), plus an optional `name`; mesh paths are relative to the scene file.
//! Every fault, whether the parser or a later check finds it, is reported as
//! `FILE:LINE:COLUMN: field `PATH`: what is wrong`.
//!
//! A body with a `motion` ([`crate::motion`]) follows it in scene time, from its pose at
//! `t = 0`, and must stay in the domain: its surface ([`crate::surface`]; a plane clipped
//! to the body's grid box), posed at every time of
//! [`MotionDesc::sample_times`](crate::motion::MotionDesc::sample_times) over the
//! duration, may reach no more than half a particle spacing further past a side of the
//! domain than it does at `t = 0`. So a body inside the domain stays inside, and a wall
//! that reaches past the domain to close it may not move further out; the grid's margin
//! around the surface does not count. A scene that breaks this is refused at the body's
//! `motion`, with the time and the side.

use std::path::{Path, PathBuf};

use collide_core::Pose;
use collide_core::math::Aabb;
use fluid_walls::{SdfWalls, Wall};
use sph_core::{
    Bounds, Emitter, FluidParams, Limits, NeighbourGrid, Point, Real, Simulation, SimulationConfig, SphError,
    TimeStep,
};

use crate::body::{BodyDesc, BoxDesc, LoadedBody, NonNegative, Positive, Vec3, build_body, parse_json};
use crate::error::{Result, SceneError};
use crate::frames::FrameFormat;
use crate::leaks::{LeakCounter, LeakOptions};
use crate::locate::located;
use crate::mode::Mode;
use crate::motion::first_exit;
use crate::ranges::check_ranges;
use crate::solver::SolverChoice;

/// Bytes a particle costs over a run, all arrays together (fluid state, neighbour lists,
/// solver and wall scratch, frame buffers): measured peak resident memory of DFSPH dam
/// breaks divided by their particle count, rounded up.
pub const BYTES_PER_PARTICLE: u64 = 1_200;

/// The most steps a scene may ask for (a duration and a step that would take days).
pub const MAX_STEPS: Real = 1e8;

/// A scene as written.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// A title for reports.
    #[serde(default)]
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The pressure solver and its parameters (`{"name": "dfsph", ...}`).
    pub solver: SolverChoice,
    /// Particle spacing, metres (twice the particle radius); 1e-6 to 10.
    pub spacing: Positive,
    /// Rest density, kg/m³; 1e-3 to 1e6.
    #[serde(default = "default_rest_density")]
    pub rest_density: Positive,
    /// Gravity, m/s²; at most 1e4 in magnitude.
    #[serde(default = "default_gravity")]
    pub gravity: Vec3,
    /// `{"fixed": DT}` or `{"cfl": {"number": C, "min": DT_MIN, "max": DT_MAX}}`, seconds;
    /// no step may exceed 10 s or the duration.
    pub time_step: TimeStepDesc,
    /// Simulated seconds.
    pub duration: Positive,
    /// How particles meet bodies.
    #[serde(default)]
    pub collision: Mode,
    /// Where particles live, metres; particles that leave it are removed and counted.
    pub domain: BoxDesc,
    /// Blocks of fluid at rest spacing.
    #[serde(default)]
    pub fluid: Vec<BlockDesc>,
    /// Nozzles.
    #[serde(default)]
    pub emitters: Vec<EmitterDesc>,
    /// Walls: solids, containers and shells.
    #[serde(default)]
    pub bodies: Vec<BodyDesc>,
    /// Frames and checkpoints.
    #[serde(default)]
    pub output: OutputDesc,
    /// When a run counts as blown up.
    #[serde(default)]
    pub limits: LimitsDesc,
    /// The most particles the run may hold; `None` for what memory allows.
    #[serde(default)]
    pub max_particles: Option<u64>,
}

fn default_rest_density() -> Positive {
    Positive(1000.0)
}

fn default_gravity() -> Vec3 {
    Vec3([0.0, -9.81, 0.0])
}

/// The step policy as written.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TimeStepDesc {
    /// Every step is this long, seconds; at most 10 and at most the duration.
    Fixed(Positive),
    /// From a CFL number.
    Cfl(CflDesc),
}

/// An adaptive step.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CflDesc {
    /// `dt = number * spacing / max speed`; at most 10.
    pub number: Positive,
    /// The smallest step, seconds.
    pub min: Positive,
    /// The largest step, seconds; at most 10 and at most the duration.
    pub max: Positive,
}

/// A block of fluid.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockDesc {
    /// Lowest corner, metres.
    pub min: Vec3,
    /// Highest corner, metres.
    pub max: Vec3,
    /// Initial velocity, m/s; at most 1e4 in magnitude.
    #[serde(default = "zero")]
    pub velocity: Vec3,
}

fn zero() -> Vec3 {
    Vec3([0.0; 3])
}

/// A nozzle (see [`sph_core::Emitter`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterDesc {
    /// Centre of the exit disc, metres.
    pub center: Vec3,
    /// Direction of the jet.
    pub direction: Vec3,
    /// Disc radius, metres.
    pub radius: Positive,
    /// Jet speed, m/s; at most 1e4.
    pub speed: Positive,
    /// When it opens, seconds.
    #[serde(default = "NonNegative::zero")]
    pub start: NonNegative,
    /// When it closes, seconds; never if absent.
    #[serde(default)]
    pub stop: Option<Positive>,
}

/// What a run writes besides `summary.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputDesc {
    /// Frames per simulated second.
    #[serde(default = "default_frame_rate")]
    pub frame_rate: Positive,
    /// Frame files; empty for none (the run then counts no frames, though it still
    /// writes a checkpoint at each frame's time).
    #[serde(default = "default_formats")]
    pub formats: Vec<FrameFormat>,
    /// Whether a checkpoint is written with every frame, for `--resume`.
    #[serde(default = "yes")]
    pub checkpoint: bool,
    /// An animated preview of the frames that `thinwall run` draws when the run ends:
    /// `true`, or an object with its size, camera and whether the frames are drawn too
    /// (see [`crate::preview`]); none when absent or `false`.
    #[serde(
        default,
        deserialize_with = "crate::preview::deserialize",
        skip_serializing_if = "Option::is_none"
    )]
    pub preview: Option<crate::preview::PreviewDesc>,
}

impl Default for OutputDesc {
    fn default() -> Self {
        Self {
            frame_rate: default_frame_rate(),
            formats: default_formats(),
            checkpoint: true,
            preview: None,
        }
    }
}

fn default_frame_rate() -> Positive {
    Positive(30.0)
}

fn default_formats() -> Vec<FrameFormat> {
    vec![FrameFormat::Vtk]
}

fn yes() -> bool {
    true
}

/// Blow-up bounds (see [`sph_core::Limits`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsDesc {
    /// The largest speed, m/s, at most 1e4; the solver's speed of sound if absent.
    #[serde(default)]
    pub max_speed: Option<Positive>,
    /// The largest mean compression (0.3 is 30%); at most 10.
    #[serde(default = "default_density_error")]
    pub max_density_error: Positive,
    /// How many times a failing step may be halved (see [`sph_core::Limits`]); 0, the
    /// default, stops the run at the first failure.
    #[serde(default)]
    pub max_step_halvings: u32,
    /// The mean compression a step may leave before it is halved, when halvings are
    /// allowed (0.1 is 10%); at most 10.
    #[serde(default = "default_halve_above")]
    pub halve_above: Positive,
}

fn default_halve_above() -> Positive {
    Positive(Limits::default().halve_above)
}

impl Default for LimitsDesc {
    fn default() -> Self {
        Self {
            max_speed: None,
            max_density_error: default_density_error(),
            max_step_halvings: 0,
            halve_above: default_halve_above(),
        }
    }
}

fn default_density_error() -> Positive {
    Positive(0.3)
}

/// A scene with its bodies built and everything checked.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene.
    pub scene: Scene,
    /// The file's text, as read.
    pub text: String,
    /// The file, for messages.
    pub source: PathBuf,
    /// The directory mesh paths are relative to.
    pub base: PathBuf,
    /// The bodies, in the scene's order.
    pub bodies: Vec<LoadedBody>,
    /// Each body's name: its `name`, or `body N`.
    pub names: Vec<String>,
    /// Particles the scene creates at most (blocks plus nozzles over the duration).
    pub particle_estimate: u64,
}

impl LoadedScene {
    /// Reads and checks a scene file.
    ///
    /// # Errors
    /// [`SceneError::Io`] for an unreadable file, [`SceneError::Json`] with the line of
    /// the fault for anything wrong inside it.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|error| SceneError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        // A bare file name has an empty parent: its meshes are beside it, here.
        let base = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_path_buf();
        Self::from_text(text, path, &base)
    }

    /// Checks a scene given as text; `source` names it in messages and `base` is where
    /// its mesh paths start.
    ///
    /// # Errors
    /// As [`LoadedScene::load`].
    pub fn from_text(text: String, source: &Path, base: &Path) -> Result<Self> {
        let scene: Scene = parse_json(&text, source)?;
        let fault = |path: &str, message: String| located(&text, source, path, message);
        check_ranges(&scene).map_err(|(path, message)| fault(&path, message))?;
        let s = scene.spacing.0;
        let domain = Bounds::new(scene.domain.min.point(), scene.domain.max.point());
        if (0..3).any(|k| scene.domain.max.0[k] - scene.domain.min.0[k] < 2.0 * s) {
            return Err(fault(
                "domain",
                "max must exceed min by at least two spacings on every axis".into(),
            ));
        }
        let duration = scene.duration.0;
        match scene.time_step {
            TimeStepDesc::Fixed(dt) => {
                if duration / dt.0 > MAX_STEPS {
                    return Err(fault(
                        "time_step.fixed",
                        format!(
                            "{:.3e} steps for {duration} s; at most {MAX_STEPS:.0e} are allowed",
                            duration / dt.0
                        ),
                    ));
                }
            }
            TimeStepDesc::Cfl(c) => {
                if c.max.0 < c.min.0 {
                    return Err(fault("time_step.cfl.max", "must not be below min".into()));
                }
                if duration / c.min.0 > MAX_STEPS {
                    return Err(fault(
                        "time_step.cfl.min",
                        format!(
                            "could take {:.3e} steps; at most {MAX_STEPS:.0e} are allowed",
                            duration / c.min.0
                        ),
                    ));
                }
            }
        }
        if scene.limits.max_step_halvings > sph_core::MAX_STEP_HALVINGS {
            return Err(fault(
                "limits.max_step_halvings",
                format!(
                    "{} halvings would shorten a step below a millionth; at most {} are allowed",
                    scene.limits.max_step_halvings,
                    sph_core::MAX_STEP_HALVINGS
                ),
            ));
        }
        if scene.output.frame_rate.0 * duration > 1e6 {
            return Err(fault("output.frame_rate", "more than a million frames".into()));
        }

        // Particle count before any allocation.
        let mut estimate: u64 = 0;
        // The largest single source, which a fault about the count points at.
        let mut largest = (0u64, "fluid".to_string());
        for (k, b) in scene.fluid.iter().enumerate() {
            let path = format!("fluid[{k}]");
            if (0..3).any(|a| b.max.0[a] <= b.min.0[a]) {
                return Err(fault(&path, "max must exceed min on every axis".into()));
            }
            let bounds = Bounds::new(b.min.point(), b.max.point());
            if !inside(&domain, &bounds.min) || !inside(&domain, &bounds.max) {
                return Err(fault(&path, "the block reaches outside the domain".into()));
            }
            let count = (0..3)
                .map(|a| ((b.max.0[a] - b.min.0[a]) / s * (1.0 + 1e-9)).floor())
                .product::<Real>();
            if count < 1.0 {
                return Err(fault(&path, format!("holds no particle at spacing {s} m")));
            }
            let count = count.min(u64::MAX as Real) as u64;
            estimate = estimate.saturating_add(count);
            if count > largest.0 {
                largest = (count, path);
            }
        }
        for (k, e) in scene.emitters.iter().enumerate() {
            let emitter = emitter(e);
            emitter.validate_at(s).map_err(|err| {
                let field = match err {
                    SphError::TooLarge { .. } => format!("emitters[{k}].radius"),
                    _ => format!("emitters[{k}]"),
                };
                fault(&field, err.to_string())
            })?;
            if !inside(&domain, &emitter.center) {
                return Err(fault(
                    &format!("emitters[{k}].center"),
                    "outside the domain".into(),
                ));
            }
            if e.stop.is_some_and(|t| t.0 <= e.start.0) {
                return Err(fault(
                    &format!("emitters[{k}].stop"),
                    "must be after start".into(),
                ));
            }
            let open = (emitter.stop.min(duration) - emitter.start).max(0.0);
            let count = emitter.rate(s) * open + emitter.disc_size(s) as Real;
            let count = count.ceil().min(u64::MAX as Real) as u64;
            estimate = estimate.saturating_add(count);
            if count > largest.0 {
                largest = (count, format!("emitters[{k}]"));
            }
        }
        let memory = available_memory();
        let max_particles = scene.max_particles.unwrap_or(memory / BYTES_PER_PARTICLE);
        if estimate > max_particles {
            let (path, why) = if scene.max_particles.is_some() {
                ("max_particles".to_string(), format!("{max_particles} allowed"))
            } else {
                (
                    largest.1.clone(),
                    format!(
                        "about {:.1} GiB at {BYTES_PER_PARTICLE} bytes a particle, more than the {:.1} GiB available",
                        (estimate as f64) * BYTES_PER_PARTICLE as f64 / GIB,
                        memory as f64 / GIB
                    ),
                )
            };
            return Err(fault(
                &path,
                format!("the scene would create {estimate} particles: {why}"),
            ));
        }

        // What `Simulation::new` would refuse, checked here so that loading finds it.
        let fluid = fluid_params(&scene);
        fluid
            .validate()
            .map_err(|e| fault(sph_field(&e, "spacing"), e.to_string()))?;
        NeighbourGrid::cell_dims(&domain, fluid.support())
            .map_err(|e| fault("domain", format!("{e}; shrink the domain or coarsen the spacing")))?;
        scene
            .solver
            .build()
            .map_err(|e| fault(&solver_field(&scene.solver, &e), e.to_string()))?;

        // Bodies: shape fields, then the grids (sdf-grid bounds their size).
        let mut bodies = Vec::with_capacity(scene.bodies.len());
        let mut names = Vec::with_capacity(scene.bodies.len());
        // Each body's pose at time 0 (the identity for a still one).
        let mut starts = Vec::with_capacity(scene.bodies.len());
        for (k, desc) in scene.bodies.iter().enumerate() {
            let path = format!("bodies[{k}]");
            desc.shape
                .check()
                .map_err(|(field, message)| fault(&format!("{path}.{field}"), message))?;
            let body = build_body(desc.clone(), base, source).map_err(|e| body_fault(&fault, &path, e))?;
            let trajectory = body.trajectory().map_err(|e| body_fault(&fault, &path, e))?;
            let start = trajectory
                .as_ref()
                .map_or_else(Pose::identity, |t| t.pose_at(0.0));
            let grid_box = body.grid.spec().bounds();
            let corners = box_corners(&grid_box).map(|c| start.to_world(&c));
            let overlaps = (0..3).all(|a| {
                corners.iter().any(|c| c[a] < domain.max[a]) && corners.iter().any(|c| c[a] > domain.min[a])
            });
            if !overlaps {
                return Err(fault(&path, "the body lies entirely outside the domain".into()));
            }
            let name = desc.name.clone().unwrap_or_else(|| format!("body {k}"));
            if let (Some(t), Some(motion)) = (&trajectory, &desc.motion) {
                let surface = crate::surface::triangulate(body.geometry.surface(), &grid_box);
                let times = motion.sample_times(duration);
                let room = Aabb::new(scene.domain.min.point(), scene.domain.max.point());
                if let Some(exit) = first_exit(&surface.vertices, &**t, &times, &room, 0.5 * s) {
                    let (axis, side) = (["x", "y", "z"][exit.axis], if exit.high { "max" } else { "min" });
                    return Err(fault(
                        &format!("{path}.motion"),
                        format!(
                            "carries body `{name}` {:.4} m past the domain's {side} {axis} ({axis} = {}) \
                             at t = {:.6} s; enlarge the domain or change the motion",
                            exit.beyond,
                            if exit.high {
                                room.max[exit.axis]
                            } else {
                                room.min[exit.axis]
                            },
                            exit.time
                        ),
                    ));
                }
            }
            if names.contains(&name) {
                return Err(fault(
                    &format!("{path}.name"),
                    format!("`{name}` names two bodies"),
                ));
            }
            names.push(name);
            bodies.push(body);
            starts.push(start);
        }
        crate::dynamic::check_dynamic(&bodies, &names, (scene.rest_density.0, scene.spacing.0), &fault)?;
        // Nozzles must not sit inside a solid: their particles would be born in a wall.
        for (k, e) in scene.emitters.iter().enumerate() {
            let c = e.center.point();
            for ((b, name), start) in bodies.iter().zip(&names).zip(&starts) {
                let gb = b.grid.spec().bounds();
                let c = start.to_body(&c);
                if b.desc.shell || (0..3).any(|a| c[a] < gb.min[a] || c[a] > gb.max[a]) {
                    continue;
                }
                let d = b.grid.distance(&c);
                if d < b.desc.thickness.0 {
                    return Err(fault(
                        &format!("emitters[{k}].center"),
                        format!("inside body `{name}` ({d:.4} m from its surface)"),
                    ));
                }
            }
        }
        Ok(Self {
            scene,
            text,
            source: source.to_path_buf(),
            base: base.to_path_buf(),
            bodies,
            names,
            particle_estimate: estimate,
        })
    }

    /// The simulation configuration.
    pub fn config(&self) -> SimulationConfig {
        let sc = &self.scene;
        SimulationConfig {
            fluid: fluid_params(sc),
            gravity: sc.gravity.vector(),
            time_step: match sc.time_step {
                TimeStepDesc::Fixed(dt) => TimeStep::Fixed(dt.0),
                TimeStepDesc::Cfl(c) => TimeStep::Cfl {
                    number: c.number.0,
                    min: c.min.0,
                    max: c.max.0,
                },
            },
            domain: Bounds::new(sc.domain.min.point(), sc.domain.max.point()),
            limits: Limits {
                max_speed: sc.limits.max_speed.map(|v| v.0),
                max_density_error: sc.limits.max_density_error.0,
                max_step_halvings: sc.limits.max_step_halvings,
                halve_above: sc.limits.halve_above.0,
            },
            max_particles: sc
                .max_particles
                .unwrap_or(self.particle_estimate.saturating_add(1)),
        }
    }

    /// Builds the simulation with the scene's fluid, nozzles and walls, before any step.
    ///
    /// # Errors
    /// A parameter `sph-core` or `collide-core` refuses, as [`SceneError::Json`] at the
    /// scene's field and line. Loading checks these already; a scene changed after
    /// loading can still meet them here.
    pub fn build(&self) -> Result<Simulation> {
        let sc = &self.scene;
        let fault = |path: &str, message: String| located(&self.text, &self.source, path, message);
        let walls = self
            .bodies
            .iter()
            .enumerate()
            .map(|(k, b)| {
                b.wall()
                    .map_err(|e| body_fault(&fault, &format!("bodies[{k}]"), e))
            })
            .collect::<Result<Vec<Wall>>>()?;
        let walls = SdfWalls::new(walls, sc.collision.build()).map_err(|e| fault("bodies", e.to_string()))?;
        let solver = sc
            .solver
            .build()
            .map_err(|e| fault(&solver_field(&sc.solver, &e), e.to_string()))?;
        let mut sim = Simulation::new(self.config(), solver, Box::new(walls))
            .map_err(|e| fault(sph_field(&e, "domain"), e.to_string()))?;
        for (k, b) in sc.fluid.iter().enumerate() {
            let bounds = Bounds::new(b.min.point(), b.max.point());
            let added = if self.bodies.iter().any(LoadedBody::is_dynamic) {
                self.block_outside_dynamic(&bounds)
                    .and_then(|(points, _)| sim.add_particles(&points, b.velocity.vector()))
            } else {
                sim.add_block(&bounds, b.velocity.vector())
            };
            added.map_err(|e| fault(&format!("fluid[{k}]"), e.to_string()))?;
        }
        for (k, e) in sc.emitters.iter().enumerate() {
            sim.add_emitter(emitter(e))
                .map_err(|err| fault(&format!("emitters[{k}]"), err.to_string()))?;
        }
        Ok(sim)
    }

    /// A leak counter over the scene's bodies, each judged against its true geometry and
    /// named as the scene names it.
    ///
    /// # Errors
    /// As [`LeakCounter::new`].
    pub fn leak_counter(&self, options: LeakOptions) -> Result<LeakCounter> {
        let bodies: Vec<_> = self
            .bodies
            .iter()
            .zip(&self.names)
            .map(|(b, n)| b.leak_body(n))
            .collect();
        LeakCounter::new(&bodies, options)
    }

    /// The same scene at the fixed step `dt` (seconds) with the collision mode `mode`, and
    /// writing neither frames nor checkpoints: the variant a study runs. The bodies are
    /// reused, not rebuilt; `text` is the changed scene, serialised again, so it loads
    /// back into the same scene.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the scene and `time_step.fixed` for a step that is
    /// not positive and finite, that is outside the range a scene file may give it (with
    /// the value and the range, as loading says), or that would take more than
    /// [`MAX_STEPS`] steps over the duration.
    pub fn with_step_and_mode(&self, dt: Real, mode: Mode) -> Result<Self> {
        let invalid =
            |message: String| SceneError::invalid_field(self.source.display(), "time_step.fixed", message);
        let step = Positive::try_from(dt).map_err(invalid)?;
        let mut scene = self.scene.clone();
        scene.time_step = TimeStepDesc::Fixed(step);
        scene.collision = mode;
        scene.output.formats.clear();
        scene.output.checkpoint = false;
        // The same ranges as a scene file's step: a study's ladder is held to them too.
        check_ranges(&scene)
            .map_err(|(field, message)| SceneError::invalid_field(self.source.display(), field, message))?;
        let steps = self.scene.duration.0 / dt;
        if steps > MAX_STEPS {
            return Err(invalid(format!(
                "{steps:.3e} steps for {} s; at most {MAX_STEPS:.0e} are allowed",
                self.scene.duration.0
            )));
        }
        let text = serde_json::to_string_pretty(&scene).map_err(|e| invalid(e.to_string()))?;
        Ok(Self {
            scene,
            text,
            ..self.clone()
        })
    }

    /// A short title: the scene's name or its file name.
    pub fn title(&self) -> String {
        self.scene
            .name
            .clone()
            .unwrap_or_else(|| self.source.display().to_string())
    }
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// The fluid's parameters as the scene sets them.
fn fluid_params(sc: &Scene) -> FluidParams {
    FluidParams {
        rest_density: sc.rest_density.0,
        ..FluidParams::with_spacing(sc.spacing.0)
    }
}

/// The scene field an `sph-core` error is about: the parameter it names where the scene
/// has one by that name, `otherwise` else.
fn sph_field<'a>(e: &SphError, otherwise: &'a str) -> &'a str {
    match e {
        SphError::InvalidParameter { name: "spacing", .. } => "spacing",
        SphError::InvalidParameter {
            name: "rest_density", ..
        } => "rest_density",
        SphError::InvalidParameter { name: "gravity", .. } => "gravity",
        _ => otherwise,
    }
}

/// The solver field a refused parameter names (`solver.density_tolerance`), or `solver`
/// when the error names no parameter of the solver.
fn solver_field(choice: &SolverChoice, e: &SceneError) -> String {
    let named = match e {
        SceneError::Sph(SphError::InvalidParameter { name, .. }) => Some(*name),
        _ => None,
    };
    let params = serde_json::to_value(choice).unwrap_or_default();
    match named {
        Some(name) if params.get(name).is_some() => format!("solver.{name}"),
        _ => "solver".into(),
    }
}

/// The eight corners of a box.
fn box_corners(b: &Aabb) -> [Point; 8] {
    std::array::from_fn(|i| {
        Point::new(
            if i & 1 == 0 { b.min.x } else { b.max.x },
            if i & 2 == 0 { b.min.y } else { b.max.y },
            if i & 4 == 0 { b.min.z } else { b.max.z },
        )
    })
}

fn inside(b: &Bounds, p: &Point) -> bool {
    (0..3).all(|k| p[k] >= b.min[k] && p[k] <= b.max[k])
}

fn emitter(e: &EmitterDesc) -> Emitter {
    Emitter {
        center: e.center.point(),
        direction: e.direction.vector(),
        radius: e.radius.0,
        speed: e.speed.0,
        start: e.start.0,
        stop: e.stop.map_or(Real::INFINITY, |t| t.0),
    }
}

/// A body's build error, placed at the body's line; the inner message keeps its own file
/// (a mesh) and field.
fn body_fault(fault: &impl Fn(&str, String) -> SceneError, path: &str, e: SceneError) -> SceneError {
    match e {
        SceneError::Invalid { field, message, .. } => {
            let field = field.map_or_else(|| path.to_string(), |f| format!("{path}.{f}"));
            fault(&field, message)
        }
        SceneError::Io { .. } | SceneError::Sdf { .. } | SceneError::UnknownMeshFormat(_) => {
            fault(&format!("{path}.shape.path"), e.to_string())
        }
        other => fault(path, other.to_string()),
    }
}

/// Memory available to a run, bytes: `MemAvailable` from `/proc/meminfo`, or 8 GiB where
/// that cannot be read.
pub fn available_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find_map(|l| l.strip_prefix("MemAvailable:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(8 << 30, |kib| kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &str) -> Result<LoadedScene> {
        LoadedScene::from_text(text.to_string(), Path::new("scene.json"), Path::new("."))
    }

    const GOOD: &str = r#"{
  "solver": {"name": "dfsph"},
  "spacing": 0.02,
  "time_step": {"fixed": 0.005},
  "duration": 0.1,
  "domain": {"min": [-0.5, -0.2, -0.5], "max": [0.5, 1.0, 0.5]},
  "fluid": [{"min": [-0.1, 0.4, -0.1], "max": [0.1, 0.6, 0.1]}],
  "emitters": [{"center": [0, 0.8, 0], "direction": [0, -1, 0], "radius": 0.04, "speed": 1, "stop": 0.05}],
  "bodies": [
    {"name": "membrane", "shape": {"kind": "box", "min": [-0.4, 0.2, -0.4], "max": [0.4, 0.2, 0.4]},
     "shell": true, "thickness": 0.012, "cell_size": 0.01}
  ]
}"#;

    #[test]
    fn a_good_scene_builds() {
        let s = load(GOOD).unwrap();
        assert_eq!(s.names, vec!["membrane".to_string()]);
        assert!(s.particle_estimate >= 1000);
        let sim = s.build().unwrap();
        assert_eq!(sim.fluid().len(), 1000);
        assert_eq!(sim.solver_name(), "dfsph");
        assert_eq!(s.scene.collision, Mode::Predictive);
    }

    fn fault_of(from: &str, to: &str) -> String {
        assert!(GOOD.contains(from), "{from}");
        load(&GOOD.replacen(from, to, 1)).unwrap_err().to_string()
    }

    #[rstest::rstest]
    #[case::negative_spacing(r#""spacing": 0.02"#, r#""spacing": -0.02"#, "scene.json:3:", "spacing")]
    #[case::unknown_key(
        r#""duration": 0.1"#,
        r#""duration": 0.1, "colour": 1"#,
        "scene.json:5:",
        "colour"
    )]
    #[case::unknown_solver(r#"{"name": "dfsph"}"#, r#"{"name": "pcisph"}"#, "scene.json:2:", "pcisph")]
    #[case::solver_parameter(
        r#"{"name": "dfsph"}"#,
        r#"{"name": "dfsph", "tolerance": 1}"#,
        "scene.json:2:",
        "tolerance"
    )]
    #[case::block_outside(
        r#""max": [0.1, 0.6, 0.1]"#,
        r#""max": [0.1, 1.6, 0.1]"#,
        "scene.json:7:",
        "fluid[0]"
    )]
    #[case::empty_block(
        r#""max": [0.1, 0.6, 0.1]"#,
        r#""max": [0.1, 0.41, 0.1]"#,
        "scene.json:7:",
        "no particle"
    )]
    #[case::emitter_outside(
        r#""center": [0, 0.8, 0]"#,
        r#""center": [0, 1.8, 0]"#,
        "scene.json:8:",
        "emitters[0].center"
    )]
    #[case::emitter_stop(r#""stop": 0.05"#, r#""start": 0.06, "stop": 0.05"#, "scene.json:8:", "stop")]
    #[case::body_outside(
        r#""min": [-0.4, 0.2, -0.4], "max": [0.4, 0.2, 0.4]"#,
        r#""min": [3, 3, 3], "max": [4, 3, 4]"#,
        "scene.json:10:",
        "outside the domain"
    )]
    #[case::missing_mesh(
        r#""kind": "box", "min": [-0.4, 0.2, -0.4], "max": [0.4, 0.2, 0.4]"#,
        r#""kind": "mesh", "path": "no/such/cup.obj""#,
        "scene.json:10:",
        "cup.obj"
    )]
    #[case::shape_field(
        r#""kind": "box", "min""#,
        r#""kind": "sphere", "min""#,
        "scene.json:10:",
        "bodies[0].shape."
    )]
    #[case::too_many_particles(
        r#""fluid": [{"min": [-0.1, 0.4, -0.1]"#,
        r#""max_particles": 10, "fluid": [{"min": [-0.1, 0.4, -0.1]"#,
        "scene.json:7:",
        "10 allowed"
    )]
    #[case::absurd_block(r#""spacing": 0.02"#, r#""spacing": 0.0001"#, "scene.json:7:", "GiB")]
    #[case::too_many_steps(r#""fixed": 0.005"#, r#""fixed": 1e-12"#, "scene.json:4:", "steps")]
    #[case::too_many_halvings(
        r#""fixed": 0.005},"#,
        r#""fixed": 0.005}, "limits": {"max_step_halvings": 64},"#,
        "scene.json:4:",
        "limits.max_step_halvings"
    )]
    #[case::halving_bound(
        r#""fixed": 0.005},"#,
        r#""fixed": 0.005}, "limits": {"halve_above": -0.1},"#,
        "scene.json:4:",
        "halve_above"
    )]
    #[case::neighbour_grid(
        r#""max": [0.5, 1.0, 0.5]"#,
        r#""max": [500, 1.0, 500]"#,
        "scene.json:6:",
        "neighbour grid cells"
    )]
    #[case::solver_tolerance(
        r#"{"name": "dfsph"}"#,
        r#"{"name": "dfsph", "density_tolerance": -1}"#,
        "scene.json:2:",
        "solver.density_tolerance"
    )]
    #[case::nozzle_radius(
        r#""radius": 0.04"#,
        r#""radius": 400"#,
        "scene.json:8:",
        "emitters[0].radius"
    )]
    #[case::huge_rest_density(
        r#""spacing": 0.02,"#,
        r#""spacing": 0.02, "rest_density": 1e308,"#,
        "scene.json:3:",
        "rest_density`: 1e308 is out of range: accepted 0.001 to 1e6 kg/m³"
    )]
    #[case::tiny_rest_density(
        r#""spacing": 0.02,"#,
        r#""spacing": 0.02, "rest_density": 1e-9,"#,
        "scene.json:3:",
        "rest_density"
    )]
    #[case::huge_gravity(
        r#""spacing": 0.02,"#,
        r#""spacing": 0.02, "gravity": [0, -1e308, 0],"#,
        "scene.json:3:",
        "gravity`: 1e308 is out of range"
    )]
    #[case::huge_step(
        r#""fixed": 0.005"#,
        r#""fixed": 1e308"#,
        "scene.json:4:",
        "time_step.fixed`: 1e308"
    )]
    #[case::step_past_duration(
        r#""fixed": 0.005"#,
        r#""fixed": 0.5"#,
        "scene.json:4:",
        "at most 0.1 s (the duration)"
    )]
    #[case::cfl_max(
        r#"{"fixed": 0.005}"#,
        r#"{"cfl": {"number": 0.4, "min": 0.001, "max": 1e308}}"#,
        "scene.json:4:",
        "time_step.cfl.max"
    )]
    #[case::huge_spacing(
        r#""spacing": 0.02"#,
        r#""spacing": 1e308"#,
        "scene.json:3:",
        "spacing`: 1e308"
    )]
    #[case::nozzle_speed(r#""speed": 1"#, r#""speed": 1e308"#, "scene.json:8:", "emitters[0].speed")]
    #[case::block_velocity(
        r#""max": [0.1, 0.6, 0.1]"#,
        r#""max": [0.1, 0.6, 0.1], "velocity": [1e300, 0, 0]"#,
        "scene.json:7:",
        "fluid[0].velocity"
    )]
    #[case::density_limit(
        r#""fixed": 0.005},"#,
        r#""fixed": 0.005}, "limits": {"max_density_error": 1e308},"#,
        "scene.json:4:",
        "limits.max_density_error"
    )]
    #[case::huge_tolerance(
        r#"{"name": "dfsph"}"#,
        r#"{"name": "dfsph", "density_tolerance": 1e308}"#,
        "scene.json:2:",
        "solver.density_tolerance`: 1e308 is out of range: accepted at most 1"
    )]
    #[case::huge_viscosity(
        r#"{"name": "dfsph"}"#,
        r#"{"name": "muller2003", "viscosity": 1e308}"#,
        "scene.json:2:",
        "solver.viscosity"
    )]
    #[case::thin_domain(
        r#""max": [0.5, 1.0, 0.5]"#,
        r#""max": [0.5, 1.0, -0.49]"#,
        "scene.json:6:",
        "domain"
    )]
    fn faults_are_named_at_their_line(
        #[case] from: &str,
        #[case] to: &str,
        #[case] start: &str,
        #[case] needle: &str,
    ) {
        let m = fault_of(from, to);
        assert!(m.starts_with(start), "{m}");
        assert!(m.contains(needle), "{m}");
    }

    #[test]
    fn a_study_variant_changes_step_mode_and_output_only() {
        let s = load(GOOD).unwrap();
        let v = s.with_step_and_mode(0.0025, Mode::Penetration).unwrap();
        assert_eq!(v.scene.time_step, TimeStepDesc::Fixed(Positive(0.0025)));
        assert_eq!(v.scene.collision, Mode::Penetration);
        assert!(v.scene.output.formats.is_empty() && !v.scene.output.checkpoint);
        assert_eq!(v.scene.fluid, s.scene.fluid);
        assert_eq!(v.scene.bodies, s.scene.bodies);
        let back = load(&v.text).unwrap();
        assert_eq!(back.scene, v.scene, "the text is the variant");
    }

    #[rstest::rstest]
    #[case::zero(0.0, "expected a finite number > 0, got 0")]
    #[case::negative(-1.0, "expected a finite number > 0, got -1")]
    #[case::not_a_number(Real::NAN, "expected a finite number > 0, got NaN")]
    #[case::too_many_steps(1e-12, "steps for 0.1 s; at most 1e8 are allowed")]
    #[case::past_the_duration(0.5, "0.5 is out of range: accepted at most 0.1 s (the duration)")]
    #[case::huge(1e308, "1e308 is out of range: accepted at most 0.1 s (the duration)")]
    fn a_study_variant_is_held_to_the_step_range(#[case] dt: Real, #[case] needle: &str) {
        let s = load(GOOD).unwrap();
        let e = s
            .with_step_and_mode(dt, Mode::Predictive)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("scene.json: field `time_step.fixed`: ") && e.contains(needle),
            "{e}"
        );
    }

    #[test]
    fn a_study_variant_of_a_long_scene_is_held_to_the_longest_step() {
        let s = load(&GOOD.replace(r#""duration": 0.1"#, r#""duration": 100"#)).unwrap();
        let e = s
            .with_step_and_mode(20.0, Mode::Predictive)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("field `time_step.fixed`: 20 is out of range: accepted at most 10 s"),
            "{e}"
        );
        assert!(s.with_step_and_mode(10.0, Mode::Predictive).is_ok());
    }

    /// GOOD with the membrane moving by `motion`.
    fn moving(motion: &str) -> Result<LoadedScene> {
        let from = r#""cell_size": 0.01}"#;
        assert!(GOOD.contains(from));
        load(&GOOD.replacen(from, &format!(r#""cell_size": 0.01, "motion": {motion}}}"#), 1))
    }

    #[test]
    fn a_body_carried_out_of_the_domain_is_refused_with_the_time() {
        // Up at 10 m/s from y = 0.2: past the top (y = 1) after 0.08 s of the 0.1 s run.
        let m = moving(r#"{"constant": {"linear_velocity": [0, 10, 0]}}"#)
            .unwrap_err()
            .to_string();
        assert!(m.starts_with("scene.json:11:"), "{m}");
        assert!(
            m.contains("bodies[0].motion")
                && m.contains("`membrane`")
                && m.contains("max y")
                && m.contains("t = 0.08"),
            "{m}"
        );
        // A slower one stays in; so does a shake within the domain, but not a wider one.
        let s = moving(r#"{"constant": {"linear_velocity": [0, 5, 0]}}"#).unwrap();
        assert!(s.bodies[0].is_moving());
        assert!(s.build().is_ok());
        let v = s.with_step_and_mode(0.0025, Mode::Penetration).unwrap();
        assert_eq!(
            load(&v.text).unwrap().scene,
            v.scene,
            "the motion is written back"
        );
        let shake = |amplitude: f64| {
            moving(&format!(
                r#"{{"oscillation": {{"translation": {{"amplitude": {amplitude}, "frequency": 20, "axis": [1, 0, 0]}}}}}}"#
            ))
        };
        assert!(shake(0.09).is_ok());
        let m = shake(0.2).unwrap_err().to_string();
        assert!(m.contains("max x") || m.contains("min x"), "{m}");
        // A turn that swings the membrane's corners past the sides.
        let m = moving(r#"{"constant": {"angular_velocity": [0, 0, 20]}}"#)
            .unwrap_err()
            .to_string();
        assert!(m.contains("past the domain"), "{m}");
    }

    #[test]
    fn a_body_placed_outside_by_its_first_key_is_refused() {
        let m = moving(r#"{"keyframes": [{"time": 0, "position": [5, 0, 0]}]}"#)
            .unwrap_err()
            .to_string();
        assert!(
            m.starts_with("scene.json:10:") && m.contains("entirely outside"),
            "{m}"
        );
    }

    #[test]
    fn an_emitter_inside_a_solid_is_refused() {
        let text = GOOD
            .replace(
                r#""shell": true, "thickness": 0.012"#,
                r#""shell": false, "thickness": 0.0"#,
            )
            .replace(
                r#""min": [-0.4, 0.2, -0.4], "max": [0.4, 0.2, 0.4]"#,
                r#""min": [-0.4, 0.2, -0.4], "max": [0.4, 0.9, 0.4]"#,
            );
        // The block is inside the solid too, but blocks are projected out and counted.
        let m = load(&text).unwrap_err().to_string();
        assert!(
            m.starts_with("scene.json:8:") && m.contains("inside body `membrane`"),
            "{m}"
        );
    }
}
