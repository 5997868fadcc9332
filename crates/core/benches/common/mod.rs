//! What the benchmarks of this crate share: fixed pseudo-random directions, the timing loop, the nominal clock.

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
