//! Property tests (proptest, bounded case counts): the readers never panic on arbitrary input and return only
//! finite data, and the numerical APIs answer any finite input, huge and tiny magnitudes included, with finite
//! values or a typed error. The fuzz targets (`fuzz/`, docs/RELIABILITY.md) check the readers far longer;
//! these run with `cargo test`.

use proptest::prelude::*;
use proptest::test_runner::Config;
use sfr_core::batch::{BatchError, UnitDirs};
use sfr_core::image::{EquirectConvention, Projection};
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::Mixture;
use sfr_core::{Basis, BasisBlocks, BasisError, Family, Samples, parse_direction, unit_direction};
use sfr_fit::{FitMethod, FitOptions, fit};
use sfr_io::ReadLimits;
use sfr_io::image::ImageFormat;
use sfr_io::model::BasisModel;

/// Small limits: the readers' work stays bounded whatever a mutated header claims.
const LIMITS: ReadLimits = ReadLimits {
    max_pixels: 1 << 16,
    max_line_bytes: 1 << 10,
};

fn config(cases: u32) -> Config {
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}

/// Any finite `f64`: zero, subnormal, normal of either sign, from `5e-324` to `f64::MAX`, and plain values.
fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    prop_oneof![
        POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO,
        -2.0..2.0f64,
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(5e-324),
        Just(0.0),
    ]
}

fn direction() -> impl Strategy<Value = [f64; 3]> {
    [finite(), finite(), finite()]
}

fn family() -> impl Strategy<Value = Family> {
    proptest::sample::select(Family::ALL.to_vec())
}

fn kind() -> impl Strategy<Value = LobeKind> {
    proptest::sample::select(LobeKind::ALL.to_vec())
}

fn is_unit(d: [f64; 3], tol: f64) -> bool {
    d.iter().all(|c| c.is_finite())
        && ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - 1.0).abs() <= tol
}

const EXR_SEED: &[u8] = include_bytes!("../../fuzz/corpus/decode_exr/rgb_half_zip_8x4.exr");
const EXR_SEED_FLAT: &[u8] = include_bytes!("../../fuzz/corpus/decode_exr/rgb_float_none_4x2.exr");
const HDR_SEED: &[u8] = include_bytes!("../../fuzz/corpus/decode_hdr/rle_8x2.hdr");
const PNG_SEED: &[u8] = include_bytes!("../../fuzz/corpus/decode_png/rgb8_4x2.png");
const BASIS_SEED: &str = include_str!("../../fuzz/corpus/basis_model_json/hsh1_rgb.json");
const MIXTURE_SEED: &str = include_str!("../../fuzz/corpus/mixture_json/cosine_aniso2_colour.json");

/// Decodes and checks what a successful decode promises.
fn check_decode(bytes: &[u8], format: ImageFormat) {
    let p = Projection::Equirect(EquirectConvention::radiance());
    if let Ok(img) = sfr_io::image::decode(bytes, format, p, &LIMITS) {
        let n = img.width() * img.height();
        assert!(n > 0 && n as u64 <= LIMITS.max_pixels);
        assert!(img.channels() == 1 || img.channels() == 3);
        assert_eq!(img.data().len(), n * img.channels());
        assert!(img.data().iter().all(|v| v.is_finite()));
    }
}

/// `seed` with bytes overwritten and cut: most of the header stays valid, so the decoders get deep.
fn mutated(seed: &'static [u8]) -> impl Strategy<Value = Vec<u8>> {
    (
        proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8),
        any::<prop::sample::Index>(),
        any::<bool>(),
    )
        .prop_map(move |(edits, cut, truncate)| {
            let mut bytes = seed.to_vec();
            for (at, b) in edits {
                let k = at.index(bytes.len());
                bytes[k] = b;
            }
            if truncate {
                bytes.truncate(cut.index(bytes.len() + 1));
            }
            bytes
        })
}

proptest! {
    #![proptest_config(config(1024))]

    #[test]
    fn csv_of_any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        if let Ok(s) = sfr_io::samples::read_csv_with(&bytes[..], &LIMITS) {
            prop_assert!(s.dirs().iter().all(|&d| is_unit(d, 1e-12)));
            prop_assert!(s.values().iter().all(|v| v.is_finite()));
            prop_assert!(s.weights().iter().all(|w| w.is_finite() && *w >= 0.0));
        }
    }

    #[test]
    fn csv_of_csv_like_text(text in "[xyzvalue,0-9eE.+\\- \n\r\u{feff}]{0,200}") {
        let csv = format!("x,y,z,value\n{text}");
        if let Ok(s) = sfr_io::samples::read_csv_with(csv.as_bytes(), &LIMITS) {
            prop_assert!(s.dirs().iter().all(|&d| is_unit(d, 1e-12)));
        }
    }

    #[test]
    fn csv_rows_of_any_finite_numbers(rows in proptest::collection::vec((direction(), finite()), 1..6)) {
        let mut csv = String::from("x,y,z,value\n");
        for (d, v) in &rows {
            csv += &format!("{:e},{:e},{:e},{:e}\n", d[0], d[1], d[2], v);
        }
        let parsed = sfr_io::samples::read_csv(csv.as_bytes());
        // valid exactly when every direction is (the one rule), and then the same unit vectors
        let dirs: Vec<_> = rows.iter().map(|(d, _)| unit_direction(*d)).collect();
        prop_assert_eq!(parsed.is_ok(), dirs.iter().all(Result::is_ok));
        if let Ok(s) = parsed {
            for (got, want) in s.dirs().iter().zip(&dirs) {
                let want = want.as_ref().unwrap();
                prop_assert!((0..3).all(|k| (got[k] - want[k]).abs() < 1e-15), "{:?} {:?}", got, want);
            }
        }
    }

    #[test]
    fn direction_parser_of_any_text(text in "\\PC{0,60}") {
        match parse_direction(&text) {
            Ok(d) => prop_assert!(is_unit(d, 4.0 * f64::EPSILON)),
            Err(e) => prop_assert!(e.to_string().chars().count() < 200),
        }
    }

    #[test]
    fn direction_parser_of_any_finite_numbers(d in direction()) {
        let text = format!("{:e}, {:e} ,{:e}", d[0], d[1], d[2]);
        let parsed = parse_direction(&text);
        prop_assert_eq!(parsed.is_ok(), d != [0.0; 3]);
        if let Ok(u) = parsed {
            prop_assert!(is_unit(u, 4.0 * f64::EPSILON));
            // zero where the input is, else of its sign (or underflowed to zero beside a far larger component)
            for k in 0..3 {
                let same_sign = if d[k] == 0.0 {
                    u[k] == 0.0
                } else {
                    u[k] == 0.0 || u[k].signum() == d[k].signum()
                };
                prop_assert!(same_sign, "{:?} {:?}", d, u);
            }
            prop_assert_eq!(Ok(u), unit_direction(d));
        }
    }

    #[test]
    fn image_decoders_of_any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        for format in [ImageFormat::Exr, ImageFormat::Hdr, ImageFormat::Png] {
            check_decode(&bytes, format);
        }
    }

    #[test]
    fn image_decoders_of_mutated_files(
        exr in mutated(EXR_SEED),
        flat in mutated(EXR_SEED_FLAT),
        hdr in mutated(HDR_SEED),
        png in mutated(PNG_SEED),
    ) {
        check_decode(&exr, ImageFormat::Exr);
        check_decode(&flat, ImageFormat::Exr);
        check_decode(&hdr, ImageFormat::Hdr);
        check_decode(&png, ImageFormat::Png);
    }

    #[test]
    fn model_readers_of_any_text(text in "\\PC{0,120}") {
        let _ = BasisModel::from_json(&text);
        let _ = sfr_io::mixture::from_json(&text);
    }

    #[test]
    fn model_readers_of_models_with_any_numbers(
        at in any::<prop::sample::Index>(),
        value in prop_oneof![finite().prop_map(|v| format!("{v:e}")), Just("1e999".to_owned()), Just("-0".to_owned()), Just("null".to_owned())],
    ) {
        // one number of a valid file replaced by any number
        for (seed, basis) in [(BASIS_SEED, true), (MIXTURE_SEED, false)] {
            let numbers: Vec<(usize, usize)> = number_spans(seed);
            let (a, b) = numbers[at.index(numbers.len())];
            let text = format!("{}{}{}", &seed[..a], value, &seed[b..]);
            if basis {
                if let Ok(m) = BasisModel::from_json(&text) {
                    prop_assert!(m.coefficients.iter().flatten().all(|c| c.is_finite()));
                }
            } else if let Ok(m) = sfr_io::mixture::from_json(&text) {
                for d in [[0.0, 0.0, 1.0], [0.3, -0.4, 0.2], [1e300, 1e300, -1e300]] {
                    let p = m.pdf(d);
                    prop_assert!(p.is_finite() && p >= 0.0, "{} at {:?}", p, d);
                }
            }
        }
    }
}

/// Byte ranges of the JSON numbers in `text`.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut k = 0;
    while k < bytes.len() {
        let starts = bytes[k] == b'-' || bytes[k].is_ascii_digit();
        let after_value = k > 0 && matches!(bytes[k - 1], b' ' | b'[' | b':' | b',');
        if starts && after_value {
            let a = k;
            while k < bytes.len()
                && matches!(bytes[k], b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E')
            {
                k += 1;
            }
            spans.push((a, k));
        } else {
            k += 1;
        }
    }
    spans
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn basis_eval_at_any_finite_direction(f in family(), degree in 0u32..=12, d in direction()) {
        let degree = f.fixed_degree().unwrap_or(degree);
        let basis = Basis::new(f, degree).unwrap();
        let mut out = vec![0.0; basis.len()];
        match basis.eval(d, &mut out) {
            Ok(()) => prop_assert!(out.iter().all(|v| v.is_finite()), "{:?} {:?}", d, out),
            Err(e) => prop_assert!(
                matches!(e, BasisError::ZeroDirection | BasisError::BelowHorizon { .. }),
                "{:?}", e
            ),
        }
        let mut out32 = vec![0.0f32; basis.len()];
        let d32 = d.map(|c| c as f32);
        if d32.iter().all(|c| c.is_finite()) {
            match basis.eval_f32(d32, &mut out32) {
                Ok(()) => prop_assert!(out32.iter().all(|v| v.is_finite()), "{:?} {:?}", d32, out32),
                Err(e) => prop_assert!(
                    matches!(e, BasisError::ZeroDirection | BasisError::BelowHorizon { .. }),
                    "{:?}", e
                ),
            }
        }
    }

    #[test]
    fn basis_eval_batch_at_any_finite_directions(
        f in family(),
        degree in 0u32..=12,
        dirs in proptest::collection::vec(prop_oneof![direction(), direction().prop_filter_map("zero", |d| unit_direction(d).ok())], 0..20),
    ) {
        let degree = f.fixed_degree().unwrap_or(degree);
        let basis = Basis::new(f, degree).unwrap();
        let x: Vec<f64> = dirs.iter().map(|d| d[0]).collect();
        let y: Vec<f64> = dirs.iter().map(|d| d[1]).collect();
        let z: Vec<f64> = dirs.iter().map(|d| d[2]).collect();
        let mut out = BasisBlocks::new();
        match UnitDirs::new(&x, &y, &z).and_then(|d| basis.eval_batch(&d, &mut out)) {
            Ok(()) => {
                for i in 0..dirs.len() {
                    for k in 0..basis.len() {
                        prop_assert!(out.get(i, k).is_finite());
                    }
                }
            }
            Err(e) => prop_assert!(matches!(e, BatchError::NotUnit { .. } | BatchError::BelowHorizon { .. }), "{:?}", e),
        }
        let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) =
            (x.iter().map(|&v| v as f32).collect(), y.iter().map(|&v| v as f32).collect(), z.iter().map(|&v| v as f32).collect());
        let mut out = BasisBlocks::new();
        if UnitDirs::new(&x, &y, &z).and_then(|d| basis.eval_batch(&d, &mut out)).is_ok() {
            for i in 0..dirs.len() {
                for k in 0..basis.len() {
                    prop_assert!(out.get(i, k).is_finite());
                }
            }
        }
    }

    #[test]
    fn lobe_pdf_at_any_finite_direction(
        kind in kind(),
        axis in direction().prop_filter_map("zero", |d| unit_direction(d).ok()),
        s in (0.0..=1.0f64, 0.0..=1.0f64, 0usize..4),
        d in direction(),
    ) {
        let (lo, hi) = kind.sharpness_range();
        // log-uniform over the range, and its ends
        let pick = |t: f64| match s.2 {
            0 => lo,
            1 => hi,
            _ => (lo.max(1e-6).ln() + t * (hi.ln() - lo.max(1e-6).ln())).exp().clamp(lo, hi),
        };
        let lobe = Lobe::new(kind, Frame::from_axis(axis), [pick(s.0), pick(s.1)]).unwrap();
        let p = lobe.pdf(d);
        prop_assert!(p.is_finite() && p >= 0.0, "{:?} pdf {} at {:?}", lobe, p, d);
        prop_assert!(!lobe.ln_pdf(d).is_nan());
        // a scaled direction is the same direction
        if let Ok(u) = unit_direction(d) {
            let pu = lobe.pdf(u);
            prop_assert!((p - pu).abs() <= 1e-9 * pu.max(1.0), "{} {} at {:?}", p, pu, d);
        }
    }

    #[test]
    fn mixture_pdf_and_value_at_any_finite_direction(
        kind in kind(),
        parts in proptest::collection::vec((direction().prop_filter_map("zero", |d| unit_direction(d).ok()), 0.0..=1.0f64, 0.0..1.0f64), 1..4),
        scale in prop_oneof![Just(0.0), 0.0..1e6f64],
        d in direction(),
    ) {
        let (lo, hi) = kind.sharpness_range();
        let total: f64 = parts.iter().map(|p| p.2).sum();
        let n = parts.len() as f64;
        let weights: Vec<f64> = parts
            .iter()
            .map(|p| if total > 0.0 { p.2 / total } else { 1.0 / n })
            .collect();
        let lobes: Vec<Lobe> = parts
            .iter()
            .map(|(axis, t, _)| {
                let s = (lo.max(1e-6).ln() + t * (hi.ln() - lo.max(1e-6).ln())).exp().clamp(lo, hi);
                Lobe::new(kind, Frame::from_axis(*axis), [s, s]).unwrap()
            })
            .collect();
        let Ok(m) = Mixture::new(kind, weights, lobes, scale) else {
            // weights that round away from summing to 1 within the tolerance: not this property
            return Ok(());
        };
        let (p, v) = (m.pdf(d), m.value(d));
        prop_assert!(p.is_finite() && p >= 0.0, "pdf {} at {:?}", p, d);
        prop_assert!(v.is_finite() && v >= 0.0, "value {} at {:?}", v, d);
        let mut out = [0.0];
        m.value_channels(d, &mut out);
        prop_assert!(out[0].is_finite() && out[0] >= 0.0);
        let ln = m.ln_pdf(d);
        prop_assert!(!ln.is_nan());
    }
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn fit_of_small_random_sample_sets(
        f in family(),
        degree in 0u32..=4,
        samples in proptest::collection::vec((direction(), -1e6..1e6f64, prop_oneof![Just(1.0), 0.0..10.0f64]), 1..40),
        projection in any::<bool>(),
        regularization in prop_oneof![Just(0.0), 0.0..1.0f64],
    ) {
        let degree = f.fixed_degree().unwrap_or(degree);
        let basis = Basis::new(f, degree).unwrap();
        let dirs: Vec<[f64; 3]> = samples.iter().map(|s| s.0).collect();
        let values: Vec<f64> = samples.iter().map(|s| s.1).collect();
        let weights: Vec<f64> = samples.iter().map(|s| s.2).collect();
        let Ok(set) = Samples::new(dirs, values, 1, Some(weights)) else {
            return Ok(()); // a zero direction, or every weight zero: not a sample set
        };
        let options = FitOptions {
            method: if projection { FitMethod::Projection } else { FitMethod::LeastSquares },
            regularization,
            ..FitOptions::default()
        };
        if let Ok(fitted) = fit(&set, &basis, &options) {
            prop_assert!(
                fitted.coefficients().iter().flatten().all(|c| c.is_finite()),
                "{:?}", fitted.coefficients()
            );
        }
    }
}
