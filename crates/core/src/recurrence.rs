//! Runtime evaluation of every basis family at any degree by normalized three-term recurrences.
//!
//! This is the general-degree evaluator (the generated code covers low degrees only) and an independent second
//! implementation for tests. [`Recurrence::new`] precomputes every coefficient table (the only allocation);
//! [`Recurrence::eval`] then writes all functions of a direction in the family's index order (`docs/BASES.md`).
//!
//! # Method
//!
//! No angle is ever computed: `sin θ = hypot(x, y)`, `1 - z = (x² + y²) / (1 + z)` on the hemisphere, and
//! `cos(aφ)`, `sin(aφ)` come from rotating the unit complex number `(x + i y) / sin θ` `a` times (`φ = 0` where
//! `sin θ = 0`). Every polar factor is evaluated by a *normalized* recurrence whose values stay of order one:
//!
//! * `sh`, `hsh`, `hbasis`, `h4`, `h6`: the fully normalized associated Legendre functions (Holmes-Featherstone
//!   style), `P̄_m^m = -√((2m+1)/(2m)) u P̄_{m-1}^{m-1}` and `P̄_l^m = a_lm t P̄_{l-1}^m - b_lm P̄_{l-2}^m` with
//!   `a_lm = √((4l²-1)/(l²-m²))`, `b_lm = √(((l-1)²-m²)(2l+1)/((2l-3)(l²-m²)))`; `t = z, u = sin θ` (`sh`),
//!   `t = 2z - 1, u = 2√(z(1-z))` (`hsh`), `t = (1+s)z - s, u = √((1-t)(1+t))` with `1 - t = (1+s)(1-z)` (`hbasis`,
//!   one recurrence per function).
//! * `zernike`: `√(l+1) R_l^a(ρ) = (-1)^k √2 (1-x)^{a/2} p̂_k^{(a,0)}(x)`, `x = 2z - 1`, `k = (l-a)/2`, with `p̂` the
//!   orthonormal Jacobi polynomials (checked against the explicit sum of `docs/BASES.md`).
//! * `makhotkin`, `makhotkin-orthogonal`: `(4z(1-z))^{a/2} p̂_n^{(a,a+1)}(2z-1)`, `n = l - a`, which is proportional to
//!   `(z(1-z))^{a/2} J_l^a(z)` with a positive factor; for the orthogonal variant the constant is exact
//!   (`O = T √z · 2 (4z(1-z))^{a/2} p̂_n / √(∫T²dφ)`), for the plain one it comes from Gauss-Legendre quadrature.
//! * `makhotkin-modified`: `J_l^a(z) / J_l^a(1)` by DLMF 18.9.2 divided through by `P_n^{(a,a+1)}(1)` (bounded by
//!   `n + 1` on `[0, 1]`), normalized by Gauss-Legendre quadrature.
//!
//! Where the argument `t` is within 0.5 of ±1, the recurrences run in Reinsch's ratio-and-difference form around
//! `t = ±1`: `y_k = ρ_k y_{k-1} + d_k`, `d_k = g_k d_{k-1} + c_k δ y_{k-1}` with `δ = t ∓ 1` taken from `x² + y²`
//! (or from `z` near the horizon) instead of the rounded `t`, and `ρ_k`, `g_k` the ratios of the solution at
//! `t = ±1` computed in double-double. Near the poles the values are then consistent with `u` (the polynomials
//! have slopes ~l² there) and at the poles they are products of correctly rounded ratios.
//!
//! The sectoral products `u^a` are carried as mantissa times `2^(256 e)` and unscaled only once the recurrence in
//! `l` has brought them back into range (Fukushima's extended-exponent idea), so nothing overflows or underflows
//! prematurely at any degree; values that are genuinely below ~`1e-300` come out as (sub)normal numbers or 0,
//! which is correct to absolute accuracy.
//!
//! # Accuracy (measured by the tests of this module; the ignored test `measure_accuracy` prints the figures)
//!
//! All coefficients are computed in double-double and rounded once (plain f64 rounding biases the recurrences).
//!
//! * `sh` at degree 1000: every value finite (values near the poles underflow to 0 for high `m`, which is
//!   correct to absolute accuracy). The addition theorem `Σ_m y_l^m(d)² = (2l+1)/(4π)`, worst relative error over
//!   all `l <= 1000`: at most 1e-14 at the poles, 1e-8 and 2e-3 rad from them, on the equator and at
//!   `z = -0.9997`; 2.3e-13 worst over 300 pseudo-random directions (about `l ε`: the rounding of the inputs `z` and
//!   `sin θ` alone, `z² + sin²θ = 1 + O(ε)`, moves the sum by that much). Degree 2000: at most 1.6e-14 at and near
//!   the poles, 2e-13 at generic directions. (Without the endpoint form the errors near the poles were 5e-11; with
//!   f64-rounded coefficients 1.5e-11 at the pole.)
//! * Orthonormal families at degree 12, by exact product quadrature, max `|Gram - I|`: `sh` 5.4e-15, `hsh` 4.0e-15,
//!   `zernike` 3.2e-15, `makhotkin-orthogonal` 3.8e-15, `h4` 6.7e-16, `h6` 1.3e-15. Plain `makhotkin`:
//!   off-diagonal of the `cos θ`-weighted Gram 5.6e-16, unit norms to 4.0e-15; `makhotkin-modified` unit norms to
//!   2.4e-15.
//! * Per-order (fixed `|m|`) Gram matrices at degree 100 / 300: `sh` 8.5e-15 / 2.4e-14, `hsh` 1.3e-14 / 2.9e-14,
//!   `zernike` 8.0e-15 / 1.6e-14, `makhotkin-orthogonal` 1.2e-14 / 2.8e-14. Unit norms of `makhotkin` 3.6e-14 /
//!   3.4e-14 and `makhotkin-modified` 3.9e-14 / 3.7e-14 (normalized with one rule, checked with another).
//! * Degree ranges tested: against the explicit definitions of `docs/BASES.md` to degree 12 for every family (to
//!   10 for the Makhotkin shapes), `hbasis` special cases (`a = 0` is `hsh`, `a = l` is `√2 sh`) to 15; `sh` to
//!   degree 2000; finiteness at degree 500 (`hsh`, `zernike`, `makhotkin-orthogonal`) and 60 (`hbasis`, whose
//!   evaluation is `O(L³)`); Makhotkin normalizations to degree 300 (construction also runs at 1000).
//!
//! Cost (release build): `sh` degree 1000 construction 0.1 s, evaluation 2.7 ms (10⁶ values). Construction is
//! `O(L²)` except for `makhotkin` and `makhotkin-modified` (`O(L³)`, `L + 2` evaluations for the quadrature: 4 s at
//! degree 1000, milliseconds at degree 100).
//!
//! # Example
//!
//! ```
//! use sfr_core::Family;
//! use sfr_core::recurrence::Recurrence;
//! let r = Recurrence::new(Family::Sh, 1);
//! let mut out = vec![0.0; r.len()];
//! let d = [0.6, 0.0, 0.8];
//! r.eval(d, &mut out);
//! // y_1^1 = -sqrt(3 / (4π)) x, index l² + l + m = 3.
//! let c = (3.0 / (4.0 * std::f64::consts::PI)).sqrt();
//! assert!((out[3] + c * 0.6).abs() < 1e-15);
//! ```

use crate::Family;
use crate::quadrature::gauss_legendre_unit;
use std::f64::consts::{PI, SQRT_2};

/// `2^256`: one step of the extended exponent.
const BIG: f64 = f64::from_bits((1023 + 256) << 52);
/// `2^-256`.
const SMALL: f64 = f64::from_bits((1023 - 256) << 52);

/// `v · 2^(256 e)`, for sectoral products that would underflow.
#[derive(Clone, Copy, Debug)]
struct Scaled {
    v: f64,
    e: i32,
}

impl Scaled {
    const ONE: Scaled = Scaled { v: 1.0, e: 0 };

    /// Multiplies by `f`, shifting the exponent when the mantissa gets small.
    #[inline]
    fn mul(self, f: f64) -> Scaled {
        let mut v = self.v * f;
        let mut e = self.e;
        if v != 0.0 && v.abs() < SMALL {
            v *= BIG;
            e -= 1;
        }
        Scaled { v, e }
    }
}

/// `v · 2^(256 e)` as a plain number (0 when it underflows).
#[inline]
fn unscale(mut v: f64, mut e: i32) -> f64 {
    while e < 0 && v != 0.0 {
        v *= SMALL;
        e += 1;
    }
    v
}

/// The argument `t` of a recurrence as `base + delta` with `base` in {-1, 0, 1}: near `t = ±1` the recurrence
/// uses `delta = ∓(1 ∓ t)` (known to full relative accuracy) instead of the rounded `t`, so that the values stay
/// consistent with `u = √((1-t)(1+t))` (the polynomials have slopes ~l² there).
#[derive(Clone, Copy, Debug)]
struct Arg {
    base: f64,
    delta: f64,
}

impl Arg {
    /// From `1 - t` and `1 + t`, each to full relative accuracy.
    #[inline]
    fn new(one_minus_t: f64, one_plus_t: f64) -> Arg {
        if one_minus_t < 0.5 {
            Arg {
                base: 1.0,
                delta: -one_minus_t,
            }
        } else if one_plus_t < 0.5 {
            Arg {
                base: -1.0,
                delta: one_plus_t,
            }
        } else {
            Arg {
                base: 0.0,
                delta: 0.5 * (one_plus_t - one_minus_t),
            }
        }
    }
}

/// Runs `y_0 = start`, `y_k = (c1 t + c2) y_{k-1} - c3 y_{k-2}` (`y_{-1} = 0`) with `[c1, c2, c3] = coef[k]`,
/// calling `emit(k, y_k)` for `k < count`. Values carried with a negative extended exponent are rescaled as soon
/// as they grow, and unscaled for output.
///
/// Near `t = ±1` (`t.base != 0`) the recurrence runs in Reinsch's ratio-and-difference form: with
/// `ρ_k = y_k / y_{k-1}` of the solution at `t = base` and `g_k = c3_k / ρ_{k-1}` (`ends[k]`, `[ρ, g]` for +1 then
/// for -1), `d_k = g_k d_{k-1} + c1_k δ y_{k-1}` and `y_k = ρ_k y_{k-1} + d_k`. This is the same recurrence, but the
/// small `δ` terms accumulate in `d` instead of being rounded away against `y`.
#[inline]
fn column(
    start: Scaled,
    t: Arg,
    coef: &[[f64; 3]],
    ends: &[[f64; 4]],
    count: usize,
    mut emit: impl FnMut(usize, f64),
) {
    if count == 0 {
        return;
    }
    let (mut p1, mut p0, mut e) = (start.v, 0.0, start.e);
    emit(0, unscale(p1, e));
    if t.base == 0.0 {
        for (k, c) in coef.iter().enumerate().take(count).skip(1) {
            let p2 = (c[0] * t.delta + c[1]) * p1 - c[2] * p0;
            p0 = p1;
            p1 = p2;
            if e < 0 {
                if p1.abs() > BIG {
                    p1 *= SMALL;
                    p0 *= SMALL;
                    e += 1;
                }
                emit(k, unscale(p1, e));
            } else {
                emit(k, p1);
            }
        }
    } else {
        // p1 = y_{k-1}, p0 = d_{k-1}.
        let sel = if t.base > 0.0 { 0 } else { 2 };
        for (k, (c, r)) in coef.iter().zip(ends).enumerate().take(count).skip(1) {
            p0 = r[sel + 1] * p0 + c[0] * t.delta * p1;
            p1 = r[sel] * p1 + p0;
            if e < 0 {
                if p1.abs() > BIG {
                    p1 *= SMALL;
                    p0 *= SMALL;
                    e += 1;
                }
                emit(k, unscale(p1, e));
            } else {
                emit(k, p1);
            }
        }
    }
}

/// The unit complex number `(x + i y) / sin θ` (`(1, 0)` at the poles).
#[inline]
fn azimuth(d: [f64; 3]) -> (f64, f64, f64) {
    let s = d[0].hypot(d[1]);
    if s > 0.0 {
        (s, d[0] / s, d[1] / s)
    } else {
        (0.0, 1.0, 0.0)
    }
}

/// `(c, s) * (c1, s1)`: one more step of `φ`, renormalized to modulus 1 (one Newton step for `1/|·|`), so that
/// `cos²(aφ) + sin²(aφ) - 1` stays at rounding level instead of growing like `a ε`.
#[inline]
fn rotate(c: f64, s: f64, c1: f64, s1: f64) -> (f64, f64) {
    let (c2, s2) = (c * c1 - s * s1, s * c1 + c * s1);
    let k = 1.5 - 0.5 * (c2 * c2 + s2 * s2);
    (c2 * k, s2 * k)
}

/// `(z, 1 - z)` for a hemisphere direction, both to full relative accuracy (`1 - z = sin²θ / (1 + z)`).
#[inline]
fn hemisphere_z(d: [f64; 3], sin_theta: f64) -> (f64, f64) {
    let z = d[2].clamp(0.0, 1.0);
    let omz = (sin_theta * sin_theta / (1.0 + z)).min(1.0);
    (z, omz)
}

/// A double-double number `hi + lo`, used only to compute the recurrence coefficients correctly rounded
/// (coefficients rounded in plain f64 bias the recurrences: at the pole, `sh` degree 1000 loses a factor ~15).
#[derive(Clone, Copy, Debug)]
struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    fn new(x: f64) -> Dd {
        Dd { hi: x, lo: 0.0 }
    }

    /// `a + b` exactly, for `|a| >= |b|`.
    fn quick(a: f64, b: f64) -> Dd {
        let s = a + b;
        Dd {
            hi: s,
            lo: b - (s - a),
        }
    }

    fn add(self, o: Dd) -> Dd {
        let s = self.hi + o.hi;
        let bb = s - self.hi;
        let e = (self.hi - (s - bb)) + (o.hi - bb) + self.lo + o.lo;
        Dd::quick(s, e)
    }

    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }

    fn sub(self, o: Dd) -> Dd {
        self.add(o.neg())
    }

    fn mul(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p) + (self.hi * o.lo + self.lo * o.hi);
        Dd::quick(p, e)
    }

    fn div(self, o: Dd) -> Dd {
        let q1 = self.hi / o.hi;
        let r = self.sub(o.mul(Dd::new(q1)));
        let q2 = r.hi / o.hi;
        let r = r.sub(o.mul(Dd::new(q2)));
        let q3 = r.hi / o.hi;
        Dd::quick(q1, q2).add(Dd::new(q3))
    }

    fn sqrt(self) -> Dd {
        if self.hi <= 0.0 {
            return Dd::new(0.0);
        }
        let s = self.hi.sqrt();
        let r = self.sub(Dd::new(s).mul(Dd::new(s)));
        Dd::quick(s, r.hi / (2.0 * s))
    }

    fn f64(self) -> f64 {
        self.hi + self.lo
    }
}

/// `sqrt(n / d)` correctly rounded (up to rare ties) for integers.
fn sqrt_ratio(n: usize, d: usize) -> f64 {
    Dd::new(n as f64).div(Dd::new(d as f64)).sqrt().f64()
}

/// The product of small integers (as f64) in double-double.
fn dd_prod(factors: &[f64]) -> Dd {
    factors.iter().fold(Dd::new(1.0), |p, &f| p.mul(Dd::new(f)))
}

/// Orthonormal Jacobi recurrence `x p̂_n = a_{n+1} p̂_{n+1} + b_n p̂_n + a_n p̂_{n-1}`: `b_n`.
fn jacobi_b(al: f64, be: f64, n: usize) -> Dd {
    if n == 0 {
        Dd::new(be - al).div(Dd::new(al + be + 2.0))
    } else {
        let s = 2.0 * n as f64 + al + be;
        dd_prod(&[be - al, be + al]).div(dd_prod(&[s, s + 2.0]))
    }
}

/// Orthonormal Jacobi recurrence: `a_n` (`n >= 1`; `a_0 = 0`).
fn jacobi_a(al: f64, be: f64, n: usize) -> Dd {
    if n == 0 {
        return Dd::new(0.0);
    }
    let nf = n as f64;
    let s = 2.0 * nf + al + be;
    dd_prod(&[4.0, nf, nf + al, nf + be, nf + al + be])
        .div(dd_prod(&[s, s, s + 1.0, s - 1.0]))
        .sqrt()
}

/// Runtime evaluator of one basis family up to one degree, by normalized recurrences.
///
/// See the [module documentation](self) for the method and the measured accuracy.
#[derive(Clone, Debug)]
pub struct Recurrence {
    family: Family,
    degree: u32,
    /// Sectoral factors, indexed by the azimuthal order `a` (meaning per family, see `new`).
    sect: Vec<f64>,
    /// Three-term coefficients `[c1, c2, c3]` in triangular layout `tri(a, k)`, `k` the step within column `a`.
    coef: Vec<[f64; 3]>,
    /// `[ρ, g]` at `t = +1` and at `t = -1` for the Reinsch form of each column (layout as `coef`).
    ends: Vec<[f64; 4]>,
    /// Per-function constants in layout `tri(a, n)` (Makhotkin families), or `(1 + s, 1 - s)` pairs in layout
    /// `l(l+1)/2 + a`, flattened (`hbasis`, `h4`, `h6`).
    scale: Vec<f64>,
}

impl Recurrence {
    /// Precomputes normalization and recurrence coefficients (allocation happens here only).
    ///
    /// For `h4` and `h6` the degree is ignored (it is fixed at 1 and 2). The Makhotkin and modified Makhotkin
    /// constants come from a Gauss-Legendre rule with `degree + 2` nodes, which makes this `O(degree³)` for those
    /// two families (4 s at degree 1000 in a release build); every other family is `O(degree²)`.
    pub fn new(family: Family, degree: u32) -> Recurrence {
        let degree = family.fixed_degree().unwrap_or(degree);
        let lmax = degree as usize;
        let tri_len = (lmax + 1) * (lmax + 2) / 2;
        let mut r = Recurrence {
            family,
            degree,
            sect: vec![0.0; lmax + 1],
            coef: Vec::new(),
            ends: Vec::new(),
            scale: Vec::new(),
        };
        // Coefficients in double-double; rounded into `coef`, and used unrounded for the endpoint ratios.
        let mut cdd: Vec<[Dd; 3]>;
        match family {
            Family::Sh | Family::Hsh | Family::HBasis | Family::H4 | Family::H6 => {
                // sect[m] = sqrt((2m+1)/(2m)); column m holds l = m + k.
                cdd = vec![[Dd::new(0.0); 3]; tri_len];
                for m in 0..=lmax {
                    if m > 0 {
                        r.sect[m] = sqrt_ratio(2 * m + 1, 2 * m);
                    }
                    for l in m + 1..=lmax {
                        let (lf, mf) = (l as f64, m as f64);
                        let d = dd_prod(&[lf - mf, lf + mf]);
                        let a = dd_prod(&[2.0 * lf - 1.0, 2.0 * lf + 1.0]).div(d).sqrt();
                        let b = if l == m + 1 {
                            Dd::new(0.0)
                        } else {
                            dd_prod(&[lf - 1.0 - mf, lf - 1.0 + mf, 2.0 * lf + 1.0])
                                .div(d.mul(Dd::new(2.0 * lf - 3.0)))
                                .sqrt()
                        };
                        let i = r.tri(m, l - m);
                        cdd[i] = [a, Dd::new(0.0), b];
                    }
                }
                if matches!(family, Family::HBasis | Family::H4 | Family::H6) {
                    r.scale = vec![0.0; 2 * tri_len];
                    for l in 0..=lmax {
                        for a in 0..=l {
                            // s = sqrt((l - a)/l), s_0^0 = 1; 1 - s = (a/l)/(1 + s).
                            let (s, oms) = if l == 0 {
                                (1.0, 0.0)
                            } else {
                                let s = sqrt_ratio(l - a, l);
                                (s, (a as f64 / l as f64) / (1.0 + s))
                            };
                            let i = l * (l + 1) / 2 + a;
                            r.scale[2 * i] = 1.0 + s;
                            r.scale[2 * i + 1] = oms;
                        }
                    }
                }
            }
            Family::Zernike => {
                // S_k = sqrt(l + 1) R_l^a, l = a + 2k: S_0 = sqrt(a + 1) ρ^a (sect[a] = sqrt((a+1)/a)),
                // S_k = ((-x + b_{k-1}) S_{k-1} - a_{k-1} S_{k-2}) / a_k with the (a, 0) Jacobi coefficients.
                cdd = vec![[Dd::new(0.0); 3]; tri_len];
                for a in 0..=lmax {
                    if a > 0 {
                        r.sect[a] = sqrt_ratio(a + 1, a);
                    }
                    let af = a as f64;
                    for k in 1..=(lmax - a) / 2 {
                        let ak = jacobi_a(af, 0.0, k);
                        let i = r.tri(a, k);
                        cdd[i] = [
                            Dd::new(-1.0).div(ak),
                            jacobi_b(af, 0.0, k - 1).div(ak),
                            jacobi_a(af, 0.0, k - 1).div(ak),
                        ];
                    }
                }
            }
            Family::Makhotkin | Family::MakhotkinOrthogonal => {
                // F_n = (4z(1-z))^{a/2} p̂_n^{(a,a+1)}(x): F_0^{(0)} = 1/sqrt(2), sect[a] = sqrt((2a+1)/(2a)).
                cdd = vec![[Dd::new(0.0); 3]; tri_len];
                for a in 0..=lmax {
                    if a > 0 {
                        r.sect[a] = sqrt_ratio(2 * a + 1, 2 * a);
                    }
                    let (al, be) = (a as f64, a as f64 + 1.0);
                    for n in 1..=lmax - a {
                        let an = jacobi_a(al, be, n);
                        let i = r.tri(a, n);
                        cdd[i] = [
                            Dd::new(1.0).div(an),
                            jacobi_b(al, be, n - 1).neg().div(an),
                            jacobi_a(al, be, n - 1).div(an),
                        ];
                    }
                }
                if family == Family::MakhotkinOrthogonal {
                    // ∫_0^1 z F_n² dz = 1/4 exactly, so O = T · 2 √z F_n / sqrt(∫ T² dφ).
                    r.scale = (0..=lmax)
                        .flat_map(|a| {
                            let c = 2.0 / if a == 0 { 2.0 * PI } else { PI }.sqrt();
                            std::iter::repeat_n(c, lmax - a + 1)
                        })
                        .collect();
                }
            }
            Family::MakhotkinModified => {
                // r_n = P_n(x) / P_n(1), (α, β) = (a, a + 1), from DLMF 18.9.2 divided through by P_{n+1}(1).
                cdd = vec![[Dd::new(0.0); 3]; tri_len];
                for a in 0..=lmax {
                    let (al, be) = (a as f64, a as f64 + 1.0);
                    let c = al + be;
                    for n1 in 1..=lmax - a {
                        let n = (n1 - 1) as f64; // the step computes P_{n+1} from P_n, P_{n-1}
                        let s = 2.0 * n + c;
                        // A_n P_n(1)/P_{n+1}(1), B_n P_n(1)/P_{n+1}(1), C_n P_{n-1}(1)/P_{n+1}(1), with
                        // P_n(1)/P_{n+1}(1) = (n+1)/(n+α+1); the (n+1) factors cancel.
                        let den = dd_prod(&[2.0, n + c + 1.0, n + al + 1.0]);
                        let e1 = dd_prod(&[s + 1.0, s + 2.0]).div(den);
                        let e2 =
                            dd_prod(&[(al - be) * (al + be), s + 1.0]).div(den.mul(Dd::new(s)));
                        let e3 = if n1 == 1 {
                            Dd::new(0.0)
                        } else {
                            dd_prod(&[n + be, s + 2.0, n]).div(dd_prod(&[
                                n + c + 1.0,
                                s,
                                n + al + 1.0,
                            ]))
                        };
                        let i = r.tri(a, n1);
                        cdd[i] = [e1, e2, e3];
                    }
                }
            }
        }
        r.coef = cdd
            .iter()
            .map(|c| [c[0].f64(), c[1].f64(), c[2].f64()])
            .collect();
        r.ends = r.endpoint_ratios(&cdd);
        if matches!(family, Family::Makhotkin | Family::MakhotkinModified) {
            r.normalize_by_quadrature();
        }
        r
    }

    /// Number of recurrence steps (functions) in column `a`.
    fn column_len(&self, a: usize) -> usize {
        let lmax = self.degree as usize;
        if self.family == Family::Zernike {
            (lmax - a) / 2 + 1
        } else {
            lmax - a + 1
        }
    }

    /// The `[ρ, g]` tables of the Reinsch form at `t = +1` and `t = -1`, in double-double from the unrounded
    /// coefficients (so that at `t = ±1` the values are products of correctly rounded ratios):
    /// `ρ_1 = c1 b + c2`, `g_1 = 0`; `g_k = c3 / ρ_{k-1}`, `ρ_k = c1 b + c2 - g_k`. No `ρ` vanishes for these
    /// families (their polynomials do not vanish at ±1).
    fn endpoint_ratios(&self, cdd: &[[Dd; 3]]) -> Vec<[f64; 4]> {
        let mut ends = vec![[0.0; 4]; cdd.len()];
        for a in 0..=self.degree as usize {
            for (sel, b) in [(0, 1.0), (2, -1.0)] {
                let mut rho_prev = Dd::new(0.0);
                for k in 1..self.column_len(a) {
                    let i = self.tri(a, k);
                    let c = cdd[i];
                    let lin = c[0].mul(Dd::new(b)).add(c[1]);
                    let (rho, g) = if k == 1 {
                        (lin, Dd::new(0.0))
                    } else {
                        let g = c[2].div(rho_prev);
                        (lin.sub(g), g)
                    };
                    debug_assert!(rho.hi != 0.0 && rho.hi.is_finite(), "ρ vanishes: {a} {k}");
                    ends[i][sel] = rho.f64();
                    ends[i][sel + 1] = g.f64();
                    rho_prev = rho;
                }
            }
        }
        ends
    }

    /// The family evaluated.
    pub fn family(&self) -> Family {
        self.family
    }

    /// The degree evaluated (for `h4` and `h6`, their fixed degree).
    pub fn degree(&self) -> u32 {
        self.degree
    }

    /// The number of functions [`eval`](Self::eval) writes: `self.family().len(self.degree())`.
    pub fn len(&self) -> usize {
        self.family.len(self.degree)
    }

    /// Always `false`: every family has at least one function.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Position of `(a, k)` in the triangular tables (`k <= degree - a`).
    #[inline]
    fn tri(&self, a: usize, k: usize) -> usize {
        let n = self.degree as usize + 1;
        a * n - a * (a.saturating_sub(1)) / 2 + k
    }

    /// Evaluates every function of the family at the unit direction `d`, writing `out[..self.len()]` in the
    /// family's index order (`docs/BASES.md`).
    ///
    /// `d` must be a unit vector in the family's domain (hemispherical families: `z >= 0`; the caller validates;
    /// `z` is clamped to `[0, 1]` for them). Does not allocate.
    ///
    /// # Panics
    ///
    /// If `out.len() < self.len()`.
    pub fn eval(&self, d: [f64; 3], out: &mut [f64]) {
        let len = self.len();
        assert!(
            out.len() >= len,
            "Recurrence::eval: output has {} slots, {} needs {len}",
            out.len(),
            self.family
        );
        let out = &mut out[..len];
        match self.family {
            Family::Sh => {
                let (s, c1, s1) = azimuth(d);
                let z = d[2].clamp(-1.0, 1.0);
                // 1 ∓ z from sin²θ / (1 ± z) on the side where that is accurate.
                let (omz, opz) = if z >= 0.0 {
                    (s * s / (1.0 + z), 1.0 + z)
                } else {
                    (1.0 - z, s * s / (1.0 - z))
                };
                self.eval_legendre(Arg::new(omz, opz), s, 1.0 / (4.0 * PI).sqrt(), c1, s1, out);
            }
            Family::Hsh => {
                let (s, c1, s1) = azimuth(d);
                let (z, omz) = hemisphere_z(d, s);
                self.eval_legendre(
                    Arg::new(2.0 * omz, 2.0 * z),
                    2.0 * (z * omz).sqrt(),
                    1.0 / (2.0 * PI).sqrt(),
                    c1,
                    s1,
                    out,
                );
            }
            Family::HBasis | Family::H4 => self.eval_hbasis(d, out),
            Family::H6 => {
                let (s, c1, s1) = azimuth(d);
                let (z, omz) = hemisphere_z(d, s);
                // hbasis l <= 1 in its own order, then (2,-2) = √2 v sin 2φ and (2,2) = √2 v cos 2φ.
                for l in 0..=1 {
                    for a in 0..=l {
                        Self::put_sh_order(
                            out,
                            l * l + l,
                            a,
                            self.hbasis_value(l, a, z, omz),
                            c1,
                            s1,
                        );
                    }
                }
                let v = SQRT_2 * self.hbasis_value(2, 2, z, omz);
                let (c2, s2) = rotate(c1, s1, c1, s1);
                out[4] = v * s2;
                out[5] = v * c2;
            }
            Family::Zernike => self.eval_zernike(d, out),
            Family::Makhotkin | Family::MakhotkinOrthogonal | Family::MakhotkinModified => {
                self.eval_makhotkin(d, out);
            }
        }
    }

    /// Writes `v` for `(l, ±a)` in the `sh` order: `√2 v cos(aφ)` at `+a`, `√2 v sin(aφ)` at `-a`, `v` for `a = 0`.
    #[inline]
    fn put_sh_order(out: &mut [f64], center: usize, a: usize, v: f64, c: f64, s: f64) {
        if a == 0 {
            out[center] = v;
        } else {
            out[center + a] = SQRT_2 * v * c;
            out[center - a] = SQRT_2 * v * s;
        }
    }

    /// `sh` and `hsh`: normalized associated Legendre functions at `t` (`u = √(1 - t²)`) with `P̄_0^0 = start`.
    fn eval_legendre(&self, t: Arg, u: f64, start: f64, c1: f64, s1: f64, out: &mut [f64]) {
        let lmax = self.degree as usize;
        let mut sect = Scaled { v: start, e: 0 };
        let (mut c, mut s) = (1.0, 0.0);
        for m in 0..=lmax {
            if m > 0 {
                sect = sect.mul(-self.sect[m] * u);
                (c, s) = rotate(c, s, c1, s1);
            }
            let (fc, fs) = (SQRT_2 * c, SQRT_2 * s);
            let base = self.tri(m, 0);
            let coef = &self.coef[base..base + lmax - m + 1];
            column(sect, t, coef, &self.ends[base..], lmax - m + 1, |k, v| {
                let l = m + k;
                let center = l * l + l;
                if m == 0 {
                    out[center] = v;
                } else {
                    out[center + m] = fc * v;
                    out[center - m] = fs * v;
                }
            });
        }
    }

    /// `hbasis`: the `hsh`-normalized `P̄_l^a` at the function's own argument `t = (1 + s) z - s` (without `√2`).
    fn hbasis_value(&self, l: usize, a: usize, z: f64, omz: f64) -> f64 {
        let i = l * (l + 1) / 2 + a;
        let (ops, oms) = (self.scale[2 * i], self.scale[2 * i + 1]);
        let omt = ops * omz; // 1 - t
        let opt = ops * z + oms; // 1 + t
        let t = Arg::new(omt, opt);
        let u = (omt * opt).max(0.0).sqrt();
        let mut sect = Scaled {
            v: 1.0 / (2.0 * PI).sqrt(),
            e: 0,
        };
        for m in 1..=a {
            sect = sect.mul(-self.sect[m] * u);
        }
        let base = self.tri(a, 0);
        let mut value = 0.0;
        column(
            sect,
            t,
            &self.coef[base..],
            &self.ends[base..],
            l - a + 1,
            |k, v| {
                if k == l - a {
                    value = v;
                }
            },
        );
        value
    }

    /// `hbasis` and `h4` (the same functions in the same order).
    fn eval_hbasis(&self, d: [f64; 3], out: &mut [f64]) {
        let (s, c1, s1) = azimuth(d);
        let (z, omz) = hemisphere_z(d, s);
        let lmax = self.degree as usize;
        let (mut c, mut sn) = (1.0, 0.0);
        for a in 0..=lmax {
            if a > 0 {
                (c, sn) = rotate(c, sn, c1, s1);
            }
            for l in a..=lmax {
                let v = self.hbasis_value(l, a, z, omz);
                Self::put_sh_order(out, l * l + l, a, v, c, sn);
            }
        }
    }

    /// `zernike`: `Z = √((2 - δ)/(2π)) T_m(φ) √(l+1) R_l^a(ρ)`.
    fn eval_zernike(&self, d: [f64; 3], out: &mut [f64]) {
        let (s, c1, s1) = azimuth(d);
        let (z, omz) = hemisphere_z(d, s);
        let x = Arg::new(2.0 * omz, 2.0 * z);
        let rho = omz.sqrt();
        let lmax = self.degree as usize;
        let mut sect = Scaled::ONE;
        let (mut c, mut sn) = (1.0, 0.0);
        for a in 0..=lmax {
            if a > 0 {
                sect = sect.mul(self.sect[a] * rho);
                (c, sn) = rotate(c, sn, c1, s1);
            }
            let norm = if a == 0 {
                1.0 / (2.0 * PI).sqrt()
            } else {
                1.0 / PI.sqrt()
            };
            let (fc, fs) = (norm * c, norm * sn);
            let base = self.tri(a, 0);
            column(
                sect,
                x,
                &self.coef[base..],
                &self.ends[base..],
                (lmax - a) / 2 + 1,
                |k, v| {
                    let l = a + 2 * k;
                    let first = l * (l + 1) / 2;
                    if a == 0 {
                        out[first + l / 2] = norm * v;
                    } else {
                        out[first + (l + a) / 2] = fc * v;
                        out[first + (l - a) / 2] = fs * v;
                    }
                },
            );
        }
    }

    /// The three Makhotkin families: `cos(aφ)` at `m = -a`, `sin(aφ)` at `m = +a`.
    fn eval_makhotkin(&self, d: [f64; 3], out: &mut [f64]) {
        let (s, c1, s1) = azimuth(d);
        let (z, omz) = hemisphere_z(d, s);
        let x = Arg::new(2.0 * omz, 2.0 * z);
        let lmax = self.degree as usize;
        let modified = self.family == Family::MakhotkinModified;
        let (mut sect, u, radial) = match self.family {
            Family::MakhotkinModified => (Scaled::ONE, 1.0, 1.0),
            Family::MakhotkinOrthogonal => (
                Scaled {
                    v: 1.0 / SQRT_2,
                    e: 0,
                },
                2.0 * (z * omz).sqrt(),
                z.sqrt(),
            ),
            _ => (
                Scaled {
                    v: 1.0 / SQRT_2,
                    e: 0,
                },
                2.0 * (z * omz).sqrt(),
                1.0,
            ),
        };
        let (mut c, mut sn) = (1.0, 0.0);
        for a in 0..=lmax {
            if a > 0 {
                if !modified {
                    sect = sect.mul(self.sect[a] * u);
                }
                (c, sn) = rotate(c, sn, c1, s1);
            }
            let (fc, fs) = (radial * c, radial * sn);
            let base = self.tri(a, 0);
            let scale = &self.scale[base..];
            column(
                sect,
                x,
                &self.coef[base..],
                &self.ends[base..],
                lmax - a + 1,
                |n, v| {
                    let l = a + n;
                    let center = l * l + l;
                    let v = scale[n] * v;
                    if a == 0 {
                        out[center] = radial * v;
                    } else {
                        out[center - a] = fc * v;
                        out[center + a] = fs * v;
                    }
                },
            );
        }
    }

    /// Sets `scale[tri(a, n)] = 1 / sqrt(∫T² dφ ∫_0^1 f² dz)` for the unscaled radial factors `f` by Gauss-Legendre
    /// quadrature with `degree + 2` nodes (exact: `f²` is a polynomial of degree `<= 2 degree`).
    fn normalize_by_quadrature(&mut self) {
        let lmax = self.degree as usize;
        let n = (lmax + 1) * (lmax + 1);
        self.scale = vec![1.0; (lmax + 1) * (lmax + 2) / 2];
        let mut sums = vec![0.0; self.scale.len()];
        let mut buf = vec![0.0; n];
        let (zs, ws) = gauss_legendre_unit(lmax + 2);
        for (&z, &w) in zs.iter().zip(&ws) {
            // φ = 0: the cos(aφ) slot (m = -a) holds the radial factor itself.
            let omz = 1.0 - z;
            let d = [(omz * (1.0 + z)).sqrt(), 0.0, z];
            self.eval(d, &mut buf);
            for a in 0..=lmax {
                for l in a..=lmax {
                    let f = buf[l * l + l - a];
                    let i = self.tri(a, l - a);
                    sums[i] += w * f * f;
                }
            }
        }
        for a in 0..=lmax {
            let azimuthal = if a == 0 { 2.0 * PI } else { PI };
            for l in a..=lmax {
                let i = self.tri(a, l - a);
                self.scale[i] = 1.0 / (azimuthal * sums[i]).sqrt();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadrature::{SphereQuadrature, gauss_legendre, gauss_legendre_unit};

    fn unit(v: [f64; 3]) -> [f64; 3] {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / n, v[1] / n, v[2] / n]
    }

    /// A few hemisphere directions, including the pole, the horizon and near-pole points.
    fn hemisphere_dirs() -> Vec<[f64; 3]> {
        vec![
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            unit([0.3, -0.4, 0.5]),
            unit([-0.7, 0.2, 0.1]),
            unit([1e-9, 2e-9, 1.0]),
            unit([0.1, 0.9, 0.95]),
            unit([-0.5, -0.5, 0.02]),
        ]
    }

    /// Naive associated Legendre with the Condon-Shortley phase (the seed's recurrence), small l only;
    /// `u = √(1 - t²)` is passed in so that it keeps its accuracy near `t = ±1`.
    fn plm(l: usize, m: usize, t: f64, u: f64) -> f64 {
        let mut pmm = 1.0;
        for k in 1..=m {
            pmm *= -((2 * k - 1) as f64) * u;
        }
        if l == m {
            return pmm;
        }
        let mut p1 = (2 * m + 1) as f64 * t * pmm;
        let mut p0 = pmm;
        for ll in m + 2..=l {
            let p2 = ((2 * ll - 1) as f64 * t * p1 - (ll + m - 1) as f64 * p0) / (ll - m) as f64;
            p0 = p1;
            p1 = p2;
        }
        p1
    }

    fn factorial(n: usize) -> f64 {
        (1..=n).map(|k| k as f64).product()
    }

    /// `√((2l+1)(l-a)! / (area (l+a)!))`.
    fn k_norm(l: usize, a: usize, area: f64) -> f64 {
        ((2 * l + 1) as f64 * factorial(l - a) / (area * factorial(l + a))).sqrt()
    }

    /// `(θ, φ)` by `atan2`, the independent route the recurrences avoid.
    fn polar(d: [f64; 3]) -> (f64, f64) {
        (d[0].hypot(d[1]).atan2(d[2]), d[1].atan2(d[0]))
    }

    /// `T_m(φ)` of sh/hsh/hbasis/zernike.
    fn t_sh(m: i32, phi: f64) -> f64 {
        let a = m.unsigned_abs() as f64;
        match m.signum() {
            1 => (a * phi).cos(),
            -1 => (a * phi).sin(),
            _ => 1.0,
        }
    }

    /// `T_m(φ)` of the Makhotkin families.
    fn t_mak(m: i32, phi: f64) -> f64 {
        let a = m.unsigned_abs() as f64;
        if m <= 0 {
            (a * phi).cos()
        } else {
            (a * phi).sin()
        }
    }

    /// Reference values straight from the definitions in `docs/BASES.md` (angles, factorials, explicit sums).
    fn reference(family: Family, l: usize, m: i32, d: [f64; 3]) -> f64 {
        let (theta, phi) = polar(d);
        let z = d[2].clamp(-1.0, 1.0);
        let omz = 2.0 * (0.5 * theta).sin().powi(2);
        let a = m.unsigned_abs() as usize;
        let dm = if m == 0 { 1.0 } else { 2.0f64.sqrt() };
        match family {
            Family::Sh => dm * k_norm(l, a, 4.0 * PI) * t_sh(m, phi) * plm(l, a, z, theta.sin()),
            Family::Hsh => {
                let u = 2.0 * (z * omz).sqrt();
                dm * k_norm(l, a, 2.0 * PI) * t_sh(m, phi) * plm(l, a, 1.0 - 2.0 * omz, u)
            }
            Family::HBasis | Family::H4 | Family::H6 => {
                let s = if l == 0 {
                    1.0
                } else {
                    ((l - a) as f64 / l as f64).sqrt()
                };
                let omt = (1.0 + s) * omz;
                let u = (omt * (2.0 - omt)).max(0.0).sqrt();
                dm * k_norm(l, a, 2.0 * PI) * t_sh(m, phi) * plm(l, a, 1.0 - omt, u)
            }
            Family::Zernike => {
                let rho = omz.sqrt();
                let mut r = 0.0;
                for k in 0..=(l - a) / 2 {
                    let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                    r += sign * factorial(l - k)
                        / (factorial(k) * factorial((l + a) / 2 - k) * factorial((l - a) / 2 - k))
                        * rho.powi((l - 2 * k) as i32);
                }
                (dm * dm * (l + 1) as f64 / (2.0 * PI)).sqrt() * t_sh(m, phi) * r
            }
            _ => unreachable!(),
        }
    }

    /// `P_n^{(α,β)}(x)` by the explicit sum (DLMF 18.5.8).
    fn jacobi_sum(n: usize, al: f64, be: f64, x: f64) -> f64 {
        let binom = |top: f64, k: usize| -> f64 {
            (0..k).map(|i| (top - i as f64) / (i + 1) as f64).product()
        };
        (0..=n)
            .map(|s| {
                binom(n as f64 + al, n - s)
                    * binom(n as f64 + be, s)
                    * ((x - 1.0) / 2.0).powi(s as i32)
                    * ((x + 1.0) / 2.0).powi((n - s) as i32)
            })
            .sum()
    }

    /// The Makhotkin functions without their constant: `T (z(1-z))^{a/2} J` (times √z, or without the power).
    fn makhotkin_shape(family: Family, l: usize, m: i32, d: [f64; 3]) -> f64 {
        let (_, phi) = polar(d);
        let z = d[2].clamp(-1.0, 1.0);
        let a = m.unsigned_abs() as usize;
        let j = jacobi_sum(l - a, a as f64, a as f64 + 1.0, 2.0 * z - 1.0);
        let w = (z * (1.0 - z)).max(0.0).powf(a as f64 / 2.0);
        t_mak(m, phi)
            * j
            * match family {
                Family::Makhotkin => w,
                Family::MakhotkinOrthogonal => z.sqrt() * w,
                _ => 1.0,
            }
    }

    fn eval(r: &Recurrence, d: [f64; 3]) -> Vec<f64> {
        let mut out = vec![f64::NAN; r.len()];
        r.eval(d, &mut out);
        out
    }

    /// Max |G - I| (or of the off-diagonal part only) of the Gram matrix under `weight(d)` dω.
    fn gram_error(
        r: &Recurrence,
        q: &SphereQuadrature,
        weight: impl Fn([f64; 3]) -> f64,
        offdiag_only: bool,
    ) -> f64 {
        let n = r.len();
        let mut g = vec![0.0; n * n];
        let mut buf = vec![0.0; n];
        for (d, w) in q.dirs.iter().zip(&q.weights) {
            r.eval(*d, &mut buf);
            let w = w * weight(*d);
            for i in 0..n {
                let wi = w * buf[i];
                for j in 0..n {
                    g[i * n + j] += wi * buf[j];
                }
            }
        }
        let mut err: f64 = 0.0;
        for i in 0..n {
            for j in 0..n {
                if offdiag_only && i == j {
                    continue;
                }
                let target = if i == j { 1.0 } else { 0.0 };
                err = err.max((g[i * n + j] - target).abs());
            }
        }
        err
    }

    #[test]
    fn closed_forms() {
        let d = unit([0.3, -0.4, 0.6]);
        let [x, y, z] = d;
        let v = eval(&Recurrence::new(Family::Sh, 2), d);
        let c1 = (3.0 / (4.0 * PI)).sqrt();
        assert!((v[0] - 0.5 / PI.sqrt()).abs() < 1e-15);
        assert!((v[3] + c1 * x).abs() < 1e-15, "y_1^1");
        assert!((v[1] + c1 * y).abs() < 1e-15, "y_1^-1");
        assert!((v[2] - c1 * z).abs() < 1e-15, "y_1^0");
        let c2 = 0.25 * (15.0 / PI).sqrt();
        assert!((v[8] - c2 * (x * x - y * y)).abs() < 1e-15, "y_2^2");
        assert!((v[4] - 2.0 * c2 * x * y).abs() < 1e-15, "y_2^-2");
        assert!(
            (v[6] - 0.25 * (5.0 / PI).sqrt() * (3.0 * z * z - 1.0)).abs() < 1e-15,
            "y_2^0"
        );

        let v = eval(&Recurrence::new(Family::Hsh, 1), d);
        assert!((v[0] - 1.0 / (2.0 * PI).sqrt()).abs() < 1e-15);
        assert!(
            (v[2] - (3.0 / (2.0 * PI)).sqrt() * (2.0 * z - 1.0)).abs() < 1e-15,
            "H_1^0"
        );

        let v = eval(&Recurrence::new(Family::Makhotkin, 1), d);
        assert!((v[0] - 1.0 / (2.0 * PI).sqrt()).abs() < 1e-15, "M_0^0");
        assert!(
            (v[2] - (3.0 * z - 2.0) / (2.0 * PI).sqrt()).abs() < 1e-15,
            "M_1^0"
        );

        let v = eval(&Recurrence::new(Family::Zernike, 2), d);
        assert!((v[0] - 1.0 / (2.0 * PI).sqrt()).abs() < 1e-15, "Z_0^0");
        assert!(
            (v[4] - (3.0 / (2.0 * PI)).sqrt() * (1.0 - 2.0 * z)).abs() < 1e-15,
            "Z_2^0"
        );
        // Z_1^1 = sqrt(2/π) ρ cos φ = sqrt(2/π) x sqrt(1 - z) / sin θ.
        let sin_t = x.hypot(y);
        assert!(
            (v[2] - (2.0 / PI).sqrt() * (1.0 - z).sqrt() * x / sin_t).abs() < 1e-15,
            "Z_1^1"
        );
        assert!(
            (v[1] - (2.0 / PI).sqrt() * (1.0 - z).sqrt() * y / sin_t).abs() < 1e-15,
            "Z_1^-1"
        );

        // H4: the (1, ±1) functions are sh scaled by √2; (1, 0) is hsh.
        let v = eval(&Recurrence::new(Family::H4, 7), d);
        assert_eq!(v.len(), 4);
        assert!((v[3] + (3.0 / (2.0 * PI)).sqrt() * x).abs() < 1e-15);
        assert!((v[1] + (3.0 / (2.0 * PI)).sqrt() * y).abs() < 1e-15);
        assert!((v[2] - (3.0 / (2.0 * PI)).sqrt() * (2.0 * z - 1.0)).abs() < 1e-15);
    }

    #[test]
    fn matches_definitions_to_degree_12() {
        let mut dirs = hemisphere_dirs();
        dirs.extend([
            unit([0.2, 0.3, -0.9]),
            unit([-0.6, 0.1, -0.2]),
            [0.0, 0.0, -1.0],
        ]);
        for family in [
            Family::Sh,
            Family::Hsh,
            Family::HBasis,
            Family::H4,
            Family::H6,
            Family::Zernike,
        ] {
            let degree = family.fixed_degree().unwrap_or(12);
            let r = Recurrence::new(family, degree);
            let mut worst: f64 = 0.0;
            for &d in &dirs {
                if family != Family::Sh && d[2] < 0.0 {
                    continue;
                }
                let v = eval(&r, d);
                for (i, &vi) in v.iter().enumerate() {
                    let (l, m) = family.lm(degree, i).unwrap();
                    let want = reference(family, l as usize, m, d);
                    let err = (vi - want).abs() / want.abs().max(1.0);
                    worst = worst.max(err);
                    assert!(err < 1e-12, "{family} ({l},{m}) at {d:?}: {vi} vs {want}");
                }
            }
            assert!(worst < 1e-12, "{family}: {worst:e}");
        }
    }

    #[test]
    fn hbasis_special_cases() {
        // a = 0 is hsh; a = l is √2 sh.
        let degree = 15;
        let hb = Recurrence::new(Family::HBasis, degree);
        let hsh = Recurrence::new(Family::Hsh, degree);
        let sh = Recurrence::new(Family::Sh, degree);
        for d in hemisphere_dirs() {
            let (b, h, s) = (eval(&hb, d), eval(&hsh, d), eval(&sh, d));
            for l in 0..=degree as usize {
                let c = l * l + l;
                assert!((b[c] - h[c]).abs() < 1e-13, "l = {l}");
                if l > 0 {
                    assert!((b[c + l] - SQRT_2 * s[c + l]).abs() < 1e-13);
                    assert!((b[c - l] - SQRT_2 * s[c - l]).abs() < 1e-13);
                }
            }
        }
        // h6 is hbasis l <= 1 then (2,-2), (2,2).
        let h6 = Recurrence::new(Family::H6, 0);
        let hb2 = Recurrence::new(Family::HBasis, 2);
        for d in hemisphere_dirs() {
            let (a, b) = (eval(&h6, d), eval(&hb2, d));
            assert!(
                a[..4]
                    .iter()
                    .zip(&b[..4])
                    .all(|(a, b)| (a - b).abs() < 1e-15)
            );
            assert!((a[4] - b[4]).abs() < 1e-15 && (a[5] - b[8]).abs() < 1e-15);
        }
    }

    #[test]
    fn makhotkin_shapes_match_the_definition() {
        // Each function is a positive constant times the definition's shape.
        let degree = 10;
        let dirs: Vec<[f64; 3]> = hemisphere_dirs()
            .into_iter()
            .filter(|d| d[2] > 0.05 && d[2] < 0.99)
            .collect();
        for family in [
            Family::Makhotkin,
            Family::MakhotkinOrthogonal,
            Family::MakhotkinModified,
        ] {
            let r = Recurrence::new(family, degree);
            let values: Vec<Vec<f64>> = dirs.iter().map(|d| eval(&r, *d)).collect();
            for i in 0..r.len() {
                let (l, m) = family.lm(degree, i).unwrap();
                let shapes: Vec<f64> = dirs
                    .iter()
                    .map(|d| makhotkin_shape(family, l as usize, m, *d))
                    .collect();
                let biggest = shapes.iter().fold(0.0f64, |b, s| b.max(s.abs()));
                let mut ratio = None;
                for (shape, v) in shapes.iter().zip(&values) {
                    if shape.abs() < 1e-3 * biggest {
                        continue;
                    }
                    let q = v[i] / shape;
                    assert!(q > 0.0, "{family} ({l},{m}): constant not positive");
                    match ratio {
                        None => ratio = Some(q),
                        Some(q0) => assert!(
                            (q / q0 - 1.0).abs() < 1e-11,
                            "{family} ({l},{m}): {q} vs {q0}"
                        ),
                    }
                }
                assert!(ratio.is_some(), "{family} ({l},{m}) never checked");
            }
        }
    }

    #[test]
    fn orthonormal_families_to_degree_12() {
        for family in Family::ALL.into_iter().filter(|f| f.is_orthonormal()) {
            let degree = family.fixed_degree().unwrap_or(12);
            let r = Recurrence::new(family, degree);
            let q = match family {
                Family::Sh => {
                    SphereQuadrature::sphere(degree as usize + 2, 2 * degree as usize + 3)
                }
                _ => SphereQuadrature::hemisphere(degree as usize + 2, 2 * degree as usize + 3),
            };
            let err = gram_error(&r, &q, |_| 1.0, false);
            assert!(err < 5e-14, "{family}: max |Gram - I| = {err:e}");
        }
    }

    #[test]
    fn makhotkin_cosine_orthogonality_and_unit_norms() {
        let degree = 12;
        let q = SphereQuadrature::hemisphere(degree + 2, 2 * degree + 3);
        let plain = Recurrence::new(Family::Makhotkin, degree as u32);
        // Orthogonal under cos θ dω (off-diagonal), unit norm under dω (diagonal).
        let off = gram_error(&plain, &q, |d| d[2], true);
        assert!(
            off < 1e-13,
            "makhotkin cosine-weighted off-diagonal {off:e}"
        );
        for family in [Family::Makhotkin, Family::MakhotkinModified] {
            let r = Recurrence::new(family, degree as u32);
            let mut norms = vec![0.0; r.len()];
            let mut buf = vec![0.0; r.len()];
            for (d, w) in q.dirs.iter().zip(&q.weights) {
                r.eval(*d, &mut buf);
                for (n, v) in norms.iter_mut().zip(&buf) {
                    *n += w * v * v;
                }
            }
            let err = norms.iter().map(|n| (n - 1.0).abs()).fold(0.0, f64::max);
            assert!(err < 1e-13, "{family}: unit norm error {err:e}");
        }
        // The modified variant is not orthogonal (sanity check that the Gram test can fail).
        let modified = Recurrence::new(Family::MakhotkinModified, 3);
        assert!(
            gram_error(
                &modified,
                &SphereQuadrature::hemisphere(6, 9),
                |_| 1.0,
                false
            ) > 0.1
        );
    }

    /// Per-order Gram matrices in z at φ = 0: `∫T² dφ · Σ_q w_q f_i(z_q) f_j(z_q)` over functions of one order `a`,
    /// returning max |G - I| (or the max |diag - 1| when `diag_only`).
    fn radial_gram_error(r: &Recurrence, sphere: bool, diag_only: bool) -> f64 {
        let degree = r.degree() as usize;
        let family = r.family();
        let nq = degree + 3;
        let (zs, ws, omzs, opzs): (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) = if sphere {
            let (x, w) = gauss_legendre(nq);
            let omz = x.iter().map(|x| 1.0 - x).collect();
            let opz = x.iter().map(|x| 1.0 + x).collect();
            (x, w, omz, opz)
        } else {
            let (z, w) = gauss_legendre_unit(nq);
            let omz = z.iter().map(|z| 1.0 - z).collect();
            let opz = z.iter().map(|z| 1.0 + z).collect();
            (z, w, omz, opz)
        };
        let values: Vec<Vec<f64>> = (0..nq)
            .map(|q| eval(r, [(omzs[q] * opzs[q]).sqrt(), 0.0, zs[q]]))
            .collect();
        let mut err: f64 = 0.0;
        for a in 0..=degree {
            let members: Vec<usize> = (0..r.len())
                .filter(|&i| {
                    let (_, m) = family.lm(r.degree(), i).unwrap();
                    // The slot that holds cos(aφ): m = +a for sh/hsh/zernike, m = -a for the Makhotkin families.
                    let cos_m = if matches!(family, Family::Sh | Family::Hsh | Family::Zernike) {
                        a as i32
                    } else {
                        -(a as i32)
                    };
                    m == cos_m
                })
                .collect();
            let azimuthal = if a == 0 { 2.0 * PI } else { PI };
            for (ii, &i) in members.iter().enumerate() {
                for &j in &members[ii..] {
                    if diag_only && i != j {
                        continue;
                    }
                    let g: f64 = (0..nq)
                        .map(|q| ws[q] * values[q][i] * values[q][j])
                        .sum::<f64>()
                        * azimuthal;
                    let target = if i == j { 1.0 } else { 0.0 };
                    err = err.max((g - target).abs());
                }
            }
        }
        err
    }

    #[test]
    fn high_degree_orthonormality() {
        for family in [
            Family::Sh,
            Family::Hsh,
            Family::Zernike,
            Family::MakhotkinOrthogonal,
        ] {
            let r = Recurrence::new(family, 100);
            // The slot holding cos(aφ) at φ = 0 is the radial factor (times √2 where the definition has it).
            let err = radial_gram_error(&r, family == Family::Sh, false);
            assert!(err < 1e-13, "{family} degree 100: {err:e}");
        }
        for (family, degree) in [
            (Family::Makhotkin, 100),
            (Family::MakhotkinModified, 100),
            (Family::Makhotkin, 300),
            (Family::MakhotkinModified, 300),
        ] {
            let r = Recurrence::new(family, degree);
            let err = radial_gram_error(&r, false, true);
            assert!(
                err < 2e-12,
                "{family} degree {degree}: unit norm error {err:e}"
            );
            assert!(eval(&r, [0.0, 0.0, 1.0]).iter().all(|v| v.is_finite()));
        }
    }

    /// Deterministic, roughly uniform directions on the sphere (an LCG, then normalization).
    fn pseudo_random_dirs(n: usize) -> Vec<[f64; 3]> {
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        (0..n)
            .map(|_| {
                loop {
                    let v = [next(), next(), next()];
                    let r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                    if r2 > 1e-4 && r2 <= 1.0 {
                        break unit(v);
                    }
                }
            })
            .collect()
    }

    /// Max over l of |Σ_m y_l^m(d)² / ((2l+1)/(4π)) - 1|.
    fn addition_theorem_error(v: &[f64], degree: usize) -> f64 {
        (0..=degree)
            .map(|l| {
                let s: f64 = v[l * l..(l + 1) * (l + 1)].iter().map(|y| y * y).sum();
                (s / ((2 * l + 1) as f64 / (4.0 * PI)) - 1.0).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn sh_degree_1000() {
        let degree = 1000;
        let r = Recurrence::new(Family::Sh, degree as u32);
        // (direction, bound on the addition-theorem error); the measured values are in the module docs.
        // Exactly representable or near-pole directions: the sum is accurate to a few ulps. Generic directions:
        // the rounding of z and sin θ (z² + sin²θ = 1 + O(ε)) alone moves the sum by ~l ε.
        let mut cases = vec![
            ([0.0, 0.0, 1.0], 3e-14),
            ([0.0, 0.0, -1.0], 3e-14),
            ([1.0, 0.0, 0.0], 3e-14),
            ([0.6, 0.8, 0.0], 3e-14),
            (unit([1e-8, 0.0, 1.0]), 3e-14),
            (unit([-3e-9, 4e-9, -1.0]), 3e-14),
            (unit([1e-3, 2e-3, 1.0]), 3e-14),
            (unit([0.01, 0.02, -0.99]), 3e-14),
            (unit([0.3, -0.4, 0.5]), 5e-13),
            (unit([-0.7, 0.2, 0.1]), 5e-13),
            // Where the recurrence switches between its plain and endpoint forms (|z| = 1/2).
            ([0.75f64.sqrt(), 0.0, 0.5], 5e-13),
            ([0.0, -(0.75f64.sqrt()), -0.5], 5e-13),
        ];
        cases.extend(pseudo_random_dirs(8).into_iter().map(|d| (d, 5e-13)));
        for (d, bound) in cases {
            let v = eval(&r, d);
            assert!(v.iter().all(|y| y.is_finite()), "non-finite value at {d:?}");
            let err = addition_theorem_error(&v, degree);
            assert!(err < bound, "addition theorem at {d:?}: {err:e}");
        }
        // Underflow near the poles is to (signed) zero, never NaN: the sectoral y_1000^1000 at the pole region.
        let v = eval(&r, unit([1e-3, 0.0, 1.0]));
        assert!(v[degree * degree + 2 * degree].abs() < 1e-300);
    }

    #[test]
    fn sh_degree_2000_addition_theorem() {
        let degree = 2000;
        let r = Recurrence::new(Family::Sh, degree as u32);
        for (d, bound) in [
            (unit([0.3, -0.4, 0.5]), 1e-12),
            (unit([1e-3, 0.0, 1.0]), 5e-14),
            (unit([0.9, 0.1, -0.05]), 1e-12),
            ([0.0, 0.0, 1.0], 5e-14),
            (unit([1e-8, 0.0, -1.0]), 5e-14),
        ] {
            let v = eval(&r, d);
            assert!(v.iter().all(|y| y.is_finite()));
            let err = addition_theorem_error(&v, degree);
            assert!(err < bound, "addition theorem at {d:?}: {err:e}");
        }
    }

    #[test]
    fn hemisphere_families_are_finite_at_high_degree() {
        for (family, degree) in [
            (Family::Hsh, 500),
            (Family::Zernike, 500),
            (Family::HBasis, 60),
            (Family::MakhotkinOrthogonal, 500),
        ] {
            let r = Recurrence::new(family, degree);
            for d in hemisphere_dirs() {
                assert!(
                    eval(&r, d).iter().all(|v| v.is_finite()),
                    "{family} at {d:?}"
                );
            }
        }
    }

    #[test]
    fn sh_matches_sphrs_up_to_sign() {
        use sphrs::{Coordinates, RealSH, SHEval};
        let degree = 8;
        let r = Recurrence::new(Family::Sh, degree);
        let dirs = [
            unit([0.3, -0.4, 0.5]),
            unit([-0.7, 0.2, 0.1]),
            unit([0.1, 0.9, -0.4]),
        ];
        let mut signs = vec![0.0; r.len()];
        for d in dirs {
            let v = eval(&r, d);
            let p = Coordinates::cartesian(d[0], d[1], d[2]);
            for (i, vi) in v.iter().enumerate() {
                let (l, m) = Family::Sh.lm(degree, i).unwrap();
                let w: f64 = RealSH::Spherical.eval(l as i64, m as i64, &p);
                assert!(
                    (vi.abs() - w.abs()).abs() < 1e-13,
                    "({l},{m}): {vi} vs sphrs {w}"
                );
                if w.abs() > 1e-6 {
                    let s = (vi / w).signum();
                    if signs[i] == 0.0 {
                        signs[i] = s;
                    }
                    assert_eq!(signs[i], s, "({l},{m}): sign flips between directions");
                }
            }
        }
    }

    #[test]
    fn degree_zero_and_accessors() {
        for family in Family::ALL {
            let r = Recurrence::new(family, 0);
            assert_eq!(r.family(), family);
            assert_eq!(r.len(), family.len(r.degree()));
            assert!(!r.is_empty());
            let v = eval(&r, [0.0, 0.0, 1.0]);
            assert!(v.iter().all(|v| v.is_finite()));
            if family.fixed_degree().is_none() {
                assert_eq!(v.len(), 1);
                let want = if family == Family::Sh {
                    1.0 / (4.0 * PI).sqrt()
                } else {
                    1.0 / (2.0 * PI).sqrt()
                };
                // makhotkin-orthogonal at degree 0 is sqrt(z)/sqrt(π): at the pole 1/sqrt(π).
                let want = if family == Family::MakhotkinOrthogonal {
                    1.0 / PI.sqrt()
                } else {
                    want
                };
                assert!((v[0] - want).abs() < 1e-15, "{family}: {}", v[0]);
            }
        }
        assert_eq!(Recurrence::new(Family::H6, 9).degree(), 2);
    }

    #[test]
    #[should_panic(expected = "output has")]
    fn short_output_panics() {
        let r = Recurrence::new(Family::Sh, 3);
        let mut out = vec![0.0; 15];
        r.eval([0.0, 0.0, 1.0], &mut out);
    }

    #[test]
    fn modified_at_the_pole_takes_phi_zero() {
        let r = Recurrence::new(Family::MakhotkinModified, 3);
        let v = eval(&r, [0.0, 0.0, 1.0]);
        // sin(aφ) slots (m > 0) vanish, cos(aφ) slots (m < 0) are the radial value at z = 1.
        for l in 1..=3usize {
            for a in 1..=l {
                assert_eq!(v[l * l + l + a], 0.0);
                assert!(v[l * l + l - a] != 0.0);
            }
        }
    }

    /// Prints the accuracy figures quoted in the module documentation (run with `--ignored --nocapture`,
    /// preferably with `--release`).
    #[test]
    #[ignore = "measurement, slow in debug builds"]
    fn measure_accuracy() {
        let clock = std::time::Instant::now();
        let r = Recurrence::new(Family::Makhotkin, 1000);
        eprintln!("makhotkin degree 1000: new() {:?}", clock.elapsed());
        let mut out = vec![0.0; r.len()];
        let clock = std::time::Instant::now();
        r.eval(unit([0.3, -0.4, 0.5]), &mut out);
        eprintln!("makhotkin degree 1000: eval {:?}", clock.elapsed());
        let clock = std::time::Instant::now();
        let r = Recurrence::new(Family::Sh, 1000);
        eprintln!("sh degree 1000: new() {:?}", clock.elapsed());
        let clock = std::time::Instant::now();
        for _ in 0..10 {
            r.eval(unit([0.3, -0.4, 0.5]), &mut out);
        }
        eprintln!("sh degree 1000: eval {:?}", clock.elapsed() / 10);
        let r = Recurrence::new(Family::Sh, 1000);
        let mut worst: f64 = 0.0;
        let mut by_z = [0.0f64; 20];
        for d in pseudo_random_dirs(300) {
            let err = addition_theorem_error(&eval(&r, d), 1000);
            worst = worst.max(err);
            let bin = (((d[2] + 1.0) * 10.0) as usize).min(19);
            by_z[bin] = by_z[bin].max(err);
        }
        let bins: Vec<String> = by_z.iter().map(|e| format!("{e:.1e}")).collect();
        eprintln!("worst by z bin (-1..1 in steps of 0.1): {bins:?}");
        eprintln!("sh 1000 addition theorem, worst over 300 pseudo-random directions: {worst:e}");
        for degree in [1000usize, 2000] {
            let r = Recurrence::new(Family::Sh, degree as u32);
            for d in [
                [0.0, 0.0, 1.0],
                [1.0, 0.0, 0.0],
                unit([1e-8, 0.0, 1.0]),
                unit([1e-3, 2e-3, 1.0]),
                unit([0.3, -0.4, 0.5]),
                unit([-0.7, 0.2, 0.1]),
                unit([0.01, 0.02, -0.99]),
            ] {
                let v = eval(&r, d);
                eprintln!(
                    "sh {degree} addition theorem at {d:?}: {:e}",
                    addition_theorem_error(&v, degree)
                );
            }
        }
        for family in Family::ALL.into_iter().filter(|f| f.is_orthonormal()) {
            let degree = family.fixed_degree().unwrap_or(12);
            let r = Recurrence::new(family, degree);
            let q = match family {
                Family::Sh => {
                    SphereQuadrature::sphere(degree as usize + 2, 2 * degree as usize + 3)
                }
                _ => SphereQuadrature::hemisphere(degree as usize + 2, 2 * degree as usize + 3),
            };
            eprintln!(
                "{family} {degree}: max |Gram - I| {:e}",
                gram_error(&r, &q, |_| 1.0, false)
            );
        }
        let q = SphereQuadrature::hemisphere(14, 27);
        let r = Recurrence::new(Family::Makhotkin, 12);
        eprintln!(
            "makhotkin 12 cosine off-diagonal {:e}",
            gram_error(&r, &q, |d| d[2], true)
        );
        for degree in [12u32, 100, 300] {
            for family in [
                Family::Sh,
                Family::Hsh,
                Family::Zernike,
                Family::MakhotkinOrthogonal,
            ] {
                let r = Recurrence::new(family, degree);
                eprintln!(
                    "{family} {degree}: per-order Gram {:e}",
                    radial_gram_error(&r, family == Family::Sh, false)
                );
            }
            for family in [Family::Makhotkin, Family::MakhotkinModified] {
                let r = Recurrence::new(family, degree);
                eprintln!(
                    "{family} {degree}: unit norms {:e}",
                    radial_gram_error(&r, false, true)
                );
            }
        }
    }
}
