//! Runs a scene into a directory: frames at the scene's frame rate, a checkpoint with each
//! frame, geometric leak counts, and a `summary.json` at the end, also when the run fails.
//!
//! A run directory holds `scene.json` (the scene as run), `frame_NNNNN.vtk` / `.ply`,
//! `frames.pvd` (the frames with their times, for ParaView), `checkpoint.bin` and
//! `summary.json`. [`resume`] continues from the last checkpoint: a killed run loses at
//! most one frame interval, and the resumed run is bitwise the run that was not killed.
//! [`resume`] refuses a checkpoint whose contents the run could not have written
//! ([`crate::checkpoint::check`]), naming the file and the field.
//!
//! Each frame holds the densities of its own positions, measured before it is written
//! (the next step reuses the measurement, so the steps are those of a run without
//! frames). A run that stops because the fluid blew up or a pressure solve missed its
//! tolerance writes the fluid as the failed step left it as one more frame, at the time
//! that step started, listed in `frames.pvd` and counted in the summary but behind no
//! checkpoint: a mean density error it reports is the mean compression (`(ρ - ρ₀) / ρ₀`
//! where positive, over the particles) of that frame's densities.
//!
//! A scene with moving bodies also gets, for each, its surface once in the body's own
//! frame, `body_NAME.obj` and `body_NAME.vtk` ([`crate::surface`]; `NAME` with every character but letters,
//! digits, `-` and `_` replaced by `_`), and `bodies.jsonl`: one line per frame and
//! moving body, `{"frame": N, "time": t, "body": "NAME", "translation": [x, y, z],
//! "rotation": [w, x, y, z]}`, the map `X = R x + T` (metres, unit quaternion) from the
//! body as generated, and as in its OBJ file, to the world at the frame's time. A viewer
//! shows the body moving by giving the OBJ's object that transform frame by frame
//! (ParaView: a Transform filter; Blender: the object's location and quaternion
//! rotation, the OBJ imported without axis conversion). The poses come from the body's
//! trajectory, a pure function of time, so `bodies.jsonl` is rewritten whole with every
//! frame, atomically (as `frames.pvd` is), and again on [`resume`] for the frames its
//! checkpoint names. A dynamic body (one the fluid pushes) has its lines too, with its
//! `"center_of_mass": [x, y, z]` (metres, world) added; its poses are taken from the
//! simulation at each frame and kept in the checkpoint.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use collide_core::Trajectory;
use sph_core::{BoundaryReport, Real, Simulation, SphError, StepTimings};

use crate::error::{Result, SceneError};
use crate::frames::{FrameData, FrameFormat, write_frame};
use crate::leaks::{LeakCounter, LeakOptions};
use crate::spec::LoadedScene;

mod checks;
mod dir;
mod summary;

use checks::{check_frames, check_run_state};
use dir::{prepare_dir, remove_leftover_temporaries};
pub use summary::{BodyLeaks, Stat, Summary};

/// Files of a run directory.
pub const SCENE_FILE: &str = "scene.json";
/// The checkpoint.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// The summary.
pub const SUMMARY_FILE: &str = "summary.json";
/// The ParaView collection of the VTK frames.
pub const PVD_FILE: &str = "frames.pvd";
/// The poses of the moving bodies, a JSON object a line.
pub const BODIES_FILE: &str = "bodies.jsonl";

/// One line of `bodies.jsonl`: where a moving body is at a frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyPose {
    /// The frame's index.
    pub frame: usize,
    /// The frame's simulated time, seconds.
    pub time: Real,
    /// The body's name.
    pub body: String,
    /// `T` of `X = R x + T`, metres (world).
    pub translation: [Real; 3],
    /// `R` of `X = R x + T`, a unit quaternion `[w, x, y, z]`.
    pub rotation: [Real; 4],
    /// A dynamic body's centre of mass, metres (world); absent for a prescribed motion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center_of_mass: Option<[Real; 3]>,
}

/// A moving body of a run: its name, its path (`None` for a dynamic body) and the file
/// of its surface.
#[derive(Clone, Debug)]
struct Moving {
    index: usize,
    name: String,
    trajectory: Option<Arc<dyn Trajectory>>,
    surface_file: String,
}

/// The scene's moving bodies, in the scene's order.
fn moving_bodies(scene: &LoadedScene) -> Result<Vec<Moving>> {
    let mut out: Vec<Moving> = Vec::new();
    for (index, (body, name)) in scene.bodies.iter().zip(&scene.names).enumerate() {
        if !body.is_moving() {
            continue;
        }
        let trajectory = body.trajectory()?;
        let stem: String = name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let mut surface_file = format!("body_{stem}.obj");
        // Two names that differ only in replaced characters: the body's index tells them apart.
        if out.iter().any(|m| m.surface_file == surface_file) {
            surface_file = format!("body_{stem}_{index}.obj");
        }
        out.push(Moving {
            index,
            name: name.clone(),
            trajectory,
            surface_file,
        });
    }
    Ok(out)
}

/// `bodies.jsonl` for the frames at `times`: every moving body at every frame, frame by
/// frame; a dynamic body's poses come from `dynamic`, as the run recorded them.
fn bodies_jsonl(moving: &[Moving], times: &[Real], dynamic: &[BodyPose]) -> String {
    let mut text = String::new();
    for (frame, &time) in times.iter().enumerate() {
        for m in moving {
            let line = match &m.trajectory {
                Some(t) => {
                    let pose = t.pose_at(time);
                    let q = pose.rotation.coords;
                    BodyPose {
                        frame,
                        time,
                        body: m.name.clone(),
                        translation: pose.translation.into(),
                        rotation: [q.w, q.x, q.y, q.z],
                        center_of_mass: None,
                    }
                }
                None => match dynamic.iter().find(|p| p.frame == frame && p.body == m.name) {
                    Some(p) => p.clone(),
                    None => continue,
                },
            };
            // A struct of numbers and a string always encodes.
            text.push_str(&serde_json::to_string(&line).unwrap_or_default());
            text.push('\n');
        }
    }
    text
}

/// The poses of the dynamic bodies of `moving` where `sim` stands, as frame `frame`.
fn dynamic_poses(sim: &Simulation, moving: &[Moving], frame: usize) -> Vec<BodyPose> {
    let Some(walls) = sim.boundary().as_any().downcast_ref::<fluid_walls::SdfWalls>() else {
        return Vec::new();
    };
    let bodies: Vec<_> = walls.bodies().collect();
    moving
        .iter()
        .filter(|m| m.trajectory.is_none())
        .filter_map(|m| {
            let body = bodies.get(m.index).copied().flatten()?;
            let pose = body.pose();
            let q = pose.rotation.coords;
            Some(BodyPose {
                frame,
                time: sim.time(),
                body: m.name.clone(),
                translation: pose.translation.into(),
                rotation: [q.w, q.x, q.y, q.z],
                center_of_mass: Some(body.position().into()),
            })
        })
        .collect()
}

/// Writes each moving body's surface, in its own frame, as `body_NAME.obj` and
/// `body_NAME.vtk`.
fn write_surfaces(out: &Path, scene: &LoadedScene, moving: &[Moving]) -> Result<()> {
    for m in moving {
        let body = &scene.bodies[m.index];
        let surface = crate::surface::triangulate(body.geometry.surface(), &body.grid.spec().bounds());
        let header = format!(
            "thinwall body `{}`, in its own frame (metres); {BODIES_FILE} poses it in the world",
            m.name
        );
        surface.write_obj(&out.join(&m.surface_file), &header)?;
        surface.write_vtk(&out.join(m.surface_file.replace(".obj", ".vtk")), &header)?;
    }
    Ok(())
}

/// Where a run stands, reported after every step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Progress {
    /// Simulated time, seconds.
    pub time: Real,
    /// The scene's duration, seconds.
    pub duration: Real,
    /// Steps taken.
    pub steps: u64,
    /// Particles now.
    pub particles: usize,
    /// Frames written.
    pub frames: usize,
    /// Particles leaked so far, all bodies.
    pub leaked: usize,
    /// Wall-clock seconds of this run (across resumes).
    pub wall_seconds: Real,
}

/// What the observer wants after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Stop now, as a kill would: nothing more is written but `summary.json` (status
    /// `interrupted`); [`resume`] continues from the last checkpoint.
    Stop,
}

/// How a run starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunOptions {
    /// Replace an earlier run's files in the directory instead of refusing.
    pub overwrite: bool,
}

/// Running sums, kept in the checkpoint.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct Totals {
    particle_steps: u64,
    emitted: u64,
    escaped: u64,
    projected: u64,
    #[serde(default)]
    removed_in_bodies: u64,
    max_particles: usize,
    density_error_sum: Real,
    density_error_max: Real,
    cfl_sum: Real,
    cfl_max: Real,
    dt_sum: Real,
    dt_max: Real,
    dt_min: Option<Real>,
    #[serde(default)]
    halved_steps: u64,
    #[serde(default)]
    redone_steps: u64,
    iterations_sum: u64,
    iterations_max: u64,
    boundary: BoundaryReport,
    timings: StepTimings,
}

/// The runner's state besides the simulation's.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct RunState {
    scene_crc: u32,
    base: PathBuf,
    /// The files the run read besides the scene (meshes), each with its CRC-32; empty in
    /// checkpoints from before inputs were fingerprinted, which stay readable.
    #[serde(default)]
    inputs: Vec<Input>,
    frame_times: Vec<Real>,
    /// The dynamic bodies' poses at each frame, for `bodies.jsonl`.
    #[serde(default)]
    dynamic_poses: Vec<BodyPose>,
    leaked_ids: Vec<Vec<u32>>,
    totals: Totals,
    /// The momentum budget's sums, for a run with dynamic bodies.
    #[serde(default)]
    momentum: Option<crate::budget::Budget>,
    wall_seconds: Real,
    resumed: u32,
}

/// An input file of a run and the CRC-32 of its bytes.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Input {
    path: PathBuf,
    crc: u32,
}

/// The mesh files of the scene's bodies, each once, with the CRC-32 of the bytes loading
/// read.
fn fingerprint_inputs(scene: &LoadedScene) -> Vec<Input> {
    let mut inputs: Vec<Input> = Vec::new();
    for file in scene.bodies.iter().filter_map(|b| b.mesh_file.as_ref()) {
        if !inputs.iter().any(|i| i.path == file.path) {
            inputs.push(Input {
                path: file.path.clone(),
                crc: file.crc,
            });
        }
    }
    inputs
}

/// Runs `scene` into `out`, calling `observe` after every step.
///
/// # Errors
/// [`SceneError::Invalid`] when `out` holds an earlier run and `options.overwrite` is
/// off; any error of the scene, the solver or the files. The scene is built before `out`
/// is touched, so a scene refused here leaves an earlier run, or the lack of a directory,
/// as it was. When a step or a write fails, the frames and the checkpoint so far stay,
/// `summary.json` records the failure where it can still be written, and the error
/// returned is that first fault.
pub fn run(
    scene: &LoadedScene,
    out: &Path,
    options: RunOptions,
    observe: &mut dyn FnMut(&Progress) -> Flow,
) -> Result<Summary> {
    // Every check comes before the directory is touched: a refused scene neither
    // destroys an earlier run nor leaves a directory behind.
    let base = std::path::absolute(&scene.base).map_err(|error| SceneError::Io {
        path: scene.base.clone(),
        error,
    })?;
    let mut sim = scene.build()?;
    sim.track_motion(true);
    let counter = scene.leak_counter(LeakOptions::default())?;
    let projected = sim.prepare()?;
    // Measured before the directory is touched, for frame 0 (which would measure them):
    // a wall that refuses leaves no directory behind.
    sim.measure()?;
    let inputs = fingerprint_inputs(scene);
    prepare_dir(out, options.overwrite)?;
    crate::io::write_string(&out.join(SCENE_FILE), &scene.text)?;
    let state = RunState {
        scene_crc: crc32fast::hash(scene.text.as_bytes()),
        base,
        inputs,
        frame_times: Vec::new(),
        dynamic_poses: Vec::new(),
        leaked_ids: Vec::new(),
        totals: Totals {
            projected: projected as u64,
            removed_in_bodies: scene.removed_in_bodies()?,
            max_particles: sim.fluid().len(),
            ..Totals::default()
        },
        momentum: crate::budget::Budget::start(&sim),
        wall_seconds: 0.0,
        resumed: 0,
    };
    let moving = moving_bodies(scene)?;
    write_surfaces(out, scene, &moving)?;
    let mut runner = Runner {
        scene,
        out,
        sim,
        counter,
        state,
        moving,
    };
    runner.frame()?;
    runner.drive(observe)
}

/// Continues the run in `out` from its checkpoint.
///
/// # Errors
/// [`SceneError::Io`] when `out` has no checkpoint or scene; [`SceneError::Invalid`]
/// for a checkpoint that does not belong to the scene beside it or to the mesh files it
/// read, or that names a frame file that is gone (the file is named in the error);
/// otherwise as [`run`].
pub fn resume(out: &Path, observe: &mut dyn FnMut(&Progress) -> Flow) -> Result<Summary> {
    let scene_path = out.join(SCENE_FILE);
    let text = std::fs::read_to_string(&scene_path).map_err(|error| SceneError::Io {
        path: scene_path.clone(),
        error,
    })?;
    let checkpoint_path = out.join(CHECKPOINT_FILE);
    let (snapshot, mut state): (_, RunState) = crate::checkpoint::read(&checkpoint_path)?;
    if crc32fast::hash(text.as_bytes()) != state.scene_crc {
        return Err(SceneError::Invalid {
            input: scene_path.display().to_string(),
            line: None,
            field: None,
            message: format!(
                "the scene changed since {} was written; start a new run instead",
                checkpoint_path.display()
            ),
        });
    }
    let scene = LoadedScene::from_text(text, &scene_path, &state.base.clone())?;
    // The scene is the same, so its meshes come in the same order; a checkpoint from
    // before inputs were fingerprinted has none to compare.
    let now = fingerprint_inputs(&scene);
    if let Some((_, changed)) = state
        .inputs
        .iter()
        .zip(&now)
        .find(|(then, now)| then.crc != now.crc)
    {
        return Err(SceneError::Invalid {
            input: changed.path.display().to_string(),
            line: None,
            field: None,
            message: format!(
                "changed since {} was written; start a new run instead",
                checkpoint_path.display()
            ),
        });
    }
    let mut sim = scene.build()?;
    sim.track_motion(true);
    crate::checkpoint::check(&snapshot, &scene, sim.speed_bound(), &checkpoint_path)?;
    check_run_state(&state, &snapshot, &scene, &checkpoint_path)?;
    check_frames(out, &scene, &state, &checkpoint_path)?;
    remove_leftover_temporaries(out)?;
    sim.restore(snapshot).map_err(|e| SceneError::Invalid {
        input: checkpoint_path.display().to_string(),
        line: None,
        field: None,
        message: e.to_string(),
    })?;
    // A completed run has nothing left to do: its summary stays as written, since this
    // one would lack the wall time spent after the last checkpoint.
    if sph_core::time_reached(sim.time(), scene.scene.duration.0)
        && let Some(done) = completed_summary(out)
    {
        return Ok(done);
    }
    let mut counter = scene.leak_counter(LeakOptions::default())?;
    counter.restore(std::mem::take(&mut state.leaked_ids))?;
    state.resumed += 1;
    // A run stopped after its last frame's poses but before its checkpoint lists a frame
    // the checkpoint does not: the poses are written again for the frames it names.
    let moving = moving_bodies(&scene)?;
    write_surfaces(out, &scene, &moving)?;
    if !moving.is_empty() {
        let text = bodies_jsonl(&moving, &state.frame_times, &state.dynamic_poses);
        crate::io::write_string(&out.join(BODIES_FILE), &text)?;
    }
    let mut runner = Runner {
        scene: &scene,
        out,
        sim,
        counter,
        state,
        moving,
    };
    runner.drive(observe)
}

/// The summary in `out` when it reads back and says the run completed.
fn completed_summary(out: &Path) -> Option<Summary> {
    let text = std::fs::read_to_string(out.join(SUMMARY_FILE)).ok()?;
    let summary: Summary = serde_json::from_str(&text).ok()?;
    (summary.status == "completed").then_some(summary)
}

struct Runner<'a> {
    scene: &'a LoadedScene,
    out: &'a Path,
    sim: Simulation,
    counter: LeakCounter,
    state: RunState,
    moving: Vec<Moving>,
}

impl Runner<'_> {
    fn drive(&mut self, observe: &mut dyn FnMut(&Progress) -> Flow) -> Result<Summary> {
        match self.steps(observe) {
            Ok(stopped) => {
                let mut summary = self.summary(None);
                if stopped {
                    summary.status = "interrupted".into();
                }
                crate::io::write_json(&self.out.join(SUMMARY_FILE), &summary)?;
                Ok(summary)
            }
            Err(e) => {
                // The first fault is the one to report: a frame or a summary that cannot be
                // written either (a full disk, a read-only directory) would hide it.
                if matches!(
                    e,
                    SceneError::Sph(SphError::BlowUp { .. } | SphError::NotConverged { .. })
                ) {
                    let _ = self.failure_frame();
                }
                let summary = self.summary(Some(e.to_string()));
                let _ = crate::io::write_json(&self.out.join(SUMMARY_FILE), &summary);
                Err(e)
            }
        }
    }

    /// Steps to the end; `Ok(true)` when the observer stopped the run.
    fn steps(&mut self, observe: &mut dyn FnMut(&Progress) -> Flow) -> Result<bool> {
        let duration = self.scene.scene.duration.0;
        let rate = self.scene.scene.output.frame_rate.0;
        let mut clock = Instant::now();
        // The same slack as `Simulation::run_until`, so the last step is not one too many.
        while !sph_core::time_reached(self.sim.time(), duration) {
            let start_time = self.sim.time();
            let r = match self.sim.step() {
                Ok(r) => r,
                Err(e) => {
                    // The failed run's summary counts the time spent up to the failure.
                    self.state.wall_seconds += clock.elapsed().as_secs_f64();
                    return Err(e.into());
                }
            };
            let t = &mut self.state.totals;
            t.particle_steps += r.particles as u64;
            t.emitted += r.emitted as u64;
            t.escaped += r.escaped as u64;
            t.projected += r.projected as u64;
            t.max_particles = t.max_particles.max(r.particles);
            t.density_error_sum += r.density_error;
            t.density_error_max = t.density_error_max.max(r.density_error);
            t.cfl_sum += r.cfl;
            t.cfl_max = t.cfl_max.max(r.cfl);
            t.dt_sum += r.dt;
            t.dt_max = t.dt_max.max(r.dt);
            t.dt_min = Some(t.dt_min.map_or(r.dt, |m| m.min(r.dt)));
            t.halved_steps += u64::from(r.halvings > 0);
            t.redone_steps += u64::from(r.redone);
            let it = (r.solver.iterations + r.solver.divergence_iterations) as u64;
            t.iterations_sum += it;
            t.iterations_max = t.iterations_max.max(it);
            t.boundary.merge(&r.boundary);
            t.timings.add(&r.timings);
            if let Some(b) = &mut self.state.momentum {
                b.record(&self.sim, &r);
            }
            if let Some(start) = self.sim.motion_start() {
                let f = self.sim.fluid();
                let motions = crate::dynamic::stepped_motions(&self.sim);
                self.counter
                    .record_stepped(&f.ids, start, &f.positions, start_time, r.dt, &motions)?;
            }
            let due = self.state.frame_times.len() as Real / rate;
            let last = sph_core::time_reached(self.sim.time(), duration);
            if self.sim.time() >= due * (1.0 - 1e-9) || last {
                self.state.wall_seconds += clock.elapsed().as_secs_f64();
                clock = Instant::now();
                self.frame()?;
            }
            let flow = observe(&Progress {
                time: self.sim.time(),
                duration,
                steps: self.sim.steps(),
                particles: self.sim.fluid().len(),
                frames: self.frames_written(),
                leaked: self.counter.total(),
                wall_seconds: self.state.wall_seconds + clock.elapsed().as_secs_f64(),
            });
            if flow == Flow::Stop {
                self.state.wall_seconds += clock.elapsed().as_secs_f64();
                return Ok(true);
            }
        }
        self.state.wall_seconds += clock.elapsed().as_secs_f64();
        Ok(false)
    }

    /// Writes the next frame, the ParaView index, the bodies' poses and the checkpoint, in
    /// that order: a checkpoint never refers to a frame that is not on disk.
    fn frame(&mut self) -> Result<()> {
        self.sim.measure()?;
        self.show()?;
        if self.scene.scene.output.checkpoint {
            self.state.leaked_ids = self.counter.leaked_ids();
            crate::checkpoint::write(&self.out.join(CHECKPOINT_FILE), &self.sim.snapshot(), &self.state)?;
            self.state.leaked_ids.clear();
        }
        Ok(())
    }

    /// Writes the fluid as the step that failed left it, at the time that step started,
    /// as one more frame without a checkpoint (a resume goes back to the last good one).
    /// Its densities are measured where the particles stand, as the failed step measured
    /// them when the fault came before the particles moved (a mean density error, a speed
    /// the solver gave, a solve that did not converge): a mean density error reported is
    /// then the mean compression of the frame's densities. Positions that are not all
    /// finite are written as they are, with the densities the step started from.
    fn failure_frame(&mut self) -> Result<()> {
        let finite = self
            .sim
            .fluid()
            .positions
            .iter()
            .all(|p| p.iter().all(|c| c.is_finite()));
        if finite {
            self.sim.measure()?;
        }
        self.show()
    }

    /// Writes the next frame of the fluid as it stands, the ParaView index and the bodies'
    /// poses.
    fn show(&mut self) -> Result<()> {
        let output = &self.scene.scene.output;
        let index = self.state.frame_times.len();
        let f = self.sim.fluid();
        write_frame(
            self.out,
            index,
            &FrameData {
                time: self.sim.time(),
                positions: &f.positions,
                velocities: &f.velocities,
                densities: &f.densities,
                ids: &f.ids,
            },
            &output.formats,
        )?;
        self.state.frame_times.push(self.sim.time());
        let poses = dynamic_poses(&self.sim, &self.moving, index);
        self.state.dynamic_poses.extend(poses);
        if output.formats.contains(&FrameFormat::Vtk) {
            crate::io::write_string(&self.out.join(PVD_FILE), &pvd(&self.state.frame_times))?;
        }
        if !self.moving.is_empty() {
            let text = bodies_jsonl(&self.moving, &self.state.frame_times, &self.state.dynamic_poses);
            crate::io::write_string(&self.out.join(BODIES_FILE), &text)?;
        }
        Ok(())
    }

    /// Frames on disk: none when the scene names no format, though the run still keeps
    /// the frame times for its checkpoints.
    fn frames_written(&self) -> usize {
        if self.scene.scene.output.formats.is_empty() {
            0
        } else {
            self.state.frame_times.len()
        }
    }

    fn summary(&self, error: Option<String>) -> Summary {
        let t = &self.state.totals;
        let steps = self.sim.steps();
        let per_step = |sum: Real| if steps > 0 { sum / steps as Real } else { 0.0 };
        let leaked: Vec<BodyLeaks> = self
            .counter
            .leaked()
            .into_iter()
            .map(|(body, particles)| BodyLeaks { body, particles })
            .collect();
        let wall = self.state.wall_seconds;
        Summary {
            scene: self.scene.title(),
            status: if error.is_some() { "failed" } else { "completed" }.into(),
            error,
            solver: self.sim.solver_name().into(),
            collision: self.scene.scene.collision.name().into(),
            particles: self.sim.fluid().len(),
            max_particles: t.max_particles,
            emitted: t.emitted,
            escaped: t.escaped,
            projected: t.projected,
            removed_in_bodies: t.removed_in_bodies,
            deepest_contact: self
                .sim
                .boundary()
                .as_any()
                .downcast_ref::<fluid_walls::SdfWalls>()
                .map_or(0.0, fluid_walls::SdfWalls::deepest_contact),
            steps,
            simulated_time: self.sim.time(),
            wall_time: wall,
            speed: if wall > 0.0 { self.sim.time() / wall } else { 0.0 },
            particle_steps_per_second: if wall > 0.0 {
                t.particle_steps as Real / wall
            } else {
                0.0
            },
            leaked_total: leaked.iter().map(|l| l.particles).sum(),
            leaked,
            density_error: Stat {
                mean: per_step(t.density_error_sum),
                max: t.density_error_max,
            },
            cfl: Stat {
                mean: per_step(t.cfl_sum),
                max: t.cfl_max,
            },
            dt: Stat {
                mean: per_step(t.dt_sum),
                max: t.dt_max,
            },
            dt_min: t.dt_min.unwrap_or(0.0),
            halved_steps: t.halved_steps,
            redone_steps: t.redone_steps,
            solver_iterations: Stat {
                mean: per_step(t.iterations_sum as Real),
                max: t.iterations_max as Real,
            },
            collisions: t.boundary,
            culled_fraction: if t.boundary.tested > 0 {
                t.boundary.culled as Real / t.boundary.tested as Real
            } else {
                0.0
            },
            frames: self.frames_written(),
            resumed: self.state.resumed,
            timings: t.timings,
            momentum: self.state.momentum.as_ref().and_then(|b| b.close(&self.sim)),
        }
    }
}

/// A ParaView collection listing the VTK frames with their simulated times.
fn pvd(times: &[Real]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n",
    );
    for (i, t) in times.iter().enumerate() {
        s.push_str(&format!(
            "    <DataSet timestep=\"{t:.9}\" part=\"0\" file=\"{}\"/>\n",
            crate::frames::frame_file_name(i, FrameFormat::Vtk)
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small block of fluid beside a cube that slides along x and turns about y.
    const MOVING: &str = r#"{
  "solver": {"name": "dfsph"},
  "spacing": 0.05,
  "time_step": {"fixed": 0.005},
  "duration": 0.05,
  "domain": {"min": [-0.6, -0.6, -0.6], "max": [0.6, 0.6, 0.6]},
  "fluid": [{"min": [-0.1, -0.1, -0.1], "max": [0.1, 0.1, 0.1]}],
  "bodies": [
    {"name": "slider 1", "shape": {"kind": "box", "min": [-0.45, -0.1, -0.1], "max": [-0.25, 0.1, 0.1]},
     "cell_size": 0.05,
     "motion": {"constant": {"linear_velocity": [1, 0, 0], "angular_velocity": [0, 4, 0], "center": [-0.35, 0, 0]}}},
    {"name": "floor", "shape": {"kind": "box", "min": [-0.5, -0.5, -0.5], "max": [0.5, -0.4, 0.5]},
     "cell_size": 0.05}
  ],
  "output": {"frame_rate": 100, "formats": ["vtk"]}
}"#;

    fn moving_scene() -> LoadedScene {
        LoadedScene::from_text(MOVING.to_string(), Path::new("moving.json"), Path::new(".")).unwrap()
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("thinwall-run-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn poses(dir: &Path) -> Vec<BodyPose> {
        std::fs::read_to_string(dir.join(BODIES_FILE))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    }

    #[test]
    fn a_moving_body_writes_its_poses_and_its_surface() {
        let scene = moving_scene();
        let dir = scratch("poses");
        let summary = run(&scene, &dir, RunOptions::default(), &mut |_| Flow::Continue).unwrap();
        assert_eq!(summary.frames, 6);
        let lines = poses(&dir);
        // One line per frame for the moving body; the still floor has none.
        assert_eq!(lines.len(), 6);
        let trajectory = scene.bodies[0].trajectory().unwrap().unwrap();
        for (k, line) in lines.iter().enumerate() {
            assert_eq!((line.frame, line.body.as_str()), (k, "slider 1"));
            assert!((line.time - 0.01 * k as Real).abs() < 1e-12, "{line:?}");
            let pose = trajectory.pose_at(line.time);
            let q = pose.rotation.coords;
            assert_eq!(line.rotation, [q.w, q.x, q.y, q.z]);
            assert_eq!(line.translation, <[Real; 3]>::from(pose.translation));
            // The centre moves at 1 m/s and the body turns 4 rad/s about y.
            let center = pose.to_world(&sph_core::Point::new(-0.35, 0.0, 0.0));
            assert!((center.x - (-0.35 + line.time)).abs() < 1e-12);
            assert!((pose.rotation.angle() - 4.0 * line.time).abs() < 1e-12);
        }
        let obj = std::fs::read_to_string(dir.join("body_slider_1.obj")).unwrap();
        assert_eq!(obj.lines().filter(|l| l.starts_with("f ")).count(), 12);
        // The same surface for ParaView, read back by the VTK reader.
        let vtk = vtkio::Vtk::import(dir.join("body_slider_1.vtk")).unwrap();
        let vtkio::model::DataSet::PolyData { pieces, .. } = vtk.data else {
            panic!("not poly data");
        };
        let vtkio::model::Piece::Inline(piece) = &pieces[0] else {
            panic!("not inline");
        };
        let obj_vertices = obj.lines().filter(|l| l.starts_with("v ")).count();
        assert_eq!(piece.points.len(), 3 * obj_vertices);
        assert_eq!(piece.polys.as_ref().map(|p| p.num_cells()), Some(12));
        assert!(!dir.join("body_floor.obj").exists());
        // An earlier run's pose and surface files are its own: overwriting clears them.
        let e = run(&scene, &dir, RunOptions::default(), &mut |_| Flow::Continue).unwrap_err();
        assert!(e.to_string().contains("earlier run"), "{e}");
    }

    #[test]
    fn a_run_without_formats_counts_no_frames() {
        let text = MOVING.replace(r#""formats": ["vtk"]"#, r#""formats": []"#);
        let scene = LoadedScene::from_text(text, Path::new("moving.json"), Path::new(".")).unwrap();
        let dir = scratch("no-formats");
        let mut seen = Vec::new();
        let summary = run(&scene, &dir, RunOptions::default(), &mut |p| {
            seen.push(p.frames);
            Flow::Continue
        })
        .unwrap();
        assert_eq!(summary.frames, 0);
        assert!(!seen.is_empty() && seen.iter().all(|&f| f == 0), "{seen:?}");
        assert!(
            !dir.join(crate::frames::frame_file_name(0, FrameFormat::Vtk))
                .exists()
        );
    }

    #[test]
    fn resuming_a_completed_run_leaves_its_summary() {
        let scene = moving_scene();
        let dir = scratch("completed");
        let done = run(&scene, &dir, RunOptions::default(), &mut |_| Flow::Continue).unwrap();
        let before = std::fs::read(dir.join(SUMMARY_FILE)).unwrap();
        let again = resume(&dir, &mut |_| Flow::Continue).unwrap();
        assert_eq!(again, done);
        assert_eq!(std::fs::read(dir.join(SUMMARY_FILE)).unwrap(), before);
    }

    #[test]
    fn the_first_frame_holds_computed_densities() {
        let scene = moving_scene();
        let dir = scratch("first-frame");
        run(&scene, &dir, RunOptions::default(), &mut |_| Flow::Stop).unwrap();
        let vtk = vtkio::Vtk::import(dir.join(crate::frames::frame_file_name(0, FrameFormat::Vtk))).unwrap();
        let vtkio::model::DataSet::PolyData { pieces, .. } = vtk.data else {
            panic!("not poly data");
        };
        let vtkio::model::Piece::Inline(piece) = &pieces[0] else {
            panic!("not inline");
        };
        let density = piece
            .data
            .point
            .iter()
            .find_map(|a| match a {
                vtkio::model::Attribute::DataArray(d) if d.name == "density" => Some(d.clone()),
                _ => None,
            })
            .unwrap()
            .data
            .into_vec::<f32>()
            .unwrap();
        // The block of 64 particles: every one has neighbours, inside at about 1000 kg/m³.
        assert_eq!(density.len(), 64);
        assert!(density.iter().all(|&d| d > 100.0), "{density:?}");
        assert!(density.iter().any(|&d| (d - 1000.0).abs() < 50.0), "{density:?}");
    }

    #[test]
    fn a_failed_write_is_reported_before_the_summary_it_stops() {
        let scene = moving_scene();
        let dir = scratch("blocked");
        // Directories where the temporary files of the next frame and of the summary would
        // go: both writes fail, for any user.
        let mut block = |p: &Progress| {
            if p.steps == 1 {
                let frame = crate::frames::frame_file_name(1, FrameFormat::Vtk);
                for name in [frame.as_str(), SUMMARY_FILE] {
                    std::fs::create_dir_all(crate::io::temp_path(&dir.join(name))).unwrap();
                }
            }
            Flow::Continue
        };
        let e = run(&scene, &dir, RunOptions::default(), &mut block).unwrap_err();
        let e = e.to_string();
        assert!(e.contains("frame_00001.vtk:") && !e.contains("summary"), "{e}");
        assert!(dir.join("frame_00000.vtk").is_file() && dir.join(CHECKPOINT_FILE).is_file());
    }

    #[test]
    fn a_resume_clears_the_temporaries_of_killed_writes() {
        let scene = moving_scene();
        let dir = scratch("leftovers");
        let mut stop = |p: &Progress| if p.steps == 5 { Flow::Stop } else { Flow::Continue };
        run(&scene, &dir, RunOptions::default(), &mut stop).unwrap();
        let leftovers = [
            "checkpoint.bin.tmp4242",
            "frame_00001.vtk.tmp17",
            "bodies.jsonl.tmp9",
        ];
        let kept = ["notes.txt.tmp5", "checkpoint.bin.tmpx", "frame_00001.vtk.tmp"];
        for name in leftovers.iter().chain(&kept) {
            std::fs::write(dir.join(name), b"partial").unwrap();
        }
        resume(&dir, &mut |_| Flow::Continue).unwrap();
        for name in leftovers {
            assert!(!dir.join(name).exists(), "{name} left behind");
        }
        for name in kept {
            assert!(dir.join(name).exists(), "{name} is not a run's temporary");
        }
    }

    #[test]
    fn a_resumed_run_keeps_the_poses_to_its_frames() {
        let scene = moving_scene();
        let straight = scratch("poses-straight");
        run(&scene, &straight, RunOptions::default(), &mut |_| Flow::Continue).unwrap();
        let dir = scratch("poses-stopped");
        let mut stop = |p: &Progress| if p.steps == 5 { Flow::Stop } else { Flow::Continue };
        let stopped = run(&scene, &dir, RunOptions::default(), &mut stop).unwrap();
        assert_eq!(poses(&dir).len(), stopped.frames);
        // As if the run was killed after writing a frame's poses but before its checkpoint.
        let mut text = std::fs::read_to_string(dir.join(BODIES_FILE)).unwrap();
        text.push_str(
            r#"{"frame":99,"time":9.0,"body":"slider 1","translation":[0,0,0],"rotation":[1,0,0,0]}"#,
        );
        std::fs::write(dir.join(BODIES_FILE), text).unwrap();
        std::fs::remove_file(dir.join("body_slider_1.obj")).unwrap();
        resume(&dir, &mut |_| Flow::Continue).unwrap();
        for file in [BODIES_FILE, "body_slider_1.obj", "body_slider_1.vtk", PVD_FILE] {
            let (a, b) = (std::fs::read(straight.join(file)), std::fs::read(dir.join(file)));
            assert!(a.unwrap() == b.unwrap(), "{file} differs");
        }
        // Stopped at once after resuming, it names only the checkpoint's frames.
        let dir = scratch("poses-stopped-again");
        run(&scene, &dir, RunOptions::default(), &mut stop).unwrap();
        std::fs::write(dir.join(BODIES_FILE), "").unwrap();
        resume(&dir, &mut |_| Flow::Stop).unwrap();
        assert_eq!(poses(&dir).len(), stopped.frames);
    }

    #[test]
    fn a_run_state_from_before_input_fingerprints_still_reads() {
        let state = RunState {
            scene_crc: 7,
            base: PathBuf::from("/scenes"),
            inputs: vec![Input {
                path: PathBuf::from("/scenes/cup.obj"),
                crc: 9,
            }],
            frame_times: vec![0.0],
            dynamic_poses: Vec::new(),
            leaked_ids: Vec::new(),
            totals: Totals::default(),
            momentum: None,
            wall_seconds: 1.0,
            resumed: 0,
        };
        let mut old = serde_json::to_value(&state).unwrap();
        old.as_object_mut().unwrap().remove("inputs");
        let back: RunState = serde_json::from_value(old).unwrap();
        assert_eq!(
            back,
            RunState {
                inputs: Vec::new(),
                ..state
            }
        );
    }
}
