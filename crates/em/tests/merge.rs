//! BIC-gated merging (`Components::Auto` and `refine_mixture`): an over-complete start on two well-separated
//! lobes ends at two with both recovered, two distinct nearby lobes stay two, and the merge phase is independent
//! of the thread count.

use sfr_core::Samples;
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::Mixture;
use sfr_core::rng::SplitMix64;
use sfr_em::{Components, EmEvent, EmOptions, EmResult, Move, fit_mixture, refine_mixture};

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / n)
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    dot(a, b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// `axis` tilted by `deg` degrees towards its frame's tangent (`sign` ±1).
fn tilt(axis: [f64; 3], deg: f64, sign: f64) -> [f64; 3] {
    let f = Frame::from_axis(axis);
    let (s, c) = deg.to_radians().sin_cos();
    [0, 1, 2].map(|q| c * f.axis[q] + sign * s * f.tangent[q])
}

fn lobe(kind: LobeKind, axis: [f64; 3], s: f64) -> Lobe {
    Lobe::new(kind, Frame::from_axis(unit(axis)), [s; 2]).unwrap()
}

fn samples_from(m: &Mixture, n: usize, seed: u64) -> Samples {
    let mut rng = SplitMix64::new(seed);
    let dirs: Vec<[f64; 3]> = (0..n)
        .map(|_| m.sample([rng.uniform(), rng.uniform(), rng.uniform()]).0)
        .collect();
    Samples::new(dirs, vec![1.0; n], 1, None).unwrap()
}

/// Two well-separated vMF lobes (about 100° apart).
fn two_lobes() -> Mixture {
    Mixture::new(
        LobeKind::Vmf,
        vec![0.6, 0.4],
        vec![
            lobe(LobeKind::Vmf, [1.0, 0.2, 0.3], 60.0),
            lobe(LobeKind::Vmf, [-0.3, 0.5, -0.8], 150.0),
        ],
        1.0,
    )
    .unwrap()
}

/// Every true lobe matched to the fitted lobe with the closest axis: (max axis error in degrees, max relative
/// sharpness error).
fn recovery(truth: &Mixture, fit: &EmResult) -> (f64, f64) {
    assert_eq!(
        fit.mixture.lobes.len(),
        truth.lobes.len(),
        "{:#?}",
        fit.events
    );
    let (mut a, mut s): (f64, f64) = (0.0, 0.0);
    for t in &truth.lobes {
        let f = fit
            .mixture
            .lobes
            .iter()
            .max_by(|x, y| {
                dot(x.frame.axis, t.frame.axis).total_cmp(&dot(y.frame.axis, t.frame.axis))
            })
            .unwrap();
        a = a.max(angle_deg(f.frame.axis, t.frame.axis));
        s = s.max((f.sharpness[0] / t.sharpness[0] - 1.0).abs());
    }
    (a, s)
}

/// The overlaps of the merges accepted (`accepted`) or rejected (`!accepted`), in order.
fn overlaps(events: &[EmEvent], accepted: bool) -> Vec<f64> {
    events
        .iter()
        .filter_map(|e| match (e, accepted) {
            (
                EmEvent::MoveAccepted {
                    accepted: Move::Merge { overlap, .. },
                    ..
                },
                true,
            )
            | (
                EmEvent::MoveRejected {
                    proposed: Move::Merge { overlap, .. },
                    ..
                },
                false,
            ) => Some(*overlap),
            _ => None,
        })
        .collect()
}

/// The events one per line, for failure messages.
fn lines(events: &[EmEvent]) -> String {
    events
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

/// A 4-component start (each true lobe replaced by two copies tilted ±4°, of the true κ) on samples of two
/// well-separated lobes: EM alone keeps four components (each lobe shared by a pair); the merge phase merges the
/// two pairs and ends at the two lobes, axes within 1° and κ within 3 % (50 000 samples: the statistical error
/// of κ is ~0.6 %, of the axes ~0.2°). The same from a `Fixed(4)` fit.
#[test]
fn overcomplete_start_is_merged_to_two_lobes() {
    let truth = two_lobes();
    let samples = samples_from(&truth, 50_000, 21);
    let mut lobes = Vec::new();
    for t in &truth.lobes {
        for sign in [1.0, -1.0] {
            lobes.push(lobe(
                LobeKind::Vmf,
                tilt(t.frame.axis, 4.0, sign),
                t.sharpness[0],
            ));
        }
    }
    let start = Mixture::new(LobeKind::Vmf, vec![0.3, 0.3, 0.2, 0.2], lobes, 1.0).unwrap();
    let o = EmOptions::default();
    let fit = refine_mixture(&samples, &start, &o).unwrap();
    println!("{}", lines(&fit.events));
    let merged = overlaps(&fit.events, true);
    assert_eq!(merged.len(), 2, "{:#?}", fit.events);
    assert!(merged.iter().all(|&v| v > 0.5), "{merged:?}");
    let (a, s) = recovery(&truth, &fit);
    println!(
        "refine from 4: axis error {a:.4}°, κ error {:.3} %",
        100.0 * s
    );
    assert!(a < 1.0 && s < 0.03, "{a}° {s}");
    assert!(fit.log_likelihood.is_finite() && fit.converged);

    let four = fit_mixture(
        &samples,
        LobeKind::Vmf,
        &EmOptions {
            components: Components::Fixed(4),
            ..o
        },
    )
    .unwrap();
    assert_eq!(four.mixture.lobes.len(), 4);
    let fit = refine_mixture(&samples, &four.mixture, &o).unwrap();
    println!("{}", lines(&fit.events));
    let (a, s) = recovery(&truth, &fit);
    println!(
        "refine from Fixed(4): axis error {a:.4}°, κ error {:.3} %",
        100.0 * s
    );
    assert!(a < 1.0 && s < 0.03, "{a}° {s}");
    assert!(fit.bic < four.bic, "{} vs {}", fit.bic, four.bic);

    // Auto reaches the same two lobes, and its merge phase looked at them and kept both
    let auto = fit_mixture(&samples, LobeKind::Vmf, &o).unwrap();
    let (a, s) = recovery(&truth, &auto);
    assert!(a < 1.0 && s < 0.03, "{a}° {s}");
    assert!(
        auto.events.iter().any(|e| matches!(
            e,
            EmEvent::MoveRejected {
                proposed: Move::Merge {
                    first: 0,
                    second: 1,
                    ..
                },
                ..
            }
        )),
        "{:#?}",
        auto.events
    );
}

/// Two distinct lobes of κ = 200 (angular spread ~4°) 12° apart, equal weights: the density is bimodal and the
/// pair overlaps noticeably (their responsibilities share samples), yet a merge loses far more likelihood than
/// the BIC penalty of one component; it is proposed and rejected, from the true start and in `Auto`. 80 000
/// samples: the overlap makes κ noisier than for separated lobes (±2-3 % scatter at 20 000 over seeds).
#[test]
fn distinct_nearby_lobes_are_not_merged() {
    let c = unit([0.2, -0.3, 1.0]);
    let truth = Mixture::new(
        LobeKind::Vmf,
        vec![0.5, 0.5],
        vec![
            lobe(LobeKind::Vmf, tilt(c, 6.0, 1.0), 200.0),
            lobe(LobeKind::Vmf, tilt(c, 6.0, -1.0), 200.0),
        ],
        1.0,
    )
    .unwrap();
    assert!((angle_deg(truth.lobes[0].frame.axis, truth.lobes[1].frame.axis) - 12.0).abs() < 1e-9);
    let samples = samples_from(&truth, 80_000, 5);
    let o = EmOptions::default();
    let fit = refine_mixture(&samples, &truth, &o).unwrap();
    println!("{}", lines(&fit.events));
    assert!(overlaps(&fit.events, true).is_empty(), "{:#?}", fit.events);
    let rejected = overlaps(&fit.events, false);
    assert_eq!(rejected.len(), 1, "{:#?}", fit.events);
    assert!(rejected[0] > 0.01, "overlap {}", rejected[0]);
    let (a, s) = recovery(&truth, &fit);
    assert!(a < 1.0 && s < 0.03, "{a}° {s}");

    let auto = fit_mixture(&samples, LobeKind::Vmf, &o).unwrap();
    println!("{}", lines(&auto.events));
    assert!(
        overlaps(&auto.events, true).is_empty(),
        "{:#?}",
        auto.events
    );
    let (a, s) = recovery(&truth, &auto);
    assert!(a < 1.0 && s < 0.03, "{a}° {s}");
}

/// `Auto` (splits and merges) and `refine_mixture` give identical mixtures, histories and events with rayon
/// pools of 1 and 2 threads (samples span several 4096-sample blocks); an anisotropic kind for the second pass
/// of the M-step over stored responsibilities.
#[test]
fn merge_phase_is_independent_of_the_thread_count() {
    let c = unit([0.2, -0.3, 1.0]);
    let truth = Mixture::new(
        LobeKind::Vmf,
        vec![0.4, 0.3, 0.3],
        vec![
            lobe(LobeKind::Vmf, tilt(c, 6.0, 1.0), 200.0),
            lobe(LobeKind::Vmf, tilt(c, 6.0, -1.0), 200.0),
            lobe(LobeKind::Vmf, [1.0, 0.0, -0.2], 40.0),
        ],
        1.0,
    )
    .unwrap();
    let samples = samples_from(&truth, 20_000, 8);
    let mut start = Vec::new();
    for i in 0..5 {
        let a = tilt(c, 3.0 * i as f64, 1.0);
        start.push(Lobe::new(LobeKind::CosineAniso, Frame::from_axis(a), [100.0, 300.0]).unwrap());
    }
    let start = Mixture::new(LobeKind::CosineAniso, vec![0.2; 5], start, 1.0).unwrap();
    let o = EmOptions {
        seed: 3,
        ..EmOptions::default()
    };
    let fits = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                (
                    fit_mixture(&samples, LobeKind::Vmf, &o).unwrap(),
                    fit_mixture(&samples, LobeKind::CosineAniso, &o).unwrap(),
                    refine_mixture(&samples, &start, &o).unwrap(),
                )
            })
    };
    let (a, b) = (fits(1), fits(2));
    for (x, y) in [(&a.0, &b.0), (&a.1, &b.1), (&a.2, &b.2)] {
        assert_eq!(x.mixture, y.mixture);
        assert_eq!(x.history, y.history);
        assert_eq!(x.events, y.events);
        assert_eq!(x.bic.to_bits(), y.bic.to_bits());
    }
    // the merge phase ran in each
    for r in [&a.0, &a.1, &a.2] {
        assert!(
            r.events.iter().any(|e| matches!(
                e,
                EmEvent::MoveAccepted {
                    accepted: Move::Merge { .. },
                    ..
                } | EmEvent::MoveRejected {
                    proposed: Move::Merge { .. },
                    ..
                } | EmEvent::NoMergeLowersBic { .. }
                    | EmEvent::DuplicatesMerged { .. }
            )),
            "{:#?}",
            r.events
        );
    }
    assert!(!overlaps(&a.2.events, true).is_empty(), "{:#?}", a.2.events);
}
