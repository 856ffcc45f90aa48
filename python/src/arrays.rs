//! numpy arrays in and out: `(k, 3)` float64 rows as points and vectors, checked for
//! shape and finiteness with the argument named, and results handed back as new arrays.

use collide_core::math::{Point, Real, Vector};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike2, PyArrayMethods};
use pyo3::prelude::*;

use crate::errors::bad_argument;

/// An array-like of `(k, 3)` numbers, converted to float64 by numpy where it is not.
pub type Rows<'py> = PyArrayLike2<'py, Real, AllowTypeChange>;

/// The rows of `array` as `[x, y, z]` triples, each finite.
///
/// # Errors
/// `InputError` naming `name` for a shape other than `(k, 3)` or a value that is not
/// finite (with its row and column).
pub fn triples(name: &str, array: &Rows<'_>) -> PyResult<Vec<[Real; 3]>> {
    let view = array.as_array();
    let shape = view.shape();
    if shape[1] != 3 {
        return Err(bad_argument(
            name,
            format!("must have shape (k, 3), got ({}, {})", shape[0], shape[1]),
        ));
    }
    let mut out = Vec::with_capacity(shape[0]);
    for (i, row) in view.rows().into_iter().enumerate() {
        let t = [row[0], row[1], row[2]];
        if let Some(c) = t.iter().position(|v| !v.is_finite()) {
            return Err(bad_argument(
                name,
                format!("row {i}, column {c}: {} is not finite", t[c]),
            ));
        }
        out.push(t);
    }
    Ok(out)
}

/// The rows of `array` as points (metres).
pub fn points(name: &str, array: &Rows<'_>) -> PyResult<Vec<Point>> {
    Ok(triples(name, array)?.into_iter().map(Point::from).collect())
}

/// The rows of `array` as vectors.
pub fn vectors(name: &str, array: &Rows<'_>) -> PyResult<Vec<Vector>> {
    Ok(triples(name, array)?.into_iter().map(Vector::from).collect())
}

/// A new `(k, 3)` float64 array of the triples, moved into numpy without another copy.
pub fn rows_out<'py>(
    py: Python<'py>,
    rows: impl ExactSizeIterator<Item = [Real; 3]>,
) -> PyResult<Bound<'py, PyArray2<Real>>> {
    let k = rows.len();
    let flat: Vec<Real> = rows.flatten().collect();
    flat.into_pyarray(py).reshape([k, 3])
}

/// A new one-dimensional array of `values`, moved into numpy without a copy.
pub fn column_out<'py, T: numpy::Element>(py: Python<'py>, values: Vec<T>) -> Bound<'py, PyArray1<T>> {
    values.into_pyarray(py)
}

/// A point as an `(x, y, z)` tuple.
pub fn tuple3(p: &Point) -> (Real, Real, Real) {
    (p.x, p.y, p.z)
}
