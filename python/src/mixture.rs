//! `sfr.Mixture` (a mixture of lobes of one kind) and `sfr.fit_mixture` (EM, sfr-em).

use crate::arrays::{self, Dirs, Float};
use crate::errors::{Class, Error, Result};
use crate::expansion::samples;
use numpy::ndarray::ArrayView2;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::Mixture;
use sfr_core::unit_direction;
use sfr_em::{Components, EmEvent, EmOptions};
use std::path::PathBuf;

/// `Mixture.sample`'s result: directions (n, 3) and their densities (n,).
type Drawn<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// A mixture `value(d) = scale · Σ_i w_i p_i(d)` of lobes of one kind (docs/LOBES.md).
///
/// `Mixture(kind, weights, axes, sharpness, scale=1.0)`: kind one of cosine, cosine-aniso, beckmann,
/// beckmann-aniso, vmf, gaussian-a; weights (k,) summing to 1; axes (k, 3) (normalized here); sharpness (k,)
/// or (k, 2) (the second column for the anisotropic kinds). Frames are built from the axes (Duff et al.).
#[pyclass(name = "Mixture", module = "sfr", frozen)]
pub struct PyMixture {
    mixture: Mixture,
}

impl PyMixture {
    pub(crate) fn new(mixture: Mixture) -> PyMixture {
        PyMixture { mixture }
    }
}

/// Unit directions (any nonzero finite vector, normalized; no domain rule: a lobe is 0 outside its own).
fn unit_rows<T: Float>(view: &ArrayView2<'_, T>) -> Result<Vec<[f64; 3]>> {
    arrays::checked_rows(view, unit_direction)
}

fn per_direction<'py>(
    py: Python<'py>,
    dirs: &Bound<'py, PyAny>,
    f: impl Fn(&[f64; 3]) -> f64 + Send + Sync,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let rows = match arrays::dirs(dirs, "dirs")? {
        Dirs::F64(a) => {
            let v = a.as_array();
            py.detach(|| unit_rows(&v))?
        }
        Dirs::F32(a) => {
            let v = a.as_array();
            py.detach(|| unit_rows(&v))?
        }
    };
    let out: Vec<f64> = py.detach(|| rows.iter().map(&f).collect());
    Ok(PyArray1::from_vec(py, out))
}

#[pymethods]
impl PyMixture {
    #[new]
    #[pyo3(signature = (kind, weights, axes, sharpness, scale=1.0))]
    fn py_new(
        kind: &str,
        weights: &Bound<'_, PyAny>,
        axes: &Bound<'_, PyAny>,
        sharpness: &Bound<'_, PyAny>,
        scale: f64,
    ) -> PyResult<PyMixture> {
        let kind: LobeKind = kind.parse().map_err(Error::from)?;
        let w = arrays::f64_array(weights, "weights")?;
        let weights: Vec<f64> = w.readonly().as_array().iter().copied().collect();
        let k = weights.len();
        let a = arrays::f64_array(axes, "axes")?;
        let a = a.readonly();
        let a = a.as_array();
        if a.shape() != [k, 3] {
            return Err(Error::new(
                Class::Array,
                format!("axes must have shape ({k}, 3), not {:?}", a.shape()),
            )
            .into());
        }
        let s = arrays::f64_array(sharpness, "sharpness")?;
        let s = s.readonly();
        let s = s.as_array();
        let sharp: Vec<[f64; 2]> = match *s.shape() {
            [n] if n == k => s.iter().map(|&v| [v, v]).collect(),
            [n, 2] if n == k => (0..k).map(|i| [s[[i, 0]], s[[i, 1]]]).collect(),
            ref other => {
                return Err(Error::new(
                    Class::Array,
                    format!("sharpness must have shape ({k},) or ({k}, 2), not {other:?}"),
                )
                .into());
            }
        };
        let mut lobes = Vec::with_capacity(k);
        for i in 0..k {
            let axis = unit_direction([a[[i, 0]], a[[i, 1]], a[[i, 2]]])
                .map_err(|e| Error::new(Class::Mixture, format!("axis {i}: {e}")))?;
            let lobe = Lobe::new(kind, Frame::from_axis(axis), sharp[i])
                .map_err(|e| Error::new(Class::Mixture, format!("component {i}: {e}")))?;
            lobes.push(lobe);
        }
        let mixture =
            Mixture::new(kind, weights, lobes, scale).map_err(|e| Error::new(Class::Mixture, e))?;
        Ok(PyMixture { mixture })
    }

    /// Number of components.
    fn __len__(&self) -> usize {
        self.mixture.len()
    }

    /// The lobe kind's name.
    #[getter]
    fn kind(&self) -> &'static str {
        self.mixture.kind.name()
    }

    /// The component weights (k,), summing to 1.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.mixture.weights)
    }

    /// The lobe axes (k, 3).
    #[getter]
    fn axes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self
            .mixture
            .lobes
            .iter()
            .map(|l| l.frame.axis.to_vec())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows).map_err(|e| Error::new(Class::Array, e))?)
    }

    /// The sharpness parameters (k, 2); both columns equal for the isotropic kinds.
    #[getter]
    fn sharpness<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self
            .mixture
            .lobes
            .iter()
            .map(|l| l.sharpness.to_vec())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows).map_err(|e| Error::new(Class::Array, e))?)
    }

    /// The total mass: the integral of `value`.
    #[getter]
    fn scale(&self) -> f64 {
        self.mixture.scale
    }

    /// Number of colour channels (1 for a scalar mixture).
    #[getter]
    fn channels(&self) -> usize {
        self.mixture.channels()
    }

    /// The density Σ w_i p_i(d) per unit solid angle at every direction: dirs (n, 3) float32 or float64
    /// (normalized; zero or non-finite raises DirectionError); returns float64 (n,). 0 outside the lobes'
    /// domain (below the horizon of hemispherical lobes).
    fn pdf<'py>(
        &self,
        py: Python<'py>,
        dirs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let prepared = self.mixture.prepared();
        per_direction(py, dirs, |d| prepared.pdf_unit(*d))
    }

    /// `scale · pdf(d)`, the represented function, float64 (n,).
    fn value<'py>(
        &self,
        py: Python<'py>,
        dirs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let prepared = self.mixture.prepared();
        per_direction(py, dirs, |d| prepared.value_unit(*d))
    }

    /// The colour of the represented function, float64 (n, channels) (for a scalar mixture, `value` as (n, 1)).
    fn value_channels<'py>(
        &self,
        py: Python<'py>,
        dirs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows = match arrays::dirs(dirs, "dirs")? {
            Dirs::F64(a) => unit_rows(&a.as_array())?,
            Dirs::F32(a) => unit_rows(&a.as_array())?,
        };
        let c = self.mixture.channels();
        let out = py.detach(|| {
            let mut out = vec![0.0; rows.len() * c];
            for (d, o) in rows.iter().zip(out.chunks_exact_mut(c)) {
                self.mixture.value_channels(*d, o);
            }
            out
        });
        let rows: Vec<Vec<f64>> = out.chunks_exact(c).map(<[f64]>::to_vec).collect();
        if rows.is_empty() {
            return Ok(PyArray2::zeros(py, [0, c], false));
        }
        Ok(PyArray2::from_vec2(py, &rows).map_err(|e| Error::new(Class::Array, e))?)
    }

    /// `n` directions drawn from the mixture and their densities: (dirs (n, 3), pdf (n,)), float64.
    /// Deterministic: the same seed gives the same samples, bit for bit as `sfr sample --seed` (SplitMix64,
    /// three uniforms per sample).
    #[pyo3(signature = (n, seed=0))]
    fn sample<'py>(&self, py: Python<'py>, n: usize, seed: u64) -> PyResult<Drawn<'py>> {
        let (dirs, pdf) = py.detach(|| {
            let mut rng = sfr_core::rng::SplitMix64::new(seed);
            let mut dirs = Vec::with_capacity(n * 3);
            let mut pdf = Vec::with_capacity(n);
            for _ in 0..n {
                let u = [rng.uniform(), rng.uniform(), rng.uniform()];
                let (d, p) = self.mixture.sample(u);
                dirs.extend_from_slice(&d);
                pdf.push(p);
            }
            (dirs, pdf)
        });
        let dirs = PyArray1::from_vec(py, dirs).reshape([n, 3])?;
        Ok((dirs, PyArray1::from_vec(py, pdf)))
    }

    /// Writes the sfr model file of the mixture (the format of `sfr em --out`).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        sfr_io::mixture::save(&self.mixture, &path).map_err(Error::from)?;
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!(
            "Mixture('{}', components={}, scale={})",
            self.mixture.kind.name(),
            self.mixture.len(),
            self.mixture.scale
        )
    }
}

/// A JSON value as the Python object `json.loads` would give.
fn py_of_json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(py_of_json(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, py_of_json(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// One EM event as a dict: its serde form (`kind`, the variant's name in snake case, and its fields; a move
/// as a dict whose `move` is `split` or `merge`) and `message` (its Display).
fn event_dict<'py>(py: Python<'py>, event: &EmEvent) -> PyResult<Bound<'py, PyDict>> {
    let value = serde_json::to_value(event)
        .map_err(|e| Error::new(Class::Fit, format!("cannot convert an EM event: {e}")))?;
    let d = py_of_json(py, &value)?.cast_into::<PyDict>()?;
    d.set_item("message", event.to_string())?;
    Ok(d)
}

/// Fits a mixture of `kind` lobes to samples by EM (sfr-em's `fit_mixture`): `dirs` (n, 3), `values` (n,)
/// (non-negative: the function, or 1 for a density of the directions), `weights` (n,) or None (1).
/// `components`: an int, or "auto" (BIC-driven splits and merges up to `max_components`). Deterministic for a
/// seed. Returns (Mixture, result) with result a dict: log_likelihood, bic, n_eff, iterations, converged,
/// history (log-likelihood per iteration), events (list of dicts: kind, message and the event's fields).
/// Raises FitError (negative values, zero total weight, bad options), MixtureError (unknown kind), ArrayError.
#[pyfunction]
#[pyo3(signature = (dirs, values, weights=None, *, kind="vmf", components=None, seed=0, max_components=8, max_iterations=500, tolerance=1e-7))]
#[allow(
    clippy::too_many_arguments,
    reason = "the Python signature's keyword arguments"
)]
pub fn fit_mixture<'py>(
    py: Python<'py>,
    dirs: &Bound<'py, PyAny>,
    values: &Bound<'py, PyAny>,
    weights: Option<&Bound<'py, PyAny>>,
    kind: &str,
    components: Option<&Bound<'py, PyAny>>,
    seed: u64,
    max_components: usize,
    max_iterations: usize,
    tolerance: f64,
) -> PyResult<(PyMixture, Bound<'py, PyDict>)> {
    let kind: LobeKind = kind.parse().map_err(Error::from)?;
    let components = match components {
        None => Components::Auto {
            max: max_components,
        },
        Some(c) => {
            if let Ok(s) = c.extract::<String>() {
                if s == "auto" {
                    Components::Auto {
                        max: max_components,
                    }
                } else {
                    return Err(Error::new(
                        Class::Fit,
                        format!("components must be an int or 'auto', not '{s}'"),
                    )
                    .into());
                }
            } else {
                Components::Fixed(c.extract::<usize>().map_err(|_| {
                    Error::new(Class::Fit, "components must be a positive int or 'auto'")
                })?)
            }
        }
    };
    let samples = samples(dirs, values, weights)?;
    let options = EmOptions {
        components,
        max_iterations,
        tolerance,
        seed,
        ..EmOptions::default()
    };
    let result = py
        .detach(|| sfr_em::fit_mixture(&samples, kind, &options))
        .map_err(Error::from)?;
    let d = PyDict::new(py);
    d.set_item("log_likelihood", result.log_likelihood)?;
    d.set_item("bic", result.bic)?;
    d.set_item("n_eff", result.n_eff)?;
    d.set_item("iterations", result.iterations)?;
    d.set_item("converged", result.converged)?;
    d.set_item("history", result.history.clone())?;
    d.set_item("stopped_at_cap", result.stopped_at_cap)?;
    let events = PyList::empty(py);
    for e in &result.events {
        events.append(event_dict(py, e)?)?;
    }
    d.set_item("events", events)?;
    Ok((PyMixture::new(result.mixture), d))
}
