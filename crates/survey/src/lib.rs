//! The sfr survey: fit every representation of a spherical function, over a sweep of sizes, and compare how much
//! error each leaves ([RMSE, SSIM](sfr_fit::metrics)) for how many stored numbers and how fast it evaluates. It is
//! the seed's own experiment (its Figure 2) run on the user's data.
//!
//! - [`scene`]: the function surveyed — the luminance of an image or a sample set, restricted to a domain;
//!   the embedded default scene;
//! - [`representation`]: what is compared — every basis family of `sfr-core` and mixtures of every lobe kind,
//!   their size sweeps and their cost in stored floats;
//! - [`sweep`]: the survey itself (fit, reconstruct, measure, time), one [`Row`](sweep::Row) per
//!   representation and size, failures recorded in their row;
//! - [`selection`]: the smallest representation that meets an error target;
//! - [`report`], [`charts`]: `survey.json`, `survey.md`, the charts (PNG and SVG) and the contact sheet.
//!
//! ```
//! use sfr_survey::{scene::Scene, sweep::{SurveyOptions, run}, representation::Representation};
//! use sfr_core::{Domain, Family, Samples};
//! // a function on the sphere: 1 + z, sampled on a lattice
//! let dirs: Vec<[f64; 3]> = (0..400).map(|i| {
//!     let z = 1.0 - (2.0 * i as f64 + 1.0) / 400.0;
//!     let phi = 2.399963 * i as f64;
//!     let r = (1.0 - z * z).sqrt();
//!     [r * phi.cos(), r * phi.sin(), z]
//! }).collect();
//! let values = dirs.iter().map(|d| 1.0 + d[2]).collect();
//! let samples = Samples::new(dirs, values, 1, None)?;
//! let scene = Scene::from_samples("linear", &samples, Some(Domain::Sphere))?;
//! let options = SurveyOptions {
//!     representations: vec![Representation::Basis(Family::Sh)],
//!     quick: true,
//!     ..SurveyOptions::default()
//! };
//! let survey = run(&scene, &options, &|_| {})?;
//! let degree1 = survey.rows.iter().find(|r| r.size == 1).unwrap();
//! assert!(degree1.rmse.unwrap() < 1e-12); // 1 + z is a degree-1 function
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod charts;
pub mod report;
pub mod representation;
pub mod scene;
pub mod selection;
pub mod sweep;
pub mod timing;

use core::fmt;

/// Why a survey or a selection could not run at all (a failure of one representation is recorded in its row
/// instead).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SurveyError {
    /// A representation name that is neither a basis family nor a lobe kind.
    UnknownRepresentation(String),
    /// A representation that cannot represent a function on the scene's domain.
    WrongDomain {
        /// The representation.
        representation: String,
        /// The scene's domain.
        domain: &'static str,
    },
    /// Nothing to compare: no representation, or no size in the sweep.
    EmptySweep(String),
    /// The scene has no usable sample (none in the domain, or all weights zero).
    EmptyScene(String),
    /// An error target that is not a finite number >= 0.
    BadTarget(f64),
    /// No representation meets the target within the size caps; names the closest.
    Unreachable {
        /// The metric and target, as text (`rmse <= 0.01`).
        target: String,
        /// The closest row, as text.
        closest: String,
    },
    /// An output file could not be written.
    Io(String),
}

impl fmt::Display for SurveyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SurveyError::UnknownRepresentation(name) => write!(
                f,
                "unknown representation '{name}': expected a basis family ({}) or a lobe ({})",
                sfr_core::Family::ALL.map(sfr_core::Family::name).join(", "),
                sfr_core::lobes::LobeKind::ALL
                    .map(sfr_core::lobes::LobeKind::name)
                    .join(", ")
            ),
            SurveyError::WrongDomain {
                representation,
                domain,
            } => write!(
                f,
                "'{representation}' is defined on the upper hemisphere and cannot represent a function on the {domain}"
            ),
            SurveyError::EmptySweep(why) => write!(f, "empty sweep: {why}"),
            SurveyError::EmptyScene(why) => write!(f, "nothing to survey: {why}"),
            SurveyError::BadTarget(t) => {
                write!(f, "the error target {t} must be a finite number >= 0")
            }
            SurveyError::Unreachable { target, closest } => write!(
                f,
                "no representation meets {target} within the size caps; the closest is {closest}"
            ),
            SurveyError::Io(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for SurveyError {}
