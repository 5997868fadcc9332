//! The mixture model file (`kind: mixture`): a [`Mixture`] of one lobe kind as JSON.
//!
//! ```json
//! {"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf",
//!  "components": [{"weight": 0.7, "axis": [0, 0, 1], "tangent": [1, 0, 0], "sharpness": [12.0, 12.0]}, ...],
//!  "scale": 3.2, "fit": {...}, "input": {...}}
//! ```
//!
//! A colour mixture (version [`COLOUR_VERSION`], 2) adds `"colour": {"channels": 3, "amplitudes": [[r, g, b],
//! ...]}`, one row per component ([`sfr_core::mixture::Colour`]); files of version 1 (no colour) still load.
//!
//! The bitangent is not stored: it is `axis × tangent` (as for every frame built by [`Frame::new`] and
//! [`Frame::from_axis`], so those round-trip bit for bit). `fit` and `input` are optional free-form records.
//! Loading checks the format tag, version and kind, the lobe name, that every number is finite, that the
//! weights are non-negative and sum to 1 within [`WEIGHT_SUM_TOLERANCE`](sfr_core::mixture::WEIGHT_SUM_TOLERANCE), that every axis has unit length
//! within [`AXIS_TOLERANCE`] and the tangent is a unit vector orthogonal to it within the same tolerance (it
//! may be omitted for isotropic lobes), and each sharpness against the lobe's range; each failure is a
//! [`ModelError`] (the checks of the mixture itself [`ModelError::Mixture`]).
//!
//! ```
//! use sfr_core::lobes::{Frame, Lobe, LobeKind};
//! use sfr_core::mixture::Mixture;
//! let lobe = |axis| Lobe::new(LobeKind::Vmf, Frame::from_axis(axis), [20.0, 20.0]).unwrap();
//! let m = Mixture::new(LobeKind::Vmf, vec![0.25, 0.75], vec![lobe([0.0, 0.0, 1.0]), lobe([1.0, 0.0, 0.0])], 2.0)?;
//! let back = sfr_io::mixture::from_json(&sfr_io::mixture::to_json(&m).to_string())?;
//! assert_eq!(back, m);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::model::{FORMAT, ModelError, VERSION};
use serde::Deserialize;
use serde_json::{Value, json};
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::{AXIS_TOLERANCE, Mixture, MixtureError};
use std::path::Path;

/// The model format version of a mixture file with colour (one without it is written as
/// [`crate::model::VERSION`]); both are read.
pub const COLOUR_VERSION: u32 = 2;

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

/// The model document (without `fit` and `input` records).
pub fn to_json(mixture: &Mixture) -> Value {
    to_json_with(mixture, None, None)
}

/// The model document with optional `fit` and `input` records.
pub fn to_json_with(mixture: &Mixture, fit: Option<Value>, input: Option<Value>) -> Value {
    let components: Vec<Value> = mixture
        .weights
        .iter()
        .zip(&mixture.lobes)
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
        "version": if mixture.colour.is_some() { COLOUR_VERSION } else { VERSION },
        "kind": "mixture",
        "lobe": mixture.kind.name(),
        "components": components,
        "scale": mixture.scale,
    });
    if let Some(c) = &mixture.colour {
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
pub fn from_json(text: &str) -> Result<Mixture, ModelError> {
    Ok(parse(text)?.mixture)
}

/// Parses and validates a model document, keeping its `fit` and `input` records.
pub fn parse(text: &str) -> Result<MixtureModel, ModelError> {
    let value: Value = serde_json::from_str(text).map_err(|e| ModelError::Parse(e.to_string()))?;
    from_value(value)
}

/// [`parse`] of a JSON value.
pub(crate) fn from_value(value: Value) -> Result<MixtureModel, ModelError> {
    match value.get("format").and_then(Value::as_str) {
        Some(FORMAT) => {}
        Some(other) => return Err(ModelError::NotAModel(other.to_owned())),
        None => return Err(ModelError::NotAModel("none".to_owned())),
    }
    if let Some(v) = value.get("version").and_then(Value::as_u64)
        && v != u64::from(VERSION)
        && v != u64::from(COLOUR_VERSION)
    {
        return Err(ModelError::UnsupportedVersion(
            u32::try_from(v).unwrap_or(u32::MAX),
        ));
    }
    if let Some(k) = value.get("kind").and_then(Value::as_str)
        && k != "mixture"
    {
        return Err(ModelError::UnsupportedKind(k.to_owned()));
    }
    let doc: Document =
        serde_json::from_value(value).map_err(|e| ModelError::Parse(e.to_string()))?;
    debug_assert!(doc.format == FORMAT && doc.kind == "mixture");
    Ok(build(doc)?)
}

/// The mixture of a parsed document whose format, version and kind were checked.
fn build(doc: Document) -> Result<MixtureModel, MixtureError> {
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
pub fn load(path: impl AsRef<Path>) -> Result<Mixture, ModelError> {
    Ok(load_model(path)?.mixture)
}

/// Reads and validates a model file, keeping its `fit` and `input` records.
pub fn load_model(path: impl AsRef<Path>) -> Result<MixtureModel, ModelError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
    parse(&text)
}

/// Writes the model file (pretty JSON).
pub fn save(mixture: &Mixture, path: impl AsRef<Path>) -> Result<(), ModelError> {
    save_with(mixture, path, None, None)
}

/// Writes the model file with optional `fit` and `input` records.
pub fn save_with(
    mixture: &Mixture,
    path: impl AsRef<Path>,
    fit: Option<Value>,
    input: Option<Value>,
) -> Result<(), ModelError> {
    let path = path.as_ref();
    let text = serde_json::to_string_pretty(&to_json_with(mixture, fit, input))
        .map_err(|e| ModelError::Parse(e.to_string()))?;
    std::fs::write(path, text + "\n").map_err(|e| ModelError::io(path, e))
}
#[cfg(test)]
mod tests {
    use super::*;
    use sfr_core::lobes::LobeError;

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
        let text = to_json(&m).to_string();
        assert!(text.contains("\"version\":2"));
        let back = from_json(&text).unwrap();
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
        assert!(to_json(&plain).to_string().contains("\"version\":1"));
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
        let mut doc = to_json(&m);
        doc["version"] = serde_json::json!(1);
        assert!(matches!(
            from_json(&doc.to_string()),
            Err(ModelError::Mixture(MixtureError::BadColour(_)))
        ));
        let mut doc = to_json(&m);
        doc["colour"]["amplitudes"][1] = serde_json::json!([1.0, 2.0]);
        assert!(matches!(
            from_json(&doc.to_string()),
            Err(ModelError::Mixture(MixtureError::BadColour(_)))
        ));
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
            let text = to_json(&m).to_string();
            assert!(same(&from_json(&text).unwrap(), &m), "{kind}");
            let path = dir.join(format!("{kind}.json"));
            let fit = json!({"iterations": 12, "log_likelihood": -3.5});
            save_with(&m, &path, Some(fit.clone()), Some(json!({"path": "x.csv"}))).unwrap();
            let back = load_model(&path).unwrap();
            assert!(same(&back.mixture, &m));
            assert_eq!(back.fit, Some(fit));
            save(&m, &path).unwrap();
            assert!(same(&load(&path).unwrap(), &m));
            // a loaded model saves to the same text
            let again = load(&path).unwrap();
            assert_eq!(
                to_json(&from_json(&to_json(&again).to_string()).unwrap()),
                to_json(&again)
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(matches!(
            load("/nonexistent/m.json"),
            Err(ModelError::Io { .. })
        ));
        // isotropic lobes may omit the tangent and give one sharpness value
        let text = r#"{"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf", "scale": 1,
            "components": [{"weight": 1, "axis": [0, 0, 1], "sharpness": [4]}]}"#;
        let m = from_json(text).unwrap();
        assert_eq!(m.lobes[0].sharpness, [4.0, 4.0]);
    }

    #[test]
    fn messages_quoting_the_file_are_one_short_line() {
        // found by the mixture_json fuzz target: a format tag with line breaks was echoed whole
        let crash = r#"{"format": "sfr-m3)3a\nel\\m43ba\nel33a\n3odel", "verzsioj": 1, "kijd": "mixture", "lnts": [{"weight":[0]}]}"#;
        let e = from_json(crash).unwrap_err();
        assert!(matches!(e, ModelError::NotAModel(_)), "{e:?}");
        let long = "x\n".repeat(1000);
        for text in [
            format!(r#"{{"format": "{long}"}}"#),
            format!(r#"{{"format": "sfr-model", "kind": "{long}"}}"#),
            format!(
                r#"{{"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "{long}", "scale": 1, "components": []}}"#
            ),
        ] {
            let m = from_json(&text).unwrap_err().to_string();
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
        let base = to_json(&mixture(LobeKind::CosineAniso));
        let bad = |f: &dyn Fn(&mut Value)| {
            let mut v = base.clone();
            f(&mut v);
            from_json(&v.to_string()).unwrap_err()
        };
        let c0 = "/components/0";
        let set = |v: &mut Value, p: &str, x: Value| *v.pointer_mut(p).unwrap() = x;
        assert!(matches!(
            bad(&|v| set(v, "/format", json!("other"))),
            ModelError::NotAModel(_)
        ));
        assert!(matches!(
            bad(&|v| set(v, "/version", json!(3))),
            ModelError::UnsupportedVersion(3)
        ));
        assert!(matches!(
            bad(&|v| set(v, "/kind", json!("basis"))),
            ModelError::UnsupportedKind(_)
        ));
        let e = bad(&|v| set(v, "/lobe", json!("phong")));
        assert!(
            matches!(e, ModelError::Mixture(MixtureError::UnknownLobe(_)))
                && e.to_string().contains("gaussian-a"),
            "{e}"
        );
        assert!(matches!(
            bad(&|v| set(v, "/components", json!([]))),
            ModelError::Mixture(MixtureError::Empty)
        ));
        assert!(matches!(
            bad(&|v| set(v, "/components/0/weight", json!(-0.1))),
            ModelError::Mixture(MixtureError::BadWeight { component: 0, .. })
        ));
        assert!(matches!(
            bad(&|v| set(v, "/components/1/weight", json!(0.31))),
            ModelError::Mixture(MixtureError::WeightSum(_))
        ));
        // within 1e-9 is accepted
        let mut v = base.clone();
        set(&mut v, "/components/1/weight", json!(0.3 + 5e-10));
        assert!(from_json(&v.to_string()).is_ok());
        assert!(matches!(
            bad(&|v| set(v, "/scale", json!(-1.0))),
            ModelError::Mixture(MixtureError::BadScale(_))
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/axis"), json!([0.0, 0.0, 1.1]))),
            ModelError::Mixture(MixtureError::NonUnitAxis { component: 0, .. })
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/tangent"), json!([0.0, 0.6, 0.8]))),
            ModelError::Mixture(MixtureError::BadTangent { component: 0 })
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/tangent"), json!([2.0, 0.0, 0.0]))),
            ModelError::Mixture(MixtureError::BadTangent { component: 0 })
        ));
        assert!(matches!(
            bad(&|v| {
                v.pointer_mut(c0)
                    .unwrap()
                    .as_object_mut()
                    .unwrap()
                    .remove("tangent");
            }),
            ModelError::Mixture(MixtureError::BadTangent { component: 0 })
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/sharpness"), json!([1.0]))),
            ModelError::Mixture(MixtureError::SharpnessLength {
                component: 0,
                len: 1
            })
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/sharpness"), json!([1.0, 2e6]))),
            ModelError::Mixture(MixtureError::Lobe {
                component: 0,
                error: LobeError::SharpnessOutOfRange { .. }
            })
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/sharpness"), json!([1.0, -1.0]))),
            ModelError::Mixture(MixtureError::Lobe { .. })
        ));
        // JSON has no NaN or infinity: 1e999 is rejected by the parser, null by the structure
        let text = base
            .to_string()
            .replacen("\"scale\":2.5", "\"scale\":1e999", 1);
        assert!(
            matches!(from_json(&text), Err(ModelError::Parse(_))),
            "{text}"
        );
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/axis"), json!([null, 0.0, 1.0]))),
            ModelError::Parse(_)
        ));
        assert!(matches!(
            bad(&|v| set(v, &format!("{c0}/weight"), json!("half"))),
            ModelError::Parse(_)
        ));
        assert!(matches!(from_json("{"), Err(ModelError::Parse(_))));
        assert!(matches!(
            from_json("{\"a\": 1}"),
            Err(ModelError::NotAModel(_))
        ));
        // isotropic kinds: two different sharpness values are a length/shape error
        let iso = to_json(&mixture(LobeKind::Vmf));
        let mut v = iso.clone();
        set(&mut v, "/components/0/sharpness", json!([1.0, 2.0]));
        assert!(matches!(
            from_json(&v.to_string()),
            Err(ModelError::Mixture(MixtureError::SharpnessLength { .. }))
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
