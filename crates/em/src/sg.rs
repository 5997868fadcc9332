//! A fixed-lobe spherical Gaussian basis: `K` lobes `G_i(d) = e^{λ (μ_i·d - 1)}` with axes on a spherical
//! Fibonacci lattice (on the upper hemisphere for that domain), one sharpness `λ` from the neighbouring-lobe
//! rule, and only the amplitudes fitted, by non-negative least squares (what light probes and lightmaps store:
//! "The Baking Lab", M. Pettineo 2016; "The Order: 1886", Neubelt and Pettineo 2015).
//!
//! A spherical Gaussian of sharpness `λ` is a von Mises-Fisher lobe of concentration `κ = λ` up to its
//! normalization, so the basis is built as a [`Mixture`] of [`LobeKind::Vmf`] lobes and fitted by
//! [`fit_amplitudes`]; it costs `K` stored floats per channel (the axes and the sharpness follow from `K`).
//!
//! **Neighbouring-lobe rule.** With `Ω = 4π/K` (sphere) or `2π/K` (hemisphere) the solid angle per lobe, the
//! spacing of a hexagonal lattice of that density is `θ_n = √(2Ω/√3)`; `λ` is chosen so that each lobe falls to
//! one half halfway to its neighbours: `e^{λ (cos(θ_n/2) - 1)} = ½`, `λ = ln 2 / (1 - cos(θ_n/2))`
//! (`K = 16`: `λ ≈ 6.23` on the sphere, `12.3` on the hemisphere).
//!
//! ```
//! use sfr_core::Domain;
//! use sfr_em::sg::{fibonacci_axes, neighbour_sharpness};
//! let axes = fibonacci_axes(9, Domain::UpperHemisphere);
//! assert!(axes.iter().all(|a| a[2] > 0.0));
//! assert!(neighbour_sharpness(64, Domain::Sphere) > neighbour_sharpness(16, Domain::Sphere));
//! ```

use crate::{AmplitudeFit, EmError, fit_amplitudes};
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::Mixture;
use sfr_core::{Domain, Samples};
use std::f64::consts::PI;

/// The golden angle `π (3 - √5)`.
const GOLDEN_ANGLE: f64 = 2.399_963_229_728_653;

/// `k` unit axes on a Fibonacci lattice: `z_i = 1 - (2i + 1)/k` on the sphere, `1 - (i + ½)/k` on the upper
/// hemisphere (equal areas per point), azimuth `i` times the golden angle.
pub fn fibonacci_axes(k: usize, domain: Domain) -> Vec<[f64; 3]> {
    (0..k)
        .map(|i| {
            let t = (i as f64 + 0.5) / k as f64;
            let z = match domain {
                Domain::Sphere => 1.0 - 2.0 * t,
                Domain::UpperHemisphere => 1.0 - t,
            };
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = GOLDEN_ANGLE * i as f64;
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect()
}

/// The sharpness `λ` of `k` lobes covering `domain` by the neighbouring-lobe rule (module docs).
pub fn neighbour_sharpness(k: usize, domain: Domain) -> f64 {
    let omega = match domain {
        Domain::Sphere => 4.0 * PI,
        Domain::UpperHemisphere => 2.0 * PI,
    } / k.max(1) as f64;
    let spacing = (2.0 * omega / 3f64.sqrt()).sqrt();
    // 1 - cos(x) = 2 sin²(x/2), exact for small spacings
    let one_minus_cos = 2.0 * (spacing / 4.0).sin().powi(2);
    std::f64::consts::LN_2 / one_minus_cos
}

/// The `k` lobes with equal weights and unit total (the shape of the basis, before its amplitudes are fitted).
///
/// Errors: [`EmError::InvalidOptions`] for `k = 0` or a sharpness outside the vMF range (`k` above ~10^6).
pub fn sg_lobes(k: usize, domain: Domain) -> Result<Mixture, EmError> {
    if k == 0 {
        return Err(EmError::InvalidOptions(
            "a spherical Gaussian basis needs at least one lobe".into(),
        ));
    }
    let lambda = neighbour_sharpness(k, domain);
    let lobes = fibonacci_axes(k, domain)
        .into_iter()
        .map(|a| Lobe::new(LobeKind::Vmf, Frame::from_axis(a), [lambda, lambda]))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| EmError::InvalidOptions(format!("spherical Gaussian basis: {e}")))?;
    Ok(Mixture {
        kind: LobeKind::Vmf,
        weights: vec![1.0 / k as f64; k],
        lobes,
        scale: 1.0,
        colour: None,
    })
}

/// The `k`-lobe spherical Gaussian basis of `domain` with its amplitudes fitted to the samples by non-negative
/// least squares, per channel ([`AmplitudeFit::channel_amplitudes`]) and for the value (or its luminance) in
/// [`AmplitudeFit::mixture`].
///
/// Errors: those of [`sg_lobes`] and [`fit_amplitudes`].
pub fn fit_sg(samples: &Samples, k: usize, domain: Domain) -> Result<AmplitudeFit, EmError> {
    let start = sg_lobes(k, domain)?;
    fit_amplitudes(samples, &start)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_is_unit_in_the_domain_and_even() {
        for domain in [Domain::Sphere, Domain::UpperHemisphere] {
            for k in [1, 4, 9, 16, 121] {
                let axes = fibonacci_axes(k, domain);
                assert_eq!(axes.len(), k);
                for a in &axes {
                    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                    assert!((n - 1.0).abs() < 1e-14);
                    assert!(domain == Domain::Sphere || a[2] > 0.0);
                }
                // equal-area lattice: the mean axis of the sphere's lattice is near 0 (z exactly 0 by symmetry)
                if domain == Domain::Sphere && k > 1 {
                    let z: f64 = axes.iter().map(|a| a[2]).sum::<f64>() / k as f64;
                    assert!(z.abs() < 1e-12, "{k}: {z}");
                }
            }
        }
    }

    #[test]
    fn sharpness_meets_its_rule() {
        for domain in [Domain::Sphere, Domain::UpperHemisphere] {
            for k in [4, 16, 121] {
                let l = neighbour_sharpness(k, domain);
                let omega = if domain == Domain::Sphere { 4.0 } else { 2.0 } * PI / k as f64;
                let half = 0.5 * (2.0 * omega / 3f64.sqrt()).sqrt();
                assert!(((l * (half.cos() - 1.0)).exp() - 0.5).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn a_function_in_the_span_is_fitted_exactly() {
        // f = 2 G_0 + 0.5 G_3 sampled on a quadrature-like set: NNLS recovers it to rounding
        let basis = sg_lobes(9, Domain::Sphere).unwrap();
        let mut rng = sfr_core::rng::SplitMix64::new(3);
        let dirs: Vec<[f64; 3]> = (0..4000).map(|_| rng.unit_vector()).collect();
        let g = |i: usize, d: [f64; 3]| basis.lobes[i].pdf(d);
        let values: Vec<f64> = dirs
            .iter()
            .map(|&d| 2.0 * g(0, d) + 0.5 * g(3, d))
            .collect();
        let samples = Samples::new(dirs, values, 1, None).unwrap();
        let fit = fit_sg(&samples, 9, Domain::Sphere).unwrap();
        assert!(fit.rmse < 1e-9, "{}", fit.rmse);
        assert!((fit.amplitudes[0] - 2.0).abs() < 1e-8 && (fit.amplitudes[3] - 0.5).abs() < 1e-8);
    }
}
