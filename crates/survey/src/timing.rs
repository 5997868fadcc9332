//! Evaluation time of a fitted model, measured in the survey's own run: nanoseconds per direction for a batch
//! of directions of the scene, on the calling thread.
//!
//! These figures are measurements, not results: they vary between machines and runs (the survey's other
//! columns are deterministic). Each is the best of five timed rounds, each round repeating the batch until it has
//! lasted its share of the budget, after one untimed warm-up pass; the best round is the least disturbed by
//! other work on the machine.

use crate::representation::Model;
use crate::scene::Scene;
use sfr_core::batch::UnitDirs;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// How many directions a timing batch holds at most.
pub const BATCH: usize = 4096;

/// Up to [`BATCH`] directions of the scene, evenly strided through its samples (deterministic).
pub fn timing_directions(scene: &Scene) -> Vec<[f64; 3]> {
    let dirs = scene.samples.dirs();
    let stride = dirs.len().div_ceil(BATCH).max(1);
    dirs.iter().step_by(stride).copied().collect()
}

/// Nanoseconds per direction to evaluate `model` at `dirs` (best of 5 rounds of `budget / 5` each), on the
/// calling thread, the directions given to it as checked structure of arrays ([`UnitDirs`]); NaN when there
/// is none or the model refuses them.
pub fn eval_ns(model: &Model, dirs: &[[f64; 3]], budget: Duration) -> f64 {
    if dirs.is_empty() {
        return f64::NAN;
    }
    let [x, y, z] = crate::representation::soa(dirs);
    let Ok(dirs) = UnitDirs::new(&x, &y, &z) else {
        return f64::NAN;
    };
    let mut out = vec![0.0; dirs.len()];
    if model.eval_batch(&dirs, &mut out).is_err() {
        return f64::NAN;
    }
    black_box(&out);
    let round = budget / 5;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = Instant::now();
        let mut passes = 0u32;
        loop {
            let _ = model.eval_batch(black_box(&dirs), &mut out);
            black_box(&out);
            passes += 1;
            if start.elapsed() >= round {
                break;
            }
        }
        let ns = start.elapsed().as_secs_f64() * 1e9 / (f64::from(passes) * dirs.len() as f64);
        best = best.min(ns);
    }
    best
}
