//! Convolution of SH expansions with zonal (rotationally symmetric) kernels: irradiance, glossy prefiltering,
//! vMF smoothing.
//!
//! **Normalization.** A zonal kernel is a function `k(t)` of `t = cos θ = n·ω`. Its convolution with `f` is
//! `(f * k)(n) = ∫_{S²} f(ω) k(n·ω) dω`. Writing `k(t) = Σ_l k_l Y_l^0(t)` with `Y_l^0 = √((2l+1)/4π) P_l(t)`
//! (its zonal coefficients `k_l`), the Funk-Hecke theorem gives
//!
//! ```text
//! (f * k)_lm = λ_l f_lm,   λ_l = √(4π/(2l+1)) k_l = 2π ∫_{-1}^{1} k(t) P_l(t) dt
//! ```
//!
//! (Ramamoorthi and Hanrahan, "An Efficient Representation for Irradiance Environment Maps", SIGGRAPH 2001,
//! eq. 7, write `λ_l` as `Â_l`). A [`ZonalKernel`] stores the `λ_l` ("eigenvalues"); [`ZonalKernel::coefficient`]
//! gives `k_l`. Built-in kernels:
//!
//! - [`ZonalKernel::clamped_cosine`]: `k(t) = max(0, t)`, so `f * k` is the irradiance of radiance `f`:
//!   `λ_0 = π`, `λ_1 = 2π/3`, `λ_2 = π/4`, `λ_l = 0` for odd `l > 1`, and for even `l >= 2`
//!   `λ_l = 2π (-1)^{l/2-1} / ((l+2)(l-1)) · l! / (2^l ((l/2)!)²)` (Ramamoorthi-Hanrahan eq. 8).
//! - [`ZonalKernel::phong`]: the normalized Phong lobe `k(t) = (n+1)/(2π) max(0, t)^n` (`∫ k dω = 1`), with
//!   `λ_l = (n+1) J_l(n)`, `J_l(n) = ∫_0^1 t^n P_l(t) dt` from `J_0 = 1/(n+1)`, `J_1 = 1/(n+2)`,
//!   `J_l = (n-l+2)/(n+l+1) J_{l-2}` (exact for any real `n >= 0`).
//! - [`ZonalKernel::vmf`]: the von Mises-Fisher density `k(t) = κ / (4π sinh κ) e^{κt}` (`∫ k dω = 1`), with
//!   `λ_l = I_{l+1/2}(κ) / I_{1/2}(κ)`, a product of ratios `ρ_ν = I_ν/I_{ν-1}` from the backward continued
//!   fraction `ρ_ν = 1 / (2ν/κ + ρ_{ν+1})`, stable for every `κ` and `l`.
//! - [`ZonalKernel::from_angle_fn`]: any kernel given as a function of the angle θ, projected by
//!   Gauss-Legendre quadrature in `cos θ`.
//!
//! ```
//! use sfr_core::convolution::ZonalKernel;
//! // the irradiance of a constant radiance L is π L
//! let l = 2.0;
//! let mut f = vec![0.0; 9];
//! f[0] = l * (4.0 * std::f64::consts::PI).sqrt(); // L = f_00 Y_00
//! ZonalKernel::clamped_cosine(2).apply(&mut f, 1)?;
//! let e = f[0] / (4.0 * std::f64::consts::PI).sqrt();
//! assert!((e - std::f64::consts::PI * l).abs() < 1e-14);
//! # Ok::<(), sfr_core::convolution::ConvolutionError>(())
//! ```

use crate::expansion::FittedBasis;
use crate::family::Family;
use crate::quadrature::gauss_legendre;
use core::f64::consts::PI;
use core::fmt;

/// Why a kernel could not be built or applied.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ConvolutionError {
    /// A kernel parameter (`κ`, the Phong exponent) is NaN, infinite, negative or beyond its supported range.
    BadParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The accepted range.
        range: &'static str,
    },
    /// A kernel coefficient (given or computed) is NaN or infinite.
    NonFiniteKernel {
        /// The band.
        l: u32,
    },
    /// No coefficients were given.
    EmptyKernel,
    /// The expansion has bands the kernel does not define.
    KernelTooShort {
        /// The kernel's highest band.
        kernel_degree: u32,
        /// The expansion's degree.
        degree: u32,
    },
    /// The coefficient slice is not `channels` whole SH expansions.
    CoefficientCount {
        /// Length of the slice.
        len: usize,
        /// Channels given.
        channels: usize,
    },
    /// Convolution is defined on the sphere only (`sh`).
    WrongFamily(Family),
}

impl fmt::Display for ConvolutionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConvolutionError::BadParameter { name, value, range } => {
                write!(f, "kernel parameter {name} = {value} is outside {range}")
            }
            ConvolutionError::NonFiniteKernel { l } => {
                write!(f, "the kernel's coefficient of band {l} is not finite")
            }
            ConvolutionError::EmptyKernel => f.write_str("the kernel has no coefficients"),
            ConvolutionError::KernelTooShort {
                kernel_degree,
                degree,
            } => write!(
                f,
                "the kernel is defined up to band {kernel_degree}, the expansion has degree {degree}"
            ),
            ConvolutionError::CoefficientCount { len, channels } => write!(
                f,
                "{len} coefficients are not {channels} channel(s) of an SH expansion"
            ),
            ConvolutionError::WrongFamily(family) => write!(
                f,
                "zonal convolution is defined for 'sh' on the sphere, not '{family}'"
            ),
        }
    }
}

impl std::error::Error for ConvolutionError {}

/// A zonal kernel by its Funk-Hecke eigenvalues `λ_l = √(4π/(2l+1)) k_l`, `l = 0..=degree`.
#[derive(Clone, Debug, PartialEq)]
pub struct ZonalKernel {
    eigenvalues: Vec<f64>,
}

/// The largest `κ` [`ZonalKernel::vmf`] accepts (its continued fraction takes ~κ steps).
pub const MAX_KAPPA: f64 = 1e8;

impl ZonalKernel {
    /// From eigenvalues `λ_l` (the factors applied to band `l`).
    pub fn from_eigenvalues(eigenvalues: Vec<f64>) -> Result<ZonalKernel, ConvolutionError> {
        if eigenvalues.is_empty() {
            return Err(ConvolutionError::EmptyKernel);
        }
        if let Some(l) = eigenvalues.iter().position(|v| !v.is_finite()) {
            return Err(ConvolutionError::NonFiniteKernel { l: l as u32 });
        }
        Ok(ZonalKernel { eigenvalues })
    }

    /// From zonal coefficients `k_l` of `k(t) = Σ k_l Y_l^0(t)`.
    pub fn from_coefficients(k: &[f64]) -> Result<ZonalKernel, ConvolutionError> {
        ZonalKernel::from_eigenvalues(
            k.iter()
                .enumerate()
                .map(|(l, k)| (4.0 * PI / (2 * l + 1) as f64).sqrt() * k)
                .collect(),
        )
    }

    /// The clamped cosine `max(0, t)` (irradiance), bands `0..=degree`, from the exact recurrence of
    /// [`ZonalKernel::phong`] (`λ_l = 2π J_l(1)`); equal to Ramamoorthi-Hanrahan's closed form
    /// ([`clamped_cosine_eigenvalue`]) to rounding.
    ///
    /// ```
    /// use sfr_core::convolution::ZonalKernel;
    /// use std::f64::consts::PI;
    /// let k = ZonalKernel::clamped_cosine(4);
    /// assert!((k.eigenvalue(0) - PI).abs() < 1e-15 && (k.eigenvalue(2) - PI / 4.0).abs() < 1e-15);
    /// assert_eq!(k.eigenvalue(3), 0.0);
    /// ```
    pub fn clamped_cosine(degree: u32) -> ZonalKernel {
        ZonalKernel {
            eigenvalues: power_moments(1.0, degree)
                .into_iter()
                .map(|j| 2.0 * PI * j)
                .collect(),
        }
    }

    /// The normalized Phong lobe `(n+1)/(2π) max(0, t)^n` of real exponent `n` in `[0, 1e6]`.
    pub fn phong(exponent: f64, degree: u32) -> Result<ZonalKernel, ConvolutionError> {
        if !(0.0..=1e6).contains(&exponent) {
            return Err(ConvolutionError::BadParameter {
                name: "phong exponent",
                value: exponent,
                range: "[0, 1e6]",
            });
        }
        ZonalKernel::from_eigenvalues(
            power_moments(exponent, degree)
                .into_iter()
                .map(|j| (exponent + 1.0) * j)
                .collect(),
        )
    }

    /// The von Mises-Fisher density of sharpness `κ` in `[0, MAX_KAPPA]`: `λ_l = I_{l+1/2}(κ)/I_{1/2}(κ)`
    /// (`λ_0 = 1`; `κ = 0` is the uniform density, `λ_l = 0` for `l > 0`).
    ///
    /// ```
    /// use sfr_core::convolution::ZonalKernel;
    /// // λ_1 = coth κ - 1/κ (Langevin)
    /// let k = ZonalKernel::vmf(10.0, 3)?;
    /// let langevin = 1.0 / 10f64.tanh() - 0.1;
    /// assert!((k.eigenvalue(1) - langevin).abs() < 1e-15);
    /// # Ok::<(), sfr_core::convolution::ConvolutionError>(())
    /// ```
    pub fn vmf(kappa: f64, degree: u32) -> Result<ZonalKernel, ConvolutionError> {
        if !(0.0..=MAX_KAPPA).contains(&kappa) {
            return Err(ConvolutionError::BadParameter {
                name: "vmf kappa",
                value: kappa,
                range: "[0, 1e8]",
            });
        }
        let n = degree as usize + 1;
        let mut lambda = vec![0.0; n];
        lambda[0] = 1.0;
        if kappa == 0.0 || n == 1 {
            return Ok(ZonalKernel {
                eigenvalues: lambda,
            });
        }
        // ρ_ν = I_ν(κ)/I_{ν-1}(κ) for ν = l + 1/2, l = 1..=degree, by the backward continued fraction started
        // far enough above both κ and the degree that ρ < 1/2 there (each step contracts the start's error by
        // ~ρ²), from Amos's estimate ρ_ν ≈ κ / (ν - 1/2 + √((ν + 1/2)² + κ²)).
        let top = (degree as f64).max(kappa).ceil() as usize + 64;
        let nu_top = top as f64 + 0.5;
        let mut rho = kappa / (nu_top - 0.5 + ((nu_top + 0.5).powi(2) + kappa * kappa).sqrt());
        let mut ratios = vec![0.0; n];
        for j in (1..top).rev() {
            let nu = j as f64 + 0.5;
            // ρ_ν = 1 / (2ν/κ + ρ_{ν+1})
            rho = 1.0 / (2.0 * nu / kappa + rho);
            if j < n {
                ratios[j] = rho;
            }
        }
        for l in 1..n {
            lambda[l] = lambda[l - 1] * ratios[l];
        }
        ZonalKernel::from_eigenvalues(lambda)
    }

    /// Any zonal kernel given as a function of the angle θ in `[0, π]` (`k(cos θ) = kernel(θ)`), projected by
    /// `nodes`-point Gauss-Legendre quadrature in `t = cos θ`: `λ_l = 2π Σ_i w_i k(t_i) P_l(t_i)`. Exact when
    /// `k` is a polynomial in `cos θ` of degree `<= 2 nodes - 1 - l`; a kink (as in `max(0, t)`) converges like
    /// `nodes⁻²`.
    pub fn from_angle_fn(
        kernel: impl Fn(f64) -> f64,
        degree: u32,
        nodes: usize,
    ) -> Result<ZonalKernel, ConvolutionError> {
        let (t, w) = gauss_legendre(nodes.max(1));
        let n = degree as usize + 1;
        let mut lambda = vec![0.0; n];
        for (&t, &w) in t.iter().zip(&w) {
            let kv = w * kernel(t.clamp(-1.0, 1.0).acos());
            // P_l(t) by the three-term recurrence
            let (mut p0, mut p1) = (1.0, t);
            for (l, lam) in lambda.iter_mut().enumerate() {
                let p = match l {
                    0 => 1.0,
                    1 => t,
                    _ => {
                        let lf = l as f64;
                        let p2 = ((2.0 * lf - 1.0) * t * p1 - (lf - 1.0) * p0) / lf;
                        p0 = p1;
                        p1 = p2;
                        p2
                    }
                };
                *lam += 2.0 * PI * kv * p;
            }
        }
        ZonalKernel::from_eigenvalues(lambda)
    }

    /// The highest band.
    pub fn degree(&self) -> u32 {
        (self.eigenvalues.len() - 1) as u32
    }

    /// `λ_l` (0 above [`ZonalKernel::degree`]).
    pub fn eigenvalue(&self, l: u32) -> f64 {
        self.eigenvalues.get(l as usize).copied().unwrap_or(0.0)
    }

    /// Every `λ_l`.
    pub fn eigenvalues(&self) -> &[f64] {
        &self.eigenvalues
    }

    /// The zonal coefficient `k_l = √((2l+1)/4π) λ_l`.
    pub fn coefficient(&self, l: u32) -> f64 {
        (f64::from(2 * l + 1) / (4.0 * PI)).sqrt() * self.eigenvalue(l)
    }

    /// Convolves `channels` SH expansions in place (channel-major, each `(L+1)²` coefficients with
    /// `L <= self.degree()`): `c_lm ← λ_l c_lm`.
    pub fn apply(&self, coefs: &mut [f64], channels: usize) -> Result<(), ConvolutionError> {
        let bad = || ConvolutionError::CoefficientCount {
            len: coefs.len(),
            channels,
        };
        if channels == 0 || !coefs.len().is_multiple_of(channels) {
            return Err(bad());
        }
        let n = coefs.len() / channels;
        let l1 = n.isqrt();
        if l1 * l1 != n || l1 == 0 {
            return Err(bad());
        }
        if l1 - 1 > self.degree() as usize {
            return Err(ConvolutionError::KernelTooShort {
                kernel_degree: self.degree(),
                degree: (l1 - 1) as u32,
            });
        }
        for c in coefs.chunks_exact_mut(n) {
            for (k, v) in c.iter_mut().enumerate() {
                *v *= self.eigenvalues[k.isqrt()];
            }
        }
        Ok(())
    }

    /// Convolves every channel of an SH expansion.
    pub fn apply_to(&self, fitted: &mut FittedBasis) -> Result<(), ConvolutionError> {
        if fitted.basis.family() != Family::Sh {
            return Err(ConvolutionError::WrongFamily(fitted.basis.family()));
        }
        for c in &mut fitted.coefficients {
            self.apply(c, 1)?;
        }
        Ok(())
    }
}

/// `J_l(n) = ∫_0^1 t^n P_l(t) dt` for `l = 0..=degree`: `J_0 = 1/(n+1)`, `J_1 = 1/(n+2)`,
/// `J_l = (n - l + 2)/(n + l + 1) J_{l-2}` (from `(2l+1) t P_l = (l+1) P_{l+1} + l P_{l-1}` and integration by
/// parts; e.g. Gradshteyn-Ryzhik 7.126).
fn power_moments(n: f64, degree: u32) -> Vec<f64> {
    let len = degree as usize + 1;
    let mut j = vec![0.0; len];
    j[0] = 1.0 / (n + 1.0);
    if len > 1 {
        j[1] = 1.0 / (n + 2.0);
    }
    for l in 2..len {
        let lf = l as f64;
        j[l] = (n - lf + 2.0) / (n + lf + 1.0) * j[l - 2];
    }
    j
}

/// Ramamoorthi-Hanrahan's closed form of the clamped cosine's `Â_l` (eq. 8): `π`, `2π/3`, 0 for odd `l > 1`,
/// `2π (-1)^{l/2-1} / ((l+2)(l-1)) · l! / (2^l ((l/2)!)²)` for even `l >= 2` (the last factor by its product
/// form, so it neither overflows nor loses accuracy at large `l`).
pub fn clamped_cosine_eigenvalue(l: u32) -> f64 {
    match l {
        0 => PI,
        1 => 2.0 * PI / 3.0,
        _ if !l.is_multiple_of(2) => 0.0,
        _ => {
            // l! / (2^l ((l/2)!)²) = C(l, l/2) / 2^l = Π_{j=1}^{l/2} (2j - 1) / (2j)
            let central: f64 = (1..=l / 2)
                .map(|j| f64::from(2 * j - 1) / f64::from(2 * j))
                .product();
            let sign = if (l / 2 - 1).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            };
            2.0 * PI * sign / (f64::from(l + 2) * f64::from(l - 1)) * central
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadrature::{SphereQuadrature, gauss_legendre_unit};
    use crate::{Basis, Family};
    use glam::DVec3;

    /// Random directions for the tests, from the crate's seeded generator.
    struct Rng(crate::rng::SplitMix64);
    impl Rng {
        fn next_f64(&mut self) -> f64 {
            self.0.uniform()
        }
        fn dir(&mut self) -> DVec3 {
            DVec3::from(self.0.unit_vector())
        }
    }

    fn eval(basis: &Basis, c: &[f64], d: DVec3) -> f64 {
        let mut v = vec![0.0; basis.len()];
        basis.eval(d, &mut v).unwrap();
        c.iter().zip(&v).map(|(a, b)| a * b).sum()
    }

    #[test]
    fn clamped_cosine_matches_ramamoorthi_hanrahan() {
        let k = ZonalKernel::clamped_cosine(40);
        assert!((k.eigenvalue(0) - PI).abs() < 1e-15);
        assert!((k.eigenvalue(1) - 2.0 * PI / 3.0).abs() < 1e-15);
        assert!((k.eigenvalue(2) - PI / 4.0).abs() < 1e-15);
        for l in 0..=40 {
            let (a, b) = (k.eigenvalue(l), clamped_cosine_eigenvalue(l));
            assert!(
                (a - b).abs() <= 1e-15 * b.abs().max(1e-3),
                "l = {l}: {a} vs {b}"
            );
            if l % 2 == 1 && l > 1 {
                assert_eq!(a, 0.0);
            }
        }
        // l = 4: -π/24
        assert!((k.eigenvalue(4) + PI / 24.0).abs() < 1e-15);
    }

    #[test]
    fn irradiance_of_a_constant_is_pi_l() {
        let radiance = 3.5;
        let mut f = vec![0.0; 49];
        f[0] = radiance * (4.0 * PI).sqrt();
        ZonalKernel::clamped_cosine(6).apply(&mut f, 1).unwrap();
        let basis = Basis::new(Family::Sh, 6).unwrap();
        let mut rng = Rng(crate::rng::SplitMix64::new(1));
        for _ in 0..20 {
            let e = eval(&basis, &f, rng.dir());
            assert!((e - PI * radiance).abs() < 1e-13, "{e}");
        }
    }

    #[test]
    fn irradiance_equals_the_brute_force_integral() {
        // E(n) = ∫ f(ω) max(0, n·ω) dω by a hemisphere product rule in the frame of n: the integrand is a
        // polynomial there, integrated exactly, so the comparison is at rounding level.
        let degree = 6;
        let basis = Basis::new(Family::Sh, degree).unwrap();
        let mut rng = Rng(crate::rng::SplitMix64::new(7));
        let f: Vec<f64> = (0..basis.len())
            .map(|_| 2.0 * rng.next_f64() - 1.0)
            .collect();
        let mut e = f.clone();
        ZonalKernel::clamped_cosine(degree)
            .apply(&mut e, 1)
            .unwrap();
        let q = SphereQuadrature::hemisphere(12, 24);
        let scale: f64 = f.iter().map(|c| c.abs()).sum();
        for _ in 0..20 {
            let n = rng.dir();
            let (t, b) = n.any_orthonormal_pair();
            let brute: f64 = q
                .dirs
                .iter()
                .zip(&q.weights)
                .map(|(d, w)| {
                    let world = t * d[0] + b * d[1] + n * d[2];
                    w * eval(&basis, &f, world) * d[2]
                })
                .sum();
            let conv = eval(&basis, &e, n);
            assert!(
                (brute - conv).abs() < 1e-13 * scale,
                "n = {n}: {brute} vs {conv}"
            );
        }
        // an unconvolved expansion differs (the test can fail)
        let n = DVec3::Z;
        assert!((eval(&basis, &f, n) - eval(&basis, &e, n)).abs() > 1e-3);
    }

    #[test]
    fn phong_matches_direct_quadrature() {
        for n in [0.0, 1.0, 2.0, 7.0, 32.0, 2.5] {
            let k = ZonalKernel::phong(n, 12).unwrap();
            // (n+1) ∫_0^1 t^n P_l(t) dt by 200-point Gauss-Legendre on [0, 1]; exact for integer n
            let (t, w) = gauss_legendre_unit(200);
            for l in 0..=12u32 {
                let direct: f64 = t
                    .iter()
                    .zip(&w)
                    .map(|(&t, &w)| {
                        let (mut p0, mut p1) = (1.0, t);
                        let mut p = if l == 0 { 1.0 } else { t };
                        for j in 2..=l {
                            let jf = f64::from(j);
                            p = ((2.0 * jf - 1.0) * t * p1 - (jf - 1.0) * p0) / jf;
                            p0 = p1;
                            p1 = p;
                        }
                        w * t.powf(n) * p
                    })
                    .sum::<f64>()
                    * (n + 1.0);
                // t^2.5 is not a polynomial: 200 nodes give ~1e-10
                let tol = if n.fract() == 0.0 { 1e-14 } else { 1e-9 };
                assert!(
                    (k.eigenvalue(l) - direct).abs() < tol,
                    "n = {n}, l = {l}: {} vs {direct}",
                    k.eigenvalue(l)
                );
            }
            assert!((k.eigenvalue(0) - 1.0).abs() < 1e-15, "normalized");
        }
        assert!(ZonalKernel::phong(-1.0, 2).is_err());
        assert!(ZonalKernel::phong(f64::NAN, 2).is_err());
    }

    #[test]
    fn vmf_matches_its_projection_and_limits() {
        for kappa in [0.5, 1.0, 10.0, 100.0] {
            let k = ZonalKernel::vmf(kappa, 20).unwrap();
            // the density as a function of the angle; e^{κ(t-1)} scaled to avoid overflow
            let density = move |theta: f64| {
                let t = theta.cos();
                kappa / (2.0 * PI * (1.0 - (-2.0 * kappa).exp())) * (kappa * (t - 1.0)).exp()
            };
            let q = ZonalKernel::from_angle_fn(density, 20, 400).unwrap();
            for l in 0..=20 {
                let (a, b) = (k.eigenvalue(l), q.eigenvalue(l));
                assert!((a - b).abs() < 1e-13, "κ = {kappa}, l = {l}: {a} vs {b}");
            }
        }
        // Langevin: λ_1 = coth κ - 1/κ; λ_2 = 1 - 3 λ_1 / κ
        for kappa in [1e-3, 1.0, 10.0, 1000.0, 1e6] {
            let k = ZonalKernel::vmf(kappa, 2).unwrap();
            let l1 = if kappa < 0.01 {
                // the closed form cancels: its series κ/3 - κ³/45 + 2κ⁵/945
                kappa / 3.0 - kappa.powi(3) / 45.0 + 2.0 * kappa.powi(5) / 945.0
            } else {
                1.0 / kappa.tanh() - 1.0 / kappa
            };
            let l2 = 1.0 - 3.0 * l1 / kappa;
            assert!((k.eigenvalue(1) - l1).abs() < 1e-14 * l1, "κ = {kappa}");
            if kappa >= 1.0 {
                assert!((k.eigenvalue(2) - l2).abs() < 1e-12, "κ = {kappa}");
            }
        }
        // sharp lobes: λ_l → exp(-l(l+1)/(2κ)) (1 + O(1/κ))
        let k = ZonalKernel::vmf(1e5, 30).unwrap();
        for l in 0..=30u32 {
            let asym = (-f64::from(l * (l + 1)) / 2e5).exp();
            assert!((k.eigenvalue(l) - asym).abs() < 1e-4, "l = {l}");
        }
        // large l at small κ decays without NaN
        let k = ZonalKernel::vmf(1.0, 400).unwrap();
        assert!(k.eigenvalues().iter().all(|v| v.is_finite() && *v >= 0.0));
        assert_eq!(
            ZonalKernel::vmf(0.0, 3).unwrap().eigenvalues(),
            &[1.0, 0.0, 0.0, 0.0]
        );
        assert!(ZonalKernel::vmf(-1.0, 3).is_err());
        assert!(ZonalKernel::vmf(f64::INFINITY, 3).is_err());
    }

    #[test]
    fn coefficients_round_trip_and_errors() {
        let k = ZonalKernel::clamped_cosine(4);
        let coefs: Vec<f64> = (0..=4).map(|l| k.coefficient(l)).collect();
        let back = ZonalKernel::from_coefficients(&coefs).unwrap();
        for l in 0..=4 {
            assert!((back.eigenvalue(l) - k.eigenvalue(l)).abs() < 1e-15);
        }
        let mut c = vec![1.0; 36];
        assert!(matches!(
            k.apply(&mut c, 1),
            Err(ConvolutionError::KernelTooShort { .. })
        ));
        assert!(k.apply(&mut c[..10], 1).is_err());
        assert!(k.apply(&mut c[..18], 2).is_ok());
        assert!(ZonalKernel::from_coefficients(&[]).is_err());
        assert!(ZonalKernel::from_coefficients(&[1.0, f64::NAN]).is_err());
    }
}
