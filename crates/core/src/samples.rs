//! Weighted samples of a spherical function: directions, values with one or more channels, weights.

use core::fmt;

/// Why a sample set is rejected.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SampleError {
    /// The set has no sample.
    Empty,
    /// `values.len()` is not `dirs.len() * channels`, or `weights.len() != dirs.len()`.
    LengthMismatch {
        /// What the lengths should have been.
        expected: usize,
        /// What they were.
        got: usize,
    },
    /// Channels must be 1..=4.
    BadChannelCount(usize),
    /// Sample `index` has a zero or non-finite direction.
    BadDirection {
        /// Position of the sample.
        index: usize,
    },
    /// Sample `index` has a non-finite value.
    NonFiniteValue {
        /// Position of the sample.
        index: usize,
    },
    /// Sample `index` has a negative or non-finite weight.
    BadWeight {
        /// Position of the sample.
        index: usize,
        /// The weight.
        weight: f64,
    },
    /// Every weight is zero.
    AllZeroWeights,
    /// Sample `index` is not pixel `index` of the latitude-longitude grid it was said to lie on (direction
    /// off by more than 1e-12, or another weight), or the grid has another number of pixels.
    NotOnGrid {
        /// Position of the first sample that differs (the grid's pixel count if the counts differ).
        index: usize,
    },
}

impl fmt::Display for SampleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SampleError::Empty => f.write_str("the sample set is empty"),
            SampleError::LengthMismatch { expected, got } => {
                write!(
                    f,
                    "sample arrays have inconsistent lengths (expected {expected}, got {got})"
                )
            }
            SampleError::BadChannelCount(c) => write!(f, "{c} channels; 1 to 4 are supported"),
            SampleError::BadDirection { index } => {
                write!(f, "sample {index} has a zero or non-finite direction")
            }
            SampleError::NonFiniteValue { index } => {
                write!(f, "sample {index} has a non-finite value")
            }
            SampleError::BadWeight { index, weight } => {
                write!(
                    f,
                    "sample {index} has weight {weight}; weights must be finite and >= 0"
                )
            }
            SampleError::AllZeroWeights => f.write_str("all sample weights are zero"),
            SampleError::NotOnGrid { index } => {
                write!(
                    f,
                    "sample {index} is not the matching pixel of the latitude-longitude grid"
                )
            }
        }
    }
}

impl std::error::Error for SampleError {}

/// A validated set of weighted samples: unit directions, `channels` values per sample (row-major), weights >= 0
/// not all zero. Weights are solid angles for samples taken from an image (so sums approximate integrals) and 1
/// for plain sample sets.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    dirs: Vec<[f64; 3]>,
    values: Vec<f64>,
    channels: usize,
    weights: Vec<f64>,
    /// The grid the samples are the pixels of, row by row, if they are (projection then separates variables).
    lat_long: Option<crate::LatLong>,
}

impl Samples {
    /// Validates and builds a sample set; directions are normalized, missing weights are 1.
    ///
    /// ```
    /// use sfr_core::Samples;
    /// let s = Samples::new(vec![[0.0, 0.0, 2.0]], vec![1.5], 1, None).unwrap();
    /// assert_eq!(s.dirs()[0], [0.0, 0.0, 1.0]);
    /// assert!(Samples::new(vec![], vec![], 1, None).is_err());
    /// ```
    pub fn new(
        dirs: Vec<[f64; 3]>,
        values: Vec<f64>,
        channels: usize,
        weights: Option<Vec<f64>>,
    ) -> Result<Samples, SampleError> {
        if !(1..=4).contains(&channels) {
            return Err(SampleError::BadChannelCount(channels));
        }
        if dirs.is_empty() {
            return Err(SampleError::Empty);
        }
        if values.len() != dirs.len() * channels {
            return Err(SampleError::LengthMismatch {
                expected: dirs.len() * channels,
                got: values.len(),
            });
        }
        let weights = weights.unwrap_or_else(|| vec![1.0; dirs.len()]);
        if weights.len() != dirs.len() {
            return Err(SampleError::LengthMismatch {
                expected: dirs.len(),
                got: weights.len(),
            });
        }
        let mut dirs = dirs;
        for (index, d) in dirs.iter_mut().enumerate() {
            // the rule of `sfr_core::unit_direction`: finite and not all zero, whatever the magnitude
            *d = crate::direction::normalize(*d).ok_or(SampleError::BadDirection { index })?;
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(SampleError::NonFiniteValue {
                index: i / channels,
            });
        }
        if let Some((index, &weight)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
        {
            return Err(SampleError::BadWeight { index, weight });
        }
        if weights.iter().all(|&w| w == 0.0) {
            return Err(SampleError::AllZeroWeights);
        }
        Ok(Samples {
            dirs,
            values,
            channels,
            weights,
            lat_long: None,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// Always false: a validated set has at least one sample.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Unit directions.
    pub fn dirs(&self) -> &[[f64; 3]] {
        &self.dirs
    }

    /// Values, `channels()` per sample.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Values per sample.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Weights (solid angles for image samples).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The same samples, known to be the pixels of `grid` row by row: sample `j · columns + i` at direction
    /// `(sin θ_j cos φ_i, sin θ_j sin φ_i, cos θ_j)` (to 1e-12) with weight `row_weights[j]`. Fitting by
    /// projection then uses [`crate::Basis::project_lat_long`]. Errors with [`SampleError::NotOnGrid`] if not.
    ///
    /// ```
    /// use sfr_core::{LatLong, Samples};
    /// let g = LatLong::equirect(4, 2).unwrap();
    /// let mut dirs = Vec::new();
    /// for &t in g.theta() {
    ///     for &p in g.phi() {
    ///         dirs.push([t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]);
    ///     }
    /// }
    /// let w: Vec<f64> = (0..8).map(|i| g.row_weights()[i / 4]).collect();
    /// let s = Samples::new(dirs, vec![1.0; 8], 1, Some(w)).unwrap().on_lat_long(g).unwrap();
    /// assert!(s.lat_long().is_some());
    /// ```
    pub fn on_lat_long(mut self, grid: crate::LatLong) -> Result<Samples, SampleError> {
        if grid.len() != self.len() {
            return Err(SampleError::NotOnGrid {
                index: grid.len().min(self.len()),
            });
        }
        let columns = grid.phi().len();
        let azimuths: Vec<(f64, f64)> = grid.phi().iter().map(|p| p.sin_cos()).collect();
        for (j, (&theta, &w)) in grid.theta().iter().zip(grid.row_weights()).enumerate() {
            let (st, ct) = theta.sin_cos();
            for (i, &(sp, cp)) in azimuths.iter().enumerate() {
                let index = j * columns + i;
                let d = self.dirs[index];
                let want = [st * cp, st * sp, ct];
                if self.weights[index] != w || (0..3).any(|c| (d[c] - want[c]).abs() > 1e-12) {
                    return Err(SampleError::NotOnGrid { index });
                }
            }
        }
        self.lat_long = Some(grid);
        Ok(self)
    }

    /// The latitude-longitude grid these samples are the pixels of, if [`Samples::on_lat_long`] said so.
    pub fn lat_long(&self) -> Option<&crate::LatLong> {
        self.lat_long.as_ref()
    }

    /// The same samples with every negative value set to 0, and how many values were negative (EM fits
    /// non-negative functions; images decoded from lossy EXR carry small negative ringing).
    ///
    /// ```
    /// use sfr_core::Samples;
    /// let s = Samples::new(vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], vec![-0.5, 2.0], 1, None).unwrap();
    /// let (clamped, negative) = s.clamp_negative();
    /// assert_eq!((clamped.values(), negative), (&[0.0, 2.0][..], 1));
    /// ```
    pub fn clamp_negative(&self) -> (Samples, usize) {
        let mut out = self.clone();
        let mut negative = 0;
        for v in &mut out.values {
            if *v < 0.0 {
                *v = 0.0;
                negative += 1;
            }
        }
        (out, negative)
    }
}
