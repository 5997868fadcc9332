//! Mixtures of lobes of one kind: weights summing to 1, a total mass (`scale`), evaluation, sampling and the
//! model file.
//!
//! ```json
//! {"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf",
//!  "components": [{"weight": 0.7, "axis": [0, 0, 1], "tangent": [1, 0, 0], "sharpness": [12.0, 12.0]}, ...],
//!  "scale": 3.2, "fit": {...}, "input": {...}}
//! ```
//!
//! A colour mixture (version [`COLOUR_VERSION`], 2) adds `"colour": {"channels": 3, "amplitudes": [[r, g, b],
//! ...]}`, one row per component ([`Colour`]); files of version 1 (no colour) still load.
//!
//! The bitangent is not stored: it is `axis × tangent` (as for every frame built by [`Frame::new`] and
//! [`Frame::from_axis`], so those round-trip bit for bit). `fit` and `input` are optional free-form records. Loading checks the format tag, version and kind, the lobe name,
//! that every number is finite, that the weights are non-negative and sum to 1 within [`WEIGHT_SUM_TOLERANCE`], that
//! every axis has unit length within [`AXIS_TOLERANCE`] and the tangent is a unit vector orthogonal to it within the
//! same tolerance (it may be omitted for isotropic lobes), and each sharpness against the lobe's range; each failure
//! is a [`MixtureError`].
//!
//! ```
//! use sfr_core::lobes::{Frame, Lobe, LobeKind};
//! use sfr_core::mixture::Mixture;
//! let lobe = |axis| Lobe::new(LobeKind::Vmf, Frame::from_axis(axis), [20.0, 20.0]).unwrap();
//! let m = Mixture::new(LobeKind::Vmf, vec![0.25, 0.75], vec![lobe([0.0, 0.0, 1.0]), lobe([1.0, 0.0, 0.0])], 2.0)?;
//! let (d, pdf) = m.sample([0.1, 0.3, 0.7]);
//! assert!((pdf - m.pdf(d)).abs() < 1e-12 && (m.value(d) - 2.0 * pdf).abs() < 1e-12);
//! let back = Mixture::from_json(&m.to_json().to_string())?;
//! assert_eq!(back, m);
//! # Ok::<(), sfr_core::mixture::MixtureError>(())
//! ```

pub use crate::batch::{MixtureBatch, MixtureBatchError};
use crate::lobes::{Frame, Lobe, LobeError, LobeKind};
use crate::model::{FORMAT, VERSION};
use core::fmt;
use serde::Deserialize;
use serde_json::{Value, json};
use std::path::Path;

/// Largest accepted `|Σ w - 1|`.
pub const WEIGHT_SUM_TOLERANCE: f64 = 1e-9;
/// Largest accepted `|‖axis‖ - 1|`, `|‖tangent‖ - 1|` and `|axis · tangent|` in model files.
pub const AXIS_TOLERANCE: f64 = 1e-9;

/// A mixture `value(d) = scale · Σ_i w_i p_i(d)` of lobes of one kind.
#[derive(Clone, Debug, PartialEq)]
pub struct Mixture {
    /// The lobe kind of every component.
    pub kind: LobeKind,
    /// Component weights: non-negative, summing to 1.
    pub weights: Vec<f64>,
    /// The components.
    pub lobes: Vec<Lobe>,
    /// Total mass: the integral of [`Mixture::value`].
    pub scale: f64,
    /// Per-channel amplitudes with the lobe shapes shared (a colour mixture), if any: see [`Colour`].
    pub colour: Option<Colour>,
}

/// The colour of a mixture: channel `c` of the represented function is `Σ_i amplitudes[i·channels + c] p_i(d)`,
/// with the mixture's lobes `p_i` (normalized densities), so each amplitude is the integral of its component's
/// term in that channel. The scalar [`Mixture::value`] (`scale · Σ w_i p_i`) is the luminance or the channel the
/// lobes were fitted to; [`Mixture::value_channels`] gives the colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Colour {
    /// Number of channels, 1 to 4.
    pub channels: usize,
    /// Component-major amplitudes, `channels` per component: finite and non-negative.
    pub amplitudes: Vec<f64>,
}

/// The model format version of a mixture file with colour (one without it is written as
/// [`crate::model::VERSION`]); both are read.
pub const COLOUR_VERSION: u32 = 2;

/// Why a mixture or mixture model file was rejected.
#[derive(Clone, Debug, PartialEq)]
pub enum MixtureError {
    /// The file could not be read or written.
    Io(String),
    /// Not JSON, or not the expected structure.
    Parse(String),
    /// The format tag is not `sfr-model`.
    NotAModel(String),
    /// A version this build does not read.
    UnsupportedVersion(u32),
    /// A model kind other than `mixture`.
    UnsupportedKind(String),
    /// An unknown lobe name (the message lists the known ones).
    UnknownLobe(crate::lobes::UnknownLobe),
    /// No components.
    Empty,
    /// `weights` and `lobes` differ in length.
    LengthMismatch {
        /// Number of weights.
        weights: usize,
        /// Number of lobes.
        lobes: usize,
    },
    /// A component's lobe is of another kind than the mixture.
    KindMismatch {
        /// Component.
        component: usize,
        /// Its kind.
        kind: LobeKind,
    },
    /// A weight is NaN, infinite or negative.
    BadWeight {
        /// Component.
        component: usize,
        /// The weight.
        weight: f64,
    },
    /// The weights do not sum to 1 within [`WEIGHT_SUM_TOLERANCE`].
    WeightSum(f64),
    /// The scale is NaN, infinite or negative.
    BadScale(f64),
    /// A number in a component is not finite.
    NonFinite {
        /// Component.
        component: usize,
        /// `"axis"`, `"tangent"` or `"sharpness"`.
        field: &'static str,
    },
    /// An axis is not of unit length within [`AXIS_TOLERANCE`].
    NonUnitAxis {
        /// Component.
        component: usize,
        /// Its length.
        norm: f64,
    },
    /// A tangent is missing (anisotropic lobes), not unit or not orthogonal to the axis.
    BadTangent {
        /// Component.
        component: usize,
    },
    /// The sharpness array has the wrong length (1 or 2 for isotropic lobes, 2 for anisotropic ones).
    SharpnessLength {
        /// Component.
        component: usize,
        /// Its length.
        len: usize,
    },
    /// The colour record has a bad channel count, the wrong number of amplitudes, or an amplitude that is not
    /// finite and non-negative.
    BadColour(String),
    /// A component's lobe is invalid (sharpness out of range, frame).
    Lobe {
        /// Component.
        component: usize,
        /// Why.
        error: LobeError,
    },
}

impl fmt::Display for MixtureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MixtureError::Io(e) => write!(f, "{e}"),
            MixtureError::Parse(e) => write!(f, "not a valid mixture model file: {e}"),
            MixtureError::NotAModel(t) => {
                write!(
                    f,
                    "not an sfr model file (format '{}')",
                    crate::direction::shorten(t)
                )
            }
            MixtureError::UnsupportedVersion(v) => {
                write!(
                    f,
                    "model format version {v} is not supported (mixtures: {VERSION} and {COLOUR_VERSION})"
                )
            }
            MixtureError::UnsupportedKind(k) => {
                write!(
                    f,
                    "model kind '{}' is not a mixture",
                    crate::direction::shorten(k)
                )
            }
            MixtureError::UnknownLobe(e) => write!(f, "{e}"),
            MixtureError::Empty => f.write_str("mixture has no components"),
            MixtureError::LengthMismatch { weights, lobes } => {
                write!(f, "mixture has {weights} weights but {lobes} lobes")
            }
            MixtureError::KindMismatch { component, kind } => {
                write!(
                    f,
                    "component {component} is a {kind} lobe, unlike the mixture"
                )
            }
            MixtureError::BadWeight { component, weight } => {
                write!(
                    f,
                    "component {component} has weight {weight}; weights must be finite and >= 0"
                )
            }
            MixtureError::WeightSum(s) => write!(f, "mixture weights sum to {s}, not 1"),
            MixtureError::BadScale(s) => write!(f, "mixture scale {s} is not finite and >= 0"),
            MixtureError::NonFinite { component, field } => {
                write!(f, "component {component}: {field} is not finite")
            }
            MixtureError::NonUnitAxis { component, norm } => {
                write!(f, "component {component}: axis has length {norm}, not 1")
            }
            MixtureError::BadTangent { component } => write!(
                f,
                "component {component}: tangent is missing, not unit or not orthogonal to the axis"
            ),
            MixtureError::SharpnessLength { component, len } => {
                write!(f, "component {component}: sharpness has {len} values")
            }
            MixtureError::BadColour(m) => write!(f, "mixture colour: {m}"),
            MixtureError::Lobe { component, error } => write!(f, "component {component}: {error}"),
        }
    }
}

impl std::error::Error for MixtureError {}

#[derive(Deserialize)]
struct Document {
    format: String,
    version: u32,
    kind: String,
    lobe: String,
    components: Vec<Component>,
    scale: f64,
    #[serde(default)]
    colour: Option<ColourDocument>,
    #[serde(default)]
    fit: Option<Value>,
    #[serde(default)]
    input: Option<Value>,
}

#[derive(Deserialize)]
struct ColourDocument {
    channels: usize,
    amplitudes: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Component {
    weight: f64,
    axis: [f64; 3],
    #[serde(default)]
    tangent: Option<[f64; 3]>,
    sharpness: Vec<f64>,
}

/// A parsed mixture model file with its optional records.
#[derive(Clone, Debug, PartialEq)]
pub struct MixtureModel {
    /// The mixture.
    pub mixture: Mixture,
    /// The `fit` record, if any.
    pub fit: Option<Value>,
    /// The `input` record, if any.
    pub input: Option<Value>,
}

impl Mixture {
    /// A validated mixture: at least one component, as many weights as lobes, every lobe of `kind`, weights finite,
    /// non-negative and summing to 1 within [`WEIGHT_SUM_TOLERANCE`], `scale` finite and non-negative.
    pub fn new(
        kind: LobeKind,
        weights: Vec<f64>,
        lobes: Vec<Lobe>,
        scale: f64,
    ) -> Result<Mixture, MixtureError> {
        if weights.len() != lobes.len() {
            return Err(MixtureError::LengthMismatch {
                weights: weights.len(),
                lobes: lobes.len(),
            });
        }
        if lobes.is_empty() {
            return Err(MixtureError::Empty);
        }
        if let Some((component, lobe)) = lobes.iter().enumerate().find(|(_, l)| l.kind != kind) {
            return Err(MixtureError::KindMismatch {
                component,
                kind: lobe.kind,
            });
        }
        if let Some((component, &weight)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
        {
            return Err(MixtureError::BadWeight { component, weight });
        }
        let sum: f64 = weights.iter().sum();
        if (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE {
            return Err(MixtureError::WeightSum(sum));
        }
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(MixtureError::BadScale(scale));
        }
        Ok(Mixture {
            kind,
            weights,
            lobes,
            scale,
            colour: None,
        })
    }

    /// The mixture with per-channel amplitudes (`amplitudes[i·channels + c]`, see [`Colour`]).
    ///
    /// Errors: [`MixtureError::BadColour`] for a channel count outside 1..=4, a length other than
    /// `len() · channels`, or an amplitude that is not finite and non-negative.
    pub fn with_colour(
        mut self,
        channels: usize,
        amplitudes: Vec<f64>,
    ) -> Result<Mixture, MixtureError> {
        if !(1..=4).contains(&channels) {
            return Err(MixtureError::BadColour(format!(
                "{channels} channels (1 to 4 are supported)"
            )));
        }
        if amplitudes.len() != self.len() * channels {
            return Err(MixtureError::BadColour(format!(
                "{} amplitudes for {} components of {channels} channels",
                amplitudes.len(),
                self.len()
            )));
        }
        if let Some(a) = amplitudes.iter().find(|a| !(a.is_finite() && **a >= 0.0)) {
            return Err(MixtureError::BadColour(format!(
                "amplitude {a} is not finite and >= 0"
            )));
        }
        self.colour = Some(Colour {
            channels,
            amplitudes,
        });
        Ok(self)
    }

    /// Channels of [`Mixture::value_channels`]: the colour's, or 1.
    pub fn channels(&self) -> usize {
        self.colour.as_ref().map_or(1, |c| c.channels)
    }

    /// The represented function in every channel at direction `d` (normalized here) into `out[..channels()]`:
    /// the colour where there is one, else [`Mixture::value`].
    ///
    /// # Panics
    /// If `out` is shorter than [`Mixture::channels`].
    pub fn value_channels(&self, d: [f64; 3], out: &mut [f64]) {
        match &self.colour {
            None => out[0] = self.value(d),
            Some(c) => {
                out[..c.channels].fill(0.0);
                for (i, l) in self.lobes.iter().enumerate() {
                    let a = &c.amplitudes[i * c.channels..(i + 1) * c.channels];
                    if a.iter().all(|&a| a == 0.0) {
                        continue;
                    }
                    let p = l.pdf(d);
                    for (o, a) in out.iter_mut().zip(a) {
                        *o += a * p;
                    }
                }
            }
        }
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.lobes.len()
    }

    /// Whether there are no components (never true for a validated mixture).
    pub fn is_empty(&self) -> bool {
        self.lobes.is_empty()
    }

    /// The mixture density `Σ_i w_i p_i(d)` per unit solid angle.
    pub fn pdf(&self, d: [f64; 3]) -> f64 {
        self.weights
            .iter()
            .zip(&self.lobes)
            .filter(|(w, _)| **w > 0.0)
            .map(|(w, l)| w * l.pdf(d))
            .sum()
    }

    /// `ln` of [`Mixture::pdf`] by log-sum-exp (finite where any component's log-density is, even when every
    /// density underflows); `f64::NEG_INFINITY` outside every component's domain.
    pub fn ln_pdf(&self, d: [f64; 3]) -> f64 {
        let terms: Vec<f64> = self
            .weights
            .iter()
            .zip(&self.lobes)
            .filter(|(w, _)| **w > 0.0)
            .map(|(w, l)| w.ln() + l.ln_pdf(d))
            .collect();
        let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if max == f64::NEG_INFINITY {
            return max;
        }
        max + terms.iter().map(|t| (t - max).exp()).sum::<f64>().ln()
    }

    /// `scale · pdf(d)`: the represented function.
    pub fn value(&self, d: [f64; 3]) -> f64 {
        self.scale * self.pdf(d)
    }

    /// The mixture prepared for evaluating many unit directions ([`PreparedMixture`]).
    pub fn prepared(&self) -> PreparedMixture {
        let terms = self
            .weights
            .iter()
            .zip(&self.lobes)
            .filter(|(w, _)| **w > 0.0)
            .map(|(w, l)| (*w, l.prepared()))
            .collect();
        PreparedMixture {
            terms,
            scale: self.scale,
        }
    }

    /// The component chosen by a uniform variate `u` in `[0, 1)`: the first `i` with `u < w_0 + ... + w_i`,
    /// never a zero-weight component (clamped: `u >= 1` gives the last component of positive weight).
    pub fn sample_component(&self, u: f64) -> usize {
        let u = if u.is_nan() { 0.0 } else { u };
        let mut acc = 0.0;
        let mut last = 0;
        for (i, &w) in self.weights.iter().enumerate() {
            if w > 0.0 {
                acc += w;
                last = i;
                if u < acc {
                    return i;
                }
            }
        }
        last
    }

    /// A direction distributed with [`Mixture::pdf`] and its pdf: `u[0]` picks the component
    /// ([`Mixture::sample_component`]), `u[1], u[2]` sample it ([`Lobe::sample`]).
    pub fn sample(&self, u: [f64; 3]) -> ([f64; 3], f64) {
        let d = self.lobes[self.sample_component(u[0])].sample([u[1], u[2]]);
        (d, self.pdf(d))
    }

    /// The model document (without `fit` and `input` records).
    pub fn to_json(&self) -> Value {
        self.to_json_with(None, None)
    }

    /// The model document with optional `fit` and `input` records.
    pub fn to_json_with(&self, fit: Option<Value>, input: Option<Value>) -> Value {
        let components: Vec<Value> = self
            .weights
            .iter()
            .zip(&self.lobes)
            .map(|(w, l)| {
                json!({
                    "weight": w,
                    "axis": l.frame.axis,
                    "tangent": l.frame.tangent,
                    "sharpness": l.sharpness,
                })
            })
            .collect();
        let mut doc = json!({
            "format": FORMAT,
            "version": if self.colour.is_some() { COLOUR_VERSION } else { VERSION },
            "kind": "mixture",
            "lobe": self.kind.name(),
            "components": components,
            "scale": self.scale,
        });
        if let Some(c) = &self.colour {
            doc["colour"] = json!({
                "channels": c.channels,
                "amplitudes": c.amplitudes.chunks(c.channels).collect::<Vec<_>>(),
            });
        }
        if let Some(fit) = fit {
            doc["fit"] = fit;
        }
        if let Some(input) = input {
            doc["input"] = input;
        }
        doc
    }

    /// Parses and validates a model document.
    pub fn from_json(text: &str) -> Result<Mixture, MixtureError> {
        Ok(Mixture::parse_model(text)?.mixture)
    }

    /// Parses and validates a model document, keeping its `fit` and `input` records.
    pub fn parse_model(text: &str) -> Result<MixtureModel, MixtureError> {
        let value: Value =
            serde_json::from_str(text).map_err(|e| MixtureError::Parse(e.to_string()))?;
        match value.get("format").and_then(Value::as_str) {
            Some(FORMAT) => {}
            Some(other) => return Err(MixtureError::NotAModel(other.to_owned())),
            None => return Err(MixtureError::NotAModel("none".to_owned())),
        }
        if let Some(v) = value.get("version").and_then(Value::as_u64)
            && v != u64::from(VERSION)
            && v != u64::from(COLOUR_VERSION)
        {
            return Err(MixtureError::UnsupportedVersion(
                u32::try_from(v).unwrap_or(u32::MAX),
            ));
        }
        if let Some(k) = value.get("kind").and_then(Value::as_str)
            && k != "mixture"
        {
            return Err(MixtureError::UnsupportedKind(k.to_owned()));
        }
        let doc: Document =
            serde_json::from_value(value).map_err(|e| MixtureError::Parse(e.to_string()))?;
        debug_assert!(doc.format == FORMAT && doc.kind == "mixture");
        if doc.colour.is_some() && doc.version < COLOUR_VERSION {
            return Err(MixtureError::BadColour(format!(
                "a colour record needs format version {COLOUR_VERSION}, the file says {}",
                doc.version
            )));
        }
        let kind: LobeKind = doc.lobe.parse().map_err(MixtureError::UnknownLobe)?;
        if !doc.scale.is_finite() || doc.scale < 0.0 {
            return Err(MixtureError::BadScale(doc.scale));
        }
        let mut weights = Vec::with_capacity(doc.components.len());
        let mut lobes = Vec::with_capacity(doc.components.len());
        for (component, c) in doc.components.iter().enumerate() {
            if !(c.weight.is_finite() && c.weight >= 0.0) {
                return Err(MixtureError::BadWeight {
                    component,
                    weight: c.weight,
                });
            }
            if !c.axis.iter().all(|v| v.is_finite()) {
                return Err(MixtureError::NonFinite {
                    component,
                    field: "axis",
                });
            }
            if let Some(t) = c.tangent
                && !t.iter().all(|v| v.is_finite())
            {
                return Err(MixtureError::NonFinite {
                    component,
                    field: "tangent",
                });
            }
            if !c.sharpness.iter().all(|v| v.is_finite()) {
                return Err(MixtureError::NonFinite {
                    component,
                    field: "sharpness",
                });
            }
            let norm = c.axis.iter().map(|v| v * v).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > AXIS_TOLERANCE {
                return Err(MixtureError::NonUnitAxis { component, norm });
            }
            let frame = match c.tangent {
                Some(t) => {
                    let tn = t.iter().map(|v| v * v).sum::<f64>().sqrt();
                    let td: f64 = t.iter().zip(&c.axis).map(|(a, b)| a * b).sum();
                    if (tn - 1.0).abs() > AXIS_TOLERANCE || td.abs() > AXIS_TOLERANCE {
                        return Err(MixtureError::BadTangent { component });
                    }
                    // as stored (already orthonormal within the tolerance), so that files round-trip exactly
                    Frame {
                        axis: c.axis,
                        tangent: t,
                        bitangent: [
                            c.axis[1] * t[2] - c.axis[2] * t[1],
                            c.axis[2] * t[0] - c.axis[0] * t[2],
                            c.axis[0] * t[1] - c.axis[1] * t[0],
                        ],
                    }
                }
                None if kind.is_anisotropic() => {
                    return Err(MixtureError::BadTangent { component });
                }
                None => Frame::from_axis(c.axis),
            };
            let sharpness = match (c.sharpness.as_slice(), kind.is_anisotropic()) {
                (&[a, b], true) => [a, b],
                (&[a], false) => [a, a],
                (&[a, b], false) if a == b => [a, b],
                _ => {
                    return Err(MixtureError::SharpnessLength {
                        component,
                        len: c.sharpness.len(),
                    });
                }
            };
            let lobe = Lobe::new(kind, frame, sharpness)
                .map_err(|error| MixtureError::Lobe { component, error })?;
            weights.push(c.weight);
            lobes.push(lobe);
        }
        let mut mixture = Mixture::new(kind, weights, lobes, doc.scale)?;
        if let Some(c) = doc.colour {
            if c.amplitudes.iter().any(|a| a.len() != c.channels) {
                return Err(MixtureError::BadColour(format!(
                    "every component needs {} amplitudes",
                    c.channels
                )));
            }
            mixture = mixture.with_colour(c.channels, c.amplitudes.concat())?;
        }
        Ok(MixtureModel {
            mixture,
            fit: doc.fit,
            input: doc.input,
        })
    }

    /// Reads and validates a model file.
    pub fn load(path: impl AsRef<Path>) -> Result<Mixture, MixtureError> {
        Ok(Mixture::load_model(path)?.mixture)
    }

    /// Reads and validates a model file, keeping its `fit` and `input` records.
    pub fn load_model(path: impl AsRef<Path>) -> Result<MixtureModel, MixtureError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| MixtureError::Io(format!("{}: {e}", path.display())))?;
        Mixture::parse_model(&text)
    }

    /// Writes the model file (pretty JSON).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), MixtureError> {
        self.save_with(path, None, None)
    }

    /// Writes the model file with optional `fit` and `input` records.
    pub fn save_with(
        &self,
        path: impl AsRef<Path>,
        fit: Option<Value>,
        input: Option<Value>,
    ) -> Result<(), MixtureError> {
        let path = path.as_ref();
        let text = serde_json::to_string_pretty(&self.to_json_with(fit, input))
            .map_err(|e| MixtureError::Parse(e.to_string()))?;
        std::fs::write(path, text + "\n")
            .map_err(|e| MixtureError::Io(format!("{}: {e}", path.display())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lobes::tests::{Rng, integrate};

    fn lobes(kind: LobeKind) -> Vec<Lobe> {
        let s = match kind {
            LobeKind::Beckmann => [[0.2, 0.2], [0.05, 0.05], [1.0, 1.0]],
            LobeKind::BeckmannAniso => [[10.0, 100.0], [400.0, 50.0], [2.0, 2.0]],
            LobeKind::CosineAniso => [[10.0, 100.0], [400.0, 50.0], [2.0, 2.0]],
            _ => [[20.0; 2], [300.0; 2], [2.0; 2]],
        };
        let frames = [
            Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]).unwrap(),
            Frame::new([0.6, 0.0, 0.8], [0.0, 1.0, 0.0]).unwrap(),
            Frame::new([-0.3, 0.9, -0.3], [1.0, 0.0, 0.0]).unwrap(),
        ];
        frames
            .iter()
            .zip(s)
            .map(|(f, s)| Lobe::new(kind, *f, s).unwrap())
            .collect()
    }

    fn mixture(kind: LobeKind) -> Mixture {
        Mixture::new(kind, vec![0.5, 0.3, 0.2], lobes(kind), 2.5).unwrap()
    }

    #[test]
    fn colour_round_trips_and_evaluates_per_channel() {
        let m = mixture(LobeKind::Vmf)
            .with_colour(3, vec![1.0, 0.5, 0.0, 0.2, 0.2, 0.2, 0.0, 0.0, 3.0])
            .unwrap();
        let text = m.to_json().to_string();
        assert!(text.contains("\"version\":2"));
        let back = Mixture::from_json(&text).unwrap();
        assert_eq!(back, m);
        let d = [0.3, -0.4, 0.866];
        let mut out = [0.0; 3];
        back.value_channels(d, &mut out);
        let p: Vec<f64> = m.lobes.iter().map(|l| l.pdf(d)).collect();
        assert!((out[0] - (p[0] + 0.2 * p[1])).abs() < 1e-14 * out[0]);
        assert!((out[2] - (0.2 * p[1] + 3.0 * p[2])).abs() < 1e-14 * out[2]);
        // no colour: one channel, the value; version 1 files still load
        let plain = mixture(LobeKind::Vmf);
        let mut one = [0.0];
        plain.value_channels(d, &mut one);
        assert_eq!(one[0], plain.value(d));
        assert_eq!(plain.channels(), 1);
        assert!(plain.to_json().to_string().contains("\"version\":1"));
        // bad colour records are typed errors
        assert!(matches!(
            mixture(LobeKind::Vmf).with_colour(3, vec![1.0; 8]),
            Err(MixtureError::BadColour(_))
        ));
        assert!(matches!(
            mixture(LobeKind::Vmf).with_colour(5, vec![1.0; 15]),
            Err(MixtureError::BadColour(_))
        ));
        assert!(matches!(
            mixture(LobeKind::Vmf).with_colour(1, vec![1.0, -1.0, 0.0]),
            Err(MixtureError::BadColour(_))
        ));
        let mut doc = m.to_json();
        doc["version"] = serde_json::json!(1);
        assert!(matches!(
            Mixture::from_json(&doc.to_string()),
            Err(MixtureError::BadColour(_))
        ));
        let mut doc = m.to_json();
        doc["colour"]["amplitudes"][1] = serde_json::json!([1.0, 2.0]);
        assert!(matches!(
            Mixture::from_json(&doc.to_string()),
            Err(MixtureError::BadColour(_))
        ));
    }

    /// Mixture pdf integrated over the sphere: the sum of per-lobe quadratures in each lobe's frame.
    #[test]
    fn mixture_pdf_integrates_to_one() {
        for kind in LobeKind::ALL {
            let m = mixture(kind);
            // integrate the whole mixture in each component's frame, weighted by a partition of unity
            // (the component's share of the density), so that each quadrature only sees its own lobe's peak
            let mut total = 0.0;
            for (i, lobe) in m.lobes.iter().enumerate() {
                let share = |d: [f64; 3]| {
                    let p = m.pdf(d);
                    if p > 0.0 {
                        p * (m.weights[i] * lobe.pdf(d) / p)
                    } else {
                        0.0
                    }
                };
                total += integrate(&share, &lobe.frame, kind.is_anisotropic());
            }
            assert!((total - 1.0).abs() < 1e-6, "{kind}: {total}");
            // value integrates to scale
            let f = &m.lobes[0].frame;
            let broad = Mixture::new(
                kind,
                vec![1.0],
                vec![Lobe::new(kind, *f, m.lobes[2].sharpness).unwrap()],
                2.5,
            )
            .unwrap();
            let v = integrate(&|d| broad.value(d), f, kind.is_anisotropic());
            assert!((v - 2.5).abs() < 1e-6, "{kind}: ∫ value = {v}");
        }
    }

    #[test]
    fn sampling_picks_components_by_weight() {
        for kind in LobeKind::ALL {
            let m = Mixture::new(
                kind,
                vec![0.6, 0.0, 0.1, 0.3],
                {
                    let mut l = lobes(kind);
                    l.insert(1, l[0]);
                    l
                },
                1.0,
            )
            .unwrap();
            let mut rng = Rng(11);
            let n = 200_000;
            let mut counts = [0usize; 4];
            for _ in 0..n {
                let u = [rng.uniform(), rng.uniform(), rng.uniform()];
                counts[m.sample_component(u[0])] += 1;
                let (d, pdf) = m.sample(u);
                assert!((pdf - m.pdf(d)).abs() <= 1e-12 * pdf, "{kind}");
                assert!(pdf > 0.0 && pdf.is_finite(), "{kind}: {pdf}");
            }
            assert_eq!(counts[1], 0);
            for (c, w) in counts.iter().zip(&m.weights) {
                let p = *c as f64 / n as f64;
                let sd = (w * (1.0 - w) / n as f64).sqrt();
                assert!((p - w).abs() <= 5.0 * sd + 1e-12, "{kind}: {p} vs {w}");
            }
        }
        let m = mixture(LobeKind::Vmf);
        assert_eq!(m.sample_component(0.0), 0);
        assert_eq!(m.sample_component(0.5), 1);
        assert_eq!(m.sample_component(1.0), 2);
        assert_eq!(m.sample_component(f64::NAN), 0);
    }

    #[test]
    fn ln_pdf_is_log_sum_exp() {
        let m = mixture(LobeKind::Vmf);
        for d in [[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -1.0, 0.0]] {
            assert!((m.ln_pdf(d) - m.pdf(d).ln()).abs() < 1e-12);
        }
        // all densities underflow far from a very sharp mixture: ln_pdf stays finite
        let sharp = Mixture::new(
            LobeKind::Vmf,
            vec![1.0],
            vec![Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0, 0.0, 1.0]), [1e6; 2]).unwrap()],
            1.0,
        )
        .unwrap();
        assert_eq!(sharp.pdf([0.0, 0.0, -1.0]), 0.0);
        assert!(
            (sharp.ln_pdf([0.0, 0.0, -1.0])
                - (1e6f64.ln() - (2.0 * std::f64::consts::PI).ln() - 2e6))
                .abs()
                < 1e-6
        );
        let hemi = mixture(LobeKind::Cosine);
        let below = [0.0, 0.0, -1.0];
        assert_eq!(hemi.lobes[0].pdf(below), 0.0);
        assert!(hemi.ln_pdf([0.0, 0.0, 0.0]) == f64::NEG_INFINITY);
    }

    #[test]
    fn json_round_trip() {
        // serde_json without its `float_roundtrip` feature parses some 16-17 digit numbers 1 ulp off
        let same = |a: &Mixture, b: &Mixture| {
            let close = |x: &[f64], y: &[f64]| {
                x.len() == y.len()
                    && x.iter()
                        .zip(y)
                        .all(|(x, y)| (x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(1e-300))
            };
            a.kind == b.kind
                && a.scale == b.scale
                && close(&a.weights, &b.weights)
                && a.lobes.iter().zip(&b.lobes).all(|(p, q)| {
                    p.kind == q.kind
                        && close(&p.sharpness, &q.sharpness)
                        && close(&p.frame.axis, &q.frame.axis)
                        && close(&p.frame.tangent, &q.frame.tangent)
                        && p.frame
                            .bitangent
                            .iter()
                            .zip(&q.frame.bitangent)
                            .all(|(x, y)| (x - y).abs() <= 4.0 * f64::EPSILON)
                })
        };
        let dir = std::env::temp_dir().join(format!("sfr-mixture-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for kind in LobeKind::ALL {
            let m = mixture(kind);
            let text = m.to_json().to_string();
            assert!(same(&Mixture::from_json(&text).unwrap(), &m), "{kind}");
            let path = dir.join(format!("{kind}.json"));
            let fit = json!({"iterations": 12, "log_likelihood": -3.5});
            m.save_with(&path, Some(fit.clone()), Some(json!({"path": "x.csv"})))
                .unwrap();
            let back = Mixture::load_model(&path).unwrap();
            assert!(same(&back.mixture, &m));
            assert_eq!(back.fit, Some(fit));
            m.save(&path).unwrap();
            assert!(same(&Mixture::load(&path).unwrap(), &m));
            // a loaded model saves to the same text
            let again = Mixture::load(&path).unwrap();
            assert_eq!(
                Mixture::from_json(&again.to_json().to_string())
                    .unwrap()
                    .to_json(),
                again.to_json()
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(matches!(
            Mixture::load("/nonexistent/m.json"),
            Err(MixtureError::Io(_))
        ));
        // isotropic lobes may omit the tangent and give one sharpness value
        let text = r#"{"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf", "scale": 1,
            "components": [{"weight": 1, "axis": [0, 0, 1], "sharpness": [4]}]}"#;
        let m = Mixture::from_json(text).unwrap();
        assert_eq!(m.lobes[0].sharpness, [4.0, 4.0]);
    }

    #[test]
    fn messages_quoting_the_file_are_one_short_line() {
        // found by the mixture_json fuzz target: a format tag with line breaks was echoed whole
        let crash = r#"{"format": "sfr-m3)3a\nel\\m43ba\nel33a\n3odel", "verzsioj": 1, "kijd": "mixture", "lnts": [{"weight":[0]}]}"#;
        let e = Mixture::from_json(crash).unwrap_err();
        assert!(matches!(e, MixtureError::NotAModel(_)), "{e:?}");
        let long = "x\n".repeat(1000);
        for text in [
            format!(r#"{{"format": "{long}"}}"#),
            format!(r#"{{"format": "sfr-model", "kind": "{long}"}}"#),
            format!(
                r#"{{"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "{long}", "scale": 1, "components": []}}"#
            ),
        ] {
            let m = Mixture::from_json(&text).unwrap_err().to_string();
            assert!(!m.contains('\n') && m.chars().count() < 200, "{m}");
            let b = crate::model::BasisModel::from_json(&text)
                .unwrap_err()
                .to_string();
            assert!(!b.contains('\n') && b.chars().count() < 200, "{b}");
        }
        let unknown = crate::model::ModelError::UnknownFamily(long.clone()).to_string();
        assert!(
            !unknown.contains('\n') && unknown.chars().count() < 120,
            "{unknown}"
        );
    }

    #[test]
    fn every_validation_error() {
        let base = mixture(LobeKind::CosineAniso).to_json();
        let bad = |f: &dyn Fn(&mut Value)| {
            let mut v = base.clone();
            f(&mut v);
            Mixture::from_json(&v.to_string()).unwrap_err()
        };
        let c0 = "/components/0";
        let set = |v: &mut Value, p: &str, x: Value| *v.pointer_mut(p).unwrap() = x;
        assert!(matches!(
            bad(&|v| set(v, "/format", json!("other"))),
            MixtureError::NotAModel(_)
        ));
        assert!(matches!(
            bad(&|v| set(v, "/version", json!(3))),
            MixtureError::UnsupportedVersion(3)
        ));
        assert!(matches!(
            bad(&|v| set(v, "/kind", json!("basis"))),
            MixtureError::UnsupportedKind(_)
        ));
        let e = bad(&|v| set(v, "/lobe", json!("phong")));
        assert!(
            matches!(e, MixtureError::UnknownLobe(_)) && e.to_string().contains("gaussian-a"),
            "{e}"
        );
        assert!(matches!(
            bad(&|v| set(v, "/components", json!([]))),
            MixtureError::Empty
        ));
        assert!(matches!(
            bad(&|v| set(v, "/components/0/weight", json!(-0.1))),
            MixtureError::BadWeight { component: 0, .. }
        ));
        assert!(matches!(
            bad(&|v| set(v, "/components/1/weight", json!(0.31))),
            MixtureError::WeightSum(_)
        ));
        // within 1e-9 is accepted
        let mut v = base.clone();
        set(&mut v, "/components/1/weight", json!(0.3 + 5e-10));
        assert!(Mixture::from_json(&v.to_string()).is_ok());
        assert!(matches!(
            bad(&|v| set(v, "/scale", json!(-1.0))),
            MixtureError::BadScale(_)
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/axis"), json!([0.0, 0.0, 1.1]))),
            MixtureError::NonUnitAxis { component: 0, .. }
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/tangent"), json!([0.0, 0.6, 0.8]))),
            MixtureError::BadTangent { component: 0 }
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/tangent"), json!([2.0, 0.0, 0.0]))),
            MixtureError::BadTangent { component: 0 }
        ));
        assert!(matches!(
            bad(&|v| {
                v.pointer_mut(c0)
                    .unwrap()
                    .as_object_mut()
                    .unwrap()
                    .remove("tangent");
            }),
            MixtureError::BadTangent { component: 0 }
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/sharpness"), json!([1.0]))),
            MixtureError::SharpnessLength {
                component: 0,
                len: 1
            }
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/sharpness"), json!([1.0, 2e6]))),
            MixtureError::Lobe {
                component: 0,
                error: LobeError::SharpnessOutOfRange { .. }
            }
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/sharpness"), json!([1.0, -1.0]))),
            MixtureError::Lobe { .. }
        ));
        // JSON has no NaN or infinity: 1e999 is rejected by the parser, null by the structure
        let text = base
            .to_string()
            .replacen("\"scale\":2.5", "\"scale\":1e999", 1);
        assert!(
            matches!(Mixture::from_json(&text), Err(MixtureError::Parse(_))),
            "{text}"
        );
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/axis"), json!([null, 0.0, 1.0]))),
            MixtureError::Parse(_)
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/weight"), json!("half"))),
            MixtureError::Parse(_)
        ));
        assert!(matches!(
            Mixture::from_json("{"),
            Err(MixtureError::Parse(_))
        ));
        assert!(matches!(
            Mixture::from_json("{\"a\": 1}"),
            Err(MixtureError::NotAModel(_))
        ));
        // isotropic kinds: two different sharpness values are a length/shape error
        let iso = mixture(LobeKind::Vmf).to_json();
        let mut v = iso.clone();
        set(&mut v, "/components/0/sharpness", json!([1.0, 2.0]));
        assert!(matches!(
            Mixture::from_json(&v.to_string()),
            Err(MixtureError::SharpnessLength { .. })
        ));
        // constructor errors
        let l = lobes(LobeKind::Vmf);
        assert!(matches!(
            Mixture::new(LobeKind::Vmf, vec![1.0], l.clone(), 1.0),
            Err(MixtureError::LengthMismatch { .. })
        ));
        assert!(matches!(
            Mixture::new(LobeKind::Cosine, vec![0.5, 0.3, 0.2], l.clone(), 1.0),
            Err(MixtureError::KindMismatch { .. })
        ));
        assert!(matches!(
            Mixture::new(LobeKind::Vmf, vec![0.5, f64::NAN, 0.2], l.clone(), 1.0),
            Err(MixtureError::BadWeight { .. })
        ));
        assert!(matches!(
            Mixture::new(LobeKind::Vmf, vec![0.5, 0.3, 0.2], l, f64::INFINITY),
            Err(MixtureError::BadScale(_))
        ));
        assert!(matches!(
            Mixture::new(LobeKind::Vmf, vec![], vec![], 1.0),
            Err(MixtureError::Empty)
        ));
        for e in [
            MixtureError::Empty,
            MixtureError::WeightSum(0.9),
            MixtureError::BadTangent { component: 2 },
        ] {
            assert!(!e.to_string().contains('\n'));
        }
    }
}

/// A [`Mixture`] with every lobe's normalization precomputed and zero-weight components dropped, for evaluating
/// many unit directions: [`PreparedMixture::value_unit`] equals [`Mixture::value`] at unit directions.
///
/// ```
/// use sfr_core::lobes::{Frame, Lobe, LobeKind};
/// use sfr_core::mixture::Mixture;
/// let lobe = |z: f64| Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0, 0.6, z]), [8.0, 8.0]).unwrap();
/// let m = Mixture::new(LobeKind::Vmf, vec![0.25, 0.75], vec![lobe(0.8), lobe(-0.8)], 2.0)?;
/// let d = [0.0, 0.0, 1.0];
/// assert!((m.prepared().value_unit(d) - m.value(d)).abs() < 1e-14 * m.value(d));
/// # Ok::<(), sfr_core::mixture::MixtureError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedMixture {
    terms: Vec<(f64, crate::lobes::PreparedLobe)>,
    scale: f64,
}

impl PreparedMixture {
    /// The mixture density at a unit direction.
    #[inline]
    pub fn pdf_unit(&self, d: [f64; 3]) -> f64 {
        self.terms
            .iter()
            .map(|(w, l)| w * l.ln_pdf_unit(d).exp())
            .sum()
    }

    /// `scale · pdf` at a unit direction: the represented function.
    #[inline]
    pub fn value_unit(&self, d: [f64; 3]) -> f64 {
        self.scale * self.pdf_unit(d)
    }
}
