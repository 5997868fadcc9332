//! Benchmark of basis evaluation: generated straight-line code (f32, f64), the runtime recurrence, and the
//! `sphrs` crate as a peer for SH, side by side in one run, with each figure next to the generator's own
//! operation count. Prints the Markdown table of `BENCHMARKS.md`:
//!
//! ```text
//! cargo bench -p sfr-core --bench basis_eval
//! ```
//!
//! Method: 1024 fixed pseudo-random directions in the family's domain, evaluated in a loop into one output
//! buffer; each figure is the minimum over 9 samples of the mean time per direction, each sample running for
//! at least 20 ms. The op-count floor assumes the scalar code issues two floating-point add/mul per cycle
//! (two FMA-capable ports, no FMA contraction in portable code), a division or square root every 4 cycles,
//! and one store per value per cycle; clock from `/proc/cpuinfo` (nominal, so the ratio is approximate).

use sfr_core::recurrence::Recurrence;
use sfr_core::{Basis, BatchLevel, Family, Ops};
mod common;

use common::time;
use std::hint::black_box;
use std::time::{Duration, Instant};

fn floor_ns(ops: Ops, stores: usize, ghz: f64) -> f64 {
    let cycles = f64::from(ops.mul + ops.add) / 2.0 + 4.0 * f64::from(ops.div + ops.sqrt);
    cycles.max(stores as f64) / ghz
}

fn main() {
    // `cargo test --benches` runs bench binaries with `--bench` absent; keep that quick.
    if !std::env::args().any(|a| a == "--bench") {
        println!("basis_eval: run with `cargo bench -p sfr-core --bench basis_eval`");
        return;
    }
    // warm up: let the clock settle before the first measured case
    let warm = Basis::new(Family::Sh, 10).unwrap();
    let mut scratch = vec![0.0; warm.len()];
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(500) {
        warm.eval_unit(black_box([0.0, 0.6, 0.8]), &mut scratch);
        black_box(&mut scratch);
    }
    let ghz = common::nominal_ghz().unwrap_or(3.0);
    println!("clock (nominal, /proc/cpuinfo): {ghz:.2} GHz");
    // the scalar f32 evaluators run AVX2 + FMA code from that batch level up
    let level = if Basis::new(Family::Sh, 2).unwrap().batch_level() >= BatchLevel::Avx2 {
        "avx2+fma"
    } else {
        "portable"
    };
    println!("dispatch level of the default f32 kernels: {level}");
    println!();
    println!(
        "| family | L | n | mul+add | div+sqrt | floor ns | f32 ns ({level}) | f32/floor | f32 portable ns | f64 ns (portable) | runtime f64 ns | sphrs f32 ns | sphrs/f32 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let cases: Vec<(Family, Vec<u32>)> = vec![
        (Family::Sh, vec![2, 4, 6, 8, 10]),
        (Family::Hsh, vec![4, 8]),
        (Family::HBasis, vec![4, 8]),
        (Family::Zernike, vec![4, 8]),
        (Family::Makhotkin, vec![4, 8]),
        (Family::MakhotkinOrthogonal, vec![4, 8]),
        (Family::MakhotkinModified, vec![4, 8]),
    ];
    let only = std::env::var("SFR_BENCH_FAMILY").ok();
    for (family, degrees) in cases {
        if only.as_deref().is_some_and(|f| f != family.name()) {
            continue;
        }
        let dirs = common::directions(family != Family::Sh, 1024);
        let dirs32: Vec<[f32; 3]> = dirs.iter().map(|d| d.map(|c| c as f32)).collect();
        for degree in degrees {
            let basis = Basis::new(family, degree).unwrap();
            let n = basis.len();
            let ops = basis.ops().unwrap();
            let mut out32 = vec![0.0f32; n];
            let mut out64 = vec![0.0f64; n];
            let t32 = time(dirs.len(), || {
                for d in &dirs32 {
                    basis.eval_unit_f32(black_box(*d), &mut out32);
                    black_box(&mut out32);
                }
            });
            let portable = basis
                .clone()
                .at_batch_level(BatchLevel::baseline())
                .expect("the baseline runs everywhere");
            let tp32 = time(dirs.len(), || {
                for d in &dirs32 {
                    portable.eval_unit_f32(black_box(*d), &mut out32);
                    black_box(&mut out32);
                }
            });
            let t64 = time(dirs.len(), || {
                for d in &dirs {
                    basis.eval_unit(black_box(*d), &mut out64);
                    black_box(&mut out64);
                }
            });
            let rec = Recurrence::new(family, degree);
            let trt = time(dirs.len(), || {
                for d in &dirs {
                    rec.eval(black_box(*d), &mut out64);
                    black_box(&mut out64);
                }
            });
            let (peer, ratio) = if family == Family::Sh {
                let set = sphrs::HarmonicsSet::new(degree as usize, sphrs::RealSH::Spherical);
                let coords: Vec<sphrs::Coordinates<f32>> = dirs32
                    .iter()
                    .map(|d| sphrs::Coordinates::cartesian(d[0], d[1], d[2]))
                    .collect();
                let t = time(coords.len(), || {
                    for c in &coords {
                        black_box(set.eval(black_box(c)));
                    }
                });
                (format!("{t:.1}"), format!("{:.0}x", t / t32))
            } else {
                ("-".into(), "-".into())
            };
            let floor = floor_ns(ops, n, ghz);
            println!(
                "| {family} | {degree} | {n} | {} | {} | {floor:.1} | {t32:.1} | {:.2} | {tp32:.1} | {t64:.1} | {trt:.1} | {peer} | {ratio} |",
                ops.mul + ops.add,
                ops.div + ops.sqrt,
                t32 / floor
            );
        }
    }
}
