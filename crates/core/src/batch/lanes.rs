//! Lane vectors: the arithmetic the batched evaluators are generic over, one type per instruction set and
//! precision (SSE2 `__m128`/`__m128d`, AVX2 `__m256`/`__m256d`, AVX-512 `__m512`/`__m512d`, and a one-lane
//! portable type for other architectures).
//!
//! Every method is `#[inline(always)]` and wraps one `core::arch` intrinsic (those of [`Split3`] and
//! [`LaneSum`], AVX-512 only, a few). `mul_add` and friends are single fused operations on the AVX2 and
//! AVX-512 types and a multiplication followed by an addition on the SSE2 and portable types (never a
//! software fma).
//!
//! **Why the intrinsics are sound.** A vector can only be made from an instruction-set token
//! ([`Lanes::splat`], [`Lanes::load`] take one; every other method takes a vector already made), and a token
//! only by run-time detection ([`Avx2Fma::detect`], [`Avx512::detect`]) or by [`Avx2Fma::here`] /
//! [`Avx512::here`], which are `#[target_feature]` functions: the compiler lets only code compiled for those
//! features call them without `unsafe`, and such code only runs where its caller proved the features (its
//! own call is `unsafe`, after detection). SSE2 is part of x86-64, so its token is free. So a value of a lane
//! type is itself the proof that the CPU executes its instructions, and every `unsafe` below that says
//! "token" relies on that and nothing else.
#![allow(
    unsafe_code,
    reason = "intrinsics of the instruction set whose token the vector carries"
)]

use core::ops::{Add, Div, Mul, Neg, Sub};

/// The token of the types that need no instruction set beyond the target's (portable, counting): free.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Free;

/// Proof that this CPU executes SSE2: free, SSE2 being part of x86-64.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sse2(());

#[cfg(target_arch = "x86_64")]
impl Sse2 {
    /// The token (SSE2 is in every x86-64 CPU).
    #[inline(always)]
    pub(crate) const fn new() -> Sse2 {
        Sse2(())
    }
}

/// Proof that this CPU executes AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx2Fma(());

#[cfg(target_arch = "x86_64")]
impl Avx2Fma {
    /// The token, if the CPU has AVX2 and FMA.
    pub(crate) fn detect() -> Option<Avx2Fma> {
        (is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")).then_some(Avx2Fma(()))
    }

    /// The token, in code compiled for AVX2 and FMA (callable without `unsafe` only from there).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub(crate) fn here() -> Avx2Fma {
        Avx2Fma(())
    }
}

/// Proof that this CPU executes AVX-512 F and VL (and AVX2 and FMA), what the AVX-512 lane types use.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx512(());

#[cfg(target_arch = "x86_64")]
impl Avx512 {
    /// The token, if the CPU has AVX-512 F, VL, DQ and BW, AVX2 and FMA (DQ and BW for sfr-em's kernels,
    /// which take their level from [`BatchLevel::detect`](super::BatchLevel::detect)).
    pub(crate) fn detect() -> Option<Avx512> {
        (is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512vl")
            && is_x86_feature_detected!("avx512dq")
            && is_x86_feature_detected!("avx512bw")
            && is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma"))
        .then_some(Avx512(()))
    }

    /// The token, in code compiled for AVX-512 F and VL, AVX2 and FMA (callable without `unsafe` only from
    /// there).
    #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
    #[inline]
    pub(crate) fn here() -> Avx512 {
        Avx512(())
    }
}

/// A vector of `W` lanes of `Elem`.
pub(crate) trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The scalar type of a lane.
    type Elem: Copy;
    /// A lane mask of a comparison.
    type Mask: Copy;
    /// The proof of the instruction set that a vector of this type needs ([`Free`] for the one-lane types).
    type Token: Copy;
    /// Number of lanes.
    const W: usize;
    /// Every lane `v`.
    fn splat(t: Self::Token, v: Self::Elem) -> Self;
    /// Loads `s[..W]` (panics if shorter).
    fn load(t: Self::Token, s: &[Self::Elem]) -> Self;
    /// The token this vector was made with.
    fn token(self) -> Self::Token;
    /// Stores into `s[..W]` (panics if shorter).
    fn store(self, s: &mut [Self::Elem]);
    /// `self * b + c`.
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// `c - self * b`.
    fn neg_mul_add(self, b: Self, c: Self) -> Self;
    /// Square root of each lane.
    #[cfg_attr(
        not(any(
            feature = "hsh",
            feature = "hbasis",
            feature = "zernike",
            feature = "makhotkin"
        )),
        allow(
            dead_code,
            reason = "only the generated bodies of the hemispherical families take roots"
        )
    )]
    fn sqrt(self) -> Self;
    /// `self > o`, lane by lane (false for NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// `a` where `m` is set, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

/// The lane operations of the vectorized `exp` and `ln` (`super::expln`): a maximum and operations on the bits
/// of each lane as an unsigned integer of the lane's width (for building `2^n` in the exponent field and reading
/// a float's exponent and mantissa). Each is one instruction (with free register casts) on the x86 types.
pub(crate) trait LaneBits: Lanes {
    /// The larger of `self` and `o` per lane; `o` where either is NaN (x86 `max` semantics).
    fn max(self, o: Self) -> Self;
    /// Bitwise and of the lanes' bits.
    fn bits_and(self, o: Self) -> Self;
    /// Bitwise or of the lanes' bits.
    fn bits_or(self, o: Self) -> Self;
    /// Wrapping integer sum of the lanes' bits (32- or 64-bit lanes).
    fn bits_add(self, o: Self) -> Self;
    /// The lanes' bits shifted left by the mantissa width (23 for `f32`, 52 for `f64`), zeros shifted in.
    fn shl_mantissa(self) -> Self;
    /// The lanes' bits shifted right (logically) by the mantissa width.
    fn shr_mantissa(self) -> Self;
}

/// Vectors that deinterleave three channels in registers (two two-source permutes per channel: AVX-512).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) trait Split3: Lanes {
    /// The three channels of `W` interleaved triples held in `v` (`v[q]` lane `l` is element `q·W + l`):
    /// `[c0, c1, c2]` with lane `i` of `c_c` = element `3i + c`.
    fn split3(v: [Self; 3]) -> [Self; 3];
}

/// Vectors whose lanes sum into one `f64` in registers (AVX-512: widened to 8 × f64, then a reduction tree).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) trait LaneSum: Lanes {
    /// `Σ_l self[l]` in `f64` (every lane converted exactly, the sum in some order).
    fn sum_f64(self) -> f64;
}

/// The two permutes of [`Split3::split3`] on `W` lanes, for lane `i` of channel `c`: element `3i + c` comes
/// from the first two vectors (`first`: its index among their `2W` lanes) or from the third (`second`: `W`
/// plus its lane there; lanes already filled keep their own index `i`, from the first permute's result).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const fn split3_index(w: usize, c: usize, i: usize, second: bool) -> usize {
    let e = 3 * i + c;
    match (second, e < 2 * w) {
        (false, true) => e,
        (false, false) => 0,
        (true, true) => i,
        (true, false) => w + e - 2 * w,
    }
}

/// One lane of `f32` or `f64`: the portable path (architectures without a vector implementation here).
#[derive(Clone, Copy, Debug)]
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
pub(crate) struct Scalar<T>(pub(crate) T);

macro_rules! scalar_ops {
    ($t:ty) => {
        impl Add for Scalar<$t> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                Scalar(self.0 + o.0)
            }
        }
        impl Sub for Scalar<$t> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                Scalar(self.0 - o.0)
            }
        }
        impl Mul for Scalar<$t> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                Scalar(self.0 * o.0)
            }
        }
        impl Div for Scalar<$t> {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                Scalar(self.0 / o.0)
            }
        }
        impl Neg for Scalar<$t> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                Scalar(-self.0)
            }
        }
        impl Lanes for Scalar<$t> {
            type Elem = $t;
            type Mask = bool;
            type Token = Free;
            const W: usize = 1;
            #[inline(always)]
            fn splat(_: Free, v: $t) -> Self {
                Scalar(v)
            }
            #[inline(always)]
            fn load(_: Free, s: &[$t]) -> Self {
                Scalar(s[0])
            }
            #[inline(always)]
            fn token(self) -> Free {
                Free
            }
            #[inline(always)]
            fn store(self, s: &mut [$t]) {
                s[0] = self.0;
            }
            #[inline(always)]
            fn mul_add(self, b: Self, c: Self) -> Self {
                Scalar(self.0 * b.0 + c.0)
            }
            #[inline(always)]
            fn neg_mul_add(self, b: Self, c: Self) -> Self {
                Scalar(c.0 - self.0 * b.0)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                Scalar(self.0.sqrt())
            }
            #[inline(always)]
            fn gt(self, o: Self) -> bool {
                self.0 > o.0
            }
            #[inline(always)]
            fn select(m: bool, a: Self, b: Self) -> Self {
                if m { a } else { b }
            }
        }
    };
}
scalar_ops!(f32);
scalar_ops!(f64);

/// One lane of `f32` or `f64` whose `mul_add` is the fused `T::mul_add`: for code compiled where FMA is an
/// instruction (the scalar `exp`/`ln` of `super::expln` with `FMA = true`, inside a caller's
/// `#[target_feature(enable = "fma")]` function); elsewhere a software fma.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScalarFma<T>(pub(crate) T);

macro_rules! scalar_fma_ops {
    ($t:ty) => {
        impl Add for ScalarFma<$t> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                ScalarFma(self.0 + o.0)
            }
        }
        impl Sub for ScalarFma<$t> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                ScalarFma(self.0 - o.0)
            }
        }
        impl Mul for ScalarFma<$t> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                ScalarFma(self.0 * o.0)
            }
        }
        impl Div for ScalarFma<$t> {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                ScalarFma(self.0 / o.0)
            }
        }
        impl Neg for ScalarFma<$t> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                ScalarFma(-self.0)
            }
        }
        impl Lanes for ScalarFma<$t> {
            type Elem = $t;
            type Mask = bool;
            type Token = Free;
            const W: usize = 1;
            #[inline(always)]
            fn splat(_: Free, v: $t) -> Self {
                ScalarFma(v)
            }
            #[inline(always)]
            fn load(_: Free, s: &[$t]) -> Self {
                ScalarFma(s[0])
            }
            #[inline(always)]
            fn token(self) -> Free {
                Free
            }
            #[inline(always)]
            fn store(self, s: &mut [$t]) {
                s[0] = self.0;
            }
            #[inline(always)]
            fn mul_add(self, b: Self, c: Self) -> Self {
                ScalarFma(self.0.mul_add(b.0, c.0))
            }
            #[inline(always)]
            fn neg_mul_add(self, b: Self, c: Self) -> Self {
                ScalarFma((-self.0).mul_add(b.0, c.0))
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                ScalarFma(self.0.sqrt())
            }
            #[inline(always)]
            fn gt(self, o: Self) -> bool {
                self.0 > o.0
            }
            #[inline(always)]
            fn select(m: bool, a: Self, b: Self) -> Self {
                if m { a } else { b }
            }
        }
    };
}
scalar_fma_ops!(f32);
scalar_fma_ops!(f64);

/// [`LaneBits`] of the one-lane types, through `to_bits`/`from_bits`.
macro_rules! scalar_bits {
    ($s:ident, $t:ty, $mant:expr) => {
        impl LaneBits for $s<$t> {
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                if self.0 > o.0 { self } else { o }
            }
            #[inline(always)]
            fn bits_and(self, o: Self) -> Self {
                $s(<$t>::from_bits(self.0.to_bits() & o.0.to_bits()))
            }
            #[inline(always)]
            fn bits_or(self, o: Self) -> Self {
                $s(<$t>::from_bits(self.0.to_bits() | o.0.to_bits()))
            }
            #[inline(always)]
            fn bits_add(self, o: Self) -> Self {
                $s(<$t>::from_bits(
                    self.0.to_bits().wrapping_add(o.0.to_bits()),
                ))
            }
            #[inline(always)]
            fn shl_mantissa(self) -> Self {
                $s(<$t>::from_bits(self.0.to_bits() << $mant))
            }
            #[inline(always)]
            fn shr_mantissa(self) -> Self {
                $s(<$t>::from_bits(self.0.to_bits() >> $mant))
            }
        }
    };
}
scalar_bits!(Scalar, f32, 23);
scalar_bits!(Scalar, f64, 52);
scalar_bits!(ScalarFma, f32, 23);
scalar_bits!(ScalarFma, f64, 52);

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::*;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Avx2Fma, Avx512, LaneBits, LaneSum, Lanes, Split3, Sse2};
    use core::arch::x86_64::*;
    use core::ops::{Add, Div, Mul, Neg, Sub};

    /// Operator traits of one vector type.
    macro_rules! vector_ops {
        ($v:ident, $add:ident, $sub:ident, $mul:ident, $div:ident, |$na:ident| $neg:expr) => {
            impl Add for $v {
                type Output = Self;
                #[inline(always)]
                fn add(self, o: Self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $add(self.0, o.0) })
                }
            }
            impl Sub for $v {
                type Output = Self;
                #[inline(always)]
                fn sub(self, o: Self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $sub(self.0, o.0) })
                }
            }
            impl Mul for $v {
                type Output = Self;
                #[inline(always)]
                fn mul(self, o: Self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $mul(self.0, o.0) })
                }
            }
            impl Div for $v {
                type Output = Self;
                #[inline(always)]
                fn div(self, o: Self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $div(self.0, o.0) })
                }
            }
            impl Neg for $v {
                type Output = Self;
                #[inline(always)]
                fn neg(self) -> Self {
                    let $na = self;
                    $neg
                }
            }
        };
    }

    /// SSE2, 4 × f32.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F32x4(__m128);
    /// SSE2, 2 × f64.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F64x2(__m128d);
    /// AVX2 + FMA, 8 × f32.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F32x8(__m256);
    /// AVX2 + FMA, 4 × f64.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F64x4(__m256d);
    /// AVX-512F, 16 × f32.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F32x16(__m512);
    /// AVX-512F, 8 × f64.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F64x8(__m512d);

    vector_ops!(F32x4, _mm_add_ps, _mm_sub_ps, _mm_mul_ps, _mm_div_ps, |a| {
        // SAFETY: `self` proves the instruction set (module doc)
        F32x4(unsafe { _mm_xor_ps(a.0, _mm_set1_ps(-0.0)) })
    });
    vector_ops!(F64x2, _mm_add_pd, _mm_sub_pd, _mm_mul_pd, _mm_div_pd, |a| {
        // SAFETY: `self` proves the instruction set (module doc)
        F64x2(unsafe { _mm_xor_pd(a.0, _mm_set1_pd(-0.0)) })
    });
    vector_ops!(
        F32x8,
        _mm256_add_ps,
        _mm256_sub_ps,
        _mm256_mul_ps,
        _mm256_div_ps,
        |a| {
            // SAFETY: `self` proves the instruction set (module doc)
            // SAFETY: the operands prove the instruction set (module doc)
            F32x8(unsafe { _mm256_xor_ps(a.0, _mm256_set1_ps(-0.0)) })
        }
    );
    vector_ops!(
        F64x4,
        _mm256_add_pd,
        _mm256_sub_pd,
        _mm256_mul_pd,
        _mm256_div_pd,
        |a| {
            // SAFETY: `self` proves the instruction set (module doc)
            // SAFETY: the operands prove the instruction set (module doc)
            F64x4(unsafe { _mm256_xor_pd(a.0, _mm256_set1_pd(-0.0)) })
        }
    );
    vector_ops!(
        F32x16,
        _mm512_add_ps,
        _mm512_sub_ps,
        _mm512_mul_ps,
        _mm512_div_ps,
        |a| {
            // SAFETY: `self` proves the instruction set (module doc)
            // SAFETY: the operands prove the instruction set (module doc)
            F32x16(unsafe {
                _mm512_castsi512_ps(_mm512_xor_si512(
                    _mm512_castps_si512(a.0),
                    _mm512_set1_epi32(i32::MIN),
                ))
            })
        }
    );
    vector_ops!(
        F64x8,
        _mm512_add_pd,
        _mm512_sub_pd,
        _mm512_mul_pd,
        _mm512_div_pd,
        |a| {
            // SAFETY: `self` proves the instruction set (module doc)
            // SAFETY: the operands prove the instruction set (module doc)
            F64x8(unsafe {
                _mm512_castsi512_pd(_mm512_xor_si512(
                    _mm512_castpd_si512(a.0),
                    _mm512_set1_epi64(i64::MIN),
                ))
            })
        }
    );

    /// `Lanes` of one vector type. The two multiply-add forms are single FMA instructions, or (SSE2) a
    /// multiplication and an addition.
    macro_rules! lanes {
        (
            $v:ident, $t:ty, $w:expr, token $tok:ident, mask $m:ty,
            $set1:ident, $loadu:ident, $storeu:ident, $sqrt:ident,
            gt |$ga:ident, $gb:ident| $gt:expr, select |$sm:ident, $sa:ident, $sb:ident| $sel:expr,
            fma |$fa:ident, $fb:ident, $fc:ident| $fmadd:expr, $fnmadd:expr
        ) => {
            impl Lanes for $v {
                type Elem = $t;
                type Mask = $m;
                type Token = $tok;
                const W: usize = $w;
                #[inline(always)]
                fn splat(_: $tok, v: $t) -> Self {
                    // SAFETY: the token proves the instruction set (module doc)
                    $v(unsafe { $set1(v) })
                }
                #[inline(always)]
                fn load(_: $tok, s: &[$t]) -> Self {
                    let s = &s[..$w];
                    // SAFETY: the token proves the instruction set (module doc); `s` holds W lanes (checked
                    // above), and the load is unaligned
                    $v(unsafe { $loadu(s.as_ptr().cast()) })
                }
                #[inline(always)]
                fn token(self) -> $tok {
                    $tok(())
                }
                #[inline(always)]
                fn store(self, s: &mut [$t]) {
                    let s = &mut s[..$w];
                    // SAFETY: `self` proves the instruction set (module doc); `s` holds W lanes (checked
                    // above), and the store is unaligned
                    unsafe { $storeu(s.as_mut_ptr().cast(), self.0) }
                }
                #[inline(always)]
                fn mul_add(self, $fb: Self, $fc: Self) -> Self {
                    let $fa = self;
                    $fmadd
                }
                #[inline(always)]
                fn neg_mul_add(self, $fb: Self, $fc: Self) -> Self {
                    let $fa = self;
                    $fnmadd
                }
                #[inline(always)]
                fn sqrt(self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $sqrt(self.0) })
                }
                #[inline(always)]
                fn gt(self, $gb: Self) -> $m {
                    let $ga = self;
                    $gt
                }
                #[inline(always)]
                fn select($sm: $m, $sa: Self, $sb: Self) -> Self {
                    $sel
                }
            }
        };
    }

    // SSE2: no FMA (multiply, then add, exactly as the scalar code rounds); select by and/andnot/or.
    lanes!(F32x4, f32, 4, token Sse2, mask F32x4, _mm_set1_ps, _mm_loadu_ps, _mm_storeu_ps, _mm_sqrt_ps,
        // SAFETY: the operands prove the instruction set (module doc)
        gt |a, b| F32x4(unsafe { _mm_cmpgt_ps(a.0, b.0) }),
        // SAFETY: the operands prove the instruction set (module doc)
        select |m, a, b| F32x4(unsafe { _mm_or_ps(_mm_and_ps(m.0, a.0), _mm_andnot_ps(m.0, b.0)) }),
        fma |a, b, c| a * b + c, c - a * b);
    lanes!(F64x2, f64, 2, token Sse2, mask F64x2, _mm_set1_pd, _mm_loadu_pd, _mm_storeu_pd, _mm_sqrt_pd,
        // SAFETY: the operands prove the instruction set (module doc)
        gt |a, b| F64x2(unsafe { _mm_cmpgt_pd(a.0, b.0) }),
        // SAFETY: the operands prove the instruction set (module doc)
        select |m, a, b| F64x2(unsafe { _mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0)) }),
        fma |a, b, c| a * b + c, c - a * b);
    lanes!(F32x8, f32, 8, token Avx2Fma, mask F32x8, _mm256_set1_ps, _mm256_loadu_ps, _mm256_storeu_ps, _mm256_sqrt_ps,
        // SAFETY: the operands prove the instruction set (module doc)
        gt |a, b| F32x8(unsafe { _mm256_cmp_ps::<_CMP_GT_OQ>(a.0, b.0) }),
        // SAFETY: the operands prove the instruction set (module doc)
        select |m, a, b| F32x8(unsafe { _mm256_blendv_ps(b.0, a.0, m.0) }),
        // SAFETY: the operands prove the instruction set (module doc)
        fma |a, b, c| F32x8(unsafe { _mm256_fmadd_ps(a.0, b.0, c.0) }),
            // SAFETY: the operands prove the instruction set (module doc)
            F32x8(unsafe { _mm256_fnmadd_ps(a.0, b.0, c.0) }));
    lanes!(F64x4, f64, 4, token Avx2Fma, mask F64x4, _mm256_set1_pd, _mm256_loadu_pd, _mm256_storeu_pd, _mm256_sqrt_pd,
        // SAFETY: the operands prove the instruction set (module doc)
        gt |a, b| F64x4(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(a.0, b.0) }),
        // SAFETY: the operands prove the instruction set (module doc)
        select |m, a, b| F64x4(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) }),
        // SAFETY: the operands prove the instruction set (module doc)
        fma |a, b, c| F64x4(unsafe { _mm256_fmadd_pd(a.0, b.0, c.0) }),
            // SAFETY: the operands prove the instruction set (module doc)
            F64x4(unsafe { _mm256_fnmadd_pd(a.0, b.0, c.0) }));
    lanes!(F32x16, f32, 16, token Avx512, mask __mmask16, _mm512_set1_ps, _mm512_loadu_ps, _mm512_storeu_ps, _mm512_sqrt_ps,
        // SAFETY: the operands prove the instruction set (module doc)
        gt |a, b| unsafe { _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a.0, b.0) },
        // SAFETY: the operands prove the instruction set (module doc)
        select |m, a, b| F32x16(unsafe { _mm512_mask_blend_ps(m, b.0, a.0) }),
        // SAFETY: the operands prove the instruction set (module doc)
        fma |a, b, c| F32x16(unsafe { _mm512_fmadd_ps(a.0, b.0, c.0) }),
            // SAFETY: the operands prove the instruction set (module doc)
            F32x16(unsafe { _mm512_fnmadd_ps(a.0, b.0, c.0) }));
    lanes!(F64x8, f64, 8, token Avx512, mask __mmask8, _mm512_set1_pd, _mm512_loadu_pd, _mm512_storeu_pd, _mm512_sqrt_pd,
        // SAFETY: the operands prove the instruction set (module doc)
        gt |a, b| unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(a.0, b.0) },
        // SAFETY: the operands prove the instruction set (module doc)
        select |m, a, b| F64x8(unsafe { _mm512_mask_blend_pd(m, b.0, a.0) }),
        // SAFETY: the operands prove the instruction set (module doc)
        fma |a, b, c| F64x8(unsafe { _mm512_fmadd_pd(a.0, b.0, c.0) }),
            // SAFETY: the operands prove the instruction set (module doc)
            F64x8(unsafe { _mm512_fnmadd_pd(a.0, b.0, c.0) }));

    /// [`LaneBits`] of one vector type: `$i` its integer vector, `$to`/`$from` the (free) casts to and from it.
    macro_rules! bits {
        ($v:ident, $i:ty, $to:ident, $from:ident, $max:ident, $and:ident, $or:ident, $add:ident,
         $shl:ident, $shr:ident, $mant:literal) => {
            impl LaneBits for $v {
                #[inline(always)]
                fn max(self, o: Self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $max(self.0, o.0) })
                }
                #[inline(always)]
                fn bits_and(self, o: Self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $from($and($to(self.0), $to(o.0))) })
                }
                #[inline(always)]
                fn bits_or(self, o: Self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $from($or($to(self.0), $to(o.0))) })
                }
                #[inline(always)]
                fn bits_add(self, o: Self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $from($add($to(self.0), $to(o.0))) })
                }
                #[inline(always)]
                fn shl_mantissa(self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $from($shl::<$mant>($to(self.0))) })
                }
                #[inline(always)]
                fn shr_mantissa(self) -> Self {
                    // SAFETY: `self` proves the instruction set (module doc)
                    $v(unsafe { $from($shr::<$mant>($to(self.0))) })
                }
            }
        };
    }
    bits!(
        F32x4,
        __m128i,
        _mm_castps_si128,
        _mm_castsi128_ps,
        _mm_max_ps,
        _mm_and_si128,
        _mm_or_si128,
        _mm_add_epi32,
        _mm_slli_epi32,
        _mm_srli_epi32,
        23
    );
    bits!(
        F64x2,
        __m128i,
        _mm_castpd_si128,
        _mm_castsi128_pd,
        _mm_max_pd,
        _mm_and_si128,
        _mm_or_si128,
        _mm_add_epi64,
        _mm_slli_epi64,
        _mm_srli_epi64,
        52
    );
    bits!(
        F32x8,
        __m256i,
        _mm256_castps_si256,
        _mm256_castsi256_ps,
        _mm256_max_ps,
        _mm256_and_si256,
        _mm256_or_si256,
        _mm256_add_epi32,
        _mm256_slli_epi32,
        _mm256_srli_epi32,
        23
    );
    bits!(
        F64x4,
        __m256i,
        _mm256_castpd_si256,
        _mm256_castsi256_pd,
        _mm256_max_pd,
        _mm256_and_si256,
        _mm256_or_si256,
        _mm256_add_epi64,
        _mm256_slli_epi64,
        _mm256_srli_epi64,
        52
    );
    bits!(
        F32x16,
        __m512i,
        _mm512_castps_si512,
        _mm512_castsi512_ps,
        _mm512_max_ps,
        _mm512_and_si512,
        _mm512_or_si512,
        _mm512_add_epi32,
        _mm512_slli_epi32,
        _mm512_srli_epi32,
        23
    );
    bits!(
        F64x8,
        __m512i,
        _mm512_castpd_si512,
        _mm512_castsi512_pd,
        _mm512_max_pd,
        _mm512_and_si512,
        _mm512_or_si512,
        _mm512_add_epi64,
        _mm512_slli_epi64,
        _mm512_srli_epi64,
        52
    );

    impl LaneSum for F32x16 {
        #[inline(always)]
        fn sum_f64(self) -> f64 {
            // SAFETY: `self` proves the instruction set (module doc)
            unsafe {
                let lo = _mm512_cvtps_pd(_mm512_castps512_ps256(self.0));
                let hi = _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(
                    _mm512_castps_pd(self.0),
                )));
                _mm512_reduce_add_pd(_mm512_add_pd(lo, hi))
            }
        }
    }
    impl LaneSum for F64x8 {
        #[inline(always)]
        fn sum_f64(self) -> f64 {
            // SAFETY: `self` proves the instruction set (module doc)
            unsafe { _mm512_reduce_add_pd(self.0) }
        }
    }

    /// [`Split3`] of one AVX-512 type: two two-source permutes per channel, their index vectors built at
    /// compile time from [`super::split3_index`] (`$i` the lane-sized integer of the type).
    macro_rules! split3 {
        ($v:ident, $i:ty, $w:expr, $permute:ident) => {
            impl Split3 for $v {
                #[inline(always)]
                fn split3(v: [Self; 3]) -> [Self; 3] {
                    const INDEX: [[__m512i; 2]; 3] = {
                        let mut m = [[[0 as $i; $w]; 2]; 3];
                        let mut c = 0;
                        while c < 3 {
                            let mut i = 0;
                            while i < $w {
                                m[c][0][i] = super::split3_index($w, c, i, false) as $i;
                                m[c][1][i] = super::split3_index($w, c, i, true) as $i;
                                i += 1;
                            }
                            c += 1;
                        }
                        // SAFETY: [$i; $w] and __m512i are both 64 plain bytes
                        unsafe { core::mem::transmute::<[[[$i; $w]; 2]; 3], [[__m512i; 2]; 3]>(m) }
                    };
                    // (no closure: it would be compiled without the caller's target features)
                    let mut out = v;
                    let mut c = 0;
                    while c < 3 {
                        // SAFETY: `self` proves the instruction set (module doc)
                        let t = unsafe { $permute(v[0].0, INDEX[c][0], v[1].0) };
                        // SAFETY: `self` proves the instruction set (module doc)
                        out[c] = $v(unsafe { $permute(t, INDEX[c][1], v[2].0) });
                        c += 1;
                    }
                    out
                }
            }
        };
    }
    split3!(F32x16, i32, 16, _mm512_permutex2var_ps);
    split3!(F64x8, i64, 8, _mm512_permutex2var_pd);
}
