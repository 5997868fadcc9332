//! How long `f64::exp` takes on this thread before and after a least-squares fit (see `crates/fit/src/cpu.rs`):
//!
//! ```text
//! cargo run --release -p sfr-fit --example vector_state
//! ```
//!
//! With the fit's `faer_call` guard in place the two figures agree; with the guard removed
//! from `lib.rs`, faer's AVX-512 kernels leave a dirty upper register state and the second figure is about 30
//! times the first on an AVX-512 CPU (the figures quoted in `cpu.rs`).

use sfr_core::quadrature::SphereQuadrature;
use sfr_core::{Basis, Family, Samples};
use sfr_fit::{FitMethod, FitOptions, fit};
use std::hint::black_box;
use std::time::Instant;

/// Best of 5 rounds of 10⁶ evaluations, ns per `exp`.
fn exp_ns() -> f64 {
    (0..5)
        .map(|_| {
            let start = Instant::now();
            let mut sum = 0.0;
            for i in 0..1_000_000u32 {
                sum += (-(black_box(0.01) * f64::from(i % 1000))).exp();
            }
            black_box(sum);
            start.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let q = SphereQuadrature::sphere(24, 48);
    let values: Vec<f64> = q.dirs.iter().map(|d| (3.0 * d[0] + d[2]).exp()).collect();
    let samples = Samples::new(q.dirs.clone(), values, 1, Some(q.weights.clone()))
        .expect("quadrature samples are valid");
    let before = exp_ns();
    let options = FitOptions {
        method: FitMethod::LeastSquares,
        ..FitOptions::default()
    };
    let basis = Basis::new(Family::Sh, 5).expect("degree 5 exists");
    fit(&samples, &basis, &options).expect("the fit works");
    let after = exp_ns();
    println!(
        "f64::exp: {before:.2} ns before a degree-5 least-squares fit, {after:.2} ns after it"
    );
}
