//! `thinwall.Scene` and `thinwall.Simulation`: a scene from its file or a dict, run into a
//! directory as `thinwall run` runs it, or stepped from Python with the fluid's state read
//! as numpy arrays between steps.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

use collide_core::math::Real;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyAny;
use render::RenderOptions;
use scene::LoadedScene;
use scene::leaks::{LeakCounter, LeakOptions};
use scene::run::{Flow, Progress, RunOptions};

use crate::arrays::{column_out, rows_out};
use crate::body::json_text;
use crate::errors::{bad_argument, render_to_py, to_py};
use crate::run_dir::render_with;

/// A scene: fluid, bodies, solver, time stepping and output, checked as ``thinwall run``
/// checks it (every fault with its file, line and field) before anything large is
/// allocated.
#[pyclass(frozen, module = "thinwall._thinwall")]
pub struct Scene {
    scene: Arc<LoadedScene>,
}

/// The Python object of a JSON text.
fn from_json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The Python object of a serialisable value.
fn to_dict<'py, T: serde::Serialize>(py: Python<'py>, what: &str, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| bad_argument(what, e.to_string()))?;
    from_json(py, &text)
}

#[pymethods]
impl Scene {
    /// Reads a scene file; mesh paths in it are relative to the file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let scene = py.detach(|| LoadedScene::load(&path)).map_err(to_py)?;
        Ok(Self {
            scene: Arc::new(scene),
        })
    }

    /// A scene from a dict with the keys of a scene file; mesh paths are relative to
    /// ``base`` (default: the current directory). Errors name the scene as ``<dict>``,
    /// with the field at fault and its line in the dict written as JSON with an indent
    /// of 2 (``json.dumps(d, indent=2)``).
    #[staticmethod]
    #[pyo3(signature = (scene, base = None))]
    fn from_dict(py: Python<'_>, scene: &Bound<'_, PyAny>, base: Option<PathBuf>) -> PyResult<Self> {
        let text = json_text(py, scene)?;
        let base = base.unwrap_or_else(|| PathBuf::from("."));
        let scene = py
            .detach(|| LoadedScene::from_text(text, Path::new("<dict>"), &base))
            .map_err(to_py)?;
        Ok(Self {
            scene: Arc::new(scene),
        })
    }

    /// The scene's title (its file's name, or ``<dict>``).
    #[getter]
    fn title(&self) -> String {
        self.scene.title()
    }

    /// Simulated duration, seconds.
    #[getter]
    fn duration(&self) -> Real {
        self.scene.scene.duration.0
    }

    /// The scene as JSON text, as a run directory's ``scene.json`` holds it.
    #[getter]
    fn text(&self) -> String {
        self.scene.text.clone()
    }

    /// Runs the scene into the directory ``out`` as ``thinwall run --out OUT`` does, and
    /// returns its summary (the dict ``summary.json`` holds).
    ///
    /// ``overwrite`` replaces an earlier run's files in ``out`` instead of refusing.
    /// ``progress``: ``True`` draws a progress bar on standard error, ``False`` nothing, a
    /// callable is called after every step with a dict (``time``, ``duration`` s,
    /// ``steps``, ``particles``, ``frames``, ``leaked``, ``wall_seconds``) and stops the run
    /// when it returns ``False``, as a kill would (``summary.json`` says ``interrupted``).
    /// Ctrl-C stops it the same way, then raises ``KeyboardInterrupt``. The GIL is released
    /// between steps' callbacks. A scene whose ``output.preview`` asks for a preview gets
    /// it drawn into ``out/render`` after a completed run, as ``thinwall run`` draws it (a
    /// camera there that does not parse is refused before the run).
    #[pyo3(signature = (out, overwrite = false, progress = None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        out: PathBuf,
        overwrite: bool,
        progress: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let callback = match &progress {
            Some(p) if p.is_callable() => Some(p.clone().unbind()),
            _ => None,
        };
        let bar = match &progress {
            Some(p) if callback.is_none() && !p.is_truthy()? => indicatif::ProgressBar::hidden(),
            _ if callback.is_some() => indicatif::ProgressBar::hidden(),
            _ => progress_bar(),
        };
        let scene = &self.scene;
        let preview = RenderOptions::for_scene(&scene.scene, &scene.source)
            .map_err(render_to_py)?
            .map(|o| o.with_scene_dir(scene.base.clone()));
        let mut pending: Option<PyErr> = None;
        let result = py.detach(|| {
            let mut observe = |p: &Progress| {
                bar.set_length((p.duration * 1000.0).round() as u64);
                bar.set_position((p.time * 1000.0).round() as u64);
                bar.set_message(format!(
                    "t {:.3}/{:.3} s, {} steps, {} particles, {} frames, {} leaked",
                    p.time, p.duration, p.steps, p.particles, p.frames, p.leaked
                ));
                Python::attach(|py| match observe_in_python(py, callback.as_ref(), p) {
                    Ok(flow) => flow,
                    Err(e) => {
                        pending = Some(e);
                        Flow::Stop
                    }
                })
            };
            scene::run::run(scene, &out, RunOptions { overwrite }, &mut observe)
        });
        bar.finish_and_clear();
        let summary = result.map_err(to_py)?;
        if let Some(e) = pending {
            return Err(e);
        }
        if let (Some(options), "completed") = (&preview, summary.status.as_str()) {
            render_with(py, &out, options)?;
        }
        to_dict(py, "summary", &summary)
    }

    /// Starts the scene for stepping from Python: the fluid placed, projected out of the
    /// bodies and measured, exactly as ``run`` starts it, so that the same steps give
    /// bitwise the same state.
    fn simulate(&self, py: Python<'_>) -> PyResult<Simulation> {
        let scene = self.scene.clone();
        let state = py.detach(|| State::start(scene)).map_err(to_py)?;
        Ok(Simulation {
            state: Mutex::new(state),
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene({:?}, duration={} s, {} bodies)",
            self.scene.title(),
            self.scene.scene.duration.0,
            self.scene.bodies.len()
        )
    }
}

/// Ctrl-C, then the user's callback, after a step.
fn observe_in_python(py: Python<'_>, callback: Option<&Py<PyAny>>, p: &Progress) -> PyResult<Flow> {
    py.check_signals()?;
    let Some(callback) = callback else {
        return Ok(Flow::Continue);
    };
    let info = pyo3::types::PyDict::new(py);
    info.set_item("time", p.time)?;
    info.set_item("duration", p.duration)?;
    info.set_item("steps", p.steps)?;
    info.set_item("particles", p.particles)?;
    info.set_item("frames", p.frames)?;
    info.set_item("leaked", p.leaked)?;
    info.set_item("wall_seconds", p.wall_seconds)?;
    let answer = callback.bind(py).call1((info,))?;
    // `None` (a callback that returns nothing) goes on; only `False` stops.
    let stop = !answer.is_none() && !answer.is_truthy()?;
    Ok(if stop { Flow::Stop } else { Flow::Continue })
}

fn progress_bar() -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(1);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:30} {elapsed_precise} {msg}") {
        bar.set_style(style);
    }
    bar
}

/// A simulation stepped from Python, with the leak counter a run keeps.
struct State {
    scene: Arc<LoadedScene>,
    sim: sph_core::Simulation,
    counter: LeakCounter,
}

impl State {
    /// The start of `scene::run::run`, without its directory.
    fn start(scene: Arc<LoadedScene>) -> scene::Result<Self> {
        let mut sim = scene.build()?;
        sim.track_motion(true);
        let counter = scene.leak_counter(LeakOptions::default())?;
        sim.prepare()?;
        sim.measure()?;
        Ok(Self { scene, sim, counter })
    }

    /// One step, with its leaks recorded as a run records them.
    fn step(&mut self) -> scene::Result<sph_core::StepReport> {
        let start_time = self.sim.time();
        let r = self.sim.step()?;
        if let Some(start) = self.sim.motion_start() {
            let f = self.sim.fluid();
            self.counter
                .record(&f.ids, start, &f.positions, start_time, r.dt)?;
        }
        Ok(r)
    }

    fn done(&self) -> bool {
        sph_core::time_reached(self.sim.time(), self.scene.scene.duration.0)
    }
}

/// A scene's fluid stepped from Python (``Scene.simulate()``): the steps ``thinwall run``
/// takes, one call at a time, with the fluid's state readable as numpy arrays between
/// them. Nothing is written to disk.
#[pyclass(frozen, module = "thinwall._thinwall")]
pub struct Simulation {
    state: Mutex<State>,
}

impl Simulation {
    /// The state, or an error while another thread steps it: waiting for the lock while
    /// holding the GIL would deadlock with a step that waits for the GIL to return.
    fn lock(&self) -> PyResult<MutexGuard<'_, State>> {
        self.state.try_lock().map_err(|e| {
            pyo3::exceptions::PyRuntimeError::new_err(match e {
                TryLockError::WouldBlock => "the simulation is being stepped by another thread",
                TryLockError::Poisoned(_) => "a step panicked; the simulation is unusable",
            })
        })
    }
}

#[pymethods]
impl Simulation {
    /// Takes one step (its length as the scene's time stepping sets it) and returns its
    /// report as a dict: ``time`` and ``dt`` (s), ``particles``, ``cfl``,
    /// ``density_error``, the collisions and the timings. A step past the end of the scene
    /// is refused. Raises ``SimulationError`` if the fluid blows up. The GIL is released
    /// while it runs.
    fn step<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut state = self.lock()?;
        if state.done() {
            return Err(bad_argument(
                "step",
                format!("the scene ended at t = {} s", state.sim.time()),
            ));
        }
        let st: &mut State = &mut state;
        let report = py.detach(|| st.step()).map_err(to_py)?;
        to_dict(py, "step report", &report)
    }

    /// Steps until the simulated time reaches ``time`` (seconds; default: the scene's
    /// duration) or the scene ends, and returns the number of steps taken.
    #[pyo3(signature = (time = None))]
    fn run_until(&self, py: Python<'_>, time: Option<Real>) -> PyResult<u64> {
        let mut state = self.lock()?;
        let end = time.unwrap_or(state.scene.scene.duration.0);
        if !end.is_finite() {
            return Err(bad_argument("time", format!("must be finite, got {end}")));
        }
        let before = state.sim.steps();
        loop {
            if state.done() || sph_core::time_reached(state.sim.time(), end) {
                break;
            }
            let st: &mut State = &mut state;
            py.detach(|| st.step()).map_err(to_py)?;
            py.check_signals()?;
        }
        Ok(state.sim.steps() - before)
    }

    /// Simulated time, seconds.
    #[getter]
    fn time(&self) -> PyResult<Real> {
        Ok(self.lock()?.sim.time())
    }

    /// The scene's duration, seconds.
    #[getter]
    fn duration(&self) -> PyResult<Real> {
        Ok(self.lock()?.scene.scene.duration.0)
    }

    /// Steps taken.
    #[getter]
    fn steps(&self) -> PyResult<u64> {
        Ok(self.lock()?.sim.steps())
    }

    /// Whether the scene's duration is reached.
    #[getter]
    fn done(&self) -> PyResult<bool> {
        Ok(self.lock()?.done())
    }

    /// Particle positions, metres (world): a new float64 array ``(n, 3)``.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<Real>>> {
        let state = self.lock()?;
        rows_out(py, state.sim.fluid().positions.iter().map(|p| [p.x, p.y, p.z]))
    }

    /// Particle velocities, m/s (world): a new float64 array ``(n, 3)``.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<Real>>> {
        let state = self.lock()?;
        rows_out(py, state.sim.fluid().velocities.iter().map(|v| [v.x, v.y, v.z]))
    }

    /// Densities of the particles where they stand, kg/m³: a new float64 array ``(n,)``.
    /// They are measured on reading, as a run measures them for a frame; the next step
    /// reuses the measurement, so reading them never changes the steps.
    #[getter]
    fn densities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<Real>>> {
        let mut state = self.lock()?;
        let st: &mut State = &mut state;
        py.detach(|| st.sim.measure()).map_err(|e| to_py(e.into()))?;
        Ok(column_out(py, state.sim.fluid().densities.clone()))
    }

    /// Stable particle ids: a new uint32 array ``(n,)``.
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        Ok(column_out(py, self.lock()?.sim.fluid().ids.clone()))
    }

    /// Particles leaked through each body so far, counted from the true geometry: a dict
    /// of body name to count.
    #[getter]
    fn leaked<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let state = self.lock()?;
        let d = pyo3::types::PyDict::new(py);
        for (name, count) in state.counter.leaked() {
            d.set_item(name, count)?;
        }
        Ok(d.into_any())
    }

    fn __len__(&self) -> PyResult<usize> {
        Ok(self.lock()?.sim.fluid().len())
    }

    fn __repr__(&self) -> PyResult<String> {
        let state = self.lock()?;
        Ok(format!(
            "Simulation({:?}, t={} s of {} s, {} steps, {} particles)",
            state.scene.title(),
            state.sim.time(),
            state.scene.scene.duration.0,
            state.sim.steps(),
            state.sim.fluid().len()
        ))
    }
}
