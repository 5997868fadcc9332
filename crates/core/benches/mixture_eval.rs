//! Batched mixture evaluation: `MixtureBatch::value_batch` (checked directions) and `value_batch_unit` at the
//! widest batch level of this CPU, `f32` and `f64`, beside the scalar `PreparedMixture::value_unit` (`f64`,
//! one direction at a time), for 1, 4 and 16 lobes of every kind, each figure next to its operation-count
//! floor. Prints the table of `BENCHMARKS.md`:
//!
//! ```text
//! cargo bench -p sfr-core --bench mixture_eval          # SFR_BENCH_KIND=vmf to run one kind
//! ```
//!
//! `SFR_BENCH_LEVEL` (`sse2`, `avx2+fma`, `avx512`) runs the kernels of a narrower level than the CPU's widest.
//!
//! Method: `SFR_BENCH_N` (default 256) fixed pseudo-random unit directions on the sphere as structure of
//! arrays (in L1 with their output); lobes with random frames and mid-range sharpness; the whole run is made
//! `SFR_BENCH_PASSES` times (default 3), each figure the minimum over the passes of the minimum over 9
//! samples (each at least 20 ms) of the mean time per direction.
//!
//! Floor of a level with `W` lanes per vector, in cycles per direction:
//! `lobes · (max(ops / 2, mul / R) / W + 4 div / W)`, `ops` every vector operation of the kernel body per lobe
//! (fma, mul, add, and the compares, selects, maxima and bit operations of `exp`/`ln` and the horizon masks,
//! each one issue slot of the two vector pipes this floor models, as `batch_eval`'s), `mul` its FMAs and
//! multiplies, `R` the vector FMAs the core issues per cycle at that width (measured, rounded to 1 or 2: a
//! core that runs each 512-bit operation on two 256-bit halves, as AMD Zen 4, issues one), `div` its
//! divisions (4 cycles each), counted by running the body on a counting lane type (`MixtureBatch::lobe_ops`);
//! loads, broadcasts and the per-direction scale and store
//! are left out. Cycles are converted at the clock measured under that level's vector FMAs.

use sfr_core::BatchLevel;
use sfr_core::batch::UnitDirs;
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::{Mixture, MixtureBatch};
mod common;

use common::{measured_ghz_under, time};
use std::hint::black_box;

/// A fixed mixture of `k` lobes of `kind`: frames from fixed directions, mid-range sharpness, equal weights.
fn mixture(kind: LobeKind, k: usize) -> Mixture {
    let axes = common::directions(false, 2 * k);
    let lobes: Vec<Lobe> = (0..k)
        .map(|i| {
            let frame = Frame::new(axes[2 * i], axes[2 * i + 1]).expect("frame");
            let t = i as f64 / k as f64;
            let s = match kind {
                LobeKind::Beckmann => [0.1 + 0.4 * t; 2],
                LobeKind::BeckmannAniso => [4.0 + 40.0 * t, 100.0 - 50.0 * t],
                LobeKind::CosineAniso => [5.0 + 50.0 * t, 100.0 - 40.0 * t],
                _ => [5.0 + 200.0 * t; 2],
            };
            Lobe::new(kind, frame, s).expect("lobe")
        })
        .collect();
    Mixture::new(kind, vec![1.0 / k as f64; k], lobes, 2.0).expect("mixture")
}

/// The floor in ns per direction of `lobes` lobes of `kind` in precision `T` with `lanes` lanes at `ghz`, on a
/// core issuing `fma_rate` vector multiplies and FMAs per cycle (two vector pipes in all).
fn floor_ns<T: sfr_core::BatchFloat>(
    kind: LobeKind,
    lobes: usize,
    lanes: usize,
    ghz: f64,
    fma_rate: f64,
) -> f64 {
    let o = MixtureBatch::lobe_ops::<T>(kind);
    let w = lanes as f64;
    let issue = f64::from(o.fma + o.mul + o.add + o.other) / (2.0 * w);
    let multiplies = f64::from(o.fma + o.mul) / (fma_rate * w);
    let per_lobe = issue.max(multiplies) + 4.0 * f64::from(o.div) / w;
    lobes as f64 * per_lobe / ghz
}

/// One row's timings (ns per direction), kept as the minimum over the passes.
#[derive(Clone, Copy)]
struct Times {
    scalar: f64,
    f32_checked: f64,
    f32_unit: f64,
    f64_checked: f64,
    f64_unit: f64,
}

fn measure(m: &Mixture, level: BatchLevel, n: usize) -> Times {
    let d = common::directions(false, n);
    let [x, y, z] = [0, 1, 2].map(|c| d.iter().map(|v| v[c]).collect::<Vec<f64>>());
    let [xf, yf, zf] = [&x, &y, &z].map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
    let prepared = m.prepared();
    let scalar = time(n, || {
        for v in &d {
            black_box(prepared.value_unit(black_box(*v)));
        }
    });
    let b = m.prepared_batch().at_batch_level(level).expect("available");
    let mut o32 = vec![0.0f32; n];
    let mut o64 = vec![0.0f64; n];
    let dirs32 = UnitDirs::new(&xf, &yf, &zf).expect("unit directions");
    let dirs64 = UnitDirs::new(&x, &y, &z).expect("unit directions");
    let f32_checked = time(n, || {
        b.value_batch(black_box(&xf), &yf, &zf, &mut o32)
            .expect("valid");
        black_box(&mut o32);
    });
    let f32_unit = time(n, || {
        b.value_batch_unit(black_box(&dirs32), &mut o32)
            .expect("out fits");
        black_box(&mut o32);
    });
    let f64_checked = time(n, || {
        b.value_batch(black_box(&x), &y, &z, &mut o64)
            .expect("valid");
        black_box(&mut o64);
    });
    let f64_unit = time(n, || {
        b.value_batch_unit(black_box(&dirs64), &mut o64)
            .expect("out fits");
        black_box(&mut o64);
    });
    Times {
        scalar,
        f32_checked,
        f32_unit,
        f64_checked,
        f64_unit,
    }
}

fn main() {
    // `cargo test --benches` runs bench binaries without `--bench`; keep that quick.
    if !std::env::args().any(|a| a == "--bench") {
        println!("mixture_eval: run with `cargo bench -p sfr-core --bench mixture_eval`");
        return;
    }
    let only = std::env::var("SFR_BENCH_KIND").ok();
    let n: usize = std::env::var("SFR_BENCH_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256);
    let passes: usize = std::env::var("SFR_BENCH_PASSES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
        .max(1);
    let level = match std::env::var("SFR_BENCH_LEVEL") {
        Ok(name) => *BatchLevel::available()
            .iter()
            .find(|l| l.name() == name)
            .unwrap_or_else(|| panic!("SFR_BENCH_LEVEL={name}: not a level this CPU runs")),
        Err(_) => BatchLevel::detect(),
    };
    let mut cases: Vec<(LobeKind, usize)> = Vec::new();
    for kind in LobeKind::ALL {
        if only.as_deref().is_none_or(|o| o == kind.name()) {
            cases.extend([1, 4, 16].map(|k| (kind, k)));
        }
    }
    let mixtures: Vec<Mixture> = cases.iter().map(|&(kind, k)| mixture(kind, k)).collect();
    let mut ghz = measured_ghz_under(level);
    let mut rows: Vec<Option<Times>> = vec![None; cases.len()];
    for _ in 0..passes {
        for (row, m) in rows.iter_mut().zip(&mixtures) {
            ghz = ghz.max(measured_ghz_under(level));
            let t = measure(m, level, n);
            *row = Some(match *row {
                Some(r) => Times {
                    scalar: r.scalar.min(t.scalar),
                    f32_checked: r.f32_checked.min(t.f32_checked),
                    f32_unit: r.f32_unit.min(t.f32_unit),
                    f64_checked: r.f64_checked.min(t.f64_checked),
                    f64_unit: r.f64_unit.min(t.f64_unit),
                },
                None => t,
            });
        }
    }
    // measured, rounded to whole pipes (two on most cores; one where 512-bit operations take both halves of
    // two 256-bit pipes), at most two
    let measured_rate = common::fma_per_cycle(level, ghz);
    let fma_rate = measured_rate.map_or(2.0, |r| r.round().clamp(1.0, 2.0));
    println!(
        "level {}; clock under its vector FMAs {ghz:.2} GHz (highest reading of the run; nominal {}); {}; {n} directions; {passes} passes, each cell the minimum",
        level.name(),
        common::nominal_ghz().map_or("unknown".to_owned(), |g| format!("{g:.2} GHz")),
        measured_rate.map_or(
            "FMA rate not measured (2 per cycle assumed)".to_owned(),
            |r| format!("{r:.2} independent vector FMAs per cycle (the floor takes {fma_rate})")
        ),
    );
    println!();
    println!(
        "| kind | lobes | ops / lobe f32 (fma+mul, add, other, div) | ops / lobe f64 | scalar f64 ns | f32 ns (x floor) | f32 checked ns | f64 ns (x floor) | f64 checked ns | scalar / f64 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let w32 = level.lanes_f32();
    let w64 = (w32 / 2).max(1);
    for (t, &(kind, k)) in rows.iter().zip(&cases) {
        let t = t.expect("measured");
        let (o32, o64) = (
            MixtureBatch::lobe_ops::<f32>(kind),
            MixtureBatch::lobe_ops::<f64>(kind),
        );
        let fl32 = floor_ns::<f32>(kind, k, w32, ghz, fma_rate);
        let fl64 = floor_ns::<f64>(kind, k, w64, ghz, fma_rate);
        println!(
            "| {kind} | {k} | {}+{}, {}, {} | {}+{}, {}, {} | {:.2} | {:.3} ({:.2}) | {:.3} | {:.3} ({:.2}) | {:.3} | {:.0}x |",
            o32.fma + o32.mul,
            o32.add,
            o32.other,
            o32.div,
            o64.fma + o64.mul,
            o64.add,
            o64.other,
            o64.div,
            t.scalar,
            t.f32_unit,
            t.f32_unit / fl32,
            t.f32_checked,
            t.f64_unit,
            t.f64_unit / fl64,
            t.f64_checked,
            t.scalar / t.f64_unit,
        );
    }
}
