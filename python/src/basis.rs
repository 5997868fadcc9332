//! `sfr.Basis`: a family at a degree, evaluated at many directions by the batched kernels.

use crate::arrays::{self, Dirs, Float};
use crate::errors::{Class, Error, Result};
use numpy::ndarray::ArrayView2;
use numpy::{PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use sfr_core::batch::{BLOCK, UnitDirs};
use sfr_core::{Basis, BasisBlocks, Family, direction_in_domain};

/// Directions per batched call: the structure-of-arrays copy and the blocks of values stay in cache.
const CHUNK: usize = 64 * BLOCK;

/// `Basis.eval`'s work, without the GIL: directions normalized and checked by the rule of `Basis::eval`
/// (`direction_in_domain`) in `f64`, rounded to `T`, evaluated `CHUNK` at a time by `Basis::eval_batch`, and
/// written into `out` (`n × len`, row-major).
pub fn eval_into<T: Float>(basis: &Basis, view: &ArrayView2<'_, T>, out: &mut [T]) -> Result<()> {
    let (n, len, family) = (view.nrows(), basis.len(), basis.family());
    debug_assert_eq!(out.len(), n * len);
    let (mut x, mut y, mut z) = (
        Vec::with_capacity(CHUNK),
        Vec::with_capacity(CHUNK),
        Vec::with_capacity(CHUNK),
    );
    let mut blocks = BasisBlocks::new();
    for start in (0..n).step_by(CHUNK) {
        let end = (start + CHUNK).min(n);
        x.clear();
        y.clear();
        z.clear();
        for i in start..end {
            let u = direction_in_domain(family, arrays::row(view, i)).map_err(|e| {
                let e = Error::from(e);
                Error::new(e.class, format!("direction {i}: {}", e.message))
            })?;
            x.push(T::from_f64(u[0]));
            y.push(T::from_f64(u[1]));
            z.push(T::from_f64(u[2]));
        }
        let dirs = UnitDirs::new(&x, &y, &z)?;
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
