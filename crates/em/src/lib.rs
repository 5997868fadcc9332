//! sfr-em: weighted Expectation-Maximization for mixtures of the lobes of [`sfr_core::lobes`].
//!
//! Samples are directions `d_s` with values `f_s >= 0` and weights `w_s >= 0`; each contributes with effective
//! weight `a_s = f_s w_s`, where a multi-channel value is reduced to its luminance (see [`luminance`]). EM
//! maximizes the weighted log-likelihood `Σ a_s ln p(d_s)` of a mixture `p = Σ w_i p_i` of lobes of one kind:
//! the E-step in log space (log-sum-exp) and in parallel, the M-steps of seed §1 re-derived (docs/EM.md), the
//! component count fixed or chosen by BIC on the effective sample size.
//!
//! ```
//! use sfr_core::Samples;
//! use sfr_core::lobes::LobeKind;
//! use sfr_em::{Components, EmOptions, fit_mixture};
//! // a few directions around +z with unit values
//! let dirs = vec![[0.1, 0.0, 1.0], [0.0, 0.1, 1.0], [-0.1, 0.0, 1.0], [0.0, -0.1, 1.0], [0.0, 0.0, 1.0]];
//! let samples = Samples::new(dirs, vec![1.0; 5], 1, None)?;
//! let options = EmOptions { components: Components::Fixed(1), ..EmOptions::default() };
//! let fit = fit_mixture(&samples, LobeKind::Vmf, &options)?;
//! assert_eq!(fit.mixture.lobes.len(), 1);
//! assert!(fit.mixture.lobes[0].frame.axis[2] > 0.999);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// `!(x > 0.0)` is deliberate: it is also true for NaN. Index loops walk parallel per-component arrays.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use core::fmt;

use sfr_core::Samples;
use sfr_core::lobes::LobeKind;
use sfr_core::mixture::Mixture;

pub mod amplitudes;
mod batch;
mod em;
pub mod estimators;
mod events;
mod mstep;
pub mod sg;

pub use amplitudes::{AmplitudeFit, fit_amplitudes};
pub use events::{EmEvent, Move};

use em::Data;

/// How many components to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Components {
    /// Exactly `k` (fewer when the samples have fewer than `k` distinct directions; reported in the events).
    Fixed(usize),
    /// Chosen by BIC on the effective sample size, from 1 up to `max`, by splitting and merging components
    /// (docs/EM.md, "Component count").
    Auto {
        /// The largest count considered.
        max: usize,
    },
}

/// The E-step implementation, and with it that of the M-step's pass over the samples (docs/EM.md, "Batched
/// E-step and M-step").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EStep {
    /// Blocks of 128 samples × all components in structure-of-arrays, vectorized `exp`/`ln`, AVX-512 or AVX2 +
    /// FMA chosen at runtime (portable code otherwise), for the E-step and the M-step's sharpness statistics.
    /// The default.
    #[default]
    Batched,
    /// One sample at a time with `f64::exp` (and the scalar sharpness statistics): the reference
    /// implementation, kept for comparisons.
    Scalar,
}

/// MAP priors. Both are conjugate: the weights get a symmetric Dirichlet prior, each lobe's sharpness a prior
/// equivalent to `sharpness_pseudo_count` effective samples drawn from a lobe of the reference sharpness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prior {
    /// Symmetric Dirichlet concentration `α` of the weights: `w_i ∝ max(N_i + α - 1, 0)` with `N_i` the
    /// responsibility mass in effective samples. Default 1 (no prior: maximum likelihood).
    pub weight_alpha: f64,
    /// Pseudo-count `ν` of the sharpness prior in effective samples (0 disables it). Default 0.01: negligible for
    /// a component explaining hundreds of effective samples, enough to keep a component of one sample finite.
    pub sharpness_pseudo_count: f64,
    /// The prior's reference sharpness (also the initial one), in the kind's own parameter (κ, λ, α, β or the
    /// Beckmann roughness). Default `None`: 1 for every kind.
    pub reference_sharpness: Option<f64>,
}

impl Default for Prior {
    fn default() -> Self {
        Prior {
            weight_alpha: 1.0,
            sharpness_pseudo_count: 0.01,
            reference_sharpness: None,
        }
    }
}

impl Prior {
    /// The reference sharpness for `kind` (1 unless set).
    pub fn reference_sharpness(&self, _kind: LobeKind) -> f64 {
        self.reference_sharpness.unwrap_or(1.0)
    }
}

/// EM settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmOptions {
    /// Fixed count or automatic choice. Default `Auto { max: 8 }`.
    pub components: Components,
    /// Iteration cap (M-steps) per EM run. Default 500.
    pub max_iterations: usize,
    /// Convergence when the mean log-likelihood per effective sample `ℓ` changes by at most
    /// `tolerance · max(|ℓ|, 1)` between E-steps. Default 1e-7.
    pub tolerance: f64,
    /// Seed of the k-means++ initialization. Default 0.
    pub seed: u64,
    /// Upper bound on the sharpness (κ, λ, α, β; for isotropic Beckmann on `1/λ²`), besides the kind's range.
    /// Default `None` (the range only).
    pub sharpness_cap: Option<f64>,
    /// MAP priors.
    pub prior: Prior,
    /// Adaptive over-relaxation of the EM steps (docs/EM.md, "Iteration and convergence"): the same fixed
    /// points in fewer iterations, every accepted step raising the likelihood. Default `true`.
    pub overrelax: bool,
}

impl Default for EmOptions {
    fn default() -> Self {
        EmOptions {
            components: Components::Auto { max: 8 },
            max_iterations: 500,
            tolerance: 1e-7,
            seed: 0,
            sharpness_cap: None,
            prior: Prior::default(),
            overrelax: true,
        }
    }
}

/// A fitted mixture and how it was obtained.
#[derive(Clone, Debug)]
pub struct EmResult {
    /// The fitted mixture; its `scale` is the total mass `Σ f_s w_s` (the integral of `f` when the weights are
    /// solid angles, as for image pixels).
    pub mixture: Mixture,
    /// Weighted log-likelihood of the final mixture, `Σ a_s ln p(d_s)` with the effective weights rescaled to sum
    /// to `n_eff` (so it is comparable to an unweighted log-likelihood of `n_eff` samples).
    pub log_likelihood: f64,
    /// Effective sample size `(Σ a)² / Σ a²`.
    pub n_eff: f64,
    /// BIC `-2 LL + P ln n_eff` of the final mixture.
    pub bic: f64,
    /// M-steps of the final EM run.
    pub iterations: usize,
    /// Whether the final run met the tolerance (rather than the iteration cap).
    pub converged: bool,
    /// Log-likelihood after each E-step of the final run.
    pub history: Vec<f64>,
    /// Why components were added, removed, merged or reseeded, in order; also each component whose sharpness
    /// ended at a limit of its range and a [`Components::Auto`] search stopped by its cap.
    pub events: Vec<EmEvent>,
    /// The components whose sharpness ended at a limit of the kind's range or of the sharpness cap (not at a
    /// natural zero: a uniform vMF or cosine lobe is not clamped). Such a lobe is as sharp or as wide as EM may
    /// make it; its fit is suspect (for Beckmann, λ at its upper limit puts the mass near the lobe's horizon).
    pub sharpness_at_limit: Vec<usize>,
    /// Whether a [`Components::Auto`] search stopped at its cap although the last split had lowered the BIC:
    /// more components would probably be chosen with a higher cap.
    pub stopped_at_cap: bool,
}

/// How the amplitudes of a mixture fitted by EM are chosen (docs/EM.md, "Amplitudes").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Refine {
    /// EM's own: component weight times the total mass (the best *density*).
    None,
    /// Non-negative least squares against the samples' values with the lobes fixed ([`fit_amplitudes`]): the best
    /// *function* for those lobes, never worse in weighted RMSE than EM's. The default.
    #[default]
    Amplitudes,
}

impl Refine {
    /// `none` or `amplitudes`.
    pub fn name(self) -> &'static str {
        match self {
            Refine::None => "none",
            Refine::Amplitudes => "amplitudes",
        }
    }
}

impl core::str::FromStr for Refine {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(Refine::None),
            "amplitudes" => Ok(Refine::Amplitudes),
            _ => Err(format!(
                "unknown refinement '{s}' (known: none, amplitudes)"
            )),
        }
    }
}

/// Why EM refused the input.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum EmError {
    /// A sample value is negative (EM fits densities: it needs `f >= 0`).
    NegativeValue {
        /// The sample.
        index: usize,
        /// The channel.
        channel: usize,
        /// The value.
        value: f64,
    },
    /// Every effective weight `f_s w_s` is zero.
    ZeroTotalWeight,
    /// An effective weight `f_s w_s` (luminance times weight), or their sum, overflows `f64`.
    Overflow {
        /// The first sample whose weight overflows, or `None` when only the sum does.
        index: Option<usize>,
    },
    /// An option is out of range.
    InvalidOptions(String),
}

impl fmt::Display for EmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EmError::NegativeValue {
                index,
                channel,
                value,
            } => write!(
                f,
                "sample {index} has negative value {value} in channel {channel}; EM needs values >= 0"
            ),
            EmError::ZeroTotalWeight => {
                f.write_str("every sample has zero value or zero weight; nothing to fit")
            }
            EmError::Overflow { index: Some(i) } => write!(
                f,
                "sample {i}: value times weight overflows f64; scale the input down"
            ),
            EmError::Overflow { index: None } => write!(
                f,
                "the sum of values times weights overflows f64; scale the input down"
            ),
            EmError::InvalidOptions(m) => write!(f, "invalid EM options: {m}"),
        }
    }
}

impl std::error::Error for EmError {}

/// The scalar EM fits for a value with `channels` channels: the value itself for one channel, the mean of two,
/// Rec. 709 luminance `0.2126 R + 0.7152 G + 0.0722 B` of the first three for three or four (a fourth channel,
/// e.g. alpha, is ignored).
pub fn luminance(v: &[f64]) -> f64 {
    match v.len() {
        1 => v[0],
        2 => 0.5 * (v[0] + v[1]),
        _ => 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2],
    }
}

fn check_options(kind: LobeKind, o: &EmOptions) -> Result<(), EmError> {
    let bad = |m: String| Err(EmError::InvalidOptions(m));
    match o.components {
        Components::Fixed(0) => return bad("Fixed(0) components".into()),
        Components::Auto { max: 0 } => return bad("Auto { max: 0 } components".into()),
        _ => {}
    }
    if !(o.tolerance >= 0.0 && o.tolerance.is_finite()) {
        return bad(format!("tolerance {} must be finite and >= 0", o.tolerance));
    }
    if let Some(c) = o.sharpness_cap
        && !(c > 0.0)
    {
        return bad(format!("sharpness cap {c} must be > 0"));
    }
    let p = &o.prior;
    if !(p.weight_alpha > 0.0 && p.weight_alpha.is_finite()) {
        return bad(format!(
            "Dirichlet alpha {} must be finite and > 0",
            p.weight_alpha
        ));
    }
    if !(p.sharpness_pseudo_count >= 0.0 && p.sharpness_pseudo_count.is_finite()) {
        return bad(format!(
            "sharpness pseudo-count {} must be finite and >= 0",
            p.sharpness_pseudo_count
        ));
    }
    let s0 = p.reference_sharpness(kind);
    let (lo, hi) = kind.sharpness_range();
    if !(lo..=hi).contains(&s0) {
        return bad(format!(
            "reference sharpness {s0} outside the {kind} range [{lo:e}, {hi:e}]"
        ));
    }
    Ok(())
}

fn prepare(samples: &Samples, estep: EStep) -> Result<(Data, f64), EmError> {
    let c = samples.channels();
    let (mut dirs, mut a) = (Vec::new(), Vec::new());
    for (index, ((d, v), &w)) in samples
        .dirs()
        .iter()
        .zip(samples.values().chunks(c))
        .zip(samples.weights())
        .enumerate()
    {
        if let Some((channel, &value)) = v.iter().enumerate().find(|(_, x)| **x < 0.0) {
            return Err(EmError::NegativeValue {
                index,
                channel,
                value,
            });
        }
        let e = luminance(v) * w;
        if e.is_infinite() {
            return Err(EmError::Overflow { index: Some(index) });
        }
        if e > 0.0 {
            dirs.push(*d);
            a.push(e);
        }
    }
    let total: f64 = a.iter().sum();
    if total.is_infinite() {
        return Err(EmError::Overflow { index: None });
    }
    if dirs.is_empty() || !(total > 0.0) {
        return Err(EmError::ZeroTotalWeight);
    }
    // rescale by the largest weight first so that the sum of squares cannot overflow or underflow
    let big = a.iter().copied().fold(0.0, f64::max);
    let (s1, s2) = a.iter().fold((0.0, 0.0), |(s1, s2), &v| {
        (s1 + v / big, s2 + (v / big) * (v / big))
    });
    let n_eff = s1 * s1 / s2;
    let k = n_eff / s1;
    a.iter_mut().for_each(|v| *v = *v / big * k);
    Ok((Data::new(dirs, a, n_eff, estep), total))
}

/// Fits a mixture of `kind` lobes to the samples by weighted EM (see the crate docs and docs/EM.md).
///
/// Errors: a negative sample value, zero total effective weight, or invalid options. Degenerate input otherwise
/// gives a finite mixture (never NaN): fewer components than asked when there are fewer distinct directions,
/// sharpness at the cap when all samples coincide, empty components reseeded or removed (listed in `events`).
pub fn fit_mixture(
    samples: &Samples,
    kind: LobeKind,
    options: &EmOptions,
) -> Result<EmResult, EmError> {
    fit_mixture_with(samples, kind, options, EStep::Batched)
}

/// [`fit_mixture`] with a chosen E-step implementation (for benchmarks and comparisons; [`fit_mixture`] uses
/// [`EStep::Batched`]).
pub fn fit_mixture_with(
    samples: &Samples,
    kind: LobeKind,
    options: &EmOptions,
    estep: EStep,
) -> Result<EmResult, EmError> {
    check_options(kind, options)?;
    let (data, scale) = prepare(samples, estep)?;
    let mut events = Vec::new();
    let n = data.dirs.len();
    let run = match options.components {
        Components::Fixed(k) => {
            let k = if k > n {
                events.push(EmEvent::FewerSamplesThanComponents {
                    requested: k,
                    samples: n,
                });
                n
            } else {
                k
            };
            let model = em::initialize(&data, kind, k, options);
            if model.len() < k {
                events.push(EmEvent::FewerDirectionsThanComponents {
                    requested: k,
                    distinct: model.len(),
                });
            }
            em::run(&data, model, options, &mut events)
        }
        Components::Auto { max } => auto(&data, kind, max.min(n), options, &mut events),
    };
    Ok(finish(
        &data,
        kind,
        options.sharpness_cap,
        scale,
        run,
        events,
    ))
}

/// Refines a given mixture: EM from `start` (its kind, weights and lobes; the weights are renormalized), then
/// the BIC-gated merge phase of [`Components::Auto`] (docs/EM.md, "Component count"): the pair of components
/// whose responsibilities overlap most is merged and kept if the converged BIC is lower, until no merge lowers
/// it. No splits; `options.components` is ignored. Use it to prune an over-complete mixture (e.g. one fitted
/// with too many [`Components::Fixed`] components, or a hand-made start).
///
/// Errors: those of [`fit_mixture`], and [`EmError::InvalidOptions`] for a start without components, with
/// weights and lobes of different lengths, weights negative, non-finite or summing to 0, lobes of another kind
/// or with sharpness outside the kind's range.
pub fn refine_mixture(
    samples: &Samples,
    start: &Mixture,
    options: &EmOptions,
) -> Result<EmResult, EmError> {
    let kind = start.kind;
    let (data, scale, model) = from_start(samples, start, options)?;
    let mut events = Vec::new();
    let mut best = em::run(&data, model, options, &mut events);
    let mut best_bic = em::bic(best.ll, kind, best.model.len(), data.n_eff);
    events.push(EmEvent::Start {
        components: best.model.len(),
        given: true,
        log_likelihood: best.ll,
        bic: best_bic,
    });
    merge_phase(&data, kind, options, &mut best, &mut best_bic, &mut events);
    Ok(finish(
        &data,
        kind,
        options.sharpness_cap,
        scale,
        best,
        events,
    ))
}

/// EM from a given mixture with its component count held (no splits, no merges; `options.components` is
/// ignored): a warm start, e.g. from a smaller fit grown by [`grown_start`]. Errors: those of [`refine_mixture`].
pub fn fit_mixture_from(
    samples: &Samples,
    start: &Mixture,
    options: &EmOptions,
) -> Result<EmResult, EmError> {
    let (data, scale, model) = from_start(samples, start, options)?;
    let mut events = Vec::new();
    let run = em::run(&data, model, options, &mut events);
    Ok(finish(
        &data,
        start.kind,
        options.sharpness_cap,
        scale,
        run,
        events,
    ))
}

/// The checks of [`refine_mixture`] and [`fit_mixture_from`], the prepared data and the starting model.
fn from_start(
    samples: &Samples,
    start: &Mixture,
    options: &EmOptions,
) -> Result<(Data, f64, em::Model), EmError> {
    let kind = start.kind;
    check_options(kind, options)?;
    let bad = |m: &str| Err(EmError::InvalidOptions(format!("start mixture: {m}")));
    if start.lobes.is_empty() {
        return bad("no components");
    }
    if start.weights.len() != start.lobes.len() {
        return bad("weights and lobes differ in length");
    }
    let total: f64 = start.weights.iter().sum();
    if start.weights.iter().any(|w| !(*w >= 0.0 && w.is_finite()))
        || !(total > 0.0 && total.is_finite())
    {
        return bad("weights must be finite, >= 0 and not all 0");
    }
    let (lo, hi) = kind.sharpness_range();
    if start
        .lobes
        .iter()
        .any(|l| l.kind != kind || !l.sharpness.iter().all(|s| (lo..=hi).contains(s)))
    {
        return bad("every lobe must be of the mixture's kind with sharpness in the kind's range");
    }
    let (data, scale) = prepare(samples, EStep::Batched)?;
    let model = em::Model {
        kind,
        weights: start.weights.iter().map(|w| w / total).collect(),
        lobes: start.lobes.clone(),
    };
    Ok((data, scale, model))
}

/// A start for a `k`-component fit grown from a smaller `mixture`: its lobes, then new lobes on the samples
/// where the weighted residual `w_s (f_s - value(d_s))` of the mixture is largest (of the luminance for several
/// channels), each at least 10° from the axes already placed, with the sharpness of the heaviest lobe. Every
/// component gets weight `1/k` (EM re-estimates them at once). Returns `mixture` itself when `k <= len` and
/// fewer lobes than asked when the samples offer too few separated directions.
pub fn grown_start(samples: &Samples, mixture: &Mixture, k: usize) -> Mixture {
    let mut lobes = mixture.lobes.clone();
    if k <= lobes.len() {
        return Mixture {
            colour: None,
            ..mixture.clone()
        };
    }
    let prepared = mixture.prepared();
    let c = samples.channels();
    let mut residual: Vec<(f64, usize)> = samples
        .dirs()
        .iter()
        .zip(samples.values().chunks(c))
        .zip(samples.weights())
        .enumerate()
        .map(|(s, ((d, v), w))| (w * (luminance(v) - prepared.value_unit(*d)), s))
        .filter(|(r, _)| *r > 0.0)
        .collect();
    residual.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let heaviest = (0..mixture.len())
        .max_by(|&i, &j| {
            mixture.weights[i]
                .total_cmp(&mixture.weights[j])
                .then(j.cmp(&i))
        })
        .map_or([1.0, 1.0], |i| mixture.lobes[i].sharpness);
    let min_cos = 10f64.to_radians().cos();
    for &(_, s) in &residual {
        if lobes.len() >= k {
            break;
        }
        let d = samples.dirs()[s];
        if lobes.iter().any(|l| em::dot(l.frame.axis, d) > min_cos) {
            continue;
        }
        if let Ok(l) =
            sfr_core::lobes::Lobe::new(mixture.kind, sfr_core::lobes::Frame::from_axis(d), heaviest)
        {
            lobes.push(l);
        }
    }
    let n = lobes.len();
    Mixture {
        kind: mixture.kind,
        weights: vec![1.0 / n as f64; n],
        lobes,
        scale: mixture.scale,
        colour: None,
    }
}

/// The result of the final run, exact duplicates merged.
fn finish(
    data: &Data,
    kind: LobeKind,
    cap: Option<f64>,
    scale: f64,
    run: em::Run,
    mut events: Vec<EmEvent>,
) -> EmResult {
    let mut model = run.model;
    em::merge_duplicates(&mut model, &mut events);
    let bic = em::bic(run.ll, kind, model.len(), data.n_eff);
    let (lo, hi) = em::sharpness_bounds(kind, cap);
    let near = |s: f64, limit: f64| (s - limit).abs() <= 1e-9 * limit.abs();
    let mut sharpness_at_limit = Vec::new();
    for (i, l) in model.lobes.iter().enumerate() {
        let used = if kind.is_anisotropic() { 2 } else { 1 };
        if let Some(&s) = l.sharpness[..used]
            .iter()
            .find(|&&s| near(s, hi) || (lo > 0.0 && near(s, lo)))
        {
            events.push(EmEvent::SharpnessAtLimit {
                component: i,
                sharpness: s,
                upper: near(s, hi),
                lo,
                hi,
            });
            sharpness_at_limit.push(i);
        }
    }
    // the last split phase's verdict decides
    let stopped_at_cap = events
        .iter()
        .rev()
        .find(|e| {
            matches!(
                e,
                EmEvent::StoppedAtCap { .. } | EmEvent::NoSplitLowersBic { .. }
            )
        })
        .is_some_and(|e| {
            matches!(
                e,
                EmEvent::StoppedAtCap {
                    still_falling: Some(_),
                    ..
                }
            )
        });
    EmResult {
        mixture: Mixture {
            kind,
            weights: model.weights,
            lobes: model.lobes,
            scale,
            colour: None,
        },
        log_likelihood: run.ll,
        n_eff: data.n_eff,
        bic,
        iterations: run.iterations,
        converged: run.converged,
        history: run.history,
        events,
        sharpness_at_limit,
        stopped_at_cap,
    }
}

/// Timing support for `benches/em_iteration.rs` (not part of the stable API).
#[doc(hidden)]
pub mod bench_support {
    use super::*;

    /// Prepares the samples and initializes `k` components as [`fit_mixture`] does (untimed), then runs EM for at
    /// most `options.max_iterations` M-steps (components fixed at `k`, no splitting) and returns the wall time of
    /// that run alone, its CPU time (all threads of the process; NaN where `/proc` is missing) and the M-steps it
    /// ran.
    pub fn time_em_run(
        samples: &Samples,
        kind: LobeKind,
        k: usize,
        options: &EmOptions,
        estep: EStep,
    ) -> Result<(f64, f64, usize), EmError> {
        check_options(kind, options)?;
        let (data, _) = prepare(samples, estep)?;
        let model = em::initialize(&data, kind, k, options);
        let mut events = Vec::new();
        let c0 = cpu_seconds();
        let t = std::time::Instant::now();
        let run = em::run(&data, model, options, &mut events);
        let dt = t.elapsed().as_secs_f64();
        let dc = cpu_seconds() - c0;
        std::hint::black_box(&run.model);
        Ok((dt, dc, run.iterations))
    }

    /// CPU time of this process in seconds (all threads, from `/proc/self/task/*/schedstat`, ns resolution), or
    /// NaN where that is not available. Unlike wall time it does not count the time other processes ran on our
    /// cores (it does count our threads' spinning).
    pub fn cpu_seconds() -> f64 {
        let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
            return f64::NAN;
        };
        let mut ns = 0u64;
        for t in dir.flatten() {
            let Ok(s) = std::fs::read_to_string(t.path().join("schedstat")) else {
                return f64::NAN;
            };
            ns += s
                .split_whitespace()
                .next()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
        }
        ns as f64 * 1e-9
    }
}

/// Split candidates tried per step (components in decreasing order of their contribution to `-L`).
const SPLIT_CANDIDATES: usize = 3;

/// Merge candidates tried per step (pairs in decreasing order of responsibility overlap).
const MERGE_CANDIDATES: usize = 3;

/// Split phase + merge phase rounds at most (each accepted move lowers the BIC strictly, so this only bounds the
/// work).
const ROUNDS: usize = 4;

/// Split-and-merge model selection: start at one component; split phase (repeatedly split the components in
/// decreasing order of their contribution to the negative log-likelihood, at most [`SPLIT_CANDIDATES`] per step,
/// keep the first split whose converged BIC is lower, stop when none is or at `max`); then the merge phase
/// ([`merge_phase`]). If a merge was accepted, the split phase runs again from the smaller mixture, and so on,
/// until a split phase accepts nothing or a merge phase accepts nothing (at most [`ROUNDS`] rounds).
fn auto(
    data: &Data,
    kind: LobeKind,
    max: usize,
    options: &EmOptions,
    events: &mut Vec<EmEvent>,
) -> em::Run {
    let init = em::initialize(data, kind, 1, options);
    let mut best = em::run(data, init, options, events);
    let mut best_bic = em::bic(best.ll, kind, best.model.len(), data.n_eff);
    events.push(EmEvent::Start {
        components: 1,
        given: false,
        log_likelihood: best.ll,
        bic: best_bic,
    });
    for round in 0..ROUNDS {
        let split = split_phase(data, kind, max, options, &mut best, &mut best_bic, events);
        if round > 0 && !split {
            // the mixture is the one the last merge phase could not improve
            break;
        }
        if !merge_phase(data, kind, options, &mut best, &mut best_bic, events) {
            break;
        }
    }
    best
}

/// Runs each proposed move to convergence, in order, and returns the first whose BIC is below `best_bic`, with
/// one event per decision: `{accepted}: k components, log-likelihood ℓ, BIC old -> new` or
/// `{rejected} rejected: BIC new >= old`. Candidates are built lazily, only as far as needed.
fn first_improving_move(
    data: &Data,
    kind: LobeKind,
    options: &EmOptions,
    best_bic: f64,
    events: &mut Vec<EmEvent>,
    moves: impl Iterator<Item = (em::Model, Move)>,
) -> Option<(em::Run, f64)> {
    for (candidate, proposed) in moves {
        let mut ev = Vec::new();
        let r = em::run(data, candidate, options, &mut ev);
        let b = em::bic(r.ll, kind, r.model.len(), data.n_eff);
        if b < best_bic {
            events.extend(ev);
            events.push(EmEvent::MoveAccepted {
                accepted: proposed,
                components: r.model.len(),
                log_likelihood: r.ll,
                bic_before: best_bic,
                bic_after: b,
            });
            return Some((r, b));
        }
        events.push(EmEvent::MoveRejected {
            proposed,
            bic: b,
            best_bic,
        });
    }
    None
}

/// Splits while a split lowers the BIC (and the count is below `max`). Returns whether any split was accepted.
fn split_phase(
    data: &Data,
    kind: LobeKind,
    max: usize,
    options: &EmOptions,
    best: &mut em::Run,
    best_bic: &mut f64,
    events: &mut Vec<EmEvent>,
) -> bool {
    let mut any = false;
    let mut last_gain = None;
    while best.model.len() < max {
        let mom = em::e_step(data, &best.model, None, true);
        let k = best.model.len();
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&i, &j| mom.own_ll[i].total_cmp(&mom.own_ll[j]).then(i.cmp(&j)));
        let moves = order
            .iter()
            .take(SPLIT_CANDIDATES)
            .filter(|&&i| mom.n[i] > 0.0)
            .map(|&i| {
                let proposed = Move::Split {
                    component: i,
                    contribution: -mom.own_ll[i],
                };
                (em::split(&best.model, i, &mom), proposed)
            });
        let accepted = first_improving_move(data, kind, options, *best_bic, events, moves);
        match accepted {
            Some((r, b)) => {
                last_gain = Some((*best_bic, b));
                *best = r;
                *best_bic = b;
                any = true;
            }
            None => {
                last_gain = None;
                events.push(EmEvent::NoSplitLowersBic { components: k });
                break;
            }
        }
    }
    if best.model.len() >= max {
        events.push(EmEvent::StoppedAtCap {
            cap: max,
            still_falling: last_gain,
        });
    }
    any
}

/// Merges while a merge lowers the BIC: ranks the pairs of components by the overlap of their responsibilities
/// (`em::overlaps`), tries at most [`MERGE_CANDIDATES`] pairs in decreasing overlap, each initialized from the
/// pair's pooled statistics (`em::merge`) and run to convergence, and keeps the first whose BIC is lower. Returns
/// whether any merge was accepted.
fn merge_phase(
    data: &Data,
    kind: LobeKind,
    options: &EmOptions,
    best: &mut em::Run,
    best_bic: &mut f64,
    events: &mut Vec<EmEvent>,
) -> bool {
    let mut any = false;
    while best.model.len() > 1 {
        let k = best.model.len();
        let mut resp = vec![0.0; em::resp_len(data.dirs.len(), k)];
        let mom = em::e_step(data, &best.model, Some(&mut resp), kind.is_anisotropic());
        let pairs = em::overlaps(data, &resp, k);
        let moves = pairs.iter().take(MERGE_CANDIDATES).map(|&(o, i, j)| {
            (
                em::merge(data, &best.model, i, j, &mom, &resp, options),
                Move::Merge {
                    first: i,
                    second: j,
                    overlap: o,
                },
            )
        });
        let accepted = first_improving_move(data, kind, options, *best_bic, events, moves);
        match accepted {
            Some((r, b)) => {
                *best = r;
                *best_bic = b;
                any = true;
            }
            None => {
                events.push(EmEvent::NoMergeLowersBic { components: k });
                break;
            }
        }
    }
    any
}
