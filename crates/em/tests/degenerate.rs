//! Degenerate input: never NaN, never a panic; typed errors where the input cannot be fitted.

use sfr_core::Samples;
use sfr_core::lobes::LobeKind;
use sfr_core::lobes::{Frame, Lobe};
use sfr_core::mixture::Mixture;
use sfr_core::rng::SplitMix64;
use sfr_em::{
    Components, EmError, EmEvent, EmOptions, EmResult, Prior, fit_mixture, refine_mixture,
};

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
                    r.events
                        .iter()
                        .any(|e| matches!(e, EmEvent::FewerDirectionsThanComponents { .. })),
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
        assert!(
            r.events
                .iter()
                .any(|e| matches!(e, EmEvent::FewerSamplesThanComponents { samples: 1, .. }))
        );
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
fn weights_that_overflow_are_an_error_not_dropped() {
    // 1e308 values times weight 10 used to be skipped as "not finite", leaving "zero total weight"
    let s = Samples::new(
        vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
        vec![1.0, 1e308],
        1,
        Some(vec![1.0, 10.0]),
    )
    .unwrap();
    assert_eq!(
        fit_mixture(&s, LobeKind::Vmf, &opts(1)).unwrap_err(),
        EmError::Overflow { index: Some(1) }
    );
    // each finite, the sum not
    let s = Samples::new(vec![[0.0, 0.0, 1.0]; 3], vec![1e308; 3], 1, None).unwrap();
    assert_eq!(
        fit_mixture(&s, LobeKind::Vmf, &opts(1)).unwrap_err(),
        EmError::Overflow { index: None }
    );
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

/// A start of `k` lobes of `kind` on the given axes (cycled), equal weights, a mid-range sharpness.
fn start(kind: LobeKind, axes: &[[f64; 3]], k: usize) -> Mixture {
    let s = if kind == LobeKind::Beckmann {
        0.3
    } else {
        20.0
    };
    let lobes = (0..k)
        .map(|i| Lobe::new(kind, Frame::from_axis(axes[i % axes.len()]), [s, 2.0 * s]).unwrap())
        .collect();
    Mixture::new(kind, vec![1.0 / k as f64; k], lobes, 1.0).unwrap()
}

/// The merge phase on the degenerate inputs above, for every kind: all samples in one direction (coinciding and
/// distinct starting lobes), one sample, zero weights (dropped samples, a zero-weight start component, all
/// weights zero), through `refine_mixture` and `Auto`: finite results, no panic, typed errors.
#[test]
fn merge_phase_on_degenerate_input() {
    let d = [0.0, 0.6, 0.8];
    let one_dir = Samples::new(vec![d; 100], vec![2.0; 100], 1, None).unwrap();
    let one = Samples::new(vec![[0.0, 1.0, 0.0]], vec![1.0], 1, None).unwrap();
    let some_zero = Samples::new(
        vec![
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.6, 0.0, 0.8],
        ],
        vec![1.0, 0.0, 3.0, 0.0],
        1,
        Some(vec![1.0, 1.0, 0.0, 2.0]),
    )
    .unwrap();
    let all_zero = Samples::new(vec![[0.0, 0.0, 1.0]; 3], vec![0.0; 3], 1, None).unwrap();
    let axes = [d, [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]];
    let o = EmOptions::default();
    for kind in LobeKind::ALL {
        for samples in [&one_dir, &one, &some_zero] {
            for k in [1, 2, 4] {
                // every lobe on the first sample's direction (identical components), and spread out
                for m in [start(kind, &axes[..1], k), start(kind, &axes, k)] {
                    let r = refine_mixture(samples, &m, &o).unwrap();
                    finite(&r);
                    assert!(r.mixture.lobes.len() <= k);
                }
            }
            let mut m = start(kind, &axes, 3);
            m.weights = vec![0.5, 0.0, 0.5];
            finite(&refine_mixture(samples, &m, &o).unwrap());
            let r = fit_mixture(
                samples,
                kind,
                &EmOptions {
                    components: Components::Auto { max: 5 },
                    ..o
                },
            )
            .unwrap();
            finite(&r);
        }
        // one direction: the coinciding lobes end as one
        let r = refine_mixture(&one_dir, &start(kind, &axes[..1], 4), &o).unwrap();
        assert_eq!(r.mixture.lobes.len(), 1, "{kind}: {:#?}", r.events);
        assert_eq!(
            refine_mixture(&all_zero, &start(kind, &axes, 2), &o).unwrap_err(),
            EmError::ZeroTotalWeight
        );
    }
    // invalid starts
    let good = start(LobeKind::Vmf, &axes, 2);
    let mut bad = Vec::new();
    let mut m = good.clone();
    m.weights = vec![0.0, 0.0];
    bad.push(m);
    let mut m = good.clone();
    m.weights = vec![f64::NAN, 1.0];
    bad.push(m);
    let mut m = good.clone();
    m.weights = vec![1.0];
    bad.push(m);
    let mut m = good.clone();
    m.weights.clear();
    m.lobes.clear();
    bad.push(m);
    let mut m = good.clone();
    m.kind = LobeKind::Cosine;
    bad.push(m);
    for m in bad {
        assert!(
            matches!(
                refine_mixture(&one, &m, &o),
                Err(EmError::InvalidOptions(_))
            ),
            "{m:?}"
        );
    }
}
