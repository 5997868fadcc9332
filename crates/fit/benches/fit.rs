//! Benchmark of fitting: projecting a 1024x512 environment map onto SH degree 8, and least squares of a
//! hemispherical family of degree 8 on a 512x512 matcap, each next to the floor the evaluation cost implies
//! (evaluating the basis at every sample, with the same rayon parallelism, measured in the same run).
//!
//! ```text
//! cargo bench -p sfr-fit --bench fit
//! ```

use rayon::prelude::*;
use sfr_core::image::{EquirectConvention, Projection};
use sfr_core::{Basis, Family, Samples};
use sfr_fit::{FitMethod, FitOptions, fit};
use std::hint::black_box;
use std::time::Instant;

fn best_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

/// Evaluating the basis at every sample, in parallel chunks as the fit does: the floor of any fit.
fn eval_floor_ms(samples: &Samples, basis: &Basis) -> f64 {
    best_ms(5, || {
        let s: f64 = samples
            .dirs()
            .par_chunks(4096)
            .map(|chunk| {
                let mut b = vec![0.0; basis.len()];
                let mut acc = 0.0;
                for d in chunk {
                    basis.eval_unit([d[0], d[1], d[2].max(0.0)], &mut b);
                    acc += b[b.len() - 1];
                }
                acc
            })
            .sum();
        black_box(s);
    })
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("fit: run with `cargo bench -p sfr-fit --bench fit`");
        return;
    }
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    println!("threads: {}", rayon::current_num_threads());
    println!();
    println!("| task | samples | coefficients | fit ms | evaluation floor ms | fit / floor |");
    println!("|---|---|---|---|---|---|");
    let city = sfr_io::image::load(
        &data.join("envmaps/blender/city.exr"),
        Projection::Equirect(EquirectConvention::blender()),
    )
    .expect("shared/data/envmaps/blender/city.exr");
    let samples = city.to_samples().unwrap();
    let sh8 = Basis::new(Family::Sh, 8).unwrap();
    let floor = eval_floor_ms(&samples, &sh8);
    for (method, name) in [
        (FitMethod::Projection, "projection"),
        (FitMethod::LeastSquares, "least squares"),
    ] {
        let opts = FitOptions {
            method,
            ..FitOptions::default()
        };
        let ms = best_ms(3, || {
            black_box(fit(&samples, &sh8, &opts).unwrap());
        });
        println!(
            "| city.exr 1024x512, sh 8, {name} | {} | {} | {ms:.1} | {floor:.1} | {:.2} |",
            samples.len(),
            sh8.len(),
            ms / floor
        );
    }
    let matcap = sfr_io::image::load(
        &data.join("matcaps/blender/basic_1.exr"),
        Projection::Matcap,
    )
    .expect("matcap");
    let samples = matcap.to_samples().unwrap();
    for family in [Family::Hsh, Family::Zernike, Family::Makhotkin] {
        let basis = Basis::new(family, 8).unwrap();
        let floor = eval_floor_ms(&samples, &basis);
        let ms = best_ms(3, || {
            black_box(fit(&samples, &basis, &FitOptions::default()).unwrap());
        });
        println!(
            "| basic_1.exr matcap 512x512, {family} 8, least squares | {} | {} | {ms:.1} | {floor:.1} | {:.2} |",
            samples.len(),
            basis.len(),
            ms / floor
        );
    }
}
