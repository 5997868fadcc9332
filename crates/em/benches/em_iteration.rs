//! Benchmark of one EM iteration (E-step + M-step) for vMF mixtures: 1e5 and 1e6 samples, 8 and 16 components,
//! on one core (a one-thread rayon pool) and on all cores, in ns per sample-component, for the scalar reference
//! E-step and the batched one side by side; then every lobe kind at 1e5 samples and 16 components (batched).
//!
//! ```text
//! cargo bench -p sfr-em --bench em_iteration
//! ```
//!
//! An iteration's cost is the wall time of an EM run of 20 M-steps (21 E-steps) after an untimed preparation and
//! seeded initialization (`sfr_em::bench_support::time_em_run`), over 21, best of 5 (the machine may be shared).
//! `EM_BENCH_SKIP_SCALAR=1` skips the scalar reference.

use sfr_core::Samples;
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::Mixture;
use sfr_core::rng::SplitMix64;
use sfr_em::bench_support::time_em_run;
use sfr_em::{Components, EStep, EmOptions};

fn truth(kind: LobeKind, k: usize) -> Mixture {
    let mut rng = SplitMix64::new(7);
    // Beckmann's parameter is a roughness (λ = 0.2 is about as wide as a sharpness of 40)
    let s = if kind == LobeKind::Beckmann {
        [0.2, 0.2]
    } else if kind.is_anisotropic() {
        [40.0, 120.0]
    } else {
        [40.0, 40.0]
    };
    let lobes: Vec<Lobe> = (0..k)
        .map(|_| {
            // the isotropic kinds draw one vector per lobe (the vMF rows as before), the anisotropic two
            let axis = rng.unit_vector();
            let frame = if kind.is_anisotropic() {
                Frame::new(axis, rng.unit_vector()).unwrap()
            } else {
                Frame::from_axis(axis)
            };
            Lobe::new(kind, frame, s).unwrap()
        })
        .collect();
    Mixture::new(kind, vec![1.0 / k as f64; k], lobes, 1.0).unwrap()
}

fn samples(m: &Mixture, n: usize) -> Samples {
    let mut rng = SplitMix64::new(11);
    let dirs: Vec<[f64; 3]> = (0..n)
        .map(|_| m.sample([rng.uniform(), rng.uniform(), rng.uniform()]).0)
        .collect();
    Samples::new(dirs, vec![1.0; n], 1, None).unwrap()
}

/// ns per sample-component of one iteration (E-step + M-step), `(wall, cpu)`: the best of `REPS` timed EM runs
/// of `ITERATIONS` M-steps (the preparation and the seeded initialization are not timed), over the iterations run.
fn per_iteration_ns(s: &Samples, kind: LobeKind, k: usize, estep: EStep) -> (f64, f64) {
    let options = EmOptions {
        components: Components::Fixed(k),
        max_iterations: ITERATIONS,
        tolerance: 0.0,
        ..EmOptions::default()
    };
    let scale = 1e9 / (s.len() * k) as f64;
    (0..REPS)
        .map(|_| {
            let (t, c, it) = time_em_run(s, kind, k, &options, estep).unwrap();
            // `run` does one more E-step than M-steps (the last convergence test); it is counted as an iteration
            let per = (it + 1) as f64;
            (t / per * scale, c / per * scale)
        })
        .fold((f64::INFINITY, f64::INFINITY), |a, b| {
            (a.0.min(b.0), a.1.min(b.1))
        })
}

/// M-steps per timed run.
const ITERATIONS: usize = 20;

/// Repetitions per measurement (the best is kept; the machine is shared, so the minimum is the least disturbed).
const REPS: usize = 5;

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
        "| samples | components | scalar 1 core | batched 1 core | batched speed-up | scalar 1 core CPU | \
         batched 1 core CPU | speed-up (CPU) | scalar 2 cores | batched 2 cores | batched 2-core speed-up |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for n in [100_000, 1_000_000] {
        for k in [8, 16] {
            let s = samples(&truth(LobeKind::Vmf, k), n);
            // `EM_BENCH_SKIP_SCALAR=1` skips the (slow) scalar reference, e.g. for profiling
            let scalar = std::env::var_os("EM_BENCH_SKIP_SCALAR").is_none();
            let ns = |estep| per_iteration_ns(&s, LobeKind::Vmf, k, estep);
            let nan = (f64::NAN, f64::NAN);
            let s1 = if scalar {
                one.install(|| ns(EStep::Scalar))
            } else {
                nan
            };
            let b1 = one.install(|| ns(EStep::Batched));
            let s2 = if scalar { ns(EStep::Scalar) } else { nan };
            let b2 = ns(EStep::Batched);
            println!(
                "| {n} | {k} | {:.2} | {:.2} | {:.2}x | {:.2} | {:.2} | {:.2}x | {:.2} | {:.2} | {:.2}x |",
                s1.0,
                b1.0,
                s1.0 / b1.0,
                s1.1,
                b1.1,
                s1.1 / b1.1,
                s2.0,
                b2.0,
                b1.0 / b2.0
            );
        }
    }
    println!();
    println!(
        "| kind (100000 samples, 16 components) | batched 1 core | batched 1 core CPU | batched 2 cores |"
    );
    println!("|---|---|---|---|");
    for kind in LobeKind::ALL {
        let s = samples(&truth(kind, 16), 100_000);
        let b1 = one.install(|| per_iteration_ns(&s, kind, 16, EStep::Batched));
        let b2 = per_iteration_ns(&s, kind, 16, EStep::Batched);
        println!("| {kind} | {:.2} | {:.2} | {:.2} |", b1.0, b1.1, b2.0);
    }
}
