//! Benchmark of one EM iteration (E-step + M-step) for vMF mixtures: 1e5 and 1e6 samples, 8 and 16 components,
//! on one core and on all cores, in ns per sample-component.
//!
//! ```text
//! cargo bench -p sfr-em --bench em_iteration
//! ```
//!
//! An iteration's cost is measured as the difference between fits capped at 41 and at 1 iterations (same
//! seeded initialization, which cancels), divided by the iterations actually run in between.

use sfr_core::Samples;
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::Mixture;
use sfr_em::rng::SplitMix64;
use sfr_em::{Components, EmOptions, fit_mixture};
use std::time::Instant;

fn truth(k: usize) -> Mixture {
    let mut rng = SplitMix64::new(7);
    let lobes: Vec<Lobe> = (0..k)
        .map(|_| {
            Lobe::new(
                LobeKind::Vmf,
                Frame::from_axis(rng.unit_vector()),
                [40.0, 40.0],
            )
            .unwrap()
        })
        .collect();
    Mixture::new(LobeKind::Vmf, vec![1.0 / k as f64; k], lobes, 1.0).unwrap()
}

fn samples(m: &Mixture, n: usize) -> Samples {
    let mut rng = SplitMix64::new(11);
    let dirs: Vec<[f64; 3]> = (0..n)
        .map(|_| m.sample([rng.uniform(), rng.uniform(), rng.uniform()]).0)
        .collect();
    Samples::new(dirs, vec![1.0; n], 1, None).unwrap()
}

/// Best-of-3 wall time of a fit capped at `iterations`, and the iterations it ran.
fn seconds(s: &Samples, k: usize, iterations: usize) -> (f64, usize) {
    let options = EmOptions {
        components: Components::Fixed(k),
        max_iterations: iterations,
        tolerance: 0.0,
        ..EmOptions::default()
    };
    let mut ran = 0;
    let best = (0..3)
        .map(|_| {
            let t = Instant::now();
            let r = fit_mixture(s, LobeKind::Vmf, &options).unwrap();
            ran = r.iterations;
            std::hint::black_box(r);
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    (best, ran)
}

/// ns per sample-component of one iteration: the difference of fits capped at 41 and 1 iterations (the seeded
/// initialization cancels) over the iterations actually run between them.
fn per_iteration_ns(s: &Samples, k: usize) -> f64 {
    let (t1, i1) = seconds(s, k, 1);
    let (t2, i2) = seconds(s, k, 41);
    (t2 - t1) / (i2 - i1).max(1) as f64 * 1e9 / (s.len() * k) as f64
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("em_iteration: run with `cargo bench -p sfr-em --bench em_iteration`");
        return;
    }
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    println!("threads (all cores): {}", rayon::current_num_threads());
    println!();
    println!(
        "| samples | components | 1 core ns/(sample·component) | all cores ns/(sample·component) | speed-up |"
    );
    println!("|---|---|---|---|---|");
    for n in [100_000, 1_000_000] {
        for k in [8, 16] {
            let s = samples(&truth(k), n);
            let single = one.install(|| per_iteration_ns(&s, k));
            let all = per_iteration_ns(&s, k);
            println!(
                "| {n} | {k} | {single:.2} | {all:.2} | {:.2}x |",
                single / all
            );
        }
    }
}
