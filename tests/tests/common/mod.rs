//! Shared helpers of the comparison tests: the reference data, tolerances, and direction sets.
#![allow(dead_code, reason = "each test binary uses a part of the helpers")]

use serde_json::Value;
use sfr_core::{Domain, Family};
use std::path::PathBuf;

/// Every tolerance of the comparison tests, each with its reason (libm test-crate style).
pub mod tol {
    /// f64 generated or runtime code against the 50-digit mpmath reference, absolute, for values of size up to
    /// about 10 (degree <= 12). The bound; rounding of ~30 folded operations stays near 1e-15.
    pub const F64_ABS: f64 = 1e-13;
    /// f32 generated code against the reference, absolute (issue bound; f32 epsilon is 1.2e-7 and values are
    /// O(1), degree <= 10 accumulates some tens of ulps).
    pub const F32_ABS: f64 = 1e-5;
    /// Generated against runtime recurrence in f64: two independent f64 evaluations, each within ~1e-14.
    pub const GENERATED_VS_RUNTIME: f64 = 1e-13;
    /// Orthonormality by exact quadrature in f64: quadrature sums of ~1e4 terms of size O(1).
    pub const GRAM_F64: f64 = 1e-12;
    /// Relative tolerance for flagging a seed-table entry as disagreeing with the definition: the table's
    /// expressions are exact, so a correct entry agrees to rounding (1e-14); a typo differs by O(1).
    pub const SEED_TABLE_REL: f64 = 1e-9;
}

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// One family's reference values (`scripts/reference_values.py`, committed as `tests/data/reference_values.json`).
pub struct Reference {
    pub index: Vec<(u32, i32)>,
    pub directions: Vec<[f64; 3]>,
    pub values: Vec<Vec<f64>>,
}

pub fn reference(family: &str) -> Reference {
    let path = root().join("tests/data/reference_values.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let json: Value = serde_json::from_str(&text).expect("reference JSON");
    let f = &json["families"][family];
    assert!(f.is_object(), "no reference for {family}");
    let num = |v: &Value| v.as_f64().expect("number");
    Reference {
        index: f["index"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p[0].as_u64().unwrap() as u32, p[1].as_i64().unwrap() as i32))
            .collect(),
        directions: f["directions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| [num(&d[0]), num(&d[1]), num(&d[2])])
            .collect(),
        values: f["values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(num).collect())
            .collect(),
    }
}

/// Deterministic pseudo-random unit directions, uniform in a family's domain (sfr-core's SplitMix64).
pub fn directions(domain: Domain, n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = sfr_core::rng::SplitMix64::new(seed);
    (0..n)
        .map(|_| match domain {
            Domain::Sphere => rng.unit_vector(),
            Domain::UpperHemisphere => rng.upper_unit_vector(),
        })
        .collect()
}

/// The families with a reference of their own (h4 and h6 are checked through hbasis).
pub const REFERENCE_FAMILIES: [Family; 7] = [
    Family::Sh,
    Family::Hsh,
    Family::HBasis,
    Family::Zernike,
    Family::Makhotkin,
    Family::MakhotkinOrthogonal,
    Family::MakhotkinModified,
];
