//! Benchmark of one EM iteration (E-step + M-step) for vMF mixtures: 1e5 and 1e6 samples, 8 and 16 components,
//! on one core and on all cores, in ns per sample-component.
//!
//! ```text
//! cargo bench -p sfr-em --bench em_iteration
//! ```
//!
//! An iteration's cost is measured as the difference between fits capped at 11 and at 1 iterations (same
//! seeded initialization, tolerance 0 so neither stops early), divided by 10: the initialization cancels.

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

fn seconds(s: &Samples, k: usize, iterations: usize) -> f64 {
    let options = EmOptions {
        components: Components::Fixed(k),
        max_iterations: iterations,
        tolerance: 0.0,
        ..EmOptions::default()
    };
    (0..3)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(fit_mixture(s, LobeKind::Vmf, &options).unwrap());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn per_iteration_ns(s: &Samples, k: usize) -> f64 {
    let t = (seconds(s, k, 11) - seconds(s, k, 1)) / 10.0;
    t * 1e9 / (s.len() * k) as f64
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
