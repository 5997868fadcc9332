//! The Rust errors as the exception classes of `sfr/_errors.py`.
//!
//! An [`Error`] is a class and a message: plain data, so the work inside `py.detach` (without the GIL) can
//! return it, and it becomes a Python exception only when the GIL is held again.

use core::fmt::Display;
use pyo3::prelude::*;
use pyo3::types::PyType;

/// The exception classes (`sfr/_errors.py` and `sfr/__init__.pyi` document each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// `sfr.ArrayError`: an array of the wrong shape, dtype or length.
    Array,
    /// `sfr.BasisError`: a family, degree or evaluation the basis refuses.
    Basis,
    /// `sfr.DirectionError`: a zero, non-finite or below-the-horizon direction.
    Direction,
    /// `sfr.FitError`: a fit (basis or EM) that cannot be made from these samples and options.
    Fit,
    /// `sfr.MixtureError`: a lobe kind or mixture that does not exist.
    Mixture,
    /// `sfr.ModelError`: a model or image file that cannot be read or written.
    Model,
}

impl Class {
    fn name(self) -> &'static str {
        match self {
            Class::Array => "ArrayError",
            Class::Basis => "BasisError",
            Class::Direction => "DirectionError",
            Class::Fit => "FitError",
            Class::Mixture => "MixtureError",
            Class::Model => "ModelError",
        }
    }
}

/// An error on its way to Python.
#[derive(Clone, Debug)]
pub struct Error {
    /// Which exception class.
    pub class: Class,
    /// The message (the Rust error's `Display`).
    pub message: String,
}

impl Error {
    /// An error of `class` with the message `message`.
    pub fn new(class: Class, message: impl Display) -> Error {
        Error {
            class,
            message: message.to_string(),
        }
    }
}

/// The result type of the bindings' internals.
pub type Result<T> = core::result::Result<T, Error>;

fn class_object<'py>(py: Python<'py>, class: Class) -> PyResult<Bound<'py, PyType>> {
    let module = py.import("sfr._errors")?;
    Ok(module.getattr(class.name())?.cast_into::<PyType>()?)
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        Python::attach(|py| match class_object(py, e.class) {
            Ok(class) => PyErr::from_type(class, e.message),
            // sfr._errors is part of the package; if it cannot be imported the package is broken, and a
            // ValueError with the message is the best left to say
            Err(_) => pyo3::exceptions::PyValueError::new_err(e.message),
        })
    }
}

impl From<sfr_core::BasisError> for Error {
    fn from(e: sfr_core::BasisError) -> Error {
        use sfr_core::BasisError as B;
        let class = match e {
            B::NonFiniteDirection(_) | B::ZeroDirection | B::BelowHorizon { .. } => {
                Class::Direction
            }
            _ => Class::Basis,
        };
        Error::new(class, e)
    }
}

impl From<sfr_core::batch::BatchError> for Error {
    fn from(e: sfr_core::batch::BatchError) -> Error {
        use sfr_core::batch::BatchError as B;
        let class = match e {
            B::NotUnit { .. } | B::BelowHorizon { .. } => Class::Direction,
            B::LengthMismatch { .. } => Class::Array,
            _ => Class::Basis,
        };
        Error::new(class, e)
    }
}

impl From<sfr_core::DirectionError> for Error {
    fn from(e: sfr_core::DirectionError) -> Error {
        Error::new(Class::Direction, e)
    }
}

impl From<sfr_core::UnknownFamily> for Error {
    fn from(e: sfr_core::UnknownFamily) -> Error {
        Error::new(Class::Basis, e)
    }
}

impl From<sfr_fit::FitError> for Error {
    fn from(e: sfr_fit::FitError) -> Error {
        match e {
            sfr_fit::FitError::Basis(b) => b.into(),
            e => Error::new(Class::Fit, e),
        }
    }
}

impl From<sfr_core::SampleError> for Error {
    fn from(e: sfr_core::SampleError) -> Error {
        Error::new(Class::Fit, e)
    }
}

impl From<sfr_em::EmError> for Error {
    fn from(e: sfr_em::EmError) -> Error {
        Error::new(Class::Fit, e)
    }
}

impl From<sfr_core::lobes::UnknownLobe> for Error {
    fn from(e: sfr_core::lobes::UnknownLobe) -> Error {
        Error::new(Class::Mixture, e)
    }
}

impl From<sfr_io::model::ModelError> for Error {
    fn from(e: sfr_io::model::ModelError) -> Error {
        Error::new(Class::Model, e)
    }
}

impl From<sfr_io::image::ImageFileError> for Error {
    fn from(e: sfr_io::image::ImageFileError) -> Error {
        Error::new(Class::Model, e)
    }
}

impl From<sfr_core::image::ImageError> for Error {
    fn from(e: sfr_core::image::ImageError) -> Error {
        Error::new(Class::Fit, e)
    }
}
