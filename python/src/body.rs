//! `thinwall.Body`, `thinwall.load_body` and `thinwall.collide`: a body from its
//! description and one collision step of particles against it, the step `thinwall
//! collide` takes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use collide_core::math::Real;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyAny};
use scene::Mode;
use scene::body::{LoadedBody, build_body, parse_body};
use scene::probe::ParticleTable;

use crate::arrays::{Rows, column_out, points, rows_out, vectors};
use crate::errors::{bad_argument, to_py};
use crate::grid::Grid;

/// A collision body: its distance field and contact parameters, built from a description
/// (``BODY.json``, the format ``thinwall collide`` reads).
#[pyclass(frozen, module = "thinwall._thinwall")]
pub struct Body {
    body: Arc<LoadedBody>,
}

/// The JSON text of a Python object, by the standard library's encoder.
pub fn json_text(py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<String> {
    py.import("json")?
        .call_method("dumps", (value,), Some(&[("indent", 2)].into_py_dict(py)?))?
        .extract()
}

#[pymethods]
impl Body {
    /// A body from a description given as a dict (the keys of ``BODY.json``); mesh paths
    /// are relative to ``base`` (default: the current directory). Errors name the
    /// description as ``<dict>`` with the field at fault.
    #[staticmethod]
    #[pyo3(signature = (description, base = None))]
    fn from_dict(py: Python<'_>, description: &Bound<'_, PyAny>, base: Option<PathBuf>) -> PyResult<Self> {
        let text = json_text(py, description)?;
        let base = base.unwrap_or_else(|| PathBuf::from("."));
        let source = Path::new("<dict>");
        let body = py
            .detach(|| parse_body(&text, source).and_then(|d| build_body(d, &base, source)))
            .map_err(to_py)?;
        Ok(Self { body: Arc::new(body) })
    }

    /// The body's distance field (shared with the body, not copied).
    #[getter]
    fn grid(&self) -> Grid {
        Grid::of_body(self.body.clone())
    }

    /// The body's name in its description, or ``None``.
    #[getter]
    fn name(&self) -> Option<String> {
        self.body.desc.name.clone()
    }

    /// Contact distance from the surface, metres.
    #[getter]
    fn thickness(&self) -> Real {
        self.body.desc.thickness.0
    }

    /// Restitution in [0, 1] (1: elastic).
    #[getter]
    fn restitution(&self) -> Real {
        self.body.desc.restitution.0
    }

    /// Coulomb friction coefficient.
    #[getter]
    fn friction(&self) -> Real {
        self.body.desc.friction.0
    }

    /// Whether the body is a shell (an unsigned field, fluid on both sides).
    #[getter]
    fn shell(&self) -> bool {
        self.body.desc.shell
    }

    /// Whether the body has a motion (``collide`` moves it over the step from its pose at
    /// t = 0 s).
    #[getter]
    fn moving(&self) -> bool {
        self.body.is_moving()
    }

    /// The description as a dict, with every default filled in.
    #[getter]
    fn description<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text =
            serde_json::to_string(&self.body.desc).map_err(|e| bad_argument("description", e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    fn __repr__(&self) -> String {
        format!(
            "Body(name={:?}, shell={}, thickness={} m, {})",
            self.body.desc.name,
            self.body.desc.shell,
            self.body.desc.thickness.0,
            Grid::of_body(self.body.clone()).__repr__()
        )
    }
}

/// Reads a body description (``BODY.json``) and builds its distance field; a mesh path in
/// it is relative to the file. The GIL is released while the grid is built.
#[pyfunction]
pub fn load_body(py: Python<'_>, path: PathBuf) -> PyResult<Body> {
    let body = py.detach(|| scene::body::load_body(&path)).map_err(to_py)?;
    Ok(Body { body: Arc::new(body) })
}

/// The new ``(positions, velocities, hits)`` of one collision step.
type Collided<'py> = (
    Bound<'py, PyArray2<Real>>,
    Bound<'py, PyArray2<Real>>,
    Bound<'py, PyArray1<u32>>,
);

/// One straight-line step of ``dt`` seconds of every particle against ``body``, resolved by
/// the collision ``mode`` (``"predictive"``, ``"predictive-paper"`` or ``"penetration"``).
///
/// ``positions`` (metres) and ``velocities`` (m/s) are ``(k, 3)`` arrays in the world frame;
/// returns new arrays ``(positions, velocities, hits)``, ``hits`` the number of contacts
/// of each particle (uint32). A moving body starts the step at its pose at t = 0 s. This
/// is the step ``thinwall collide`` takes, bitwise; the GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (body, positions, velocities, dt, mode = "predictive"))]
pub fn collide<'py>(
    py: Python<'py>,
    body: &Body,
    positions: Rows<'py>,
    velocities: Rows<'py>,
    dt: Real,
    mode: &str,
) -> PyResult<Collided<'py>> {
    let mode: Mode = mode
        .parse()
        .map_err(|e: scene::mode::UnknownMode| bad_argument("mode", e.to_string()))?;
    let ps = points("positions", &positions)?;
    let vs = vectors("velocities", &velocities)?;
    if ps.len() != vs.len() {
        return Err(bad_argument(
            "velocities",
            format!("has {} rows but positions has {}", vs.len(), ps.len()),
        ));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(bad_argument(
            "dt",
            format!("must be a positive number of seconds, got {dt}"),
        ));
    }
    let mut table = ParticleTable {
        positions: ps,
        velocities: vs,
        source: PathBuf::from("particles"),
        lines: Vec::new(),
    };
    let loaded = &body.body;
    let (hits, _) = py
        .detach(|| scene::probe::collide(loaded, mode, dt, &mut table))
        .map_err(to_py)?;
    Ok((
        rows_out(py, table.positions.iter().map(|p| [p.x, p.y, p.z]))?,
        rows_out(py, table.velocities.iter().map(|v| [v.x, v.y, v.z]))?,
        column_out(py, hits),
    ))
}
