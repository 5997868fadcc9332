//! Batched evaluation: the scalar generated code, the batched kernels at every instruction set this
//! CPU runs, the fused reconstruction, and the `sphrs` crate, side by side in one run, each figure next to
//! its operation-count floor; then the projection of a 1024x512 map, by `project_batch` over its pixels and by
//! `project_lat_long` over its grid. Prints the tables of `BENCHMARKS.md`:
//!
//! ```text
//! cargo bench -p sfr-core --bench batch_eval          # SFR_BENCH_FAMILY=sh to run one family
//! ```
//!
//! Method: `SFR_BENCH_N` (default 64) fixed pseudo-random directions of the family's domain as structure of
//! arrays; the whole run is made `SFR_BENCH_PASSES` times (default 5), and each figure is the minimum over
//! the passes of the minimum over 9 samples (each at least 20 ms) of the mean time per direction.
//! The output of materialized evaluation (`BasisBlocks`, 64 x 81 x 4 B = 20 KiB at SH degree 8 f32, 31 KiB at
//! degree 10) is reused across calls and stays in L1, where the store floor applies; with more directions the
//! output streams to L2 and its bandwidth sets the time (`SFR_BENCH_N=1024`, `BENCHMARKS.md`).
//!
//! Floor of a level with `W` lanes per vector, in cycles per direction: the larger of the arithmetic floor
//! `(fma + mul + add) / (2 W) + 4 (div + sqrt) / W` (two FMA-capable ports; the batched code's own operation
//! counts, `sfr_core::ops::batch`) and, for materialized output, the store floor `functions / W` (one vector
//! store per cycle). Cycles are converted at the clock measured in the same run by a dependent chain of
//! integer rotate-and-add (2 cycles per step), not the nominal one, with that level's vector FMAs running
//! beside the chain (the core lowers its clock under 512-bit arithmetic).

use sfr_core::batch::{UnitDirs, WeightedValues};
use sfr_core::{Basis, BasisBlocks, BatchLevel, Family, Ops};
mod common;

use common::{measured_ghz, measured_ghz_under, time};
use std::hint::black_box;
use std::time::Instant;

/// `n` fixed directions of the domain as structure of arrays.
fn directions(hemisphere: bool, n: usize) -> [Vec<f64>; 3] {
    let d = common::directions(hemisphere, n);
    [0, 1, 2].map(|c| d.iter().map(|v| v[c]).collect())
}

/// Cost in ns of one `Instant::elapsed` (a clock read), mean of 10⁶.
fn clock_read_ns() -> f64 {
    const N: u32 = 1_000_000;
    let start = Instant::now();
    let mut s = 0u128;
    for _ in 0..N {
        s = s.wrapping_add(std::hint::black_box(start.elapsed()).as_nanos());
    }
    std::hint::black_box(s);
    start.elapsed().as_nanos() as f64 / f64::from(N)
}

/// The floor in ns per direction of a kernel of `ops` writing `functions` values with `lanes` lanes at
/// `ghz`: the larger of its arithmetic (two FMA ports, a division or square root 4 cycles) and its stores
/// (one vector per cycle).
fn floor_ns(ops: Ops, functions: usize, lanes: usize, ghz: f64) -> f64 {
    let w = lanes as f64;
    let arith = f64::from(ops.fma + ops.mul + ops.add) / (2.0 * w)
        + 4.0 * f64::from(ops.div + ops.sqrt) / w;
    arith.max(functions as f64 / w) / ghz
}

/// The map of the projection table: width and height of the equirectangular grid.
const MAP: (usize, usize) = (1024, 512);

fn batch_ops(family: Family, degree: u32) -> Ops {
    use sfr_core::ops::batch::*;
    let d = degree as usize;
    match family {
        Family::Sh => SH[d],
        Family::Hsh => HSH[d],
        Family::HBasis => HBASIS[d],
        Family::Zernike => ZERNIKE[d],
        Family::Makhotkin => MAKHOTKIN[d],
        Family::MakhotkinOrthogonal => MAKHOTKIN_ORTHOGONAL[d],
        Family::MakhotkinModified => MAKHOTKIN_MODIFIED[d],
        Family::H4 | Family::H6 => unreachable!("not benchmarked"),
    }
}

/// The timings of one table row (ns per direction), kept as the minimum over the passes.
#[derive(Clone)]
struct EvalTimes {
    scalar: f64,
    /// one per available level, narrowest first
    levels: Vec<f64>,
    /// the widest level in `f64`
    wide_f64: f64,
    fused: f64,
    sphrs: Option<f64>,
}

impl EvalTimes {
    fn keep_min(&mut self, other: &EvalTimes) {
        self.scalar = self.scalar.min(other.scalar);
        for (a, b) in self.levels.iter_mut().zip(&other.levels) {
            *a = a.min(*b);
        }
        self.wide_f64 = self.wide_f64.min(other.wide_f64);
        self.fused = self.fused.min(other.fused);
        self.sphrs = self.sphrs.zip(other.sphrs).map(|(a, b)| a.min(b));
    }
}

/// One pass over a row: the scalar code, every level in `f32`, the widest in `f64`, the fused
/// reconstruction and (for SH) `sphrs`, at `n` fixed directions.
fn measure_row(family: Family, degree: u32, n: usize, levels: &[BatchLevel]) -> EvalTimes {
    let widest = *levels.last().expect("a level");
    let [x, y, z] = directions(family.domain() != sfr_core::Domain::Sphere, n);
    let [xf, yf, zf] = [&x, &y, &z].map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
    let basis = Basis::new(family, degree).expect("basis");
    let nf = basis.len();
    // scalar generated f32 code, one direction at a time
    let mut one = vec![0.0f32; nf];
    let scalar = time(n, || {
        for i in 0..n {
            basis.eval_unit_f32([xf[i], yf[i], zf[i]], &mut one);
            black_box(&mut one);
        }
    });
    let mut out32 = BasisBlocks::new();
    let dirs32 = UnitDirs::new(&xf, &yf, &zf).expect("unit directions");
    let dirs64 = UnitDirs::new(&x, &y, &z).expect("unit directions");
    let per_level = levels
        .iter()
        .map(|&level| {
            let b = basis.clone().at_batch_level(level).expect("available");
            time(n, || {
                b.eval_batch(black_box(&dirs32), &mut out32)
                    .expect("in the domain");
                black_box(&mut out32);
            })
        })
        .collect();
    let b = basis.clone().at_batch_level(widest).expect("available");
    let mut out64 = BasisBlocks::new();
    let wide_f64 = time(n, || {
        b.eval_batch(black_box(&dirs64), &mut out64)
            .expect("in the domain");
        black_box(&mut out64);
    });
    let coef: Vec<f32> = (0..nf).map(|k| 1.0 / (1.0 + k as f32)).collect();
    let mut rec = vec![0.0f32; n];
    let fused = time(n, || {
        b.reconstruct_batch(black_box(&coef), 1, &dirs32, &mut rec)
            .expect("in the domain");
        black_box(&mut rec);
    });
    let sphrs = (family == Family::Sh).then(|| {
        let set = sphrs::HarmonicsSet::new(degree as usize, sphrs::RealSH::Spherical);
        let coords: Vec<sphrs::Coordinates<f32>> = (0..n)
            .map(|i| sphrs::Coordinates::cartesian(xf[i], yf[i], zf[i]))
            .collect();
        time(n, || {
            for c in &coords {
                black_box(set.eval(black_box(c)));
            }
        })
    });
    EvalTimes {
        scalar,
        levels: per_level,
        wide_f64,
        fused,
        sphrs,
    }
}

/// The projection cases of the second table: (kernel, precision, channels).
const PROJECTIONS: [(&str, &str, usize); 8] = [
    ("project_batch", "f32", 1),
    ("project_lat_long", "f32", 1),
    ("project_batch", "f32", 3),
    ("project_lat_long", "f32", 3),
    ("project_batch", "f64", 1),
    ("project_lat_long", "f64", 1),
    ("project_batch", "f64", 3),
    ("project_lat_long", "f64", 3),
];

/// One pass over the projection cases: ns per pixel of each, in the order of [`PROJECTIONS`].
/// Projection of a 1024x512 equirectangular map onto SH degree 8: every pixel centre, its solid angle as
/// weight, a smooth value per channel.
fn measure_projections(widest: BatchLevel) -> Vec<f64> {
    let grid = sfr_core::LatLong::equirect(MAP.0, MAP.1).expect("grid");
    let npx = grid.len();
    // the grid's pixels as samples, row by row, for `project_batch`
    let mut dirs = [Vec::new(), Vec::new(), Vec::new()];
    let mut weights = Vec::new();
    for (&theta, &dw) in grid.theta().iter().zip(grid.row_weights()) {
        for &phi in grid.phi() {
            dirs[0].push(theta.sin() * phi.cos());
            dirs[1].push(theta.sin() * phi.sin());
            dirs[2].push(theta.cos());
            weights.push(dw);
        }
    }
    let sh8 = Basis::new(Family::Sh, 8)
        .expect("basis")
        .at_batch_level(widest)
        .expect("available");
    let [x32, y32, z32] =
        [&dirs[0], &dirs[1], &dirs[2]].map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
    let w32: Vec<f32> = weights.iter().map(|&v| v as f32).collect();
    let dirs32 = UnitDirs::new(&x32, &y32, &z32).expect("unit directions");
    let dirs64 = UnitDirs::new(&dirs[0], &dirs[1], &dirs[2]).expect("unit directions");
    PROJECTIONS
        .iter()
        .map(|&(kernel, precision, channels)| {
            let values: Vec<f64> = (0..npx * channels)
                .map(|i| 1.0 + dirs[2][i / channels] * (i % channels) as f64)
                .collect();
            let v32: Vec<f32> = values.iter().map(|&v| v as f32).collect();
            let mut sums = vec![0.0; sh8.len() * channels];
            match (kernel, precision) {
                ("project_batch", "f32") => time(npx, || {
                    sums.fill(0.0);
                    let samples = WeightedValues {
                        values: black_box(&v32),
                        weights: &w32,
                        channels,
                    };
                    sh8.project_batch(samples, &dirs32, &mut sums)
                        .expect("lengths agree");
                    black_box(&mut sums);
                }),
                ("project_batch", _) => time(npx, || {
                    sums.fill(0.0);
                    let samples = WeightedValues {
                        values: black_box(&values),
                        weights: &weights,
                        channels,
                    };
                    sh8.project_batch(samples, &dirs64, &mut sums)
                        .expect("lengths agree");
                    black_box(&mut sums);
                }),
                (_, "f32") => time(npx, || {
                    sums.fill(0.0);
                    sh8.project_lat_long(&grid, black_box(&v32), channels, &mut sums)
                        .expect("grid");
                    black_box(&mut sums);
                }),
                _ => time(npx, || {
                    sums.fill(0.0);
                    sh8.project_lat_long(&grid, black_box(&values), channels, &mut sums)
                        .expect("grid");
                    black_box(&mut sums);
                }),
            }
        })
        .collect()
}

fn main() {
    // `cargo test --benches` runs bench binaries without `--bench`; keep that quick.
    if !std::env::args().any(|a| a == "--bench") {
        println!("batch_eval: run with `cargo bench -p sfr-core --bench batch_eval`");
        return;
    }
    let only = std::env::var("SFR_BENCH_FAMILY").ok();
    let n: usize = std::env::var("SFR_BENCH_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64);
    let passes: usize = std::env::var("SFR_BENCH_PASSES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5)
        .max(1);
    let ghz = measured_ghz();
    let levels = BatchLevel::available();
    let widest = *levels.last().expect("a level");

    // SH at degrees 2..=10, every other family of free degree (not h4, h6) at 4 and 8
    let mut cases: Vec<(Family, u32)> = (2..=10).map(|d| (Family::Sh, d)).collect();
    for f in Family::ALL {
        if f != Family::Sh && f.fixed_degree().is_none() {
            cases.extend([(f, 4), (f, 8)]);
        }
    }
    cases.retain(|(f, _)| only.as_deref().is_none_or(|o| o == f.name()));
    let project = only.as_deref().is_none_or(|o| o == "sh");

    // The whole run is repeated `passes` times and each cell keeps its minimum: a disturbance of the host
    // (this VM shares its cores) lasting longer than one cell's samples then costs a pass, not the figure.
    // The clocks are measured again before every row and the highest reading of the run kept: a reading
    // taken while the host runs something else on this core is low, and would put figures below their floor.
    let mut level_ghz: Vec<f64> = levels.iter().map(|&l| measured_ghz_under(l)).collect();
    let mut rows: Vec<Option<EvalTimes>> = vec![None; cases.len()];
    let mut projections = vec![f64::INFINITY; PROJECTIONS.len()];
    for _ in 0..passes {
        for (row, &(family, degree)) in rows.iter_mut().zip(&cases) {
            for (g, &l) in level_ghz.iter_mut().zip(&levels) {
                *g = g.max(measured_ghz_under(l));
            }
            let t = measure_row(family, degree, n, &levels);
            match row {
                Some(r) => r.keep_min(&t),
                None => *row = Some(t),
            }
        }
        if project {
            for (p, t) in projections.iter_mut().zip(measure_projections(widest)) {
                *p = p.min(t);
            }
        }
    }

    println!(
        "clock: {ghz:.2} GHz measured (nominal {}); under each level's vector FMAs, highest reading of the run: {}; {n} directions; {passes} passes, each cell the minimum; one clock read {:.0} ns",
        common::nominal_ghz().map_or("unknown".to_owned(), |g| format!("{g:.2} GHz")),
        levels
            .iter()
            .zip(&level_ghz)
            .map(|(l, g)| format!("{} {g:.2} GHz", l.name()))
            .collect::<Vec<_>>()
            .join(", "),
        clock_read_ns()
    );
    println!();
    let mut header = "| family | L | n | fma+mul+add | div+sqrt | scalar f32 ns |".to_owned();
    let mut rule = "|---|---|---|---|---|---|".to_owned();
    for l in &levels {
        header += &format!(" {} f32 ns (x floor) |", l.name());
        rule += "---|";
    }
    header += &format!(
        " {} f64 ns (x floor) | fused f32 ns (x eval) | sphrs f32 ns | sphrs / batched |",
        widest.name()
    );
    rule += "---|---|---|---|";
    println!("{header}\n{rule}");
    let widest_ghz = *level_ghz.last().expect("a level");
    for (t, &(family, degree)) in rows.iter().zip(&cases) {
        let t = t.as_ref().expect("measured");
        let nf = family.len(degree);
        let ops = batch_ops(family, degree);
        let mut row = format!(
            "| {family} | {degree} | {nf} | {} | {} | {:.2} |",
            ops.fma + ops.mul + ops.add,
            ops.div + ops.sqrt,
            t.scalar
        );
        for ((&level, &ghz), &tl) in levels.iter().zip(&level_ghz).zip(&t.levels) {
            let w = level.lanes_f32();
            let floor = floor_ns(ops, nf, w, ghz);
            row += &format!(" {tl:.2} ({:.2}) |", tl / floor);
        }
        let w64 = (widest.lanes_f32() / 2).max(1);
        let floor64 = floor_ns(ops, nf, w64, widest_ghz);
        let t_widest = *t.levels.last().expect("a level");
        row += &format!(
            " {:.2} ({:.2}) | {:.2} ({:.2}) |",
            t.wide_f64,
            t.wide_f64 / floor64,
            t.fused,
            t.fused / t_widest
        );
        match t.sphrs {
            Some(s) => row += &format!(" {s:.1} | {:.0}x |", s / t_widest),
            None => row += " - | - |",
        }
        println!("{row}");
    }

    if !project {
        return;
    }
    println!();
    println!(
        "clock under the widest level's FMAs, highest reading of the run: {widest_ghz:.2} GHz"
    );
    println!();
    println!(
        "| projection, 1024x512 map, SH 8 | precision | channels | ns / pixel | ms / map | x eval floor |"
    );
    println!("|---|---|---|---|---|---|");
    let ops = batch_ops(Family::Sh, 8);
    let npx = (MAP.0 * MAP.1) as f64;
    for (&(kernel, precision, channels), &t) in PROJECTIONS.iter().zip(&projections) {
        let lanes = if precision == "f32" {
            widest.lanes_f32()
        } else {
            widest.lanes_f32() / 2
        };
        let floor = floor_ns(ops, Family::Sh.len(8), lanes, widest_ghz);
        println!(
            "| {} `{kernel}` | {precision} | {channels} | {t:.2} | {:.2} | {:.2} |",
            widest.name(),
            t * npx * 1e-6,
            t / floor
        );
    }
}
