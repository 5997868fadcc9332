//! What the benchmarks of this crate share: fixed pseudo-random directions, the timing loop, the nominal clock.

use sfr_core::BatchLevel;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// `n` fixed pseudo-random unit directions, uniform on the sphere or the upper hemisphere (xorshift64).
pub fn directions(hemisphere: bool, n: usize) -> Vec<[f64; 3]> {
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let z = if hemisphere {
                next()
            } else {
                2.0 * next() - 1.0
            };
            let phi = 2.0 * std::f64::consts::PI * next();
            let r = (1.0 - z * z).sqrt();
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect()
}

/// Minimum over 9 samples (each at least 20 ms) of ns per direction of `f`, which handles `per_call`
/// directions per call. The clock is read twice per sample, around a count of calls fixed beforehand (one
/// clock read costs 26-38 ns on this VM, as the `batch_eval` bench prints: 0.4-0.6 ns per direction of a
/// 64-direction call if read per call).
pub fn time(per_call: usize, mut f: impl FnMut()) -> f64 {
    // calls per sample: doubled until a run takes 2 ms, then scaled to 20 ms
    let mut calls = 1u64;
    let per_call_ns = loop {
        let start = Instant::now();
        for _ in 0..calls {
            f();
        }
        let t = start.elapsed();
        if t >= Duration::from_millis(2) {
            break t.as_nanos() as f64 / calls as f64;
        }
        calls *= 2;
    };
    let calls = ((20e6 / per_call_ns).ceil() as u64).max(1);
    let mut best = f64::INFINITY;
    for _ in 0..9 {
        let start = Instant::now();
        for _ in 0..calls {
            f();
        }
        let ns = start.elapsed().as_nanos() as f64 / (calls as f64 * per_call as f64);
        best = best.min(ns);
    }
    best
}

/// The nominal clock in GHz from `/proc/cpuinfo`, if it says.
pub fn nominal_ghz() -> Option<f64> {
    std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("cpu MHz"))
            .and_then(|l| l.split(':').nth(1)?.trim().parse::<f64>().ok())
            .map(|mhz| mhz / 1000.0)
    })
}

/// The core clock in GHz: a dependent chain of `rotate_left(1)` then `wrapping_add` (1 cycle each on any
/// x86-64 core; LLVM cannot shorten the chain), best of 9.
#[allow(dead_code, reason = "the batched benches' clock, not basis_eval's")]
pub fn measured_ghz() -> f64 {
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
#[allow(dead_code, reason = "the batched benches' clock, not basis_eval's")]
pub fn measured_ghz_under(level: BatchLevel) -> f64 {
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
#[allow(dead_code, reason = "the batched benches' clock, not basis_eval's")]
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

/// Vector FMAs issued per cycle at `level`'s width (`None` below AVX2): 12 independent accumulators (more than
/// two ports times a 4-cycle latency keep busy), timed against `ghz`. A core with two full-width FMA ports
/// reads 2; one that splits each 512-bit operation into two 256-bit halves reads about 1 at AVX-512.
#[allow(dead_code, reason = "the mixture bench's, not every bench's")]
pub fn fma_per_cycle(level: BatchLevel, ghz: f64) -> Option<f64> {
    const ITERS: u64 = 1_000_000;
    #[cfg(target_arch = "x86_64")]
    #[allow(
        unsafe_code,
        reason = "inline assembly of an instruction set detected at run time"
    )]
    {
        let run: unsafe fn(u64) = match level {
            BatchLevel::Avx512 => fma_throughput::zmm,
            BatchLevel::Avx2 => fma_throughput::ymm,
            _ => return None,
        };
        let mut best = f64::INFINITY;
        for _ in 0..9 {
            let start = Instant::now();
            // SAFETY: the level is available, so its instruction set was detected
            unsafe { run(ITERS) };
            best = best.min(start.elapsed().as_nanos() as f64);
        }
        return Some(96.0 * ITERS as f64 / (best * ghz));
    }
    #[allow(unreachable_code, reason = "other architectures")]
    {
        let _ = (level, ghz);
        None
    }
}

/// 96 vector FMAs per iteration on 12 independent accumulators.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code, reason = "inline assembly")]
#[allow(dead_code, reason = "the mixture bench's, not every bench's")]
mod fma_throughput {
    macro_rules! throughput {
        ($name:ident, $feature:literal, $r:literal) => {
            #[target_feature(enable = $feature)]
            pub unsafe fn $name(iters: u64) {
                // SAFETY: registers are declared; the caller checked the instruction set
                unsafe {
                    core::arch::asm!(
                        concat!("vxorps ", $r, "12, ", $r, "12, ", $r, "12"),
                        "2:",
                        ".rept 8",
                        concat!("vfmadd231ps ", $r, "0, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "1, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "2, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "3, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "4, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "5, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "6, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "7, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "8, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "9, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "10, ", $r, "12, ", $r, "12"),
                        concat!("vfmadd231ps ", $r, "11, ", $r, "12, ", $r, "12"),
                        ".endr",
                        "dec {n}", "jnz 2b",
                        "vzeroupper",
                        n = inout(reg) iters => _,
                        out("xmm0") _, out("xmm1") _, out("xmm2") _, out("xmm3") _,
                        out("xmm4") _, out("xmm5") _, out("xmm6") _, out("xmm7") _, out("xmm8") _,
                        out("xmm9") _, out("xmm10") _, out("xmm11") _, out("xmm12") _,
                        options(nostack, nomem),
                    );
                }
            }
        };
    }
    throughput!(zmm, "avx512f", "zmm");
    throughput!(ymm, "avx2,fma", "ymm");
}
