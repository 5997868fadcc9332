//! Exact arithmetic for the generator: rationals, polynomials with rational coefficients, and sums of square
//! roots of rationals (surds) times a power of √π, rounded to `f64`/`f32` only at the last step.

use num_bigint::{BigInt, BigUint, Sign};
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::ops::{Add, Mul, Neg, Sub};

/// A rational number.
pub type Q = BigRational;

/// `n` as a rational.
pub fn q(n: i64) -> Q {
    Q::from_integer(BigInt::from(n))
}

/// `n / d` as a rational.
pub fn qq(n: i64, d: i64) -> Q {
    Q::new(BigInt::from(n), BigInt::from(d))
}

/// `n!` as a rational.
pub fn factorial(n: u32) -> Q {
    (1..=n as i64).fold(q(1), |acc, k| acc * q(k))
}

/// A polynomial in one variable with rational coefficients, lowest degree first.
#[derive(Clone, Debug, PartialEq)]
pub struct Poly(pub Vec<Q>);

impl Poly {
    /// The constant polynomial `c`.
    pub fn constant(c: Q) -> Poly {
        Poly(vec![c]).trim()
    }

    /// `a t + b`.
    pub fn linear(a: Q, b: Q) -> Poly {
        Poly(vec![b, a]).trim()
    }

    fn trim(mut self) -> Poly {
        while self.0.last().is_some_and(Zero::is_zero) {
            self.0.pop();
        }
        self
    }

    /// `t^n`
    pub fn monomial(n: usize) -> Poly {
        let mut c = vec![q(0); n + 1];
        c[n] = q(1);
        Poly(c)
    }

    /// Multiplies every coefficient by `c`.
    pub fn scale(&self, c: &Q) -> Poly {
        Poly(self.0.iter().map(|a| a * c).collect()).trim()
    }

    /// `self^n`.
    pub fn pow(&self, n: u32) -> Poly {
        (0..n).fold(Poly::constant(q(1)), |acc, _| &acc * self)
    }

    /// `self(inner(t))`.
    pub fn compose(&self, inner: &Poly) -> Poly {
        let mut out = Poly::constant(q(0));
        for c in self.0.iter().rev() {
            out = &(&out * inner) + &Poly::constant(c.clone());
        }
        out
    }

    /// `∫_0^1 self(t) dt`.
    pub fn integral_01(&self) -> Q {
        self.0
            .iter()
            .enumerate()
            .fold(q(0), |acc, (k, c)| acc + c / q(k as i64 + 1))
    }

    /// `∫_{-1}^{1} self(t) dt`.
    pub fn integral_pm1(&self) -> Q {
        self.0
            .iter()
            .enumerate()
            .filter(|(k, _)| k % 2 == 0)
            .fold(q(0), |acc, (k, c)| acc + c * qq(2, k as i64 + 1))
    }

    /// Evaluates at a rational point.
    pub fn eval(&self, t: &Q) -> Q {
        self.0.iter().rev().fold(q(0), |acc, c| acc * t + c)
    }
}

impl Add for &Poly {
    type Output = Poly;
    fn add(self, rhs: &Poly) -> Poly {
        let n = self.0.len().max(rhs.0.len());
        let get = |p: &Poly, k: usize| p.0.get(k).cloned().unwrap_or_else(|| q(0));
        Poly((0..n).map(|k| get(self, k) + get(rhs, k)).collect()).trim()
    }
}

impl Mul for &Poly {
    type Output = Poly;
    fn mul(self, rhs: &Poly) -> Poly {
        if self.0.is_empty() || rhs.0.is_empty() {
            return Poly(vec![]);
        }
        let mut c = vec![q(0); self.0.len() + rhs.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            for (j, b) in rhs.0.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly(c).trim()
    }
}

/// `Σ c_i √r_i · π^(pi_half / 2)`: an exact real number of the kind the bases need (normalization constants are
/// square roots of rationals over √π; the generalized H basis adds a second square root in its argument map).
#[derive(Clone, Debug, PartialEq)]
pub struct Surd {
    /// `(c_i, r_i)` with `r_i` a positive integer free of small square factors, sorted by `r_i`, no zero `c_i`.
    pub terms: Vec<(Q, BigInt)>,
    /// The power of √π that multiplies the sum.
    pub pi_half: i32,
}

/// Splits `n > 0` into `(s, r)` with `n = s² r`, removing square factors of primes below 2000 (enough to make
/// equal radicands compare equal for the quantities that occur here; a leftover square factor is harmless).
fn split_square(n: &BigInt) -> (BigInt, BigInt) {
    let mut s = BigInt::one();
    let mut r = n.clone();
    for p in 2u32..2000 {
        let p2 = BigInt::from(p * p);
        while (&r % &p2).is_zero() {
            r /= &p2;
            s *= p;
        }
    }
    let root = r.sqrt();
    if &root * &root == r {
        s *= root;
        r = BigInt::one();
    }
    (s, r)
}

impl Surd {
    /// The rational `c`.
    pub fn rational(c: Q) -> Surd {
        Surd::sqrt_times(c, &q(1))
    }

    /// Zero.
    pub fn zero() -> Surd {
        Surd {
            terms: vec![],
            pi_half: 0,
        }
    }

    /// `c √r` for rationals `c` and `r >= 0`.
    pub fn sqrt_times(c: Q, r: &Q) -> Surd {
        assert!(!r.is_negative(), "square root of a negative rational");
        if c.is_zero() || r.is_zero() {
            return Surd::zero();
        }
        // √(p/q) = √(p q) / q
        let pq = r.numer() * r.denom();
        let (s, rad) = split_square(&pq);
        let coeff = c * Q::new(s, r.denom().clone());
        Surd {
            terms: vec![(coeff, rad)],
            pi_half: 0,
        }
    }

    /// `√r`.
    pub fn sqrt(r: &Q) -> Surd {
        Surd::sqrt_times(q(1), r)
    }

    /// Multiplies by `π^(k/2)`.
    pub fn times_sqrt_pi_pow(mut self, k: i32) -> Surd {
        self.pi_half += k;
        self
    }

    /// Whether the number is exactly zero.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// The number as a rational, if it is one (no root, no π).
    pub fn as_rational(&self) -> Option<Q> {
        match self.terms.as_slice() {
            [] => Some(q(0)),
            [(c, r)] if r.is_one() && self.pi_half == 0 => Some(c.clone()),
            _ => None,
        }
    }

    fn normalize(mut self) -> Surd {
        self.terms.sort_by(|a, b| a.1.cmp(&b.1));
        let mut out: Vec<(Q, BigInt)> = Vec::new();
        for (c, r) in self.terms {
            match out.last_mut() {
                Some((c0, r0)) if *r0 == r => *c0 += c,
                _ => out.push((c, r)),
            }
        }
        out.retain(|(c, _)| !c.is_zero());
        let pi_half = if out.is_empty() { 0 } else { self.pi_half };
        Surd {
            terms: out,
            pi_half,
        }
    }

    /// The value rounded to `bits` significant bits (53 for `f64`, 24 for `f32`), round-half-to-even, as an `f64`.
    pub fn round(&self, bits: u32) -> f64 {
        const PREC: u64 = 320;
        if self.is_zero() {
            return 0.0;
        }
        let mut sum = BigInt::zero();
        for (c, r) in &self.terms {
            let root = (r << (2 * PREC)).sqrt(); // √r · 2^PREC
            sum += (c.numer() * root).div_floor(c.denom());
        }
        // π^(pi_half/2)
        let pi = pi_fixed(PREC);
        let sqrt_pi = (&pi << PREC).sqrt();
        let mut k = self.pi_half;
        while k > 0 {
            sum = (sum * &sqrt_pi) >> PREC;
            k -= 1;
        }
        while k < 0 {
            sum = (sum << PREC) / &sqrt_pi;
            k += 1;
        }
        fixed_to_float(&sum, PREC, bits)
    }
}

/// π · 2^prec (floor), from 120 decimal digits.
fn pi_fixed(prec: u64) -> BigInt {
    const PI: &str = "314159265358979323846264338327950288419716939937510582097494459230781640628620899862803482534211706798214808651328230664709384";
    let digits: BigInt = PI.parse().expect("digits");
    let ten = BigInt::from(10u32).pow((PI.len() - 1) as u32);
    (digits << prec) / ten
}

/// Rounds `v / 2^prec` to `bits` significant bits, half to even.
fn fixed_to_float(v: &BigInt, prec: u64, bits: u32) -> f64 {
    let negative = v.sign() == Sign::Minus;
    let mag: BigUint = v.magnitude().clone();
    let len = mag.bits();
    assert!(
        len > u64::from(bits),
        "constant too small for the fixed-point precision"
    );
    let shift = len - u64::from(bits);
    let mut mant = &mag >> shift;
    let rem = &mag - (&mant << shift);
    let half = BigUint::one() << (shift - 1);
    if rem > half || (rem == half && mant.is_odd()) {
        mant += 1u32;
    }
    let m = mant.to_f64().expect("mantissa fits");
    let value = m * 2f64.powi((shift as i64 - prec as i64) as i32);
    if negative { -value } else { value }
}

impl Add for &Surd {
    type Output = Surd;
    fn add(self, rhs: &Surd) -> Surd {
        if self.is_zero() {
            return rhs.clone();
        }
        if rhs.is_zero() {
            return self.clone();
        }
        assert_eq!(
            self.pi_half, rhs.pi_half,
            "adding numbers with different powers of π"
        );
        let mut terms = self.terms.clone();
        terms.extend(rhs.terms.iter().cloned());
        Surd {
            terms,
            pi_half: self.pi_half,
        }
        .normalize()
    }
}

impl Neg for &Surd {
    type Output = Surd;
    fn neg(self) -> Surd {
        Surd {
            terms: self.terms.iter().map(|(c, r)| (-c, r.clone())).collect(),
            pi_half: self.pi_half,
        }
    }
}

impl Sub for &Surd {
    type Output = Surd;
    fn sub(self, rhs: &Surd) -> Surd {
        self + &(-rhs)
    }
}

impl Mul for &Surd {
    type Output = Surd;
    fn mul(self, rhs: &Surd) -> Surd {
        let mut terms = Vec::new();
        for (c1, r1) in &self.terms {
            for (c2, r2) in &rhs.terms {
                let (s, r) = split_square(&(r1 * r2));
                terms.push((c1 * c2 * Q::from_integer(s), r));
            }
        }
        Surd {
            terms,
            pi_half: self.pi_half + rhs.pi_half,
        }
        .normalize()
    }
}

impl Mul<&Q> for &Surd {
    type Output = Surd;
    fn mul(self, rhs: &Q) -> Surd {
        self * &Surd::rational(rhs.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_matches_std() {
        for (n, d) in [(1, 3), (2, 7), (-5, 11), (123_456_789, 1000), (1, 1 << 40)] {
            let x = Surd::rational(qq(n, d));
            assert_eq!(x.round(53), n as f64 / d as f64, "{n}/{d}");
            assert_eq!(x.round(24) as f32, n as f32 / d as f32, "{n}/{d} f32");
        }
        for r in [2, 3, 5, 15, 1_000_003] {
            assert_eq!(Surd::sqrt(&q(r)).round(53), (r as f64).sqrt());
            assert_eq!(Surd::sqrt(&q(r)).round(24) as f32, (r as f32).sqrt());
        }
        let inv_sqrt_pi = Surd::rational(q(1)).times_sqrt_pi_pow(-1).round(53);
        assert_eq!(inv_sqrt_pi, core::f64::consts::FRAC_2_SQRT_PI / 2.0);
        assert_eq!(
            Surd::rational(q(1)).times_sqrt_pi_pow(2).round(53),
            core::f64::consts::PI
        );
    }

    #[test]
    fn surds_combine() {
        let s2 = Surd::sqrt(&q(8)); // 2√2
        assert_eq!(s2.terms, vec![(q(2), BigInt::from(2))]);
        let prod = &s2 * &Surd::sqrt(&qq(1, 2)); // 2√2 · √(1/2) = 2
        assert_eq!(prod.as_rational(), Some(q(2)));
        let zero = &s2 - &Surd::sqrt(&q(8));
        assert!(zero.is_zero());
    }

    #[test]
    fn polynomial_integrals() {
        let p = Poly::linear(q(3), q(-2)); // 3t - 2
        assert_eq!((&p * &p).integral_01(), q(1));
        assert_eq!(Poly::monomial(2).integral_pm1(), qq(2, 3));
        assert_eq!(p.compose(&Poly::linear(q(2), q(-1))).eval(&q(1)), q(1));
    }
}
