//! Model files: one versioned serde JSON format for fitted representations, validated on load.
//!
//! ```json
//! {"format": "sfr-model", "version": 1, "kind": "basis", "family": "sh", "degree": 2, "channels": 3,
//!  "index": [[0, 0], [1, -1], ...], "coefficients": [[...], [...], [...]],
//!  "fit": {"method": "lsq", "regularization": 0.0, "window": "none", "window_strength": null, "condition": 3.1},
//!  "metrics": {"rmse": ..., "relative_rmse": ..., "max_error": ..., "ssim": ...},
//!  "input": {"path": "city.exr", "kind": "equirect", "width": 1024, "height": 512, "convention": {...}, "samples": 524288}}
//! ```
//!
//! Loading checks the format tag and version, the family name, the degree against the family's range, the
//! coefficient count of every channel against the family's function count at that degree, and that every number
//! is finite; each failure is a [`ModelError`].

use core::fmt;
use serde::{Deserialize, Serialize};
use sfr_core::expansion::{ExpansionError, FitInfo, FitMethod, FittedBasis, Window};
use sfr_core::mixture::MixtureError;
use sfr_core::text::shorten;
use sfr_core::{Basis, Family};
use std::path::Path;

/// The format tag of every sfr model file.
pub const FORMAT: &str = "sfr-model";
/// The current version of the format.
pub const VERSION: u32 = 1;

/// How a model was fitted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitRecord {
    /// `"projection"` or `"lsq"`.
    pub method: String,
    /// Tikhonov weight.
    pub regularization: f64,
    /// `"none"`, `"hann"`, `"lanczos"`, `"sloan"`.
    pub window: String,
    /// λ of the Sloan window, if used.
    pub window_strength: Option<f64>,
    /// Condition number of the least-squares problem.
    pub condition: Option<f64>,
}

/// Error metrics recorded with a model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsRecord {
    /// Solid-angle-weighted RMSE over the family's domain.
    pub rmse: f64,
    /// RMSE relative to the input's weighted RMS; left out of the file when undefined (a zero input with a
    /// nonzero reconstruction: `sfr_fit::metrics::error_metrics` gives `+∞`), and `+∞` when read back so.
    #[serde(skip_serializing_if = "undefined_ratio", default = "infinite_ratio")]
    pub relative_rmse: f64,
    /// Largest absolute error over samples and channels.
    pub max_error: f64,
    /// SSIM of the tone-mapped luminance images (image inputs only).
    pub ssim: Option<f64>,
}

fn undefined_ratio(v: &f64) -> bool {
    !v.is_finite()
}

fn infinite_ratio() -> f64 {
    f64::INFINITY
}

/// A fitted basis expansion as stored on disk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasisModel {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// `"basis"` (mixtures come with their own kind).
    pub kind: String,
    /// Family name.
    pub family: String,
    /// Degree.
    pub degree: u32,
    /// Number of channels.
    pub channels: usize,
    /// (l, m) per coefficient, for readers; must match the family's order.
    pub index: Vec<(u32, i32)>,
    /// `coefficients[channel][k]`.
    pub coefficients: Vec<Vec<f64>>,
    /// How it was fitted.
    pub fit: FitRecord,
    /// Errors measured at fit time.
    pub metrics: Option<MetricsRecord>,
    /// Where the data came from (free-form, e.g. path, layout, convention, sample count).
    pub input: serde_json::Value,
}

/// Why a model file (of either kind) was rejected.
#[derive(Debug)]
#[non_exhaustive]
pub enum ModelError {
    /// The file could not be read or written.
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not JSON, or not the expected structure.
    Parse(String),
    /// The format tag is not `sfr-model`.
    NotAModel(String),
    /// A version this build does not read.
    UnsupportedVersion(u32),
    /// A kind other than `basis` (or, for [`Model`], other than `basis` and `mixture`).
    UnsupportedKind(String),
    /// A model document without a `kind` field.
    NoKind,
    /// An unknown family.
    UnknownFamily(String),
    /// Degree out of range for the family.
    BadDegree {
        /// The family.
        family: String,
        /// The degree in the file.
        degree: u32,
    },
    /// Channels must be 1..=4.
    BadChannels(usize),
    /// The `channels` field disagrees with the number of coefficient rows.
    ChannelRows {
        /// The `channels` field.
        channels: usize,
        /// Coefficient rows in the file.
        rows: usize,
    },
    /// A channel has the wrong number of coefficients.
    WrongCoefficientCount {
        /// Channel.
        channel: usize,
        /// Expected count.
        expected: usize,
        /// Count in the file.
        got: usize,
    },
    /// The index list does not match the family's order.
    IndexMismatch,
    /// A coefficient is NaN or infinite.
    NonFinite {
        /// Channel.
        channel: usize,
        /// Position.
        index: usize,
    },
    /// A mixture file whose mixture is invalid.
    Mixture(MixtureError),
}

impl ModelError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> ModelError {
        ModelError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

impl From<ExpansionError> for ModelError {
    fn from(e: ExpansionError) -> Self {
        match e {
            ExpansionError::WrongLength {
                channel,
                expected,
                got,
            } => ModelError::WrongCoefficientCount {
                channel,
                expected,
                got,
            },
            ExpansionError::NonFinite { channel, index } => {
                ModelError::NonFinite { channel, index }
            }
            // `channels` is checked to be 1..=4 before
            _ => ModelError::BadChannels(0),
        }
    }
}

impl From<MixtureError> for ModelError {
    fn from(e: MixtureError) -> Self {
        ModelError::Mixture(e)
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Io { path, source } => write!(f, "{path}: {source}"),
            ModelError::Parse(e) => write!(f, "not a valid model file: {e}"),
            ModelError::NotAModel(t) => {
                write!(f, "not an sfr model file (format '{}')", shorten(t))
            }
            ModelError::UnsupportedVersion(v) => write!(
                f,
                "model format version {v} is not supported (basis models: {VERSION}; mixtures: {VERSION}, and \
                 {} with colour)",
                crate::mixture::COLOUR_VERSION
            ),
            ModelError::UnsupportedKind(k) => write!(
                f,
                "model kind '{}' is not supported here (sfr models are basis or mixture)",
                shorten(k)
            ),
            ModelError::NoKind => {
                f.write_str("not a model file: no \"kind\" field (basis or mixture)")
            }
            ModelError::UnknownFamily(n) => {
                write!(f, "model names unknown family '{}'", shorten(n))
            }
            ModelError::BadDegree { family, degree } => {
                write!(
                    f,
                    "degree {degree} is out of range for '{}'",
                    shorten(family)
                )
            }
            ModelError::BadChannels(c) => write!(f, "model has {c} channels; 1 to 4 are supported"),
            ModelError::ChannelRows { channels, rows } => write!(
                f,
                "model says \"channels\": {channels} but holds {rows} rows of coefficients"
            ),
            ModelError::WrongCoefficientCount {
                channel,
                expected,
                got,
            } => {
                write!(
                    f,
                    "channel {channel} has {got} coefficients, the basis has {expected}"
                )
            }
            ModelError::IndexMismatch => {
                f.write_str("the model's index list does not match the family's order")
            }
            ModelError::NonFinite { channel, index } => {
                write!(f, "coefficient {index} of channel {channel} is not finite")
            }
            ModelError::Mixture(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ModelError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ModelError::Io { source, .. } => Some(source),
            ModelError::Mixture(e) => Some(e),
            _ => None,
        }
    }
}

impl BasisModel {
    /// Builds the record of a fit.
    pub fn from_fit(
        fitted: &FittedBasis,
        metrics: Option<MetricsRecord>,
        input: serde_json::Value,
    ) -> BasisModel {
        BasisModel {
            format: FORMAT.into(),
            version: VERSION,
            kind: "basis".into(),
            family: fitted.basis().name().into(),
            degree: fitted.basis().degree(),
            channels: fitted.coefficients().len(),
            index: fitted.basis().indices().collect(),
            coefficients: fitted.coefficients().to_vec(),
            fit: FitRecord {
                method: fitted.info().method.name().into(),
                regularization: fitted.info().regularization,
                window: fitted.window().name().into(),
                window_strength: match fitted.window() {
                    Window::Sloan { lambda } => Some(lambda),
                    _ => None,
                },
                condition: fitted.info().condition,
            },
            metrics,
            input,
        }
    }

    /// Validates and returns the basis this model expands in.
    pub fn validate(&self) -> Result<Basis, ModelError> {
        if self.format != FORMAT {
            return Err(ModelError::NotAModel(self.format.clone()));
        }
        if self.version != VERSION {
            return Err(ModelError::UnsupportedVersion(self.version));
        }
        if self.kind != "basis" {
            return Err(ModelError::UnsupportedKind(self.kind.clone()));
        }
        let family: Family = self
            .family
            .parse()
            .map_err(|_| ModelError::UnknownFamily(self.family.clone()))?;
        let basis = Basis::new(family, self.degree).map_err(|_| ModelError::BadDegree {
            family: self.family.clone(),
            degree: self.degree,
        })?;
        if !(1..=4).contains(&self.channels) {
            return Err(ModelError::BadChannels(self.channels));
        }
        if self.coefficients.len() != self.channels {
            return Err(ModelError::ChannelRows {
                channels: self.channels,
                rows: self.coefficients.len(),
            });
        }
        for (channel, row) in self.coefficients.iter().enumerate() {
            if row.len() != basis.len() {
                return Err(ModelError::WrongCoefficientCount {
                    channel,
                    expected: basis.len(),
                    got: row.len(),
                });
            }
            if let Some(index) = row.iter().position(|c| !c.is_finite()) {
                return Err(ModelError::NonFinite { channel, index });
            }
        }
        if !self.index.iter().copied().eq(basis.indices()) {
            return Err(ModelError::IndexMismatch);
        }
        Ok(basis)
    }

    /// The fitted expansion (validated).
    pub fn to_fitted(&self) -> Result<FittedBasis, ModelError> {
        let basis = self.validate()?;
        let method = if self.fit.method == "projection" {
            FitMethod::Projection
        } else {
            FitMethod::LeastSquares
        };
        let window = match self.fit.window.as_str() {
            "hann" => Window::Hann,
            "lanczos" => Window::Lanczos,
            "sloan" => Window::Sloan {
                lambda: self.fit.window_strength.unwrap_or(0.0),
            },
            _ => Window::None,
        };
        Ok(FittedBasis::new(basis, self.coefficients.clone())?
            .with_info(FitInfo {
                method,
                regularization: self.fit.regularization,
                condition: self.fit.condition,
                samples_used: 0,
            })
            .with_window_applied(window))
    }

    /// Parses and validates JSON text.
    pub fn from_json(text: &str) -> Result<BasisModel, ModelError> {
        let model: BasisModel = serde_json::from_str(text).map_err(|e| {
            // a file with another format tag should say so rather than fail on a missing field
            match serde_json::from_str::<serde_json::Value>(text) {
                Ok(v) if v.get("format").and_then(|f| f.as_str()) != Some(FORMAT) => {
                    ModelError::NotAModel(v.get("format").map_or("none".into(), |f| f.to_string()))
                }
                _ => ModelError::Parse(e.to_string()),
            }
        })?;
        model.validate()?;
        Ok(model)
    }

    /// Reads and validates a model file.
    pub fn load(path: impl AsRef<Path>) -> Result<BasisModel, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
        BasisModel::from_json(&text)
    }

    /// Writes the model as pretty JSON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        let path = path.as_ref();
        let text =
            serde_json::to_string_pretty(self).map_err(|e| ModelError::Parse(e.to_string()))?;
        std::fs::write(path, text + "\n").map_err(|e| ModelError::io(path, e))
    }
}

/// A model file of either kind, as [`Model::load`] reads it.
#[derive(Clone, Debug, PartialEq)]
pub enum Model {
    /// `kind: basis`: a basis expansion.
    Basis(BasisModel),
    /// `kind: mixture`: a lobe mixture with its records ([`crate::mixture`]).
    Mixture(crate::mixture::MixtureModel),
}

impl Model {
    /// Parses and validates a model document of either kind, chosen by its `kind` field; the JSON is parsed
    /// once, a leading byte order mark skipped.
    ///
    /// ```
    /// use sfr_io::model::{Model, ModelError};
    /// let text = r#"{"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf", "scale": 1.0,
    ///     "components": [{"weight": 1.0, "axis": [0, 0, 1], "sharpness": [4.0]}]}"#;
    /// assert!(matches!(Model::from_json(text)?, Model::Mixture(_)));
    /// assert!(matches!(Model::from_json("{}"), Err(ModelError::NotAModel(_))));
    /// # Ok::<(), ModelError>(())
    /// ```
    pub fn from_json(text: &str) -> Result<Model, ModelError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ModelError::Parse(e.to_string()))?;
        match value.get("format").and_then(serde_json::Value::as_str) {
            Some(FORMAT) => {}
            Some(other) => return Err(ModelError::NotAModel(other.to_owned())),
            None => return Err(ModelError::NotAModel("none".to_owned())),
        }
        match value.get("kind").and_then(serde_json::Value::as_str) {
            Some("mixture") => Ok(Model::Mixture(crate::mixture::from_value(value)?)),
            None => Err(ModelError::NoKind),
            Some("basis") => {
                let model: BasisModel =
                    serde_json::from_value(value).map_err(|e| ModelError::Parse(e.to_string()))?;
                model.validate()?;
                Ok(Model::Basis(model))
            }
            Some(other) => Err(ModelError::UnsupportedKind(other.to_owned())),
        }
    }

    /// Reads and validates a model file of either kind.
    pub fn load(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
        Model::from_json(&text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> BasisModel {
        let basis = Basis::new(Family::Sh, 1).unwrap();
        let fitted = FittedBasis::new(basis, vec![vec![1.0, 0.0, 0.5, 0.0]])
            .unwrap()
            .with_info(FitInfo {
                method: FitMethod::LeastSquares,
                regularization: 0.0,
                condition: Some(1.0),
                samples_used: 10,
            });
        BasisModel::from_fit(&fitted, None, serde_json::json!({"path": "x.csv"}))
    }

    #[test]
    fn round_trip_and_validation() {
        let m = model();
        let text = serde_json::to_string(&m).unwrap();
        assert_eq!(BasisModel::from_json(&text).unwrap(), m);
        let bad = |f: &dyn Fn(&mut BasisModel)| {
            let mut m = model();
            f(&mut m);
            BasisModel::from_json(&serde_json::to_string(&m).unwrap()).unwrap_err()
        };
        assert!(matches!(
            bad(&|m| m.family = "legendre".into()),
            ModelError::UnknownFamily(_)
        ));
        assert!(matches!(
            bad(&|m| m.version = 9),
            ModelError::UnsupportedVersion(9)
        ));
        assert!(matches!(
            bad(&|m| m.coefficients[0].pop().map_or((), |_| ())),
            ModelError::WrongCoefficientCount { .. }
        ));
        assert!(matches!(
            bad(&|m| m.degree = 5000),
            ModelError::BadDegree { .. }
        ));
        assert!(matches!(
            bad(&|m| m.index.reverse()),
            ModelError::IndexMismatch
        ));
        assert!(matches!(
            bad(&|m| m.format = "other".into()),
            ModelError::NotAModel(_)
        ));
        // JSON has no NaN: a null coefficient is a parse error, a huge one is infinite
        let text = serde_json::to_string(&model())
            .unwrap()
            .replace("0.5", "1e999");
        assert!(BasisModel::from_json(&text).is_err());
        assert!(matches!(
            BasisModel::from_json("{"),
            Err(ModelError::Parse(_))
        ));
        assert!(matches!(
            BasisModel::from_json("{\"a\": 1}"),
            Err(ModelError::NotAModel(_))
        ));
    }
}
