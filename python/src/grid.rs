//! `thinwall.Grid`: a distance field sampled on a regular grid, its queries over `(k, 3)`
//! arrays and its binary cache; `thinwall.mesh_sdf` and `thinwall.load_mesh`.

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use collide_core::math::{Aabb, Point, Real};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArray3, PyArrayLike2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyAny;
use scene::body::LoadedBody;
use sdf_grid::generate::{MeshSdfOptions, SignMode, mesh_to_grid};
use sdf_grid::{FieldKind, Geometry, GridSpec, SdfGrid, Side, Surface, TriMesh};

use crate::arrays::{Rows, column_out, points, rows_out, tuple3};
use crate::errors::{bad_argument, sdf_to_py, to_py};

/// Who owns a grid: the grid itself, or the body it belongs to (so a body's grid is never
/// copied to be looked at).
enum Owner {
    Grid(SdfGrid),
    Body(Arc<LoadedBody>),
}

/// A distance field sampled on a regular grid (metres, world frame; for a moving body, its
/// own frame).
///
/// Signed fields are negative inside a solid; unsigned ones (shells) are the distance to
/// the surface. ``values`` holds one value per node, indexed ``[k, j, i]`` for the node at
/// ``origin + cell_size * (i, j, k)``; queries between nodes interpolate trilinearly.
#[pyclass(frozen, module = "thinwall._thinwall")]
pub struct Grid {
    owner: Owner,
    metadata: Option<String>,
    values: OnceLock<Py<PyArray3<Real>>>,
}

impl Grid {
    /// A grid that owns its values.
    pub fn owned(grid: SdfGrid) -> Self {
        Self {
            owner: Owner::Grid(grid),
            metadata: None,
            values: OnceLock::new(),
        }
    }

    /// The grid of a body, shared with it.
    pub fn of_body(body: Arc<LoadedBody>) -> Self {
        Self {
            owner: Owner::Body(body),
            metadata: None,
            values: OnceLock::new(),
        }
    }

    /// The grid.
    pub fn get(&self) -> &SdfGrid {
        match &self.owner {
            Owner::Grid(g) => g,
            Owner::Body(b) => &b.grid,
        }
    }
}

#[pymethods]
impl Grid {
    /// The node values, metres, as a read-only float64 array of shape ``(nz, ny, nx)``.
    ///
    /// The array is made once, on first use, and every later read returns the same array:
    /// the grid keeps its own values for its queries, and numpy can borrow memory that
    /// Rust owns only through code the project does not allow (``unsafe``), so the values
    /// are copied exactly once.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<Real>>> {
        if let Some(v) = self.values.get() {
            return Ok(v.bind(py).clone());
        }
        let g = self.get();
        let [nx, ny, nz] = g.spec().dims();
        let array = column_out(py, g.values().to_vec()).reshape([nz, ny, nx])?;
        array.getattr("flags")?.setattr("writeable", false)?;
        let _ = self.values.set(array.clone().unbind());
        Ok(array)
    }

    /// ``(nz, ny, nx)``: the shape of ``values``.
    #[getter]
    fn shape(&self) -> (usize, usize, usize) {
        let [nx, ny, nz] = self.get().spec().dims();
        (nz, ny, nx)
    }

    /// The position of node ``(0, 0, 0)``, metres.
    #[getter]
    fn origin(&self) -> (Real, Real, Real) {
        tuple3(&self.get().spec().origin())
    }

    /// The cell size ``h``, metres.
    #[getter]
    fn cell_size(&self) -> Real {
        self.get().cell_size()
    }

    /// ``((x, y, z) lowest, (x, y, z) highest)``: the corners of the grid, metres.
    #[getter]
    fn bounds(&self) -> ((Real, Real, Real), (Real, Real, Real)) {
        let b = self.get().spec().bounds();
        (tuple3(&b.min), tuple3(&b.max))
    }

    /// Whether the field is signed (a solid) rather than unsigned (a shell).
    #[getter]
    fn signed(&self) -> bool {
        self.get().kind() == FieldKind::Signed
    }

    /// A Lipschitz constant of the interpolated field (dimensionless).
    #[getter]
    fn lipschitz(&self) -> Real {
        self.get().lipschitz()
    }

    /// The metadata stored with the grid in its cache file (a dict), or ``None``.
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.metadata
            .as_ref()
            .map(|text| py.import("json")?.call_method1("loads", (text,)))
            .transpose()
    }

    /// Interpolated distances at ``points`` (``(k, 3)``, metres): a float64 array ``(k,)``,
    /// metres. Outside the grid the field is extended from its nearest face.
    fn distance<'py>(&self, py: Python<'py>, points: Rows<'py>) -> PyResult<Bound<'py, PyArray1<Real>>> {
        let ps = crate::arrays::points("points", &points)?;
        let g = self.get();
        let out: Vec<Real> = py.detach(|| ps.iter().map(|p| g.distance(p)).collect());
        Ok(column_out(py, out))
    }

    /// Gradients of the interpolated field at ``points`` (``(k, 3)``, metres): a float64
    /// array ``(k, 3)``, dimensionless (the central-difference gradient, continuous across
    /// cells, as the collision step's normals).
    fn gradient<'py>(&self, py: Python<'py>, points: Rows<'py>) -> PyResult<Bound<'py, PyArray2<Real>>> {
        let ps = crate::arrays::points("points", &points)?;
        let g = self.get();
        let out: Vec<[Real; 3]> = py.detach(|| {
            ps.iter()
                .map(|p| {
                    let v = g.gradient_central(p);
                    [v.x, v.y, v.z]
                })
                .collect()
        });
        rows_out(py, out.into_iter())
    }

    /// Writes the grid to ``path`` as Thinwall's binary cache (versioned and checksummed),
    /// atomically, with ``metadata`` (a JSON-serialisable dict, or ``None``).
    #[pyo3(signature = (path, metadata = None))]
    fn save(&self, py: Python<'_>, path: PathBuf, metadata: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let value = match metadata {
            None => serde_json::Value::Null,
            Some(m) => {
                let text: String = py.import("json")?.call_method1("dumps", (m,))?.extract()?;
                serde_json::from_str(&text).map_err(|e| bad_argument("metadata", e.to_string()))?
            }
        };
        let g = self.get();
        py.detach(|| scene::io::save_grid(&path, g, &value))
            .map_err(to_py)
    }

    /// Reads a grid written by ``save`` (or by a scene's grid cache).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let (grid, metadata) = py.detach(|| scene::io::load_grid(&path)).map_err(to_py)?;
        Ok(Self {
            owner: Owner::Grid(grid),
            metadata: (!metadata.is_null()).then(|| metadata.to_string()),
            values: OnceLock::new(),
        })
    }

    /// `Grid(signed, 10 x 10 x 10 nodes, ...)`.
    pub fn __repr__(&self) -> String {
        let (nz, ny, nx) = self.shape();
        let kind = if self.signed() { "signed" } else { "unsigned" };
        format!(
            "Grid({kind}, {nx} x {ny} x {nz} nodes, cell_size={} m, origin={:?})",
            self.cell_size(),
            self.origin()
        )
    }
}

/// The domain argument: ``((x, y, z), (x, y, z))``, lowest and highest corner, metres.
type Domain = ((Real, Real, Real), (Real, Real, Real));

fn aabb(domain: Domain) -> PyResult<Aabb> {
    let ((a, b, c), (d, e, f)) = domain;
    let corners = [a, b, c, d, e, f];
    if corners.iter().any(|v| !v.is_finite()) {
        return Err(bad_argument("domain", "every corner coordinate must be finite"));
    }
    if d <= a || e <= b || f <= c {
        return Err(bad_argument(
            "domain",
            format!(
                "the highest corner ({d}, {e}, {f}) must lie above the lowest ({a}, {b}, {c}) on every axis"
            ),
        ));
    }
    Ok(Aabb::new(Point::new(a, b, c), Point::new(d, e, f)))
}

/// The distance field of a triangle mesh on a regular grid.
///
/// ``vertices`` is ``(n, 3)`` float (metres), ``faces`` ``(m, 3)`` integer vertex indices
/// (counter-clockwise seen from outside for a solid). ``cell_size`` is the grid's cell,
/// metres; ``domain`` ``((x, y, z), (x, y, z))`` its lowest and highest corner (default:
/// the mesh's bounds plus 8 cells, as a body description's). ``shell=True`` gives the
/// unsigned distance (an open or thin surface, fluid on both sides); otherwise the mesh
/// must be closed and the field is signed, negative inside. ``max_distance`` (metres)
/// limits the exact band and clamps what lies beyond, for speed; ``band_cells`` is the
/// width of the exact band in cells (default 2, at least 1).
///
/// Nodes near the surface get the exact distance to the nearest triangle; the fast
/// sweeping method fills the rest. The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (vertices, faces, cell_size, domain = None, shell = false, max_distance = None, band_cells = None))]
pub fn mesh_sdf(
    py: Python<'_>,
    vertices: Rows<'_>,
    faces: PyArrayLike2<'_, i64, AllowTypeChange>,
    cell_size: Real,
    domain: Option<Domain>,
    shell: bool,
    max_distance: Option<Real>,
    band_cells: Option<Real>,
) -> PyResult<Grid> {
    let vs = points("vertices", &vertices)?;
    let fs = faces_of(&faces, vs.len())?;
    if !(cell_size.is_finite() && cell_size > 0.0) {
        return Err(bad_argument(
            "cell_size",
            format!("must be a positive number of metres, got {cell_size}"),
        ));
    }
    let mesh = Arc::new(TriMesh::new(vs, fs).map_err(|e| sdf_to_py("vertices and faces", e))?);
    // The library's own test of whether the surface can bound a solid (a closed,
    // consistently oriented mesh); a shell needs none.
    let side = if shell { Side::Shell } else { Side::Solid };
    Geometry::new(Surface::Mesh(mesh.clone()), side).map_err(|e| sdf_to_py("vertices and faces", e))?;
    let bounds = match domain {
        Some(d) => aabb(d)?,
        None => mesh.bounds().expanded(8.0 * cell_size),
    };
    let spec = GridSpec::covering(&bounds, cell_size).map_err(|e| sdf_to_py("domain", e))?;
    let mut opts = MeshSdfOptions::default().with_sign(if shell {
        SignMode::Unsigned
    } else {
        SignMode::Signed
    });
    opts.max_distance = max_distance;
    if let Some(b) = band_cells {
        opts = opts.with_band_cells(b);
    }
    let (grid, _) = py
        .detach(|| mesh_to_grid(&mesh, spec, &opts))
        .map_err(|e| sdf_to_py("mesh", e))?;
    Ok(Grid::owned(grid))
}

/// Face indices as `u32` triples, each naming one of the `n` vertices.
fn faces_of(faces: &PyArrayLike2<'_, i64, AllowTypeChange>, n: usize) -> PyResult<Vec<[u32; 3]>> {
    let view = faces.as_array();
    let shape = view.shape();
    if shape[1] != 3 {
        return Err(bad_argument(
            "faces",
            format!("must have shape (m, 3), got ({}, {})", shape[0], shape[1]),
        ));
    }
    let mut out = Vec::with_capacity(shape[0]);
    for (t, row) in view.rows().into_iter().enumerate() {
        let mut f = [0u32; 3];
        for c in 0..3 {
            let i = row[c];
            if i < 0 || i as u64 >= n as u64 {
                return Err(bad_argument(
                    "faces",
                    format!("row {t}: vertex index {i} is not in 0..{n}"),
                ));
            }
            f[c] = i as u32;
        }
        out.push(f);
    }
    Ok(out)
}

/// The reference icosphere of the project's benchmarks and accuracy studies: the regular
/// icosahedron inscribed in the sphere of ``radius`` (metres) about ``center``, each
/// triangle split in four ``subdivisions`` times (at most 9) with the new vertices pushed
/// onto the sphere; 20 * 4**subdivisions triangles, counter-clockwise seen from outside.
/// Returns ``(vertices, faces)`` as ``load_mesh`` does.
#[pyfunction]
#[pyo3(signature = (center = (0.0, 0.0, 0.0), radius = 1.0, subdivisions = 5))]
pub fn icosphere<'py>(
    py: Python<'py>,
    center: (Real, Real, Real),
    radius: Real,
    subdivisions: u32,
) -> PyResult<Mesh<'py>> {
    let c = Point::new(center.0, center.1, center.2);
    if !c.iter().all(|v| v.is_finite()) {
        return Err(bad_argument("center", "every coordinate must be finite"));
    }
    let mesh = TriMesh::icosphere(c, radius, subdivisions).map_err(|e| sdf_to_py("icosphere", e))?;
    mesh_arrays(py, &mesh)
}

fn mesh_arrays<'py>(py: Python<'py>, mesh: &TriMesh) -> PyResult<Mesh<'py>> {
    let vertices = rows_out(py, mesh.vertices().iter().map(|p| [p.x, p.y, p.z]))?;
    let m = mesh.triangles().len();
    let flat: Vec<i64> = mesh.triangles().iter().flatten().map(|&i| i64::from(i)).collect();
    let faces = column_out(py, flat).reshape([m, 3])?;
    Ok((vertices, faces))
}

/// A mesh as numpy arrays: vertices `(n, 3)` (metres) and faces `(m, 3)`.
type Mesh<'py> = (Bound<'py, PyArray2<Real>>, Bound<'py, PyArray2<i64>>);

/// Reads an OBJ or STL file: ``(vertices, faces)``, float64 ``(n, 3)`` (metres, as in the
/// file) and int64 ``(m, 3)``, ready for ``mesh_sdf``.
#[pyfunction]
pub fn load_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Mesh<'py>> {
    let mesh = py.detach(|| scene::io::load_mesh(&path)).map_err(to_py)?;
    mesh_arrays(py, &mesh)
}
