//! `sfr._sfr`: the native half of the Python package `sfr` (PyO3). The package's `__init__.py` re-exports
//! everything here; the exception classes live in `sfr/_errors.py` (a class with two bases, `SfrError` and
//! `ValueError`, is one line of Python) and are raised from here by name ([`errors`]).
//!
//! Every function converts its Rust error into one of those classes with the error's `Display` as message;
//! nothing here panics on input (a panic inside a call would surface as pyo3's `PanicException`, not a crash,
//! but none is expected: every input is checked before the kernels run).

// pyo3's #[pymodule]/#[pyclass]/#[pymethods] expand to unsafe FFI glue; this crate writes no unsafe block
#![allow(
    unsafe_code,
    reason = "the expansion of pyo3's macros (FFI glue); no unsafe block is written here"
)]

mod arrays;
mod basis;
mod errors;
mod expansion;
mod mixture;
mod probes;
mod survey;

use pyo3::prelude::*;

/// The native module `sfr._sfr`.
#[pymodule]
fn _sfr(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<basis::PyBasis>()?;
    m.add_class::<expansion::PyExpansion>()?;
    m.add_class::<mixture::PyMixture>()?;
    m.add_class::<probes::PyProbeFitter>()?;
    m.add_function(wrap_pyfunction!(expansion::fit, m)?)?;
    m.add_function(wrap_pyfunction!(expansion::fit_image, m)?)?;
    m.add_function(wrap_pyfunction!(expansion::load_model, m)?)?;
    m.add_function(wrap_pyfunction!(probes::fit_probes, m)?)?;
    m.add_function(wrap_pyfunction!(probes::fit_images, m)?)?;
    m.add_function(wrap_pyfunction!(survey::survey, m)?)?;
    m.add_function(wrap_pyfunction!(survey::error_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(survey::ssim, m)?)?;
    m.add_function(wrap_pyfunction!(mixture::fit_mixture, m)?)?;
    m.add("GENERATED_MAX_DEGREE", sfr_core::GENERATED_MAX_DEGREE)?;
    Ok(())
}
