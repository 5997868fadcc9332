//! Many probes in one call: `fit_probes` (an array of probes on one direction set) and `fit_images` (image files,
//! grouped by direction set), on `sfr_fit::ProbeFitter`: the basis is evaluated and the fit factored once per
//! direction set, then every probe costs one matrix product (or one separable projection).

use crate::arrays;
use crate::basis::family_degree;
use crate::errors::{Class, Error, Result};
use crate::expansion::{PyExpansion, image_projection, options};
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use sfr_core::Samples;
use sfr_fit::{ProbeError, ProbeFitter, ProbeFitters};
use std::path::PathBuf;

impl From<ProbeError> for Error {
    fn from(e: ProbeError) -> Error {
        match e {
            ProbeError::Overflow { .. } => Error::new(Class::Fit, e),
            e => Error::new(Class::Array, e),
        }
    }
}

/// The fit of one basis on one direction set, ready for any number of probes sampled there: built once (the basis
/// evaluated at every direction, the least-squares system factored), then `fit` costs one matrix product per
/// batch of probes. `dirs` (n, 3), `weights` (n,) (default 1); other arguments as `fit`. Raises FitError (too
/// few samples, rank deficient, ...), ArrayError, BasisError, DirectionError.
#[pyclass(name = "ProbeFitter", module = "sfr", frozen)]
pub struct PyProbeFitter {
    fitter: ProbeFitter,
}

#[pymethods]
impl PyProbeFitter {
    #[new]
    #[pyo3(signature = (dirs, weights=None, *, family="sh", degree=None, method="lsq", regularization=0.0, window="none", window_strength=None))]
    #[allow(
        clippy::too_many_arguments,
        reason = "the Python signature's keyword arguments"
    )]
    fn new(
        py: Python<'_>,
        dirs: &Bound<'_, PyAny>,
        weights: Option<&Bound<'_, PyAny>>,
        family: &str,
        degree: Option<u32>,
        method: &str,
        regularization: f64,
        window: &str,
        window_strength: Option<f64>,
    ) -> PyResult<PyProbeFitter> {
        let basis = family_degree(family, degree)?;
        let options = options(method, regularization, window, window_strength)?;
        let d = arrays::f64_array(dirs, "dirs")?;
        let n = match *d.shape() {
            [n, 3] => n,
            ref s => {
                return Err(Error::new(
                    Class::Array,
                    format!("dirs must have shape (n, 3), not {s:?}"),
                )
                .into());
            }
        };
        // the direction set as samples: its values are not used
        let zeros = numpy::PyArray1::<f64>::zeros(py, n, false);
        let grid = crate::expansion::samples(dirs, &zeros, weights)?;
        let fitter = py
            .detach(|| ProbeFitter::new(&grid, &basis, &options))
            .map_err(Error::from)?;
        Ok(PyProbeFitter { fitter })
    }

    /// Directions per probe.
    #[getter]
    fn samples(&self) -> usize {
        self.fitter.samples()
    }

    /// Directions that count (positive weight, in the family's domain).
    #[getter]
    fn samples_used(&self) -> usize {
        self.fitter.samples_used()
    }

    /// The basis fitted.
    #[getter]
    fn basis(&self) -> crate::basis::PyBasis {
        crate::basis::PyBasis {
            basis: self.fitter.basis().clone(),
        }
    }

    /// Fits every probe: `values` (n_probes, n) or (n_probes, n, channels), 1 to 4 channels, in the order of
    /// the directions; any array-like is converted to float64 (a C-contiguous float64 array is read in place).
    /// Returns one `Expansion` per probe, equal to `fit` of that probe alone up to rounding. Runs in parallel
    /// with the GIL released. Raises ArrayError (shape, non-finite values), FitError (overflow).
    fn fit(&self, py: Python<'_>, values: &Bound<'_, PyAny>) -> PyResult<Vec<PyExpansion>> {
        let n = self.fitter.samples();
        let v = arrays::f64_array(values, "values")?;
        let channels = match *v.shape() {
            [_, m] if m == n => 1,
            [_, m, c] if m == n => c,
            ref s => {
                return Err(Error::new(
                    Class::Array,
                    format!(
                        "values must have shape (n_probes, {n}) or (n_probes, {n}, channels) for {n} directions, not {s:?}"
                    ),
                )
                .into());
            }
        };
        let ro = v.readonly();
        let flat = ro
            .as_slice()
            .map_err(|e| Error::new(Class::Array, format!("values cannot be read: {e}")))?;
        let fitted = py
            .detach(|| self.fitter.fit(flat, channels))
            .map_err(Error::from)?;
        Ok(fitted
            .into_iter()
            .enumerate()
            .map(|(probe, f)| {
                PyExpansion::new(
                    f,
                    serde_json::json!({ "source": "python probes", "probe": probe, "samples": n }),
                )
            })
            .collect())
    }

    fn __repr__(&self) -> String {
        let b = self.fitter.basis();
        format!(
            "ProbeFitter('{}', {}, samples={}, method='{}')",
            b.name(),
            b.degree(),
            self.fitter.samples(),
            self.fitter.options().method.name()
        )
    }
}

/// Fits a basis expansion to each of many probes sampled at the same directions: `dirs` (n, 3), `values`
/// (n_probes, n) or (n_probes, n, channels) with 1 to 4 channels, `weights` (n,) (default 1). One call of
/// `ProbeFitter(dirs, weights, ...).fit(values)`: the basis is evaluated and the fit factored once for all
/// probes. Returns one `Expansion` per probe, in order, equal to `fit` of that probe alone up to rounding. Other
/// arguments as `fit`. Raises ArrayError (shapes, non-finite values), FitError, BasisError, DirectionError.
#[pyfunction]
#[pyo3(signature = (dirs, values, weights=None, *, family="sh", degree=None, method="lsq", regularization=0.0, window="none", window_strength=None))]
#[allow(
    clippy::too_many_arguments,
    reason = "the Python signature's keyword arguments"
)]
pub fn fit_probes(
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
) -> PyResult<Vec<PyExpansion>> {
    PyProbeFitter::new(
        py,
        dirs,
        weights,
        family,
        degree,
        method,
        regularization,
        window,
        window_strength,
    )?
    .fit(py, values)
}

/// Fits a basis expansion to each of many image files (.exr, .hdr, .png), as `fit_image` does one: images of
/// one size and projection share one factored fit. Returns one `Expansion` per path, in order. Raises ModelError
/// (a file cannot be read; the message names it), FitError, BasisError.
#[pyfunction]
#[pyo3(signature = (paths, family="sh", degree=None, *, projection="equirect", method="lsq", regularization=0.0, window="none", window_strength=None))]
#[allow(
    clippy::too_many_arguments,
    reason = "the Python signature's keyword arguments"
)]
pub fn fit_images(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    family: &str,
    degree: Option<u32>,
    projection: &str,
    method: &str,
    regularization: f64,
    window: &str,
    window_strength: Option<f64>,
) -> PyResult<Vec<PyExpansion>> {
    let basis = family_degree(family, degree)?;
    let options = options(method, regularization, window, window_strength)?;
    let fitted = py.detach(|| -> Result<Vec<sfr_fit::FittedBasis>> {
        let samples = paths
            .iter()
            .map(|path| -> Result<Samples> {
                let named =
                    |e: Error| Error::new(e.class, format!("{}: {}", path.display(), e.message));
                let image = sfr_io::image::load(path, image_projection(path, projection)?)
                    .map_err(|e| named(e.into()))?;
                image.to_samples().map_err(|e| named(e.into()))
            })
            .collect::<Result<Vec<_>>>()?;
        let sets: Vec<&Samples> = samples.iter().collect();
        ProbeFitters::new(basis, options).fit(&sets).map_err(|e| {
            let error: Error = e.error.into();
            Error::new(
                error.class,
                format!("{}: {}", paths[e.index].display(), error.message),
            )
        })
    })?;
    Ok(fitted
        .into_iter()
        .zip(&paths)
        .map(|(f, path)| {
            PyExpansion::new(f, serde_json::json!({ "path": path.display().to_string() }))
        })
        .collect())
}
