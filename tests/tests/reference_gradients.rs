//! Surface gradients of the generated code (`Basis::eval_gradient`, `Basis::eval_gradient_f32`) against the
//! independent mpmath reference gradients (`scripts/reference_gradients.py`, committed as
//! `tests/data/reference_gradients.json`): every family, every degree 0..=10, every stored direction.
//!
//! The reference is the surface gradient `(df/dθ) e_θ + (1/sin θ)(df/dφ) e_φ` of the definitions in
//! docs/BASES.md, differentiated by mpmath at 110 digits and cross-checked by a second, Cartesian route, each
//! component rounded to the nearest double. The directions are a subset of `reference_values.json`'s: random
//! ones, next to the poles (θ ≈ 1.5e-8 and 1.4e-6, not at them) and for `sh` one on the equator; the
//! hemispherical families keep z > 1e-3, away from the horizon where some gradients are unbounded.
//!
//! Errors are measured per function as the Euclidean length of the difference vector, relative to
//! `max(1, |g|)` and to `(l + 1)²` (a gradient of degree l is about l times the value, and the generated
//! programs for it have O(l) steps, each with its rounding): `|g_lib - g_ref| <= C eps (l + 1)² max(1, |g_ref|)`.
//! The largest observed error, as a fraction of that tolerance, is printed (`--nocapture`).

mod common;

use common::{REFERENCE_FAMILIES, root};
use serde_json::Value;
use sfr_core::{Basis, BasisError, Family};

/// Tolerances, each with its reason.
mod tol {
    /// f64 against the reference: `F64 * (l + 1)² * max(1, |g|)`, so 4.8e-13 relative at degree 10. The
    /// values of the same programs are within ~1e-15 (`reference.rs`); their derivatives carry that rounding
    /// amplified by the ~l-fold growth of each differentiated step, and next to the pole the projection onto
    /// the tangent plane cancels (the tangent part of a gradient is computed as `∇F - (∇F · d) d`, so its
    /// error is at the scale of `|∇F|`: sh (10, 0) has gz = 1.6e-14 there, computed as 2.8e-14). Observed:
    /// at most 0.13 of this, 6.4e-14 relative, at makhotkin-modified (10, 10) next to the pole, where the
    /// gradient is 1.7e6 (the `1/sin θ` of its discontinuous azimuth); elsewhere at most 4.1e-14 relative.
    /// The code is deterministic (no FMA contraction, no libm), so the margin covers changes to the
    /// generated programs, not platforms.
    pub const F64: f64 = 4e-15;
    /// f32 against the f64 reference, at the f32-rounded direction: `F32 * (l + 1)² * max(1, |g|)` (6e-5
    /// relative at degree 10). Two parts: f32 arithmetic (eps 1.2e-7, amplified as for f64) and the move of
    /// the direction by rounding it to f32 (up to 6e-8 per component), which changes a degree-l gradient by
    /// about l² |g| times that. Observed: at most 0.44 of this (2.7e-5 relative, makhotkin-modified (10, 10)
    /// next to the pole, of which 1.1e-5 is the moved direction); elsewhere at most 1.4e-5 relative (hsh (10,
    /// -1)), 0.24 of it.
    pub const F32: f64 = 5e-7;
    /// The values returned next to the gradients against `Basis::eval` at the same direction, absolute (the
    /// tolerance of `reference.rs` for values against the reference: both are within it; observed: equal).
    pub const VALUES_F64: f64 = 1e-13;
    /// The same in f32 against `Basis::eval_f32` (`reference.rs`'s f32 tolerance).
    pub const VALUES_F32: f64 = 1e-5;
}

/// The API under test, in one place.
fn gradient_f64(
    basis: &Basis,
    d: [f64; 3],
    values: &mut [f64],
    gradients: &mut [[f64; 3]],
) -> Result<(), BasisError> {
    basis.eval_gradient(d, values, gradients)
}

fn gradient_f32(
    basis: &Basis,
    d: [f32; 3],
    values: &mut [f32],
    gradients: &mut [[f32; 3]],
) -> Result<(), BasisError> {
    basis.eval_gradient_f32(d, values, gradients)
}

/// One family's reference gradients.
struct Reference {
    index: Vec<(u32, i32)>,
    directions: Vec<[f64; 3]>,
    /// `gradients[direction][function]`, in `index` order.
    gradients: Vec<Vec<[f64; 3]>>,
}

fn document() -> Value {
    let path = root().join("tests/data/reference_gradients.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("reference gradients JSON")
}

fn triple(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("a triple");
    assert_eq!(a.len(), 3, "a triple: {v}");
    [0, 1, 2].map(|i| a[i].as_f64().expect("a number"))
}

fn reference(json: &Value, family: Family) -> Reference {
    let f = &json["families"][family.name()];
    assert!(f.is_object(), "no reference gradients for {family}");
    let r = Reference {
        index: f["index"]
            .as_array()
            .expect("index")
            .iter()
            .map(|p| {
                (
                    u32::try_from(p[0].as_u64().expect("l")).unwrap(),
                    i32::try_from(p[1].as_i64().expect("m")).unwrap(),
                )
            })
            .collect(),
        directions: f["directions"]
            .as_array()
            .expect("directions")
            .iter()
            .map(triple)
            .collect(),
        gradients: f["gradients"]
            .as_array()
            .expect("gradients")
            .iter()
            .map(|row| row.as_array().expect("a row").iter().map(triple).collect())
            .collect(),
    };
    assert_eq!(
        r.gradients.len(),
        r.directions.len(),
        "{family}: one row per direction"
    );
    for row in &r.gradients {
        assert_eq!(
            row.len(),
            r.index.len(),
            "{family}: one gradient per function"
        );
    }
    r
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn diff(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The basis' (l, m) order must be the reference's prefix: the comparisons below are by position.
fn check_index(family: Family, degree: u32, basis: &Basis, r: &Reference) {
    assert!(
        basis.len() <= r.index.len(),
        "{family} L={degree}: {} functions, the reference has {}",
        basis.len(),
        r.index.len()
    );
    for k in 0..basis.len() {
        assert_eq!(
            basis.lm(k),
            r.index[k],
            "{family} L={degree}: function {k} is {:?} in the library but {:?} in reference_gradients.json \
             (index order of docs/BASES.md)",
            basis.lm(k),
            r.index[k]
        );
    }
}

/// The worst error relative to the tolerance, and where.
#[derive(Default)]
struct Worst {
    ratio: f64,
    at: String,
}

impl Worst {
    fn offer(&mut self, ratio: f64, at: impl FnOnce() -> String) {
        if ratio > self.ratio || self.at.is_empty() {
            self.ratio = ratio;
            self.at = at();
        }
    }
}

/// Every disagreement is collected (at most this many printed), so that one run reports all of them.
const MAX_REPORTED: usize = 40;

fn finish(what: &str, per_family: &[(Family, Worst, f64)], failures: &[String], total: usize) {
    for (family, worst, rel) in per_family {
        println!(
            "{what} {family}: largest error {:.3e} of the tolerance (largest |diff| / max(1, |g|) {rel:.3e}), at {}",
            worst.ratio, worst.at
        );
    }
    let worst = per_family
        .iter()
        .max_by(|a, b| a.1.ratio.total_cmp(&b.1.ratio))
        .map(|w| &w.1)
        .expect("families");
    println!(
        "{what}: {total} gradients compared; largest error {:.3e} of the tolerance, at {}",
        worst.ratio, worst.at
    );
    if !failures.is_empty() {
        let shown = failures.len().min(MAX_REPORTED);
        panic!(
            "{what}: {} of {total} gradients outside the tolerance (first {shown}):\n{}",
            failures.len(),
            failures[..shown].join("\n")
        );
    }
}

#[test]
fn reference_file_covers_every_family_to_degree_10() {
    let json = document();
    assert_eq!(json["max_degree"].as_u64(), Some(10));
    assert_eq!(
        json["max_degree"].as_u64(),
        Some(u64::from(sfr_core::GENERATED_MAX_DEGREE))
    );
    assert_eq!(json["dps"].as_u64(), Some(50));
    for family in REFERENCE_FAMILIES {
        let r = reference(&json, family);
        assert!(
            r.directions.len() >= 8,
            "{family}: {} directions",
            r.directions.len()
        );
        let full = Basis::new(family, 10).unwrap();
        assert_eq!(full.len(), r.index.len(), "{family}: degree-10 count");
        check_index(family, 10, &full, &r);
        for d in &r.directions {
            assert!(
                (norm(*d) - 1.0).abs() < 1e-15,
                "{family}: {d:?} is not unit"
            );
            if family != Family::Sh {
                assert!(d[2] > 1e-3, "{family}: {d:?} too close to the horizon");
            }
        }
        // the reference is tangent to the sphere
        for (d, row) in r.directions.iter().zip(&r.gradients) {
            for (g, lm) in row.iter().zip(&r.index) {
                let radial = g[0] * d[0] + g[1] * d[1] + g[2] * d[2];
                assert!(
                    radial.abs() <= 1e-15 * norm(*g).max(1.0),
                    "{family} {lm:?} at {d:?}: reference not tangent ({radial:e})"
                );
            }
        }
    }
}

#[test]
fn f64_gradients_match_reference_for_every_family_and_degree() {
    let json = document();
    let (mut per_family, mut failures, mut total) = (Vec::new(), Vec::new(), 0);
    let mut worst_values = 0.0f64;
    for family in REFERENCE_FAMILIES {
        let r = reference(&json, family);
        let (mut worst, mut worst_rel) = (Worst::default(), 0.0f64);
        for degree in 0..=sfr_core::GENERATED_MAX_DEGREE {
            let basis = Basis::new(family, degree).unwrap();
            check_index(family, degree, &basis, &r);
            let n = basis.len();
            let (mut values, mut grads, mut plain) =
                (vec![0.0; n], vec![[0.0; 3]; n], vec![0.0; n]);
            for (d, want) in r.directions.iter().zip(&r.gradients) {
                gradient_f64(&basis, *d, &mut values, &mut grads)
                    .unwrap_or_else(|e| panic!("{family} L={degree} at {d:?}: {e}"));
                basis.eval(*d, &mut plain).unwrap();
                for k in 0..n {
                    worst_values = worst_values.max((values[k] - plain[k]).abs());
                    assert!(
                        (values[k] - plain[k]).abs() <= tol::VALUES_F64,
                        "{family} L={degree} {:?} at {d:?}: value {} from eval_gradient, {} from eval",
                        basis.lm(k),
                        values[k],
                        plain[k]
                    );
                    let (l, m) = basis.lm(k);
                    let scale = norm(want[k]).max(1.0);
                    let bound = tol::F64 * f64::from((l + 1) * (l + 1)) * scale;
                    let err = norm(diff(grads[k], want[k]));
                    total += 1;
                    let ratio = err / bound;
                    let at = || {
                        format!(
                            "{family} L={degree} (l, m) = ({l}, {m}) at {d:?}: got {:?}, reference {:?}, |diff| {err:.3e}, \
                             tolerance {bound:.3e}",
                            grads[k], want[k]
                        )
                    };
                    worst.offer(ratio, at);
                    worst_rel = worst_rel.max(err / scale);
                    if err.is_nan() || err > bound {
                        failures.push(at());
                    }
                }
            }
        }
        per_family.push((family, worst, worst_rel));
    }
    println!("f64 values from eval_gradient vs eval: max |diff| {worst_values:.3e}");
    finish("f64 gradients", &per_family, &failures, total);
}

#[test]
fn f32_gradients_match_reference_for_every_family_and_degree() {
    let json = document();
    let (mut per_family, mut failures, mut total) = (Vec::new(), Vec::new(), 0);
    let mut worst_values = 0.0f64;
    for family in REFERENCE_FAMILIES {
        let r = reference(&json, family);
        let (mut worst, mut worst_rel) = (Worst::default(), 0.0f64);
        for degree in 0..=sfr_core::GENERATED_MAX_DEGREE {
            let basis = Basis::new(family, degree).unwrap();
            check_index(family, degree, &basis, &r);
            let n = basis.len();
            let (mut values, mut grads, mut plain) =
                (vec![0.0f32; n], vec![[0.0f32; 3]; n], vec![0.0f32; n]);
            for (d, want) in r.directions.iter().zip(&r.gradients) {
                // the reference is at the f64 direction; rounding it to f32 moves it by up to 6e-8, which
                // the tolerance covers
                let d32 = d.map(|c| c as f32);
                gradient_f32(&basis, d32, &mut values, &mut grads)
                    .unwrap_or_else(|e| panic!("{family} L={degree} f32 at {d:?}: {e}"));
                basis.eval_f32(d32, &mut plain).unwrap();
                for k in 0..n {
                    let dv = (f64::from(values[k]) - f64::from(plain[k])).abs();
                    worst_values = worst_values.max(dv);
                    assert!(
                        dv <= tol::VALUES_F32,
                        "{family} L={degree} {:?} f32 at {d:?}: value {} from eval_gradient_f32, {} from eval_f32",
                        basis.lm(k),
                        values[k],
                        plain[k]
                    );
                    let (l, m) = basis.lm(k);
                    let got = grads[k].map(f64::from);
                    let scale = norm(want[k]).max(1.0);
                    let bound = tol::F32 * f64::from((l + 1) * (l + 1)) * scale;
                    let err = norm(diff(got, want[k]));
                    total += 1;
                    let ratio = err / bound;
                    let at = || {
                        format!(
                            "{family} L={degree} (l, m) = ({l}, {m}) f32 at {d:?}: got {got:?}, reference {:?}, \
                             |diff| {err:.3e}, tolerance {bound:.3e}",
                            want[k]
                        )
                    };
                    worst.offer(ratio, at);
                    worst_rel = worst_rel.max(err / scale);
                    if err.is_nan() || err > bound {
                        failures.push(at());
                    }
                }
            }
        }
        per_family.push((family, worst, worst_rel));
    }
    println!("f32 values from eval_gradient_f32 vs eval_f32: max |diff| {worst_values:.3e}");
    finish("f32 gradients", &per_family, &failures, total);
}
