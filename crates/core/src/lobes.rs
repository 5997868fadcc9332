//! Lobes: the normalized directional densities of seed §1 (cosine, anisotropic cosine, Beckmann, anisotropic
//! Beckmann, von Mises-Fisher and the seed's "Gaussian A"), each with its parameter range, a numerically stable
//! log-density and exact importance sampling.
//!
//! Every lobe lives in a right-handed orthonormal [`Frame`] (`axis` = the lobe's centre, `tangent`, `bitangent`);
//! local coordinates are `(x, y, z) = (d·t, d·b, d·a) = (sin θ cos φ, sin θ sin φ, cos θ)`. Densities are per unit
//! solid angle and integrate to 1 over the lobe's domain: the whole sphere for [`LobeKind::Vmf`], the hemisphere
//! `z >= 0` about the axis for the others. Formulas, ranges, sampling methods and the stability table are in
//! `docs/LOBES.md`; where the seed's formulas are wrong, `ERRATA.md` ("Seed §1").
//!
//! ```
//! use sfr_core::lobes::{Frame, Lobe, LobeKind};
//! let lobe = Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0, 0.0, 1.0]), [10.0, 10.0])?;
//! // at the centre: κ / (2π (1 - e^{-2κ}))
//! let p = lobe.pdf([0.0, 0.0, 1.0]);
//! assert!((p - 10.0 / (2.0 * std::f64::consts::PI * (1.0 - (-20.0f64).exp()))).abs() < 1e-12);
//! let d = lobe.sample([0.25, 0.5]);
//! assert!((d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - 1.0).abs() < 1e-12);
//! # Ok::<(), sfr_core::lobes::LobeError>(())
//! ```

use core::fmt;
use core::str::FromStr;
use std::f64::consts::PI;

const LN_PI: f64 = 1.144_729_885_849_400_2;
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Tolerance of the frame checks of [`Lobe::new`] (unit length, orthogonality, handedness).
pub const FRAME_TOLERANCE: f64 = 1e-9;

/// The six lobe types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LobeKind {
    /// `(λ+1)/(2π) cos^λ θ` on the hemisphere; `λ` = exponent.
    Cosine,
    /// `√((α+1)(β+1))/(2π) cos^{α cos²φ + β sin²φ} θ` on the hemisphere (Ashikhmin-Shirley); `[α, β]`.
    CosineAniso,
    /// `exp(-tan²θ/λ²) / (π λ² cos³θ)` on the hemisphere (Beckmann NDF times `cos θ`); `λ` = roughness.
    Beckmann,
    /// `√(αβ) exp(-tan²θ (α cos²φ + β sin²φ)) / (π cos³θ)` on the hemisphere; `[α, β]` = `1/λ_t², 1/λ_b²`.
    BeckmannAniso,
    /// von Mises-Fisher `κ/(4π sinh κ) e^{κ cos θ}` on the sphere; `κ` = concentration.
    Vmf,
    /// The seed's Gaussian A, `λ cos θ e^{-λ sin²θ} / (π (1 - e^{-λ}))` on the hemisphere.
    GaussianA,
}

impl LobeKind {
    /// Every kind, in the order of the seed.
    pub const ALL: [LobeKind; 6] = [
        LobeKind::Cosine,
        LobeKind::CosineAniso,
        LobeKind::Beckmann,
        LobeKind::BeckmannAniso,
        LobeKind::Vmf,
        LobeKind::GaussianA,
    ];

    /// The name used by model files and the CLI.
    pub fn name(self) -> &'static str {
        match self {
            LobeKind::Cosine => "cosine",
            LobeKind::CosineAniso => "cosine-aniso",
            LobeKind::Beckmann => "beckmann",
            LobeKind::BeckmannAniso => "beckmann-aniso",
            LobeKind::Vmf => "vmf",
            LobeKind::GaussianA => "gaussian-a",
        }
    }

    /// Whether both sharpness values are used (and the tangent matters).
    pub fn is_anisotropic(self) -> bool {
        matches!(self, LobeKind::CosineAniso | LobeKind::BeckmannAniso)
    }

    /// Whether the domain is the hemisphere about the axis (all but vMF).
    pub fn is_hemispherical(self) -> bool {
        !matches!(self, LobeKind::Vmf)
    }

    /// The closed range `[min, max]` of each sharpness value.
    ///
    /// Cosine exponents, the vMF concentration and the Gaussian A parameter: `[0, 1e6]` (0 is the uniform or
    /// clamped-cosine limit). Beckmann roughness `λ`: `[1e-3, 1e2]`; anisotropic Beckmann `α, β = 1/λ²`:
    /// `[1e-4, 1e6]`, the same lobes.
    pub fn sharpness_range(self) -> (f64, f64) {
        match self {
            LobeKind::Cosine | LobeKind::CosineAniso | LobeKind::Vmf | LobeKind::GaussianA => {
                (0.0, 1e6)
            }
            LobeKind::Beckmann => (1e-3, 1e2),
            LobeKind::BeckmannAniso => (1e-4, 1e6),
        }
    }
}

impl fmt::Display for LobeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A lobe name that is not one of [`LobeKind::ALL`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownLobe(pub String);

impl fmt::Display for UnknownLobe {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = LobeKind::ALL.iter().map(|k| k.name()).collect();
        write!(
            f,
            "unknown lobe '{}' (known: {})",
            crate::direction::shorten(&self.0),
            names.join(", ")
        )
    }
}

impl std::error::Error for UnknownLobe {}

impl FromStr for LobeKind {
    type Err = UnknownLobe;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        LobeKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownLobe(s.to_owned()))
    }
}

/// Why a lobe or frame was rejected.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum LobeError {
    /// A sharpness value is NaN or infinite.
    NonFiniteSharpness {
        /// The lobe kind.
        kind: LobeKind,
        /// The value.
        value: f64,
    },
    /// A sharpness value outside [`LobeKind::sharpness_range`].
    SharpnessOutOfRange {
        /// The lobe kind.
        kind: LobeKind,
        /// The value.
        value: f64,
    },
    /// The axis is zero, not finite, or (in [`Lobe::new`]) not of unit length.
    BadAxis([f64; 3]),
    /// The tangent is zero, not finite, or parallel to the axis.
    BadTangent([f64; 3]),
    /// The frame is not orthonormal and right-handed within [`FRAME_TOLERANCE`].
    FrameNotOrthonormal,
}

impl fmt::Display for LobeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LobeError::NonFiniteSharpness { kind, value } => {
                write!(f, "{kind} lobe: sharpness {value} is not finite")
            }
            LobeError::SharpnessOutOfRange { kind, value } => {
                let (lo, hi) = kind.sharpness_range();
                write!(
                    f,
                    "{kind} lobe: sharpness {value} is outside [{lo:e}, {hi:e}]"
                )
            }
            LobeError::BadAxis(a) => write!(f, "lobe axis {a:?} is not a finite unit vector"),
            LobeError::BadTangent(t) => {
                write!(
                    f,
                    "lobe tangent {t:?} is zero, not finite or parallel to the axis"
                )
            }
            LobeError::FrameNotOrthonormal => {
                f.write_str("lobe frame is not orthonormal and right-handed")
            }
        }
    }
}

impl std::error::Error for LobeError {}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// A right-handed orthonormal frame: `tangent × bitangent = axis`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// The lobe's centre direction (local `z`).
    pub axis: [f64; 3],
    /// Local `x` (`φ = 0`).
    pub tangent: [f64; 3],
    /// Local `y` (`φ = π/2`).
    pub bitangent: [f64; 3],
}

impl Frame {
    /// A frame about `axis` (normalized here) with some tangent, by the branch-free construction of Duff et al.
    /// 2017 ("Building an orthonormal basis, revisited"); continuous except across `axis.z = 0` sign changes.
    ///
    /// A zero or non-finite axis gives a non-finite frame, which [`Lobe::new`] rejects. The bitangent is computed
    /// as `axis × tangent`, as in [`Frame::new`].
    pub fn from_axis(axis: [f64; 3]) -> Frame {
        let n = scale(axis, 1.0 / norm(axis));
        let sign = 1f64.copysign(n[2]);
        let a = -1.0 / (sign + n[2]);
        let b = n[0] * n[1] * a;
        let tangent = [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]];
        // Duff et al.'s bitangent is [b, sign + n_y² a, -n_y]; axis × tangent is the same vector, and makes every
        // constructed frame satisfy bitangent == axis × tangent bit for bit (model files store axis and tangent).
        Frame {
            axis: n,
            tangent,
            bitangent: cross(n, tangent),
        }
    }

    /// The frame with this axis and the tangent's component orthogonal to it (Gram-Schmidt; both normalized),
    /// bitangent = axis × tangent.
    pub fn new(axis: [f64; 3], tangent: [f64; 3]) -> Result<Frame, LobeError> {
        let na = norm(axis);
        if !(na.is_finite() && na > 0.0) {
            return Err(LobeError::BadAxis(axis));
        }
        let a = scale(axis, 1.0 / na);
        let nt = norm(tangent);
        if !(nt.is_finite() && nt > 0.0) {
            return Err(LobeError::BadTangent(tangent));
        }
        let t0 = scale(tangent, 1.0 / nt);
        let c = dot(t0, a);
        let t1 = [t0[0] - c * a[0], t0[1] - c * a[1], t0[2] - c * a[2]];
        let n1 = norm(t1);
        if n1.is_nan() || n1 <= 1e-6 {
            return Err(LobeError::BadTangent(tangent));
        }
        let t = scale(t1, 1.0 / n1);
        Ok(Frame {
            axis: a,
            tangent: t,
            bitangent: cross(a, t),
        })
    }

    /// World direction -> local coordinates `(d·t, d·b, d·a)`.
    pub fn to_local(&self, d: [f64; 3]) -> [f64; 3] {
        [
            dot(d, self.tangent),
            dot(d, self.bitangent),
            dot(d, self.axis),
        ]
    }

    /// Local coordinates -> world direction `x t + y b + z a`.
    pub fn to_world(&self, l: [f64; 3]) -> [f64; 3] {
        let (t, b, a) = (self.tangent, self.bitangent, self.axis);
        [
            l[0] * t[0] + l[1] * b[0] + l[2] * a[0],
            l[0] * t[1] + l[1] * b[1] + l[2] * a[1],
            l[0] * t[2] + l[1] * b[2] + l[2] * a[2],
        ]
    }

    /// Whether the frame is orthonormal and right-handed within `tol`.
    pub fn is_orthonormal(&self, tol: f64) -> bool {
        let (t, b, a) = (self.tangent, self.bitangent, self.axis);
        let finite = [t, b, a].iter().flatten().all(|v| v.is_finite());
        finite
            && (dot(t, t) - 1.0).abs() <= tol
            && (dot(b, b) - 1.0).abs() <= tol
            && (dot(a, a) - 1.0).abs() <= tol
            && dot(t, b).abs() <= tol
            && dot(t, a).abs() <= tol
            && dot(b, a).abs() <= tol
            && (dot(cross(t, b), a) - 1.0).abs() <= tol
    }
}

/// One lobe: kind, frame and sharpness (`[λ, λ]` for isotropic kinds, `[α, β]` for anisotropic ones, α along the
/// tangent, β along the bitangent).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lobe {
    /// The lobe type.
    pub kind: LobeKind,
    /// Its frame (`axis` = centre).
    pub frame: Frame,
    /// Sharpness; isotropic kinds use `[0]` and keep `[1] == [0]`.
    pub sharpness: [f64; 2],
}

/// `ln(κ / (1 - e^{-2κ}))`, stable for κ → 0 (→ `-ln 2 + κ`) and κ → ∞ (→ `ln κ`).
fn ln_vmf_ratio(k: f64) -> f64 {
    if k < 1e-8 {
        -core::f64::consts::LN_2 + k
    } else {
        k.ln() - (-(-2.0 * k).exp_m1()).ln()
    }
}

/// `ln(λ / (1 - e^{-λ}))`, stable for λ → 0 (→ λ/2).
fn ln_gauss_ratio(l: f64) -> f64 {
    if l < 1e-8 {
        0.5 * l
    } else {
        l.ln() - (-(-l).exp_m1()).ln()
    }
}

/// `ln cos θ` from local coordinates, to full relative accuracy near the pole (`z > 0`).
fn ln_cos(s2: f64, z: f64) -> f64 {
    if z > 0.5 {
        (-s2 / (1.0 + z)).ln_1p()
    } else {
        z.ln()
    }
}

/// The largest `f64` below 1: uniform variates are clamped to `[0, ONE_BELOW]`.
const ONE_BELOW: f64 = 1.0 - f64::EPSILON / 2.0;

fn clamp_unit(u: f64) -> f64 {
    if u.is_nan() {
        0.0
    } else {
        u.clamp(0.0, ONE_BELOW)
    }
}

/// `(cos φ, sin φ)` distributed with density `√(AB) / (2π (A cos²φ + B sin²φ))`, from `ψ = 2π u` uniform:
/// `tan φ = √(A/B) tan ψ` in ψ's quadrant.
fn aniso_azimuth(a: f64, b: f64, u: f64) -> (f64, f64) {
    let (sp, cp) = (2.0 * PI * u).sin_cos();
    let (x, y) = (b.sqrt() * cp, a.sqrt() * sp);
    let r = x.hypot(y);
    (x / r, y / r)
}

impl Lobe {
    /// A validated lobe: sharpness finite and inside [`LobeKind::sharpness_range`], the frame orthonormal and
    /// right-handed within [`FRAME_TOLERANCE`]. For isotropic kinds `sharpness[1]` is ignored and set to
    /// `sharpness[0]`.
    pub fn new(kind: LobeKind, frame: Frame, sharpness: [f64; 2]) -> Result<Lobe, LobeError> {
        let sharpness = if kind.is_anisotropic() {
            sharpness
        } else {
            [sharpness[0]; 2]
        };
        let (lo, hi) = kind.sharpness_range();
        for value in sharpness {
            if !value.is_finite() {
                return Err(LobeError::NonFiniteSharpness { kind, value });
            }
            if !(lo..=hi).contains(&value) {
                return Err(LobeError::SharpnessOutOfRange { kind, value });
            }
        }
        let na = norm(frame.axis);
        if !(na.is_finite() && (na - 1.0).abs() <= FRAME_TOLERANCE) {
            return Err(LobeError::BadAxis(frame.axis));
        }
        if !frame.is_orthonormal(FRAME_TOLERANCE) {
            return Err(LobeError::FrameNotOrthonormal);
        }
        Ok(Lobe {
            kind,
            frame,
            sharpness,
        })
    }

    /// The log of the normalization constant of the density (the density's value where the exponential factor
    /// is 1; for Beckmann also divided by `cos³θ`, for Gaussian A by `cos θ`).
    pub fn ln_normalization(&self) -> f64 {
        let [p, q] = self.sharpness;
        match self.kind {
            LobeKind::Cosine => p.ln_1p() - LN_2PI,
            LobeKind::CosineAniso => 0.5 * (p.ln_1p() + q.ln_1p()) - LN_2PI,
            LobeKind::Beckmann => -LN_PI - 2.0 * p.ln(),
            LobeKind::BeckmannAniso => 0.5 * (p.ln() + q.ln()) - LN_PI,
            LobeKind::Vmf => ln_vmf_ratio(p) - LN_2PI,
            LobeKind::GaussianA => ln_gauss_ratio(p) - LN_PI,
        }
    }

    /// The log-density at local coordinates `l` (assumed unit).
    fn ln_pdf_local(&self, l: [f64; 3]) -> f64 {
        self.ln_pdf_local_with(l, self.ln_normalization())
    }

    /// [`Lobe::ln_pdf_local`] with the log-normalization `c` computed once by the caller.
    fn ln_pdf_local_with(&self, l: [f64; 3], c: f64) -> f64 {
        let [x, y, z] = l;
        let [p, q] = self.sharpness;
        let s2 = x * x + y * y; // sin²θ, relative accuracy at the pole
        if self.kind.is_hemispherical() && z < 0.0 {
            return f64::NEG_INFINITY;
        }
        match self.kind {
            LobeKind::Cosine => {
                if p == 0.0 {
                    c
                } else if z == 0.0 {
                    f64::NEG_INFINITY
                } else {
                    c + p * ln_cos(s2, z)
                }
            }
            LobeKind::CosineAniso => {
                // exponent α cos²φ + β sin²φ; at the pole ln cos θ = 0 and any exponent gives 1
                let e = if s2 > 0.0 {
                    (p * x * x + q * y * y) / s2
                } else {
                    p
                };
                if e == 0.0 {
                    c
                } else if z == 0.0 {
                    f64::NEG_INFINITY
                } else {
                    c + e * ln_cos(s2, z)
                }
            }
            LobeKind::Beckmann => {
                if z == 0.0 {
                    return f64::NEG_INFINITY;
                }
                c - s2 / (z * z) / (p * p) - 3.0 * ln_cos(s2, z)
            }
            LobeKind::BeckmannAniso => {
                if z == 0.0 {
                    return f64::NEG_INFINITY;
                }
                c - (p * x * x + q * y * y) / (z * z) - 3.0 * ln_cos(s2, z)
            }
            LobeKind::Vmf => {
                // κ (cos θ - 1), with cos θ - 1 = -sin²θ / (1 + cos θ) near the pole
                let zm1 = if z > 0.0 { -s2 / (1.0 + z) } else { z - 1.0 };
                c + p * zm1
            }
            LobeKind::GaussianA => {
                if z == 0.0 {
                    return f64::NEG_INFINITY;
                }
                c + ln_cos(s2, z) - p * s2
            }
        }
    }

    /// The unit local coordinates of a world direction (normalized here), or `None` for a zero or non-finite one.
    fn local(&self, d: [f64; 3]) -> Option<[f64; 3]> {
        let n = norm(d);
        let u = if n.is_finite() && n >= 1e-150 {
            scale(d, 1.0 / n)
        } else {
            // huge or tiny: the rule of `sfr_core::unit_direction` (any finite vector but zero)
            crate::direction::normalize(d)?
        };
        Some(self.frame.to_local(u))
    }

    /// The normalized density per unit solid angle at direction `d` (normalized here); 0 outside the domain (below
    /// the horizon of hemispherical kinds) and for a zero or non-finite `d`.
    pub fn pdf(&self, d: impl Into<glam::DVec3>) -> f64 {
        let d = d.into().to_array();
        self.ln_pdf(d).exp()
    }

    /// `ln` of [`Lobe::pdf`]: `f64::NEG_INFINITY` outside the domain, finite inside it at every sharpness in range
    /// (also where the density underflows).
    pub fn ln_pdf(&self, d: impl Into<glam::DVec3>) -> f64 {
        let d = d.into().to_array();
        match self.local(d) {
            Some(l) => self.ln_pdf_local(l),
            None => f64::NEG_INFINITY,
        }
    }

    /// The lobe with its normalization computed once, for evaluating many directions ([`PreparedLobe`]).
    pub fn prepared(&self) -> PreparedLobe {
        PreparedLobe {
            lobe: *self,
            ln_normalization: self.ln_normalization(),
        }
    }

    /// A direction distributed with [`Lobe::pdf`], from two uniform variates in `[0, 1)` (clamped there).
    ///
    /// Every kind is sampled by exact inversion: the azimuth uniformly (isotropic kinds) or by the tangent map
    /// `tan φ = √(A/B) tan(2π u₁)` (anisotropic kinds; exact for their azimuthal marginals), then `θ` by inverting
    /// its conditional CDF in closed form (see `docs/LOBES.md`).
    pub fn sample(&self, u: [f64; 2]) -> [f64; 3] {
        let (u0, u1) = (clamp_unit(u[0]), clamp_unit(u[1]));
        let [p, q] = self.sharpness;
        let iso_azimuth = || {
            let (s, c) = (2.0 * PI * u1).sin_cos();
            (c, s)
        };
        // (cos φ, sin φ, cos θ, sin θ)
        let (cp, sp, z, st) = match self.kind {
            LobeKind::Cosine | LobeKind::CosineAniso => {
                let (cp, sp, e) = if self.kind == LobeKind::Cosine {
                    let (c, s) = iso_azimuth();
                    (c, s, p)
                } else {
                    let (c, s) = aniso_azimuth(p + 1.0, q + 1.0, u1);
                    (c, s, p * c * c + q * s * s)
                };
                // cos θ = v^{1/(e+1)}, v = 1 - u0 in (0, 1]
                let a = (-u0).ln_1p() / (e + 1.0);
                let z = a.exp();
                let omz = -a.exp_m1();
                (cp, sp, z, (omz * (1.0 + z)).sqrt())
            }
            LobeKind::Beckmann | LobeKind::BeckmannAniso => {
                let (cp, sp, t2) = if self.kind == LobeKind::Beckmann {
                    let (c, s) = iso_azimuth();
                    (c, s, -(p * p) * (-u0).ln_1p())
                } else {
                    let (c, s) = aniso_azimuth(p, q, u1);
                    (c, s, -(-u0).ln_1p() / (p * c * c + q * s * s))
                };
                let r = (1.0 + t2).sqrt();
                (cp, sp, 1.0 / r, t2.sqrt() / r)
            }
            LobeKind::Vmf => {
                let (c, s) = iso_azimuth();
                // 1 - cos θ = -ln(1 + u0 (e^{-2κ} - 1)) / κ in [0, 2]
                let t = if p < 1e-300 {
                    2.0 * u0
                } else {
                    (-(u0 * (-2.0 * p).exp_m1()).ln_1p() / p).clamp(0.0, 2.0)
                };
                (c, s, 1.0 - t, (t * (2.0 - t)).sqrt())
            }
            LobeKind::GaussianA => {
                let (c, s) = iso_azimuth();
                // sin²θ has density ∝ e^{-λ s} on [0, 1]
                let s2 = if p < 1e-300 {
                    u0
                } else {
                    (-(u0 * (-p).exp_m1()).ln_1p() / p).clamp(0.0, 1.0)
                };
                (c, s, (1.0 - s2).sqrt(), s2.sqrt())
            }
        };
        self.frame.to_world([st * cp, st * sp, z])
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::quadrature::gauss_legendre;

    pub(crate) use crate::rng::SplitMix64 as Rng;

    /// Composite Gauss-Legendre on `[a, b]`: `pieces` equal parts, `n` nodes each.
    fn composite(a: f64, b: f64, pieces: usize, n: usize, out: &mut Vec<(f64, f64)>) {
        let (x, w) = gauss_legendre(n);
        let h = (b - a) / pieces as f64;
        for k in 0..pieces {
            let lo = a + h * k as f64;
            for (x, w) in x.iter().zip(&w) {
                out.push((lo + 0.5 * h * (1.0 + x), 0.5 * h * w));
            }
        }
    }

    /// Nodes on `[0, len]` graded geometrically (ratio 2) towards both ends, down to `len * 2^-depth`.
    fn graded(len: f64, depth: i32, n: usize) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        let half = 0.5 * len;
        let small = half * 2f64.powi(-depth);
        // towards 0: [0, small], [small, 2 small], ..., [half/2, half]
        composite(0.0, small, 1, n, &mut out);
        let mut lo = small;
        while lo < half {
            composite(lo, 2.0 * lo, 1, n, &mut out);
            lo *= 2.0;
        }
        let left: Vec<(f64, f64)> = out.clone();
        // mirror towards len
        for &(x, w) in left.iter().rev() {
            out.push((len - x, w));
        }
        out
    }

    /// The integral of `lobe.pdf` over the sphere: in the lobe's frame, `t = 1 - cos θ` graded towards the pole
    /// (and the horizon), the azimuth uniform (isotropic) or graded towards the tangent and bitangent directions.
    pub(crate) fn integrate(f: &dyn Fn([f64; 3]) -> f64, frame: &Frame, anisotropic: bool) -> f64 {
        let mut t_nodes = graded(1.0, 56, 16);
        let mut lower = Vec::new();
        composite(1.0, 2.0, 8, 16, &mut lower);
        t_nodes.extend(lower);
        let phi_nodes: Vec<(f64, f64)> = if anisotropic {
            let q = graded(0.5 * PI, 16, 10);
            (0..4)
                .flat_map(|k| q.iter().map(move |&(x, w)| (x + 0.5 * PI * k as f64, w)))
                .collect()
        } else {
            (0..16)
                .map(|j| (2.0 * PI * j as f64 / 16.0, 2.0 * PI / 16.0))
                .collect()
        };
        let trig: Vec<(f64, f64, f64)> = phi_nodes
            .iter()
            .map(|&(p, w)| {
                let (s, c) = p.sin_cos();
                (c, s, w)
            })
            .collect();
        let mut total = 0.0;
        for &(t, wt) in &t_nodes {
            let z = 1.0 - t;
            let st = (t * (2.0 - t)).sqrt();
            let mut ring = 0.0;
            for &(c, s, wp) in &trig {
                ring += wp * f(frame.to_world([st * c, st * s, z]));
            }
            total += wt * ring;
        }
        total
    }

    fn axes() -> Vec<Frame> {
        vec![
            Frame::from_axis([0.0, 0.0, 1.0]),
            Frame::new([0.3, -0.5, 0.81], [1.0, 0.2, 0.0]).unwrap(),
            Frame::from_axis([0.0, 0.0, -1.0]),
            Frame::new([1.0, 0.0, 0.0], [0.0, 0.6, 0.8]).unwrap(),
        ]
    }

    /// Sharpness values spanning each kind's range.
    fn sharpness_grid(kind: LobeKind) -> Vec<f64> {
        match kind {
            LobeKind::Beckmann => vec![1e-3, 1e-2, 0.1, 0.5, 1.0, 3.0, 10.0, 100.0],
            LobeKind::BeckmannAniso => vec![1e-4, 1e-2, 1.0, 30.0, 1e4, 1e6],
            _ => vec![0.0, 1e-9, 1e-3, 0.5, 1.0, 7.0, 100.0, 1e4, 1e6],
        }
    }

    fn all_lobes() -> Vec<Lobe> {
        let mut out = Vec::new();
        for kind in LobeKind::ALL {
            let grid = sharpness_grid(kind);
            for (i, frame) in axes().into_iter().enumerate() {
                if kind.is_anisotropic() {
                    for &a in &grid {
                        for &b in &grid {
                            // every pair on the first axis, a diagonal band on the others
                            if i == 0 || a == b || (a * b).sqrt() == grid[grid.len() / 2] {
                                out.push(Lobe::new(kind, frame, [a, b]).unwrap());
                            }
                        }
                    }
                } else {
                    for &s in &grid {
                        out.push(Lobe::new(kind, frame, [s, s]).unwrap());
                    }
                }
            }
        }
        out
    }

    #[test]
    fn prepared_lobes_agree_with_ln_pdf() {
        let dirs: Vec<[f64; 3]> = (0..200)
            .map(|i| {
                let z = 1.0 - (2.0 * f64::from(i) + 1.0) / 200.0;
                let (s, c) = (2.399_963 * f64::from(i)).sin_cos();
                let r = (1.0 - z * z).sqrt();
                [r * c, r * s, z]
            })
            .collect();
        for lobe in all_lobes() {
            let fast = lobe.prepared();
            for &d in &dirs {
                let (a, b) = (lobe.ln_pdf(d), fast.ln_pdf_unit(d));
                assert!(
                    a == b || (a - b).abs() <= 1e-12 * a.abs().max(1.0),
                    "{lobe:?} at {d:?}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn every_pdf_integrates_to_one() {
        use rayon::prelude::*;
        let lobes = all_lobes();
        let results: Vec<(LobeKind, f64, String)> = lobes
            .par_iter()
            .map(|lobe| {
                let i = integrate(&|d| lobe.pdf(d), &lobe.frame, lobe.kind.is_anisotropic());
                let e = if i.is_finite() {
                    (i - 1.0).abs()
                } else {
                    f64::INFINITY
                };
                let what = format!(
                    "{} {:?} axis {:?}: {i}",
                    lobe.kind, lobe.sharpness, lobe.frame.axis
                );
                (lobe.kind, e, what)
            })
            .collect();
        for kind in LobeKind::ALL {
            let worst = results
                .iter()
                .filter(|r| r.0 == kind)
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            eprintln!("{kind}: worst |∫ pdf - 1| = {:.1e} ({})", worst.1, worst.2);
        }
        let bad: Vec<&String> = results
            .iter()
            .filter(|r| r.1 > 1e-6)
            .map(|r| &r.2)
            .collect();
        assert!(
            bad.is_empty(),
            "{} of {} lobes: {bad:#?}",
            bad.len(),
            lobes.len()
        );
    }

    /// The integrals that decide the seed's normalizations: the Beckmann NDF D itself (cos⁴θ) is normalized only
    /// with the projection `cos θ`, and Ashikhmin-Shirley's constant is exact in solid angle (not projected).
    #[test]
    fn seed_normalization_variants() {
        let frame = Frame::from_axis([0.0, 0.0, 1.0]);
        for lambda in [0.1, 0.5, 1.0] {
            let d = |d: [f64; 3]| {
                let z = d[2];
                if z <= 0.0 {
                    return 0.0;
                }
                let t2 = (d[0] * d[0] + d[1] * d[1]) / (z * z);
                (-t2 / (lambda * lambda)).exp() / (PI * lambda * lambda * z.powi(4))
            };
            let projected = integrate(&|v| d(v) * v[2].max(0.0), &frame, false);
            let plain = integrate(&d, &frame, false);
            assert!((projected - 1.0).abs() < 1e-9, "∫ D cos θ = {projected}");
            // ∫ D dω = 1 + (λ/2) √π e^{1/λ²} erfc(1/λ) ≠ 1 (ERRATA.md, scripts/errata_figures.py)
            assert!((plain - 1.0).abs() > 1e-3, "λ = {lambda}: ∫ D dω = {plain}");
        }
        for (a, b) in [(1.0, 10.0), (5.0, 50.0)] {
            let lobe = Lobe::new(LobeKind::CosineAniso, frame, [a, b]).unwrap();
            let plain = integrate(&|v| lobe.pdf(v), &frame, true);
            let projected = integrate(&|v| lobe.pdf(v) * v[2].max(0.0), &frame, true);
            assert!((plain - 1.0).abs() < 1e-9, "{plain}");
            assert!((projected - 1.0).abs() > 0.05, "{projected}");
        }
    }

    /// Pearson chi-square of samples against bin probabilities from quadrature of the pdf: radial bins at
    /// equal-mass edges of `t = 1 - cos θ` (found from the quadrature CDF), `n_phi` azimuth bins, in the lobe's frame.
    fn chi_square(lobe: &Lobe, sampler: &Lobe, n: usize, seed: u64) -> (f64, usize) {
        const R: usize = 10;
        const NPHI: usize = 8;
        // radial CDF by quadrature (isotropic marginal over φ)
        let tmax = if lobe.kind.is_hemispherical() {
            1.0
        } else {
            2.0
        };
        let (gx, gw) = gauss_legendre(24);
        let (px, pw) = gauss_legendre(48);
        let mass = |t0: f64, t1: f64, p0: f64, p1: f64| -> f64 {
            let mut m = 0.0;
            // split the t interval geometrically for sharp lobes
            let mut edges = vec![t0];
            let mut e = t0.max(1e-18);
            while e * 1.5 < t1.min(0.5) {
                e *= 1.5;
                edges.push(e);
            }
            if t1 > 0.5 && t1 <= 1.0 {
                // geometric in z = 1 - t towards the horizon
                let mut z = 1.0 - e.max(0.5);
                while z / 1.5 > (1.0 - t1).max(1e-16) {
                    z /= 1.5;
                    edges.push(1.0 - z);
                }
            }
            edges.push(t1);
            for win in edges.windows(2) {
                let (a, b) = (win[0], win[1]);
                for (x, w) in gx.iter().zip(&gw) {
                    let t = a + 0.5 * (b - a) * (1.0 + x);
                    let (z, st) = (1.0 - t, (t * (2.0 - t)).sqrt());
                    for (y, v) in px.iter().zip(&pw) {
                        let p = p0 + 0.5 * (p1 - p0) * (1.0 + y);
                        let d = lobe.frame.to_world([st * p.cos(), st * p.sin(), z]);
                        m += 0.25 * (b - a) * (p1 - p0) * w * v * lobe.pdf(d);
                    }
                }
            }
            m
        };
        // equal-mass radial edges from a fine geometric grid of cumulative masses
        // graded towards the pole (t -> 0) and the horizon (t -> 1)
        let mut grid = vec![0.0];
        let mut t = 1e-14;
        while t < 0.5 {
            grid.push(t);
            t *= 1.25;
        }
        let mut z = 0.5;
        while z > 1e-14 {
            grid.push(1.0 - z);
            z /= 1.25;
        }
        grid.push(1.0);
        if tmax > 1.0 {
            grid.extend((1..=40).map(|k| 1.0 + k as f64 / 40.0));
        }
        let mut cum = vec![0.0];
        for w in grid.windows(2) {
            cum.push(cum.last().unwrap() + mass(w[0], w[1], 0.0, 2.0 * PI));
        }
        let total = *cum.last().unwrap();
        let mut edges = vec![0.0];
        for k in 1..R {
            let target = total * k as f64 / R as f64;
            let j = cum.iter().position(|&c| c >= target).unwrap();
            edges.push(grid[j]);
        }
        edges.push(tmax);
        edges.dedup();
        let nr = edges.len() - 1;
        let mut expected = vec![0.0; nr * NPHI];
        for r in 0..nr {
            for a in 0..NPHI {
                let p0 = 2.0 * PI * a as f64 / NPHI as f64;
                expected[r * NPHI + a] =
                    n as f64 * mass(edges[r], edges[r + 1], p0, p0 + 2.0 * PI / NPHI as f64);
            }
        }
        let mut counts = vec![0.0; nr * NPHI];
        let mut rng = Rng::new(seed);
        for _ in 0..n {
            let d = sampler.sample([rng.uniform(), rng.uniform()]);
            assert!((norm(d) - 1.0).abs() < 1e-12, "{d:?}");
            let l = lobe.frame.to_local(d);
            if lobe.kind.is_hemispherical() {
                assert!(
                    l[2] >= -1e-15,
                    "{} sample below the horizon: {l:?}",
                    lobe.kind
                );
            }
            let s2 = l[0] * l[0] + l[1] * l[1];
            let t = if l[2] > 0.0 {
                s2 / (1.0 + l[2])
            } else {
                1.0 - l[2]
            };
            let r = edges[1..].iter().position(|&e| t <= e).unwrap_or(nr - 1);
            let phi = l[1].atan2(l[0]).rem_euclid(2.0 * PI);
            let a = ((phi / (2.0 * PI) * NPHI as f64) as usize).min(NPHI - 1);
            counts[r * NPHI + a] += 1.0;
        }
        let mut chi2 = 0.0;
        let mut bins = 0;
        for (c, e) in counts.iter().zip(&expected) {
            if *e > 5.0 {
                chi2 += (c - e) * (c - e) / e;
                bins += 1;
            }
        }
        (chi2, bins)
    }

    fn sampling_cases() -> Vec<Lobe> {
        let f = Frame::new([0.3, -0.5, 0.81], [1.0, 0.2, 0.0]).unwrap();
        let mut out = Vec::new();
        for kind in LobeKind::ALL {
            let values: Vec<[f64; 2]> = match kind {
                LobeKind::Beckmann => vec![[1e-3; 2], [0.3; 2], [2.0; 2], [100.0; 2]],
                LobeKind::BeckmannAniso => vec![[1.0, 30.0], [1e5, 1e3], [1e-4, 2.0]],
                LobeKind::CosineAniso => vec![[0.0, 20.0], [300.0, 5.0], [1e5, 1e4]],
                _ => vec![[0.0; 2], [1e-6; 2], [0.8; 2], [30.0; 2], [1e6; 2]],
            };
            for s in values {
                out.push(Lobe::new(kind, f, s).unwrap());
            }
        }
        out
    }

    #[test]
    fn sampling_matches_pdf() {
        use rayon::prelude::*;
        let results: Vec<String> = sampling_cases()
            .par_iter()
            .enumerate()
            .filter_map(|(i, lobe)| {
                let (chi2, bins) = chi_square(lobe, lobe, 100_000, 17 + i as u64);
                let dof = (bins - 1) as f64;
                // 6 standard deviations above the mean of χ²(dof)
                (chi2 > dof + 6.0 * (2.0 * dof).sqrt() || bins < 40).then(|| {
                    format!(
                        "{} {:?}: χ² = {chi2:.1} over {bins} bins",
                        lobe.kind, lobe.sharpness
                    )
                })
            })
            .collect();
        assert!(results.is_empty(), "{}", results.join("\n"));
    }

    #[test]
    fn chi_square_detects_wrong_sampler() {
        let f = Frame::from_axis([0.0, 1.0, 0.0]);
        for (kind, s, wrong) in [
            (LobeKind::Vmf, [30.0; 2], [33.0; 2]),
            (LobeKind::Cosine, [10.0; 2], [11.0; 2]),
            (LobeKind::CosineAniso, [10.0, 50.0], [50.0, 10.0]),
            (LobeKind::BeckmannAniso, [10.0, 50.0], [12.0, 50.0]),
            (LobeKind::GaussianA, [5.0; 2], [5.5; 2]),
        ] {
            let lobe = Lobe::new(kind, f, s).unwrap();
            let other = Lobe::new(kind, f, wrong).unwrap();
            let (chi2, bins) = chi_square(&lobe, &other, 100_000, 5);
            let dof = (bins - 1) as f64;
            assert!(
                chi2 > dof + 10.0 * (2.0 * dof).sqrt(),
                "{kind}: χ² = {chi2}"
            );
        }
    }

    /// ln_pdf is finite inside the domain at the extremes of every range (pole, grazing, antipode), -∞ outside,
    /// never NaN, and agrees with ln(pdf) where pdf is a normal number.
    #[test]
    fn ln_pdf_is_stable_at_extremes() {
        let f = Frame::new([0.2, 0.3, -0.93], [0.0, 1.0, 0.0]).unwrap();
        let mut dirs = Vec::new();
        for &t in &[
            0.0f64,
            1e-300,
            1e-200,
            1e-30,
            1e-16,
            1e-8,
            1e-3,
            0.5,
            1.0 - 1e-9,
            1.0 - 1e-16,
        ] {
            for &phi in &[0.0, 0.7, PI / 2.0] {
                let st = (t * (2.0 - t)).sqrt();
                dirs.push((true, [st * f64::cos(phi), st * f64::sin(phi), 1.0 - t]));
            }
        }
        dirs.push((true, [1.0, 0.0, 1e-300]));
        dirs.push((true, [0.0, 1.0, 1e-160]));
        for kind in LobeKind::ALL {
            let (lo, hi) = kind.sharpness_range();
            for s in [lo, lo.max(1e-300), 1.0, hi] {
                for s1 in [s, lo, hi] {
                    let lobe = Lobe::new(kind, f, [s, s1]).unwrap();
                    for &(inside, l) in &dirs {
                        let d = f.to_world(l);
                        let lp = lobe.ln_pdf(d);
                        assert!(!lp.is_nan(), "{kind} {:?} {l:?}: NaN", lobe.sharpness);
                        assert!(lp < f64::INFINITY, "{kind} {l:?}: +inf");
                        // grazing directions of hemispherical lobes can round to the horizon (-inf is exact there)
                        let grazing = l[2] < 1e-100;
                        if inside && !grazing {
                            assert!(lp.is_finite(), "{kind} {:?} {l:?}: {lp}", lobe.sharpness);
                        }
                        let p = lobe.pdf(d);
                        assert!(p.is_finite() && p >= 0.0);
                        if p > 1e-300 {
                            assert!((p.ln() - lp).abs() <= 1e-12 * lp.abs().max(1.0));
                        }
                    }
                    // below the horizon and the antipode
                    let below = f.to_world([0.6, 0.0, -0.8]);
                    let anti = f.to_world([0.0, 0.0, -1.0]);
                    if kind.is_hemispherical() {
                        assert_eq!(lobe.ln_pdf(below), f64::NEG_INFINITY);
                        assert_eq!(lobe.pdf(anti), 0.0);
                    } else {
                        assert!(lobe.ln_pdf(anti).is_finite(), "vmf antipode at κ = {s}");
                    }
                    assert_eq!(lobe.ln_pdf([0.0; 3]), f64::NEG_INFINITY);
                    assert_eq!(lobe.pdf([f64::NAN, 0.0, 1.0]), 0.0);
                }
            }
        }
    }

    /// Closed-form values at the pole and the small/large-sharpness limits.
    #[test]
    fn limits_and_peak_values() {
        let f = Frame::from_axis([0.0, 0.0, 1.0]);
        let at = |kind, s: f64, d| Lobe::new(kind, f, [s, s]).unwrap().pdf(d);
        let pole = [0.0, 0.0, 1.0];
        // vMF κ → 0 is uniform 1/(4π); κ = 1e-9 differs by ~κ
        assert!((at(LobeKind::Vmf, 0.0, [0.0, 0.0, -1.0]) - 1.0 / (4.0 * PI)).abs() < 1e-16);
        assert!((at(LobeKind::Vmf, 1e-9, pole) / (1.0 / (4.0 * PI)) - 1.0).abs() < 3e-9);
        // vMF κ = 1e6 at the pole: κ/(2π) without overflow
        assert!((at(LobeKind::Vmf, 1e6, pole) / (1e6 / (2.0 * PI)) - 1.0).abs() < 1e-14);
        // κ/(4π sinh κ) e^{κ cos θ} agrees with the stable form where it does not overflow
        let k: f64 = 3.0;
        let d = [0.6, 0.0, 0.8];
        let naive = k / (4.0 * PI * k.sinh()) * (k * 0.8).exp();
        assert!((at(LobeKind::Vmf, k, d) / naive - 1.0).abs() < 1e-14);
        // Gaussian A λ → 0 is the clamped cosine cos θ / π
        assert!((at(LobeKind::GaussianA, 0.0, d) - 0.8 / PI).abs() < 1e-16);
        assert!((at(LobeKind::GaussianA, 1e6, pole) / (1e6 / PI) - 1.0).abs() < 1e-14);
        // cosine λ = 0 is uniform 1/(2π), including on the horizon
        assert!((at(LobeKind::Cosine, 0.0, [1.0, 0.0, 0.0]) - 1.0 / (2.0 * PI)).abs() < 1e-16);
        assert_eq!(at(LobeKind::Cosine, 2.0, [1.0, 0.0, 0.0]), 0.0);
        // Beckmann at the pole: 1/(π λ²)
        assert!((at(LobeKind::Beckmann, 1e-3, pole) / (1e6 / PI) - 1.0).abs() < 1e-14);
        // anisotropic kinds with α = β equal the isotropic ones
        for (iso, aniso, s, s2) in [
            (LobeKind::Cosine, LobeKind::CosineAniso, 7.0, 7.0),
            (LobeKind::Beckmann, LobeKind::BeckmannAniso, 0.5, 4.0),
        ] {
            let a = Lobe::new(iso, f, [s, s]).unwrap();
            let b = Lobe::new(aniso, f, [s2, s2]).unwrap();
            for d in [[0.3, 0.4, 0.866], [0.0, 0.6, 0.8], [0.9, 0.0, 0.43]] {
                assert!((a.pdf(d) / b.pdf(d) - 1.0).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn samples_stay_in_domain_at_extreme_variates() {
        let f = Frame::new([0.0, 0.6, 0.8], [1.0, 0.0, 0.0]).unwrap();
        let us = [
            0.0,
            1e-300,
            1e-17,
            0.5,
            1.0 - 1e-16,
            1.0,
            2.0,
            -1.0,
            f64::NAN,
        ];
        for kind in LobeKind::ALL {
            let (lo, hi) = kind.sharpness_range();
            for s in [lo, 1.0, hi] {
                for s1 in [lo, hi] {
                    let lobe = Lobe::new(kind, f, [s, s1]).unwrap();
                    for &u0 in &us {
                        for &u1 in &us {
                            let d = lobe.sample([u0, u1]);
                            assert!((norm(d) - 1.0).abs() < 1e-12, "{kind} {s} {u0} {u1}: {d:?}");
                            if kind.is_hemispherical() {
                                assert!(f.to_local(d)[2] >= -1e-15, "{kind}: {d:?}");
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn frames() {
        let mut rng = Rng::new(3);
        for i in 0..2000 {
            let v = [
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
            ];
            let v = if i < 4 {
                [
                    [0.0, 0.0, 1.0],
                    [0.0, 0.0, -1.0],
                    [1.0, 0.0, 0.0],
                    [0.0, -1e-30, -1.0],
                ][i]
            } else {
                v
            };
            let f = Frame::from_axis(v);
            assert!(f.is_orthonormal(1e-14), "{v:?}: {f:?}");
            let n = scale(v, 1.0 / norm(v));
            assert!((dot(f.axis, n) - 1.0).abs() < 1e-15);
            let g = Frame::new(v, [1.0, 2.0, 3.0]).unwrap();
            assert!(g.is_orthonormal(1e-14));
            let l = [0.3, -0.4, 0.866];
            let back = g.to_local(g.to_world(l));
            assert!(l.iter().zip(&back).all(|(a, b)| (a - b).abs() < 1e-14));
        }
        assert!(matches!(
            Frame::new([0.0; 3], [1.0, 0.0, 0.0]),
            Err(LobeError::BadAxis(_))
        ));
        assert!(matches!(
            Frame::new([0.0, 0.0, 1.0], [0.0, 0.0, 2.0]),
            Err(LobeError::BadTangent(_))
        ));
        assert!(matches!(
            Frame::new([0.0, 0.0, 1.0], [f64::NAN, 0.0, 0.0]),
            Err(LobeError::BadTangent(_))
        ));
        let f = Frame::new([0.0, 0.0, 1.0], [1.0, 1.0, 0.5]).unwrap();
        assert!((f.tangent[0] - f.tangent[1]).abs() < 1e-16 && f.tangent[2] == 0.0);
        assert_eq!(
            f.bitangent.map(|v| (v * 1e12).round()),
            [
                -0.7071067811865476e12f64.round(),
                0.7071067811865476e12f64.round(),
                0.0
            ]
        );
    }

    #[test]
    fn names_and_validation() {
        for kind in LobeKind::ALL {
            assert_eq!(kind.name().parse::<LobeKind>().unwrap(), kind);
        }
        let e = "gauss".parse::<LobeKind>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown lobe 'gauss' (known: cosine, cosine-aniso, beckmann, beckmann-aniso, vmf, gaussian-a)"
        );
        let f = Frame::from_axis([0.0, 0.0, 1.0]);
        let err = |kind, s| Lobe::new(kind, f, s).unwrap_err();
        assert!(matches!(
            err(LobeKind::Vmf, [f64::NAN, 0.0]),
            LobeError::NonFiniteSharpness { .. }
        ));
        assert!(matches!(
            err(LobeKind::Vmf, [-1.0, 0.0]),
            LobeError::SharpnessOutOfRange { .. }
        ));
        assert!(matches!(
            err(LobeKind::Vmf, [2e6, 0.0]),
            LobeError::SharpnessOutOfRange { .. }
        ));
        assert!(matches!(
            err(LobeKind::Beckmann, [0.0, 0.0]),
            LobeError::SharpnessOutOfRange { .. }
        ));
        assert!(matches!(
            err(LobeKind::CosineAniso, [1.0, f64::INFINITY]),
            LobeError::NonFiniteSharpness { .. }
        ));
        assert!(matches!(
            err(LobeKind::BeckmannAniso, [1.0, 0.0]),
            LobeError::SharpnessOutOfRange { .. }
        ));
        // isotropic kinds ignore [1]
        assert_eq!(
            Lobe::new(LobeKind::Vmf, f, [2.0, -5.0]).unwrap().sharpness,
            [2.0, 2.0]
        );
        let mut skew = f;
        skew.tangent = [1.0, 0.1, 0.0];
        assert_eq!(
            Lobe::new(LobeKind::Vmf, skew, [1.0; 2]).unwrap_err(),
            LobeError::FrameNotOrthonormal
        );
        let mut left = f;
        left.bitangent = [0.0, -1.0, 0.0];
        assert_eq!(
            Lobe::new(LobeKind::Vmf, left, [1.0; 2]).unwrap_err(),
            LobeError::FrameNotOrthonormal
        );
        let mut long = f;
        long.axis = [0.0, 0.0, 2.0];
        assert!(matches!(
            Lobe::new(LobeKind::Vmf, long, [1.0; 2]).unwrap_err(),
            LobeError::BadAxis(_)
        ));
        assert!(matches!(
            Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0; 3]), [1.0; 2]).unwrap_err(),
            LobeError::BadAxis(_)
        ));
        for e in [
            err(LobeKind::Vmf, [-1.0, 0.0]),
            LobeError::FrameNotOrthonormal,
            LobeError::BadTangent([0.0; 3]),
        ] {
            assert!(!e.to_string().contains('\n'));
        }
    }
}

/// A [`Lobe`] with its log-normalization precomputed: the same density as [`Lobe::ln_pdf`] for unit
/// directions, without the normalization of the direction and of the lobe at every call.
///
/// ```
/// use sfr_core::lobes::{Frame, Lobe, LobeKind};
/// let lobe = Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0, 0.0, 1.0]), [20.0, 20.0])?;
/// let fast = lobe.prepared();
/// let d = [0.6, 0.0, 0.8];
/// assert!((fast.ln_pdf_unit(d) - lobe.ln_pdf(d)).abs() < 1e-13);
/// # Ok::<(), sfr_core::lobes::LobeError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedLobe {
    /// The lobe.
    pub lobe: Lobe,
    /// [`Lobe::ln_normalization`].
    pub ln_normalization: f64,
}

impl PreparedLobe {
    /// `ln pdf(d)` for a unit direction `d` (not checked: other vectors give unspecified values).
    #[inline]
    pub fn ln_pdf_unit(&self, d: [f64; 3]) -> f64 {
        self.lobe
            .ln_pdf_local_with(self.lobe.frame.to_local(d), self.ln_normalization)
    }
}
