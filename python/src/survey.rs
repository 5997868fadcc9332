//! `sfr.survey` (the survey of `sfr-survey` on an image or a sample array, its rows as a list of dicts),
//! `sfr.error_metrics` and `sfr.ssim` (the metrics of `sfr_fit::metrics`).

use crate::arrays;
use crate::errors::{Class, Error, Result};
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sfr_core::Domain;
use sfr_survey::representation::Representation;
use sfr_survey::scene::Scene;
use sfr_survey::sweep::{SurveyOptions, run};
use std::path::PathBuf;

impl From<sfr_survey::SurveyError> for Error {
    fn from(e: sfr_survey::SurveyError) -> Error {
        Error::new(Class::Fit, e)
    }
}

/// A JSON value as Python objects (dicts, lists, floats, ints, strings, None), through the json module.
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| Error::new(Class::Fit, e))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Runs the survey of sfr (the seed's Figure 2 experiment: every representation over a sweep of sizes, with its
/// RMSE, SSIM on images, stored floats, evaluation time and fit time) on the luminance of an image file
/// (`image=path`, `projection` as `fit_image`) or of samples (`dirs` (n, 3), `values` (n,) or (n, channels),
/// `weights` (n,)). `domain`: "sphere", "hemisphere" or None (the image's own; for samples the hemisphere when
/// every z >= 0). `representations`: names of families, lobe kinds or "sg" (default: all that fit the domain).
/// `quick`: the short sweeps and timing of `sfr survey --quick`. Returns a dict: `input`, `domain`, `samples`,
/// `source`, `quick`, `seed` and `rows`, a list of dicts (the columns of `sfr survey`'s `survey.json`).
/// Raises FitError (a representation that does not fit the domain, an empty scene), ArrayError, ModelError.
#[pyfunction]
#[pyo3(signature = (dirs=None, values=None, weights=None, *, image=None, projection="equirect", domain=None, representations=None, quick=true, seed=0, name=None))]
#[allow(
    clippy::too_many_arguments,
    reason = "the Python signature's keyword arguments"
)]
pub fn survey<'py>(
    py: Python<'py>,
    dirs: Option<&Bound<'py, PyAny>>,
    values: Option<&Bound<'py, PyAny>>,
    weights: Option<&Bound<'py, PyAny>>,
    image: Option<PathBuf>,
    projection: &str,
    domain: Option<&str>,
    representations: Option<Vec<String>>,
    quick: bool,
    seed: u64,
    name: Option<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let domain = match domain {
        None => None,
        Some("sphere") => Some(Domain::Sphere),
        Some("hemisphere") => Some(Domain::UpperHemisphere),
        Some(other) => {
            return Err(Error::new(
                Class::Fit,
                format!("unknown domain '{other}' (sphere, hemisphere)"),
            )
            .into());
        }
    };
    let representations = representations
        .unwrap_or_default()
        .iter()
        .map(|r| r.parse::<Representation>())
        .collect::<core::result::Result<Vec<_>, _>>()
        .map_err(Error::from)?;
    let scene = match (image, dirs, values) {
        (Some(path), None, None) => {
            let projection = crate::expansion::image_projection(&path, projection)?;
            let loaded = py
                .detach(|| sfr_io::image::load(&path, projection))
                .map_err(Error::from)?;
            let label = name.unwrap_or_else(|| {
                path.file_stem()
                    .map_or("image".into(), |s| s.to_string_lossy().into_owned())
            });
            Scene::from_image(
                &label,
                &loaded,
                domain,
                serde_json::json!({ "path": path.display().to_string() }),
            )
            .map_err(Error::from)?
        }
        (None, Some(dirs), Some(values)) => {
            let samples = crate::expansion::samples(dirs, values, weights)?;
            Scene::from_samples(name.as_deref().unwrap_or("samples"), &samples, domain)
                .map_err(Error::from)?
        }
        _ => {
            return Err(Error::new(
                Class::Array,
                "give either image=path or both dirs and values",
            )
            .into());
        }
    };
    let options = SurveyOptions {
        representations,
        quick,
        seed,
        ..SurveyOptions::default()
    };
    let survey = py
        .detach(|| run(&scene, &options, &|_| {}))
        .map_err(Error::from)?;
    to_python(py, &survey)
}

/// A `(n,)` or `(n, channels)` float64 array's values and channel count.
fn per_sample(obj: &Bound<'_, PyAny>, what: &str) -> Result<(Vec<f64>, usize, usize)> {
    let a = arrays::f64_array(obj, what)?;
    let (n, c) = match *a.shape() {
        [n] => (n, 1),
        [n, c] if c > 0 => (n, c),
        ref s => {
            return Err(Error::new(
                Class::Array,
                format!("{what} must have shape (n,) or (n, channels), not {s:?}"),
            ));
        }
    };
    let values = a
        .readonly()
        .as_array()
        .iter()
        .copied()
        .collect::<Vec<f64>>();
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::new(
            Class::Array,
            format!("{what} has a non-finite value at sample {}", i / c),
        ));
    }
    Ok((values, n, c))
}

/// Weighted error metrics of `reconstruction` against `reference`, both (n,) or (n, channels) of one shape,
/// over the samples with positive weight (`weights` (n,), default 1): `rmse` (weighted over every channel),
/// `relative_rmse` (rmse / weighted RMS of the reference; 0 or inf when that is 0) and `max_error`, as a dict.
/// Raises ArrayError (shapes, non-finite values, negative weights).
#[pyfunction]
#[pyo3(signature = (reference, reconstruction, weights=None))]
pub fn error_metrics<'py>(
    py: Python<'py>,
    reference: &Bound<'py, PyAny>,
    reconstruction: &Bound<'py, PyAny>,
    weights: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (a, n, c) = per_sample(reference, "reference")?;
    let (b, nb, cb) = per_sample(reconstruction, "reconstruction")?;
    if (n, c) != (nb, cb) {
        return Err(Error::new(
            Class::Array,
            format!("reference is ({n}, {c}) but reconstruction is ({nb}, {cb})"),
        )
        .into());
    }
    let w = match weights {
        Some(w) => arrays::weights(w, n)?,
        None => vec![1.0; n],
    };
    if let Some(i) = w.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
        return Err(Error::new(
            Class::Array,
            format!("weight {i} is {}; weights must be finite and >= 0", w[i]),
        )
        .into());
    }
    let m = sfr_fit::metrics::error_metrics(&a, &b, c, &w);
    let d = PyDict::new(py);
    d.set_item("rmse", m.rmse)?;
    d.set_item("relative_rmse", m.relative_rmse)?;
    d.set_item("max_error", m.max_error)?;
    Ok(d)
}

/// Mean SSIM (Wang et al. 2004; 11x11 Gaussian window, sigma 1.5, values in [0, 1]) of two single-channel images
/// `a` and `b` of shape (height, width), over the pixels whose window lies inside the image and, if given, whose
/// `mask` (a boolean array of the same shape) is true. None when no pixel qualifies (an image under 11 pixels
/// on a side) or a window holds a non-finite value. Raises ArrayError (shapes).
#[pyfunction]
#[pyo3(signature = (a, b, mask=None))]
pub fn ssim(
    py: Python<'_>,
    a: &Bound<'_, PyAny>,
    b: &Bound<'_, PyAny>,
    mask: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<f64>> {
    let image = |obj: &Bound<'_, PyAny>, what: &str| -> Result<(Vec<f64>, usize, usize)> {
        let arr = arrays::f64_array(obj, what)?;
        match *arr.shape() {
            [h, w] => Ok((arr.readonly().as_array().iter().copied().collect(), h, w)),
            ref s => Err(Error::new(
                Class::Array,
                format!("{what} must have shape (height, width), not {s:?}"),
            )),
        }
    };
    let (a, h, w) = image(a, "a")?;
    let (b, hb, wb) = image(b, "b")?;
    if (h, w) != (hb, wb) {
        return Err(Error::new(
            Class::Array,
            format!("a is ({h}, {w}) but b is ({hb}, {wb})"),
        )
        .into());
    }
    let mask = match mask {
        None => vec![true; h * w],
        Some(m) => {
            let (m, hm, wm) = image(m, "mask")?;
            if (hm, wm) != (h, w) {
                return Err(Error::new(
                    Class::Array,
                    format!("mask is ({hm}, {wm}) but the images are ({h}, {w})"),
                )
                .into());
            }
            m.into_iter().map(|v| v != 0.0).collect()
        }
    };
    Ok(py.detach(|| sfr_fit::metrics::ssim(&a, &b, w, h, &mask)))
}
