//! Benchmark of fitting many probes on one direction set: probes per second of [`ProbeFitter`] (the operator
//! built once, then one matrix product per batch) against the same fits one [`fit`] call at a time, for SH degree
//! 2 and 8 on 64x32 and 256x128 equirect probes of three channels. The batch figure includes building the
//! fitter; its build time is also shown alone. Values are random (the cost does not depend on them).
//!
//! ```text
//! cargo bench -p sfr-fit --bench probes
//! ```

use sfr_core::image::{EnvImage, EquirectConvention, Projection};
use sfr_core::rng::SplitMix64;
use sfr_core::{Basis, Family, Samples};
use sfr_fit::{FitMethod, FitOptions, ProbeFitter, fit};
use std::hint::black_box;
use std::time::Instant;

fn best_s(runs: usize, mut f: impl FnMut()) -> f64 {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("probes: run with `cargo bench -p sfr-fit --bench probes`");
        return;
    }
    println!("threads: {}", rayon::current_num_threads());
    println!();
    println!(
        "| probe | SH degree | method | probes | batch probes/s | one at a time probes/s | batch / one at a time | fitter build ms |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let channels = 3;
    for (w, h, probes) in [(64, 32, 512), (256, 128, 256)] {
        let image = EnvImage::new(
            w,
            h,
            channels,
            vec![0.0; w * h * channels],
            Projection::Equirect(EquirectConvention::blender()),
        )
        .expect("a blank probe");
        let grid = image.to_samples().expect("the probe's pixels");
        let m = grid.len();
        let mut rng = SplitMix64::new(1);
        let values: Vec<f64> = (0..probes * m * channels).map(|_| rng.uniform()).collect();
        let singles: Vec<Samples> = values
            .chunks_exact(m * channels)
            .map(|v| {
                Samples::new(
                    grid.dirs().to_vec(),
                    v.to_vec(),
                    channels,
                    Some(grid.weights().to_vec()),
                )
                .and_then(|s| s.on_lat_long(image.lat_long().expect("equirect")))
                .expect("valid samples")
            })
            .collect();
        for degree in [2, 8] {
            let basis = Basis::new(Family::Sh, degree).expect("SH");
            for method in [FitMethod::LeastSquares, FitMethod::Projection] {
                let options = FitOptions {
                    method,
                    ..FitOptions::default()
                };
                let build = best_s(3, || {
                    black_box(ProbeFitter::new(&grid, &basis, &options).expect("fitter"));
                });
                let batch = best_s(3, || {
                    let fitter = ProbeFitter::new(&grid, &basis, &options).expect("fitter");
                    black_box(fitter.fit(&values, channels).expect("fits"));
                });
                let one_by_one = best_s(2, || {
                    for s in &singles {
                        black_box(fit(s, &basis, &options).expect("fit"));
                    }
                });
                let (pb, po) = (probes as f64 / batch, probes as f64 / one_by_one);
                println!(
                    "| {w}x{h} | {degree} | {} | {probes} | {pb:.0} | {po:.0} | {:.1} | {:.1} |",
                    method.name(),
                    pb / po,
                    build * 1e3
                );
            }
        }
    }
}
