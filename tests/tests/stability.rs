//! Where the methods could fail: poles, horizon, just below the horizon, f32 at high degree, degree 1000.
//! `cargo test -p sfr-tests --release --test stability -- --nocapture` prints the table of `docs/ACCURACY.md`.

mod common;

use common::{REFERENCE_FAMILIES, reference, tol};
use sfr_core::{Basis, BasisError, Family, HORIZON_TOLERANCE};

fn region(z: f64, family: Family) -> &'static str {
    if z.abs() > 1.0 - 1e-6 {
        "pole"
    } else if family.domain() == sfr_core::Domain::UpperHemisphere && z < 1e-3 {
        "horizon"
    } else {
        "interior"
    }
}

#[test]
fn error_by_degree_at_poles_and_horizon() {
    println!(
        "| family | degree | f64 interior | f64 pole | f64 horizon | f32 interior | f32 pole | f32 horizon |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for family in REFERENCE_FAMILIES {
        let r = reference(family.name());
        for degree in [2, 6, 10] {
            let basis = Basis::new(family, degree).unwrap();
            let n = basis.len();
            let mut err = std::collections::BTreeMap::<(&str, &str), f64>::new();
            let (mut a, mut b) = (vec![0.0; n], vec![0.0f32; n]);
            for (d, want) in r.directions.iter().zip(&r.values) {
                let reg = region(d[2], family);
                basis.eval(*d, &mut a).unwrap();
                basis.eval_f32(d.map(|c| c as f32), &mut b).unwrap();
                let e64 = a
                    .iter()
                    .zip(want)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                let e32 = b
                    .iter()
                    .zip(want)
                    .map(|(x, y)| (f64::from(*x) - y).abs())
                    .fold(0.0, f64::max);
                let slot = err.entry(("f64", reg)).or_insert(0.0);
                *slot = slot.max(e64);
                let slot = err.entry(("f32", reg)).or_insert(0.0);
                *slot = slot.max(e32);
                assert!(
                    e64 <= tol::F64_ABS && e32 <= tol::F32_ABS,
                    "{family} L={degree} {reg} {d:?}: {e64:e} {e32:e}"
                );
            }
            let cell = |p: &str, r: &str| {
                err.get(&(p, r))
                    .map_or("-".to_owned(), |e| format!("{e:.1e}"))
            };
            println!(
                "| {family} | {degree} | {} | {} | {} | {} | {} | {} |",
                cell("f64", "interior"),
                cell("f64", "pole"),
                cell("f64", "horizon"),
                cell("f32", "interior"),
                cell("f32", "pole"),
                cell("f32", "horizon")
            );
        }
    }
}

#[test]
fn just_below_the_horizon() {
    for family in Family::ALL
        .into_iter()
        .filter(|f| f.domain() == sfr_core::Domain::UpperHemisphere)
    {
        let basis = Basis::new(family, family.fixed_degree().unwrap_or(6)).unwrap();
        let (mut on, mut below) = (vec![0.0; basis.len()], vec![0.0; basis.len()]);
        basis.eval([0.6, 0.8, 0.0], &mut on).unwrap();
        // within the tolerance: clamped onto the horizon, same values, never NaN
        basis
            .eval([0.6, 0.8, -0.5 * HORIZON_TOLERANCE], &mut below)
            .unwrap();
        for (a, b) in on.iter().zip(&below) {
            assert!(
                a.is_finite() && (a - b).abs() <= 1e-12,
                "{family}: {a} vs {b}"
            );
        }
        // beyond it: a typed error, output untouched
        below.fill(7.0);
        let err = basis.eval([0.6, 0.8, -1e-9], &mut below).unwrap_err();
        assert!(
            matches!(err, BasisError::BelowHorizon { .. }),
            "{family}: {err}"
        );
        assert!(below.iter().all(|&v| v == 7.0));
        assert!(basis.eval([0.0, 0.0, -1.0], &mut below).is_err());
    }
}

#[test]
fn bad_directions_are_typed_errors() {
    for family in Family::ALL {
        let basis = Basis::new(family, family.fixed_degree().unwrap_or(3)).unwrap();
        let mut out = vec![0.0; basis.len()];
        assert_eq!(
            basis.eval([0.0, 0.0, 0.0], &mut out),
            Err(BasisError::ZeroDirection)
        );
        assert!(matches!(
            basis.eval([f64::NAN, 0.0, 1.0], &mut out),
            Err(BasisError::NonFiniteDirection(_))
        ));
        assert!(matches!(
            basis.eval([0.0, f64::INFINITY, 1.0], &mut out),
            Err(BasisError::NonFiniteDirection(_))
        ));
        assert!(matches!(
            basis.eval([0.0, 0.0, 1.0], &mut out[..1]),
            Err(BasisError::OutputTooShort { .. })
        ));
        // non-unit vectors denote their direction, including huge and tiny ones
        let mut unit = vec![0.0; basis.len()];
        basis.eval([0.0, 0.6, 0.8], &mut unit).unwrap();
        for scale in [1e-300, 3.0, 1e300] {
            basis
                .eval([0.0, 0.6 * scale, 0.8 * scale], &mut out)
                .unwrap();
            for (a, b) in out.iter().zip(&unit) {
                assert!((a - b).abs() < 1e-14, "{family} scale {scale}: {a} vs {b}");
            }
        }
    }
    assert!(matches!(
        Basis::new(Family::Sh, 1001),
        Err(BasisError::DegreeTooHigh { .. })
    ));
    assert!(matches!(
        Basis::new(Family::H6, 3),
        Err(BasisError::FixedDegree { .. })
    ));
}

#[test]
fn sh_degree_1000_is_finite_and_satisfies_the_addition_theorem() {
    let basis = Basis::new(Family::Sh, 1000).unwrap();
    let mut out = vec![0.0; basis.len()];
    for d in [
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [1.0, 0.0, 0.0],
        [1e-8, 0.0, 1.0],
        [0.48, 0.6, 0.64],
    ] {
        basis.eval(d, &mut out).unwrap();
        assert!(out.iter().all(|v| v.is_finite()));
        // Σ_m Y_l^m(d)² = (2l + 1) / (4π) for every l
        for l in [10u32, 500, 1000] {
            let sum: f64 = (-(l as i32)..=l as i32)
                .map(|m| out[basis.index_of(l, m).unwrap()].powi(2))
                .sum();
            let want = f64::from(2 * l + 1) / (4.0 * std::f64::consts::PI);
            assert!(
                (sum / want - 1.0).abs() < 1e-10,
                "l={l} at {d:?}: {sum} vs {want}"
            );
        }
    }
}

/// Whether the upper halves of the AVX registers are in use on this thread (`XINUSE` bit 2, read by `xgetbv`
/// with `ecx = 1`); `None` where the CPU cannot tell.
#[cfg(target_arch = "x86_64")]
#[allow(
    unsafe_code,
    unused_unsafe,
    reason = "reading a processor register after feature detection"
)]
fn avx_upper_state_in_use() -> Option<bool> {
    use std::arch::x86_64::{__cpuid_count, _xgetbv};
    if !(std::arch::is_x86_feature_detected!("xsave") && std::arch::is_x86_feature_detected!("avx"))
    {
        return None;
    }
    // SAFETY: cpuid leaf 0xD exists on every CPU with XSAVE (checked above).
    let leaf = unsafe { __cpuid_count(0xD, 1) };
    if leaf.eax & (1 << 2) == 0 {
        return None; // no XGETBV with ecx = 1
    }
    #[target_feature(enable = "xsave")]
    fn xinuse() -> u64 {
        // SAFETY: XCR 1 (XINUSE) is readable: cpuid reported XGETBV1 support above.
        unsafe { _xgetbv(1) }
    }
    // SAFETY: XSAVE was detected above.
    Some(unsafe { xinuse() } & 0b100 != 0)
}

/// faer's kernels return with a dirty AVX upper state, which made later SSE code (glibc's `exp`, so lobe
/// evaluation) 15x slower on that thread and on threads created after it. The fit must leave every thread it
/// used clean (see `crates/core/src/cpu.rs`).
#[cfg(target_arch = "x86_64")]
#[test]
fn least_squares_leaves_a_clean_vector_state() {
    use sfr_core::Samples;
    use sfr_fit::{FitMethod, FitOptions, fit};
    if avx_upper_state_in_use().is_none() {
        eprintln!("skipped: this CPU cannot report its AVX state");
        return;
    }
    let q = sfr_core::quadrature::SphereQuadrature::sphere(24, 48);
    let values: Vec<f64> = q.dirs.iter().map(|d| (3.0 * d[0] + d[2]).exp()).collect();
    let samples = Samples::new(q.dirs.clone(), values, 1, Some(q.weights.clone())).unwrap();
    for degree in [2, 6, 10] {
        let basis = Basis::new(Family::Sh, degree).unwrap();
        let options = FitOptions {
            method: FitMethod::LeastSquares,
            ..FitOptions::default()
        };
        fit(&samples, &basis, &options).unwrap();
        assert_eq!(
            avx_upper_state_in_use(),
            Some(false),
            "calling thread, degree {degree}"
        );
        let workers = rayon::broadcast(|_| avx_upper_state_in_use());
        assert!(
            workers.iter().all(|w| *w == Some(false)),
            "rayon workers, degree {degree}: {workers:?}"
        );
    }
}
