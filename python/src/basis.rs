//! `sfr.Basis`: a family at a degree, evaluated at many directions by the batched kernels.

use crate::arrays::{self, Dirs, Float};
use crate::errors::{Class, Error, Result};
use numpy::ndarray::ArrayView2;
use numpy::{PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use sfr_core::batch::{BLOCK, UnitDirs};
use sfr_core::gradient::{Gradient, GradientBlocks};
use sfr_core::{Basis, BasisBlocks, Family, direction_in_domain};

/// Directions per batched call: the structure-of-arrays copy and the blocks of values stay in cache.
const CHUNK: usize = 64 * BLOCK;

/// Directions per batched gradient call: a quarter of `CHUNK`, so that the blocks (four rows per function)
/// take as much memory as `Basis.eval`'s.
const GRADIENT_CHUNK: usize = CHUNK / 4;

/// The structure-of-arrays copy of one chunk of directions.
struct Soa<T> {
    x: Vec<T>,
    y: Vec<T>,
    z: Vec<T>,
}

impl<T: Float> Soa<T> {
    fn with_capacity(n: usize) -> Soa<T> {
        Soa {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            z: Vec::with_capacity(n),
        }
    }

    /// Rows `start..end` of `view`, normalized and checked by the rule of `Basis::eval`
    /// (`direction_in_domain`) in `f64` and rounded to `T`; an error names the first bad row.
    fn load(
        &mut self,
        family: Family,
        view: &ArrayView2<'_, T>,
        start: usize,
        end: usize,
    ) -> Result<UnitDirs<'_, T>> {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        for i in start..end {
            let u = direction_in_domain(family, arrays::row(view, i)).map_err(|e| {
                let e = Error::from(e);
                Error::new(e.class, format!("direction {i}: {}", e.message))
            })?;
            self.x.push(T::from_f64(u[0]));
            self.y.push(T::from_f64(u[1]));
            self.z.push(T::from_f64(u[2]));
        }
        Ok(UnitDirs::new(&self.x, &self.y, &self.z)?)
    }
}

/// `Basis.eval`'s work, without the GIL: directions normalized and checked by the rule of `Basis::eval`
/// (`direction_in_domain`) in `f64`, rounded to `T`, evaluated `CHUNK` at a time by `Basis::eval_batch`, and
/// written into `out` (`n × len`, row-major).
pub fn eval_into<T: Float>(basis: &Basis, view: &ArrayView2<'_, T>, out: &mut [T]) -> Result<()> {
    let (n, len, family) = (view.nrows(), basis.len(), basis.family());
    debug_assert_eq!(out.len(), n * len);
    let mut soa = Soa::with_capacity(CHUNK);
    let mut blocks = BasisBlocks::new();
    for start in (0..n).step_by(CHUNK) {
        let end = (start + CHUNK).min(n);
        let dirs = soa.load(family, view, start, end)?;
        basis.eval_batch(&dirs, &mut blocks)?;
        let chunk = &mut out[start * len..end * len];
        for (b, block) in blocks.rows().chunks_exact(len).enumerate() {
            for lane in 0..BLOCK {
                let i = b * BLOCK + lane;
                let Some(o) = chunk.get_mut(i * len..(i + 1) * len) else {
                    break;
                };
                for (o, row) in o.iter_mut().zip(block) {
                    *o = row.0[lane];
                }
            }
        }
    }
    Ok(())
}

fn eval_array<'py, T: Float>(
    py: Python<'py>,
    basis: &Basis,
    dirs: numpy::PyReadonlyArray2<'py, T>,
) -> Result<Bound<'py, PyArray2<T>>> {
    let view = dirs.as_array();
    let out = PyArray2::<T>::zeros(py, [view.nrows(), basis.len()], false);
    {
        let mut rw = out.readwrite();
        let slice = rw.as_slice_mut().map_err(|e| Error::new(Class::Array, e))?;
        py.detach(|| eval_into(basis, &view, slice))?;
    }
    Ok(out)
}

/// `Basis.gradient`'s work, without the GIL: the directions of `eval_into`, evaluated `GRADIENT_CHUNK` at a
/// time by `Gradient::eval_batch`, the values written into `values` (`n × len`) and the surface gradients
/// into `gradients` (`n × len × 3`), both row-major.
pub fn gradient_into<T: Float>(
    gradient: &Gradient,
    view: &ArrayView2<'_, T>,
    values: &mut [T],
    gradients: &mut [T],
) -> Result<()> {
    let (n, len, family) = (view.nrows(), gradient.len(), gradient.family());
    debug_assert_eq!(values.len(), n * len);
    debug_assert_eq!(gradients.len(), 3 * n * len);
    let mut soa = Soa::with_capacity(GRADIENT_CHUNK);
    let mut out = GradientBlocks::new();
    for start in (0..n).step_by(GRADIENT_CHUNK) {
        let end = (start + GRADIENT_CHUNK).min(n);
        let dirs = soa.load(family, view, start, end)?;
        gradient.eval_batch(&dirs, &mut out)?;
        let values = &mut values[start * len..end * len];
        let gradients = &mut gradients[3 * start * len..3 * end * len];
        // block b: 4 len rows, function k's value in row 4k and its gradient in rows 4k + 1 ..= 4k + 3
        for (b, block) in out.blocks().rows().chunks_exact(4 * len).enumerate() {
            for lane in 0..BLOCK {
                let i = b * BLOCK + lane;
                let (Some(v), Some(g)) = (
                    values.get_mut(i * len..(i + 1) * len),
                    gradients.get_mut(3 * i * len..3 * (i + 1) * len),
                ) else {
                    break;
                };
                for ((v, g), rows) in v
                    .iter_mut()
                    .zip(g.chunks_exact_mut(3))
                    .zip(block.chunks_exact(4))
                {
                    *v = rows[0].0[lane];
                    g[0] = rows[1].0[lane];
                    g[1] = rows[2].0[lane];
                    g[2] = rows[3].0[lane];
                }
            }
        }
    }
    Ok(())
}

/// `Basis.gradient`'s result: values `(n, len)` and gradients `(n, len, 3)`.
type ValuesGradients<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>);

fn gradient_arrays<'py, T: Float>(
    py: Python<'py>,
    gradient: &Gradient,
    dirs: numpy::PyReadonlyArray2<'py, T>,
) -> Result<ValuesGradients<'py>> {
    let view = dirs.as_array();
    let (n, len) = (view.nrows(), gradient.len());
    let values = PyArray2::<T>::zeros(py, [n, len], false);
    let gradients = PyArray3::<T>::zeros(py, [n, len, 3], false);
    {
        let mut v = values.readwrite();
        let mut g = gradients.readwrite();
        let v = v.as_slice_mut().map_err(|e| Error::new(Class::Array, e))?;
        let g = g.as_slice_mut().map_err(|e| Error::new(Class::Array, e))?;
        py.detach(|| gradient_into(gradient, &view, v, g))?;
    }
    Ok((values.into_any(), gradients.into_any()))
}

/// A parsed family name and its degree (the fixed degree of `h4`/`h6` when none is given).
pub fn family_degree(family: &str, degree: Option<u32>) -> Result<Basis> {
    let family: Family = family.parse()?;
    let degree = degree.or(family.fixed_degree()).ok_or_else(|| {
        Error::new(
            Class::Basis,
            format!("a degree is required for '{}'", family.name()),
        )
    })?;
    Ok(Basis::new(family, degree)?)
}

/// A basis family at a degree: `Basis("sh", 3)`.
///
/// Families: sh, hsh, hbasis, h4, h6, zernike, makhotkin, makhotkin-orthogonal, makhotkin-modified
/// (docs/BASES.md: definitions, normalization, signs, index order). `h4` and `h6` have one degree (1 and 2),
/// the default for them. Degrees up to 10 run generated straight-line code; above, runtime recurrences.
#[pyclass(name = "Basis", module = "sfr", frozen)]
pub struct PyBasis {
    pub(crate) basis: Basis,
}

#[pymethods]
impl PyBasis {
    #[new]
    #[pyo3(signature = (family, degree=None))]
    fn new(family: &str, degree: Option<u32>) -> PyResult<PyBasis> {
        Ok(PyBasis {
            basis: family_degree(family, degree)?,
        })
    }

    /// Number of functions.
    fn __len__(&self) -> usize {
        self.basis.len()
    }

    /// The family's name, as `Basis` accepts it.
    #[getter]
    fn family(&self) -> &'static str {
        self.basis.name()
    }

    /// The highest degree l.
    #[getter]
    fn degree(&self) -> u32 {
        self.basis.degree()
    }

    /// `"sphere"` or `"hemisphere"` (the upper one, z >= 0).
    #[getter]
    fn domain(&self) -> &'static str {
        self.basis.domain().name()
    }

    /// Whether generated straight-line code evaluates it (degree <= GENERATED_MAX_DEGREE).
    #[getter]
    fn is_generated(&self) -> bool {
        self.basis.is_generated()
    }

    /// The instruction set of the batched kernels (detected once): "avx512", "avx2+fma", "sse2" or "portable".
    #[getter]
    fn batch_level(&self) -> String {
        self.basis.batch_level().name().to_owned()
    }

    /// The (l, m) of every function, in index order.
    fn indices(&self) -> Vec<(u32, i32)> {
        self.basis.indices().collect()
    }

    /// The index of function (l, m), or None.
    fn index_of(&self, l: u32, m: i32) -> Option<usize> {
        self.basis.index_of(l, m)
    }

    /// Every function at every direction: `dirs` is a numpy array of shape (n, 3), float32 or float64
    /// (any strides, read in place); returns an (n, len) array of the same dtype.
    ///
    /// Each direction is checked and normalized as sfr's `Basis::eval` does: any finite nonzero vector is
    /// accepted and normalized (in float64, then rounded to the array's dtype); for a hemispherical family a
    /// direction more than 1e-12 below the horizon raises DirectionError, one closer is clamped onto it.
    /// The batched SIMD kernels evaluate, without the GIL.
    ///
    /// Raises ArrayError (shape, dtype), DirectionError (zero, NaN, infinite, below the horizon; the message
    /// names the first bad row).
    fn eval<'py>(&self, py: Python<'py>, dirs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        Ok(match arrays::dirs(dirs, "dirs")? {
            Dirs::F64(a) => eval_array(py, &self.basis, a)?.into_any(),
            Dirs::F32(a) => eval_array(py, &self.basis, a)?.into_any(),
        })
    }

    /// Every function and its surface gradient at every direction: `dirs` as for `eval`; returns
    /// `(values, gradients)`, arrays of shape (n, len) and (n, len, 3) of the dtype of `dirs`.
    ///
    /// `gradients[i, k]` is the surface gradient of function k at the unit direction `dirs[i] / |dirs[i]|`:
    /// the tangent vector whose dot product with a unit tangent t is the derivative of the function along the
    /// great circle towards t: the gradient of `f(d / |d|)` at the unit direction (at a non-unit `d` that
    /// gradient is this one divided by `|d|`), sphericart's gradient of its normalized harmonics (whose SH
    /// are sfr's times (-1)^m, in the same order). The values are the gradient code's, equal to `eval`'s to
    /// rounding. Generated code for degrees up to 10, evaluated by the batched SIMD kernels without the GIL
    /// (one thread; docs/GRADIENTS.md).
    ///
    /// Raises BasisError (no gradient code: degree above 10), ArrayError (shape, dtype), DirectionError
    /// (zero, NaN, infinite, below the horizon; the message names the first bad row).
    fn gradient<'py>(
        &self,
        py: Python<'py>,
        dirs: &Bound<'py, PyAny>,
    ) -> PyResult<ValuesGradients<'py>> {
        let gradient = self.basis.gradient().map_err(Error::from)?;
        Ok(match arrays::dirs(dirs, "dirs")? {
            Dirs::F64(a) => gradient_arrays(py, &gradient, a)?,
            Dirs::F32(a) => gradient_arrays(py, &gradient, a)?,
        })
    }

    fn __repr__(&self) -> String {
        format!("Basis('{}', {})", self.basis.name(), self.basis.degree())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyBasis>().is_ok_and(|o| {
            let o = o.get();
            o.basis.family() == self.basis.family() && o.basis.degree() == self.basis.degree()
        })
    }

    fn __hash__(&self) -> u64 {
        (u64::from(self.basis.degree()) << 8) ^ self.basis.family() as u64
    }
}
