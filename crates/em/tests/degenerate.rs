//! Degenerate input: never NaN, never a panic; typed errors where the input cannot be fitted.

use sfr_core::Samples;
use sfr_core::lobes::LobeKind;
use sfr_em::rng::SplitMix64;
use sfr_em::{Components, EmError, EmOptions, EmResult, Prior, fit_mixture};

fn opts(k: usize) -> EmOptions {
    EmOptions {
        components: Components::Fixed(k),
        ..EmOptions::default()
    }
}

fn finite(r: &EmResult) {
    let m = &r.mixture;
    assert!(!m.lobes.is_empty());
    assert!(r.log_likelihood.is_finite() && r.bic.is_finite(), "{r:?}");
    assert!(r.history.iter().all(|v| v.is_finite()));
    assert!((m.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    for (w, l) in m.weights.iter().zip(&m.lobes) {
        assert!(w.is_finite() && *w >= 0.0);
        assert!(l.sharpness.iter().all(|s| s.is_finite()));
        assert!(l.frame.is_orthonormal(1e-9));
    }
    let p = m.pdf(m.lobes[0].frame.axis);
    assert!(p.is_finite() && p > 0.0);
}

#[test]
fn all_samples_in_one_direction() {
    let d = [0.3, -0.4, 0.866];
    let samples = Samples::new(vec![d; 100], vec![2.0; 100], 1, None).unwrap();
    for kind in LobeKind::ALL {
        for k in [1, 3] {
            let r = fit_mixture(&samples, kind, &opts(k)).unwrap();
            finite(&r);
            assert_eq!(r.mixture.lobes.len(), 1, "{kind}: {:?}", r.events);
            let a = r.mixture.lobes[0].frame.axis;
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!((a[0] * d[0] + a[1] * d[1] + a[2] * d[2]) / n > 1.0 - 1e-12);
            if k == 3 {
                assert!(
                    r.events.iter().any(|e| e.contains("distinct")),
                    "{:?}",
                    r.events
                );
            }
        }
        // without the sharpness prior the sharpness goes to the cap (or the end of the kind's range)
        let o = EmOptions {
            sharpness_cap: Some(5e3),
            prior: Prior {
                sharpness_pseudo_count: 0.0,
                ..Prior::default()
            },
            ..opts(1)
        };
        let r = fit_mixture(&samples, kind, &o).unwrap();
        finite(&r);
        let s = r.mixture.lobes[0].sharpness[0];
        if kind == LobeKind::Beckmann {
            assert!((s - 1.0 / 5e3f64.sqrt()).abs() < 1e-12, "{s}");
        } else {
            assert_eq!(s, 5e3, "{kind}");
        }
        let r = fit_mixture(&samples, kind, &EmOptions::default()).unwrap();
        finite(&r);
    }
}

#[test]
fn one_sample_and_more_components_than_samples() {
    for kind in LobeKind::ALL {
        let one = Samples::new(vec![[0.0, 1.0, 0.0]], vec![1.0], 1, None).unwrap();
        let r = fit_mixture(&one, kind, &opts(4)).unwrap();
        finite(&r);
        assert_eq!(r.mixture.lobes.len(), 1);
        assert!(r.events.iter().any(|e| e.contains("only 1 samples")));
        let two = Samples::new(
            vec![[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
            vec![1.0, 3.0, 0.0],
            1,
            None,
        )
        .unwrap();
        let r = fit_mixture(&two, kind, &opts(5)).unwrap();
        finite(&r);
        assert!(r.mixture.lobes.len() <= 2);
        let r = fit_mixture(&two, kind, &EmOptions::default()).unwrap();
        finite(&r);
    }
}

#[test]
fn zero_total_weight_and_negative_values() {
    let s = Samples::new(vec![[0.0, 0.0, 1.0]; 3], vec![0.0; 3], 1, None).unwrap();
    assert_eq!(
        fit_mixture(&s, LobeKind::Vmf, &opts(1)).unwrap_err(),
        EmError::ZeroTotalWeight
    );
    // non-zero values with zero weights, and RGB values whose luminance is zero
    let s = Samples::new(
        vec![[0.0, 0.0, 1.0]; 2],
        vec![1.0, 0.0],
        1,
        Some(vec![0.0, 5.0]),
    )
    .unwrap();
    assert_eq!(
        fit_mixture(&s, LobeKind::Cosine, &opts(1)).unwrap_err(),
        EmError::ZeroTotalWeight
    );
    let s = Samples::new(
        vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
        vec![1.0, 2.0, 3.0, 1.0, -0.5, 0.0],
        3,
        None,
    )
    .unwrap();
    let e = fit_mixture(&s, LobeKind::Vmf, &opts(1)).unwrap_err();
    assert_eq!(
        e,
        EmError::NegativeValue {
            index: 1,
            channel: 1,
            value: -0.5
        }
    );
    assert!(e.to_string().contains("values >= 0"));
    // options
    for o in [
        opts(0),
        EmOptions {
            tolerance: f64::NAN,
            ..opts(1)
        },
        EmOptions {
            sharpness_cap: Some(0.0),
            ..opts(1)
        },
        EmOptions {
            prior: Prior {
                weight_alpha: 0.0,
                ..Prior::default()
            },
            ..opts(1)
        },
        EmOptions {
            prior: Prior {
                reference_sharpness: Some(-1.0),
                ..Prior::default()
            },
            ..opts(1)
        },
    ] {
        let s = Samples::new(vec![[0.0, 0.0, 1.0]], vec![1.0], 1, None).unwrap();
        assert!(matches!(
            fit_mixture(&s, LobeKind::Vmf, &o),
            Err(EmError::InvalidOptions(_))
        ));
    }
}

/// Samples over the whole sphere fitted by hemispherical lobes: samples below every lobe's horizon get no
/// responsibility; the fit stays finite. Also uniform samples with more components than structure.
#[test]
fn whole_sphere_samples_for_hemispherical_lobes() {
    let mut rng = SplitMix64::new(3);
    let dirs: Vec<[f64; 3]> = (0..5000).map(|_| rng.unit_vector()).collect();
    let samples = Samples::new(dirs, vec![1.0; 5000], 1, None).unwrap();
    for kind in LobeKind::ALL {
        for k in [1, 2, 6] {
            let r = fit_mixture(&samples, kind, &opts(k)).unwrap();
            finite(&r);
        }
        let r = fit_mixture(
            &samples,
            kind,
            &EmOptions {
                components: Components::Auto { max: 4 },
                ..EmOptions::default()
            },
        )
        .unwrap();
        finite(&r);
    }
}

/// Points exactly on and just below the horizon, grazing values, huge and tiny weights.
#[test]
fn extreme_weights_and_grazing_directions() {
    let dirs = vec![
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 1e-300],
        [0.0, 1.0, -1e-300],
        [0.6, 0.0, 0.8],
        [0.0, 0.0, -1.0],
    ];
    let values = vec![1e300, 1e-300, 1.0, 1.0, 1e-10, 1e200];
    let samples = Samples::new(dirs, values, 1, None).unwrap();
    for kind in LobeKind::ALL {
        for k in [1, 2, 3, 10] {
            let r = fit_mixture(&samples, kind, &opts(k)).unwrap();
            finite(&r);
        }
    }
}
