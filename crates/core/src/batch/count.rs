//! A one-lane type that counts the operations done on it: run through a kernel's generic body once, it gives
//! the operation counts of the floor in the `mixture_eval` bench (exact for the code as written, since every
//! vector operation of the body is one [`Lanes`]/[`LaneBits`] method call).

#![allow(
    clippy::suspicious_arithmetic_impl,
    reason = "each operator also counts itself"
)]

use super::lanes::{Free, LaneBits, Lanes};
use core::cell::Cell;
use core::ops::{Add, Div, Mul, Neg, Sub};

/// Vector operations of a kernel body, per lane vector (loads, stores and broadcasts of constants excluded).
#[doc(hidden)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    /// Fused multiply-adds (`mul_add`, `neg_mul_add`; a multiplication and an addition at SSE2).
    pub fma: u32,
    /// Multiplications.
    pub mul: u32,
    /// Additions and subtractions.
    pub add: u32,
    /// Divisions and square roots.
    pub div: u32,
    /// Everything else: comparisons, selects, maxima, bit operations, negations.
    pub other: u32,
}

thread_local! {
    static COUNT: Cell<OpCount> = const { Cell::new(OpCount { fma: 0, mul: 0, add: 0, div: 0, other: 0 }) };
}

fn bump(f: fn(&mut OpCount)) {
    COUNT.with(|c| {
        let mut v = c.get();
        f(&mut v);
        c.set(v);
    });
}

/// The operations counted on this thread while `f` runs.
pub(crate) fn counted(f: impl FnOnce()) -> OpCount {
    COUNT.with(|c| c.set(OpCount::default()));
    f();
    COUNT.with(Cell::get)
}

/// One lane that counts (see the module doc); the arithmetic is the portable one.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Counted<T>(pub(crate) T);

macro_rules! counted {
    ($t:ty, $mant:expr) => {
        impl Add for Counted<$t> {
            type Output = Self;
            fn add(self, o: Self) -> Self {
                bump(|c| c.add += 1);
                Counted(self.0 + o.0)
            }
        }
        impl Sub for Counted<$t> {
            type Output = Self;
            fn sub(self, o: Self) -> Self {
                bump(|c| c.add += 1);
                Counted(self.0 - o.0)
            }
        }
        impl Mul for Counted<$t> {
            type Output = Self;
            fn mul(self, o: Self) -> Self {
                bump(|c| c.mul += 1);
                Counted(self.0 * o.0)
            }
        }
        impl Div for Counted<$t> {
            type Output = Self;
            fn div(self, o: Self) -> Self {
                bump(|c| c.div += 1);
                Counted(self.0 / o.0)
            }
        }
        impl Neg for Counted<$t> {
            type Output = Self;
            fn neg(self) -> Self {
                bump(|c| c.other += 1);
                Counted(-self.0)
            }
        }
        impl Lanes for Counted<$t> {
            type Elem = $t;
            type Mask = bool;
            type Token = Free;
            const W: usize = 1;
            fn splat(_: Free, v: $t) -> Self {
                Counted(v)
            }
            fn load(_: Free, s: &[$t]) -> Self {
                Counted(s[0])
            }
            fn token(self) -> Free {
                Free
            }
            fn store(self, s: &mut [$t]) {
                s[0] = self.0;
            }
            fn mul_add(self, b: Self, c: Self) -> Self {
                bump(|c| c.fma += 1);
                Counted(self.0 * b.0 + c.0)
            }
            fn neg_mul_add(self, b: Self, c: Self) -> Self {
                bump(|c| c.fma += 1);
                Counted(c.0 - self.0 * b.0)
            }
            fn sqrt(self) -> Self {
                bump(|c| c.div += 1);
                Counted(self.0.sqrt())
            }
            fn gt(self, o: Self) -> bool {
                bump(|c| c.other += 1);
                self.0 > o.0
            }
            fn select(m: bool, a: Self, b: Self) -> Self {
                bump(|c| c.other += 1);
                if m { a } else { b }
            }
        }
        impl LaneBits for Counted<$t> {
            fn max(self, o: Self) -> Self {
                bump(|c| c.other += 1);
                if self.0 > o.0 { self } else { o }
            }
            fn bits_and(self, o: Self) -> Self {
                bump(|c| c.other += 1);
                Counted(<$t>::from_bits(self.0.to_bits() & o.0.to_bits()))
            }
            fn bits_or(self, o: Self) -> Self {
                bump(|c| c.other += 1);
                Counted(<$t>::from_bits(self.0.to_bits() | o.0.to_bits()))
            }
            fn bits_add(self, o: Self) -> Self {
                bump(|c| c.other += 1);
                Counted(<$t>::from_bits(
                    self.0.to_bits().wrapping_add(o.0.to_bits()),
                ))
            }
            fn shl_mantissa(self) -> Self {
                bump(|c| c.other += 1);
                Counted(<$t>::from_bits(self.0.to_bits() << $mant))
            }
            fn shr_mantissa(self) -> Self {
                bump(|c| c.other += 1);
                Counted(<$t>::from_bits(self.0.to_bits() >> $mant))
            }
        }
    };
}
counted!(f32, 23);
counted!(f64, 52);
