//! sfr-io: the file formats of sfr (spherical function representations).
//!
//! - [`image`]: environment maps and matcaps as [`sfr_core::image::EnvImage`]s, from and to OpenEXR, Radiance
//!   HDR and PNG files (or bytes in memory);
//! - [`samples`]: weighted samples from CSV;
//! - [`model`]: the versioned JSON model file of a fitted basis expansion, and [`model::Model`], which reads
//!   either kind; [`mixture`]: the model file of a lobe mixture.
//!
//! Every reader is bounded by [`ReadLimits`] and returns a typed error, never a panic (`docs/RELIABILITY.md`).
//!
//! ```
//! use sfr_io::model::Model;
//! let text = r#"{"format": "sfr-model", "version": 1, "kind": "basis", "family": "sh", "degree": 0,
//!     "channels": 1, "index": [[0, 0]], "coefficients": [[2.0]],
//!     "fit": {"method": "lsq", "regularization": 0.0, "window": "none", "window_strength": null,
//!             "condition": null}, "metrics": null, "input": null}"#;
//! let Model::Basis(model) = Model::from_json(text)? else { unreachable!() };
//! let fitted = model.to_fitted()?;
//! assert_eq!(fitted.coefficients()[0][0], 2.0);
//! # Ok::<(), sfr_io::model::ModelError>(())
//! ```

pub mod image;
mod limits;
pub mod mixture;
pub mod model;
pub mod samples;

pub use limits::ReadLimits;
