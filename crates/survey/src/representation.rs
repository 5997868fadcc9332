//! What a survey compares: every basis family of `sfr-core` (fitted by weighted least squares) and mixtures of
//! every lobe kind (fitted by EM), each over a sweep of sizes, and what each costs in stored floats.
//!
//! Stored floats per channel:
//! - a basis of degree `l`: its number of coefficients ([`Family::len`]), e.g. `(l + 1)²` for SH;
//! - a mixture of `K` isotropic lobes (cosine, Beckmann, vMF, Gaussian A): `4K` (an amplitude — the weight times
//!   the mixture's total — a unit axis as two angles, a sharpness);
//! - a mixture of `K` anisotropic lobes: `6K` (amplitude, a rotation as three angles, two sharpnesses);
//! - the spherical Gaussian basis of `K` lobes: `K` (the amplitudes; axes and sharpness follow from `K`).

use crate::SurveyError;
use crate::scene::Scene;
use crate::sweep::SurveyOptions;
use serde_json::{Value, json};
use sfr_core::batch::{BatchError, UnitDirs};
use sfr_core::lobes::LobeKind;
use sfr_core::mixture::{Mixture, MixtureBatch};
use sfr_core::{Basis, Domain, Family, Samples};
use sfr_em::{Components, EmOptions, Refine, fit_amplitudes, fit_mixture};
use sfr_fit::{FitMethod, FitOptions, FittedBasis, Window, fit};

/// A kind of representation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Representation {
    /// A polynomial basis expansion.
    Basis(Family),
    /// A mixture of lobes of one kind.
    Mixture(LobeKind),
    /// The fixed-lobe spherical Gaussian basis (`sfr_em::sg`): `K` lobes on a Fibonacci lattice of the domain,
    /// one sharpness from `K`, amplitudes by non-negative least squares.
    SphericalGaussians,
}

/// Condition numbers above this are reported as ill-conditioning (the fit still solves through the SVD).
pub const ILL_CONDITIONED: f64 = 1e8;

impl Representation {
    /// Every representation, bases first (documentation order), the spherical Gaussian basis, then the lobe
    /// kinds.
    pub fn all() -> Vec<Representation> {
        Family::ALL
            .iter()
            .map(|&f| Representation::Basis(f))
            .chain(std::iter::once(Representation::SphericalGaussians))
            .chain(LobeKind::ALL.iter().map(|&k| Representation::Mixture(k)))
            .collect()
    }

    /// Every representation that can represent a function on `domain`: all of them on the upper hemisphere,
    /// SH and the mixtures on the sphere.
    pub fn all_for(domain: Domain) -> Vec<Representation> {
        Representation::all()
            .into_iter()
            .filter(|r| r.fits(domain))
            .collect()
    }

    /// Whether the representation is defined on all of `domain`.
    pub fn fits(self, domain: Domain) -> bool {
        match self {
            Representation::Basis(f) => {
                f.domain() == Domain::Sphere || domain == Domain::UpperHemisphere
            }
            Representation::Mixture(_) | Representation::SphericalGaussians => true,
        }
    }

    /// The CLI name: the family's or the lobe's, `sg` for spherical Gaussians.
    pub fn name(self) -> &'static str {
        match self {
            Representation::Basis(f) => f.name(),
            Representation::Mixture(k) => k.name(),
            Representation::SphericalGaussians => "sg",
        }
    }

    /// `"basis"` (a linear family: the polynomial bases and spherical Gaussians) or `"mixture"`.
    pub fn kind(self) -> &'static str {
        match self {
            Representation::Basis(_) | Representation::SphericalGaussians => "basis",
            Representation::Mixture(_) => "mixture",
        }
    }

    /// The sizes swept: degrees `0..=10` (quick: `0..=5`) for bases (the one degree of `h4` and `h6`),
    /// lobe counts `4, 9, 16, 25, 36, 64, 100, 121` (quick: `4, 9, 16`) for spherical Gaussians, component counts
    /// `1, 2, 4, 8, 16` (quick: `1, 2, 3`) for mixtures.
    pub fn sizes(self, quick: bool) -> Vec<u32> {
        match self {
            Representation::Basis(f) => match f.fixed_degree() {
                Some(d) => vec![d],
                None => (0..=if quick { 5 } else { 10 }).collect(),
            },
            Representation::Mixture(_) => {
                if quick {
                    vec![1, 2, 3]
                } else {
                    vec![1, 2, 4, 8, 16]
                }
            }
            Representation::SphericalGaussians => {
                if quick {
                    vec![4, 9, 16]
                } else {
                    vec![4, 9, 16, 25, 36, 64, 100, 121]
                }
            }
        }
    }

    /// Stored floats per channel at `size` (a degree or a component count; see the module docs).
    pub fn floats(self, size: u32) -> usize {
        match self {
            Representation::Basis(f) => f.len(size),
            Representation::Mixture(k) => size as usize * if k.is_anisotropic() { 6 } else { 4 },
            Representation::SphericalGaussians => size as usize,
        }
    }

    /// What `size` means: `"degree"`, `"lobes"` or `"components"`.
    pub fn size_name(self) -> &'static str {
        match self {
            Representation::Basis(_) => "degree",
            Representation::SphericalGaussians => "lobes",
            Representation::Mixture(_) => "components",
        }
    }

    /// `sh 4`, `vmf x8`: a short label for charts.
    pub fn label(self, size: u32) -> String {
        match self {
            Representation::Basis(f) if f.fixed_degree().is_some() => f.name().to_string(),
            Representation::Basis(f) => format!("{} {size}", f.name()),
            Representation::Mixture(k) => format!("{} x{size}", k.name()),
            Representation::SphericalGaussians => format!("sg {size}"),
        }
    }
}

impl std::str::FromStr for Representation {
    type Err = SurveyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if let Ok(f) = s.parse::<Family>() {
            return Ok(Representation::Basis(f));
        }
        if let Ok(k) = s.parse::<LobeKind>() {
            return Ok(Representation::Mixture(k));
        }
        if s == "sg" {
            return Ok(Representation::SphericalGaussians);
        }
        Err(SurveyError::UnknownRepresentation(s.to_string()))
    }
}

/// A fitted representation of one channel.
#[derive(Clone, Debug)]
pub enum Model {
    /// A basis expansion (one channel).
    Basis(FittedBasis),
    /// A mixture (its value: total times pdf), with its batched evaluator prepared once.
    Mixture(Mixture, Box<MixtureBatch>),
}

impl Model {
    /// A mixture model, its batched evaluator prepared ([`Mixture::prepared_batch`]).
    pub fn mixture(m: Mixture) -> Model {
        let batch = m.prepared_batch();
        Model::Mixture(m, Box::new(batch))
    }

    /// Values at checked unit directions in the scene's domain, sequentially (one thread), into `out`: the
    /// fused batched reconstruction for bases, the batched mixture kernels for mixtures (both f64, structure of
    /// arrays, at the widest instruction set of the CPU). Errors: `out` shorter than `dirs`, a direction below
    /// the horizon of a hemispherical basis.
    pub fn eval_batch(&self, dirs: &UnitDirs<'_, f64>, out: &mut [f64]) -> Result<(), BatchError> {
        let got = out.len();
        let out = out
            .get_mut(..dirs.len())
            .ok_or(BatchError::LengthMismatch {
                what: "out",
                expected: dirs.len(),
                got,
            })?;
        match self {
            Model::Basis(fitted) => fitted.eval_batch(dirs, out),
            Model::Mixture(_, batch) => batch.value_batch_unit(dirs, out),
        }
    }
}

/// Directions as structure of arrays, for [`UnitDirs`].
pub fn soa(dirs: &[[f64; 3]]) -> [Vec<f64>; 3] {
    [0, 1, 2].map(|c| dirs.iter().map(|d| d[c]).collect())
}

/// A fit and what it reported.
#[derive(Clone, Debug)]
pub struct Fit {
    /// The model.
    pub model: Model,
    /// Method and settings used.
    pub parameters: Value,
    /// What the fit reported (condition number; EM log-likelihood, BIC, iterations, events).
    pub details: Value,
    /// Failure modes met on the way that did not stop the fit (ill-conditioning, EM degeneracy, clamping).
    pub warnings: Vec<String>,
}

/// Every `k`-th sample with its weight times `k`, the smallest `k` that leaves at most `max` samples.
/// `None` (stride 1) when there are at most `max` samples already.
fn subsample(samples: &Samples, max: usize) -> Result<(Option<Samples>, usize), String> {
    let n = samples.len();
    if n <= max.max(1) {
        return Ok((None, 1));
    }
    let k = n.div_ceil(max.max(1));
    let pick = (0..n).step_by(k);
    let dirs = pick.clone().map(|i| samples.dirs()[i]).collect();
    let values = pick.clone().map(|i| samples.values()[i]).collect();
    let weights = pick.map(|i| samples.weights()[i] * k as f64).collect();
    Samples::new(dirs, values, 1, Some(weights))
        .map(|s| (Some(s), k))
        .map_err(|e| e.to_string())
}

/// Fits `representation` at `size` to the scene: weighted least squares for bases (no window, no
/// regularization), EM with `size` components for mixtures, with the seed, iteration cap, tolerance and sample
/// cap of `options` (see [`SurveyOptions`]), then the amplitudes by non-negative least squares against every
/// sample ([`SurveyOptions::refine`]). A mixture is fitted from two starts when `warm` holds a smaller mixture
/// of the same kind (k-means++, and `warm` grown by [`sfr_em::grown_start`]), and once more from the grown
/// start without over-relaxation when the accelerated run stalled; the fit with the lower RMSE is kept and
/// every one is recorded in the details. The error is the reason, as text.
pub fn fit_representation(
    representation: Representation,
    size: u32,
    scene: &Scene,
    options: &SurveyOptions,
    warm: Option<&Mixture>,
) -> Result<Fit, String> {
    let seed = options.seed;
    match representation {
        Representation::Basis(family) => {
            let basis = Basis::new(family, size).map_err(|e| e.to_string())?;
            let options = FitOptions {
                method: FitMethod::LeastSquares,
                regularization: 0.0,
                window: Window::None,
            };
            let fitted = fit(&scene.samples, &basis, &options).map_err(|e| e.to_string())?;
            let mut warnings = vec![];
            if let Some(c) = fitted.info().condition
                && c > ILL_CONDITIONED
            {
                warnings.push(format!("ill-conditioned: condition number {c:.3e}"));
            }
            Ok(Fit {
                parameters: json!({"method": "lsq", "regularization": 0.0, "window": "none"}),
                details: json!({"condition": fitted.info().condition, "samples_used": fitted.info().samples_used}),
                model: Model::Basis(fitted),
                warnings,
            })
        }
        Representation::SphericalGaussians => {
            let k = size as usize;
            let fit =
                sfr_em::sg::fit_sg(&scene.samples, k, scene.domain).map_err(|e| e.to_string())?;
            let sharpness = sfr_em::sg::neighbour_sharpness(k, scene.domain);
            Ok(Fit {
                parameters: json!({"method": "nnls", "lobes": k, "sharpness": sharpness, "lattice": "fibonacci"}),
                details: json!({
                    "rmse": fit.rmse,
                    "lobes_active": fit.amplitudes.iter().filter(|&&a| a > 0.0).count(),
                }),
                model: Model::mixture(fit.mixture),
                warnings: vec![],
            })
        }
        Representation::Mixture(kind) => {
            let (subset, stride) = subsample(&scene.samples, options.em_max_samples)?;
            let (samples, negative) = subset.as_ref().unwrap_or(&scene.samples).clamp_negative();
            let mut warnings = vec![];
            if negative > 0 {
                warnings.push(format!(
                    "clamped {negative} negative values to 0 (EM fits non-negative functions)"
                ));
            }
            let em = EmOptions {
                components: Components::Fixed(size as usize),
                seed,
                max_iterations: options.em_iterations,
                tolerance: options.em_tolerance,
                ..EmOptions::default()
            };
            // two starts: k-means++ and, when a smaller fit of the same kind is given, that fit grown by new
            // lobes at its largest residuals; the row keeps the one with the lower RMSE at every sample
            let cold = fit_mixture(&samples, kind, &em).map_err(|e| e.to_string())?;
            let mut candidates = vec![("k-means++".to_string(), cold)];
            if let Some(previous) = warm.filter(|m| m.kind == kind && m.len() < size as usize) {
                let start = sfr_em::grown_start(&samples, previous, size as usize);
                if start.len() == size as usize {
                    let label = format!("grown from {} components", previous.len());
                    let grown = sfr_em::fit_mixture_from(&samples, &start, &em)
                        .map_err(|e| e.to_string())?;
                    // an accelerated run that stalls stopped rising in likelihood (docs/EM.md, "Stall"); plain
                    // EM from the same start takes other steps and, the likelihood not being the RMSE, may end
                    // nearer the function: it becomes one more candidate
                    let rerun = em.overrelax && stalled(&grown);
                    candidates.push((label.clone(), grown));
                    if rerun {
                        let plain = EmOptions {
                            overrelax: false,
                            ..em
                        };
                        let again = sfr_em::fit_mixture_from(&samples, &start, &plain)
                            .map_err(|e| e.to_string())?;
                        candidates.push((format!("{label}, plain EM"), again));
                    }
                }
            }
            let mut scored = vec![];
            for (start, result) in candidates {
                let refit =
                    fit_amplitudes(&scene.samples, &result.mixture).map_err(|e| e.to_string())?;
                let rmse = match options.refine {
                    Refine::None => refit.start_rmse,
                    Refine::Amplitudes => refit.rmse,
                };
                scored.push((rmse, start, result, refit));
            }
            let start_rmse: Vec<Value> = scored
                .iter()
                .map(|(rmse, start, ..)| json!({"start": start, "rmse": rmse}))
                .collect();
            let (_, start, result, refit) = scored
                .into_iter()
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("at least the k-means++ start");
            if !result.converged {
                warnings.push(if stalled(&result) {
                    format!(
                        "EM stalled after {} iterations (the likelihood stopped rising; the best model seen kept)",
                        result.iterations
                    )
                } else {
                    format!("EM did not converge in {} iterations", result.iterations)
                });
            }
            if result.mixture.len() < size as usize {
                warnings.push(format!(
                    "EM degeneracy: {} of {size} components kept",
                    result.mixture.len()
                ));
            }
            for &i in &result.sharpness_at_limit {
                let l = &result.mixture.lobes[i];
                warnings.push(format!(
                    "component {i}: sharpness {:e} ended at a limit of the {} range",
                    l.sharpness[0],
                    kind.name()
                ));
            }
            let mut details = json!({
                "log_likelihood": result.log_likelihood, "bic": result.bic, "n_eff": result.n_eff,
                "iterations": result.iterations, "converged": result.converged,
                "components_kept": result.mixture.len(), "events": result.events.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "start": start, "starts": start_rmse, "em_rmse": refit.start_rmse,
            });
            let mixture = match options.refine {
                Refine::None => result.mixture,
                Refine::Amplitudes => {
                    details["refit_rmse"] = json!(refit.rmse);
                    details["amplitudes_kept_from_em"] = json!(refit.kept_start);
                    details["components_active"] =
                        json!(refit.amplitudes.iter().filter(|&&a| a > 0.0).count());
                    refit.mixture
                }
            };
            Ok(Fit {
                parameters: json!({
                    "method": "em", "seed": seed, "max_iterations": em.max_iterations,
                    "tolerance": em.tolerance, "samples": samples.len(), "sample_stride": stride,
                    "refine": options.refine.name(),
                }),
                details,
                model: Model::mixture(mixture),
                warnings,
            })
        }
    }
}

/// Whether an EM run stopped because its likelihood stopped rising ([`sfr_em::EmEvent::Stalled`]).
fn stalled(result: &sfr_em::EmResult) -> bool {
    result
        .events
        .iter()
        .any(|e| matches!(e, sfr_em::EmEvent::Stalled { .. }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_domains_are_respected() {
        for r in Representation::all() {
            assert_eq!(r.name().parse::<Representation>(), Ok(r));
        }
        assert!("spherical-wavelets".parse::<Representation>().is_err());
        assert_eq!(Representation::all_for(Domain::Sphere).len(), 1 + 1 + 6);
        assert_eq!(
            Representation::all_for(Domain::UpperHemisphere).len(),
            9 + 1 + 6
        );
    }

    #[test]
    fn float_counts() {
        assert_eq!(Representation::Basis(Family::Sh).floats(2), 9);
        assert_eq!(Representation::Basis(Family::Zernike).floats(2), 6);
        assert_eq!(Representation::Basis(Family::H6).floats(2), 6);
        assert_eq!(Representation::Mixture(LobeKind::Vmf).floats(3), 12);
        assert_eq!(
            Representation::Mixture(LobeKind::BeckmannAniso).floats(3),
            18
        );
    }
}
