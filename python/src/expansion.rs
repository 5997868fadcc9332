//! `sfr.Expansion` (a fitted basis expansion), `sfr.fit`, `sfr.fit_image` and `sfr.load_model`.

use crate::arrays::{self, Dirs, Float};
use crate::basis::{PyBasis, family_degree};
use crate::errors::{Class, Error, Result};
use crate::mixture::PyMixture;
use numpy::ndarray::ArrayView2;
use numpy::{PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sfr_core::batch::UnitDirs;
use sfr_core::expansion::{FitMethod, FittedBasis, Window};
use sfr_core::image::{EquirectConvention, Projection};
use sfr_core::{Samples, direction_in_domain};
use sfr_io::model::{BasisModel, Model};
use std::path::PathBuf;

/// A basis expansion with coefficients per channel: what `fit`, `fit_image` and `load_model` return.
#[pyclass(name = "Expansion", module = "sfr", frozen)]
pub struct PyExpansion {
    fitted: FittedBasis,
    /// The model file's `input` record (where the data came from), kept through load and save.
    input: serde_json::Value,
}

fn eval_into<T: Float>(
    fitted: &FittedBasis,
    view: &ArrayView2<'_, T>,
    out: &mut [f64],
) -> Result<()> {
    let family = fitted.basis().family();
    let n = view.nrows();
    let (mut x, mut y, mut z) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for i in 0..n {
        let u = direction_in_domain(family, arrays::row(view, i)).map_err(|e| {
            let e = Error::from(e);
            Error::new(e.class, format!("direction {i}: {}", e.message))
        })?;
        x.push(u[0]);
        y.push(u[1]);
        z.push(u[2]);
    }
    let dirs = UnitDirs::new(&x, &y, &z)?;
    fitted.eval_batch(&dirs, out)?;
    Ok(())
}

fn eval_array<'py, T: Float>(
    py: Python<'py>,
    fitted: &FittedBasis,
    dirs: numpy::PyReadonlyArray2<'py, T>,
) -> Result<Bound<'py, PyArray2<f64>>> {
    let view = dirs.as_array();
    let out = PyArray2::<f64>::zeros(py, [view.nrows(), fitted.channels()], false);
    {
        let mut rw = out.readwrite();
        let slice = rw.as_slice_mut().map_err(|e| Error::new(Class::Array, e))?;
        py.detach(|| eval_into(fitted, &view, slice))?;
    }
    Ok(out)
}

impl PyExpansion {
    pub(crate) fn new(fitted: FittedBasis, input: serde_json::Value) -> PyExpansion {
        PyExpansion { fitted, input }
    }
}

#[pymethods]
impl PyExpansion {
    /// The basis (a new `Basis` object of the same family and degree).
    #[getter]
    fn basis(&self) -> PyBasis {
        PyBasis {
            basis: self.fitted.basis().clone(),
        }
    }

    /// The family's name.
    #[getter]
    fn family(&self) -> &'static str {
        self.fitted.basis().name()
    }

    /// The basis degree.
    #[getter]
    fn degree(&self) -> u32 {
        self.fitted.basis().degree()
    }

    /// Number of channels (1 to 4).
    #[getter]
    fn channels(&self) -> usize {
        self.fitted.channels()
    }

    /// The coefficients, a new float64 array of shape (channels, len(basis)).
    #[getter]
    fn coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(PyArray2::from_vec2(py, self.fitted.coefficients())
            .map_err(|e| Error::new(Class::Array, e))?)
    }

    /// How it was fitted: method ("projection" or "lsq"), regularization, window, and the condition number
    /// of the least-squares system (None for projection).
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let info = self.fitted.info();
        d.set_item("method", info.method.name())?;
        d.set_item("regularization", info.regularization)?;
        d.set_item("window", self.fitted.window().name())?;
        d.set_item("condition", info.condition)?;
        Ok(d)
    }

    /// The expansion at every direction: `dirs` (n, 3), float32 or float64, checked and normalized as in
    /// `Basis.eval`; returns float64 (n, channels). Evaluated by the fused batched kernels, without the GIL.
    fn eval<'py>(
        &self,
        py: Python<'py>,
        dirs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(match arrays::dirs(dirs, "dirs")? {
            Dirs::F64(a) => eval_array(py, &self.fitted, a)?,
            Dirs::F32(a) => eval_array(py, &self.fitted, a)?,
        })
    }

    /// Writes the sfr model file (JSON, the format of `sfr fit --out` and `sfr eval --model`).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        BasisModel::from_fit(&self.fitted, None, self.input.clone())
            .save(&path)
            .map_err(Error::from)?;
        Ok(())
    }

    /// The sfr model file's JSON text (what `save` writes), exact: floats round-trip.
    fn to_json(&self) -> PyResult<String> {
        let model = BasisModel::from_fit(&self.fitted, None, self.input.clone());
        Ok(serde_json::to_string(&model).map_err(|e| Error::new(Class::Model, e))?)
    }

    /// The expansion of a basis model's JSON text (what `to_json` gives). Raises ModelError.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<PyExpansion> {
        let model = BasisModel::from_json(text).map_err(Error::from)?;
        let fitted = model.to_fitted().map_err(Error::from)?;
        Ok(PyExpansion::new(fitted, model.input))
    }

    /// Pickling (for multiprocessing and Dask): through the model's JSON text.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = slf.get_type().getattr("from_json")?;
        Ok((from_json, (slf.borrow().to_json()?,)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Expansion('{}', {}, channels={})",
            self.fitted.basis().name(),
            self.fitted.basis().degree(),
            self.fitted.channels()
        )
    }
}

/// The projection of an image file from the Python argument.
pub fn image_projection(path: &std::path::Path, projection: &str) -> Result<Projection> {
    Ok(match projection {
        "equirect" => sfr_io::image::default_projection(path),
        "equirect-blender" => Projection::Equirect(EquirectConvention::blender()),
        "equirect-radiance" => Projection::Equirect(EquirectConvention::radiance()),
        "matcap" => Projection::Matcap,
        other => {
            return Err(Error::new(
                Class::Fit,
                format!(
                    "unknown projection '{other}' (equirect, equirect-blender, equirect-radiance, matcap)"
                ),
            ));
        }
    })
}

/// The fit options from the Python arguments.
pub fn options(
    method: &str,
    regularization: f64,
    window: &str,
    window_strength: Option<f64>,
) -> Result<sfr_fit::FitOptions> {
    let method = match method {
        "projection" => FitMethod::Projection,
        "lsq" => FitMethod::LeastSquares,
        other => {
            return Err(Error::new(
                Class::Fit,
                format!("unknown method '{other}' (projection, lsq)"),
            ));
        }
    };
    let window = match (window, window_strength) {
        ("none", None) => Window::None,
        ("hann", None) => Window::Hann,
        ("lanczos", None) => Window::Lanczos,
        ("sloan", Some(lambda)) => Window::Sloan { lambda },
        ("sloan", None) => {
            return Err(Error::new(
                Class::Fit,
                "window 'sloan' needs window_strength",
            ));
        }
        ("none" | "hann" | "lanczos", Some(_)) => {
            return Err(Error::new(
                Class::Fit,
                "window_strength is for window 'sloan' only",
            ));
        }
        (other, _) => {
            return Err(Error::new(
                Class::Fit,
                format!("unknown window '{other}' (none, hann, lanczos, sloan)"),
            ));
        }
    };
    Ok(sfr_fit::FitOptions {
        method,
        regularization,
        window,
    })
}

/// Samples from Python arrays: dirs (n, 3), values (n,) or (n, channels), weights (n,) or None.
pub fn samples(
    dirs: &Bound<'_, PyAny>,
    values: &Bound<'_, PyAny>,
    weights: Option<&Bound<'_, PyAny>>,
) -> Result<Samples> {
    let d = arrays::f64_array(dirs, "dirs")?;
    if d.ndim() != 2 || d.shape()[1] != 3 {
        return Err(Error::new(
            Class::Array,
            format!("dirs must have shape (n, 3), not {:?}", d.shape()),
        ));
    }
    let ro = d.readonly();
    let view = ro.as_array();
    let n = view.shape()[0];
    let dirs: Vec<[f64; 3]> = (0..n)
        .map(|i| [view[[i, 0]], view[[i, 1]], view[[i, 2]]])
        .collect();
    let (values, channels) = arrays::values(values, n)?;
    let weights = weights.map(|w| arrays::weights(w, n)).transpose()?;
    Ok(Samples::new(dirs, values, channels, weights)?)
}

/// Fits a basis expansion to samples: `dirs` (n, 3), `values` (n,) or (n, channels) with 1 to 4 channels,
/// `weights` (n,) (default 1: for projection, pass quadrature weights or solid angles). Any array-like is
/// converted to float64.
///
/// `method`: "lsq" (weighted least squares, Tikhonov `regularization`) or "projection" (exact for quadrature
/// weights). `window`: "none", "hann", "lanczos" or "sloan" (with `window_strength`), SH only.
/// Raises FitError (too few samples, rank deficient, ...), ArrayError, BasisError, DirectionError.
#[pyfunction]
#[pyo3(signature = (dirs, values, weights=None, *, family="sh", degree=None, method="lsq", regularization=0.0, window="none", window_strength=None))]
#[allow(
    clippy::too_many_arguments,
    reason = "the Python signature's keyword arguments"
)]
pub fn fit(
    py: Python<'_>,
    dirs: &Bound<'_, PyAny>,
    values: &Bound<'_, PyAny>,
    weights: Option<&Bound<'_, PyAny>>,
    family: &str,
    degree: Option<u32>,
    method: &str,
    regularization: f64,
    window: &str,
    window_strength: Option<f64>,
) -> PyResult<PyExpansion> {
    let basis = family_degree(family, degree)?;
    let options = options(method, regularization, window, window_strength)?;
    let samples = samples(dirs, values, weights)?;
    let fitted = py
        .detach(|| sfr_fit::fit(&samples, &basis, &options))
        .map_err(Error::from)?;
    Ok(PyExpansion::new(
        fitted,
        serde_json::json!({ "source": "python samples", "samples": samples.len() }),
    ))
}

/// Fits a basis expansion to an image file (.exr, .hdr, .png) through sfr-io's loader, each pixel weighted by
/// its solid angle. `projection`: "equirect" (the convention of the format: Blender's for EXR, Radiance's
/// otherwise, as `sfr fit`), or "matcap" (a square image of the upper hemisphere). Other arguments as `fit`.
/// Raises ModelError (the file cannot be read), FitError, BasisError.
#[pyfunction]
#[pyo3(signature = (path, family="sh", degree=None, *, projection="equirect", method="lsq", regularization=0.0, window="none", window_strength=None))]
#[allow(
    clippy::too_many_arguments,
    reason = "the Python signature's keyword arguments"
)]
pub fn fit_image(
    py: Python<'_>,
    path: PathBuf,
    family: &str,
    degree: Option<u32>,
    projection: &str,
    method: &str,
    regularization: f64,
    window: &str,
    window_strength: Option<f64>,
) -> PyResult<PyExpansion> {
    let basis = family_degree(family, degree)?;
    let options = options(method, regularization, window, window_strength)?;
    let projection = image_projection(&path, projection)?;
    let fitted = py.detach(|| -> Result<FittedBasis> {
        let image = sfr_io::image::load(&path, projection)?;
        let samples = image.to_samples()?;
        Ok(sfr_fit::fit(&samples, &basis, &options)?)
    })?;
    Ok(PyExpansion::new(
        fitted,
        serde_json::json!({ "path": path.display().to_string() }),
    ))
}

/// Reads an sfr model file of either kind: an `Expansion` (kind "basis") or a `Mixture` (kind "mixture").
/// Raises ModelError.
#[pyfunction]
pub fn load_model(py: Python<'_>, path: PathBuf) -> PyResult<Py<PyAny>> {
    let model = py.detach(|| Model::load(&path)).map_err(Error::from)?;
    Ok(match model {
        Model::Basis(b) => {
            let fitted = b.to_fitted().map_err(Error::from)?;
            Py::new(py, PyExpansion::new(fitted, b.input.clone()))?.into_any()
        }
        Model::Mixture(m) => Py::new(py, PyMixture::new(m.mixture))?.into_any(),
    })
}
