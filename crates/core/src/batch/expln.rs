//! Vectorized `exp` and `ln`, one implementation generic over the lane vectors of [`super::lanes`] (every
//! batch level, `f32` and `f64`), ported from the batched E-step of `sfr-em` (`crates/em/src/batch.rs`).
//!
//! - `exp`: Cody-Waite range reduction `t = n ln 2 + r`, `|r| <= ln 2 / 2` (the two-part `ln 2` of Cephes),
//!   then the Taylor polynomial of `e^r` by Estrin's scheme ([`poly`]; degree 12 in `f64`, truncation below `(ln 2 / 2)^13 / 13!` =
//!   1.7e-16; degree 7 in `f32`, below `(ln 2 / 2)^8 / 8! · √2` = 7.3e-9, a sixteenth of an `f32` ulp), times
//!   `2^n` built in the exponent field (`n` read from the low bits of `t · log2 e + 1.5 · 2^p`, no rounding
//!   instruction). Arguments at or below [`Consts::EXP_LO`] (-708 / -87, also `-∞` and NaN) give exactly 0, above
//!   [`Consts::EXP_HI`] (709 / 88) `+∞` (no subnormal results; the true limits are 0.4-0.8 further out).
//! - `ln`: `x = m 2^e` with `m` in `[√½, √2)` from the bits (subnormals scaled first), then
//!   `ln m = 2 atanh(s)`, `s = (m - 1)/(m + 1)`, `|s| <= 0.1716`, by its odd series (up to `s^19` in `f64`,
//!   truncation below 3e-17 relative; up to `s^9` in `f32`, below 2.1e-9), plus `e ln 2` in two parts.
//!   [`ln_near`] takes `(z - 1)/(z + 1)` from the caller where `z > √½`, for relative accuracy of `ln z` near
//!   1 (`ln cos θ` near a lobe's centre from `sin²θ` or `|d - axis|²`, as the scalar lobes do).
//!
//! Measured errors (tests `exp_*`/`ln_*` of `crates/core/tests/mixture_batch.rs`, every level of this CPU):
//! see `docs/SIMD.md`, "Mixtures".
//!
//! Every input gives a finite result or the documented 0/`+∞` (`ln` of 0, negative, infinite or NaN
//! arguments: some finite value), so that lanes a caller masks off never carry a NaN into a select.
//!
//! The E-step can use the same code in its auto-vectorized scalar loops through the
//! `#[doc(hidden)] pub` wrappers re-exported as `sfr_core::expln` (`exp_f64::<FMA>`, `ln_f64::<FMA>`,
//! `ln_cos_f64::<FMA>` and the `f32` ones): `FMA = true` contracts with `mul_add` (call it only inside a
//! function compiled with the `fma` target feature), `FMA = false` rounds multiplications and additions
//! separately (never a software fma).

use super::lanes::{LaneBits, Lanes, Scalar, ScalarFma};

/// The constants of `exp` and `ln` in one precision.
pub(crate) trait Consts: Copy + 'static {
    /// `log2 e`.
    const LOG2E: Self;
    /// `1.5 · 2^p` (`p` the mantissa width): `t · log2 e + SHIFT` holds `round(t log2 e)` in its low bits.
    const SHIFT: Self;
    /// `ln 2` high part: `n · LN2_C1` is exact for every `n` of the range.
    const LN2_C1: Self;
    /// `ln 2 - LN2_C1`.
    const LN2_C2: Self;
    /// Taylor coefficients of `e^r`, highest degree first.
    const EXP_POLY: &'static [Self];
    /// Below this `exp` gives 0.
    const EXP_LO: Self;
    /// Above this `exp` gives `+∞`.
    const EXP_HI: Self;
    /// The exponent bias as the bits of a lane (added to `SHIFT + n`, then shifted into the exponent field).
    const BIAS_BITS: Self;
    /// The mantissa field as the bits of a lane.
    const MANTISSA_BITS: Self;
    /// The bits of `2^p`: or-ed with a lane holding an integer `k < 2^p` it is the float `2^p + k`.
    const TWO_P: Self;
    /// `2^p + bias`.
    const TWO_P_BIAS: Self;
    /// The smallest positive normal number.
    const MIN_NORMAL: Self;
    /// A power of two that makes every subnormal normal, and its exponent.
    const SUBNORMAL_SCALE: Self;
    /// The exponent of [`Consts::SUBNORMAL_SCALE`].
    const SUBNORMAL_EXP: Self;
    /// `2/(2k+1)` for the odd series `2 atanh(s) = s Σ_k 2/(2k+1) s^{2k}`, highest first.
    const ATANH_POLY: &'static [Self];
    /// `ln 2` in two parts, the high one with trailing zeros so that `e · LN2_HI` is exact.
    const LN2_HI: Self;
    /// `ln 2 - LN2_HI`.
    const LN2_LO: Self;
    /// `√2`.
    const SQRT_2: Self;
    /// `√½`.
    const FRAC_1_SQRT_2: Self;
    /// `0`.
    const ZERO: Self;
    /// `1/2`.
    const HALF: Self;
    /// `1`.
    const ONE: Self;
    /// `2`.
    const TWO: Self;
    /// `3`.
    const THREE: Self;
    /// `4`.
    const FOUR: Self;
    /// `+∞`.
    const INFINITY: Self;
    /// `-∞`.
    const NEG_INFINITY: Self;
    /// The negative number nearest 0: `z > NEG_TINY` is `z >= 0` (also for `-0`).
    const NEG_TINY: Self;
}

impl Consts for f64 {
    const LOG2E: f64 = core::f64::consts::LOG2_E;
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    const LN2_C1: f64 = 6.931_457_519_531_25e-1;
    const LN2_C2: f64 = 1.428_606_820_309_417_232_12e-6;
    const EXP_POLY: &'static [f64] = &[
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ];
    const EXP_LO: f64 = -708.0;
    const EXP_HI: f64 = 709.0;
    const BIAS_BITS: f64 = f64::from_bits(1023);
    const MANTISSA_BITS: f64 = f64::from_bits(0x000f_ffff_ffff_ffff);
    const TWO_P: f64 = 4_503_599_627_370_496.0;
    const TWO_P_BIAS: f64 = 4_503_599_627_370_496.0 + 1023.0;
    const MIN_NORMAL: f64 = f64::MIN_POSITIVE;
    const SUBNORMAL_SCALE: f64 = 18_014_398_509_481_984.0; // 2^54
    const SUBNORMAL_EXP: f64 = 54.0;
    const ATANH_POLY: &'static [f64] = &[
        2.0 / 19.0,
        2.0 / 17.0,
        2.0 / 15.0,
        2.0 / 13.0,
        2.0 / 11.0,
        2.0 / 9.0,
        2.0 / 7.0,
        2.0 / 5.0,
        2.0 / 3.0,
        2.0,
    ];
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const SQRT_2: f64 = core::f64::consts::SQRT_2;
    const FRAC_1_SQRT_2: f64 = core::f64::consts::FRAC_1_SQRT_2;
    const ZERO: f64 = 0.0;
    const HALF: f64 = 0.5;
    const ONE: f64 = 1.0;
    const TWO: f64 = 2.0;
    const THREE: f64 = 3.0;
    const FOUR: f64 = 4.0;
    const INFINITY: f64 = f64::INFINITY;
    const NEG_INFINITY: f64 = f64::NEG_INFINITY;
    const NEG_TINY: f64 = -f64::from_bits(1);
}

impl Consts for f32 {
    const LOG2E: f32 = core::f32::consts::LOG2_E;
    const SHIFT: f32 = 12_582_912.0;
    // Cephes expf: 0.693359375 has 9 significant bits, so n · C1 is exact for |n| < 2^15
    const LN2_C1: f32 = 0.693_359_375;
    const LN2_C2: f32 = -2.121_944_4e-4;
    const EXP_POLY: &'static [f32] = &[
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ];
    const EXP_LO: f32 = -87.0;
    const EXP_HI: f32 = 88.0;
    const BIAS_BITS: f32 = f32::from_bits(127);
    const MANTISSA_BITS: f32 = f32::from_bits(0x007f_ffff);
    const TWO_P: f32 = 8_388_608.0;
    const TWO_P_BIAS: f32 = 8_388_608.0 + 127.0;
    const MIN_NORMAL: f32 = f32::MIN_POSITIVE;
    const SUBNORMAL_SCALE: f32 = 33_554_432.0; // 2^25
    const SUBNORMAL_EXP: f32 = 25.0;
    const ATANH_POLY: &'static [f32] = &[2.0 / 9.0, 2.0 / 7.0, 2.0 / 5.0, 2.0 / 3.0, 2.0];
    // 0.693145751953125 (16 significant bits: e · LN2_HI exact for |e| < 2^8) and the rest
    const LN2_HI: f32 = 0.693_145_751_953_125;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const SQRT_2: f32 = core::f32::consts::SQRT_2;
    const FRAC_1_SQRT_2: f32 = core::f32::consts::FRAC_1_SQRT_2;
    const ZERO: f32 = 0.0;
    const HALF: f32 = 0.5;
    const ONE: f32 = 1.0;
    const TWO: f32 = 2.0;
    const THREE: f32 = 3.0;
    const FOUR: f32 = 4.0;
    const INFINITY: f32 = f32::INFINITY;
    const NEG_INFINITY: f32 = f32::NEG_INFINITY;
    const NEG_TINY: f32 = -f32::from_bits(1);
}

/// `Σ_k a_k x^k` with the coefficients `c` highest degree first (`a_k = c[len - 1 - k]`; 5, 8, 10 or 13 of them), by
/// Estrin's scheme: pairs `a_2k + a_2k+1 x`, then pairs of those with `x²`, `x⁴`, ...: the same `len - 1`
/// FMAs as Horner's rule plus `⌈log2 len⌉ - 1` squarings, in a dependency chain of `⌈log2 len⌉` FMAs instead of
/// `len - 1` (the kernels' exponentials are chains of latency, not of throughput).
#[inline(always)]
pub(crate) fn poly<V: Lanes>(x: V, c: &[V::Elem]) -> V {
    // written out per length (the lengths of `Consts`): a loop over an array of vectors stays in memory;
    // macros, not closures (a closure would be compiled without the caller's target features)
    macro_rules! a {
        ($k:expr) => {
            V::splat(x.token(), c[c.len() - 1 - $k])
        };
    }
    macro_rules! pair {
        ($k:expr) => {
            a!($k + 1).mul_add(x, a!($k))
        };
    }
    let x2 = x * x;
    match c.len() {
        5 => {
            let q = pair!(2).mul_add(x2, pair!(0));
            a!(4).mul_add(x2 * x2, q)
        }
        8 => {
            let q0 = pair!(2).mul_add(x2, pair!(0));
            let q1 = pair!(6).mul_add(x2, pair!(4));
            q1.mul_add(x2 * x2, q0)
        }
        10 => {
            let x4 = x2 * x2;
            let q0 = pair!(2).mul_add(x2, pair!(0));
            let q1 = pair!(6).mul_add(x2, pair!(4));
            pair!(8).mul_add(x4 * x4, q1.mul_add(x4, q0))
        }
        13 => {
            let x4 = x2 * x2;
            let q0 = pair!(2).mul_add(x2, pair!(0));
            let q1 = pair!(6).mul_add(x2, pair!(4));
            let q2 = pair!(10).mul_add(x2, pair!(8));
            let r1 = a!(12).mul_add(x4, q2);
            r1.mul_add(x4 * x4, q1.mul_add(x4, q0))
        }
        n => unreachable!("no Estrin scheme written for {n} coefficients"),
    }
}

/// `e^t = p · s` as its two factors: `p = e^r` (the polynomial) and `s = 2^n`, with `s = 0` where
/// `t <= EXP_LO` or `t` is NaN. No overflow check: `t` must not exceed `EXP_HI` (the mixture kernel's
/// log-densities are below 14; [`exp`] checks). A caller summing exponentials adds `p · s` with one FMA.
#[inline(always)]
pub(crate) fn exp_parts<V: LaneBits>(t: V) -> (V, V)
where
    V::Elem: Consts,
{
    let tk = t.token();
    let lo = V::splat(tk, V::Elem::EXP_LO);
    let tc = t.max(lo);
    let k = tc.mul_add(V::splat(tk, V::Elem::LOG2E), V::splat(tk, V::Elem::SHIFT));
    let n = k - V::splat(tk, V::Elem::SHIFT);
    let r = n.neg_mul_add(V::splat(tk, V::Elem::LN2_C1), tc);
    let r = n.neg_mul_add(V::splat(tk, V::Elem::LN2_C2), r);
    let p = poly(r, V::Elem::EXP_POLY);
    // the low bits of k are SHIFT's (zero) plus n: (n + bias) << p is 2^n
    let two_n = k.bits_add(V::splat(tk, V::Elem::BIAS_BITS)).shl_mantissa();
    (p, V::select(t.gt(lo), two_n, V::splat(tk, V::Elem::ZERO)))
}

/// `e^t`: 0 at or below `EXP_LO` (and for `-∞`, NaN), `+∞` above `EXP_HI`.
#[inline(always)]
pub(crate) fn exp<V: LaneBits>(t: V) -> V
where
    V::Elem: Consts,
{
    let (p, s) = exp_parts(t);
    V::select(
        t.gt(V::splat(t.token(), V::Elem::EXP_HI)),
        V::splat(t.token(), V::Elem::INFINITY),
        p * s,
    )
}

/// `x = m 2^e` with `m` in `[√½, √2)` for finite `x > 0` (subnormals included): `(m, e)`.
#[inline(always)]
fn split<V: LaneBits>(x: V) -> (V, V)
where
    V::Elem: Consts,
{
    let tk = x.token();
    let tiny = V::splat(tk, V::Elem::MIN_NORMAL).gt(x);
    let x = V::select(tiny, x * V::splat(tk, V::Elem::SUBNORMAL_SCALE), x);
    let m = x
        .bits_and(V::splat(tk, V::Elem::MANTISSA_BITS))
        .bits_or(V::splat(tk, V::Elem::ONE));
    let e =
        x.shr_mantissa().bits_or(V::splat(tk, V::Elem::TWO_P)) - V::splat(tk, V::Elem::TWO_P_BIAS);
    let e = e - V::select(
        tiny,
        V::splat(tk, V::Elem::SUBNORMAL_EXP),
        V::splat(tk, V::Elem::ZERO),
    );
    let big = m.gt(V::splat(tk, V::Elem::SQRT_2));
    (
        V::select(big, m * V::splat(tk, V::Elem::HALF), m),
        V::select(big, e + V::splat(tk, V::Elem::ONE), e),
    )
}

/// `e ln 2 + 2 atanh(s)`.
#[inline(always)]
pub(crate) fn combine<V: Lanes>(e: V, s: V) -> V
where
    V::Elem: Consts,
{
    let tk = e.token();
    let p = poly(s * s, V::Elem::ATANH_POLY);
    e.mul_add(
        V::splat(tk, V::Elem::LN2_HI),
        e.mul_add(V::splat(tk, V::Elem::LN2_LO), s * p),
    )
}

/// `ln x` for finite `x > 0`; a finite, unspecified value for any other input.
#[inline(always)]
pub(crate) fn ln<V: LaneBits>(x: V) -> V
where
    V::Elem: Consts,
{
    let (m, e) = split(x);
    let one = V::splat(x.token(), V::Elem::ONE);
    combine(e, (m - one) / (m + one))
}

/// `ln z` for `0 < z <= 1`, where the caller passes `(z - 1)/(z + 1) = num / den` computed without
/// cancellation (e.g. `num = -sin²θ`, `den = 2 (1 + z) - sin²θ`); used where `z > √½`, `m = z` and `e = 0`
/// there, else the split of `z`. A finite, unspecified value for `z <= 0` or non-finite inputs.
#[inline(always)]
pub(crate) fn ln_near<V: LaneBits>(z: V, num: V, den: V) -> V
where
    V::Elem: Consts,
{
    let (e, num, den) = ln_near_parts(z, num, den);
    combine(e, num / den)
}

/// [`ln_near`] before its division: `(e, num, den)` with `ln z = combine(e, num / den)`, for a caller that
/// shares one division among several quotients. `den` is in `[1.7, 4]` for `0 < z <= 1`.
#[inline(always)]
pub(crate) fn ln_near_parts<V: LaneBits>(z: V, num: V, den: V) -> (V, V, V)
where
    V::Elem: Consts,
{
    let tk = z.token();
    let (m, e) = split(z);
    let near = z.gt(V::splat(tk, V::Elem::FRAC_1_SQRT_2));
    let one = V::splat(tk, V::Elem::ONE);
    (
        V::select(near, V::splat(tk, V::Elem::ZERO), e),
        V::select(near, num, m - one),
        V::select(near, den, m + one),
    )
}

/// `ln z` of a local direction with `z > 0` and `s2 = x² + y²` (`ln cos θ`), relative accuracy near the pole.
#[inline(always)]
pub(crate) fn ln_cos<V: LaneBits>(s2: V, z: V) -> V
where
    V::Elem: Consts,
{
    let two = V::splat(z.token(), V::Elem::TWO);
    ln_near(z, -s2, two.mul_add(z, two) - s2)
}

/// The scalar wrappers of `sfr_core::expln` (one lane; see the module doc).
macro_rules! scalar_api {
    ($t:ty, $exp:ident, $ln:ident, $ln_cos:ident) => {
        #[doc = concat!("`e^t` in `", stringify!($t), "` (module doc of `expln`): 0 at or below `EXP_LO`, `+∞` above `EXP_HI`; `FMA` contracts with `mul_add`.")]
        #[inline(always)]
        pub fn $exp<const FMA: bool>(t: $t) -> $t {
            if FMA {
                exp(ScalarFma(t)).0
            } else {
                exp(Scalar(t)).0
            }
        }
        #[doc = concat!("`ln x` in `", stringify!($t), "` for finite `x > 0` (subnormals included); finite garbage otherwise.")]
        #[inline(always)]
        pub fn $ln<const FMA: bool>(x: $t) -> $t {
            if FMA {
                ln(ScalarFma(x)).0
            } else {
                ln(Scalar(x)).0
            }
        }
        #[doc = concat!("`ln z` in `", stringify!($t), "` of a local direction, `s2 = x² + y²`, `z > 0`: relative accuracy near the pole.")]
        #[inline(always)]
        pub fn $ln_cos<const FMA: bool>(s2: $t, z: $t) -> $t {
            if FMA {
                ln_cos(ScalarFma(s2), ScalarFma(z)).0
            } else {
                ln_cos(Scalar(s2), Scalar(z)).0
            }
        }
    };
}
scalar_api!(f64, exp_f64, ln_f64, ln_cos_f64);
scalar_api!(f32, exp_f32, ln_f32, ln_cos_f32);
