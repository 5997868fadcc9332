//! numpy arrays in and out: the `(n, 3)` direction arrays (float32 or float64, any strides, read in place),
//! sample value and weight arrays, and the checks that turn a wrong shape or dtype into `sfr.ArrayError`.

use crate::errors::{Class, Error, Result};
use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{
    PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArray2, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

/// The two precisions of the batched kernels, as numpy element types.
pub trait Float: sfr_core::BatchFloat + numpy::Element + Into<f64> + Send + Sync {
    /// The nearest value of this type.
    fn from_f64(v: f64) -> Self;
}

impl Float for f32 {
    fn from_f64(v: f64) -> f32 {
        v as f32
    }
}

impl Float for f64 {
    fn from_f64(v: f64) -> f64 {
        v
    }
}

/// A direction array, read-only borrowed from numpy, in the precision it came in.
pub enum Dirs<'py> {
    /// float32.
    F32(PyReadonlyArray2<'py, f32>),
    /// float64.
    F64(PyReadonlyArray2<'py, f64>),
}

fn describe(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "an object".to_owned(), |n| n.to_string())
}

/// Checks `obj` is a numpy array of shape `(n, 3)` and dtype float32 or float64 and borrows it read-only
/// (no copy: strided arrays are read through their strides).
pub fn dirs<'py>(obj: &Bound<'py, PyAny>, what: &str) -> Result<Dirs<'py>> {
    let py = obj.py();
    let array = obj.cast::<PyUntypedArray>().map_err(|_| {
        Error::new(
            Class::Array,
            format!(
                "{what} must be a numpy array of shape (n, 3), not {}",
                describe(obj)
            ),
        )
    })?;
    if array.ndim() != 2 || array.shape()[1] != 3 {
        return Err(Error::new(
            Class::Array,
            format!("{what} must have shape (n, 3), not {:?}", array.shape()),
        ));
    }
    let dtype = array.dtype();
    let borrowed =
        |e: numpy::BorrowError| Error::new(Class::Array, format!("{what} cannot be read: {e}"));
    if dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        let a = obj
            .cast::<PyArray2<f64>>()
            .map_err(|e| Error::new(Class::Array, e))?;
        Ok(Dirs::F64(a.try_readonly().map_err(borrowed)?))
    } else if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
        let a = obj
            .cast::<PyArray2<f32>>()
            .map_err(|e| Error::new(Class::Array, e))?;
        Ok(Dirs::F32(a.try_readonly().map_err(borrowed)?))
    } else {
        Err(Error::new(
            Class::Array,
            format!("{what} must be float32 or float64, not {dtype}"),
        ))
    }
}

/// Row `i` of a `(n, 3)` view as `f64`.
#[inline]
pub fn row<T: Float>(view: &ArrayView2<'_, T>, i: usize) -> [f64; 3] {
    [
        view[[i, 0]].into(),
        view[[i, 1]].into(),
        view[[i, 2]].into(),
    ]
}

/// Directions as rows of `f64`, each through `check` (normalization and the domain rule), the first bad one
/// named by its index.
pub fn checked_rows<T: Float, E: Into<Error>>(
    view: &ArrayView2<'_, T>,
    check: impl Fn([f64; 3]) -> core::result::Result<[f64; 3], E>,
) -> Result<Vec<[f64; 3]>> {
    (0..view.nrows())
        .map(|i| {
            check(row(view, i)).map_err(|e| {
                let e: Error = e.into();
                Error::new(e.class, format!("direction {i}: {}", e.message))
            })
        })
        .collect()
}

/// A float64 array of any shape (converted from any array-like by numpy: lists, ints, float32).
pub fn f64_array<'py>(obj: &Bound<'py, PyAny>, what: &str) -> Result<Bound<'py, PyArrayDyn<f64>>> {
    let py = obj.py();
    let np = py
        .import("numpy")
        .map_err(|e| Error::new(Class::Array, e))?;
    // C-contiguous and aligned (an array unpickled from a byte stream, as Dask sends them, may not be aligned)
    let converted = np
        .call_method1("require", (obj, "float64", ["C", "A"]))
        .map_err(|e| Error::new(Class::Array, format!("{what}: {e}")))?;
    converted
        .cast_into::<PyArrayDyn<f64>>()
        .map_err(|e| Error::new(Class::Array, format!("{what}: {e}")))
}

/// Sample values `(n,)` or `(n, channels)`, interleaved per sample, and the channel count.
pub fn values(obj: &Bound<'_, PyAny>, n: usize) -> Result<(Vec<f64>, usize)> {
    let a = f64_array(obj, "values")?;
    let ro = a.readonly();
    let view = ro.as_array();
    let (rows, channels) = match *view.shape() {
        [r] => (r, 1),
        [r, c] => (r, c),
        ref s => {
            return Err(Error::new(
                Class::Array,
                format!("values must have shape (n,) or (n, channels), not {s:?}"),
            ));
        }
    };
    if rows != n {
        return Err(Error::new(
            Class::Array,
            format!("values has {rows} rows but dirs has {n}"),
        ));
    }
    Ok((view.iter().copied().collect(), channels))
}

/// Sample weights `(n,)`.
pub fn weights(obj: &Bound<'_, PyAny>, n: usize) -> Result<Vec<f64>> {
    let a = f64_array(obj, "weights")?;
    let ro = a.readonly();
    let view = ro.as_array();
    let view: ArrayView1<'_, f64> = view.into_dimensionality().map_err(|_| {
        Error::new(
            Class::Array,
            format!("weights must have shape (n,), not {:?}", a.shape()),
        )
    })?;
    if view.len() != n {
        return Err(Error::new(
            Class::Array,
            format!("weights has {} entries but dirs has {n}", view.len()),
        ));
    }
    Ok(view.to_vec())
}
