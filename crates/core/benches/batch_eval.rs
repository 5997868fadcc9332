//! Batched evaluation (issue 6): the scalar generated code, the batched kernels at every instruction set this
//! CPU runs, the fused reconstruction, and the `sphrs` crate, side by side in one run, each figure next to
//! its operation-count floor; then the projection of a 1024x512 map, by `project_batch` over its pixels and by
//! `project_lat_long` over its grid. Prints the tables of `BENCHMARKS.md`:
//!
//! ```text
//! cargo bench -p sfr-core --bench batch_eval          # SFR_BENCH_FAMILY=sh to run one family
//! ```
//!
//! Method: `SFR_BENCH_N` (default 64) fixed pseudo-random directions of the family's domain as structure of
//! arrays; each figure is the minimum over 9 samples (each at least 20 ms) of the mean time per direction.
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

use sfr_core::{Basis, BasisBlocks, BatchLevel, Family, Ops};
mod common;

use common::time;
use std::hint::black_box;
use std::time::Instant;

/// `n` fixed directions of the domain as structure of arrays.
fn directions(hemisphere: bool, n: usize) -> [Vec<f64>; 3] {
    let d = common::directions(hemisphere, n);
    [0, 1, 2].map(|c| d.iter().map(|v| v[c]).collect())
}

/// The core clock in GHz: a dependent chain of `rotate_left(1)` then `wrapping_add` (1 cycle each on any
/// x86-64 core; LLVM cannot shorten the chain), best of 9.
fn measured_ghz() -> f64 {
    const STEPS: u64 = 50_000_000;
    let mut best = f64::INFINITY;
    for _ in 0..9 {
        let mut x = black_box(0x9E37_79B9_7F4A_7C15u64);
        let c = black_box(0x2545_F491_4F6C_DD1Du64);
        let start = Instant::now();
        for _ in 0..STEPS {
            x = x.rotate_left(1).wrapping_add(c);
        }
        black_box(x);
        best = best.min(start.elapsed().as_nanos() as f64);
    }
    2.0 * STEPS as f64 / best
}

/// The core clock in GHz while the level's vector FMAs run (cores lower it under 512-bit arithmetic: on this
/// VM 3.32 against 3.54 GHz): the chain of [`measured_ghz`] with 64 independent FMAs of the level's width
/// interleaved per 64 cycles, best of 9; the plain clock for levels without FMA.
fn measured_ghz_under(level: BatchLevel) -> f64 {
    const ITERS: u64 = 2_000_000;
    #[cfg(target_arch = "x86_64")]
    #[allow(
        unsafe_code,
        reason = "inline assembly of an instruction set detected at run time"
    )]
    {
        let run: Option<unsafe fn(u64)> = match level {
            BatchLevel::Avx512 => Some(chain_with_fma::zmm),
            BatchLevel::Avx2 => Some(chain_with_fma::ymm),
            _ => None,
        };
        if let Some(run) = run {
            let mut best = f64::INFINITY;
            for _ in 0..9 {
                let start = Instant::now();
                // SAFETY: the level is available, so its instruction set was detected
                unsafe { run(ITERS) };
                best = best.min(start.elapsed().as_nanos() as f64);
            }
            return 64.0 * ITERS as f64 / best;
        }
    }
    let _ = level;
    measured_ghz()
}

/// 64 dependent integer steps (one cycle each) with 64 independent vector FMAs per iteration (one per cycle,
/// half of what two FMA ports take, so the chain sets the time).
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code, reason = "inline assembly")]
mod chain_with_fma {
    macro_rules! chain {
        ($name:ident, $feature:literal, $r:literal) => {
            #[target_feature(enable = $feature)]
            pub unsafe fn $name(iters: u64) {
                // SAFETY: registers are declared; the caller checked the instruction set
                unsafe {
                    core::arch::asm!(
                        concat!("vxorps ", $r, "8, ", $r, "8, ", $r, "8"),
                        "2:",
                        ".rept 8",
                        "rol {x}, 1", "add {x}, {c}", "rol {x}, 1", "add {x}, {c}",
                        "rol {x}, 1", "add {x}, {c}", "rol {x}, 1", "add {x}, {c}",
                        concat!("vfmadd231ps ", $r, "0, ", $r, "8, ", $r, "8"),
                        concat!("vfmadd231ps ", $r, "1, ", $r, "8, ", $r, "8"),
                        concat!("vfmadd231ps ", $r, "2, ", $r, "8, ", $r, "8"),
                        concat!("vfmadd231ps ", $r, "3, ", $r, "8, ", $r, "8"),
                        concat!("vfmadd231ps ", $r, "4, ", $r, "8, ", $r, "8"),
                        concat!("vfmadd231ps ", $r, "5, ", $r, "8, ", $r, "8"),
                        concat!("vfmadd231ps ", $r, "6, ", $r, "8, ", $r, "8"),
                        concat!("vfmadd231ps ", $r, "7, ", $r, "8, ", $r, "8"),
                        ".endr",
                        "dec {n}", "jnz 2b",
                        "vzeroupper",
                        x = inout(reg) 1u64 => _, c = in(reg) 12345u64, n = inout(reg) iters => _,
                        out("xmm0") _, out("xmm1") _, out("xmm2") _, out("xmm3") _,
                        out("xmm4") _, out("xmm5") _, out("xmm6") _, out("xmm7") _, out("xmm8") _,
                        options(nostack, nomem),
                    );
                }
            }
        };
    }
    chain!(zmm, "avx512f", "zmm");
    chain!(ymm, "avx2,fma", "ymm");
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

/// Arithmetic floor in cycles per direction with `lanes` lanes.
fn arith_cycles(ops: Ops, lanes: usize) -> f64 {
    let w = lanes as f64;
    f64::from(ops.fma + ops.mul + ops.add) / (2.0 * w) + 4.0 * f64::from(ops.div + ops.sqrt) / w
}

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
    let ghz = measured_ghz();
    let levels = BatchLevel::available();
    let widest = *levels.last().expect("a level");
    // the clocks are measured again before every row and the highest reading kept: a reading taken while the
    // host runs something else on this core is low, and would put figures below their floor
    let mut level_ghz: Vec<f64> = levels.iter().map(|&l| measured_ghz_under(l)).collect();
    println!(
        "clock: {ghz:.2} GHz measured (nominal {}); under each level's vector FMAs: {}; {n} directions; one clock read {:.0} ns",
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

    let mut cases: Vec<(Family, Vec<u32>)> = vec![(Family::Sh, (2..=10).collect())];
    for f in [
        Family::Hsh,
        Family::HBasis,
        Family::Zernike,
        Family::Makhotkin,
        Family::MakhotkinOrthogonal,
        Family::MakhotkinModified,
    ] {
        cases.push((f, vec![4, 8]));
    }
    for (family, degrees) in cases {
        if only.as_deref().is_some_and(|o| o != family.name()) {
            continue;
        }
        let [x, y, z] = directions(family.domain() != sfr_core::Domain::Sphere, n);
        let [xf, yf, zf] = [&x, &y, &z].map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
        for degree in degrees {
            for (g, &l) in level_ghz.iter_mut().zip(&levels) {
                *g = g.max(measured_ghz_under(l));
            }
            let widest_ghz = *level_ghz.last().expect("a level");
            let basis = Basis::new(family, degree).expect("basis");
            let nf = basis.len();
            let ops = batch_ops(family, degree);
            let mut row = format!(
                "| {family} | {degree} | {nf} | {} | {} |",
                ops.fma + ops.mul + ops.add,
                ops.div + ops.sqrt
            );
            // scalar generated f32 code, one direction at a time
            let mut one = vec![0.0f32; nf];
            let t_scalar = time(n, || {
                for i in 0..n {
                    basis.eval_unit_f32([xf[i], yf[i], zf[i]], &mut one);
                    black_box(&mut one);
                }
            });
            row += &format!(" {t_scalar:.2} |");
            let mut out32 = BasisBlocks::new();
            let mut t_widest = f64::NAN;
            for (&level, &ghz) in levels.iter().zip(&level_ghz) {
                let b = basis.clone().at_batch_level(level).expect("available");
                let t = time(n, || {
                    b.eval_batch_unit(black_box(&xf), &yf, &zf, &mut out32);
                    black_box(&mut out32);
                });
                let w = level.lanes_f32();
                let floor = arith_cycles(ops, w).max(nf as f64 / w as f64) / ghz;
                row += &format!(" {t:.2} ({:.2}) |", t / floor);
                t_widest = t;
            }
            let b = basis.clone().at_batch_level(widest).expect("available");
            let mut out64 = BasisBlocks::new();
            let t64 = time(n, || {
                b.eval_batch_unit(black_box(&x), &y, &z, &mut out64);
                black_box(&mut out64);
            });
            let w64 = widest.lanes_f32() / 2;
            let floor64 =
                arith_cycles(ops, w64.max(1)).max(nf as f64 / w64.max(1) as f64) / widest_ghz;
            row += &format!(" {t64:.2} ({:.2}) |", t64 / floor64);
            let coef: Vec<f32> = (0..nf).map(|k| 1.0 / (1.0 + k as f32)).collect();
            let mut rec = vec![0.0f32; n];
            let t_fused = time(n, || {
                b.reconstruct_batch(black_box(&coef), 1, &xf, &yf, &zf, &mut rec);
                black_box(&mut rec);
            });
            row += &format!(" {t_fused:.2} ({:.2}) |", t_fused / t_widest);
            if family == Family::Sh {
                let set = sphrs::HarmonicsSet::new(degree as usize, sphrs::RealSH::Spherical);
                let coords: Vec<sphrs::Coordinates<f32>> = (0..n)
                    .map(|i| sphrs::Coordinates::cartesian(xf[i], yf[i], zf[i]))
                    .collect();
                let t = time(n, || {
                    for c in &coords {
                        black_box(set.eval(black_box(c)));
                    }
                });
                row += &format!(" {t:.1} | {:.0}x |", t / t_widest);
            } else {
                row += " - | - |";
            }
            println!("{row}");
        }
    }

    if only.as_deref().is_some_and(|o| o != "sh") {
        return;
    }
    // Projection of a 1024x512 equirectangular map onto SH degree 8: every pixel centre, its solid angle as
    // weight, a smooth value per channel.
    let widest_ghz = *level_ghz.last().expect("a level");
    println!();
    println!(
        "clock under the widest level's FMAs, highest reading of the run: {widest_ghz:.2} GHz"
    );
    println!();
    println!(
        "| projection, 1024x512 map, SH 8 | precision | channels | ns / pixel | ms / map | x eval floor |"
    );
    println!("|---|---|---|---|---|---|");
    let (w, h) = (1024usize, 512usize);
    let grid = sfr_core::LatLong::equirect(w, h).expect("grid");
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
    let ops = batch_ops(Family::Sh, 8);
    let lanes = widest.lanes_f32();
    for (precision, lanes) in [("f32", lanes), ("f64", lanes / 2)] {
        let floor = arith_cycles(ops, lanes).max(81.0 / lanes as f64) / widest_ghz;
        for channels in [1usize, 3] {
            let values: Vec<f64> = (0..npx * channels)
                .map(|i| 1.0 + dirs[2][i / channels] * (i % channels) as f64)
                .collect();
            let mut sums = vec![0.0; 81 * channels];
            let t = if precision == "f32" {
                let [x, y, z] = [&dirs[0], &dirs[1], &dirs[2]]
                    .map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
                let v32: Vec<f32> = values.iter().map(|&v| v as f32).collect();
                let w32: Vec<f32> = weights.iter().map(|&v| v as f32).collect();
                time(npx, || {
                    sums.fill(0.0);
                    sh8.project_batch(black_box(&v32), &w32, channels, &x, &y, &z, &mut sums);
                    black_box(&mut sums);
                })
            } else {
                time(npx, || {
                    sums.fill(0.0);
                    sh8.project_batch(
                        black_box(&values),
                        &weights,
                        channels,
                        &dirs[0],
                        &dirs[1],
                        &dirs[2],
                        &mut sums,
                    );
                    black_box(&mut sums);
                })
            };
            println!(
                "| {} `project_batch` | {precision} | {channels} | {t:.2} | {:.2} | {:.2} |",
                widest.name(),
                t * npx as f64 * 1e-6,
                t / floor
            );
            // the same map as a latitude-longitude grid (separation of variables)
            let t = if precision == "f32" {
                let v32: Vec<f32> = values.iter().map(|&v| v as f32).collect();
                time(npx, || {
                    sums.fill(0.0);
                    sh8.project_lat_long(&grid, black_box(&v32), channels, &mut sums)
                        .expect("grid");
                    black_box(&mut sums);
                })
            } else {
                time(npx, || {
                    sums.fill(0.0);
                    sh8.project_lat_long(&grid, black_box(&values), channels, &mut sums)
                        .expect("grid");
                    black_box(&mut sums);
                })
            };
            println!(
                "| {} `project_lat_long` | {precision} | {channels} | {t:.2} | {:.2} | {:.2} |",
                widest.name(),
                t * npx as f64 * 1e-6,
                t / floor
            );
        }
    }
}
