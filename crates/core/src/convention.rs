//! Conversion of real SH coefficient vectors between sfr's convention and other libraries'.
//!
//! sfr's `sh` (docs/BASES.md): orthonormal on the sphere, **with** the Condon-Shortley phase (so
//! `y_1^1 = -√(3/4π) x`), index `l² + l + m`, cos(|m|φ) for `m > 0` and sin(|m|φ) for `m < 0`. Every convention
//! here uses the same functions up to a factor per `(l, m)`: `y_lm^{other} = s_lm y_lm^{sfr}`, so that the same
//! function has `c_lm^{sfr} = s_lm c_lm^{other}`. The factors:
//!
//! | convention | `s_lm` | used by |
//! |---|---|---|
//! | `orthonormal-cs` ([`ShConvention::SFR`]) | 1 | sfr, scipy `sph_harm_y` made real, Wikipedia's table with CS |
//! | `orthonormal` | `(-1)^m` | Sloan's "Stupid SH Tricks", google/spherical-harmonics, Ivanic-Ruedenberg |
//! | `4pi`, `4pi-cs` | `√(4π)` (times `(-1)^m` without CS) | geodesy's "4π-normalized" (∫ y² dω = 4π) |
//! | `schmidt`, `schmidt-cs` | `√(4π/(2l+1))` (times `(-1)^m` without CS) | geomagnetism's semi-normalized (∫ y² dω = 4π/(2l+1)) |
//! | `sphericart` | `(-1)^m` | sphericart's normalized real SH |
//! | `threejs` | `(-1)^m ρ_lm` (degree 2 only) | three.js `SphericalHarmonics3` |
//!
//! **sphericart** (lab-cosmo/sphericart, docs "What sphericart computes"): `Ỹ_l^m = F_l^{|m|} Q_l^{|m|}(z, r)`
//! times `s_{|m|}` (m < 0), `1/√2` (m = 0), `c_m` (m > 0), with `F_l^m = (-1)^m √((2l+1)/(2π) (l-m)!/(l+m)!)`;
//! the `(-1)^m` cancels the Condon-Shortley phase of `P_l^m`, so `Y_1^1 = +0.4886 x` (its hard-coded `l = 1`
//! macro), stored at `l(l+1) + m`. The default "scaled" functions are `r^l Y`, equal on unit directions.
//!
//! **three.js** (`SphericalHarmonics3.getAt`): nine `Vector3` coefficients multiplying `0.282095`,
//! `0.488603 y`, `0.488603 z`, `0.488603 x`, `1.092548 xy`, `1.092548 yz`, `0.315392 (3z² - 1)`, `1.092548 xz`,
//! `0.546274 (x² - y²)`: the orthonormal functions without CS in sfr's order, with constants rounded to six
//! digits. The conversion folds in `ρ_lm = (rounded constant) / (exact constant)` (a relative 1e-6 or less) so
//! that the converted expansion evaluates to exactly what `getAt` computes. Directions are taken as the same
//! `(x, y, z)` on both sides: three.js scenes are y-up, sfr's maps are z-up, so a caller mapping a three.js
//! world direction into sfr's frame rotates the expansion (see [`crate::rotation::ShRotation`]).
//!
//! ```
//! use sfr_core::convention::ShConvention;
//! // sfr's y_1^1 = -√(3/4π) x is +√(3/4π) x in the convention without the Condon-Shortley phase
//! let mut c = [0.0, 0.0, 0.0, 1.0];
//! ShConvention::Orthonormal { condon_shortley: false }.from_sfr(&mut c)?;
//! assert_eq!(c, [0.0, 0.0, 0.0, -1.0]);
//! # Ok::<(), sfr_core::convention::ConventionError>(())
//! ```

use core::f64::consts::PI;
use core::fmt;
use core::str::FromStr;

/// A real-SH coefficient convention ([module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ShConvention {
    /// Orthonormal, with or without the Condon-Shortley phase.
    Orthonormal {
        /// Whether `(-1)^m` is part of the functions.
        condon_shortley: bool,
    },
    /// 4π-normalized: `∫ y² dω = 4π`.
    FourPi {
        /// Whether `(-1)^m` is part of the functions.
        condon_shortley: bool,
    },
    /// Schmidt semi-normalized: `∫ y² dω = 4π/(2l+1)`.
    Schmidt {
        /// Whether `(-1)^m` is part of the functions.
        condon_shortley: bool,
    },
    /// sphericart's normalized real SH.
    Sphericart,
    /// three.js `SphericalHarmonics3` (degree 2, nine coefficients).
    ThreeJs,
}

/// Why a conversion failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ConventionError {
    /// The slice is not `(L+1)²` coefficients.
    CoefficientCount(usize),
    /// The convention exists at other degrees only (three.js: 2).
    DegreeNotSupported {
        /// The convention.
        convention: ShConvention,
        /// The degree of the coefficients given.
        degree: u32,
    },
    /// No convention has this name.
    Unknown(String),
}

impl fmt::Display for ConventionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConventionError::CoefficientCount(n) => {
                write!(f, "{n} coefficients are not a whole SH expansion ((L+1)²)")
            }
            ConventionError::DegreeNotSupported { convention, degree } => write!(
                f,
                "the '{}' convention has degree 2 only, not {degree}",
                convention.name()
            ),
            ConventionError::Unknown(name) => write!(
                f,
                "unknown SH convention '{}' (expected one of: {})",
                crate::text::shorten(name),
                ShConvention::ALL.map(ShConvention::name).join(", ")
            ),
        }
    }
}

impl std::error::Error for ConventionError {}

/// three.js's rounded constants, in sfr's order (degree 2).
const THREEJS: [f64; 9] = [
    0.282095, 0.488603, 0.488603, 0.488603, 1.092548, 1.092548, 0.315392, 1.092548, 0.546274,
];

impl ShConvention {
    /// sfr's own: orthonormal with the Condon-Shortley phase.
    pub const SFR: ShConvention = ShConvention::Orthonormal {
        condon_shortley: true,
    };

    /// Every convention.
    pub const ALL: [ShConvention; 8] = [
        ShConvention::SFR,
        ShConvention::Orthonormal {
            condon_shortley: false,
        },
        ShConvention::FourPi {
            condon_shortley: false,
        },
        ShConvention::FourPi {
            condon_shortley: true,
        },
        ShConvention::Schmidt {
            condon_shortley: false,
        },
        ShConvention::Schmidt {
            condon_shortley: true,
        },
        ShConvention::Sphericart,
        ShConvention::ThreeJs,
    ];

    /// The name used by the CLI: `orthonormal-cs`, `orthonormal`, `4pi`, `4pi-cs`, `schmidt`, `schmidt-cs`,
    /// `sphericart`, `threejs`.
    pub const fn name(self) -> &'static str {
        match self {
            ShConvention::Orthonormal {
                condon_shortley: true,
            } => "orthonormal-cs",
            ShConvention::Orthonormal { .. } => "orthonormal",
            ShConvention::FourPi {
                condon_shortley: false,
            } => "4pi",
            ShConvention::FourPi { .. } => "4pi-cs",
            ShConvention::Schmidt {
                condon_shortley: false,
            } => "schmidt",
            ShConvention::Schmidt { .. } => "schmidt-cs",
            ShConvention::Sphericart => "sphericart",
            ShConvention::ThreeJs => "threejs",
        }
    }

    /// `s_lm`, with `y_lm^{self} = s_lm y_lm^{sfr}` (at index `k = l² + l + m`).
    pub fn factor(self, l: u32, m: i32) -> f64 {
        let flip = if m.unsigned_abs() % 2 == 1 { -1.0 } else { 1.0 };
        let cs = |condon_shortley: bool| if condon_shortley { 1.0 } else { flip };
        match self {
            ShConvention::Orthonormal { condon_shortley } => cs(condon_shortley),
            ShConvention::FourPi { condon_shortley } => (4.0 * PI).sqrt() * cs(condon_shortley),
            ShConvention::Schmidt { condon_shortley } => {
                (4.0 * PI / f64::from(2 * l + 1)).sqrt() * cs(condon_shortley)
            }
            ShConvention::Sphericart => flip,
            ShConvention::ThreeJs => {
                let k = ((l * l + l) as i32 + m) as usize;
                flip * THREEJS[k] / exact_no_cs_constant(l, m)
            }
        }
    }

    fn check(self, coefs: &[f64]) -> Result<(), ConventionError> {
        let n = coefs.len();
        let l1 = n.isqrt();
        if l1 == 0 || l1 * l1 != n {
            return Err(ConventionError::CoefficientCount(n));
        }
        if self == ShConvention::ThreeJs && l1 != 3 {
            return Err(ConventionError::DegreeNotSupported {
                convention: self,
                degree: (l1 - 1) as u32,
            });
        }
        Ok(())
    }

    /// Converts one channel of coefficients in this convention to sfr's, in place: `c ← s_lm c`.
    pub fn to_sfr(self, coefs: &mut [f64]) -> Result<(), ConventionError> {
        self.check(coefs)?;
        for (k, c) in coefs.iter_mut().enumerate() {
            let (l, m) = lm(k);
            *c *= self.factor(l, m);
        }
        Ok(())
    }

    /// Converts one channel of sfr's coefficients to this convention, in place: `c ← c / s_lm`.
    #[allow(
        clippy::wrong_self_convention,
        reason = "converts coefficients from sfr's convention into self's; the convention is Copy"
    )]
    pub fn from_sfr(self, coefs: &mut [f64]) -> Result<(), ConventionError> {
        self.check(coefs)?;
        for (k, c) in coefs.iter_mut().enumerate() {
            let (l, m) = lm(k);
            *c /= self.factor(l, m);
        }
        Ok(())
    }
}

impl fmt::Display for ShConvention {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ShConvention {
    type Err = ConventionError;
    fn from_str(s: &str) -> Result<ShConvention, ConventionError> {
        let s = s.trim();
        if s == "sfr" {
            return Ok(ShConvention::SFR);
        }
        ShConvention::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| ConventionError::Unknown(s.to_string()))
    }
}

/// (l, m) of index `k = l² + l + m`.
fn lm(k: usize) -> (u32, i32) {
    let l = k.isqrt();
    (l as u32, k as i32 - (l * l + l) as i32)
}

/// The exact constant of three.js's degree-2 polynomials for the orthonormal functions without CS.
fn exact_no_cs_constant(l: u32, m: i32) -> f64 {
    match (l, m) {
        (0, _) => 0.5 / PI.sqrt(),
        (1, _) => (3.0 / (4.0 * PI)).sqrt(),
        (2, 0) => 0.25 * (5.0 / PI).sqrt(),
        (2, 2) => 0.25 * (15.0 / PI).sqrt(),
        _ => 0.5 * (15.0 / PI).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Basis, Family};

    /// `P_l^m(z)` with the Condon-Shortley phase, `m >= 0`, written out from its definition's recurrence
    /// (independent of sfr's evaluators): `P_m^m = (-1)^m (2m-1)!! (1-z²)^{m/2}`,
    /// `P_{m+1}^m = (2m+1) z P_m^m`, `(l-m) P_l^m = (2l-1) z P_{l-1}^m - (l+m-1) P_{l-2}^m`.
    fn legendre_cs(l: u32, m: u32, z: f64) -> f64 {
        let mut pmm = 1.0;
        for k in 1..=m {
            pmm *= -f64::from(2 * k - 1) * (1.0 - z * z).sqrt();
        }
        if l == m {
            return pmm;
        }
        let mut p1 = f64::from(2 * m + 1) * z * pmm;
        let mut p0 = pmm;
        for ll in m + 2..=l {
            let p2 =
                (f64::from(2 * ll - 1) * z * p1 - f64::from(ll + m - 1) * p0) / f64::from(ll - m);
            p0 = p1;
            p1 = p2;
        }
        p1
    }

    fn factorial_ratio(l: u32, m: u32) -> f64 {
        // (l-m)! / (l+m)!
        (l - m + 1..=l + m).map(|k| 1.0 / f64::from(k)).product()
    }

    /// A convention's function `(l, m)` at `d`, from its documented formula.
    fn other(conv: ShConvention, l: u32, m: i32, d: [f64; 3]) -> f64 {
        let [x, y, z] = d;
        let a = m.unsigned_abs();
        let phi = y.atan2(x);
        let trig = if m > 0 {
            (f64::from(a) * phi).cos()
        } else if m < 0 {
            (f64::from(a) * phi).sin()
        } else {
            1.0
        };
        let p = legendre_cs(l, a, z);
        let two = if m == 0 { 1.0 } else { 2.0 };
        let no_cs = if a % 2 == 1 { -1.0 } else { 1.0 };
        let ratio = factorial_ratio(l, a);
        let lf = f64::from(2 * l + 1);
        match conv {
            ShConvention::Orthonormal { condon_shortley } => {
                let s = if condon_shortley { 1.0 } else { no_cs };
                s * (two * lf / (4.0 * PI) * ratio).sqrt() * p * trig
            }
            ShConvention::FourPi { condon_shortley } => {
                let s = if condon_shortley { 1.0 } else { no_cs };
                s * (two * lf * ratio).sqrt() * p * trig
            }
            ShConvention::Schmidt { condon_shortley } => {
                let s = if condon_shortley { 1.0 } else { no_cs };
                s * (two * ratio).sqrt() * p * trig
            }
            ShConvention::Sphericart => {
                // F_l^{|m|} Q_l^{|m|} × (s_{|m|}, 1/√2, c_m) on the unit sphere, F with (-1)^m
                let f = no_cs * (lf / (2.0 * PI) * ratio).sqrt();
                let t = if m == 0 { 1.0 / 2f64.sqrt() } else { trig };
                f * p * t
            }
            ShConvention::ThreeJs => {
                let v = [
                    0.282095,
                    0.488603 * y,
                    0.488603 * z,
                    0.488603 * x,
                    1.092548 * (x * y),
                    1.092548 * (y * z),
                    0.315392 * (3.0 * z * z - 1.0),
                    1.092548 * (x * z),
                    0.546274 * (x * x - y * y),
                ];
                v[((l * l + l) as i32 + m) as usize]
            }
        }
    }

    #[test]
    fn every_conversion_evaluates_to_the_same_function() {
        let mut seed = 17u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for conv in ShConvention::ALL {
            let degree = if conv == ShConvention::ThreeJs { 2 } else { 5 };
            let basis = Basis::new(Family::Sh, degree).unwrap();
            let sfr: Vec<f64> = (0..basis.len()).map(|_| 2.0 * rand() - 1.0).collect();
            let mut theirs = sfr.clone();
            conv.from_sfr(&mut theirs).unwrap();
            let mut back = theirs.clone();
            conv.to_sfr(&mut back).unwrap();
            for (a, b) in back.iter().zip(&sfr) {
                assert!((a - b).abs() < 1e-15 * b.abs().max(1.0));
            }
            let mut vals = vec![0.0; basis.len()];
            for _ in 0..50 {
                let z = 2.0 * rand() - 1.0;
                let phi = 2.0 * PI * rand();
                let s = (1.0 - z * z).sqrt();
                let d = [s * phi.cos(), s * phi.sin(), z];
                basis.eval(d, &mut vals).unwrap();
                let ours: f64 = sfr.iter().zip(&vals).map(|(c, y)| c * y).sum();
                let them: f64 = theirs
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        let (l, m) = lm(k);
                        c * other(conv, l, m, d)
                    })
                    .sum();
                assert!(
                    (ours - them).abs() < 1e-13,
                    "{conv}: {ours} vs {them} at {d:?}"
                );
            }
            // the conversion matters (except for the identity): without it the values differ
            if conv != ShConvention::SFR {
                let d = [0.48, 0.6, 0.64];
                basis.eval(d, &mut vals).unwrap();
                let wrong: f64 = sfr
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        let (l, m) = lm(k);
                        c * other(conv, l, m, d)
                    })
                    .sum();
                let ours: f64 = sfr.iter().zip(&vals).map(|(c, y)| c * y).sum();
                assert!((ours - wrong).abs() > 1e-9, "{conv}");
            }
        }
    }

    #[test]
    fn names_parse_and_errors_name_the_problem() {
        for conv in ShConvention::ALL {
            assert_eq!(conv.name().parse::<ShConvention>(), Ok(conv));
        }
        assert_eq!("sfr".parse::<ShConvention>(), Ok(ShConvention::SFR));
        let e = "octave".parse::<ShConvention>().unwrap_err();
        assert!(e.to_string().contains("octave") && e.to_string().contains("threejs"));
        let mut c = vec![0.0; 16];
        assert!(matches!(
            ShConvention::ThreeJs.to_sfr(&mut c),
            Err(ConventionError::DegreeNotSupported { degree: 3, .. })
        ));
        assert!(ShConvention::SFR.to_sfr(&mut c[..5]).is_err());
        assert!(ShConvention::SFR.to_sfr(&mut []).is_err());
    }
}
