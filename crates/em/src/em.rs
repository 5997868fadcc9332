//! The EM machinery: prepared data, E-step (log space, parallel, deterministic reductions), M-steps per lobe
//! kind, seeded k-means++ initialization, empty-component handling. The public entry is [`crate::fit_mixture`].

use rayon::prelude::*;
use sfr_core::lobes::{Frame, Lobe, LobeKind};

use crate::batch::{Isa, SUB, Soa};
use crate::estimators::{gaussian_a_lambda, gaussian_a_mean_sin2, vmf_kappa, vmf_mean_cos};
use crate::mstep::Resp;
use crate::{EStep, EmEvent, EmOptions, Prior};
use sfr_core::rng::SplitMix64;

/// Samples per block of the parallel passes; block partial sums are added in block order, so results do not
/// depend on the number of threads.
pub(crate) const BLOCK: usize = 4096;

/// `ln p` used for a sample outside the domain of every component (only possible with hemispherical lobes).
pub(crate) const LN_FLOOR: f64 = -700.0;

/// Responsibilities are stored in blocks of [`SUB`] samples, component-major inside a block (`SUB` values of
/// component 0, then of component 1, ...): the batched E-step writes, and the batched M-step reads, one array per
/// component without a transposition. The buffer holds [`resp_len`] values (the samples padded to a multiple of
/// `SUB`; padded entries are 0).
pub(crate) fn resp_index(s: usize, i: usize, k: usize) -> usize {
    (s / SUB) * SUB * k + i * SUB + s % SUB
}

/// The length of a responsibility buffer for `n` samples and `k` components (see [`resp_index`]).
pub(crate) fn resp_len(n: usize, k: usize) -> usize {
    n.div_ceil(SUB) * SUB * k
}

/// Components whose responsibility mass is at most this fraction of `n_eff` are empty.
const EMPTY_FRACTION: f64 = 1e-9;

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn normalize(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(a, a).sqrt();
    (n.is_finite() && n > 0.0).then(|| a.map(|v| v / n))
}

/// Samples with positive effective weight, the weights rescaled to sum to `n_eff`.
pub(crate) struct Data {
    pub dirs: Vec<[f64; 3]>,
    pub a: Vec<f64>,
    pub n_eff: f64,
    /// The same samples in structure-of-arrays for the batched E-step (converted once per fit).
    pub soa: Soa,
    /// Which E-step runs.
    pub estep: EStep,
}

impl Data {
    pub fn new(dirs: Vec<[f64; 3]>, a: Vec<f64>, n_eff: f64, estep: EStep) -> Data {
        let soa = match estep {
            EStep::Batched => Soa::new(&dirs, &a),
            EStep::Scalar => Soa::default(),
        };
        Data {
            dirs,
            a,
            n_eff,
            soa,
            estep,
        }
    }
}

/// Weights and lobes of one kind.
#[derive(Clone, Debug)]
pub(crate) struct Model {
    pub kind: LobeKind,
    pub weights: Vec<f64>,
    pub lobes: Vec<Lobe>,
}

impl Model {
    pub fn len(&self) -> usize {
        self.lobes.len()
    }

    pub fn remove(&mut self, i: usize) {
        self.weights.remove(i);
        self.lobes.remove(i);
        normalize_weights(&mut self.weights);
    }
}

fn normalize_weights(w: &mut [f64]) {
    let s: f64 = w.iter().sum();
    if s > 0.0 && s.is_finite() {
        w.iter_mut().for_each(|v| *v /= s);
    } else {
        let n = w.len() as f64;
        w.iter_mut().for_each(|v| *v = 1.0 / n);
    }
}

/// First and second moments of the responsibilities of each component.
#[derive(Clone, Debug)]
pub(crate) struct Moments {
    /// `Σ a h`
    pub n: Vec<f64>,
    /// `Σ a h d`
    pub m1: Vec<[f64; 3]>,
    /// `Σ a h d dᵀ` (xx, xy, xz, yy, yz, zz); only filled when requested
    pub m2: Vec<[f64; 6]>,
    /// `Σ a h ln p_i(d)`: component i's own log-density, for the split ranking
    pub own_ll: Vec<f64>,
    /// `Σ a ln p(d)`
    pub ll: f64,
    /// the sample with the lowest mixture log-density `(ln p, index)`
    pub worst: (f64, usize),
}

impl Moments {
    pub(crate) fn new(k: usize) -> Moments {
        Moments {
            n: vec![0.0; k],
            m1: vec![[0.0; 3]; k],
            m2: vec![[0.0; 6]; k],
            own_ll: vec![0.0; k],
            ll: 0.0,
            worst: (f64::INFINITY, usize::MAX),
        }
    }

    pub(crate) fn add(&mut self, o: &Moments) {
        for i in 0..self.n.len() {
            self.n[i] += o.n[i];
            self.own_ll[i] += o.own_ll[i];
            for j in 0..3 {
                self.m1[i][j] += o.m1[i][j];
            }
            for j in 0..6 {
                self.m2[i][j] += o.m2[i][j];
            }
        }
        self.ll += o.ll;
        if o.worst.0 < self.worst.0 {
            self.worst = o.worst;
        }
    }

    #[inline]
    fn accumulate(&mut self, i: usize, ah: f64, d: [f64; 3], m2: bool) {
        self.n[i] += ah;
        let m = &mut self.m1[i];
        m[0] += ah * d[0];
        m[1] += ah * d[1];
        m[2] += ah * d[2];
        if m2 {
            let q = &mut self.m2[i];
            q[0] += ah * d[0] * d[0];
            q[1] += ah * d[0] * d[1];
            q[2] += ah * d[0] * d[2];
            q[3] += ah * d[1] * d[1];
            q[4] += ah * d[1] * d[2];
            q[5] += ah * d[2] * d[2];
        }
    }
}

/// Per-component log-density evaluator, precomputed for vMF (`c + κ μ·d`).
enum Evaluator {
    Vmf { c: Vec<f64>, km: Vec<[f64; 3]> },
    General { lnw: Vec<f64>, lobes: Vec<Lobe> },
}

impl Evaluator {
    fn new(model: &Model) -> Evaluator {
        let lnw: Vec<f64> = model.weights.iter().map(|w| w.ln()).collect();
        if model.kind == LobeKind::Vmf {
            let c = model
                .lobes
                .iter()
                .zip(&lnw)
                .map(|(l, lw)| lw + l.ln_normalization() - l.sharpness[0])
                .collect();
            let km = model
                .lobes
                .iter()
                .map(|l| l.frame.axis.map(|v| v * l.sharpness[0]))
                .collect();
            Evaluator::Vmf { c, km }
        } else {
            Evaluator::General {
                lnw,
                lobes: model.lobes.clone(),
            }
        }
    }

    /// `ln w_i + ln p_i(d)` into `out`.
    #[inline]
    fn eval(&self, d: [f64; 3], out: &mut [f64]) {
        match self {
            Evaluator::Vmf { c, km } => {
                for ((o, c), m) in out.iter_mut().zip(c).zip(km) {
                    *o = c + dot(*m, d);
                }
            }
            Evaluator::General { lnw, lobes } => {
                for ((o, w), l) in out.iter_mut().zip(lnw).zip(lobes) {
                    *o = if *w == f64::NEG_INFINITY {
                        f64::NEG_INFINITY
                    } else {
                        w + l.ln_pdf(d)
                    };
                }
            }
        }
    }
}

/// The E-step: responsibilities in log space (log-sum-exp), the weighted log-likelihood and the moments.
/// `resp` ([`resp_len`], laid out as [`resp_index`] says) receives the responsibilities when given. Runs the batched kernel ([`crate::batch`]) or the
/// scalar reference, as `data.estep` says.
pub(crate) fn e_step(
    data: &Data,
    model: &Model,
    resp: Option<&mut [f64]>,
    want_m2: bool,
) -> Moments {
    match data.estep {
        EStep::Batched => crate::batch::e_step(data, model, resp, want_m2, Isa::detect()),
        EStep::Scalar => e_step_scalar(data, model, resp, want_m2),
    }
}

/// The scalar E-step, one sample at a time: the reference of the batched one.
pub(crate) fn e_step_scalar(
    data: &Data,
    model: &Model,
    resp: Option<&mut [f64]>,
    want_m2: bool,
) -> Moments {
    let k = model.len();
    let ev = Evaluator::new(model);
    let block = |start: usize, dirs: &[[f64; 3]], a: &[f64], mut r: Option<&mut [f64]>| {
        let mut m = Moments::new(k);
        let mut l = vec![0.0; k];
        let mut lv = vec![0.0; k];
        for (j, (&d, &a)) in dirs.iter().zip(a).enumerate() {
            ev.eval(d, &mut l);
            lv.copy_from_slice(&l);
            let mx = l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lnp = if mx == f64::NEG_INFINITY {
                if let Some(r) = r.as_deref_mut() {
                    (0..k).for_each(|i| r[resp_index(j, i, k)] = 0.0);
                }
                LN_FLOOR
            } else {
                let mut s = 0.0;
                for v in l.iter_mut() {
                    // a term more than 40 below the largest contributes < 4.3e-18 relative to the sum: its
                    // responsibility is below what f64 resolves next to 1, so it is taken as exactly 0
                    let t = *v - mx;
                    let e = if t < -40.0 { 0.0 } else { t.exp() };
                    s += e;
                    *v = e; // ln(w_i p_i) stays in lv
                }
                let inv = 1.0 / s;
                let lnp = mx + s.ln();
                for (i, (e, lwp)) in l.iter().zip(&lv).enumerate() {
                    let h = e * inv;
                    if let Some(r) = r.as_deref_mut() {
                        r[resp_index(j, i, k)] = h;
                    }
                    if h > 0.0 {
                        let ah = a * h;
                        m.accumulate(i, ah, d, want_m2);
                        // ln(w_i p_i), kept from before the exponentiation (no logarithm per component)
                        m.own_ll[i] += ah * lwp;
                    }
                }
                lnp
            };
            m.ll += a * lnp;
            if lnp < m.worst.0 {
                m.worst = (lnp, start + j);
            }
        }
        m
    };
    let parts: Vec<Moments> = match resp {
        Some(r) => r
            .par_chunks_mut(BLOCK * k)
            .enumerate()
            .map(|(b, r)| {
                let s = b * BLOCK;
                let e = (s + BLOCK).min(data.dirs.len());
                block(s, &data.dirs[s..e], &data.a[s..e], Some(r))
            })
            .collect(),
        None => data
            .dirs
            .par_chunks(BLOCK)
            .zip(data.a.par_chunks(BLOCK))
            .enumerate()
            .map(|(b, (d, a))| block(b * BLOCK, d, a, None))
            .collect(),
    };
    let mut total = Moments::new(k);
    for p in &parts {
        total.add(p);
    }
    // own_ll holds Σ a h ln(w_i p_i); remove the weight term
    for i in 0..k {
        if total.n[i] > 0.0 && model.weights[i] > 0.0 {
            total.own_ll[i] -= total.n[i] * model.weights[i].ln();
        }
    }
    total
}

/// Hard responsibilities (index of the component of each sample) as moments, for the initialization.
fn hard_moments(data: &Data, assign: &[u32], k: usize, want_m2: bool) -> Moments {
    let mut m = Moments::new(k);
    for ((&d, &a), &i) in data.dirs.iter().zip(&data.a).zip(assign) {
        m.accumulate(i as usize, a, d, want_m2);
    }
    m
}

/// Statistics of the sharpness M-step in the new frames: `(Σ a h, Σ a h T₀, Σ a h T₁)` over samples inside the new
/// domain, with `T` the kind's sufficient statistic (docs/EM.md).
#[derive(Clone, Copy, Default, Debug, PartialEq)]
pub(crate) struct Shape {
    pub w: f64,
    pub t0: f64,
    pub t1: f64,
}

/// `ln z` from local coordinates with full relative accuracy near the pole: the E-step's inline logarithm
/// (`batch::ln_cos`, within 4e-16 of `f64::ln`; libm's `log1p` here took a quarter of a cosine fit's time).
fn ln_cos(s2: f64, z: f64) -> f64 {
    crate::batch::ln_cos::<false>(s2, z)
}

#[inline]
fn shape_term(kind: LobeKind, l: [f64; 3]) -> Option<(f64, f64)> {
    let [x, y, z] = l;
    let s2 = x * x + y * y;
    if kind.is_hemispherical() && z <= 0.0 {
        return None;
    }
    Some(match kind {
        LobeKind::Cosine => (ln_cos(s2, z), 0.0),
        LobeKind::CosineAniso => {
            if s2 > 0.0 {
                let lc = ln_cos(s2, z);
                (x * x / s2 * lc, y * y / s2 * lc)
            } else {
                (0.0, 0.0)
            }
        }
        LobeKind::Beckmann => (s2 / (z * z), 0.0),
        LobeKind::BeckmannAniso => (x * x / (z * z), y * y / (z * z)),
        LobeKind::GaussianA => (s2, 0.0),
        LobeKind::Vmf => (z, 0.0),
    })
}

/// The sharpness statistics of every component in its new frame: the batched pass ([`crate::mstep`]) or the
/// scalar reference, as `data.estep` says.
fn shape_stats(data: &Data, frames: &[Frame], kind: LobeKind, resp: Resp) -> Vec<Shape> {
    match data.estep {
        EStep::Batched => crate::mstep::shape_stats(&data.soa, frames, kind, resp, Isa::detect()),
        EStep::Scalar => {
            let k = frames.len();
            shape_stats_scalar(data, frames, kind, &|s, i| resp.h(s, i, k))
        }
    }
}

/// The scalar sharpness statistics, one sample and one component at a time: the reference of the batched pass.
pub(crate) fn shape_stats_scalar(
    data: &Data,
    frames: &[Frame],
    kind: LobeKind,
    resp: &(dyn Fn(usize, usize) -> f64 + Sync),
) -> Vec<Shape> {
    let k = frames.len();
    let parts: Vec<Vec<Shape>> = (0..data.dirs.len().div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut out = vec![Shape::default(); k];
            let e = ((b + 1) * BLOCK).min(data.dirs.len());
            for s in b * BLOCK..e {
                let d = data.dirs[s];
                for (i, f) in frames.iter().enumerate() {
                    let h = resp(s, i);
                    if h > 0.0
                        && let Some((t0, t1)) = shape_term(kind, f.to_local(d))
                    {
                        let ah = data.a[s] * h;
                        out[i].w += ah;
                        out[i].t0 += ah * t0;
                        out[i].t1 += ah * t1;
                    }
                }
            }
            out
        })
        .collect();
    let mut total = vec![Shape::default(); k];
    for p in &parts {
        for (t, s) in total.iter_mut().zip(p) {
            t.w += s.w;
            t.t0 += s.t0;
            t.t1 += s.t1;
        }
    }
    total
}

/// The sharpness cap as an upper bound on the kind's sharpness value (for isotropic Beckmann, whose parameter is
/// a roughness, the cap bounds `1/λ²` and becomes a lower bound on λ), intersected with the kind's range.
pub(crate) fn sharpness_bounds(kind: LobeKind, cap: Option<f64>) -> (f64, f64) {
    let (lo, hi) = kind.sharpness_range();
    match (kind, cap) {
        (LobeKind::Beckmann, Some(c)) => (lo.max(1.0 / c.sqrt()).min(hi), hi),
        (_, Some(c)) => (lo, hi.min(c).max(lo)),
        (_, None) => (lo, hi),
    }
}

/// The prior's reference statistic `E[T]` for the kind at the reference sharpness.
fn reference_stat(kind: LobeKind, s0: f64) -> f64 {
    match kind {
        LobeKind::Cosine => -1.0 / (s0 + 1.0),
        LobeKind::CosineAniso => -0.5 / (s0 + 1.0),
        LobeKind::Beckmann => s0 * s0,
        LobeKind::BeckmannAniso => 0.5 / s0,
        LobeKind::Vmf => vmf_mean_cos(s0),
        LobeKind::GaussianA => gaussian_a_mean_sin2(s0),
    }
}

/// Sharpness from a (prior-blended) mean statistic.
fn sharpness_from_stat(kind: LobeKind, t: f64) -> f64 {
    match kind {
        // E[ln cos θ] = -1/(λ+1)
        LobeKind::Cosine => {
            if t < 0.0 {
                -1.0 / t - 1.0
            } else {
                f64::INFINITY
            }
        }
        // E[cos²φ ln cos θ] = -1/(2(α+1))
        LobeKind::CosineAniso => {
            if t < 0.0 {
                -0.5 / t - 1.0
            } else {
                f64::INFINITY
            }
        }
        // E[tan²θ] = λ²
        LobeKind::Beckmann => t.max(0.0).sqrt(),
        // E[tan²θ cos²φ] = 1/(2α)
        LobeKind::BeckmannAniso => {
            if t > 0.0 {
                0.5 / t
            } else {
                f64::INFINITY
            }
        }
        LobeKind::Vmf => vmf_kappa(t),
        LobeKind::GaussianA => gaussian_a_lambda(t),
    }
}

fn blend(sum: f64, w: f64, prior: &Prior, t0: f64) -> Option<f64> {
    let nu = prior.sharpness_pseudo_count;
    let den = w + nu;
    (den > 0.0).then(|| (sum + nu * t0) / den)
}

/// Major eigenvector of the tangent-plane scatter (a 2x2 symmetric matrix in the basis `(t, b)`), or `None`
/// when the scatter is isotropic to rounding.
fn major_tangent(m2: &[f64; 6], frame: &Frame) -> Option<[f64; 3]> {
    let q = |u: [f64; 3], v: [f64; 3]| {
        let mu = [
            m2[0] * u[0] + m2[1] * u[1] + m2[2] * u[2],
            m2[1] * u[0] + m2[3] * u[1] + m2[4] * u[2],
            m2[2] * u[0] + m2[4] * u[1] + m2[5] * u[2],
        ];
        dot(mu, v)
    };
    let (t, b) = (frame.tangent, frame.bitangent);
    let (sxx, sxy, syy) = (q(t, t), q(t, b), q(b, b));
    let gap = ((sxx - syy).powi(2) + 4.0 * sxy * sxy).sqrt();
    if !(gap > 1e-12 * (sxx + syy).abs()) {
        return None;
    }
    let ang = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (s, c) = ang.sin_cos();
    Some([
        c * t[0] + s * b[0],
        c * t[1] + s * b[1],
        c * t[2] + s * b[2],
    ])
}

/// Spread along the major tangent direction (square root of the larger eigenvalue of the normalized
/// tangent-plane scatter) and that direction.
pub(crate) fn tangent_spread(m2: &[f64; 6], n: f64, frame: &Frame) -> (f64, [f64; 3]) {
    let u = major_tangent(m2, frame).unwrap_or(frame.tangent);
    let mu = [
        m2[0] * u[0] + m2[1] * u[1] + m2[2] * u[2],
        m2[1] * u[0] + m2[3] * u[1] + m2[4] * u[2],
        m2[2] * u[0] + m2[4] * u[1] + m2[5] * u[2],
    ];
    ((dot(mu, u) / n).max(0.0).sqrt(), u)
}

/// The M-step from moments (and, for kinds other than vMF, a second pass over the responsibilities in the new
/// frames). Returns the indices of empty components (their lobes are left unchanged, weight 0).
pub(crate) fn m_step(
    data: &Data,
    model: &mut Model,
    mom: &Moments,
    resp: Resp,
    opts: &EmOptions,
) -> Vec<usize> {
    let k = model.len();
    let kind = model.kind;
    let empty_below = EMPTY_FRACTION * data.n_eff;
    let empty: Vec<usize> = (0..k).filter(|&i| !(mom.n[i] > empty_below)).collect();
    // weights: Dirichlet MAP
    let am1 = opts.prior.weight_alpha - 1.0;
    let mut w: Vec<f64> = (0..k)
        .map(|i| {
            if empty.contains(&i) {
                0.0
            } else {
                (mom.n[i] + am1).max(0.0)
            }
        })
        .collect();
    if w.iter().all(|&v| v == 0.0) {
        for i in 0..k {
            if !empty.contains(&i) {
                w[i] = 1.0;
            }
        }
    }
    normalize_weights(&mut w);
    model.weights = w;
    // centres and frames
    let mut frames: Vec<Frame> = model.lobes.iter().map(|l| l.frame).collect();
    for i in 0..k {
        if empty.contains(&i) {
            continue;
        }
        let old = frames[i];
        let m = mom.m1[i];
        let len = dot(m, m).sqrt();
        let axis = if len > 1e-12 * mom.n[i] {
            normalize(m).unwrap_or(old.axis)
        } else {
            old.axis
        };
        let mut f = Frame::new(axis, old.tangent).unwrap_or_else(|_| Frame::from_axis(axis));
        if kind.is_anisotropic()
            && let Some(t) = major_tangent(&mom.m2[i], &f)
        {
            f = Frame::new(axis, t).unwrap_or(f);
        }
        frames[i] = f;
    }
    let (lo, hi) = sharpness_bounds(kind, opts.sharpness_cap);
    let s0 = opts.prior.reference_sharpness(kind);
    let t_ref = reference_stat(kind, s0);
    let shapes = if kind == LobeKind::Vmf {
        (0..k)
            .map(|i| Shape {
                w: mom.n[i],
                t0: dot(mom.m1[i], mom.m1[i]).sqrt(),
                t1: 0.0,
            })
            .collect()
    } else {
        shape_stats(data, &frames, kind, resp)
    };
    for i in 0..k {
        if empty.contains(&i) {
            continue;
        }
        let sh = shapes[i];
        let old = model.lobes[i].sharpness;
        let est = |sum: f64, prev: f64| match blend(sum, sh.w, &opts.prior, t_ref) {
            Some(t) => {
                let v = sharpness_from_stat(kind, t);
                if v.is_nan() { prev } else { v.clamp(lo, hi) }
            }
            None => prev,
        };
        let s = if kind.is_anisotropic() {
            [est(sh.t0, old[0]), est(sh.t1, old[1])]
        } else {
            let v = est(sh.t0, old[0]);
            [v, v]
        };
        if let Ok(l) = Lobe::new(kind, frames[i], s) {
            model.lobes[i] = l;
        }
    }
    empty
}

/// Independent k-means++ restarts of [`initialize`].
const RESTARTS: usize = 6;

/// One greedy k-means++ seeding and three Lloyd steps: `(potential Σ a (1 - cos), centres, assignment)`.
fn seed_centres(data: &Data, k: usize, seed: u64) -> (f64, Vec<[f64; 3]>, Vec<u32>) {
    let n = data.dirs.len();
    let mut rng = SplitMix64::new(seed);
    let total: f64 = data.a.iter().sum();
    let pick = |rng: &mut SplitMix64, w: &dyn Fn(usize) -> f64, sum: f64| {
        let target = rng.uniform() * sum;
        let mut acc = 0.0;
        for s in 0..n {
            acc += w(s);
            if acc > target {
                return s;
            }
        }
        (0..n).rev().find(|&s| w(s) > 0.0).unwrap_or(0)
    };
    let mut centres = vec![data.dirs[pick(&mut rng, &|s| data.a[s], total)]];
    let mut d2: Vec<f64> = data
        .dirs
        .iter()
        .map(|&d| (1.0 - dot(d, centres[0])).max(0.0))
        .collect();
    let trials = 2 + (k as f64).ln() as usize;
    while centres.len() < k {
        let sum: f64 = d2.iter().zip(&data.a).map(|(d, a)| d * a).sum();
        if !(sum > 1e-14 * total) {
            break;
        }
        // greedy k-means++: the best of `trials` candidates by the resulting potential Σ a D²
        let mut best: Option<(f64, [f64; 3])> = None;
        for _ in 0..trials {
            let c = data.dirs[pick(&mut rng, &|s| d2[s] * data.a[s], sum)];
            let pot: f64 = data
                .dirs
                .par_chunks(BLOCK)
                .zip(d2.par_chunks(BLOCK))
                .zip(data.a.par_chunks(BLOCK))
                .map(|((d, v), a)| {
                    d.iter()
                        .zip(v)
                        .zip(a)
                        .map(|((&d, &v), &a)| a * v.min((1.0 - dot(d, c)).max(0.0)))
                        .sum::<f64>()
                })
                .collect::<Vec<f64>>()
                .iter()
                .sum();
            if best.is_none_or(|(p, _)| pot < p) {
                best = Some((pot, c));
            }
        }
        let c = best.expect("at least one trial").1;
        centres.push(c);
        for (v, &d) in d2.iter_mut().zip(&data.dirs) {
            *v = v.min((1.0 - dot(d, c)).max(0.0));
        }
    }
    let assign_all = |centres: &[[f64; 3]]| -> Vec<u32> {
        data.dirs
            .par_iter()
            .map(|&d| {
                let mut best = (f64::NEG_INFINITY, 0u32);
                for (i, &c) in centres.iter().enumerate() {
                    let v = dot(d, c);
                    if v > best.0 {
                        best = (v, i as u32);
                    }
                }
                best.1
            })
            .collect()
    };
    let mut assign = assign_all(&centres);
    for _ in 0..3 {
        let m = hard_moments(data, &assign, centres.len(), false);
        for (c, m1) in centres.iter_mut().zip(&m.m1) {
            if let Some(v) = normalize(*m1) {
                *c = v;
            }
        }
        assign = assign_all(&centres);
    }
    let pot: f64 = data
        .dirs
        .iter()
        .zip(&data.a)
        .zip(&assign)
        .map(|((&d, &a), &i)| a * (1.0 - dot(d, centres[i as usize])).max(0.0))
        .sum();
    (pot, centres, assign)
}

/// The best (lowest potential) of [`RESTARTS`] weighted greedy k-means++ seedings on the sphere (distance `1 - cos`; each centre the best of `2 + ⌊ln k⌋` candidates
/// drawn ∝ `a D²`, by the potential `Σ a D²`), then three spherical Lloyd iterations and one M-step
/// from the hard assignment. Stops adding centres when every sample lies on a centre (fewer distinct directions
/// than `k`): the returned model may have fewer components.
pub(crate) fn initialize(data: &Data, kind: LobeKind, k: usize, opts: &EmOptions) -> Model {
    // restarts with seeds drawn from the user's seed; the lowest potential wins (ties: the first)
    let mut seeds = SplitMix64::new(opts.seed);
    let mut best: Option<(f64, Vec<[f64; 3]>, Vec<u32>)> = None;
    for _ in 0..RESTARTS {
        let (pot, c, a) = seed_centres(data, k, seeds.next_u64());
        if best.as_ref().is_none_or(|b| pot < b.0) {
            best = Some((pot, c, a));
        }
    }
    let (_, centres, assign) = best.expect("RESTARTS > 0");
    let k = centres.len();
    let s_init = opts.prior.reference_sharpness(kind);
    let lobes = centres
        .iter()
        .map(|&c| {
            Lobe::new(kind, Frame::from_axis(c), [s_init; 2])
                .expect("reference sharpness is in range")
        })
        .collect();
    let mut model = Model {
        kind,
        weights: vec![1.0 / k as f64; k],
        lobes,
    };
    let mom = hard_moments(data, &assign, k, kind.is_anisotropic());
    let empty = m_step(data, &mut model, &mom, Resp::Hard(&assign), opts);
    // a centre that lost every sample in the Lloyd steps is dropped
    for &i in empty.iter().rev() {
        if model.len() > 1 {
            model.remove(i);
        }
    }
    model
}

/// The result of one EM run.
pub(crate) struct Run {
    pub model: Model,
    pub ll: f64,
    pub iterations: usize,
    pub converged: bool,
    pub history: Vec<f64>,
}

/// A run stops when its best log-likelihood has not risen by the tolerance in this many iterations (EM on lobes
/// whose M-step is moment matching rather than maximum likelihood, such as Beckmann's, can cycle without
/// converging).
const STALL: usize = 30;

/// Growth factor of the over-relaxation step `η` after each step that raised the likelihood.
const OVERRELAX_GROWTH: f64 = 1.5;
/// Largest over-relaxation step.
const OVERRELAX_MAX: f64 = 8.0;

/// `from + η (to - from)` for every parameter, kept valid: weights clamped at 0 and renormalized, axes and
/// tangents renormalized (the tangent of `to` flipped onto `from`'s side: `t` and `-t` are one lobe), sharpness
/// interpolated in log space where both are positive and clamped to `bounds`. `None` when the component counts
/// differ, or when a lobe cannot be built (the plain step is taken then).
fn extrapolate(from: &Model, to: &Model, eta: f64, bounds: (f64, f64)) -> Option<Model> {
    if from.len() != to.len() || from.kind != to.kind {
        return None;
    }
    let lerp = |a: f64, b: f64| a + eta * (b - a);
    let mut weights: Vec<f64> = from
        .weights
        .iter()
        .zip(&to.weights)
        .map(|(&a, &b)| lerp(a, b).max(0.0))
        .collect();
    if !(weights.iter().sum::<f64>() > 0.0) {
        return None;
    }
    normalize_weights(&mut weights);
    let kind = to.kind;
    let mut lobes = Vec::with_capacity(to.len());
    for (l0, l1) in from.lobes.iter().zip(&to.lobes) {
        let v = |a: [f64; 3], b: [f64; 3]| [lerp(a[0], b[0]), lerp(a[1], b[1]), lerp(a[2], b[2])];
        let axis = v(l0.frame.axis, l1.frame.axis);
        let frame = if kind.is_anisotropic() {
            let t1 = l1.frame.tangent;
            let t1 = if dot(l0.frame.tangent, t1) < 0.0 {
                t1.map(|c| -c)
            } else {
                t1
            };
            Frame::new(axis, v(l0.frame.tangent, t1)).ok()?
        } else {
            let n = normalize(axis)?;
            Frame::from_axis(n)
        };
        let mut sharpness = [0.0; 2];
        for j in 0..2 {
            let (a, b) = (l0.sharpness[j], l1.sharpness[j]);
            let s = if a > 0.0 && b > 0.0 {
                (a.ln() + eta * (b.ln() - a.ln())).exp()
            } else {
                lerp(a, b)
            };
            sharpness[j] = s.clamp(bounds.0, bounds.1);
        }
        lobes.push(Lobe::new(kind, frame, sharpness).ok()?);
    }
    Some(Model {
        kind,
        weights,
        lobes,
    })
}

/// EM from `model` until the relative change of the mean log-likelihood is at most the tolerance, with the
/// adaptive over-relaxation of Salakhutdinov and Roweis ("Adaptive overrelaxed bound optimization methods",
/// ICML 2003) when `opts.overrelax` is set: the step is `θ + η (F(θ) - θ)`, `η` grows by 1.5 (up to 8) after
/// every step that raised the likelihood and returns to 1, with the plain step `F(θ)` taken instead, after one
/// that lowered it.
pub(crate) fn run(
    data: &Data,
    mut model: Model,
    opts: &EmOptions,
    events: &mut Vec<EmEvent>,
) -> Run {
    let mut history: Vec<f64> = Vec::new();
    let mut converged = false;
    let mut iterations = 0;
    let mut reseeds_left = 2 * model.len();
    let mut skip_test = false;
    let stores = model.kind != LobeKind::Vmf;
    let mut resp = Vec::new();
    let bounds = sharpness_bounds(model.kind, opts.sharpness_cap);
    // over-relaxation (docs/EM.md, "Iteration and convergence"): the step taken is θ + η (F(θ) - θ); `pending`
    // holds the plain step F(θ) and ln L(θ) while an extrapolated model waits for its E-step
    let mut eta = 1.0;
    let mut pending: Option<(Model, f64)> = None;
    let mut best: Option<(f64, Model)> = None;
    let mut best_at = 0;
    loop {
        let k = model.len();
        if stores {
            resp.resize(resp_len(data.dirs.len(), k), 0.0);
        }
        let mom = e_step(
            data,
            &model,
            stores.then_some(&mut resp[..]),
            model.kind.is_anisotropic(),
        );
        let ll = mom.ll;
        if let Some((plain, ll_from)) = pending.take() {
            if ll < ll_from || !ll.is_finite() {
                // the extrapolated step lowered the likelihood: take the plain EM step instead
                model = plain;
                eta = 1.0;
                continue;
            }
            eta = (eta * OVERRELAX_GROWTH).min(OVERRELAX_MAX);
        } else if history.last().is_some_and(|&prev| ll >= prev) {
            eta = (eta * OVERRELAX_GROWTH).min(OVERRELAX_MAX);
        }
        if let Some(&prev) = history.last() {
            let (a, b) = (ll / data.n_eff, prev / data.n_eff);
            if !skip_test && (a - b).abs() <= opts.tolerance * a.abs().max(1.0) {
                converged = true;
                history.push(ll);
                break;
            }
        }
        history.push(ll);
        // the best model seen; a run whose best has not risen by the tolerance in STALL iterations stops there
        if ll.is_finite() && best.as_ref().is_none_or(|b| ll > b.0) {
            let gain = best
                .as_ref()
                .map_or(f64::INFINITY, |b| (ll - b.0) / data.n_eff);
            if gain > opts.tolerance * (ll / data.n_eff).abs().max(1.0) {
                best_at = iterations;
            }
            best = Some((ll, model.clone()));
        }
        if iterations >= best_at + STALL {
            events.push(EmEvent::Stalled {
                iteration: iterations,
                window: STALL,
            });
            break;
        }
        if iterations >= opts.max_iterations {
            break;
        }
        iterations += 1;
        let from = (opts.overrelax && eta > 1.0).then(|| model.clone());
        let empty = m_step(data, &mut model, &mom, Resp::Soft(&resp), opts);
        skip_test = false;
        if empty.is_empty()
            && let Some(from) = from
            && let Some(x) = extrapolate(&from, &model, eta, bounds)
        {
            pending = Some((std::mem::replace(&mut model, x), ll));
        } else if !empty.is_empty() {
            eta = 1.0;
        }
        if !empty.is_empty() {
            // reseed one empty component per iteration at the worst-explained sample, remove the rest once the
            // budget is spent
            let mut to_remove = Vec::new();
            for (j, &i) in empty.iter().enumerate() {
                if j == 0 && reseeds_left > 0 && mom.worst.1 < data.dirs.len() {
                    reseeds_left -= 1;
                    let d = data.dirs[mom.worst.1];
                    let s = largest(&model).sharpness;
                    let f = Frame::from_axis(d);
                    if let Ok(l) = Lobe::new(model.kind, f, s) {
                        model.lobes[i] = l;
                        model.weights[i] = 1.0 / k as f64;
                        normalize_weights(&mut model.weights);
                        events.push(EmEvent::Reseeded {
                            iteration: iterations,
                            component: i,
                            sample: mom.worst.1,
                            ln_p: mom.worst.0,
                        });
                        skip_test = true;
                        continue;
                    }
                }
                if reseeds_left == 0 && model.len() - to_remove.len() > 1 {
                    to_remove.push(i);
                }
            }
            for &i in to_remove.iter().rev() {
                events.push(EmEvent::Removed {
                    iteration: iterations,
                    component: i,
                });
                model.remove(i);
                skip_test = true;
            }
        }
    }
    let mut ll = *history.last().expect("at least one E-step");
    if !converged
        && let Some((best_ll, best_model)) = best
        && best_ll > ll
    {
        ll = best_ll;
        model = best_model;
    }
    Run {
        model,
        ll,
        iterations,
        converged,
        history,
    }
}

fn largest(model: &Model) -> &Lobe {
    let mut best = 0;
    for i in 0..model.len() {
        if model.weights[i] > model.weights[best] {
            best = i;
        }
    }
    &model.lobes[best]
}

/// Free parameters of a mixture of `k` lobes of `kind`: per lobe 2 (axis) or 3 (frame) angles, 1 or 2
/// sharpness values and a weight, minus one for the weights' sum.
pub(crate) fn parameter_count(kind: LobeKind, k: usize) -> usize {
    let per = if kind.is_anisotropic() { 3 + 2 } else { 2 + 1 };
    k * (per + 1) - 1
}

/// BIC on the effective sample size: `-2 LL + P ln n_eff`.
pub(crate) fn bic(ll: f64, kind: LobeKind, k: usize, n_eff: f64) -> f64 {
    -2.0 * ll + parameter_count(kind, k) as f64 * n_eff.max(1.0).ln()
}

/// Two children of component `i`: the axis moved by ± the component's tangent-plane spread along its major
/// tangent direction, half the weight each, the parent's sharpness.
pub(crate) fn split(model: &Model, i: usize, mom: &Moments) -> Model {
    let parent = model.lobes[i];
    let (spread, u) = tangent_spread(&mom.m2[i], mom.n[i].max(f64::MIN_POSITIVE), &parent.frame);
    let s = spread.clamp(1e-4, 0.9);
    let c = (1.0 - s * s).sqrt();
    let a = parent.frame.axis;
    let child = |sign: f64| {
        let axis = [
            c * a[0] + sign * s * u[0],
            c * a[1] + sign * s * u[1],
            c * a[2] + sign * s * u[2],
        ];
        let f = Frame::new(axis, parent.frame.tangent).unwrap_or_else(|_| Frame::from_axis(axis));
        Lobe::new(parent.kind, f, parent.sharpness).unwrap_or(parent)
    };
    let mut out = model.clone();
    let w = model.weights[i] * 0.5;
    out.lobes[i] = child(1.0);
    out.weights[i] = w;
    out.lobes.insert(i + 1, child(-1.0));
    out.weights.insert(i + 1, w);
    out
}

/// Responsibility overlaps of every pair of components, from responsibilities `resp` (as [`resp_index`]):
/// `O_ij = Σ a h_i h_j / sqrt(Σ a h_i² · Σ a h_j²)` (a cosine similarity of the responsibility vectors in the
/// `a`-weighted inner product: 1 when the two components claim the samples in the same proportions, 0 when they
/// share none; 0 when either is empty). Returned as `(overlap, i, j)` with `i < j`, sorted by decreasing
/// overlap, ties by `(i, j)`. Block sums are added in block order: independent of the thread count.
pub(crate) fn overlaps(data: &Data, resp: &[f64], k: usize) -> Vec<(f64, usize, usize)> {
    let n = data.dirs.len();
    let parts: Vec<Vec<f64>> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut g = vec![0.0; k * k];
            let mut h = vec![0.0; k];
            for s in b * BLOCK..((b + 1) * BLOCK).min(n) {
                h.iter_mut()
                    .enumerate()
                    .for_each(|(i, v)| *v = resp[resp_index(s, i, k)]);
                let a = data.a[s];
                for i in 0..k {
                    let ah = a * h[i];
                    if ah > 0.0 {
                        for j in i..k {
                            g[i * k + j] += ah * h[j];
                        }
                    }
                }
            }
            g
        })
        .collect();
    let mut g = vec![0.0; k * k];
    for p in &parts {
        for (t, v) in g.iter_mut().zip(p) {
            *t += v;
        }
    }
    let mut out = Vec::with_capacity(k * (k.saturating_sub(1)) / 2);
    for i in 0..k {
        for j in i + 1..k {
            let den = (g[i * k + i] * g[j * k + j]).sqrt();
            let o = if den > 0.0 && den.is_finite() {
                (g[i * k + j] / den).clamp(0.0, 1.0)
            } else {
                0.0
            };
            out.push((o, i, j));
        }
    }
    out.sort_by(|x, y| y.0.total_cmp(&x.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    out
}

/// Components `i < j` merged into one at index `i` (`j` removed), initialized by one M-step from the current
/// responsibilities with `h_i + h_j` for the merged component: its weight, mean direction, scatter and sharpness
/// statistics are the pair's pooled sufficient statistics, passed through the same estimators as every M-step
/// (moment matching; for vMF `κ = A₃⁻¹(‖m_i + m_j‖/(N_i + N_j))`). Its starting frame (the fallback for a zero
/// mean and the reference tangent) is that of the heavier of the two. The other components get the ordinary
/// M-step from the same responsibilities.
pub(crate) fn merge(
    data: &Data,
    model: &Model,
    i: usize,
    j: usize,
    mom: &Moments,
    resp: &[f64],
    opts: &EmOptions,
) -> Model {
    debug_assert!(i < j && j < model.len());
    let k = model.len();
    let mut out = model.clone();
    if model.weights[j] > model.weights[i] {
        out.lobes[i] = model.lobes[j];
    }
    out.weights[i] += out.weights[j];
    out.weights.remove(j);
    out.lobes.remove(j);
    // old component of each new one (the merged one also takes j)
    let old: Vec<usize> = (0..k).filter(|&c| c != j).collect();
    let mut m = Moments::new(k - 1);
    for (c, &o) in old.iter().enumerate() {
        m.n[c] = mom.n[o];
        m.m1[c] = mom.m1[o];
        m.m2[c] = mom.m2[o];
    }
    m.n[i] += mom.n[j];
    for q in 0..3 {
        m.m1[i][q] += mom.m1[j][q];
    }
    for q in 0..6 {
        m.m2[i][q] += mom.m2[j][q];
    }
    m.ll = mom.ll;
    // the responsibilities of the k - 1 components (the merged one h_i + h_j)
    let h: Vec<f64> = resp
        .par_chunks(SUB * k)
        .flat_map_iter(|r| {
            let comp = |c: usize| &r[c * SUB..(c + 1) * SUB];
            old.iter().flat_map(move |&o| {
                (0..SUB).map(move |q| {
                    if o == i {
                        comp(i)[q] + comp(j)[q]
                    } else {
                        comp(o)[q]
                    }
                })
            })
        })
        .collect();
    m_step(data, &mut out, &m, Resp::Soft(&h), opts);
    out
}

/// Merges components with the same lobe (axes within ~4.5e-8 rad, sharpness within 1e-9 relative).
pub(crate) fn merge_duplicates(model: &mut Model, events: &mut Vec<EmEvent>) {
    let mut i = 0;
    while i < model.len() {
        let mut j = i + 1;
        while j < model.len() {
            let (a, b) = (&model.lobes[i], &model.lobes[j]);
            let same_axis = dot(a.frame.axis, b.frame.axis) >= 1.0 - 1e-15;
            let same_s = (0..2).all(|q| {
                (a.sharpness[q] - b.sharpness[q]).abs() <= 1e-9 * a.sharpness[q].abs().max(1e-300)
            });
            if same_axis && same_s {
                let w = model.weights[j];
                model.weights[i] += w;
                model.lobes.remove(j);
                model.weights.remove(j);
                events.push(EmEvent::DuplicatesMerged {
                    first: i,
                    second: j,
                    weight: model.weights[i],
                });
            } else {
                j += 1;
            }
        }
        i += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cosine component facing away from every sample is empty: it is reseeded at the worst-explained sample
    /// (and recorded), and the fit ends finite.
    #[test]
    fn empty_component_is_reseeded() {
        let mut rng = SplitMix64::new(1);
        let lobe = Lobe::new(
            LobeKind::Cosine,
            Frame::from_axis([0.0, 0.0, 1.0]),
            [10.0; 2],
        )
        .unwrap();
        let dirs: Vec<[f64; 3]> = (0..2000)
            .map(|_| lobe.sample([rng.uniform(), rng.uniform()]))
            .collect();
        let n = dirs.len();
        let data = Data::new(dirs, vec![1.0; n], n as f64, EStep::Batched);
        let away = Lobe::new(
            LobeKind::Cosine,
            Frame::from_axis([0.0, 0.0, -1.0]),
            [10.0; 2],
        )
        .unwrap();
        let model = Model {
            kind: LobeKind::Cosine,
            weights: vec![0.5, 0.5],
            lobes: vec![lobe, away],
        };
        let mut events = Vec::new();
        let r = run(&data, model, &EmOptions::default(), &mut events);
        assert!(
            events.iter().any(|e| matches!(e, EmEvent::Reseeded { .. })),
            "{events:?}"
        );
        assert!(r.ll.is_finite());
        assert!(r.model.lobes.iter().all(|l| l.frame.axis[2] > 0.0));
        assert!(r.model.weights.iter().all(|w| w.is_finite()));
    }

    /// Merging the two components of a 2-component mixture pools responsibilities that sum to 1: the merged lobe
    /// is the M-step of one component owning every sample (the pooled sufficient statistics through the same
    /// estimators), for every kind; the overlap ranking is symmetric and in [0, 1].
    #[test]
    fn merge_of_two_is_the_pooled_m_step() {
        let mut rng = SplitMix64::new(4);
        for kind in LobeKind::ALL {
            let s = if kind == LobeKind::Beckmann {
                0.2
            } else {
                30.0
            };
            let mk = |a: [f64; 3]| Lobe::new(kind, Frame::from_axis(a), [s, 2.0 * s]).unwrap();
            let (l0, l1) = (
                mk(normalize([0.1, 0.0, 1.0]).unwrap()),
                mk(normalize([0.0, 0.2, 1.0]).unwrap()),
            );
            let dirs: Vec<[f64; 3]> = (0..5000)
                .map(|q| {
                    let l = if q % 3 == 0 { l1 } else { l0 };
                    l.sample([rng.uniform(), rng.uniform()])
                })
                .collect();
            let n = dirs.len();
            let data = Data::new(dirs, vec![1.0; n], n as f64, EStep::Batched);
            let two = Model {
                kind,
                weights: vec![0.6, 0.4],
                lobes: vec![l0, l1],
            };
            let mut resp = vec![0.0; resp_len(n, 2)];
            let mom = e_step(&data, &two, Some(&mut resp), true);
            let o = overlaps(&data, &resp, 2);
            assert_eq!(o.len(), 1);
            assert!(
                o[0].0 > 0.0 && o[0].0 <= 1.0 && (o[0].1, o[0].2) == (0, 1),
                "{o:?}"
            );
            let opts = EmOptions::default();
            let merged = merge(&data, &two, 0, 1, &mom, &resp, &opts);
            let mut one = Model {
                kind,
                weights: vec![1.0],
                lobes: vec![l0],
            };
            let all = hard_moments(&data, &vec![0; n], 1, true);
            m_step(&data, &mut one, &all, Resp::Hard(&vec![0; n]), &opts);
            assert_eq!(merged.len(), 1);
            assert!((merged.weights[0] - 1.0).abs() < 1e-15);
            let (a, b) = (merged.lobes[0], one.lobes[0]);
            assert!(dot(a.frame.axis, b.frame.axis) > 1.0 - 1e-14, "{kind}");
            for q in 0..2 {
                assert!(
                    (a.sharpness[q] / b.sharpness[q] - 1.0).abs() < 1e-9,
                    "{kind}: {:?} vs {:?}",
                    a.sharpness,
                    b.sharpness
                );
            }
        }
    }

    #[test]
    fn bic_parameter_counts() {
        assert_eq!(parameter_count(LobeKind::Vmf, 1), 3);
        assert_eq!(parameter_count(LobeKind::Vmf, 3), 11);
        assert_eq!(parameter_count(LobeKind::BeckmannAniso, 2), 11);
    }
}
