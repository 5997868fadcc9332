//! Batched evaluation of lobe mixtures: `scale · Σ_i w_i p_i(d)` at many directions, vectorized across
//! directions, one kernel per (lobe kind, precision, batch level), chosen once per [`MixtureBatch`].
//!
//! Per lobe the kernel forms the log-density `ln(w_i p_i)` from the lobe's constants (in structure of arrays:
//! `ln w_i + ln C_i`, frame, sharpness) and adds `exp` of it ([`super::expln`]: the polynomial times `2^n`
//! with one FMA into the running sum). The formulas are those of `Lobe::ln_pdf`, with two rearrangements
//! that keep relative accuracy near a lobe's centre without a branch: `1 - cos θ = |a - d|² / 2` (`a` the
//! axis; first-order insensitive to `|d| ≠ 1`), which gives vMF's `κ (cos θ - 1)` with no division and
//! `ln cos θ` through [`expln::ln_near`] with `(z - 1)/(z + 1) = u/(u - 4)`, `u = |a - d|²`; the
//! anisotropic kinds use `sin²θ = x² + y²` of their local coordinates, as the scalar code. Hemispherical
//! lobes give 0 where `z_local < 0`, and where `z_local == 0` unless their exponent there is 0 (cosine
//! kinds), as the scalar `-∞`/`C` cases.

use super::count::{Counted, OpCount, counted};
use super::expln::{self, Consts};
use super::lanes::{Free, LaneBits, Lanes};
use super::{BatchError, UnitDirs};
use super::{BatchFloat, BatchLevel, Elem};
use crate::lobes::LobeKind;
use crate::mixture::Mixture;
use core::fmt;

/// Lobe kinds as kernel parameters.
const COSINE: u8 = 0;
const COSINE_ANISO: u8 = 1;
const BECKMANN: u8 = 2;
const BECKMANN_ANISO: u8 = 3;
const VMF: u8 = 4;
const GAUSSIAN_A: u8 = 5;

/// Direction vectors per step of the kernel loop: each lobe's constants are broadcast once per 4 vectors,
/// and the 4 exponentials are independent chains.
const GROUP: usize = 4;
const _: () = assert!(GROUP == 4, "`group` is written out for 4 vectors");

/// The largest `GROUP · W` (AVX-512 `f32`): the padded last step.
const MAX_STEP: usize = 64;

/// The per-lobe constants in one precision, structure of arrays (every array one entry per lobe of
/// positive weight).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Params<T> {
    /// `ln w_i + ln C_i` (`Lobe::ln_normalization`).
    c: Vec<T>,
    /// Axis, tangent, bitangent (world coordinates).
    a: [Vec<T>; 3],
    t: [Vec<T>; 3],
    b: [Vec<T>; 3],
    /// Cosine: λ; anisotropic kinds: α; Beckmann: 1/λ²; vMF: κ/2; Gaussian A: λ.
    p: Vec<T>,
    /// Anisotropic kinds: β (else 0).
    q: Vec<T>,
    /// Cosine: `z > zlim` is the lobe's support: 0, or [`Consts::NEG_TINY`] (`z >= 0`) for exponent 0.
    zlim: Vec<T>,
}

impl<T: Elem> Params<T> {
    fn new(m: &Mixture) -> Params<T> {
        let mut s = Params::<T>::default();
        let t = T::from_f64;
        for (w, l) in m.weights.iter().zip(&m.lobes).filter(|(w, _)| **w > 0.0) {
            let [sp, sq] = l.sharpness;
            s.c.push(t(w.ln() + l.ln_normalization()));
            for k in 0..3 {
                s.a[k].push(t(l.frame.axis[k]));
                s.t[k].push(t(l.frame.tangent[k]));
                s.b[k].push(t(l.frame.bitangent[k]));
            }
            s.p.push(t(match m.kind {
                LobeKind::Beckmann => 1.0 / (sp * sp),
                LobeKind::Vmf => 0.5 * sp,
                _ => sp,
            }));
            s.q.push(t(if m.kind.is_anisotropic() { sq } else { 0.0 }));
            s.zlim.push(if m.kind == LobeKind::Cosine && sp == 0.0 {
                T::NEG_TINY
            } else {
                T::ZERO
            });
        }
        s
    }
}

/// `a · d` (the local `z` of the frame vector `a`).
#[inline(always)]
fn dot<V: Lanes>(a: [V; 3], x: V, y: V, z: V) -> V {
    a[2].mul_add(z, a[1].mul_add(y, a[0] * x))
}

/// `|a - d|²`.
#[inline(always)]
fn dist2<V: Lanes>(a: [V; 3], x: V, y: V, z: V) -> V {
    let (dx, dy, dz) = (a[0] - x, a[1] - y, a[2] - z);
    dx.mul_add(dx, dy.mul_add(dy, dz * dz))
}

/// One lobe's constants broadcast to lanes.
#[derive(Clone, Copy)]
struct Lobe<V> {
    c: V,
    a: [V; 3],
    t: [V; 3],
    b: [V; 3],
    p: V,
    q: V,
    zlim: V,
}

/// `acc + w p(d)` for the lobe `l` of kind `K` at the unit directions `(x, y, z)` of the lanes.
#[inline(always)]
fn lobe<V: LaneBits, const K: u8>(l: &Lobe<V>, x: V, y: V, z: V, acc: V) -> V
where
    V::Elem: Consts,
{
    let tk = x.token();
    let zero = V::splat(tk, V::Elem::ZERO);
    let neg_inf = V::splat(tk, V::Elem::NEG_INFINITY);
    let three = V::splat(tk, V::Elem::THREE);
    let four = V::splat(tk, V::Elem::FOUR);
    let half = V::splat(tk, V::Elem::HALF);
    let ln = match K {
        VMF => {
            // κ (cos θ - 1) = -(κ/2) |a - d|²
            l.p.neg_mul_add(dist2(l.a, x, y, z), l.c)
        }
        COSINE | GAUSSIAN_A => {
            let lz = dot(l.a, x, y, z);
            let u = dist2(l.a, x, y, z);
            let ln_cos = expln::ln_near(lz, u, u - four);
            let v = if K == COSINE {
                l.p.mul_add(ln_cos, l.c)
            } else {
                // sin²θ = (1 - z)(1 + z) = (u/2)(1 + z)
                let s2 = u * lz.mul_add(half, half);
                l.p.neg_mul_add(s2, l.c + ln_cos)
            };
            V::select(lz.gt(l.zlim), v, neg_inf)
        }
        BECKMANN => {
            let lz = dot(l.a, x, y, z);
            let u = dist2(l.a, x, y, z);
            let s2 = u * lz.mul_add(half, half);
            // tan²θ = s2 / z² and ln's num / den with one division (z² underflowing: NaN, whose exp is 0,
            // the limit there)
            let (e, num, den) = expln::ln_near_parts(lz, u, u - four);
            let z2 = lz * lz;
            let r = V::splat(tk, V::Elem::ONE) / (z2 * den);
            let ln_cos = expln::combine(e, num * (z2 * r));
            let t2 = s2 * (den * r);
            let v = three.neg_mul_add(ln_cos, l.p.neg_mul_add(t2, l.c));
            V::select(lz.gt(zero), v, neg_inf)
        }
        _ => {
            let (lx, ly, lz) = (dot(l.t, x, y, z), dot(l.b, x, y, z), dot(l.a, x, y, z));
            let (x2, y2) = (lx * lx, ly * ly);
            let s2 = x2 + y2;
            let two = V::splat(tk, V::Elem::TWO);
            let (e, num, den) = expln::ln_near_parts(lz, -s2, two.mul_add(lz, two) - s2);
            let aniso = l.p.mul_add(x2, l.q * y2);
            if K == COSINE_ANISO {
                // exponent α cos²φ + β sin²φ (α at the pole); exponent 0: the support is z >= 0. One
                // division for the exponent and ln's quotient: s2 kept >= the smallest normal, so that
                // at the pole (num = 0) the quotient is 0, not 0 · ∞
                let s2n = s2.max(V::splat(tk, V::Elem::MIN_NORMAL));
                let r = V::splat(tk, V::Elem::ONE) / (s2n * den);
                let ex = V::select(s2.gt(zero), aniso * (den * r), l.p);
                let ln_cos = expln::combine(e, num * (s2n * r));
                let v = ex.mul_add(ln_cos, l.c);
                let zlim = V::select(ex.gt(zero), zero, V::splat(tk, V::Elem::NEG_TINY));
                V::select(lz.gt(zlim), v, neg_inf)
            } else {
                // as Beckmann: one division for (α x² + β y²) / z² and ln's quotient
                let z2 = lz * lz;
                let r = V::splat(tk, V::Elem::ONE) / (z2 * den);
                let ln_cos = expln::combine(e, num * (z2 * r));
                let v = three.neg_mul_add(ln_cos, l.c - aniso * (den * r));
                V::select(lz.gt(zero), v, neg_inf)
            }
        }
    };
    let (poly, two_n) = expln::exp_parts(ln);
    poly.mul_add(two_n, acc)
}

/// `Σ_i w_i p_i` at `GROUP` vectors of directions.
#[inline(always)]
fn group<T: Elem, V: LaneBits<Elem = T>, const K: u8>(
    tok: V::Token,
    prm: &Params<T>,
    x: [V; GROUP],
    y: [V; GROUP],
    z: [V; GROUP],
) -> [V; GROUP] {
    let n = prm.c.len();
    let (c, p, q, zl) = (&prm.c[..n], &prm.p[..n], &prm.q[..n], &prm.zlim[..n]);
    let a = [&prm.a[0][..n], &prm.a[1][..n], &prm.a[2][..n]];
    let t = [&prm.t[0][..n], &prm.t[1][..n], &prm.t[2][..n]];
    let b = [&prm.b[0][..n], &prm.b[1][..n], &prm.b[2][..n]];
    let mut acc = [V::splat(tok, T::ZERO); GROUP];
    for i in 0..n {
        let l = Lobe {
            c: V::splat(tok, c[i]),
            a: [
                V::splat(tok, a[0][i]),
                V::splat(tok, a[1][i]),
                V::splat(tok, a[2][i]),
            ],
            t: [
                V::splat(tok, t[0][i]),
                V::splat(tok, t[1][i]),
                V::splat(tok, t[2][i]),
            ],
            b: [
                V::splat(tok, b[0][i]),
                V::splat(tok, b[1][i]),
                V::splat(tok, b[2][i]),
            ],
            p: V::splat(tok, p[i]),
            q: V::splat(tok, q[i]),
            zlim: V::splat(tok, zl[i]),
        };
        // written out: LLVM keeps a loop over the group rolled (the body is long), with the group's
        // vectors in memory; four calls with constant indices keep them in registers
        acc[0] = lobe::<V, K>(&l, x[0], y[0], z[0], acc[0]);
        acc[1] = lobe::<V, K>(&l, x[1], y[1], z[1], acc[1]);
        acc[2] = lobe::<V, K>(&l, x[2], y[2], z[2], acc[2]);
        acc[3] = lobe::<V, K>(&l, x[3], y[3], z[3], acc[3]);
    }
    acc
}

/// The `GROUP` vectors at the start of `v` (a function, not a closure: a closure is not inlined into the
/// `#[target_feature]` kernel, and three calls per step cost more than one lobe's arithmetic).
#[inline(always)]
fn load4<V: Lanes>(tok: V::Token, v: &[V::Elem]) -> [V; GROUP] {
    [
        V::load(tok, v),
        V::load(tok, &v[V::W..]),
        V::load(tok, &v[2 * V::W..]),
        V::load(tok, &v[3 * V::W..]),
    ]
}

/// `out[i] = scale · Σ w p(d_i)` for unit directions; inlined into one `#[target_feature]` function per level.
#[inline(always)]
fn run<T: Elem, V: LaneBits<Elem = T>, const K: u8>(
    tok: V::Token,
    prm: &Params<T>,
    scale: T,
    x: &[T],
    y: &[T],
    z: &[T],
    out: &mut [T],
) {
    let n = x.len();
    let (y, z, out) = (&y[..n], &z[..n], &mut out[..n]);
    let step = GROUP * V::W;
    let s = V::splat(tok, scale);
    let mut start = 0;
    while start + step <= n {
        let (xs, ys, zs) = (&x[start..], &y[start..], &z[start..]);
        let acc = group::<T, V, K>(tok, prm, load4(tok, xs), load4(tok, ys), load4(tok, zs));
        for (j, a) in acc.iter().enumerate() {
            (*a * s).store(&mut out[start + j * V::W..]);
        }
        start += step;
    }
    if start < n {
        // the last, partial step, padded with (0, 0, 1)
        let rem = n - start;
        let mut p = [[T::ZERO; MAX_STEP]; 3];
        p[2] = [T::ONE; MAX_STEP];
        p[0][..rem].copy_from_slice(&x[start..]);
        p[1][..rem].copy_from_slice(&y[start..]);
        p[2][..rem].copy_from_slice(&z[start..]);
        let acc = group::<T, V, K>(
            tok,
            prm,
            load4(tok, &p[0]),
            load4(tok, &p[1]),
            load4(tok, &p[2]),
        );
        let mut o = [T::ZERO; MAX_STEP];
        for (j, a) in acc.iter().enumerate() {
            (*a * s).store(&mut o[j * V::W..]);
        }
        out[start..].copy_from_slice(&o[..rem]);
    }
}

/// A mixture kernel: `kernel(params, scale, x, y, z, out)` with `x`, `y`, `z` of one length `n` (unit
/// directions) and `out` at least `n` long (it panics otherwise).
///
/// # Safety
/// The instruction set it was compiled for must be present ([`BatchLevel::available`]).
type Kernel<T> = unsafe fn(&Params<T>, T, &[T], &[T], &[T], &mut [T]);

/// Whether every direction is unit length to within the type's rounding (|d|² to 1e-12 in `f64`, 1e-6 in `f32`,
/// as `Basis::eval_batch`): false also for NaN, infinite and zero ones (their comparison fails). No early exit.
#[inline(always)]
fn all_unit<T: Elem, V: LaneBits<Elem = T>>(tok: V::Token, x: &[T], y: &[T], z: &[T]) -> bool {
    let n = x.len();
    let (y, z) = (&y[..n], &z[..n]);
    let tol = if size_of::<T>() == 4 { 1e-6 } else { 1e-12 };
    let (tol2, one) = (V::splat(tok, T::from_f64(tol * tol)), V::splat(tok, T::ONE));
    let mut bad = V::splat(tok, T::ZERO);
    let mut i = 0;
    while i + V::W <= n {
        let (a, b, c) = (
            V::load(tok, &x[i..]),
            V::load(tok, &y[i..]),
            V::load(tok, &z[i..]),
        );
        let dev = a.mul_add(a, b.mul_add(b, c * c)) - one;
        bad = V::select(tol2.gt(dev * dev), bad, one);
        i += V::W;
    }
    let mut lanes = [T::ZERO; 16];
    bad.store(&mut lanes);
    let mut ok = lanes[..V::W].iter().all(|&v| v.into() == 0.0);
    for j in i..n {
        let (a, b, c): (f64, f64, f64) = (x[j].into(), y[j].into(), z[j].into());
        let dev = a * a + b * b + c * c - 1.0;
        ok &= dev * dev < tol * tol;
    }
    ok
}

/// [`all_unit`] compiled for one level (same safety contract as [`Kernel`]).
type Check<T> = unsafe fn(&[T], &[T], &[T]) -> bool;

macro_rules! level_kernel {
    ($(#[$cfg:meta])* $name:ident, $check:ident, $lanes:ident, $token:expr $(, $feature:literal)?) => {
        $(#[$cfg])*
        $(#[target_feature(enable = $feature)])?
        #[allow(unsafe_code, reason = "a kernel of an instruction set detected at run time")]
        unsafe fn $check<T: Elem>(x: &[T], y: &[T], z: &[T]) -> bool {
            all_unit::<T, T::$lanes>($token, x, y, z)
        }

        $(#[$cfg])*
        $(#[target_feature(enable = $feature)])?
        #[allow(unsafe_code, reason = "a kernel of an instruction set detected at run time")]
        unsafe fn $name<T: Elem, const K: u8>(
            prm: &Params<T>,
            scale: T,
            x: &[T],
            y: &[T],
            z: &[T],
            out: &mut [T],
        ) {
            run::<T, T::$lanes, K>($token, prm, scale, x, y, z, out);
        }
    };
}
level_kernel!(
    #[cfg(target_arch = "x86_64")]
    mix_sse2,
    check_sse2,
    Sse,
    super::lanes::Sse2::new()
);
level_kernel!(
    #[cfg(target_arch = "x86_64")]
    mix_avx2,
    check_avx2,
    Avx2,
    super::lanes::Avx2Fma::here(),
    "avx2,fma"
);
level_kernel!(
    #[cfg(target_arch = "x86_64")]
    mix_avx512,
    check_avx512,
    Avx512,
    super::lanes::Avx512::here(),
    "avx512f,avx512vl,avx2,fma"
);
level_kernel!(
    #[cfg(not(target_arch = "x86_64"))]
    mix_portable,
    check_portable,
    Portable,
    super::lanes::Free
);

/// The direction check of `level` (a level this build compiled).
fn check<T: Elem>(level: BatchLevel) -> Check<T> {
    match level {
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Sse2 => check_sse2::<T>,
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Avx2 => check_avx2::<T>,
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Avx512 => check_avx512::<T>,
        #[cfg(not(target_arch = "x86_64"))]
        BatchLevel::Portable => check_portable::<T>,
        #[allow(unreachable_patterns, reason = "levels of other architectures")]
        _ => unreachable!("only levels of BatchLevel::available"),
    }
}

/// The kernel of `kind` at `level` (a level this build compiled).
fn kernel<T: Elem>(kind: LobeKind, level: BatchLevel) -> Kernel<T> {
    macro_rules! of_kind {
        ($f:ident) => {
            match kind {
                LobeKind::Cosine => $f::<T, COSINE>,
                LobeKind::CosineAniso => $f::<T, COSINE_ANISO>,
                LobeKind::Beckmann => $f::<T, BECKMANN>,
                LobeKind::BeckmannAniso => $f::<T, BECKMANN_ANISO>,
                LobeKind::Vmf => $f::<T, VMF>,
                LobeKind::GaussianA => $f::<T, GAUSSIAN_A>,
            }
        };
    }
    match level {
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Sse2 => of_kind!(mix_sse2),
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Avx2 => of_kind!(mix_avx2),
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Avx512 => of_kind!(mix_avx512),
        #[cfg(not(target_arch = "x86_64"))]
        BatchLevel::Portable => of_kind!(mix_portable),
        #[allow(unreachable_patterns, reason = "levels of other architectures")]
        _ => unreachable!("only levels of BatchLevel::available"),
    }
}

/// Why a batched mixture evaluation or a change of its level was refused.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum MixtureBatchError {
    /// Slices that must have one length do not.
    LengthMismatch {
        /// Which slices.
        what: &'static str,
        /// The length of `x`.
        expected: usize,
        /// The other length.
        got: usize,
    },
    /// The output slice is shorter than the number of directions.
    OutputTooShort {
        /// Directions.
        needed: usize,
        /// `out.len()`.
        got: usize,
    },
    /// A direction with a NaN or infinite coordinate (the first such index).
    NonFiniteDirection {
        /// Its index.
        index: usize,
        /// The direction.
        direction: [f64; 3],
    },
    /// A zero direction (the first such index).
    ZeroDirection {
        /// Its index.
        index: usize,
    },
    /// The CPU (or this build) has no kernels of the requested batch level.
    BatchLevelUnavailable(BatchLevel),
}

impl fmt::Display for MixtureBatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MixtureBatchError::LengthMismatch {
                what,
                expected,
                got,
            } => write!(f, "{what} differ in length ({expected} and {got})"),
            MixtureBatchError::OutputTooShort { needed, got } => {
                write!(f, "output holds {got} values, {needed} needed")
            }
            MixtureBatchError::NonFiniteDirection { index, direction } => {
                write!(f, "direction {index} {direction:?} is not finite")
            }
            MixtureBatchError::ZeroDirection { index } => {
                write!(f, "direction {index} is the zero vector")
            }
            MixtureBatchError::BatchLevelUnavailable(level) => write!(
                f,
                "this CPU or build has no '{}' batch kernels",
                level.name()
            ),
        }
    }
}

impl std::error::Error for MixtureBatchError {}

/// A [`Mixture`] prepared for batched evaluation ([`MixtureBatch::value_batch`]): per lobe of positive
/// weight `ln w_i + ln C_i`, the frame and the sharpness in structure of arrays, in `f32` and `f64`, and the
/// kernels of the mixture's kind at a batch level (the widest this CPU runs unless changed by
/// [`MixtureBatch::at_batch_level`]). Build it once ([`Mixture::prepared_batch`]) and reuse it.
///
/// ```
/// use sfr_core::lobes::{Frame, Lobe, LobeKind};
/// use sfr_core::mixture::Mixture;
/// let lobe = |z: f64| Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0, 0.6, z]), [8.0, 8.0]).unwrap();
/// let m = Mixture::new(LobeKind::Vmf, vec![0.25, 0.75], vec![lobe(0.8), lobe(-0.8)], 2.0)?;
/// let batch = m.prepared_batch();
/// // directions as structure of arrays; any finite nonzero vector (normalized here)
/// let (x, y, z) = ([0.0f32, 0.0, 3.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
/// let mut out = [0.0f32; 3];
/// batch.value_batch(&x, &y, &z, &mut out)?;
/// for i in 0..3 {
///     let d = [f64::from(x[i]), f64::from(y[i]), f64::from(z[i])];
///     assert!((f64::from(out[i]) - m.value(d)).abs() <= 1e-5 * m.value(d));
/// }
/// assert!(batch.value_batch(&x, &y, &[0.0, f32::NAN, 1.0], &mut out).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone)]
pub struct MixtureBatch {
    kind: LobeKind,
    scale: f64,
    level: BatchLevel,
    f32: Params<f32>,
    f64: Params<f64>,
    k32: Kernel<f32>,
    k64: Kernel<f64>,
    c32: Check<f32>,
    c64: Check<f64>,
}

impl fmt::Debug for MixtureBatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MixtureBatch")
            .field("kind", &self.kind)
            .field("scale", &self.scale)
            .field("level", &self.level)
            .field("lobes", &self.len())
            .finish_non_exhaustive()
    }
}

/// The precisions' parts of a [`MixtureBatch`].
pub(crate) trait MixElem: Elem {
    /// The lane type that counts operations ([`MixtureBatch::lobe_ops`]).
    type Count: LaneBits<Elem = Self, Token = Free>;
    fn parts(m: &MixtureBatch) -> (&Params<Self>, Kernel<Self>);
    fn check(m: &MixtureBatch) -> Check<Self>;
}

impl MixElem for f32 {
    type Count = Counted<f32>;
    fn parts(m: &MixtureBatch) -> (&Params<f32>, Kernel<f32>) {
        (&m.f32, m.k32)
    }
    fn check(m: &MixtureBatch) -> Check<f32> {
        m.c32
    }
}

impl MixElem for f64 {
    type Count = Counted<f64>;
    fn parts(m: &MixtureBatch) -> (&Params<f64>, Kernel<f64>) {
        (&m.f64, m.k64)
    }
    fn check(m: &MixtureBatch) -> Check<f64> {
        m.c64
    }
}

impl Mixture {
    /// The mixture prepared for batched evaluation at the widest batch level of this CPU ([`MixtureBatch`]).
    pub fn prepared_batch(&self) -> MixtureBatch {
        let level = BatchLevel::detect();
        MixtureBatch {
            kind: self.kind,
            scale: self.scale,
            level,
            f32: Params::new(self),
            f64: Params::new(self),
            k32: kernel(self.kind, level),
            k64: kernel(self.kind, level),
            c32: check(level),
            c64: check(level),
        }
    }
}

impl MixtureBatch {
    /// The lobe kind.
    pub fn kind(&self) -> LobeKind {
        self.kind
    }

    /// Number of lobes evaluated (those of positive weight).
    pub fn len(&self) -> usize {
        self.f64.c.len()
    }

    /// Whether no lobe is evaluated (never true for a validated mixture).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The instruction set of the kernels.
    pub fn batch_level(&self) -> BatchLevel {
        self.level
    }

    /// The same mixture with the kernels of `level`, one of [`BatchLevel::available`] (an error otherwise):
    /// to compare levels or to run a narrower one.
    pub fn at_batch_level(mut self, level: BatchLevel) -> Result<MixtureBatch, MixtureBatchError> {
        if !BatchLevel::available().contains(&level) {
            return Err(MixtureBatchError::BatchLevelUnavailable(level));
        }
        self.level = level;
        self.k32 = kernel(self.kind, level);
        self.k64 = kernel(self.kind, level);
        self.c32 = check(level);
        self.c64 = check(level);
        Ok(self)
    }

    /// `out[i] = scale · Σ_k w_k p_k(d_i)` (= [`Mixture::value`]) at each direction `d_i = (x[i], y[i], z[i])`,
    /// in `f32` or `f64`, vectorized across directions. Any finite nonzero direction is accepted; those
    /// that are not unit length (to 1e-12 in `f64`, 1e-6 in `f32`, in |d|²) are normalized (in `f64`, into a
    /// copy). Any length works, 0 included; `out[n..]` is left alone.
    ///
    /// Errors, before anything is written: `x`, `y`, `z` of different lengths, `out` shorter than them, or a
    /// direction that is not finite or zero ([`MixtureBatchError`] names the first).
    pub fn value_batch<T: BatchFloat>(
        &self,
        x: &[T],
        y: &[T],
        z: &[T],
        out: &mut [T],
    ) -> Result<(), MixtureBatchError> {
        let n = x.len();
        for (what, len) in [("x and y", y.len()), ("x and z", z.len())] {
            if len != n {
                return Err(MixtureBatchError::LengthMismatch {
                    what,
                    expected: n,
                    got: len,
                });
            }
        }
        if out.len() < n {
            return Err(MixtureBatchError::OutputTooShort {
                needed: n,
                got: out.len(),
            });
        }
        // SAFETY: the check is of this MixtureBatch's level, which `BatchLevel::detect`/`available` vouched for
        #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
        let unit = unsafe { T::check(self)(x, y, z) };
        if unit {
            self.value_unchecked(x, y, z, out);
            return Ok(());
        }
        let [nx, ny, nz] = normalized(x, y, z)?;
        self.value_unchecked(&nx, &ny, &nz, out);
        Ok(())
    }

    /// [`MixtureBatch::value_batch`] at directions checked once as [`UnitDirs`] (no normalization pass):
    /// `out[i]` for `i < dirs.len()`; [`BatchError::LengthMismatch`] if `out` is shorter.
    #[inline]
    pub fn value_batch_unit<T: BatchFloat>(
        &self,
        dirs: &UnitDirs<'_, T>,
        out: &mut [T],
    ) -> Result<(), BatchError> {
        if out.len() < dirs.len() {
            return Err(BatchError::LengthMismatch {
                what: "out",
                expected: dirs.len(),
                got: out.len(),
            });
        }
        self.value_unchecked(dirs.x(), dirs.y(), dirs.z(), out);
        Ok(())
    }

    /// The kernel at unit directions given as slices of one length, `out` at least as long.
    #[inline]
    fn value_unchecked<T: BatchFloat>(&self, x: &[T], y: &[T], z: &[T], out: &mut [T]) {
        debug_assert!(y.len() == x.len() && z.len() == x.len() && out.len() >= x.len());
        let (params, kernel) = T::parts(self);
        // SAFETY: the kernel is of this MixtureBatch's level, which `BatchLevel::detect`/`available` vouched for
        #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
        unsafe {
            kernel(params, T::from_f64(self.scale), x, y, z, out);
        }
    }

    /// The vector operations of one lobe of `kind` per vector of directions in the kernel body of precision
    /// `T` (at SSE2 an FMA is a multiplication and an addition): the operation count of the bench's floor.
    #[doc(hidden)]
    pub fn lobe_ops<T: BatchFloat>(kind: LobeKind) -> OpCount {
        fn one<T: MixElem, const K: u8>() -> OpCount {
            let v = |f: f64| T::Count::splat(Free, T::from_f64(f));
            let l = Lobe {
                c: v(-1.0),
                a: [v(0.0), v(0.0), v(1.0)],
                t: [v(1.0), v(0.0), v(0.0)],
                b: [v(0.0), v(1.0), v(0.0)],
                p: v(2.0),
                q: v(3.0),
                zlim: v(0.0),
            };
            counted(|| {
                core::hint::black_box(lobe::<T::Count, K>(&l, v(0.6), v(0.0), v(0.8), v(0.0)));
            })
        }
        match kind {
            LobeKind::Cosine => one::<T, COSINE>(),
            LobeKind::CosineAniso => one::<T, COSINE_ANISO>(),
            LobeKind::Beckmann => one::<T, BECKMANN>(),
            LobeKind::BeckmannAniso => one::<T, BECKMANN_ANISO>(),
            LobeKind::Vmf => one::<T, VMF>(),
            LobeKind::GaussianA => one::<T, GAUSSIAN_A>(),
        }
    }
}

/// The directions normalized in `f64` (scaled by their largest coordinate first, so that no square
/// overflows or underflows), or the first that is not finite or zero.
#[cold]
fn normalized<T: BatchFloat>(x: &[T], y: &[T], z: &[T]) -> Result<[Vec<T>; 3], MixtureBatchError> {
    let n = x.len();
    let mut out = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for index in 0..n {
        let d: [f64; 3] = [x[index].into(), y[index].into(), z[index].into()];
        if !d.iter().all(|v| v.is_finite()) {
            return Err(MixtureBatchError::NonFiniteDirection {
                index,
                direction: d,
            });
        }
        let m = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if m == 0.0 {
            return Err(MixtureBatchError::ZeroDirection { index });
        }
        let s = d.map(|v| v / m);
        let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
        for k in 0..3 {
            out[k].push(T::from_f64(s[k] / len));
        }
    }
    Ok(out)
}
