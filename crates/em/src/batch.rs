//! The batched E-step: samples in structure-of-arrays (f64), processed in blocks of [`LANES`] samples × all
//! components, with a vectorized `exp`/`ln` and the moments accumulated per component in lanes (f64), fused with
//! the E-step (vMF stores no responsibilities). The code is written for LLVM's auto-vectorizer (fixed-size arrays
//! in the inner loops, selects instead of branches) and compiled three times: AVX-512 (F/DQ/VL/BW + FMA),
//! AVX2 + FMA and portable (no FMA, no `mul_add`), the best chosen once at runtime. The scalar E-step in
//! [`crate::em::e_step_scalar`] is the reference it is tested against.
//!
//! Precision: f64 throughout (docs/EM.md, "Batched E-step and M-step"): the E-step's log-densities `c + κ μ·d` reach
//! |κ| = 1e6, where an f32 dot product would carry an absolute error of ~0.06 in `ln p`; with f64 and AVX-512 the
//! lanes are as wide as f32 with AVX2, and the results agree with the scalar reference to ~1e-15 relative.

use rayon::prelude::*;
use sfr_core::lobes::LobeKind;

use crate::em::{BLOCK, Data, LN_FLOOR, Model, Moments};

/// Lanes of the moment accumulators (one AVX-512 f64 vector, two AVX2 vectors).
pub(crate) const LANES: usize = 8;
type V = [f64; LANES];

/// Samples per sub-block: the passes over one component are loops of this many independent lanes.
pub(crate) const SUB: usize = 128;
type S = [f64; SUB];

const _: () = assert!(BLOCK.is_multiple_of(SUB) && SUB.is_multiple_of(LANES));

/// Samples in structure-of-arrays, padded to a multiple of [`SUB`] with the direction `(0, 0, 1)` and weight 0
/// (a padded lane contributes exactly 0 to every sum and is skipped for the worst sample).
#[derive(Clone, Debug, Default)]
pub(crate) struct Soa {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub a: Vec<f64>,
    /// The number of real samples.
    pub n: usize,
}

impl Soa {
    pub fn new(dirs: &[[f64; 3]], a: &[f64]) -> Soa {
        let n = dirs.len();
        let padded = n.div_ceil(SUB) * SUB;
        let mut s = Soa {
            x: Vec::with_capacity(padded),
            y: Vec::with_capacity(padded),
            z: Vec::with_capacity(padded),
            a: Vec::with_capacity(padded),
            n,
        };
        for (d, &w) in dirs.iter().zip(a) {
            s.x.push(d[0]);
            s.y.push(d[1]);
            s.z.push(d[2]);
            s.a.push(w);
        }
        for _ in n..padded {
            s.x.push(0.0);
            s.y.push(0.0);
            s.z.push(1.0);
            s.a.push(0.0);
        }
        s
    }
}

/// The instruction sets the kernel is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// AVX-512 F/DQ/VL/BW with FMA (8 f64 lanes).
    #[cfg(target_arch = "x86_64")]
    Avx512,
    /// AVX2 with FMA (4 f64 lanes).
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// The compilation target's baseline, without FMA.
    Portable,
}

impl Isa {
    /// The best instruction set of this CPU: sfr-core's one detector ([`sfr_core::BatchLevel::detect`],
    /// which checks every feature these kernels enable: AVX-512 F/DQ/VL/BW, AVX2, FMA).
    pub fn detect() -> Isa {
        match sfr_core::BatchLevel::detect() {
            #[cfg(target_arch = "x86_64")]
            sfr_core::BatchLevel::Avx512 => Isa::Avx512,
            #[cfg(target_arch = "x86_64")]
            sfr_core::BatchLevel::Avx2 => Isa::Avx2,
            _ => Isa::Portable,
        }
    }

    /// Every instruction set this CPU can run (for the tests).
    #[cfg(test)]
    pub fn available() -> Vec<Isa> {
        let mut v = vec![Isa::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            let best = Isa::detect();
            if best == Isa::Avx512 || best == Isa::Avx2 {
                v.push(Isa::Avx2);
            }
            if best == Isa::Avx512 {
                v.push(Isa::Avx512);
            }
        }
        v
    }
}

#[inline(always)]
pub(crate) fn fma<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F { a.mul_add(b, c) } else { a * b + c }
}

/// Below this the scalar reference takes a term of the log-sum-exp as exactly 0 (responsibility < 4.3e-18);
/// the batched E-step uses the same cut so the two agree.
const EXP_CUT: f64 = -40.0;

/// `e^t` for `t ≤ 0`, exactly 0 for `t < -40` (also for `-∞`): the shared vectorizable [`sfr_core::expln`]
/// with the E-step's cut, so that the batched and scalar paths agree.
#[inline(always)]
pub(crate) fn exp_neg<const F: bool>(t: f64) -> f64 {
    let v = sfr_core::expln::exp_f64::<F>(if t < EXP_CUT { EXP_CUT } else { t });
    if t < EXP_CUT { 0.0 } else { v }
}

/// `ln x` for finite `x > 0` ([`sfr_core::expln::ln_f64`]; garbage otherwise: callers select).
#[inline(always)]
pub(crate) fn ln_pos<const F: bool>(x: f64) -> f64 {
    sfr_core::expln::ln_f64::<F>(x)
}

/// `ln z` for a local direction with `z > 0`, `s2 = x² + y²`, relative accuracy near the pole
/// ([`sfr_core::expln::ln_cos_f64`]).
#[inline(always)]
pub(crate) fn ln_cos<const F: bool>(s2: f64, z: f64) -> f64 {
    sfr_core::expln::ln_cos_f64::<F>(s2, z)
}

/// Per-component constants of the log-densities `ln(w_i p_i)`.
struct Params {
    kind: LobeKind,
    /// `ln w_i + ln C_i` (vMF: `ln w_i + ln C_i - κ_i`); `-∞` for a zero weight
    c: Vec<f64>,
    /// vMF: `κ μ`; the others: the frame (tangent, bitangent, axis)
    km: Vec<[f64; 3]>,
    t: Vec<[f64; 3]>,
    b: Vec<[f64; 3]>,
    ax: Vec<[f64; 3]>,
    /// first and second sharpness (Beckmann: `1/λ²` in `p`)
    p: Vec<f64>,
    q: Vec<f64>,
}

impl Params {
    fn new(model: &Model) -> Params {
        let kind = model.kind;
        let mut c = Vec::new();
        for (w, l) in model.weights.iter().zip(&model.lobes) {
            let lw = w.ln();
            c.push(if lw == f64::NEG_INFINITY {
                f64::NEG_INFINITY
            } else if kind == LobeKind::Vmf {
                lw + l.ln_normalization() - l.sharpness[0]
            } else {
                lw + l.ln_normalization()
            });
        }
        Params {
            kind,
            c,
            km: model
                .lobes
                .iter()
                .map(|l| l.frame.axis.map(|v| v * l.sharpness[0]))
                .collect(),
            t: model.lobes.iter().map(|l| l.frame.tangent).collect(),
            b: model.lobes.iter().map(|l| l.frame.bitangent).collect(),
            ax: model.lobes.iter().map(|l| l.frame.axis).collect(),
            p: model
                .lobes
                .iter()
                .map(|l| {
                    if kind == LobeKind::Beckmann {
                        1.0 / (l.sharpness[0] * l.sharpness[0])
                    } else {
                        l.sharpness[0]
                    }
                })
                .collect(),
            q: model.lobes.iter().map(|l| l.sharpness[1]).collect(),
        }
    }
}

#[inline(always)]
fn dot3<const F: bool>(m: [f64; 3], x: f64, y: f64, z: f64) -> f64 {
    fma::<F>(m[2], z, fma::<F>(m[1], y, m[0] * x))
}

/// `ln(w_i p_i(d))` of component `i` for the lanes of one block (the formulas of `Lobe::ln_pdf`, with selects).
#[inline(always)]
fn log_density<const F: bool>(pr: &Params, i: usize, x: &S, y: &S, z: &S, out: &mut S) {
    let c = pr.c[i];
    const NEG: f64 = f64::NEG_INFINITY;
    if pr.kind == LobeKind::Vmf {
        let m = pr.km[i];
        for j in 0..SUB {
            out[j] = c + dot3::<F>(m, x[j], y[j], z[j]);
        }
        return;
    }
    let (t, b, a, p, q) = (pr.t[i], pr.b[i], pr.ax[i], pr.p[i], pr.q[i]);
    let local = |j: usize| {
        let lx = dot3::<F>(t, x[j], y[j], z[j]);
        let ly = dot3::<F>(b, x[j], y[j], z[j]);
        let lz = dot3::<F>(a, x[j], y[j], z[j]);
        (lx, ly, lz, fma::<F>(lx, lx, ly * ly))
    };
    match pr.kind {
        LobeKind::Vmf => unreachable!("handled above"),
        LobeKind::GaussianA => {
            for j in 0..SUB {
                let (_, _, lz, s2) = local(j);
                let v = c + ln_cos::<F>(s2, lz) - p * s2;
                out[j] = if lz > 0.0 { v } else { NEG };
            }
        }
        LobeKind::Cosine => {
            for j in 0..SUB {
                let (_, _, lz, s2) = local(j);
                let v = fma::<F>(p, ln_cos::<F>(s2, lz), c);
                let v = if lz > 0.0 { v } else { NEG };
                out[j] = if p == 0.0 && lz >= 0.0 { c } else { v };
            }
        }
        LobeKind::CosineAniso => {
            for j in 0..SUB {
                let (lx, ly, lz, s2) = local(j);
                let e = if s2 > 0.0 {
                    fma::<F>(p, lx * lx, q * ly * ly) / s2
                } else {
                    p
                };
                let v = fma::<F>(e, ln_cos::<F>(s2, lz), c);
                let v = if lz > 0.0 { v } else { NEG };
                out[j] = if e == 0.0 && lz >= 0.0 { c } else { v };
            }
        }
        LobeKind::Beckmann => {
            for j in 0..SUB {
                let (_, _, lz, s2) = local(j);
                let v = c - s2 / (lz * lz) * p - 3.0 * ln_cos::<F>(s2, lz);
                out[j] = if lz > 0.0 { v } else { NEG };
            }
        }
        LobeKind::BeckmannAniso => {
            for j in 0..SUB {
                let (lx, ly, lz, s2) = local(j);
                let v =
                    c - fma::<F>(p, lx * lx, q * ly * ly) / (lz * lz) - 3.0 * ln_cos::<F>(s2, lz);
                out[j] = if lz > 0.0 { v } else { NEG };
            }
        }
    }
}

/// Per-component moment accumulators in lanes.
struct Acc {
    n: Vec<V>,
    m1: Vec<[V; 3]>,
    m2: Vec<[V; 6]>,
    own: Vec<V>,
    ll: V,
}

/// One chunk of samples `[start, end)` (padded indices, multiples of [`SUB`]): the partial moments, and the
/// responsibilities into `resp` (the chunk's part, laid out as `em::resp_index` says; padded lanes 0) when given.
///
/// Each sub-block of [`SUB`] samples runs in passes over all components: log-densities and their maximum, the
/// exponentials and their sum, the per-sample log-likelihood, the moments. The first three are loops of
/// [`SUB`] independent lanes (LLVM's loop vectorizer turns them into full-width vector code); the moments are
/// accumulated in [`LANES`] lanes per component, so that the order of the f64 sums is fixed by the sample index.
#[inline(always)]
fn chunk<const F: bool, const M2: bool>(
    pr: &Params,
    soa: &Soa,
    start: usize,
    end: usize,
    mut resp: Option<&mut [f64]>,
) -> Moments {
    let k = pr.c.len();
    let zero = [0.0; LANES];
    let mut acc = Acc {
        n: vec![zero; k],
        m1: vec![[zero; 3]; k],
        m2: if M2 { vec![[zero; 6]; k] } else { Vec::new() },
        own: vec![zero; k],
        ll: zero,
    };
    let sub = [0.0; SUB];
    let mut l = vec![sub; k];
    let mut e = vec![sub; k];
    let (mut mx, mut base, mut s, mut inv, mut lnp) = (sub, sub, sub, sub, sub);
    let (mut w, mut lw) = (sub, sub);
    let mut worst = (f64::INFINITY, usize::MAX);
    let mut j0 = start;
    while j0 < end {
        let x: &S = soa.x[j0..j0 + SUB].try_into().expect("SUB");
        let y: &S = soa.y[j0..j0 + SUB].try_into().expect("SUB");
        let z: &S = soa.z[j0..j0 + SUB].try_into().expect("SUB");
        let a: &S = soa.a[j0..j0 + SUB].try_into().expect("SUB");
        mx.fill(f64::NEG_INFINITY);
        for (i, li) in l.iter_mut().enumerate() {
            log_density::<F>(pr, i, x, y, z, li);
            for j in 0..SUB {
                mx[j] = if li[j] > mx[j] { li[j] } else { mx[j] };
            }
        }
        // a sample outside every component's domain: mx = -∞, every e = 0, s = 0
        for j in 0..SUB {
            base[j] = if mx[j] == f64::NEG_INFINITY {
                0.0
            } else {
                mx[j]
            };
        }
        s.fill(0.0);
        for (li, ei) in l.iter().zip(e.iter_mut()) {
            for j in 0..SUB {
                let v = exp_neg::<F>(li[j] - base[j]);
                ei[j] = v;
                s[j] += v;
            }
        }
        for j in 0..SUB {
            let ok = s[j] > 0.0;
            inv[j] = if ok { 1.0 / s[j] } else { 0.0 };
            let v = mx[j] + ln_pos::<F>(if ok { s[j] } else { 1.0 });
            lnp[j] = if ok { v } else { LN_FLOOR };
        }
        for b in (0..SUB).step_by(LANES) {
            for q in 0..LANES {
                acc.ll[q] = fma::<F>(a[b + q], lnp[b + q], acc.ll[q]);
            }
        }
        for i in 0..k {
            let (li, ei) = (&l[i], &mut e[i]);
            // h = e/s (kept in e for the responsibilities), a h and a h ln(w_i p_i) per sample: independent lanes
            for j in 0..SUB {
                let h = ei[j] * inv[j];
                let ah = a[j] * h;
                // ln(w_i p_i) is -∞ exactly where e = 0
                lw[j] = if ei[j] > 0.0 { ah * li[j] } else { 0.0 };
                ei[j] = h;
                w[j] = ah;
            }
            // the sums in LANES lanes (locals, so that they stay in registers), in sample order per lane
            let (mut n, mut m1, mut own) = (acc.n[i], acc.m1[i], acc.own[i]);
            for b in (0..SUB).step_by(LANES) {
                for q in 0..LANES {
                    let j = b + q;
                    n[q] += w[j];
                    m1[0][q] = fma::<F>(w[j], x[j], m1[0][q]);
                    m1[1][q] = fma::<F>(w[j], y[j], m1[1][q]);
                    m1[2][q] = fma::<F>(w[j], z[j], m1[2][q]);
                    own[q] += lw[j];
                }
            }
            (acc.n[i], acc.m1[i], acc.own[i]) = (n, m1, own);
            if M2 {
                let mut m = acc.m2[i];
                for b in (0..SUB).step_by(LANES) {
                    for q in 0..LANES {
                        let j = b + q;
                        let (ax, ay) = (w[j] * x[j], w[j] * y[j]);
                        m[0][q] = fma::<F>(ax, x[j], m[0][q]);
                        m[1][q] = fma::<F>(ax, y[j], m[1][q]);
                        m[2][q] = fma::<F>(ax, z[j], m[2][q]);
                        m[3][q] = fma::<F>(ay, y[j], m[3][q]);
                        m[4][q] = fma::<F>(ay, z[j], m[4][q]);
                        m[5][q] = fma::<F>(w[j] * z[j], z[j], m[5][q]);
                    }
                }
                acc.m2[i] = m;
            }
        }
        let real = SUB.min(soa.n.saturating_sub(j0));
        if let Some(r) = resp.as_deref_mut() {
            // one array per component (`em::resp_index`), padded lanes 0
            let blk = &mut r[(j0 - start) * k..(j0 - start + SUB) * k];
            for (ri, ei) in blk.chunks_exact_mut(SUB).zip(&e) {
                ri[..real].copy_from_slice(&ei[..real]);
                ri[real..].fill(0.0);
            }
        }
        for j in 0..real {
            if lnp[j] < worst.0 {
                worst = (lnp[j], j0 + j);
            }
        }
        j0 += SUB;
    }
    // lanes reduced in lane order: fixed, independent of the thread count
    let sum = |v: &V| v.iter().sum::<f64>();
    Moments {
        n: acc.n.iter().map(sum).collect(),
        m1: acc.m1.iter().map(|m| m.each_ref().map(sum)).collect(),
        m2: if M2 {
            acc.m2.iter().map(|m| m.each_ref().map(sum)).collect()
        } else {
            vec![[0.0; 6]; k]
        },
        own_ll: acc.own.iter().map(sum).collect(),
        ll: sum(&acc.ll),
        worst,
    }
}

#[inline(always)]
fn chunk_any<const F: bool>(
    pr: &Params,
    soa: &Soa,
    start: usize,
    end: usize,
    resp: Option<&mut [f64]>,
    m2: bool,
) -> Moments {
    if m2 {
        chunk::<F, true>(pr, soa, start, end, resp)
    } else {
        chunk::<F, false>(pr, soa, start, end, resp)
    }
}

/// `$run(isa, args..)`: the `#[inline(always)]` function `$body::<FMA>(args..)` compiled once per instruction
/// set (AVX-512 and AVX2 with `FMA = true` under their target features, the baseline with `FMA = false`) and
/// called at `isa`: the per-level wrappers of the E-step and M-step passes, written once.
macro_rules! per_isa {
    ($(#[$doc:meta])* fn $run:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty => $body:ident) => {
        $(#[$doc])*
        fn $run(isa: Isa, $($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx2,fma")]
            fn avx512($($arg: $ty),*) -> $ret {
                $body::<true>($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            fn avx2($($arg: $ty),*) -> $ret {
                $body::<true>($($arg),*)
            }
            match isa {
                // SAFETY: `Isa::Avx512` is only made by `Isa::detect` (and the tests' `available`, which derives
                // from it) after sfr-core's detector found every feature `avx512` enables on this CPU
                #[cfg(target_arch = "x86_64")]
                #[allow(unsafe_code, reason = "calling a target_feature function after feature detection")]
                Isa::Avx512 => unsafe { avx512($($arg),*) },
                // SAFETY: `Isa::Avx2` likewise only after avx2 and fma were detected
                #[cfg(target_arch = "x86_64")]
                #[allow(unsafe_code, reason = "calling a target_feature function after feature detection")]
                Isa::Avx2 => unsafe { avx2($($arg),*) },
                Isa::Portable => $body::<false>($($arg),*),
            }
        }
    };
}
pub(crate) use per_isa;

per_isa! {
    /// [`chunk_any`] at `isa`.
    fn run_chunk(
        pr: &Params,
        soa: &Soa,
        start: usize,
        end: usize,
        resp: Option<&mut [f64]>,
        m2: bool,
    ) -> Moments => chunk_any
}

/// The batched E-step (same contract as [`crate::em::e_step_scalar`]): chunks of [`BLOCK`] samples in parallel,
/// chunk moments added in chunk order.
pub(crate) fn e_step(
    data: &Data,
    model: &Model,
    resp: Option<&mut [f64]>,
    want_m2: bool,
    isa: Isa,
) -> Moments {
    let k = model.len();
    let pr = Params::new(model);
    let soa = &data.soa;
    let padded = soa.x.len();
    let bounds = |b: usize| (b * BLOCK, ((b + 1) * BLOCK).min(padded));
    let parts: Vec<Moments> = match resp {
        Some(r) => r
            .par_chunks_mut(BLOCK * k)
            .enumerate()
            .map(|(b, r)| {
                let (s, e) = bounds(b);
                run_chunk(isa, &pr, soa, s, e, Some(r), want_m2)
            })
            .collect(),
        None => (0..padded.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let (s, e) = bounds(b);
                run_chunk(isa, &pr, soa, s, e, None, want_m2)
            })
            .collect(),
    };
    let mut total = Moments::new(k);
    for p in &parts {
        total.add(p);
    }
    for i in 0..k {
        if total.n[i] > 0.0 && model.weights[i] > 0.0 {
            total.own_ll[i] -= total.n[i] * model.weights[i].ln();
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_std() {
        let xs: Vec<f64> = (0..=400_000)
            .map(|i| -40.0 * i as f64 / 400_000.0)
            .collect();
        for f in [false, true] {
            let worst = xs
                .iter()
                .map(|&x| {
                    let g = if f {
                        exp_neg::<true>(x)
                    } else {
                        exp_neg::<false>(x)
                    };
                    (g / x.exp() - 1.0).abs()
                })
                .fold(0.0, f64::max);
            // 2 ulp of 1 (2^-51 = 4.44e-16): the bound the shared `expln` documents
            assert!(
                worst <= 4.45e-16,
                "exp max relative error {worst:e} (fma {f})"
            );
        }
        for t in [-40.000001, -41.0, -700.0, -1e300, f64::NEG_INFINITY] {
            assert_eq!(exp_neg::<true>(t), 0.0);
            assert_eq!(exp_neg::<false>(t), 0.0);
        }
        assert_eq!(exp_neg::<true>(0.0), 1.0);
        assert_eq!(exp_neg::<false>(0.0), 1.0);
    }

    #[test]
    fn ln_matches_std() {
        let mut xs: Vec<f64> = (1..=200_000).map(|i| i as f64 / 100_000.0).collect();
        xs.extend((0..2000).map(|i| 10f64.powf(-320.0 + 0.17 * i as f64)));
        for f in [false, true] {
            let mut worst = 0.0f64;
            for &x in &xs {
                let g = if f {
                    ln_pos::<true>(x)
                } else {
                    ln_pos::<false>(x)
                };
                let r = x.ln();
                let err = (g - r).abs() / r.abs().max(1.0);
                worst = worst.max(err);
            }
            assert!(worst < 4e-16, "ln error {worst:e} (fma {f})");
        }
        // ln_cos against the scalar reference's ln_1p form near the pole, ln z away from it
        let mut worst = 0.0f64;
        for i in 1..=100_000 {
            let th = 0.999_99 * std::f64::consts::FRAC_PI_2 * i as f64 / 100_000.0;
            let (s, z) = th.sin_cos();
            let s2 = s * s;
            let r = if z > 0.5 {
                (-s2 / (1.0 + z)).ln_1p()
            } else {
                z.ln()
            };
            for g in [ln_cos::<true>(s2, z), ln_cos::<false>(s2, z)] {
                worst = worst.max((g - r).abs() / r.abs());
            }
        }
        assert!(worst < 1e-15, "ln_cos relative error {worst:e}");
    }

    use crate::em::e_step_scalar;
    use crate::{EStep, em::Data};
    use sfr_core::lobes::{Frame, Lobe};
    use sfr_core::rng::SplitMix64;

    fn sharpness(kind: LobeKind, i: usize) -> [f64; 2] {
        let v = [[40.0, 150.0], [300.0, 20.0], [2.0, 1e4]][i % 3];
        match kind {
            LobeKind::Beckmann => [[0.15, 0.15], [0.4, 0.4], [0.02, 0.02]][i % 3],
            LobeKind::Cosine | LobeKind::Vmf | LobeKind::GaussianA => [v[0], v[0]],
            _ => v,
        }
    }

    /// `k` lobes about +z (axes within ~37° of it), so that directions in the lower hemisphere are outside every
    /// hemispherical lobe; component 1 gets weight 0 when `zero_weight`.
    fn model(kind: LobeKind, k: usize, zero_weight: bool, rng: &mut SplitMix64) -> Model {
        let lobes: Vec<Lobe> = (0..k)
            .map(|i| {
                let u = rng.unit_vector();
                let axis = [0.5 * u[0], 0.5 * u[1], 1.0 + 0.2 * u[2]];
                let frame = Frame::new(crate::em::normalize(axis).unwrap(), rng.unit_vector())
                    .unwrap_or_else(|_| Frame::from_axis([0.0, 0.0, 1.0]));
                // lobe 0 about +z exactly, so that its horizon sample (1, 0, 0) has local z = 0 exactly in both
                // implementations (a computed z of ~1e-17 would make ln cos θ rounding noise)
                let frame = if i == 0 {
                    Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]).unwrap()
                } else {
                    frame
                };
                Lobe::new(kind, frame, sharpness(kind, i)).unwrap()
            })
            .collect();
        let mut weights: Vec<f64> = (0..k).map(|i| 1.0 + i as f64).collect();
        if zero_weight && k > 1 {
            weights[1] = 0.0;
        }
        let s: f64 = weights.iter().sum();
        weights.iter_mut().for_each(|w| *w /= s);
        Model {
            kind,
            weights,
            lobes,
        }
    }

    /// Directions: mostly near the lobes, some uniform (below the horizons), one on lobe 0's horizon and one on
    /// its axis; weights in (0, 2) with every fifth 0.
    fn data(n: usize, m: &Model, rng: &mut SplitMix64) -> Data {
        let mut dirs = Vec::with_capacity(n);
        for s in 0..n {
            let d = match s % 7 {
                0 | 1 => rng.unit_vector(),
                2 => [1.0, 0.0, 0.0],
                3 => m.lobes[0].frame.axis,
                _ => m.lobes[s % m.len()].sample([rng.uniform(), rng.uniform()]),
            };
            dirs.push(d);
        }
        let a: Vec<f64> = (0..n)
            .map(|s| if s % 5 == 4 { 0.0 } else { 2.0 * rng.uniform() })
            .collect();
        let n_eff = a.iter().sum();
        Data::new(dirs, a, n_eff, EStep::Batched)
    }

    /// The rounding scale of each sample's log-densities, `(all, near)`: `Σ_i σ_i` over the finite terms and over
    /// those within 41 of the largest (the ones that give a nonzero responsibility), with
    /// `σ_i = (|l_i| + |c_i| + s_i) · (1 + 2/z_i)`: `l_i = ln(w_i p_i)`, `c_i` its constant, `s_i` the sharpness
    /// (`1/λ²` for Beckmann) and `z_i` the local cos θ of hemispherical kinds (1 for vMF). Both implementations
    /// compute the local coordinates by dot products with an absolute error of a few ε, and the log-densities
    /// amplify it by at most `|l| · 2/z` near the horizon (the `tan²θ = s2/z²` of Beckmann, the `ln z` of the
    /// others), so `ε σ_i` bounds the first-order difference of one term.
    fn scales(d: [f64; 3], m: &Model) -> (f64, f64) {
        let terms: Vec<(f64, f64)> = m
            .weights
            .iter()
            .zip(&m.lobes)
            .filter_map(|(w, l)| {
                let v = w.ln() + l.ln_pdf(d);
                if !v.is_finite() {
                    return None;
                }
                let z = if m.kind.is_hemispherical() {
                    l.frame.to_local(d)[2].abs()
                } else {
                    1.0
                };
                let s = if m.kind == LobeKind::Beckmann {
                    1.0 / (l.sharpness[0] * l.sharpness[0])
                } else {
                    l.sharpness[0].max(l.sharpness[1])
                };
                let c = w.ln() + l.ln_normalization();
                Some((v, (v.abs() + c.abs() + s) * (1.0 + 2.0 / z)))
            })
            .collect();
        let mx = terms.iter().map(|t| t.0).fold(f64::NEG_INFINITY, f64::max);
        let all = terms.iter().map(|t| t.1).sum::<f64>();
        let near = terms
            .iter()
            .filter(|t| t.0 - mx >= -41.0)
            .map(|t| t.1)
            .sum::<f64>();
        (all, near)
    }

    fn compare(isa: Isa, d: &Data, m: &Model, ctx: &str) {
        let k = m.len();
        let n = d.dirs.len();
        let mut r0 = vec![0.0; crate::em::resp_len(n, k)];
        let mut r1 = vec![f64::NAN; crate::em::resp_len(n, k)];
        let want = e_step_scalar(d, m, Some(&mut r0), true);
        let got = e_step(d, m, Some(&mut r1), true, isa);
        let got_no_resp = e_step(d, m, None, true, isa);
        // the fused path (no stored responsibilities) is the same computation
        assert_eq!(got.ll.to_bits(), got_no_resp.ll.to_bits(), "{ctx}");
        assert_eq!(got.n, got_no_resp.n, "{ctx}");
        // moments: per-term relative rounding ~1e-15 (exp/ln 3e-16, dot products), summed in another order over
        // at most a few thousand terms of one sign (n, m2 diagonal) or bounded by Σ a (the others)
        let sa: f64 = d.a.iter().sum();
        let tol = 1e-13 * sa.max(1e-300);
        let close = |a: f64, b: f64, tol: f64, what: &str| {
            assert!(
                (a - b).abs() <= tol,
                "{ctx} {what}: batched {a:e} vs scalar {b:e} (tol {tol:e})"
            );
        };
        for i in 0..k {
            close(got.n[i], want.n[i], tol, "n");
            for c in 0..3 {
                close(got.m1[i][c], want.m1[i][c], tol, "m1");
            }
            for c in 0..6 {
                close(got.m2[i][c], want.m2[i][c], tol, "m2");
            }
        }
        let sc: Vec<(f64, f64)> = d.dirs.iter().map(|&v| scales(v, m)).collect();
        // Σ a (σ + |LN_FLOOR|): each term's difference is a few ε σ (above), the sums' rounding n ε Σ a |l|
        let ll_scale: f64 =
            d.a.iter()
                .zip(&sc)
                .map(|(a, s)| a * (s.0 + LN_FLOOR.abs()))
                .sum();
        let lt = 1e-13 * ll_scale.max(1.0);
        close(got.ll, want.ll, lt, "ll");
        for i in 0..k {
            close(got.own_ll[i], want.own_ll[i], lt, "own_ll");
        }
        let ws = sc.get(want.worst.1).map_or(0.0, |s| s.0);
        close(got.worst.0, want.worst.0, 1e-13 * (ws + 1e3), "worst");
        for (q, (a, b)) in r1.iter().zip(&r0).enumerate() {
            // the sample of entry q (`em::resp_index`); padded entries are 0 in both
            let s = (q / (SUB * k)) * SUB + q % SUB;
            let sc_s = sc.get(s).map_or(0.0, |v| v.1);
            // |∂h_i/∂l_j| ≤ 1: the responsibility differs by at most Σ_j |Δl_j| over the contributing terms
            assert!(
                (a - b).abs() <= 1e-13 * (1.0 + sc_s),
                "{ctx} responsibility {q} (sample {s}): batched {a:e} vs scalar {b:e}"
            );
            // exactly zero outside the lobe's domain (and for the zero-weight component)
            if *b == 0.0 {
                assert_eq!(*a, 0.0, "{ctx} responsibility {q} must be exactly 0");
            }
        }
    }

    /// The batched E-step against the scalar reference: every kind, every instruction set, tail lengths 1..=17,
    /// two chunks, zero weights, samples below every hemispherical lobe's horizon (zero responsibilities and the
    /// `LN_FLOOR` contribution), a zero-weight component.
    #[test]
    fn batched_matches_scalar_reference() {
        let mut rng = SplitMix64::new(42);
        for kind in LobeKind::ALL {
            for isa in Isa::available() {
                for n in (1..=17).chain([BLOCK + 13]) {
                    for (k, zero_weight) in [(1, false), (3, false), (3, true), (9, false)] {
                        let m = model(kind, k, zero_weight, &mut rng);
                        let d = data(n, &m, &mut rng);
                        compare(isa, &d, &m, &format!("{kind} {isa:?} n={n} k={k}"));
                    }
                }
            }
        }
    }

    /// The batched E-step gives bit-identical results on one thread and on several (fixed chunks, fixed order).
    #[test]
    fn batched_is_independent_of_thread_count() {
        let mut rng = SplitMix64::new(3);
        for kind in [LobeKind::Vmf, LobeKind::GaussianA, LobeKind::BeckmannAniso] {
            let m = model(kind, 5, false, &mut rng);
            let d = data(3 * BLOCK + 5, &m, &mut rng);
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| e_step(&d, &m, None, true, Isa::detect()))
            };
            let (a, b) = (run(1), run(3));
            assert_eq!(a.ll.to_bits(), b.ll.to_bits());
            assert_eq!(a.n, b.n);
            assert_eq!(a.m1, b.m1);
            assert_eq!(a.m2, b.m2);
            assert_eq!(a.own_ll, b.own_ll);
            assert_eq!(a.worst, b.worst);
        }
    }
}
