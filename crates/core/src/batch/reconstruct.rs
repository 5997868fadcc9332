//! Fused reconstruction inside the evaluator: `Σ_k c_k B_k` with each basis value multiplied into the channel
//! sums the moment the generated body computes it, so no value is stored or read back. One kernel per
//! (family, degree, precision, channels ∈ {1, 3}) at the FMA levels (AVX2 and AVX-512) only, which bounds the
//! code this adds (78 bodies x 2 precisions x 2 levels x 2 channel counts = 624 instances); SSE2 and the portable path keep the tiled kernel of `super`, whose code is
//! shared by every family.
//!
//! Per vector of directions and channel the sink keeps [`CHAINS`] partial sums, filled round robin in the
//! order the body hands values out: one long chain of dependent FMAs (81 at SH degree 8, 4 cycles each) would
//! make the sum, not the evaluation, the critical path.

#[cfg(target_arch = "x86_64")]
use super::BatchLevel;
use super::{BLOCK, Body, Dirs, Elem, Lanes, Sink, Visit};

/// Partial sums per channel.
const CHAINS: usize = 4;

/// The most channels a kernel of this module serves.
pub(super) const MAX_CHANNELS: usize = 3;

/// The same slice, through `black_box`, which the optimizer cannot see through: called once per vector of directions,
/// it keeps LLVM from hoisting the coefficient broadcasts out of the direction loop, which would cost one
/// 64-byte spill per coefficient per call (81 at SH degree 8; they cannot stay in registers) before the loop,
/// against one broadcast load per coefficient and vector inside it.
#[inline(always)]
fn opaque<T>(s: &[T]) -> &[T] {
    core::hint::black_box(s)
}

/// Multiplies each value into `C` channel sums. The pairs of an order are summed without their trig factors,
/// `A_c = Σ_l c_{(l,m),c} r_l` and `B_c = Σ_l c_{(l,-m),c} r_l`, then folded in as `cos_m A_c + sin_m B_c`:
/// per pair two FMAs per channel instead of two products and two FMAs per channel.
struct Accumulate<'a, V: Lanes, const C: usize> {
    /// `c[k·C + c]`, at least `N·C` of them (checked before the direction loop, so that the constant indices
    /// of the inlined body are not bounds checked).
    coefficients: &'a [V::Elem],
    sums: [[V; CHAINS]; C],
    /// Values (and folded orders) received so far (a constant at every call once the body is inlined).
    count: usize,
    /// `A_c, B_c` of the open order.
    pending: [[V; 2]; C],
    /// Pairs of the open order so far (a constant once inlined).
    pairs: usize,
}

impl<V: Lanes, const C: usize> Accumulate<'_, V, C> {
    /// Adds `a · b` to the next partial sum of channel `c` (the same one for every channel).
    #[inline(always)]
    fn add(&mut self, c: usize, j: usize, a: V, b: V) {
        self.sums[c][j] = a.mul_add(b, self.sums[c][j]);
    }
}

impl<V: Lanes, const C: usize> Sink<V> for Accumulate<'_, V, C> {
    #[inline(always)]
    fn put(&mut self, k: usize, v: V) {
        let j = self.count % CHAINS;
        self.count += 1;
        for c in 0..C {
            self.add(c, j, V::splat(v.token(), self.coefficients[k * C + c]), v);
        }
    }

    #[inline(always)]
    fn put_pair(&mut self, cos_k: usize, sin_k: usize, r: V, _cos: V, _sin: V) {
        for c in 0..C {
            let (a, b) = (
                V::splat(r.token(), self.coefficients[cos_k * C + c]),
                V::splat(r.token(), self.coefficients[sin_k * C + c]),
            );
            self.pending[c] = if self.pairs == 0 {
                [a * r, b * r]
            } else {
                [
                    a.mul_add(r, self.pending[c][0]),
                    b.mul_add(r, self.pending[c][1]),
                ]
            };
        }
        self.pairs += 1;
    }

    #[inline(always)]
    fn end_order(&mut self, cos: V, sin: V) {
        if self.pairs == 0 {
            return;
        }
        self.pairs = 0;
        let (j0, j1) = (self.count % CHAINS, (self.count + 1) % CHAINS);
        self.count += 2;
        for c in 0..C {
            let [a, b] = self.pending[c];
            self.add(c, j0, a, cos);
            self.add(c, j1, b, sin);
        }
    }
}

/// `Σ_k c_{k,ch} B_k` at one vector of directions, per channel.
#[inline(always)]
fn sums<T: Elem, K: Body<T>, V: Lanes<Elem = T>, const C: usize>(
    tok: V::Token,
    x: V,
    y: V,
    z: V,
    coefficients: &[T],
) -> [V; C] {
    let zero = V::splat(tok, T::ZERO);
    let mut sink = Accumulate::<V, C> {
        coefficients: opaque(coefficients),
        sums: [[zero; CHAINS]; C],
        count: 0,
        pending: [[zero; 2]; C],
        pairs: 0,
    };
    K::eval(tok, x, y, z, &mut sink);
    // (a loop, not a closure: a closure would be compiled without the caller's target features)
    let mut out = [zero; C];
    for c in 0..C {
        let s = sink.sums[c];
        let mut t = s[0];
        for v in &s[1..] {
            t = t + *v;
        }
        out[c] = t;
    }
    out
}

/// Writes the `valid` first lanes of `s` as `out[(o + i)·C + c]`.
#[inline(always)]
fn write<T: Elem, V: Lanes<Elem = T>, const C: usize>(
    s: [V; C],
    out: &mut [T],
    o: usize,
    valid: usize,
) {
    if C == 1 && valid == V::W {
        s[0].store(&mut out[o..]);
        return;
    }
    let mut lanes = [[T::ZERO; BLOCK]; C];
    for c in 0..C {
        s[c].store(&mut lanes[c]);
    }
    let out = &mut out[o * C..(o + valid) * C];
    for (i, px) in out.chunks_exact_mut(C).enumerate() {
        for c in 0..C {
            px[c] = lanes[c][i];
        }
    }
}

/// `out[i·C + c] = Σ_k c[k·C + c] B_k(d_i)` for the directions of every whole vector; returns where the
/// directions past them start, if there are any ([`tail`] evaluates them).
#[inline(always)]
fn reconstruct<T: Elem, K: Body<T>, V: Lanes<Elem = T>, const C: usize>(
    tok: V::Token,
    d: Dirs<'_, T>,
    coefficients: &[T],
    out: &mut [T],
) -> Option<usize> {
    assert!(coefficients.len() >= K::N * C, "coefficients");
    let n = d.x.len();
    let mut o = 0;
    while o + V::W <= n {
        let (x, y, z) = (
            V::load(tok, &d.x[o..]),
            V::load(tok, &d.y[o..]),
            V::load(tok, &d.z[o..]),
        );
        write::<T, V, C>(sums::<T, K, V, C>(tok, x, y, z, coefficients), out, o, V::W);
        o += V::W;
    }
    (o < n).then_some(o)
}

/// The directions of `d` from `start` on (fewer than `w`), padded with `(0, 0, 1)` to one vector of `w` lanes
/// and reconstructed by `kernel` (the calling kernel itself: its body is compiled once, not twice); only
/// their own values are written to `out`.
///
/// # Safety
/// `kernel`'s instruction set must be present.
#[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
unsafe fn tail<T: Elem, const C: usize>(
    kernel: ReconstructFn<T>,
    w: usize,
    d: Dirs<'_, T>,
    start: usize,
    coefficients: &[T],
    out: &mut [T],
) {
    let p = super::padded(d.x, d.y, d.z, start);
    let mut values = [T::ZERO; BLOCK * MAX_CHANNELS];
    let lanes = Dirs {
        x: &p[0][..w],
        y: &p[1][..w],
        z: &p[2][..w],
    };
    // SAFETY: the caller's contract
    unsafe { kernel(lanes, coefficients, &mut values[..w * C]) };
    let n = (d.x.len() - start) * C;
    out[start * C..start * C + n].copy_from_slice(&values[..n]);
}

/// A kernel of this module; `unsafe` because its instruction set must be present.
pub(super) type ReconstructFn<T> = unsafe fn(Dirs<'_, T>, &[T], &mut [T]);

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(unsafe_code, reason = "calling itself for the last directions")]
fn reconstruct_avx2<T: Elem, K: Body<T>, const C: usize>(
    d: Dirs<'_, T>,
    coefficients: &[T],
    out: &mut [T],
) {
    if let Some(start) =
        reconstruct::<T, K, T::Avx2, C>(super::lanes::Avx2Fma::here(), d, coefficients, out)
    {
        let w = <T::Avx2 as Lanes>::W;
        // SAFETY: this kernel runs, so its instruction set is present
        unsafe { tail::<T, C>(reconstruct_avx2::<T, K, C>, w, d, start, coefficients, out) };
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
#[allow(unsafe_code, reason = "calling itself for the last directions")]
fn reconstruct_avx512<T: Elem, K: Body<T>, const C: usize>(
    d: Dirs<'_, T>,
    coefficients: &[T],
    out: &mut [T],
) {
    if let Some(start) =
        reconstruct::<T, K, T::Avx512, C>(super::lanes::Avx512::here(), d, coefficients, out)
    {
        let w = <T::Avx512 as Lanes>::W;
        // SAFETY: this kernel runs, so its instruction set is present
        unsafe {
            tail::<T, C>(
                reconstruct_avx512::<T, K, C>,
                w,
                d,
                start,
                coefficients,
                out,
            )
        };
    }
}

/// Picks the in-body reconstruction kernel of a level and channel count, if there is one.
pub(super) struct ReconstructOf<const C: usize>(pub(super) super::BatchLevel);

impl<T: Elem, const C: usize> Visit<T> for ReconstructOf<C> {
    type Output = Option<ReconstructFn<T>>;
    fn visit<K: Body<T>>(self) -> Option<ReconstructFn<T>> {
        const { assert!(C <= MAX_CHANNELS) };
        match self.0 {
            #[cfg(target_arch = "x86_64")]
            BatchLevel::Avx2 => Some(reconstruct_avx2::<T, K, C>),
            #[cfg(target_arch = "x86_64")]
            BatchLevel::Avx512 => Some(reconstruct_avx512::<T, K, C>),
            _ => None,
        }
    }
}
