//! A run directory from Python: its frames and bodies' poses read back as numpy arrays and
//! dicts, and its pictures drawn (`thinwall render`, or one frame into an array).

use std::path::{Path, PathBuf};

use numpy::{IntoPyArray, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict, PyList, PyString};
use render::{CameraSpec, RenderError, RenderOptions, Renderer};

use crate::arrays::{column_out, rows_out};
use crate::errors::{bad_argument, render_to_py, to_py};

/// The particles of one frame file (VTK or PLY, as a run writes them): a dict of
/// ``time`` (s), ``positions`` and ``velocities`` ``(k, 3)`` (m, m/s, world),
/// ``densities`` ``(k,)`` (kg/m^3) and ``ids`` ``(k,)`` uint32. Values are those written,
/// to the single precision the files store.
#[pyfunction]
pub fn read_frame<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let frame = py.detach(|| scene::readback::read_frame(&path)).map_err(to_py)?;
    let out = PyDict::new(py);
    out.set_item("time", frame.time)?;
    out.set_item(
        "positions",
        rows_out(py, frame.positions.iter().map(|p| [p.x, p.y, p.z]))?,
    )?;
    out.set_item(
        "velocities",
        rows_out(py, frame.velocities.iter().map(|v| [v.x, v.y, v.z]))?,
    )?;
    out.set_item("densities", column_out(py, frame.densities))?;
    out.set_item("ids", column_out(py, frame.ids))?;
    Ok(out)
}

/// The frame files of the run directory ``run_dir`` in frame order (one format: VTK
/// where the run wrote both).
#[pyfunction]
pub fn frame_files(py: Python<'_>, run_dir: PathBuf) -> PyResult<Vec<String>> {
    let files = py
        .detach(|| scene::readback::frame_files(&run_dir))
        .map_err(to_py)?;
    Ok(files.iter().map(|p| p.display().to_string()).collect())
}

/// The moving bodies' poses of the run directory ``run_dir`` (its ``bodies.jsonl``), one
/// dict a frame and body: ``frame``, ``time`` (s), ``body``, ``translation`` (m) and
/// ``rotation`` (unit quaternion ``[w, x, y, z]``) of the map ``X = R x + T`` from the body
/// as generated to the world, and a dynamic body's ``center_of_mass`` (m, world). Empty
/// for a run without moving bodies.
#[pyfunction]
pub fn read_poses<'py>(py: Python<'py>, run_dir: PathBuf) -> PyResult<Bound<'py, PyList>> {
    let path = scene::readback::poses_file(&run_dir);
    let list = PyList::empty(py);
    if !path.exists() && run_dir.is_dir() {
        return Ok(list);
    }
    let poses = py.detach(|| scene::readback::read_poses(&path)).map_err(to_py)?;
    for p in poses {
        let d = PyDict::new(py);
        d.set_item("frame", p.frame)?;
        d.set_item("time", p.time)?;
        d.set_item("body", p.body)?;
        d.set_item("translation", p.translation.to_vec())?;
        d.set_item("rotation", p.rotation.to_vec())?;
        if let Some(c) = p.center_of_mass {
            d.set_item("center_of_mass", c.to_vec())?;
        }
        list.append(d)?;
    }
    Ok(list)
}

/// The camera of a ``camera`` argument: ``None`` (framed from the scene), a string in the
/// syntax of ``thinwall render --camera``, or a dict of its keys (numbers, and three
/// numbers for ``target``, ``eye`` and ``up``), checked by the same rules.
fn camera_spec(camera: Option<&Bound<'_, PyAny>>) -> PyResult<CameraSpec> {
    let Some(camera) = camera.filter(|c| !c.is_none()) else {
        return Ok(CameraSpec::default());
    };
    let text = if let Ok(s) = camera.cast::<PyString>() {
        s.to_cow()?.into_owned()
    } else if let Ok(d) = camera.cast::<PyDict>() {
        let mut items = Vec::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| bad_argument("camera", "its keys must be strings"))?;
            let value = if let Ok(x) = v.extract::<f64>() {
                x.to_string()
            } else if let Ok(t) = v.extract::<Vec<f64>>() {
                t.iter().map(f64::to_string).collect::<Vec<_>>().join(",")
            } else {
                return Err(bad_argument(
                    "camera",
                    format!("`{key}` must be a number or three numbers"),
                ));
            };
            items.push(format!("{key}={value}"));
        }
        items.join(":")
    } else {
        return Err(bad_argument(
            "camera",
            "must be None, a string such as \"azimuth=45:elevation=30\" or a dict of its keys",
        ));
    };
    text.parse().map_err(render_to_py)
}

/// A `(width, height)` argument.
fn size_of(name: &str, size: (i64, i64)) -> PyResult<(u32, u32)> {
    let side = |v: i64| u32::try_from(v).ok().filter(|s| render::SIDE_RANGE.contains(s));
    match (side(size.0), side(size.1)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(bad_argument(
            name,
            format!(
                "{} x {} pixels: each side must be from {} to {}",
                size.0,
                size.1,
                render::SIDE_RANGE.start(),
                render::SIDE_RANGE.end()
            ),
        )),
    }
}

/// Draws the run in ``run_dir`` as ``thinwall render`` does: ``frame_NNNN.png`` for every
/// frame (``frames=True``) and the animated ``preview.gif`` (``preview=True``), in
/// ``run_dir/render`` unless ``out`` names another directory. ``camera`` as
/// ``--camera`` (a string or a dict of its keys; framed from the scene's domain where it
/// says nothing), ``size`` and ``preview_size`` ``(width, height)`` pixels,
/// ``max_speed`` (m/s) the speed of the colour map's last colour (measured if ``None``),
/// ``scene_dir`` the directory the scene's mesh paths are relative to. Returns what was
/// written: ``frames``, ``images`` (paths), ``preview`` (path or ``None``),
/// ``preview_bytes``, ``preview_frames``, ``max_speed`` (m/s) and ``seconds``.
#[pyfunction(name = "render")]
#[pyo3(signature = (run_dir, out = None, camera = None, size = (800, 600), preview_size = (400, 300),
    frames = true, preview = true, max_speed = None, scene_dir = None))]
#[allow(clippy::too_many_arguments)]
pub fn render_dir<'py>(
    py: Python<'py>,
    run_dir: PathBuf,
    out: Option<PathBuf>,
    camera: Option<Bound<'py, PyAny>>,
    size: (i64, i64),
    preview_size: (i64, i64),
    frames: bool,
    preview: bool,
    max_speed: Option<f64>,
    scene_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let (w, h) = size_of("size", size)?;
    let (pw, ph) = size_of("preview_size", preview_size)?;
    let mut options = RenderOptions::default()
        .with_camera(camera_spec(camera.as_ref())?)
        .with_size(w, h)
        .with_preview_size(pw, ph)
        .with_frames(frames)
        .with_preview(preview);
    options.out = out;
    options.max_speed = max_speed;
    options.scene_dir = scene_dir;
    render_with(py, &run_dir, &options)
}

/// Renders `dir` with `options`, the GIL released, and the report as a dict.
pub fn render_with<'py>(
    py: Python<'py>,
    dir: &Path,
    options: &RenderOptions,
) -> PyResult<Bound<'py, PyDict>> {
    let report = py
        .detach(|| render::render_run(dir, options))
        .map_err(render_to_py)?;
    let out = PyDict::new(py);
    out.set_item("frames", report.frames)?;
    let images: Vec<String> = report.images.iter().map(|p| p.display().to_string()).collect();
    out.set_item("images", images)?;
    out.set_item("preview", report.preview.map(|p| p.display().to_string()))?;
    out.set_item("preview_bytes", report.preview_bytes)?;
    out.set_item("preview_frames", report.preview_frames)?;
    out.set_item("max_speed", report.max_speed)?;
    out.set_item("seconds", report.seconds)?;
    Ok(out)
}

/// Frame ``index`` of the run in ``run_dir`` drawn as ``render`` draws it, into a new
/// uint8 array of shape ``(height, width, 4)`` (RGBA, top row first), nothing written.
/// ``camera``, ``size``, ``max_speed`` and ``scene_dir`` as :func:`render`; the speed
/// scale is measured over all the run's frames unless ``max_speed`` is given, so a frame
/// drawn alone matches its image from ``render``.
#[pyfunction]
#[pyo3(signature = (run_dir, index, camera = None, size = (800, 600), max_speed = None, scene_dir = None))]
pub fn render_frame<'py>(
    py: Python<'py>,
    run_dir: PathBuf,
    index: i64,
    camera: Option<Bound<'py, PyAny>>,
    size: (i64, i64),
    max_speed: Option<f64>,
    scene_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let index = usize::try_from(index)
        .map_err(|_| bad_argument("index", format!("{index}: a frame index is not negative")))?;
    let (w, h) = size_of("size", size)?;
    let mut options = RenderOptions::default()
        .with_camera(camera_spec(camera.as_ref())?)
        .with_size(w, h);
    options.max_speed = max_speed;
    options.scene_dir = scene_dir;
    let image = py
        .detach(|| -> Result<render::Image, RenderError> { Renderer::open(&run_dir, &options)?.draw(index) })
        .map_err(render_to_py)?;
    let (w, h) = (image.width as usize, image.height as usize);
    image.rgba.into_pyarray(py).reshape([h, w, 4])
}
