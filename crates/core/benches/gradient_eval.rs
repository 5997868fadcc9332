//! Batched surface gradients (`Gradient::eval_batch`, values and gradients) beside the batched values alone
//! (`Basis::eval_batch`) and the scalar gradient call (`Gradient::eval`, one direction at a time), at the
//! widest batch level of this CPU, `f32` and `f64`. Prints the table of `BENCHMARKS.md`:
//!
//! ```text
//! cargo bench -p sfr-core --features gradient --bench gradient_eval   # SFR_BENCH_N, SFR_BENCH_PASSES
//! ```
//!
//! Method: `SFR_BENCH_N` (default 256, so that the output of four values per function stays in L2; at 4096
//! directions SH degree 10 writes 16 MB in `f64` and memory sets the time) fixed pseudo-random unit directions
//! of the family's domain, as structure of arrays; each figure the minimum over `SFR_BENCH_PASSES` passes
//! (default 3) of the minimum over 9 samples (each at least 20 ms) of the mean time per direction.

use sfr_core::batch::UnitDirs;
use sfr_core::gradient::GradientBlocks;
use sfr_core::{Basis, BasisBlocks, BatchLevel, Domain, Family};
mod common;

use common::time;
use std::hint::black_box;

#[derive(Clone, Copy)]
struct Times {
    scalar: f64,
    values32: f64,
    gradient32: f64,
    values64: f64,
    gradient64: f64,
}

fn measure(basis: &Basis, n: usize) -> Times {
    let d = common::directions(basis.domain() == Domain::UpperHemisphere, n);
    let [x, y, z] = [0, 1, 2].map(|c| d.iter().map(|v| v[c]).collect::<Vec<f64>>());
    let [xf, yf, zf] = [&x, &y, &z].map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
    let g = basis.gradient().expect("generated degree");
    let (d64, d32) = (
        UnitDirs::new(&x, &y, &z).expect("unit"),
        UnitDirs::new(&xf, &yf, &zf).expect("unit"),
    );
    let (mut v, mut gr) = (vec![0.0; basis.len()], vec![[0.0; 3]; basis.len()]);
    let scalar = time(n, || {
        for dir in &d {
            g.eval(black_box(*dir), &mut v, &mut gr).expect("in domain");
        }
        black_box(&mut gr);
    });
    let (mut b32, mut b64) = (BasisBlocks::new(), BasisBlocks::new());
    let (mut g32, mut g64) = (GradientBlocks::new(), GradientBlocks::new());
    let values32 = time(n, || {
        basis
            .eval_batch(black_box(&d32), &mut b32)
            .expect("in domain");
        black_box(&mut b32);
    });
    let gradient32 = time(n, || {
        g.eval_batch(black_box(&d32), &mut g32).expect("in domain");
        black_box(&mut g32);
    });
    let values64 = time(n, || {
        basis
            .eval_batch(black_box(&d64), &mut b64)
            .expect("in domain");
        black_box(&mut b64);
    });
    let gradient64 = time(n, || {
        g.eval_batch(black_box(&d64), &mut g64).expect("in domain");
        black_box(&mut g64);
    });
    Times {
        scalar,
        values32,
        gradient32,
        values64,
        gradient64,
    }
}

fn main() {
    // `cargo test --benches` runs bench binaries without `--bench`; keep that quick.
    if !std::env::args().any(|a| a == "--bench") {
        println!(
            "gradient_eval: run with `cargo bench -p sfr-core --features gradient --bench gradient_eval`"
        );
        return;
    }
    let n: usize = std::env::var("SFR_BENCH_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256);
    let passes: usize = std::env::var("SFR_BENCH_PASSES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
        .max(1);
    let cases: Vec<(Family, u32)> = [2, 4, 6, 8, 10]
        .map(|l| (Family::Sh, l))
        .into_iter()
        .chain([4, 8].map(|l| (Family::Hsh, l)))
        .chain([4, 8].map(|l| (Family::MakhotkinModified, l)))
        .collect();
    let bases: Vec<Basis> = cases
        .iter()
        .map(|&(f, l)| Basis::new(f, l).expect("basis"))
        .collect();
    let mut rows: Vec<Option<Times>> = vec![None; bases.len()];
    for _ in 0..passes {
        for (row, b) in rows.iter_mut().zip(&bases) {
            let t = measure(b, n);
            *row = Some(match *row {
                Some(r) => Times {
                    scalar: r.scalar.min(t.scalar),
                    values32: r.values32.min(t.values32),
                    gradient32: r.gradient32.min(t.gradient32),
                    values64: r.values64.min(t.values64),
                    gradient64: r.gradient64.min(t.gradient64),
                },
                None => t,
            });
        }
    }
    println!(
        "level {}; nominal clock {}; {n} directions; {passes} passes, each cell the minimum",
        BatchLevel::detect().name(),
        common::nominal_ghz().map_or("unknown".to_owned(), |g| format!("{g:.2} GHz"))
    );
    println!();
    println!(
        "| family | L | functions | scalar gradient f64 ns | values f32 ns | gradient f32 ns (x values) | values f64 ns | gradient f64 ns (x values) | scalar / batched f64 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (t, b) in rows.iter().zip(&bases) {
        let t = t.expect("measured");
        println!(
            "| {} | {} | {} | {:.1} | {:.2} | {:.2} ({:.1}) | {:.2} | {:.2} ({:.1}) | {:.0}x |",
            b.name(),
            b.degree(),
            b.len(),
            t.scalar,
            t.values32,
            t.gradient32,
            t.gradient32 / t.values32,
            t.values64,
            t.gradient64,
            t.gradient64 / t.values64,
            t.scalar / t.gradient64,
        );
    }
}
