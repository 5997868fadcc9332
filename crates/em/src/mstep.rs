//! The batched M-step pass: the sharpness statistics `(Σ a h, Σ a h T₀, Σ a h T₁)` of every component in its new
//! frame (docs/EM.md, "Batched E-step and M-step"), over the samples in structure-of-arrays, in blocks of
//! [`SUB`] samples × all components, compiled for the same instruction sets as the E-step ([`crate::batch`]) and
//! chosen by the same [`Isa`]. The scalar pass `em::shape_stats_scalar` is the reference it is tested against.
//!
//! The responsibilities are stored as one array of [`SUB`] lanes per component and sub-block
//! (`em::resp_index`), as the E-step writes them; a component whose lanes are all exactly 0 in a sub-block
//! (outside its domain, or more than 40 below the best log-density in the E-step) is skipped. The local coordinates are computed with the operations
//! of `Frame::to_local` (plain products and sums, no FMA), so they are bit-identical to the reference's and every
//! domain decision (`z > 0`) is the same; the terms then differ only by the FMA in `ln cos θ` (< 1e-15 relative)
//! and the order of the sums (8 lanes in sample order, then lane order, then block order: fixed, independent of
//! the thread count).

use rayon::prelude::*;
use sfr_core::lobes::{Frame, LobeKind};

use crate::batch::{Isa, LANES, SUB, Soa, fma, ln_cos};
use crate::em::{BLOCK, Shape, resp_index};

type V = [f64; LANES];
type S = [f64; SUB];

/// The responsibilities an M-step reads.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Resp<'a> {
    /// Soft: in blocks of [`SUB`] samples, component-major (`em::resp_index`).
    Soft(&'a [f64]),
    /// Hard: each sample wholly to the component `assign[s]`.
    Hard(&'a [u32]),
}

impl Resp<'_> {
    /// The responsibility of component `i` (of `k`) for sample `s`.
    #[inline]
    pub fn h(&self, s: usize, i: usize, k: usize) -> f64 {
        match self {
            Resp::Soft(r) => r[resp_index(s, i, k)],
            Resp::Hard(a) => f64::from(u8::from(a[s] as usize == i)),
        }
    }
}

/// `a·b` in the order and with the roundings of `Frame::to_local` (`(a₀b₀ + a₁b₁) + a₂b₂`, no FMA).
#[inline(always)]
fn dot_plain(m: [f64; 3], x: f64, y: f64, z: f64) -> f64 {
    x * m[0] + y * m[1] + z * m[2]
}

/// Per-lane terms of component `f` for one sub-block: `w = a h` (0 outside the domain or where `h` is not
/// positive) and the kind's statistics `T₀, T₁` (0 where `w` is 0).
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "the sub-block's arrays, kept apart for the vectorizer"
)]
fn terms<const F: bool>(
    kind: LobeKind,
    f: &Frame,
    (x, y, z, a, h): (&S, &S, &S, &S, &S),
    w: &mut S,
    t0: &mut S,
    t1: &mut S,
) {
    let (t, b, ax) = (f.tangent, f.bitangent, f.axis);
    let local = |j: usize| {
        let lx = dot_plain(t, x[j], y[j], z[j]);
        let ly = dot_plain(b, x[j], y[j], z[j]);
        let lz = dot_plain(ax, x[j], y[j], z[j]);
        (lx, ly, lz, lx * lx + ly * ly)
    };
    // the reference adds `a h` and `a h T` only where `h > 0` and the sample is inside the domain; elsewhere both
    // are 0 here (also where `T` would be infinite or NaN: a padded lane, a zero responsibility)
    let on = |j: usize, inside: bool| inside && h[j] > 0.0;
    let pick = |on: bool, v: f64| if on { v } else { 0.0 };
    match kind {
        LobeKind::Vmf => {
            for j in 0..SUB {
                let (_, _, lz, _) = local(j);
                let on = on(j, true);
                w[j] = pick(on, a[j] * h[j]);
                t0[j] = pick(on, lz);
                t1[j] = 0.0;
            }
        }
        LobeKind::GaussianA => {
            for j in 0..SUB {
                let (_, _, lz, s2) = local(j);
                let on = on(j, lz > 0.0);
                w[j] = pick(on, a[j] * h[j]);
                t0[j] = pick(on, s2);
                t1[j] = 0.0;
            }
        }
        LobeKind::Cosine => {
            for j in 0..SUB {
                let (_, _, lz, s2) = local(j);
                let on = on(j, lz > 0.0);
                w[j] = pick(on, a[j] * h[j]);
                t0[j] = pick(on, ln_cos::<F>(s2, lz));
                t1[j] = 0.0;
            }
        }
        LobeKind::CosineAniso => {
            for j in 0..SUB {
                let (lx, ly, lz, s2) = local(j);
                let on = on(j, lz > 0.0);
                w[j] = pick(on, a[j] * h[j]);
                // (0, 0) on the axis (s2 = 0), as in the reference
                let lc = ln_cos::<F>(s2, lz);
                let ok = on && s2 > 0.0;
                let den = if ok { s2 } else { 1.0 };
                t0[j] = pick(ok, lx * lx / den * lc);
                t1[j] = pick(ok, ly * ly / den * lc);
            }
        }
        LobeKind::Beckmann => {
            for j in 0..SUB {
                let (_, _, lz, s2) = local(j);
                let on = on(j, lz > 0.0);
                w[j] = pick(on, a[j] * h[j]);
                t0[j] = pick(on, s2 / (lz * lz));
                t1[j] = 0.0;
            }
        }
        LobeKind::BeckmannAniso => {
            for j in 0..SUB {
                let (lx, ly, lz, _) = local(j);
                let on = on(j, lz > 0.0);
                w[j] = pick(on, a[j] * h[j]);
                let z2 = lz * lz;
                t0[j] = pick(on, lx * lx / z2);
                t1[j] = pick(on, ly * ly / z2);
            }
        }
    }
}

/// One chunk `[start, end)` (padded indices, multiples of [`SUB`]): the chunk's statistics per component.
#[inline(always)]
fn chunk<const F: bool>(
    kind: LobeKind,
    frames: &[Frame],
    soa: &Soa,
    start: usize,
    end: usize,
    resp: Resp,
) -> Vec<Shape> {
    let k = frames.len();
    let zero: V = [0.0; LANES];
    // per component: Σ w, Σ w T₀, Σ w T₁ in lanes
    let mut acc = vec![[zero; 3]; k];
    let mut hb = match resp {
        Resp::Hard(_) => vec![[0.0; SUB]; k],
        Resp::Soft(_) => Vec::new(),
    };
    let (mut w, mut t0, mut t1) = ([0.0; SUB], [0.0; SUB], [0.0; SUB]);
    let mut j0 = start;
    while j0 < end {
        let x: &S = soa.x[j0..j0 + SUB].try_into().expect("SUB");
        let y: &S = soa.y[j0..j0 + SUB].try_into().expect("SUB");
        let z: &S = soa.z[j0..j0 + SUB].try_into().expect("SUB");
        let a: &S = soa.a[j0..j0 + SUB].try_into().expect("SUB");
        let real = SUB.min(soa.n.saturating_sub(j0));
        // hard responsibilities as one array per component (padded lanes 0); soft ones are stored so
        if let Resp::Hard(assign) = resp {
            hb.iter_mut().for_each(|hi| hi.fill(0.0));
            for (j, &c) in assign[j0..j0 + real].iter().enumerate() {
                hb[c as usize][j] = 1.0;
            }
        }
        for (i, (f, acc)) in frames.iter().zip(acc.iter_mut()).enumerate() {
            let hi: &S = match resp {
                Resp::Soft(r) => r[j0 * k + i * SUB..j0 * k + (i + 1) * SUB]
                    .try_into()
                    .expect("SUB"),
                Resp::Hard(_) => &hb[i],
            };
            // skip a component with no positive responsibility in the sub-block (its terms would all be 0)
            let any = hi.iter().fold(false, |any, &v| any | (v > 0.0));
            if !any {
                continue;
            }
            terms::<F>(kind, f, (x, y, z, a, hi), &mut w, &mut t0, &mut t1);
            let [mut sw, mut s0, mut s1] = *acc;
            for b in (0..SUB).step_by(LANES) {
                for q in 0..LANES {
                    let j = b + q;
                    sw[q] += w[j];
                    s0[q] = fma::<F>(w[j], t0[j], s0[q]);
                    s1[q] = fma::<F>(w[j], t1[j], s1[q]);
                }
            }
            *acc = [sw, s0, s1];
        }
        j0 += SUB;
    }
    // lanes reduced in lane order: fixed, independent of the thread count
    let sum = |v: &V| v.iter().sum::<f64>();
    acc.iter()
        .map(|[w, t0, t1]| Shape {
            w: sum(w),
            t0: sum(t0),
            t1: sum(t1),
        })
        .collect()
}

crate::batch::per_isa! {
    /// [`chunk`] at `isa`.
    fn run_chunk(
        kind: LobeKind,
        frames: &[Frame],
        soa: &Soa,
        start: usize,
        end: usize,
        resp: Resp,
    ) -> Vec<Shape> => chunk
}

/// The batched sharpness statistics (same contract as `em::shape_stats_scalar`): chunks of [`BLOCK`] samples in
/// parallel, chunk sums added in chunk order.
pub(crate) fn shape_stats(
    soa: &Soa,
    frames: &[Frame],
    kind: LobeKind,
    resp: Resp,
    isa: Isa,
) -> Vec<Shape> {
    let k = frames.len();
    let padded = soa.x.len();
    let parts: Vec<Vec<Shape>> = (0..padded.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let (s, e) = (b * BLOCK, ((b + 1) * BLOCK).min(padded));
            run_chunk(isa, kind, frames, soa, s, e, resp)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EStep;
    use crate::em::{Data, normalize, resp_len, shape_stats_scalar};
    use sfr_core::rng::SplitMix64;

    /// `k` frames about +z (axes within ~37° of it), frame 0 exactly the world frame (its horizon sample
    /// `(1, 0, 0)` has local z = 0 exactly).
    fn frames(k: usize, rng: &mut SplitMix64) -> Vec<Frame> {
        (0..k)
            .map(|i| {
                if i == 0 {
                    return Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]).unwrap();
                }
                let u = rng.unit_vector();
                let axis = normalize([0.5 * u[0], 0.5 * u[1], 1.0 + 0.2 * u[2]]).unwrap();
                Frame::new(axis, rng.unit_vector()).unwrap_or_else(|_| Frame::from_axis(axis))
            })
            .collect()
    }

    /// Directions: uniform (many below the horizons), near the axes, on frame 0's horizon and axis; weights in
    /// (0, 2) with every fifth 0.
    fn data(n: usize, fr: &[Frame], rng: &mut SplitMix64) -> Data {
        let dirs: Vec<[f64; 3]> = (0..n)
            .map(|s| match s % 7 {
                0 | 1 => rng.unit_vector(),
                2 => [1.0, 0.0, 0.0],
                3 => [0.0, 0.0, 1.0],
                _ => {
                    let f = fr[s % fr.len()];
                    let u = rng.unit_vector();
                    let t = 0.3 * rng.uniform();
                    normalize(f.to_world([t * u[0], t * u[1], 1.0])).unwrap()
                }
            })
            .collect();
        let a: Vec<f64> = (0..n)
            .map(|s| if s % 5 == 4 { 0.0 } else { 2.0 * rng.uniform() })
            .collect();
        let n_eff = a.iter().sum();
        Data::new(dirs, a, n_eff, EStep::Batched)
    }

    /// Soft responsibilities (rows summing to 1) with about a third exactly 0, and component `k - 1` exactly 0
    /// on the second sub-block (a skipped component).
    fn soft(n: usize, k: usize, rng: &mut SplitMix64) -> Vec<f64> {
        let mut r = vec![0.0; resp_len(n, k)];
        for s in 0..n {
            let mut row: Vec<f64> = (0..k)
                .map(|i| {
                    let off = rng.uniform() < 0.35 || (i == k - 1 && s / SUB == 1);
                    if off { 0.0 } else { rng.uniform() }
                })
                .collect();
            let t: f64 = row.iter().sum();
            if t > 0.0 {
                row.iter_mut().for_each(|h| *h /= t);
            }
            for (i, h) in row.into_iter().enumerate() {
                r[resp_index(s, i, k)] = h;
            }
        }
        r
    }

    /// Batched against scalar: each sum within `1e-12` of the reference, relative to `|Σ a h T|` (for vMF, whose
    /// `T = cos θ` changes sign, relative to `Σ a h ≥ Σ a h |T|`). Why that bound holds: the local coordinates
    /// are the same operations as `Frame::to_local` (bit-identical), so both add the same set of terms, and
    /// `a h` is the same product; a term `T` differs by the FMA in `ln cos θ` (< 1e-15 relative, test
    /// `batch::tests::ln_matches_std`) and `a h T` by one FMA rounding (ε = 1.1e-16); the terms of one sum have
    /// one sign (vMF aside), so any summation order is within `(N - 1) ε` relative of the exact sum, N the
    /// additions in sequence: at most 4096 + 3 for the reference (sequential per block of 4096, then blocks),
    /// 512 + 8 + 3 for the batched one (8 lanes per block): together < 5.2e-13 + 1e-15 < 1e-12.
    fn compare(got: &[Shape], want: &[Shape], kind: LobeKind, ctx: &str) {
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            let close = |a: f64, b: f64, scale: f64, what: &str| {
                assert!(
                    (a - b).abs() <= 1e-12 * scale,
                    "{ctx} component {i} {what}: batched {a:e} vs scalar {b:e}"
                );
            };
            close(g.w, w.w, w.w, "w");
            let vmf = kind == LobeKind::Vmf;
            close(g.t0, w.t0, if vmf { w.w } else { w.t0.abs() }, "t0");
            close(g.t1, w.t1, w.t1.abs(), "t1");
            if w.w == 0.0 {
                assert_eq!(
                    *g,
                    Shape::default(),
                    "{ctx} component {i}: no terms, exactly 0"
                );
            }
        }
    }

    /// The batched sharpness statistics against the scalar reference: every kind, every instruction set of this
    /// CPU, tails 1..=17, two and three chunks, 1, 3 and 9 components, soft and hard responsibilities.
    #[test]
    fn batched_shape_stats_match_scalar_reference() {
        let mut rng = SplitMix64::new(17);
        for kind in LobeKind::ALL {
            for isa in Isa::available() {
                for n in (1..=17).chain([300, BLOCK + 13, 2 * BLOCK + 200]) {
                    for k in [1, 3, 9] {
                        let fr = frames(k, &mut rng);
                        let d = data(n, &fr, &mut rng);
                        let ctx = format!("{kind} {isa:?} n={n} k={k}");
                        let r = soft(n, k, &mut rng);
                        let got = shape_stats(&d.soa, &fr, kind, Resp::Soft(&r), isa);
                        let want =
                            shape_stats_scalar(&d, &fr, kind, &|s, i| r[resp_index(s, i, k)]);
                        compare(&got, &want, kind, &format!("{ctx} soft"));
                        let assign: Vec<u32> =
                            (0..n).map(|s| ((s * 7 + s / 3) % k) as u32).collect();
                        let hard = Resp::Hard(&assign);
                        let got = shape_stats(&d.soa, &fr, kind, hard, isa);
                        let want = shape_stats_scalar(&d, &fr, kind, &|s, i| hard.h(s, i, k));
                        compare(&got, &want, kind, &format!("{ctx} hard"));
                    }
                }
            }
        }
    }

    /// Bit-identical on one thread and on several (fixed chunks, fixed order).
    #[test]
    fn batched_shape_stats_are_independent_of_thread_count() {
        let mut rng = SplitMix64::new(5);
        for kind in [LobeKind::Cosine, LobeKind::BeckmannAniso] {
            let fr = frames(5, &mut rng);
            let n = 3 * BLOCK + 5;
            let d = data(n, &fr, &mut rng);
            let r = soft(n, 5, &mut rng);
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| shape_stats(&d.soa, &fr, kind, Resp::Soft(&r), Isa::detect()))
            };
            assert_eq!(run(1), run(3), "{kind}");
        }
    }
}
