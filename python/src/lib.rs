//! The extension module `thinwall._thinwall`: Thinwall's grids, bodies, collision step and
//! scenes over numpy arrays, converted at the boundary and handed to the library crates.
//!
//! Nothing here computes physics or geometry: every function checks and converts its
//! arguments (numpy arrays, dicts, paths), calls `sdf-grid`, `scene` or `render` through their
//! public APIs with the GIL released for any work that scales with the input, and
//! converts the answer back. Errors become the Python exceptions of `errors`, which
//! carry the file, line and field of the library's error; a panic never crosses into
//! Python (PyO3 would turn one into `PanicException`, and none is expected: bad input is
//! refused before it reaches the libraries' documented panics).

use pyo3::prelude::*;

mod arrays;
mod body;
mod errors;
mod grid;
mod run_dir;
mod scene;

/// The module: its classes, functions and exceptions.
#[pymodule]
fn _thinwall(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<grid::Grid>()?;
    m.add_class::<body::Body>()?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<scene::Simulation>()?;
    m.add_function(wrap_pyfunction!(grid::mesh_sdf, m)?)?;
    m.add_function(wrap_pyfunction!(grid::load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(grid::icosphere, m)?)?;
    m.add_function(wrap_pyfunction!(body::load_body, m)?)?;
    m.add_function(wrap_pyfunction!(body::collide, m)?)?;
    m.add_function(wrap_pyfunction!(run_dir::read_frame, m)?)?;
    m.add_function(wrap_pyfunction!(run_dir::frame_files, m)?)?;
    m.add_function(wrap_pyfunction!(run_dir::read_poses, m)?)?;
    m.add_function(wrap_pyfunction!(run_dir::render_dir, m)?)?;
    m.add_function(wrap_pyfunction!(run_dir::render_frame, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
