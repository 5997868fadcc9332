//! Rotation of expansions: exact SH rotation at any degree (Ivanic-Ruedenberg recurrences), exact rotation
//! about the pole for every family with an azimuthal index, and an approximate least-squares reprojection of a
//! hemispherical expansion under a general rotation.
//!
//! **What "rotated" means.** Rotating a function `f` by a rotation `R` gives `g(ω) = f(R⁻¹ ω)`: the value that
//! `f` had at `ω` is found at `R ω` afterwards (a lobe of `f` pointing along `d` points along `R d` in `g`).
//! [`ShRotation::apply`] maps the coefficients of `f` to those of `g`, so that composing rotations composes
//! their matrices: `D(R₁ R₂) = D(R₁) D(R₂)`.
//!
//! **SH.** Each band `l` transforms by its own orthogonal `(2l+1)×(2l+1)` block. The blocks are built by the
//! recurrences of J. Ivanic and K. Ruedenberg, "Rotation Matrices for Real Spherical Harmonics. Direct
//! Determination by Recursion", J. Phys. Chem. 100 (1996) 6342, with the corrections of J. Phys. Chem. A 102
//! (1998) 9099 (the `m < 0` case of `V`, as in google/spherical-harmonics `rotation.cc`). Their real harmonics lack
//! the Condon-Shortley phase; sfr's `sh` has it, `y_lm = (-1)^m y_lm^{Ivanic}`, so sfr's block is
//! `D[m][n] = (-1)^(m+n) D^{Ivanic}[m][n]`. The band-1 block is the rotation matrix itself in the order
//! (y, z, x). Exact to rounding: the rotated expansion evaluated at random directions agrees with the original
//! at `R⁻¹ ω` to ~1e-15 relative at degree 10 and ~1e-13 at degree 100 (tests below, `docs/RENDERING.md`).
//!
//! ```
//! use sfr_core::{Basis, Family, rotation::ShRotation};
//! use glam::{DQuat, DVec3};
//! let r = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
//! let rot = ShRotation::new(r, 4)?;
//! let basis = Basis::new(Family::Sh, 4).unwrap();
//! let f: Vec<f64> = (0..basis.len()).map(|k| (k as f64 * 0.37).sin()).collect();
//! let mut g = f.clone();
//! rot.apply(&mut g, 1)?;
//! // g(ω) = f(R⁻¹ω)
//! let w = DVec3::new(0.3, -0.5, 0.8).normalize();
//! let (mut yw, mut yr) = (vec![0.0; basis.len()], vec![0.0; basis.len()]);
//! basis.eval(w, &mut yw).unwrap();
//! basis.eval(r.inverse() * w, &mut yr).unwrap();
//! let gw: f64 = g.iter().zip(&yw).map(|(c, y)| c * y).sum();
//! let fr: f64 = f.iter().zip(&yr).map(|(c, y)| c * y).sum();
//! assert!((gw - fr).abs() < 1e-13);
//! # Ok::<(), sfr_core::rotation::RotationError>(())
//! ```

use crate::expansion::FittedBasis;
use crate::family::{Domain, Family};
use crate::quadrature::SphereQuadrature;
use core::fmt;
use glam::{DMat3, DQuat, Mat3, Quat};

/// Why a rotation could not be built or applied.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum RotationError {
    /// A component of the quaternion or matrix is NaN or infinite.
    NonFinite,
    /// The quaternion is zero (or too small to normalize).
    ZeroQuaternion,
    /// The matrix is not orthogonal: `max |RᵀR - I|` exceeds [`ShRotation::ORTHOGONALITY_TOLERANCE`].
    NotOrthogonal {
        /// The largest entry of `|RᵀR - I|`.
        deviation: f64,
    },
    /// The matrix is orthogonal with determinant -1 (a reflection, not a rotation).
    Reflection,
    /// The degree is above [`ShRotation::MAX_DEGREE`] (the blocks take `(4L³/3) · 8` bytes).
    DegreeTooHigh {
        /// The degree asked for.
        degree: u32,
        /// The highest supported degree.
        max: u32,
    },
    /// The coefficient slice is not `channels` whole expansions of a degree the rotation covers.
    CoefficientCount {
        /// Length of the slice.
        len: usize,
        /// Channels given.
        channels: usize,
        /// The rotation's degree.
        degree: u32,
    },
    /// The operation needs another family (e.g. SH rotation of a hemispherical expansion).
    WrongFamily {
        /// The family given.
        family: Family,
        /// What the operation needs.
        needs: &'static str,
    },
    /// The angle is NaN or infinite.
    NonFiniteAngle,
    /// The least-squares system of a reprojection is not positive definite (an ill-conditioned family).
    Singular {
        /// The family.
        family: Family,
        /// The degree.
        degree: u32,
    },
}

impl fmt::Display for RotationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RotationError::NonFinite => f.write_str("the rotation has a NaN or infinite component"),
            RotationError::ZeroQuaternion => f.write_str("the quaternion is zero"),
            RotationError::NotOrthogonal { deviation } => write!(
                f,
                "the matrix is not a rotation: max |RᵀR - I| = {deviation:e} (tolerance {:e})",
                ShRotation::ORTHOGONALITY_TOLERANCE
            ),
            RotationError::Reflection => {
                f.write_str("the matrix has determinant -1: a reflection, not a rotation")
            }
            RotationError::DegreeTooHigh { degree, max } => write!(
                f,
                "rotation degree {degree} is above the highest supported degree {max}"
            ),
            RotationError::CoefficientCount {
                len,
                channels,
                degree,
            } => write!(
                f,
                "{len} coefficients are not {channels} channel(s) of an SH expansion of degree <= {degree}"
            ),
            RotationError::WrongFamily { family, needs } => {
                write!(f, "'{family}' cannot be used here: {needs}")
            }
            RotationError::NonFiniteAngle => f.write_str("the angle is NaN or infinite"),
            RotationError::Singular { family, degree } => write!(
                f,
                "the least-squares system of '{family}' at degree {degree} is not positive definite"
            ),
        }
    }
}

impl std::error::Error for RotationError {}

/// Something that describes a rotation: `DQuat`, `Quat` (normalized if not unit), `DMat3` or `Mat3` (checked
/// to be orthogonal within [`ShRotation::ORTHOGONALITY_TOLERANCE`] with determinant +1, then replaced by the
/// nearest exactly orthogonal matrix through its quaternion).
pub trait RotationInput: Copy {
    /// The rotation as an orthogonal `f64` matrix.
    fn rotation_matrix(self) -> Result<DMat3, RotationError>;
}

impl RotationInput for DQuat {
    fn rotation_matrix(self) -> Result<DMat3, RotationError> {
        if !self.is_finite() {
            return Err(RotationError::NonFinite);
        }
        let n = self.length();
        if n < 1e-150 {
            return Err(RotationError::ZeroQuaternion);
        }
        Ok(DMat3::from_quat(self / n))
    }
}

impl RotationInput for Quat {
    fn rotation_matrix(self) -> Result<DMat3, RotationError> {
        self.as_dquat().rotation_matrix()
    }
}

impl RotationInput for DMat3 {
    fn rotation_matrix(self) -> Result<DMat3, RotationError> {
        if !self.is_finite() {
            return Err(RotationError::NonFinite);
        }
        let e = self.transpose() * self - DMat3::IDENTITY;
        let deviation = e.to_cols_array().iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if deviation.is_nan() || deviation > ShRotation::ORTHOGONALITY_TOLERANCE {
            return Err(RotationError::NotOrthogonal { deviation });
        }
        if self.determinant() < 0.0 {
            return Err(RotationError::Reflection);
        }
        DQuat::from_mat3(&self).rotation_matrix()
    }
}

impl RotationInput for Mat3 {
    fn rotation_matrix(self) -> Result<DMat3, RotationError> {
        self.as_dmat3().rotation_matrix()
    }
}

/// The rotation of real SH coefficients (sfr's convention: Condon-Shortley phase, index `l² + l + m`) of every
/// degree up to `degree` by one rotation: one orthogonal block per band, built once.
#[derive(Clone, Debug, PartialEq)]
pub struct ShRotation {
    degree: u32,
    matrix: DMat3,
    /// `blocks[l][(m + l)(2l + 1) + (n + l)]`, row-major.
    blocks: Vec<Vec<f64>>,
}

impl ShRotation {
    /// The highest degree [`ShRotation::new`] builds (the blocks of degree 200 take 86 MB and ~9 s to build;
    /// degree 100 ~1 s, degree 30 ~25 ms, degree 10 ~50 µs).
    pub const MAX_DEGREE: u32 = 200;
    /// How far from orthogonal (`max |RᵀR - I|`) a matrix input may be: loose enough for an `f32` matrix.
    pub const ORTHOGONALITY_TOLERANCE: f64 = 1e-5;

    /// The blocks of bands `0..=degree` for `rotation`, so that [`ShRotation::apply`] maps `f` to
    /// `g(ω) = f(R⁻¹ ω)`. Cost: `O(degree³)` time and memory.
    pub fn new(rotation: impl RotationInput, degree: u32) -> Result<ShRotation, RotationError> {
        if degree > Self::MAX_DEGREE {
            return Err(RotationError::DegreeTooHigh {
                degree,
                max: Self::MAX_DEGREE,
            });
        }
        let r = rotation.rotation_matrix()?;
        // Ivanic's convention (no Condon-Shortley phase) while recursing.
        let mut blocks: Vec<Vec<f64>> = Vec::with_capacity(degree as usize + 1);
        blocks.push(vec![1.0]);
        if degree >= 1 {
            // Band 1 in the order m = -1, 0, 1 ~ (y, z, x): D1[i][j] = R[p(i)][p(j)], p = (1, 2, 0). With
            // y_1j(ω) ∝ ω_p(j), y_1j(R⁻¹ω) = Σ_i R[p(i)][p(j)] y_1i(ω).
            let p = [1usize, 2, 0];
            let mut b1 = vec![0.0; 9];
            for i in 0..3 {
                for j in 0..3 {
                    // glam: col(c)[r] is entry (r, c)
                    b1[i * 3 + j] = r.col(p[j])[p[i]];
                }
            }
            blocks.push(b1);
        }
        for l in 2..=(degree as usize).min(F64_BANDS) {
            let next = ivanic_band(l, &blocks[1], &blocks[l - 1]);
            blocks.push(next);
        }
        if degree as usize > F64_BANDS {
            let dd = |b: &[f64]| b.iter().map(|&v| Dd::from_f64(v)).collect::<Vec<Dd>>();
            // band 1 holds the rotation's entries exactly; restart from band 1 in double-double
            let r1 = dd(&blocks[1]);
            let mut prev = r1.clone();
            for l in 2..=degree as usize {
                let next = ivanic_band(l, &r1, &prev);
                if l > F64_BANDS {
                    blocks.push(next.iter().map(|v| v.to_f64()).collect());
                }
                prev = next;
            }
        }
        // Condon-Shortley phase: D_sfr[m][n] = (-1)^(m+n) D_Ivanic[m][n].
        for (l, b) in blocks.iter_mut().enumerate() {
            let w = 2 * l + 1;
            for i in 0..w {
                for j in 0..w {
                    if (i + j) % 2 == 1 {
                        // (m + l) + (n + l) has the parity of m + n
                        b[i * w + j] = -b[i * w + j];
                    }
                }
            }
        }
        Ok(ShRotation {
            degree,
            matrix: r,
            blocks,
        })
    }

    /// The highest band.
    pub fn degree(&self) -> u32 {
        self.degree
    }

    /// The rotation matrix (exactly orthogonal to rounding).
    pub fn matrix(&self) -> DMat3 {
        self.matrix
    }

    /// Band `l`'s block, `(2l+1)²` entries row-major: `c'_{lm} = Σ_n block[(m+l)(2l+1) + (n+l)] c_{ln}`.
    /// Panics if `l > self.degree()`.
    pub fn block(&self, l: u32) -> &[f64] {
        &self.blocks[l as usize]
    }

    /// The inverse rotation (each block transposed).
    pub fn inverse(&self) -> ShRotation {
        let blocks = self
            .blocks
            .iter()
            .enumerate()
            .map(|(l, b)| {
                let w = 2 * l + 1;
                (0..w * w).map(|k| b[(k % w) * w + k / w]).collect()
            })
            .collect();
        ShRotation {
            degree: self.degree,
            matrix: self.matrix.transpose(),
            blocks,
        }
    }

    /// `self ∘ other`: the rotation `R_self · R_other` (apply `other` first), by multiplying the blocks, up to
    /// the smaller degree.
    pub fn compose(&self, other: &ShRotation) -> ShRotation {
        let degree = self.degree.min(other.degree);
        let blocks = (0..=degree as usize)
            .map(|l| {
                let w = 2 * l + 1;
                let (a, b) = (&self.blocks[l], &other.blocks[l]);
                let mut c = vec![0.0; w * w];
                for i in 0..w {
                    for k in 0..w {
                        let aik = a[i * w + k];
                        for j in 0..w {
                            c[i * w + j] += aik * b[k * w + j];
                        }
                    }
                }
                c
            })
            .collect();
        ShRotation {
            degree,
            matrix: self.matrix * other.matrix,
            blocks,
        }
    }

    /// Rotates `channels` expansions in place. `coefs` holds them one after the other (channel-major: channel
    /// `c` is `coefs[c·n..(c+1)·n]`), each of `n = (L+1)²` coefficients for some `L <= self.degree()`.
    pub fn apply(&self, coefs: &mut [f64], channels: usize) -> Result<(), RotationError> {
        let bad = || RotationError::CoefficientCount {
            len: coefs.len(),
            channels,
            degree: self.degree,
        };
        if channels == 0 || !coefs.len().is_multiple_of(channels) {
            return Err(bad());
        }
        let n = coefs.len() / channels;
        let l1 = n.isqrt();
        if l1 * l1 != n || l1 == 0 || l1 - 1 > self.degree as usize {
            return Err(bad());
        }
        let mut tmp = vec![0.0; 2 * l1 + 1];
        for c in coefs.chunks_exact_mut(n) {
            for l in 1..l1 {
                let w = 2 * l + 1;
                let band = &mut c[l * l..l * l + w];
                let b = &self.blocks[l];
                for (i, t) in tmp[..w].iter_mut().enumerate() {
                    *t = b[i * w..(i + 1) * w]
                        .iter()
                        .zip(band.iter())
                        .map(|(x, y)| x * y)
                        .sum();
                }
                band.copy_from_slice(&tmp[..w]);
            }
        }
        Ok(())
    }

    /// Rotates every channel of an SH expansion of degree `<= self.degree()`.
    pub fn apply_to(&self, fitted: &mut FittedBasis) -> Result<(), RotationError> {
        if fitted.basis.family() != Family::Sh {
            return Err(RotationError::WrongFamily {
                family: fitted.basis.family(),
                needs: "exact rotation is for 'sh'; use rotate_about_pole or reproject_rotated",
            });
        }
        for c in &mut fitted.coefficients {
            self.apply(c, 1)?;
        }
        Ok(())
    }
}

/// The arithmetic of the recurrence: `f64`, or double-double ([`Dd`]) for high bands.
trait Scalar:
    Copy
    + core::ops::Add<Output = Self>
    + core::ops::Sub<Output = Self>
    + core::ops::Mul<Output = Self>
    + core::ops::Neg<Output = Self>
{
    const ZERO: Self;
    fn from_f64(v: f64) -> Self;
    /// `sqrt(num / den)` to this type's precision.
    fn sqrt_ratio(num: i64, den: i64) -> Self;
    fn to_f64(self) -> f64;
}

impl Scalar for f64 {
    const ZERO: f64 = 0.0;
    fn from_f64(v: f64) -> f64 {
        v
    }
    fn sqrt_ratio(num: i64, den: i64) -> f64 {
        (num as f64 / den as f64).sqrt()
    }
    fn to_f64(self) -> f64 {
        self
    }
}

/// A double-double number `hi + lo` (|lo| <= ulp(hi)/2): ~106-bit significands from error-free transformations
/// (Knuth's two-sum, Dekker's split product; no FMA, so it is exact on every target).
#[derive(Clone, Copy, Debug)]
struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let bb = s - a;
        Dd {
            hi: s,
            lo: (a - (s - bb)) + (b - bb),
        }
    }
    fn split(a: f64) -> (f64, f64) {
        let t = 134_217_729.0 * a; // 2^27 + 1
        let hi = t - (t - a);
        (hi, a - hi)
    }
    fn two_prod(a: f64, b: f64) -> Dd {
        let p = a * b;
        let (ah, al) = Dd::split(a);
        let (bh, bl) = Dd::split(b);
        Dd {
            hi: p,
            lo: ((ah * bh - p) + ah * bl + al * bh) + al * bl,
        }
    }
    fn renorm(hi: f64, lo: f64) -> Dd {
        let s = hi + lo;
        Dd {
            hi: s,
            lo: lo - (s - hi),
        }
    }
    fn div(self, b: Dd) -> Dd {
        let q1 = self.hi / b.hi;
        let r = self - b * Dd::from_f64(q1);
        let q2 = r.hi / b.hi;
        let r = r - b * Dd::from_f64(q2);
        let q3 = r.hi / b.hi;
        let q = Dd::renorm(q1, q2);
        q + Dd::from_f64(q3)
    }
    fn sqrt(self) -> Dd {
        if self.hi <= 0.0 {
            return Dd::ZERO;
        }
        let s = self.hi.sqrt();
        // one Newton step in double-double: s + (x - s²) / (2s)
        let e = self - Dd::two_prod(s, s);
        Dd::two_sum(s, e.hi / (2.0 * s)) + Dd::from_f64(0.0)
    }
}

impl core::ops::Add for Dd {
    type Output = Dd;
    fn add(self, b: Dd) -> Dd {
        let s = Dd::two_sum(self.hi, b.hi);
        let t = Dd::two_sum(self.lo, b.lo);
        let s = Dd::renorm(s.hi, s.lo + t.hi);
        Dd::renorm(s.hi, s.lo + t.lo)
    }
}

impl core::ops::Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl core::ops::Sub for Dd {
    type Output = Dd;
    fn sub(self, b: Dd) -> Dd {
        self + (-b)
    }
}

impl core::ops::Mul for Dd {
    type Output = Dd;
    fn mul(self, b: Dd) -> Dd {
        let p = Dd::two_prod(self.hi, b.hi);
        Dd::renorm(p.hi, p.lo + (self.hi * b.lo + self.lo * b.hi))
    }
}

impl Scalar for Dd {
    const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };
    fn from_f64(v: f64) -> Dd {
        Dd { hi: v, lo: 0.0 }
    }
    fn sqrt_ratio(num: i64, den: i64) -> Dd {
        // num, den < 2^53: exact as f64
        Dd::from_f64(num as f64)
            .div(Dd::from_f64(den as f64))
            .sqrt()
    }
    fn to_f64(self) -> f64 {
        self.hi + self.lo
    }
}

/// Bands above this are built in double-double: the Ivanic-Ruedenberg recurrence amplifies rounding by ~1.23
/// per band (in `f64`, `max |DᵀD - I|` is 4e-15 at l = 20, 9e-14 at 40, 4e-12 at 60, 3e-10 at 80, 2e-8 at 100),
/// so bands up to here stay within ~1e-14 in `f64` and higher ones start from 1e-32.
const F64_BANDS: usize = 24;

/// Entry `(i, j)` of a band block in Ivanic's centred indexing (`-l..=l`).
#[inline]
fn centred<T: Copy>(b: &[T], l: usize, i: i64, j: i64) -> T {
    let w = 2 * l + 1;
    let l = l as i64;
    b[(i + l) as usize * w + (j + l) as usize]
}

/// Band `l >= 2` from band 1 and band `l - 1` (Ivanic-Ruedenberg 1996, Table 2, with the 1998 erratum).
fn ivanic_band<T: Scalar>(l: usize, r1: &[T], prev: &[T]) -> Vec<T> {
    let li = l as i64;
    let lp = l - 1;
    // P(i, a, b) of Ivanic-Ruedenberg (a in -(l-1)..=l-1)
    let p = |i: i64, a: i64, b: i64| -> T {
        if b == li {
            centred(r1, 1, i, 1) * centred(prev, lp, a, li - 1)
                - centred(r1, 1, i, -1) * centred(prev, lp, a, -li + 1)
        } else if b == -li {
            centred(r1, 1, i, 1) * centred(prev, lp, a, -li + 1)
                + centred(r1, 1, i, -1) * centred(prev, lp, a, li - 1)
        } else {
            centred(r1, 1, i, 0) * centred(prev, lp, a, b)
        }
    };
    let w = 2 * l + 1;
    let mut out = vec![T::ZERO; w * w];
    for m in -li..=li {
        let am = m.abs();
        for n in -li..=li {
            let denom = if n.abs() == li {
                2 * li * (2 * li - 1)
            } else {
                (li + n) * (li - n)
            };
            let mut value = T::ZERO;
            // u = sqrt((l+m)(l-m)/denom)
            if (li + m) * (li - m) != 0 {
                value = value + T::sqrt_ratio((li + m) * (li - m), denom) * p(0, m, n);
            }
            // v = ½ sqrt((1+δ_m0)(l+|m|-1)(l+|m|)/denom)(1 - 2δ_m0): for m = 0, -sqrt((l-1)l/(2 denom))
            let v_num = (li + am - 1) * (li + am);
            let vv = if m == 0 {
                -(T::sqrt_ratio(v_num, 2 * denom) * (p(1, 1, n) + p(-1, -1, n)))
            } else {
                let half = T::sqrt_ratio(v_num, 4 * denom);
                let t = if m > 0 {
                    if m == 1 {
                        p(1, 0, n) * T::sqrt_ratio(2, 1)
                    } else {
                        p(1, m - 1, n) - p(-1, -m + 1, n)
                    }
                } else if m == -1 {
                    // the 1998 erratum: P(1, m+1)(1 - δ_{m,-1}) + P(-1, -m-1) sqrt(1 + δ_{m,-1})
                    p(-1, 0, n) * T::sqrt_ratio(2, 1)
                } else {
                    p(1, m + 1, n) + p(-1, -m - 1, n)
                };
                half * t
            };
            value = value + vv;
            // w = -½ sqrt((l-|m|-1)(l-|m|)/denom)(1 - δ_m0)
            let w_num = (li - am - 1) * (li - am);
            if m != 0 && w_num != 0 {
                let ww = if m > 0 {
                    p(1, m + 1, n) + p(-1, -m - 1, n)
                } else {
                    p(1, m - 1, n) - p(-1, -m + 1, n)
                };
                value = value - T::sqrt_ratio(w_num, 4 * denom) * ww;
            }
            out[(m + li) as usize * w + (n + li) as usize] = value;
        }
    }
    out
}

/// Whether the family's azimuthal factor is cos(|m|φ) for `m > 0` (`sh`, `hsh`, `hbasis`, `h4`, `h6`,
/// `zernike`) rather than for `m < 0` (the three Makhotkin families, `docs/BASES.md`).
fn cos_at_positive_m(family: Family) -> bool {
    !matches!(
        family,
        Family::Makhotkin | Family::MakhotkinOrthogonal | Family::MakhotkinModified
    )
}

/// Rotates one channel of an expansion of `family` at `degree` about the pole (z axis) by `angle` radians,
/// exactly: `g(θ, φ) = f(θ, φ - angle)`, the same sense as [`ShRotation`] of `DQuat::from_rotation_z(angle)`.
/// Each pair `(l, |m|)`, `(l, -|m|)` mixes as `c' = c cos(|m|α) - s sin(|m|α)`, `s' = c sin(|m|α) + s cos(|m|α)`
/// with `c` the coefficient of the cos(|m|φ) function and `s` that of sin(|m|φ) (for the Makhotkin families
/// the cos function is the one with `m < 0`). `coefs.len()` must be `family.len(degree)`.
///
/// `makhotkin-modified` is discontinuous at the pole (sfr evaluates it there with φ = 0), so the rotated
/// expansion equals `f(θ, φ - α)` everywhere except at that single point.
///
/// ```
/// use sfr_core::{Family, rotation::rotate_about_pole};
/// // makhotkin: (1, -1) is cos φ, (1, 1) is sin φ; a quarter turn maps cos φ to cos(φ - π/2) = sin φ
/// let mut c = [0.0, 1.0, 0.0, 0.0];
/// rotate_about_pole(Family::Makhotkin, 1, std::f64::consts::FRAC_PI_2, &mut c)?;
/// assert!(c[1].abs() < 1e-15 && (c[3] - 1.0).abs() < 1e-15);
/// # Ok::<(), sfr_core::rotation::RotationError>(())
/// ```
pub fn rotate_about_pole(
    family: Family,
    degree: u32,
    angle: f64,
    coefs: &mut [f64],
) -> Result<(), RotationError> {
    if !angle.is_finite() {
        return Err(RotationError::NonFiniteAngle);
    }
    if coefs.len() != family.len(degree) {
        return Err(RotationError::CoefficientCount {
            len: coefs.len(),
            channels: 1,
            degree,
        });
    }
    let positive_cos = cos_at_positive_m(family);
    for k in 0..coefs.len() {
        let Some((l, m)) = family.lm(degree, k) else {
            continue;
        };
        if m <= 0 {
            continue;
        }
        let Some(k_neg) = family.index_of(degree, l, -m) else {
            continue;
        };
        let (kc, ks) = if positive_cos { (k, k_neg) } else { (k_neg, k) };
        let (s, c) = (f64::from(m) * angle).sin_cos();
        let (a, b) = (coefs[kc], coefs[ks]);
        coefs[kc] = a * c - b * s;
        coefs[ks] = a * s + b * c;
    }
    Ok(())
}

impl FittedBasis {
    /// Rotates every channel about the pole by `angle` radians ([`rotate_about_pole`]); exact for every family.
    pub fn rotate_about_pole(&mut self, angle: f64) -> Result<(), RotationError> {
        let (family, degree) = (self.basis.family(), self.basis.degree());
        for c in &mut self.coefficients {
            rotate_about_pole(family, degree, angle, c)?;
        }
        Ok(())
    }
}

/// The result of [`reproject_rotated`]: the least-squares expansion of the rotated function and how far it is
/// from it.
#[derive(Clone, Debug)]
pub struct Reprojection {
    /// The rotated expansion (same basis and records as the input).
    pub fitted: FittedBasis,
    /// Per channel, the solid-angle RMS over the upper hemisphere of `g - ĝ` (`g` the rotated function as
    /// defined in [`reproject_rotated`], `ĝ` the new expansion), measured on the reprojection's quadrature.
    pub rms_residual: Vec<f64>,
    /// Per channel, `rms_residual` divided by the RMS of `g` (0 when `g` is zero).
    pub relative_residual: Vec<f64>,
}

/// The quadrature of [`reproject_rotated`] at `degree`: Gauss-Legendre in z with `48 + 4L` nodes times
/// `2 (48 + 4L)` azimuths.
fn reprojection_quadrature(degree: u32) -> SphereQuadrature {
    let n = 48 + 4 * degree as usize;
    SphereQuadrature::hemisphere(n, 2 * n)
}

/// Rotates a hemispherical expansion by a general rotation, **approximately**: the rotated function
/// `g(ω) = f(R⁻¹ω)` where `R⁻¹ω` lies in the upper hemisphere (`z >= 0`) and **`g(ω) = 0` where it does not**
/// (the part of `f` that rotates below the horizon is dropped; what rotates in from below is taken as zero)
/// is projected by weighted least squares onto the same basis over the upper hemisphere (the normal equations
/// with the Gram matrix of a Gauss-Legendre × uniform product rule of `48 + 4L` by `2(48 + 4L)` nodes, solved by
/// Cholesky). `g` is discontinuous where `R⁻¹ω` crosses the horizon, so the result is not exact: the residual
/// is reported per channel ([`Reprojection`], also [`reprojection_residual`]). A rotation about the z axis
/// reproduces [`rotate_about_pole`] to ~1e-13. For `sh` use [`ShRotation`] (exact); this function accepts SH
/// too (then nothing rotates out and the result is exact to quadrature accuracy).
pub fn reproject_rotated(
    fitted: &FittedBasis,
    rotation: impl RotationInput,
) -> Result<Reprojection, RotationError> {
    let r = rotation.rotation_matrix()?;
    let basis = &fitted.basis;
    let (family, degree) = (basis.family(), basis.degree());
    let q = if family.domain() == Domain::Sphere {
        let n = degree as usize + 2;
        SphereQuadrature::sphere(n, 2 * n)
    } else {
        reprojection_quadrature(degree)
    };
    let n = basis.len();
    let ch = fitted.coefficients.len();
    let mut gram = vec![0.0; n * n];
    let mut rhs = vec![0.0; n * ch];
    let mut vals = vec![0.0; n];
    let mut src = vec![0.0; n];
    let mut g = vec![0.0; ch];
    let rinv = r.transpose();
    for (d, &w) in q.dirs.iter().zip(&q.weights) {
        basis.eval_unit(*d, &mut vals);
        rotated_value(fitted, rinv, *d, &mut src, &mut g);
        for i in 0..n {
            let wi = w * vals[i];
            for j in 0..=i {
                gram[i * n + j] += wi * vals[j];
            }
            for (c, gc) in g.iter().enumerate() {
                rhs[c * n + i] += wi * gc;
            }
        }
    }
    cholesky_solve(&mut gram, &mut rhs, n, ch).ok_or(RotationError::Singular { family, degree })?;
    let mut out = fitted.clone();
    for (c, row) in out.coefficients.iter_mut().enumerate() {
        row.copy_from_slice(&rhs[c * n..(c + 1) * n]);
    }
    let (rms_residual, relative_residual) = residual_on(&q, fitted, r, &out);
    Ok(Reprojection {
        fitted: out,
        rms_residual,
        relative_residual,
    })
}

/// `g(ω) = f(R⁻¹ω)` per channel, 0 where `R⁻¹ω` is outside `f`'s domain.
fn rotated_value(
    fitted: &FittedBasis,
    rinv: DMat3,
    d: [f64; 3],
    scratch: &mut [f64],
    out: &mut [f64],
) {
    let s = (rinv * glam::DVec3::from_array(d)).to_array();
    if fitted.basis.domain().contains(s) {
        let s = fitted.basis.domain().clamp(s);
        fitted.eval_unit(s, scratch, out);
    } else {
        out.fill(0.0);
    }
}

/// (RMS of g - candidate, that divided by RMS of g) per channel on quadrature `q`.
fn residual_on(
    q: &SphereQuadrature,
    original: &FittedBasis,
    r: DMat3,
    candidate: &FittedBasis,
) -> (Vec<f64>, Vec<f64>) {
    let ch = original.coefficients.len();
    let n = original.basis.len();
    let (mut s1, mut s2) = (vec![0.0; n], vec![0.0; candidate.basis.len()]);
    let (mut g, mut h) = (vec![0.0; ch], vec![0.0; ch]);
    let (mut err, mut norm) = (vec![0.0; ch], vec![0.0; ch]);
    let rinv = r.transpose();
    let mut area = 0.0;
    for (d, &w) in q.dirs.iter().zip(&q.weights) {
        rotated_value(original, rinv, *d, &mut s1, &mut g);
        candidate.eval_unit(*d, &mut s2, &mut h);
        for c in 0..ch {
            err[c] += w * (g[c] - h[c]) * (g[c] - h[c]);
            norm[c] += w * g[c] * g[c];
        }
        area += w;
    }
    let rms: Vec<f64> = err.iter().map(|e| (e / area).sqrt()).collect();
    let rel = rms
        .iter()
        .zip(&norm)
        .map(|(e, n)| {
            let n = (n / area).sqrt();
            if n > 0.0 { e / n } else { 0.0 }
        })
        .collect();
    (rms, rel)
}

/// The residual of a candidate for the rotation of `original` by `rotation` (as [`reproject_rotated`] defines
/// the rotated function), measured on an independent, finer product rule (`n_z` Gauss-Legendre nodes in z
/// times `2 n_z` azimuths offset by half a step): per channel (RMS of `g - candidate`, relative RMS).
pub fn reprojection_residual(
    original: &FittedBasis,
    rotation: impl RotationInput,
    candidate: &FittedBasis,
    n_z: usize,
) -> Result<(Vec<f64>, Vec<f64>), RotationError> {
    let r = rotation.rotation_matrix()?;
    let mut q = if original.basis.domain() == Domain::Sphere {
        SphereQuadrature::sphere(n_z, 2 * n_z)
    } else {
        SphereQuadrature::hemisphere(n_z, 2 * n_z)
    };
    // offset the azimuths by half a step so that no node coincides with the reprojection's
    let half = core::f64::consts::PI / (2 * n_z) as f64;
    let (s, c) = half.sin_cos();
    for d in &mut q.dirs {
        *d = [d[0] * c - d[1] * s, d[0] * s + d[1] * c, d[2]];
    }
    Ok(residual_on(&q, original, r, candidate))
}

/// Solves `G X = B` in place (`G` n×n symmetric positive definite, lower triangle filled; `B` holds `ch` right
/// sides, each contiguous). `None` if `G` is not positive definite.
fn cholesky_solve(g: &mut [f64], b: &mut [f64], n: usize, ch: usize) -> Option<()> {
    for j in 0..n {
        let mut d = g[j * n + j];
        for k in 0..j {
            d -= g[j * n + k] * g[j * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let d = d.sqrt();
        g[j * n + j] = d;
        for i in j + 1..n {
            let mut s = g[i * n + j];
            for k in 0..j {
                s -= g[i * n + k] * g[j * n + k];
            }
            g[i * n + j] = s / d;
        }
    }
    for c in 0..ch {
        let x = &mut b[c * n..(c + 1) * n];
        for i in 0..n {
            let mut s = x[i];
            for k in 0..i {
                s -= g[i * n + k] * x[k];
            }
            x[i] = s / g[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= g[k * n + i] * x[k];
            }
            x[i] = s / g[i * n + i];
        }
    }
    Some(())
}

/// The value of an expansion of `basis` at a unit direction in its domain.
#[cfg(test)]
fn value(basis: &crate::Basis, coefs: &[f64], d: [f64; 3], scratch: &mut [f64]) -> f64 {
    basis.eval_unit(d, scratch);
    coefs.iter().zip(scratch.iter()).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Basis;
    use glam::DVec3;

    /// Random directions and rotations for the tests, from the crate's seeded generator.
    pub(crate) struct Rng(crate::rng::SplitMix64);
    impl Rng {
        pub(crate) fn new(seed: u64) -> Rng {
            Rng(crate::rng::SplitMix64::new(seed))
        }
        pub(crate) fn next_f64(&mut self) -> f64 {
            self.0.uniform()
        }
        pub(crate) fn dir(&mut self) -> DVec3 {
            DVec3::from(self.0.unit_vector())
        }
        pub(crate) fn quat(&mut self) -> DQuat {
            DQuat::from_axis_angle(self.dir(), 2.0 * core::f64::consts::PI * self.next_f64())
        }
    }

    fn random_coefs(rng: &mut Rng, n: usize) -> Vec<f64> {
        (0..n).map(|_| 2.0 * rng.next_f64() - 1.0).collect()
    }

    /// max over random directions of |g(ω) - f(R⁻¹ω)| / ‖f‖₂ (the L2 norm over the sphere is the coefficient
    /// norm for an orthonormal basis).
    fn rotation_error(degree: u32, seed: u64, dirs: usize) -> f64 {
        let mut rng = Rng::new(seed);
        let basis = Basis::new(Family::Sh, degree).unwrap();
        let q = rng.quat();
        let rot = ShRotation::new(q, degree).unwrap();
        let f = random_coefs(&mut rng, basis.len());
        let norm = f.iter().map(|c| c * c).sum::<f64>().sqrt();
        let mut g = f.clone();
        rot.apply(&mut g, 1).unwrap();
        let mut s = vec![0.0; basis.len()];
        let mut worst = 0.0f64;
        for _ in 0..dirs {
            let w = rng.dir();
            let gv = value(&basis, &g, w.to_array(), &mut s);
            let fv = value(&basis, &f, (q.inverse() * w).normalize().to_array(), &mut s);
            worst = worst.max((gv - fv).abs() / norm);
        }
        worst
    }

    #[test]
    fn rotated_expansion_is_f_of_inverse_rotated_direction() {
        // degree 10: relative error at rounding level; ~sqrt(n) ε of a sum of n terms of size ‖f‖ / sqrt(n)
        for seed in 0..5 {
            let e = rotation_error(10, seed, 200);
            assert!(e < 1e-13, "degree 10, seed {seed}: {e:e}");
        }
        for degree in [0, 1, 2, 3, 5, 20, 30] {
            let e = rotation_error(degree, 100 + u64::from(degree), 100);
            assert!(e < 1e-12, "degree {degree}: {e:e}");
        }
    }

    #[test]
    fn errors_stay_at_rounding_level_across_degrees() {
        // prints the figures of docs/RENDERING.md (cargo test --release -p sfr-core --lib errors_stay -- --nocapture)
        for degree in [10u32, 30, 60] {
            let t = std::time::Instant::now();
            let _ = ShRotation::new(Rng::new(1).quat(), degree).unwrap();
            let build = t.elapsed();
            let e = (0..3)
                .map(|s| rotation_error(degree, s, 30))
                .fold(0.0, f64::max);
            println!("degree {degree}: max rel error {e:.2e}, build {build:?}");
            assert!(e < 1e-13, "degree {degree}: {e:e}");
        }
    }

    #[test]
    fn degree_100_is_still_accurate() {
        let e = rotation_error(100, 7, 40);
        // measured: ~2e-14 (docs/RENDERING.md); the bound leaves room for platform differences
        assert!(e < 1e-12, "degree 100: {e:e}");
        // the double-double bands are orthogonal to rounding
        let rot = ShRotation::new(Rng::new(9).quat(), 100).unwrap();
        for l in [25u32, 60, 100] {
            let b = rot.block(l);
            let w = 2 * l as usize + 1;
            let mut dev = 0.0f64;
            for i in 0..w {
                for j in 0..w {
                    let d: f64 = (0..w).map(|k| b[i * w + k] * b[j * w + k]).sum();
                    dev = dev.max((d - if i == j { 1.0 } else { 0.0 }).abs());
                }
            }
            assert!(dev < 1e-13, "l = {l}: max |DᵀD - I| = {dev:e}");
        }
    }

    #[test]
    fn blocks_are_orthogonal() {
        let rot = ShRotation::new(Rng::new(3).quat(), 40).unwrap();
        for l in 0..=40u32 {
            let b = rot.block(l);
            let w = 2 * l as usize + 1;
            for i in 0..w {
                for j in 0..w {
                    let d: f64 = (0..w).map(|k| b[i * w + k] * b[j * w + k]).sum();
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((d - want).abs() < 1e-12, "l = {l}, ({i}, {j}): {d}");
                }
            }
        }
    }

    fn max_block_difference(a: &ShRotation, b: &ShRotation) -> f64 {
        (0..=a.degree().min(b.degree()))
            .flat_map(|l| {
                a.block(l)
                    .iter()
                    .zip(b.block(l))
                    .map(|(x, y)| (x - y).abs())
                    .collect::<Vec<_>>()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn composition_inverse_identity() {
        let mut rng = Rng::new(11);
        let (q1, q2) = (rng.quat(), rng.quat());
        let (r1, r2) = (
            ShRotation::new(q1, 12).unwrap(),
            ShRotation::new(q2, 12).unwrap(),
        );
        let r12 = ShRotation::new(q1 * q2, 12).unwrap();
        assert!(max_block_difference(&r1.compose(&r2), &r12) < 1e-13);
        // and the composition differs from the other order (the test can fail)
        assert!(max_block_difference(&r2.compose(&r1), &r12) > 1e-3);
        // applying r2 then r1 is r12
        let f = random_coefs(&mut rng, 169);
        let (mut a, mut b) = (f.clone(), f.clone());
        r2.apply(&mut a, 1).unwrap();
        r1.apply(&mut a, 1).unwrap();
        r12.apply(&mut b, 1).unwrap();
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-13));
        // inverse
        let inv = ShRotation::new(q1.inverse(), 12).unwrap();
        assert!(max_block_difference(&r1.inverse(), &inv) < 1e-13);
        let id = r1.compose(&r1.inverse());
        let ident = ShRotation::new(DQuat::IDENTITY, 12).unwrap();
        assert!(max_block_difference(&id, &ident) < 1e-13);
        for l in 0..=12u32 {
            let w = 2 * l as usize + 1;
            for (k, v) in ident.block(l).iter().enumerate() {
                assert_eq!(*v, if k % (w + 1) == 0 { 1.0 } else { 0.0 });
            }
        }
    }

    #[test]
    fn inputs_are_checked_and_equivalent() {
        let q = Rng::new(5).quat();
        let a = ShRotation::new(q, 6).unwrap();
        let b = ShRotation::new(DMat3::from_quat(q), 6).unwrap();
        let c = ShRotation::new(q.as_quat(), 6).unwrap();
        let d = ShRotation::new(DMat3::from_quat(q).as_mat3(), 6).unwrap();
        let e = ShRotation::new(q * 3.0, 6).unwrap();
        assert!(max_block_difference(&a, &b) < 1e-14);
        assert!(max_block_difference(&a, &e) < 1e-14);
        assert!(max_block_difference(&a, &c) < 1e-6);
        assert!(max_block_difference(&a, &d) < 1e-5);
        assert_eq!(
            ShRotation::new(DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0), 2),
            Err(RotationError::ZeroQuaternion)
        );
        assert_eq!(
            ShRotation::new(DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0), 2),
            Err(RotationError::NonFinite)
        );
        assert!(matches!(
            ShRotation::new(DMat3::from_diagonal(DVec3::new(1.0, 1.0, 2.0)), 2),
            Err(RotationError::NotOrthogonal { .. })
        ));
        assert_eq!(
            ShRotation::new(DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0)), 2),
            Err(RotationError::Reflection)
        );
        assert!(matches!(
            ShRotation::new(q, 1000),
            Err(RotationError::DegreeTooHigh { .. })
        ));
        let mut c3 = vec![0.0; 10];
        assert!(a.apply(&mut c3, 1).is_err()); // not a square
        let mut c3 = vec![0.0; 64]; // degree 7 > 6
        assert!(a.apply(&mut c3, 1).is_err());
        let mut c3 = vec![0.0; 3 * 16];
        assert!(a.apply(&mut c3, 3).is_ok());
        assert!(a.apply(&mut c3, 0).is_err());
    }

    #[test]
    fn several_channels_rotate_independently() {
        let mut rng = Rng::new(21);
        let rot = ShRotation::new(rng.quat(), 5).unwrap();
        let f = random_coefs(&mut rng, 3 * 25);
        let mut all = f.clone();
        rot.apply(&mut all, 3).unwrap();
        for c in 0..3 {
            let mut one = f[c * 25..(c + 1) * 25].to_vec();
            rot.apply(&mut one, 1).unwrap();
            assert_eq!(one, all[c * 25..(c + 1) * 25]);
        }
    }

    /// Families with an azimuthal index, at a degree each supports.
    const POLE_FAMILIES: [(Family, u32); 9] = [
        (Family::Sh, 6),
        (Family::Hsh, 6),
        (Family::HBasis, 5),
        (Family::H4, 1),
        (Family::H6, 2),
        (Family::Zernike, 7),
        (Family::Makhotkin, 5),
        (Family::MakhotkinOrthogonal, 5),
        (Family::MakhotkinModified, 5),
    ];

    #[test]
    fn pole_rotation_is_exact_for_every_family() {
        let mut rng = Rng::new(42);
        for (family, degree) in POLE_FAMILIES {
            let basis = Basis::new(family, degree).unwrap();
            let f = random_coefs(&mut rng, basis.len());
            let scale = f.iter().map(|c| c.abs()).sum::<f64>();
            for angle in [0.3, -1.7, 2.5] {
                let mut g = f.clone();
                rotate_about_pole(family, degree, angle, &mut g).unwrap();
                let rz = DMat3::from_rotation_z(angle);
                let mut s = vec![0.0; basis.len()];
                let mut worst = 0.0f64;
                for _ in 0..100 {
                    let mut w = rng.dir();
                    if family.domain() == Domain::UpperHemisphere {
                        w.z = w.z.abs();
                    }
                    let src = (rz.transpose() * w).to_array();
                    let gv = value(&basis, &g, w.to_array(), &mut s);
                    let fv = value(&basis, &f, src, &mut s);
                    worst = worst.max((gv - fv).abs() / scale);
                }
                assert!(worst < 1e-14, "{family}, angle {angle}: {worst:e}");
                // the wrong cos/sin assignment would fail: rotate with the opposite sense
                let mut wrong = f.clone();
                rotate_about_pole(family, degree, -angle, &mut wrong).unwrap();
                let w = DVec3::new(0.6, 0.3, 0.7).normalize();
                let src = (rz.transpose() * w).to_array();
                let d =
                    value(&basis, &wrong, w.to_array(), &mut s) - value(&basis, &f, src, &mut s);
                assert!(
                    d.abs() / scale > 1e-6,
                    "{family}: the opposite sense also passes"
                );
            }
        }
        let mut c = vec![0.0; 4];
        assert!(rotate_about_pole(Family::Sh, 1, f64::NAN, &mut c).is_err());
        assert!(rotate_about_pole(Family::Sh, 2, 0.1, &mut c).is_err());
    }

    #[test]
    fn pole_rotation_of_sh_matches_the_general_rotation() {
        let mut rng = Rng::new(8);
        let f = random_coefs(&mut rng, 64);
        let mut a = f.clone();
        rotate_about_pole(Family::Sh, 7, 0.9, &mut a).unwrap();
        let mut b = f;
        ShRotation::new(DQuat::from_rotation_z(0.9), 7)
            .unwrap()
            .apply(&mut b, 1)
            .unwrap();
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-14));
    }

    fn fitted(family: Family, degree: u32, coefficients: Vec<Vec<f64>>) -> FittedBasis {
        FittedBasis::new(Basis::new(family, degree).unwrap(), coefficients).unwrap()
    }

    #[test]
    fn reprojection_about_the_pole_is_the_exact_rotation() {
        let mut rng = Rng::new(77);
        for (family, degree) in [
            (Family::Hsh, 4),
            (Family::Zernike, 5),
            (Family::Makhotkin, 3),
        ] {
            let n = family.len(degree);
            let f = fitted(family, degree, vec![random_coefs(&mut rng, n)]);
            let rep = reproject_rotated(&f, DQuat::from_rotation_z(1.1)).unwrap();
            let mut exact = f.clone();
            exact.rotate_about_pole(1.1).unwrap();
            let d = rep.fitted.coefficients[0]
                .iter()
                .zip(&exact.coefficients[0])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(d < 1e-10, "{family}: {d:e}");
            assert!(
                rep.relative_residual[0] < 1e-10,
                "{family}: {:?}",
                rep.relative_residual
            );
        }
    }

    #[test]
    fn reprojection_states_its_error() {
        let mut rng = Rng::new(5);
        for (family, degree) in [(Family::Hsh, 4), (Family::MakhotkinOrthogonal, 3)] {
            let n = family.len(degree);
            let f = fitted(
                family,
                degree,
                vec![random_coefs(&mut rng, n), random_coefs(&mut rng, n)],
            );
            for angle in [0.05, 0.3, 0.8] {
                let q = DQuat::from_rotation_x(angle) * DQuat::from_rotation_z(0.4);
                let rep = reproject_rotated(&f, q).unwrap();
                let (rms, rel) = reprojection_residual(&f, q, &rep.fitted, 160).unwrap();
                for c in 0..2 {
                    // the stated residual is that of an independent, finer quadrature within 15%
                    let (stated, measured) = (rep.rms_residual[c], rms[c]);
                    assert!(
                        (stated - measured).abs() <= 0.15 * measured + 1e-12,
                        "{family}, angle {angle}, channel {c}: stated {stated:e}, measured {measured:e}"
                    );
                    assert!(rel[c] > 0.0 && rel[c] < 1.0);
                }
                // tilting more loses more
                if angle == 0.8 {
                    assert!(rep.relative_residual[0] > 1e-3);
                }
            }
        }
        // SH through the reprojection is the exact rotation
        let f = fitted(Family::Sh, 4, vec![random_coefs(&mut rng, 25)]);
        let q = rng.quat();
        let rep = reproject_rotated(&f, q).unwrap();
        let mut exact = f.clone();
        ShRotation::new(q, 4).unwrap().apply_to(&mut exact).unwrap();
        let d = rep.fitted.coefficients[0]
            .iter()
            .zip(&exact.coefficients[0])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-12, "sh through the reprojection: {d:e}");
        let mut hsh = fitted(Family::Hsh, 2, vec![vec![0.0; 9]]);
        assert!(ShRotation::new(q, 2).unwrap().apply_to(&mut hsh).is_err());
    }
}
