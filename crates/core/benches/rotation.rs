//! Cost of SH rotation: building the blocks of one rotation (`ShRotation::new`) and applying them to one
//! channel (`ShRotation::apply`), per coefficient, at degrees 2, 4, 8, 16. Prints the table of
//! `BENCHMARKS.md`:
//!
//! ```text
//! cargo bench -p sfr-core --bench rotation
//! ```
//!
//! Method: the timing loop of `common::time` (minimum over 9 samples of at least 20 ms each).

use glam::{DQuat, DVec3};
use sfr_core::rotation::ShRotation;
use std::hint::black_box;
#[allow(dead_code, reason = "the shared helpers this bench does not use")]
mod common;

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("rotation: run with `cargo bench -p sfr-core --bench rotation`");
        return;
    }
    let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
    println!("| L | coefficients | build ns | build ns/coef | apply ns | apply ns/coef |");
    println!("|---|---|---|---|---|---|");
    for degree in [2u32, 4, 8, 16] {
        let n = ((degree + 1) * (degree + 1)) as usize;
        let build = common::time(1, || {
            black_box(ShRotation::new(black_box(q), degree).unwrap());
        });
        let rot = ShRotation::new(q, degree).unwrap();
        let mut coefs: Vec<f64> = (0..n).map(|k| (k as f64).sin()).collect();
        let apply = common::time(1, || {
            rot.apply(black_box(&mut coefs), 1).unwrap();
        });
        println!(
            "| {degree} | {n} | {build:.0} | {:.1} | {apply:.0} | {:.2} |",
            build / n as f64,
            apply / n as f64
        );
    }
}
