//! Recovery: samples drawn from known mixtures of every lobe kind are fitted back (axes within 1°, sharpness
//! within 3 %, weights within 0.02), and the weighted version for vMF.

use sfr_core::Samples;
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::Mixture;
use sfr_core::rng::SplitMix64;
use sfr_em::{Components, EmEvent, EmOptions, EmResult, fit_mixture};

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / n)
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// (axis, tangent, sharpness, weight) of one component.
type Spec = ([f64; 3], [f64; 3], [f64; 2], f64);

struct Truth {
    weights: Vec<f64>,
    lobes: Vec<Lobe>,
}

impl Truth {
    fn new(kind: LobeKind, spec: &[Spec]) -> Truth {
        Truth {
            weights: spec.iter().map(|s| s.3).collect(),
            lobes: spec
                .iter()
                .map(|&(a, t, s, _)| Lobe::new(kind, Frame::new(unit(a), t).unwrap(), s).unwrap())
                .collect(),
        }
    }

    fn pdf(&self, d: [f64; 3]) -> f64 {
        self.weights
            .iter()
            .zip(&self.lobes)
            .map(|(w, l)| w * l.pdf(d))
            .sum()
    }

    /// `n` directions drawn from the mixture by `Mixture::sample`.
    fn draw(&self, n: usize, seed: u64) -> Vec<[f64; 3]> {
        let m = Mixture::new(
            self.lobes[0].kind,
            self.weights.clone(),
            self.lobes.clone(),
            1.0,
        )
        .unwrap();
        let mut rng = SplitMix64::new(seed);
        (0..n)
            .map(|_| m.sample([rng.uniform(), rng.uniform(), rng.uniform()]).0)
            .collect()
    }
}

/// Worst (angle in degrees, relative sharpness error, weight error) over the true components, each matched to
/// the fitted component with the closest axis.
fn compare(truth: &Truth, fit: &EmResult) -> (f64, f64, f64) {
    assert_eq!(
        fit.mixture.lobes.len(),
        truth.lobes.len(),
        "{:?}",
        fit.events
    );
    let (mut ang, mut sh, mut w): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for (tw, tl) in truth.weights.iter().zip(&truth.lobes) {
        let (j, _) = fit
            .mixture
            .lobes
            .iter()
            .enumerate()
            .map(|(j, l)| (j, dot(l.frame.axis, tl.frame.axis)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        let fl = &fit.mixture.lobes[j];
        ang = ang.max(
            dot(fl.frame.axis, tl.frame.axis)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees(),
        );
        let s = if tl.kind.is_anisotropic() && dot(fl.frame.tangent, tl.frame.tangent).abs() < 0.5 {
            [fl.sharpness[1], fl.sharpness[0]]
        } else {
            fl.sharpness
        };
        for (f, t) in s.iter().zip(&tl.sharpness) {
            sh = sh.max((f / t - 1.0).abs());
        }
        w = w.max((fit.mixture.weights[j] - tw).abs());
    }
    (ang, sh, w)
}

fn check(kind: LobeKind, truth: &Truth, samples: &Samples, k: usize) -> (f64, f64, f64) {
    let options = EmOptions {
        components: Components::Fixed(k),
        seed: 1,
        ..EmOptions::default()
    };
    let fit = fit_mixture(samples, kind, &options).unwrap();
    assert!(fit.log_likelihood.is_finite());
    let (a, s, w) = compare(truth, &fit);
    println!(
        "{kind}: {} iterations, converged {}, max axis error {a:.4}°, max sharpness error {:.3} %, max weight error {w:.4}",
        fit.iterations,
        fit.converged,
        100.0 * s
    );
    assert!(
        a < 1.0 && s < 0.03 && w < 0.02,
        "{kind}: {a}° {s} {w}; {:?}",
        fit.mixture.lobes
    );
    (a, s, w)
}

fn three(kind: LobeKind) -> Truth {
    let (a, b, c) = ([1.0, 0.1, 0.2], [-0.4, 0.9, 0.1], [0.1, -0.3, -0.95]);
    let (ta, tb, tc) = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]);
    let s: [[f64; 2]; 3] = match kind {
        LobeKind::Vmf => [[50.0; 2], [200.0; 2], [20.0; 2]],
        LobeKind::Cosine => [[40.0; 2], [150.0; 2], [20.0; 2]],
        LobeKind::CosineAniso => [[50.0, 200.0], [300.0, 40.0], [20.0, 80.0]],
        LobeKind::Beckmann => [[0.15; 2], [0.08; 2], [0.25; 2]],
        LobeKind::BeckmannAniso => [[100.0, 20.0], [400.0, 60.0], [30.0, 150.0]],
        LobeKind::GaussianA => [[30.0; 2], [100.0; 2], [15.0; 2]],
    };
    Truth::new(
        kind,
        &[(a, ta, s[0], 0.5), (b, tb, s[1], 0.3), (c, tc, s[2], 0.2)],
    )
}

#[test]
fn recovers_three_components_of_every_kind() {
    for kind in LobeKind::ALL {
        let truth = three(kind);
        let dirs = truth.draw(100_000, 42);
        let n = dirs.len();
        let samples = Samples::new(dirs, vec![1.0; n], 1, None).unwrap();
        check(kind, &truth, &samples, 3);
    }
}

#[test]
fn recovers_eight_vmf_components() {
    let mut spec = Vec::new();
    let kappas = [30.0, 60.0, 100.0, 150.0, 200.0, 40.0, 80.0, 120.0];
    let weights = [0.2, 0.15, 0.1, 0.1, 0.05, 0.15, 0.1, 0.15];
    let mut i = 0;
    for x in [-1.0, 1.0] {
        for y in [-1.0, 1.0] {
            for z in [-1.0, 1.0] {
                spec.push((
                    [x, y + 0.1 * x, z],
                    [0.0, 0.0, 1.0],
                    [kappas[i]; 2],
                    weights[i],
                ));
                i += 1;
            }
        }
    }
    let truth = Truth::new(LobeKind::Vmf, &spec);
    let dirs = truth.draw(100_000, 7);
    let n = dirs.len();
    let samples = Samples::new(dirs, vec![1.0; n], 1, None).unwrap();
    check(LobeKind::Vmf, &truth, &samples, 8);
}

/// Uniform directions (a spherical Fibonacci lattice of 1e5 points) weighted by the mixture's value.
#[test]
fn recovers_vmf_from_weighted_uniform_directions() {
    let truth = three(LobeKind::Vmf);
    let n = 100_000;
    let golden = (1.0 + 5f64.sqrt()) / 2.0;
    let dirs: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let phi = 2.0 * std::f64::consts::PI * (i as f64 / golden).fract();
            let r = (1.0 - z * z).sqrt();
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect();
    // value = mixture pdf, weight = solid angle; also through the weight column the other way round
    let values: Vec<f64> = dirs.iter().map(|&d| truth.pdf(d)).collect();
    let omega = 4.0 * std::f64::consts::PI / n as f64;
    let samples = Samples::new(dirs.clone(), values.clone(), 1, Some(vec![omega; n])).unwrap();
    check(LobeKind::Vmf, &truth, &samples, 3);
    let fit = fit_mixture(
        &samples,
        LobeKind::Vmf,
        &EmOptions {
            components: Components::Fixed(3),
            ..EmOptions::default()
        },
    )
    .unwrap();
    // the total mass is the integral of the pdf
    assert!(
        (fit.mixture.scale - 1.0).abs() < 1e-6,
        "{}",
        fit.mixture.scale
    );
    let swapped = Samples::new(dirs, vec![1.0; n], 1, Some(values)).unwrap();
    check(LobeKind::Vmf, &truth, &swapped, 3);
}

#[test]
fn auto_chooses_the_generating_count() {
    let truth = three(LobeKind::Vmf);
    let dirs = truth.draw(100_000, 3);
    let n = dirs.len();
    let samples = Samples::new(dirs, vec![1.0; n], 1, None).unwrap();
    let fit = fit_mixture(&samples, LobeKind::Vmf, &EmOptions::default()).unwrap();
    println!("{:#?}", fit.events);
    assert_eq!(fit.mixture.lobes.len(), 3, "{:?}", fit.events);
    let (a, s, w) = compare(&truth, &fit);
    assert!(a < 1.0 && s < 0.03 && w < 0.02);
    // one lobe stays one
    let one = Truth::new(
        LobeKind::Vmf,
        &[([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [30.0; 2], 1.0)],
    );
    let dirs = one.draw(20_000, 9);
    let n = dirs.len();
    let samples = Samples::new(dirs, vec![1.0; n], 1, None).unwrap();
    let fit = fit_mixture(&samples, LobeKind::Vmf, &EmOptions::default()).unwrap();
    assert_eq!(fit.mixture.lobes.len(), 1, "{:?}", fit.events);
    assert!(
        fit.events
            .iter()
            .any(|e| matches!(e, EmEvent::MoveRejected { .. }))
    );
}

#[test]
fn deterministic() {
    let truth = three(LobeKind::CosineAniso);
    let dirs = truth.draw(20_000, 5);
    let n = dirs.len();
    let samples = Samples::new(dirs, vec![1.0; n], 1, None).unwrap();
    let o = EmOptions {
        components: Components::Fixed(3),
        seed: 11,
        ..EmOptions::default()
    };
    let a = fit_mixture(&samples, LobeKind::CosineAniso, &o).unwrap();
    let b = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| fit_mixture(&samples, LobeKind::CosineAniso, &o).unwrap());
    assert_eq!(a.mixture, b.mixture);
    assert_eq!(a.history, b.history);
}

/// The weighted version for every lobe kind: a 4e5-point spherical Fibonacci lattice weighted by the mixture's
/// value (denser than for vMF alone: the sharpest anisotropic lobes are ~0.05 rad wide).
#[test]
fn recovers_every_kind_from_weighted_uniform_directions() {
    let n = 400_000;
    let golden = (1.0 + 5f64.sqrt()) / 2.0;
    let dirs: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let phi = 2.0 * std::f64::consts::PI * (i as f64 / golden).fract();
            let r = (1.0 - z * z).sqrt();
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect();
    let omega = 4.0 * std::f64::consts::PI / n as f64;
    for kind in LobeKind::ALL {
        let truth = three(kind);
        let values: Vec<f64> = dirs.iter().map(|&d| truth.pdf(d)).collect();
        let samples = Samples::new(dirs.clone(), values, 1, Some(vec![omega; n])).unwrap();
        check(kind, &truth, &samples, 3);
    }
}

/// The batched E-step (the default) and the scalar reference give the same fits: the same iterations and
/// convergence, log-likelihood histories within 1e-11 relative and parameters within 1e-8, for every kind. (The
/// E-steps agree to ~1e-15 relative; EM contracts such differences, so the default convergence test at 1e-7 stops
/// both runs at the same iteration.)
#[test]
fn batched_and_scalar_e_steps_give_the_same_fit() {
    use sfr_em::{EStep, fit_mixture_with};
    for kind in LobeKind::ALL {
        let truth = three(kind);
        let dirs = truth.draw(20_000, 9);
        let n = dirs.len();
        let samples = Samples::new(dirs, vec![1.0; n], 1, None).unwrap();
        let o = EmOptions {
            components: Components::Fixed(3),
            seed: 2,
            ..EmOptions::default()
        };
        let a = fit_mixture_with(&samples, kind, &o, EStep::Batched).unwrap();
        let b = fit_mixture_with(&samples, kind, &o, EStep::Scalar).unwrap();
        assert_eq!(a.iterations, b.iterations, "{kind}");
        assert_eq!(a.converged, b.converged, "{kind}");
        for (x, y) in a.history.iter().zip(&b.history) {
            assert!((x - y).abs() <= 1e-11 * y.abs(), "{kind}: {x} vs {y}");
        }
        for (la, lb) in a.mixture.lobes.iter().zip(&b.mixture.lobes) {
            assert!(
                dot(la.frame.axis, lb.frame.axis) > 1.0 - 1e-16 * 1e2,
                "{kind}"
            );
            for q in 0..2 {
                assert!(
                    (la.sharpness[q] / lb.sharpness[q] - 1.0).abs() < 1e-8,
                    "{kind}: {:?} vs {:?}",
                    la.sharpness,
                    lb.sharpness
                );
            }
        }
        for (wa, wb) in a.mixture.weights.iter().zip(&b.mixture.weights) {
            assert!((wa - wb).abs() < 1e-8, "{kind}");
        }
    }
}
