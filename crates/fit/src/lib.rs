//! Fitting a basis to samples: projection for the orthonormal families, weighted linear least squares for every
//! family, optional Tikhonov regularization, and SH windowing against ringing.
//!
//! Least squares minimizes `Σ_s w_s (f_s - Σ_k c_k B_k(d_s))² + λ Σ_k c_k²` per channel. The weighted design
//! matrix `√w B` is never formed whole: samples are reduced block by block to the triangular factor `R` of
//! `[√w B | √w f]` (a tall-skinny QR, blocks in parallel with rayon, merged pairwise with faer's Householder QR),
//! and the final `n x n` system is solved through the SVD of `R₁₁`, which also gives the condition number and
//! the numerical rank. This avoids the normal equations, whose condition number is the square of the problem's.

mod cpu;
pub mod metrics;
mod probes;

pub use probes::{ProbeError, ProbeFitter, ProbeFitters, SetError};

use core::fmt;
use faer::Mat;
use rayon::prelude::*;
use sfr_core::batch::{UnitDirs, WeightedValues};
pub use sfr_core::expansion::{FitInfo, FitMethod, FittedBasis, Window, WindowNotSupported};
use sfr_core::{Basis, BasisError, Domain, Family, LatLong, Samples};

/// What [`fit`] should do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Projection or least squares.
    pub method: FitMethod,
    /// Tikhonov weight λ >= 0 (least squares only).
    pub regularization: f64,
    /// Windowing (SH only).
    pub window: Window,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            method: FitMethod::LeastSquares,
            regularization: 0.0,
            window: Window::None,
        }
    }
}

/// Why a fit failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum FitError {
    /// The basis could not be built.
    Basis(BasisError),
    /// No sample lies in the family's domain (or all of those have zero weight).
    NoSamplesInDomain {
        /// The family.
        family: Family,
    },
    /// Projection needs a family orthonormal on its domain.
    ProjectionNotOrthonormal {
        /// The family.
        family: Family,
    },
    /// Fewer independent samples than coefficients, or numerically so (relative singular value below 1e-13):
    /// add samples, lower the degree, or regularize.
    RankDeficient {
        /// Numerical rank found.
        rank: usize,
        /// Number of coefficients.
        coefficients: usize,
    },
    /// Windowing is defined for `sh` only.
    WindowNotSupported {
        /// The family.
        family: Family,
    },
    /// A negative or non-finite regularization weight.
    BadRegularization(f64),
    /// The linear algebra failed (SVD did not converge).
    Solver(String),
    /// The fit would need more memory than allowed ([`fit_within`], [`memory_estimate`]).
    MemoryLimit {
        /// Estimated peak bytes.
        needed: u64,
        /// The limit in bytes.
        limit: u64,
        /// Number of coefficients.
        coefficients: usize,
    },
    /// Projection with fewer samples than coefficients: the data cannot determine them.
    TooFewSamples {
        /// Samples with positive weight in the domain.
        samples: usize,
        /// Number of coefficients.
        coefficients: usize,
    },
    /// The coefficients overflow `f64` (input values near the `f64` limit).
    Overflow,
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitError::Basis(e) => e.fmt(f),
            FitError::NoSamplesInDomain { family } => {
                write!(
                    f,
                    "no sample with positive weight lies in the domain of '{family}'"
                )
            }
            FitError::ProjectionNotOrthonormal { family } => {
                write!(
                    f,
                    "'{family}' is not orthonormal, so projection does not fit it; use least squares"
                )
            }
            FitError::RankDeficient { rank, coefficients } => write!(
                f,
                "least squares is rank deficient (rank {rank} of {coefficients} coefficients): add samples, lower \
                 the degree or regularize"
            ),
            FitError::WindowNotSupported { family } => {
                write!(f, "windowing is defined for 'sh' only, not '{family}'")
            }
            FitError::BadRegularization(l) => {
                write!(f, "regularization {l} must be finite and >= 0")
            }
            FitError::Solver(e) => write!(f, "linear solver failed: {e}"),
            FitError::MemoryLimit {
                needed,
                limit,
                coefficients,
            } => write!(
                f,
                "fitting {coefficients} coefficients needs about {:.1} GB, above the memory limit of {:.1} GB: \
                 lower the degree or raise the limit",
                *needed as f64 / 1e9,
                *limit as f64 / 1e9
            ),
            FitError::TooFewSamples {
                samples,
                coefficients,
            } => write!(
                f,
                "projection onto {coefficients} coefficients needs at least as many samples, not {samples}: lower \
                 the degree or add samples"
            ),
            FitError::Overflow => write!(
                f,
                "the coefficients overflow f64: the input values are too large; scale them down"
            ),
        }
    }
}

impl std::error::Error for FitError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            FitError::Basis(e) => Some(e),
            _ => None,
        }
    }
}

impl From<WindowNotSupported> for FitError {
    fn from(e: WindowNotSupported) -> Self {
        FitError::WindowNotSupported { family: e.family }
    }
}

impl From<BasisError> for FitError {
    fn from(e: BasisError) -> Self {
        FitError::Basis(e)
    }
}

/// Samples in the family's domain with positive weight, by index.
fn in_domain(samples: &Samples, family: Family) -> Vec<usize> {
    (0..samples.len())
        .filter(|&i| samples.weights()[i] > 0.0 && family.domain().contains(samples.dirs()[i]))
        .collect()
}

/// The option checks of every fit: windows for SH only, a finite regularization >= 0.
fn check_options(family: Family, options: &FitOptions) -> Result<(), FitError> {
    if options.window != Window::None && family != Family::Sh {
        return Err(FitError::WindowNotSupported { family });
    }
    if !(options.regularization.is_finite() && options.regularization >= 0.0) {
        return Err(FitError::BadRegularization(options.regularization));
    }
    Ok(())
}

/// Whether `used` samples can determine `n` coefficients by the chosen method (regularized least squares can do
/// with fewer).
fn check_sample_count(
    family: Family,
    options: &FitOptions,
    used: usize,
    n: usize,
) -> Result<(), FitError> {
    if used == 0 {
        return Err(FitError::NoSamplesInDomain { family });
    }
    if used < n {
        match options.method {
            FitMethod::LeastSquares if options.regularization == 0.0 => {
                return Err(FitError::RankDeficient {
                    rank: used,
                    coefficients: n,
                });
            }
            FitMethod::Projection => {
                return Err(FitError::TooFewSamples {
                    samples: used,
                    coefficients: n,
                });
            }
            FitMethod::LeastSquares => {}
        }
    }
    Ok(())
}

/// The rank test and condition number of a least-squares problem from its singular values `s`: unregularized, a
/// singular value below `1e-13` of the largest is a [`FitError::RankDeficient`]; returns the condition number.
fn spectrum_condition(s: &[f64], lambda: f64) -> Result<f64, FitError> {
    let n = s.len();
    let smax = s.iter().cloned().fold(0.0, f64::max);
    let smin = s.iter().cloned().fold(f64::INFINITY, f64::min);
    let rank = s.iter().filter(|&&x| x > 1e-13 * smax).count();
    if lambda == 0.0 && rank < n {
        return Err(FitError::RankDeficient {
            rank,
            coefficients: n,
        });
    }
    let condition = if lambda == 0.0 {
        smax / smin
    } else {
        (smax * smax + lambda).sqrt() / (smin * smin + lambda).sqrt()
    };
    Ok(condition)
}

/// Fits `basis` to the samples that lie in its domain (others are ignored; for a hemispherical family the
/// lower hemisphere of an environment map does not count).
///
/// ```
/// use sfr_core::{Basis, Family, Samples};
/// use sfr_fit::{fit, FitOptions};
/// use sfr_core::quadrature::SphereQuadrature;
/// // f = 2 Y_0^0 + 0.5 Y_1^0 sampled on an exact quadrature grid
/// let q = SphereQuadrature::sphere(8, 8);
/// let values: Vec<f64> = q.dirs.iter().map(|d| 2.0 * 0.28209479177387814 + 0.5 * 0.4886025119029199 * d[2]).collect();
/// let samples = Samples::new(q.dirs.clone(), values, 1, Some(q.weights.clone())).unwrap();
/// let fitted = fit(&samples, &Basis::new(Family::Sh, 2).unwrap(), &FitOptions::default()).unwrap();
/// assert!((fitted.coefficients()[0][0] - 2.0).abs() < 1e-12 && (fitted.coefficients()[0][2] - 0.5).abs() < 1e-12);
/// ```
pub fn fit(
    samples: &Samples,
    basis: &Basis,
    options: &FitOptions,
) -> Result<FittedBasis, FitError> {
    fit_within(samples, basis, options, DEFAULT_MEMORY_LIMIT)
}

/// The memory limit of [`fit`]: 4 GiB.
pub const DEFAULT_MEMORY_LIMIT: u64 = 4 << 30;

/// Estimated peak bytes of a fit of `coefficients` functions and `channels` channels to `samples` samples
/// (those with positive weight in the domain) on `threads` threads; what [`fit_within`] checks before it allocates.
///
/// - Least squares (tall-skinny QR): each thread factors a block of `b = max(8 (n + c), 1024)` rows of `n + c`
///   columns (twice that with the factorization's workspace), every block's triangular factor is kept until the
///   merge tree combines them (three factors per merge and thread), and the SVD of the `n x n` factor needs four
///   `n x n` matrices: `8 [2 T b (n + c) + ⌈s / b⌉ (n + c)² + 3 T (n + c)² + 4 n²]` bytes.
/// - Projection: the partial sums of every parallel piece (`n c` per piece) and the per-thread tables of the batched
///   kernels, measured at 8 KiB per function and thread (peak RSS of degrees 50, 100 and 200 on a 1024x512 map).
///
/// ```
/// use sfr_fit::{memory_estimate, FitMethod};
/// // SH degree 100 (10201 functions) by least squares on a 1024x512 map: tens of gigabytes
/// assert!(memory_estimate(10_201, 3, 524_288, FitMethod::LeastSquares, 2) > 20 << 30);
/// assert!(memory_estimate(9, 3, 524_288, FitMethod::LeastSquares, 2) < 1 << 30);
/// ```
pub fn memory_estimate(
    coefficients: usize,
    channels: usize,
    samples: usize,
    method: FitMethod,
    threads: usize,
) -> u64 {
    let (n, t, s) = (
        coefficients as u128,
        threads.max(1) as u128,
        samples as u128,
    );
    let cols = n + channels as u128;
    let bytes = match method {
        FitMethod::LeastSquares => {
            let b = (8 * cols).max(1024);
            let blocks = s.div_ceil(b).max(1);
            8 * (2 * t * b.min(s.max(1)) * cols
                + blocks * cols * cols
                + 3 * t * cols * cols
                + 4 * n * n)
        }
        FitMethod::Projection => {
            let pieces = s.div_ceil(4096).max(1) + t;
            8 * n * channels as u128 * pieces + 8192 * n * t
        }
    };
    bytes.min(u64::MAX as u128) as u64
}

/// [`fit`] with a memory limit in bytes: a fit whose [`memory_estimate`] exceeds it is refused before anything
/// large is allocated ([`FitError::MemoryLimit`]); so is one that the data cannot determine (least squares without
/// regularization, or projection, with fewer samples than coefficients).
///
/// ```
/// use sfr_core::{Basis, Family, Samples};
/// use sfr_fit::{fit_within, FitError, FitOptions};
/// let samples = Samples::new(vec![[0.0, 0.0, 1.0]; 500], vec![1.0; 500], 1, None).unwrap();
/// // SH degree 1000 has 1002001 coefficients: refused at once, not gigabytes later
/// let basis = Basis::new(Family::Sh, 1000).unwrap();
/// let e = fit_within(&samples, &basis, &FitOptions::default(), 1 << 30).unwrap_err();
/// assert!(matches!(e, FitError::RankDeficient { rank: 500, .. }));
/// ```
pub fn fit_within(
    samples: &Samples,
    basis: &Basis,
    options: &FitOptions,
    memory_limit: u64,
) -> Result<FittedBasis, FitError> {
    let family = basis.family();
    check_options(family, options)?;
    let used = in_domain(samples, family);
    let n = basis.len();
    check_sample_count(family, options, used.len(), n)?;
    let needed = memory_estimate(
        n,
        samples.channels(),
        used.len(),
        options.method,
        rayon::current_num_threads(),
    );
    if needed > memory_limit {
        return Err(FitError::MemoryLimit {
            needed,
            limit: memory_limit,
            coefficients: n,
        });
    }
    let (mut coefficients, condition) = match options.method {
        FitMethod::Projection => {
            if !family.is_orthonormal() {
                return Err(FitError::ProjectionNotOrthonormal { family });
            }
            (project(samples, basis, &used), None)
        }
        FitMethod::LeastSquares => {
            // (each faer call cleans the AVX state it leaves behind, which slows later SSE code 15x: crate::cpu)
            let (c, cond) = least_squares(samples, basis, &used, options.regularization)?;
            (c, Some(cond))
        }
    };
    if coefficients.iter().flatten().any(|c| !c.is_finite()) {
        return Err(FitError::Overflow);
    }
    let mut fitted = FittedBasis::new(basis.clone(), std::mem::take(&mut coefficients))
        .map_err(|_| FitError::Overflow)?
        .with_info(FitInfo {
            method: options.method,
            regularization: options.regularization,
            condition,
            samples_used: used.len(),
        });
    fitted.apply_window(options.window)?;
    Ok(fitted)
}

/// The weakest Sloan window whose reconstruction has its minimum over the samples at or above `target_min`
/// (Sloan 2008 picks the strength against negative lobes; `target_min = 0` asks for a non-negative
/// reconstruction at the samples). Searched by bisection on log10 λ in [-10, 4] over at most 20000 samples
/// (evenly strided); returns `None` if even λ = 10⁴ does not reach the target.
pub fn sloan_strength_for_minimum(
    fitted: &FittedBasis,
    samples: &Samples,
    target_min: f64,
) -> Option<f64> {
    let stride = (samples.len() / 20_000).max(1);
    let picks: Vec<usize> = in_domain(samples, fitted.basis().family())
        .into_iter()
        .step_by(stride)
        .collect();
    let degree = fitted.basis().degree();
    let values: Vec<Vec<f64>> = picks
        .par_iter()
        .map(|&i| {
            let mut b = vec![0.0; fitted.basis().len()];
            fitted
                .basis()
                .eval_unit(fitted.basis().domain().clamp(samples.dirs()[i]), &mut b);
            b
        })
        .collect();
    let min_with = |lambda: f64| -> f64 {
        let h: Vec<f64> = fitted
            .basis()
            .indices()
            .map(|(l, _)| Window::Sloan { lambda }.factor(l, degree))
            .collect();
        values
            .par_iter()
            .map(|b| {
                fitted
                    .coefficients()
                    .iter()
                    .map(|c| {
                        c.iter()
                            .zip(b)
                            .zip(&h)
                            .map(|((c, b), h)| c * b * h)
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .reduce(|| f64::INFINITY, f64::min)
    };
    if min_with(0.0) >= target_min {
        return Some(0.0);
    }
    let (mut lo, mut hi) = (-10.0f64, 4.0f64);
    if min_with(10f64.powf(hi)) < target_min {
        return None;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if min_with(10f64.powf(mid)) >= target_min {
            hi = mid
        } else {
            lo = mid
        }
    }
    Some(10f64.powf(hi))
}

/// Projection, accumulated in parallel: `c_k = (A / Σw) Σ w f B_k`, by separation of variables when the
/// samples are the pixels of a latitude-longitude grid, else by the fused batched kernel.
fn project(samples: &Samples, basis: &Basis, used: &[usize]) -> Vec<Vec<f64>> {
    let n = basis.len();
    let ch = samples.channels();
    let area = match basis.domain() {
        Domain::Sphere => 4.0 * core::f64::consts::PI,
        Domain::UpperHemisphere => 2.0 * core::f64::consts::PI,
    };
    let (sums, wsum) = match project_grid(samples, basis, used) {
        Some(s) => s,
        None => project_samples(samples, basis, used),
    };
    let scale = area / wsum;
    // the kernel's sums are interleaved by channel: sums[k·ch + c]
    (0..ch)
        .map(|c| (0..n).map(|k| sums[k * ch + c] * scale).collect())
        .collect()
}

/// The rows `first..first + count` of the latitude-longitude grid that the samples lie on, if the used samples are
/// exactly those rows (all of a spherical map, the upper rows for a hemispherical family).
fn grid_rows(samples: &Samples, used: &[usize]) -> Option<(usize, usize)> {
    let columns = samples.lat_long()?.phi().len();
    // `used` is increasing: its first, last and count tell whether it is rows first..first + count
    let (&start, &last) = (used.first()?, used.last()?);
    let first = start / columns;
    let count = used.len() / columns;
    if !start.is_multiple_of(columns)
        || !used.len().is_multiple_of(columns)
        || last + 1 != (first + count) * columns
    {
        return None;
    }
    Some((first, count))
}

/// The projection sums and the weight sum over the used samples of a latitude-longitude grid
/// ([`Samples::lat_long`]) by separation of variables ([`Basis::project_lat_long`]), bands of 16 rows in
/// parallel, summed in band order; `None` unless the used samples are a run of whole rows of the grid (all
/// of a spherical map, the upper rows for a hemispherical family), all in the domain.
fn project_grid(samples: &Samples, basis: &Basis, used: &[usize]) -> Option<(Vec<f64>, f64)> {
    const BAND: usize = 16;
    let grid = samples.lat_long()?;
    let columns = grid.phi().len();
    let ch = samples.channels();
    let (first, count) = grid_rows(samples, used)?;
    let bands: Vec<Option<(Vec<f64>, f64)>> = (first..first + count)
        .step_by(BAND)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|j0| {
            let rows = j0..(j0 + BAND).min(first + count);
            let band = LatLong::new(
                grid.theta()[rows.clone()].to_vec(),
                grid.phi().to_vec(),
                grid.row_weights()[rows.clone()].to_vec(),
            )
            .ok()?;
            let values = &samples.values()[rows.start * columns * ch..rows.end * columns * ch];
            let mut acc = vec![0.0; basis.len() * ch];
            basis.project_lat_long(&band, values, ch, &mut acc).ok()?;
            let wsum = band.row_weights().iter().sum::<f64>() * columns as f64;
            Some((acc, wsum))
        })
        .collect();
    let mut sums = vec![0.0; basis.len() * ch];
    let mut wsum = 0.0;
    for band in bands {
        let (acc, w) = band?;
        sums.iter_mut().zip(&acc).for_each(|(s, a)| *s += a);
        wsum += w;
    }
    Some((sums, wsum))
}

/// The projection sums and the weight sum over arbitrary samples, by the fused batched kernel
/// ([`Basis::project_batch`]) over chunks of 4096 samples in parallel, summed in chunk order.
fn project_samples(samples: &Samples, basis: &Basis, used: &[usize]) -> (Vec<f64>, f64) {
    let n = basis.len();
    let ch = samples.channels();
    used.par_chunks(4096)
        .map(|chunk| {
            let mut xyz = [const { Vec::new() }; 3];
            let mut values = Vec::with_capacity(chunk.len() * ch);
            let mut weights = Vec::with_capacity(chunk.len());
            for &i in chunk {
                let d = basis.domain().clamp(samples.dirs()[i]);
                for (c, v) in xyz.iter_mut().zip(d) {
                    c.push(v);
                }
                weights.push(samples.weights()[i]);
                values.extend_from_slice(&samples.values()[i * ch..(i + 1) * ch]);
            }
            let mut acc = vec![0.0; n * ch];
            // directions from validated samples, clamped onto the domain: unit to rounding
            let dirs =
                UnitDirs::new(&xyz[0], &xyz[1], &xyz[2]).expect("sample directions are unit");
            let samples = WeightedValues {
                values: &values,
                weights: &weights,
                channels: ch,
            };
            basis
                .project_batch(samples, &dirs, &mut acc)
                .expect("lengths and domain agree by construction");
            (acc, weights.iter().sum::<f64>())
        })
        // collected in chunk order and summed sequentially: the result does not depend on how rayon split
        // the work (a parallel `reduce` would add in a scheduling-dependent order)
        .collect::<Vec<_>>()
        .into_iter()
        .fold((vec![0.0; n * ch], 0.0), |(mut a, wa), (b, wb)| {
            a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
            (a, wa + wb)
        })
}

/// The upper-triangular factor of a stacked matrix, at most `cols` rows.
/// (`thin_R` has min(rows, cols) rows.)
fn triangular_factor(m: &Mat<f64>) -> Mat<f64> {
    crate::cpu::faer_call(|| m.qr().thin_R().to_owned())
}

fn stack(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let cols = a.ncols();
    Mat::from_fn(a.nrows() + b.nrows(), cols, |i, j| {
        if i < a.nrows() {
            a[(i, j)]
        } else {
            b[(i - a.nrows(), j)]
        }
    })
}

/// Merges block factors pairwise in a fixed tree (halves in parallel): deterministic whatever the scheduling.
fn merge_factors(blocks: &[Mat<f64>]) -> Mat<f64> {
    assert!(!blocks.is_empty(), "callers pass at least one block");
    match blocks {
        [only] => only.clone(),
        _ => {
            let (left, right) = blocks.split_at(blocks.len() / 2);
            let (a, b) = rayon::join(|| merge_factors(left), || merge_factors(right));
            triangular_factor(&stack(&a, &b))
        }
    }
}

/// Weighted least squares by tall-skinny QR; returns coefficients and the condition number.
fn least_squares(
    samples: &Samples,
    basis: &Basis,
    used: &[usize],
    lambda: f64,
) -> Result<(Vec<Vec<f64>>, f64), FitError> {
    let n = basis.len();
    let ch = samples.channels();
    let cols = n + ch;
    let block = (8 * cols).max(1024);
    let reduce_block = |chunk: &[usize]| -> Mat<f64> {
        let mut b = vec![0.0; n];
        let mut m = Mat::<f64>::zeros(chunk.len(), cols);
        for (row, &i) in chunk.iter().enumerate() {
            let sw = samples.weights()[i].sqrt();
            basis.eval_unit(basis.domain().clamp(samples.dirs()[i]), &mut b);
            for k in 0..n {
                m[(row, k)] = sw * b[k];
            }
            for c in 0..ch {
                m[(row, n + c)] = sw * samples.values()[i * ch + c];
            }
        }
        triangular_factor(&m)
    };
    let blocks: Vec<Mat<f64>> = used.par_chunks(block).map(reduce_block).collect();
    let r = merge_factors(&blocks);
    if r.nrows() < n {
        return Err(FitError::RankDeficient {
            rank: r.nrows(),
            coefficients: n,
        });
    }
    // R = [[R11, R12], [0, R22]]: minimize ‖R11 c - R12‖² + λ‖c‖² through the SVD of R11.
    let r11 = Mat::from_fn(n, n, |i, j| r[(i, j)]);
    let svd =
        crate::cpu::faer_call(|| r11.thin_svd()).map_err(|e| FitError::Solver(format!("{e:?}")))?;
    let s: Vec<f64> = (0..n).map(|i| svd.S().column_vector()[i]).collect();
    let condition = spectrum_condition(&s, lambda)?;
    let (u, v) = (svd.U(), svd.V());
    let coefficients = (0..ch)
        .map(|c| {
            // t = Uᵀ R12[:, c], scaled by s / (s² + λ), then V t
            let t: Vec<f64> = (0..n)
                .map(|k| {
                    let dot: f64 = (0..n).map(|i| u[(i, k)] * r[(i, n + c)]).sum();
                    dot * s[k] / (s[k] * s[k] + lambda)
                })
                .collect();
            (0..n)
                .map(|j| (0..n).map(|k| v[(j, k)] * t[k]).sum())
                .collect()
        })
        .collect();
    Ok((coefficients, condition))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sfr_core::quadrature::SphereQuadrature;

    fn band_limited(basis: &Basis, quad: &SphereQuadrature, coeffs: &[f64]) -> Samples {
        let mut b = vec![0.0; basis.len()];
        let values = quad
            .dirs
            .iter()
            .map(|d| {
                basis.eval_unit(*d, &mut b);
                b.iter().zip(coeffs).map(|(x, c)| x * c).sum()
            })
            .collect();
        Samples::new(quad.dirs.clone(), values, 1, Some(quad.weights.clone())).unwrap()
    }

    fn pseudo_random(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed | 1;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect()
    }

    #[test]
    fn band_limited_functions_are_recovered_by_projection_and_least_squares() {
        for family in Family::ALL {
            let degree = family.fixed_degree().unwrap_or(6);
            let basis = Basis::new(family, degree).unwrap();
            let l = degree as usize;
            let quad = match family.domain() {
                Domain::Sphere => SphereQuadrature::sphere(2 * l + 4, 4 * l + 4),
                Domain::UpperHemisphere => SphereQuadrature::hemisphere(2 * l + 4, 4 * l + 4),
            };
            let truth = pseudo_random(basis.len(), 42 + u64::from(degree));
            let samples = band_limited(&basis, &quad, &truth);
            let lsq = fit(&samples, &basis, &FitOptions::default()).unwrap();
            let err = lsq.coefficients()[0]
                .iter()
                .zip(&truth)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let tol = if family.is_orthonormal() { 1e-10 } else { 1e-9 };
            assert!(
                err < tol,
                "{family} lsq: {err:e} (condition {:?})",
                lsq.info().condition
            );
            if family.is_orthonormal() {
                let opts = FitOptions {
                    method: FitMethod::Projection,
                    ..FitOptions::default()
                };
                let proj = fit(&samples, &basis, &opts).unwrap();
                let err = proj.coefficients()[0]
                    .iter()
                    .zip(&truth)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-10, "{family} projection: {err:e}");
            } else {
                let opts = FitOptions {
                    method: FitMethod::Projection,
                    ..FitOptions::default()
                };
                assert!(matches!(
                    fit(&samples, &basis, &opts),
                    Err(FitError::ProjectionNotOrthonormal { .. })
                ));
            }
        }
    }

    #[test]
    fn degenerate_problems_are_typed_errors() {
        let basis = Basis::new(Family::Sh, 4).unwrap();
        // three samples for 25 coefficients
        let s = Samples::new(
            vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            vec![1.0; 3],
            1,
            None,
        )
        .unwrap();
        assert!(matches!(
            fit(&s, &basis, &FitOptions::default()),
            Err(FitError::RankDeficient { .. })
        ));
        // all samples in one direction: rank 1 of 25
        let s = Samples::new(vec![[0.0, 0.0, 1.0]; 100], vec![1.0; 100], 1, None).unwrap();
        assert!(matches!(
            fit(&s, &basis, &FitOptions::default()),
            Err(FitError::RankDeficient { rank: 1, .. })
        ));
        // regularized, the same problem has a (minimum-norm-like) solution
        let opts = FitOptions {
            regularization: 1e-6,
            ..FitOptions::default()
        };
        let f = fit(&s, &basis, &opts).unwrap();
        assert!(f.coefficients()[0].iter().all(|c| c.is_finite()));
        // a hemispherical family with every sample below the horizon
        let s = Samples::new(vec![[0.0, 0.0, -1.0]; 10], vec![1.0; 10], 1, None).unwrap();
        let hsh = Basis::new(Family::Hsh, 2).unwrap();
        assert!(matches!(
            fit(&s, &hsh, &FitOptions::default()),
            Err(FitError::NoSamplesInDomain { .. })
        ));
        let opts = FitOptions {
            window: Window::Hann,
            ..FitOptions::default()
        };
        assert!(matches!(
            fit(&s, &hsh, &opts),
            Err(FitError::WindowNotSupported { .. })
        ));
        let opts = FitOptions {
            regularization: -1.0,
            ..FitOptions::default()
        };
        assert!(matches!(
            fit(&s, &hsh, &opts),
            Err(FitError::BadRegularization(_))
        ));
    }

    #[test]
    fn fits_do_not_depend_on_the_thread_count() {
        let basis = Basis::new(Family::Makhotkin, 5).unwrap();
        let quad = SphereQuadrature::hemisphere(60, 150); // 9000 samples: several blocks for both methods
        let samples = band_limited(&basis, &quad, &pseudo_random(basis.len(), 9));
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let four = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        for (family, method) in [
            (Family::Makhotkin, FitMethod::LeastSquares),
            (Family::Hsh, FitMethod::Projection),
        ] {
            let b = Basis::new(family, 5).unwrap();
            let opts = FitOptions {
                method,
                ..FitOptions::default()
            };
            let a = one
                .install(|| fit(&samples, &b, &opts).unwrap())
                .into_coefficients();
            let c = four
                .install(|| fit(&samples, &b, &opts).unwrap())
                .into_coefficients();
            assert_eq!(a, c, "{family} {method:?}");
        }
    }

    #[test]
    fn windows_attenuate_high_bands() {
        for w in [
            Window::Hann,
            Window::Lanczos,
            Window::Sloan { lambda: 0.01 },
        ] {
            assert_eq!(w.factor(0, 8), 1.0);
            let mut prev = 1.0;
            for l in 1..=8 {
                let h = w.factor(l, 8);
                assert!(h < prev && h > 0.0, "{w:?} l={l}");
                prev = h;
            }
        }
    }
}
