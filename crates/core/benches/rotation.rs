//! Cost of SH rotation: building the blocks of one rotation (`ShRotation::new`) and applying them to one
//! channel (`ShRotation::apply`), per coefficient, at degrees 2, 4, 8, 16, beside the naive way: the rotation
//! matrix by projection (`M_ij = ∫ Y_i(d) Y_j(R⁻¹ d) dω` by a quadrature exact for degree 2L) and its dense
//! matrix-vector product. Prints the table of `BENCHMARKS.md`:
//!
//! ```text
//! cargo bench -p sfr-core --bench rotation
//! ```
//!
//! Method: the timing loop of `common::time` (minimum over 9 samples of at least 20 ms each). The bench also
//! checks that both ways give the same coefficients (to 1e-12).

use glam::{DQuat, DVec3};
use sfr_core::quadrature::SphereQuadrature;
use sfr_core::rotation::ShRotation;
use sfr_core::{Basis, Family};
use std::hint::black_box;
#[allow(dead_code, reason = "the shared helpers this bench does not use")]
mod common;

/// The dense rotation matrix of SH degree `degree` by projection: row-major, `n x n`.
fn projected(q: DQuat, degree: u32) -> Vec<f64> {
    let basis = Basis::new(Family::Sh, degree).expect("basis");
    let n = basis.len();
    let l = degree as usize;
    let quad = SphereQuadrature::sphere(l + 2, 2 * l + 2);
    let inv = q.inverse();
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    let mut m = vec![0.0; n * n];
    for (d, w) in quad.dirs.iter().zip(&quad.weights) {
        basis.eval(*d, &mut a).expect("unit");
        basis
            .eval(inv * DVec3::from_array(*d), &mut b)
            .expect("unit");
        for (row, ai) in m.chunks_exact_mut(n).zip(&a) {
            let wa = w * ai;
            for (cell, bj) in row.iter_mut().zip(&b) {
                *cell += wa * bj;
            }
        }
    }
    m
}

fn dense_apply(m: &[f64], c: &[f64], out: &mut [f64]) {
    for (o, row) in out.iter_mut().zip(m.chunks_exact(c.len())) {
        *o = row.iter().zip(c).map(|(a, b)| a * b).sum();
    }
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("rotation: run with `cargo bench -p sfr-core --bench rotation`");
        return;
    }
    let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
    println!(
        "| L | coefficients | build ns | build ns/coef | apply ns | apply ns/coef | projection build ns (x build) | dense apply ns (x apply) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for degree in [2u32, 4, 8, 16] {
        let n = ((degree + 1) * (degree + 1)) as usize;
        let build = common::time(1, || {
            black_box(ShRotation::new(black_box(q), degree).unwrap());
        });
        let rot = ShRotation::new(q, degree).unwrap();
        let start: Vec<f64> = (0..n).map(|k| (k as f64).sin()).collect();
        let mut coefs = start.clone();
        let apply = common::time(1, || {
            rot.apply(black_box(&mut coefs), 1).unwrap();
        });
        let naive_build = common::time(1, || {
            black_box(projected(black_box(q), degree));
        });
        let m = projected(q, degree);
        let mut out = vec![0.0; n];
        let naive_apply = common::time(1, || {
            dense_apply(black_box(&m), black_box(&start), &mut out);
            black_box(&mut out);
        });
        // both ways rotate alike
        let mut ours = start.clone();
        rot.apply(&mut ours, 1).unwrap();
        dense_apply(&m, &start, &mut out);
        let diff = ours
            .iter()
            .zip(&out)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            diff < 1e-12,
            "degree {degree}: the two rotations differ by {diff}"
        );
        println!(
            "| {degree} | {n} | {build:.0} | {:.1} | {apply:.0} | {:.2} | {naive_build:.0} ({:.0}x) | {naive_apply:.0} ({:.1}x) |",
            build / n as f64,
            apply / n as f64,
            naive_build / build,
            naive_apply / apply,
        );
    }
}
