//! Mixtures of lobes of one kind: weights summing to 1, a total mass (`scale`), optional colour (per-channel
//! amplitudes, [`Colour`]), evaluation and sampling. The model file (`kind: mixture`) is read and written by
//! `sfr-io`; its component checks (unit axis within [`AXIS_TOLERANCE`], weights summing to 1 within
//! [`WEIGHT_SUM_TOLERANCE`]) report [`MixtureError`]s of this module.
//!
//! ```
//! use sfr_core::lobes::{Frame, Lobe, LobeKind};
//! use sfr_core::mixture::Mixture;
//! let lobe = |axis| Lobe::new(LobeKind::Vmf, Frame::from_axis(axis), [20.0, 20.0]).unwrap();
//! let m = Mixture::new(LobeKind::Vmf, vec![0.25, 0.75], vec![lobe([0.0, 0.0, 1.0]), lobe([1.0, 0.0, 0.0])], 2.0)?;
//! let (d, pdf) = m.sample([0.1, 0.3, 0.7]);
//! assert!((pdf - m.pdf(d)).abs() < 1e-12 && (m.value(d) - 2.0 * pdf).abs() < 1e-12);
//! # Ok::<(), sfr_core::mixture::MixtureError>(())
//! ```

pub use crate::batch::{MixtureBatch, MixtureBatchError};
use crate::lobes::{Lobe, LobeError, LobeKind};
use core::fmt;

/// Largest accepted `|Σ w - 1|`.
pub const WEIGHT_SUM_TOLERANCE: f64 = 1e-9;
/// Largest accepted `|‖axis‖ - 1|`, `|‖tangent‖ - 1|` and `|axis · tangent|` in model files.
pub const AXIS_TOLERANCE: f64 = 1e-9;

/// A mixture `value(d) = scale · Σ_i w_i p_i(d)` of lobes of one kind.
#[derive(Clone, Debug, PartialEq)]
pub struct Mixture {
    /// The lobe kind of every component.
    pub kind: LobeKind,
    /// Component weights: non-negative, summing to 1.
    pub weights: Vec<f64>,
    /// The components.
    pub lobes: Vec<Lobe>,
    /// Total mass: the integral of [`Mixture::value`].
    pub scale: f64,
    /// Per-channel amplitudes with the lobe shapes shared (a colour mixture), if any: see [`Colour`].
    pub colour: Option<Colour>,
}

/// The colour of a mixture: channel `c` of the represented function is `Σ_i amplitudes[i·channels + c] p_i(d)`,
/// with the mixture's lobes `p_i` (normalized densities), so each amplitude is the integral of its component's
/// term in that channel. The scalar [`Mixture::value`] (`scale · Σ w_i p_i`) is the luminance or the channel the
/// lobes were fitted to; [`Mixture::value_channels`] gives the colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Colour {
    /// Number of channels, 1 to 4.
    pub channels: usize,
    /// Component-major amplitudes, `channels` per component: finite and non-negative.
    pub amplitudes: Vec<f64>,
}

/// Why a mixture (built, or read from a model file) was rejected.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum MixtureError {
    /// An unknown lobe name (the message lists the known ones).
    UnknownLobe(crate::lobes::UnknownLobe),
    /// No components.
    Empty,
    /// `weights` and `lobes` differ in length.
    LengthMismatch {
        /// Number of weights.
        weights: usize,
        /// Number of lobes.
        lobes: usize,
    },
    /// A component's lobe is of another kind than the mixture.
    KindMismatch {
        /// Component.
        component: usize,
        /// Its kind.
        kind: LobeKind,
    },
    /// A weight is NaN, infinite or negative.
    BadWeight {
        /// Component.
        component: usize,
        /// The weight.
        weight: f64,
    },
    /// The weights do not sum to 1 within [`WEIGHT_SUM_TOLERANCE`].
    WeightSum(f64),
    /// The scale is NaN, infinite or negative.
    BadScale(f64),
    /// A number in a component is not finite.
    NonFinite {
        /// Component.
        component: usize,
        /// `"axis"`, `"tangent"` or `"sharpness"`.
        field: &'static str,
    },
    /// An axis is not of unit length within [`AXIS_TOLERANCE`].
    NonUnitAxis {
        /// Component.
        component: usize,
        /// Its length.
        norm: f64,
    },
    /// A tangent is missing (anisotropic lobes), not unit or not orthogonal to the axis.
    BadTangent {
        /// Component.
        component: usize,
    },
    /// The sharpness array has the wrong length (1 or 2 for isotropic lobes, 2 for anisotropic ones).
    SharpnessLength {
        /// Component.
        component: usize,
        /// Its length.
        len: usize,
    },
    /// The colour record has a bad channel count, the wrong number of amplitudes, or an amplitude that is not
    /// finite and non-negative.
    BadColour(String),
    /// A component's lobe is invalid (sharpness out of range, frame).
    Lobe {
        /// Component.
        component: usize,
        /// Why.
        error: LobeError,
    },
}

impl fmt::Display for MixtureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MixtureError::UnknownLobe(e) => write!(f, "{e}"),
            MixtureError::Empty => f.write_str("mixture has no components"),
            MixtureError::LengthMismatch { weights, lobes } => {
                write!(f, "mixture has {weights} weights but {lobes} lobes")
            }
            MixtureError::KindMismatch { component, kind } => {
                write!(
                    f,
                    "component {component} is a {kind} lobe, unlike the mixture"
                )
            }
            MixtureError::BadWeight { component, weight } => {
                write!(
                    f,
                    "component {component} has weight {weight}; weights must be finite and >= 0"
                )
            }
            MixtureError::WeightSum(s) => write!(f, "mixture weights sum to {s}, not 1"),
            MixtureError::BadScale(s) => write!(f, "mixture scale {s} is not finite and >= 0"),
            MixtureError::NonFinite { component, field } => {
                write!(f, "component {component}: {field} is not finite")
            }
            MixtureError::NonUnitAxis { component, norm } => {
                write!(f, "component {component}: axis has length {norm}, not 1")
            }
            MixtureError::BadTangent { component } => write!(
                f,
                "component {component}: tangent is missing, not unit or not orthogonal to the axis"
            ),
            MixtureError::SharpnessLength { component, len } => {
                write!(f, "component {component}: sharpness has {len} values")
            }
            MixtureError::BadColour(m) => write!(f, "mixture colour: {m}"),
            MixtureError::Lobe { component, error } => write!(f, "component {component}: {error}"),
        }
    }
}

impl std::error::Error for MixtureError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            MixtureError::UnknownLobe(e) => Some(e),
            MixtureError::Lobe { error, .. } => Some(error),
            _ => None,
        }
    }
}

impl Mixture {
    /// A validated mixture: at least one component, as many weights as lobes, every lobe of `kind`, weights finite,
    /// non-negative and summing to 1 within [`WEIGHT_SUM_TOLERANCE`], `scale` finite and non-negative.
    pub fn new(
        kind: LobeKind,
        weights: Vec<f64>,
        lobes: Vec<Lobe>,
        scale: f64,
    ) -> Result<Mixture, MixtureError> {
        if weights.len() != lobes.len() {
            return Err(MixtureError::LengthMismatch {
                weights: weights.len(),
                lobes: lobes.len(),
            });
        }
        if lobes.is_empty() {
            return Err(MixtureError::Empty);
        }
        if let Some((component, lobe)) = lobes.iter().enumerate().find(|(_, l)| l.kind != kind) {
            return Err(MixtureError::KindMismatch {
                component,
                kind: lobe.kind,
            });
        }
        if let Some((component, &weight)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
        {
            return Err(MixtureError::BadWeight { component, weight });
        }
        let sum: f64 = weights.iter().sum();
        if (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE {
            return Err(MixtureError::WeightSum(sum));
        }
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(MixtureError::BadScale(scale));
        }
        Ok(Mixture {
            kind,
            weights,
            lobes,
            scale,
            colour: None,
        })
    }

    /// The mixture with per-channel amplitudes (`amplitudes[i·channels + c]`, see [`Colour`]).
    ///
    /// Errors: [`MixtureError::BadColour`] for a channel count outside 1..=4, a length other than
    /// `len() · channels`, or an amplitude that is not finite and non-negative.
    pub fn with_colour(
        mut self,
        channels: usize,
        amplitudes: Vec<f64>,
    ) -> Result<Mixture, MixtureError> {
        if !(1..=4).contains(&channels) {
            return Err(MixtureError::BadColour(format!(
                "{channels} channels (1 to 4 are supported)"
            )));
        }
        if amplitudes.len() != self.len() * channels {
            return Err(MixtureError::BadColour(format!(
                "{} amplitudes for {} components of {channels} channels",
                amplitudes.len(),
                self.len()
            )));
        }
        if let Some(a) = amplitudes.iter().find(|a| !(a.is_finite() && **a >= 0.0)) {
            return Err(MixtureError::BadColour(format!(
                "amplitude {a} is not finite and >= 0"
            )));
        }
        self.colour = Some(Colour {
            channels,
            amplitudes,
        });
        Ok(self)
    }

    /// Channels of [`Mixture::value_channels`]: the colour's, or 1.
    pub fn channels(&self) -> usize {
        self.colour.as_ref().map_or(1, |c| c.channels)
    }

    /// The represented function in every channel at direction `d` (normalized here) into `out[..channels()]`:
    /// the colour where there is one, else [`Mixture::value`].
    ///
    /// # Panics
    /// If `out` is shorter than [`Mixture::channels`].
    pub fn value_channels(&self, d: impl Into<glam::DVec3>, out: &mut [f64]) {
        let d = d.into().to_array();
        match &self.colour {
            None => out[0] = self.value(d),
            Some(c) => {
                out[..c.channels].fill(0.0);
                for (i, l) in self.lobes.iter().enumerate() {
                    let a = &c.amplitudes[i * c.channels..(i + 1) * c.channels];
                    if a.iter().all(|&a| a == 0.0) {
                        continue;
                    }
                    let p = l.pdf(d);
                    for (o, a) in out.iter_mut().zip(a) {
                        *o += a * p;
                    }
                }
            }
        }
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.lobes.len()
    }

    /// Whether there are no components (never true for a validated mixture).
    pub fn is_empty(&self) -> bool {
        self.lobes.is_empty()
    }

    /// The mixture density `Σ_i w_i p_i(d)` per unit solid angle.
    pub fn pdf(&self, d: impl Into<glam::DVec3>) -> f64 {
        let d = d.into().to_array();
        self.weights
            .iter()
            .zip(&self.lobes)
            .filter(|(w, _)| **w > 0.0)
            .map(|(w, l)| w * l.pdf(d))
            .sum()
    }

    /// `ln` of [`Mixture::pdf`] by log-sum-exp (finite where any component's log-density is, even when every
    /// density underflows); `f64::NEG_INFINITY` outside every component's domain.
    pub fn ln_pdf(&self, d: impl Into<glam::DVec3>) -> f64 {
        let d = d.into().to_array();
        // log-sum-exp in one pass without allocating: the running maximum rescales the running sum
        let (mut max, mut sum) = (f64::NEG_INFINITY, 0.0);
        for (w, l) in self.weights.iter().zip(&self.lobes) {
            if *w <= 0.0 {
                continue;
            }
            let t = w.ln() + l.ln_pdf(d);
            if t == f64::NEG_INFINITY {
                continue;
            }
            if t > max {
                sum = sum * (max - t).exp() + 1.0;
                max = t;
            } else {
                sum += (t - max).exp();
            }
        }
        if max == f64::NEG_INFINITY {
            return max;
        }
        max + sum.ln()
    }

    /// `scale · pdf(d)`: the represented function.
    pub fn value(&self, d: impl Into<glam::DVec3>) -> f64 {
        let d = d.into().to_array();
        self.scale * self.pdf(d)
    }

    /// The mixture prepared for evaluating many unit directions ([`PreparedMixture`]).
    pub fn prepared(&self) -> PreparedMixture {
        let terms = self
            .weights
            .iter()
            .zip(&self.lobes)
            .filter(|(w, _)| **w > 0.0)
            .map(|(w, l)| (*w, l.prepared()))
            .collect();
        PreparedMixture {
            terms,
            scale: self.scale,
        }
    }

    /// The component chosen by a uniform variate `u` in `[0, 1)`: the first `i` with `u < w_0 + ... + w_i`,
    /// never a zero-weight component (clamped: `u >= 1` gives the last component of positive weight).
    pub fn sample_component(&self, u: f64) -> usize {
        let u = if u.is_nan() { 0.0 } else { u };
        let mut acc = 0.0;
        let mut last = 0;
        for (i, &w) in self.weights.iter().enumerate() {
            if w > 0.0 {
                acc += w;
                last = i;
                if u < acc {
                    return i;
                }
            }
        }
        last
    }

    /// A direction distributed with [`Mixture::pdf`] and its pdf: `u[0]` picks the component
    /// ([`Mixture::sample_component`]), `u[1], u[2]` sample it ([`Lobe::sample`]).
    pub fn sample(&self, u: [f64; 3]) -> ([f64; 3], f64) {
        let d = self.lobes[self.sample_component(u[0])].sample([u[1], u[2]]);
        (d, self.pdf(d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lobes::Frame;
    use crate::lobes::tests::{Rng, integrate};

    fn lobes(kind: LobeKind) -> Vec<Lobe> {
        let s = match kind {
            LobeKind::Beckmann => [[0.2, 0.2], [0.05, 0.05], [1.0, 1.0]],
            LobeKind::BeckmannAniso => [[10.0, 100.0], [400.0, 50.0], [2.0, 2.0]],
            LobeKind::CosineAniso => [[10.0, 100.0], [400.0, 50.0], [2.0, 2.0]],
            _ => [[20.0; 2], [300.0; 2], [2.0; 2]],
        };
        let frames = [
            Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]).unwrap(),
            Frame::new([0.6, 0.0, 0.8], [0.0, 1.0, 0.0]).unwrap(),
            Frame::new([-0.3, 0.9, -0.3], [1.0, 0.0, 0.0]).unwrap(),
        ];
        frames
            .iter()
            .zip(s)
            .map(|(f, s)| Lobe::new(kind, *f, s).unwrap())
            .collect()
    }

    fn mixture(kind: LobeKind) -> Mixture {
        Mixture::new(kind, vec![0.5, 0.3, 0.2], lobes(kind), 2.5).unwrap()
    }

    #[test]
    fn mixture_pdf_integrates_to_one() {
        for kind in LobeKind::ALL {
            let m = mixture(kind);
            // integrate the whole mixture in each component's frame, weighted by a partition of unity
            // (the component's share of the density), so that each quadrature only sees its own lobe's peak
            let mut total = 0.0;
            for (i, lobe) in m.lobes.iter().enumerate() {
                let share = |d: [f64; 3]| {
                    let p = m.pdf(d);
                    if p > 0.0 {
                        p * (m.weights[i] * lobe.pdf(d) / p)
                    } else {
                        0.0
                    }
                };
                total += integrate(&share, &lobe.frame, kind.is_anisotropic());
            }
            assert!((total - 1.0).abs() < 1e-6, "{kind}: {total}");
            // value integrates to scale
            let f = &m.lobes[0].frame;
            let broad = Mixture::new(
                kind,
                vec![1.0],
                vec![Lobe::new(kind, *f, m.lobes[2].sharpness).unwrap()],
                2.5,
            )
            .unwrap();
            let v = integrate(&|d| broad.value(d), f, kind.is_anisotropic());
            assert!((v - 2.5).abs() < 1e-6, "{kind}: ∫ value = {v}");
        }
    }

    #[test]
    fn sampling_picks_components_by_weight() {
        for kind in LobeKind::ALL {
            let m = Mixture::new(
                kind,
                vec![0.6, 0.0, 0.1, 0.3],
                {
                    let mut l = lobes(kind);
                    l.insert(1, l[0]);
                    l
                },
                1.0,
            )
            .unwrap();
            let mut rng = Rng::new(11);
            let n = 200_000;
            let mut counts = [0usize; 4];
            for _ in 0..n {
                let u = [rng.uniform(), rng.uniform(), rng.uniform()];
                counts[m.sample_component(u[0])] += 1;
                let (d, pdf) = m.sample(u);
                assert!((pdf - m.pdf(d)).abs() <= 1e-12 * pdf, "{kind}");
                assert!(pdf > 0.0 && pdf.is_finite(), "{kind}: {pdf}");
            }
            assert_eq!(counts[1], 0);
            for (c, w) in counts.iter().zip(&m.weights) {
                let p = *c as f64 / n as f64;
                let sd = (w * (1.0 - w) / n as f64).sqrt();
                assert!((p - w).abs() <= 5.0 * sd + 1e-12, "{kind}: {p} vs {w}");
            }
        }
        let m = mixture(LobeKind::Vmf);
        assert_eq!(m.sample_component(0.0), 0);
        assert_eq!(m.sample_component(0.5), 1);
        assert_eq!(m.sample_component(1.0), 2);
        assert_eq!(m.sample_component(f64::NAN), 0);
    }

    #[test]
    fn ln_pdf_is_log_sum_exp() {
        let m = mixture(LobeKind::Vmf);
        for d in [[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -1.0, 0.0]] {
            assert!((m.ln_pdf(d) - m.pdf(d).ln()).abs() < 1e-12);
        }
        // all densities underflow far from a very sharp mixture: ln_pdf stays finite
        let sharp = Mixture::new(
            LobeKind::Vmf,
            vec![1.0],
            vec![Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0, 0.0, 1.0]), [1e6; 2]).unwrap()],
            1.0,
        )
        .unwrap();
        assert_eq!(sharp.pdf([0.0, 0.0, -1.0]), 0.0);
        assert!(
            (sharp.ln_pdf([0.0, 0.0, -1.0])
                - (1e6f64.ln() - (2.0 * std::f64::consts::PI).ln() - 2e6))
                .abs()
                < 1e-6
        );
        let hemi = mixture(LobeKind::Cosine);
        let below = [0.0, 0.0, -1.0];
        assert_eq!(hemi.lobes[0].pdf(below), 0.0);
        assert!(hemi.ln_pdf([0.0, 0.0, 0.0]) == f64::NEG_INFINITY);
    }
}

/// A [`Mixture`] with every lobe's normalization precomputed and zero-weight components dropped, for evaluating
/// many unit directions: [`PreparedMixture::value_unit`] equals [`Mixture::value`] at unit directions.
///
/// ```
/// use sfr_core::lobes::{Frame, Lobe, LobeKind};
/// use sfr_core::mixture::Mixture;
/// let lobe = |z: f64| Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0, 0.6, z]), [8.0, 8.0]).unwrap();
/// let m = Mixture::new(LobeKind::Vmf, vec![0.25, 0.75], vec![lobe(0.8), lobe(-0.8)], 2.0)?;
/// let d = [0.0, 0.0, 1.0];
/// assert!((m.prepared().value_unit(d) - m.value(d)).abs() < 1e-14 * m.value(d));
/// # Ok::<(), sfr_core::mixture::MixtureError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedMixture {
    terms: Vec<(f64, crate::lobes::PreparedLobe)>,
    scale: f64,
}

impl PreparedMixture {
    /// The mixture density at a unit direction.
    #[inline]
    pub fn pdf_unit(&self, d: [f64; 3]) -> f64 {
        self.terms
            .iter()
            .map(|(w, l)| w * l.ln_pdf_unit(d).exp())
            .sum()
    }

    /// `scale · pdf` at a unit direction: the represented function.
    #[inline]
    pub fn value_unit(&self, d: [f64; 3]) -> f64 {
        self.scale * self.pdf_unit(d)
    }
}
