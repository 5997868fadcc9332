//! Many probes on one direction set: a light-probe volume or a folder of environment maps of one size has every
//! probe sampled at the same directions with the same weights, so the fit is one linear operator applied to
//! every probe.
//!
//! [`ProbeFitter`] builds that operator once: `P = (A / Σw) (W B)ᵀ` for projection, and for least squares
//! `P = V diag(s / (s² + λ)) Uᵀ √W` from the thin SVD `√W B = U diag(s) Vᵀ` (the minimizer of
//! `‖√W (B c - f)‖² + λ‖c‖²` for every `f` at once, as stable as the single fit's QR route, and with the same
//! rank test). Fitting a batch of probes is then one matrix product `C = P F`, with the probes' values as the
//! columns of `F`, run in fixed blocks of columns in parallel, so the result does not depend on the thread count.
//! The coefficients agree with [`crate::fit`] on each probe to rounding (the sums run in another order).

use crate::{FitError, FitInfo, FitMethod, FitOptions, FittedBasis, in_domain};
use faer::Mat;
use rayon::prelude::*;
use sfr_core::{Basis, Domain, LatLong, Samples};

/// Columns of `F` (probe channels) per parallel block of the product.
const COLUMN_BLOCK: usize = 64;

/// Why a batch of probes could not be fitted.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ProbeError {
    /// The values of a batch are not `probes x samples x channels` long.
    Length {
        /// Samples per probe on the fitter's direction set.
        samples: usize,
        /// Channels per sample.
        channels: usize,
        /// The length given.
        got: usize,
    },
    /// Channels must be 1..=4.
    Channels(usize),
    /// A probe has a non-finite value.
    NonFinite {
        /// Position of the probe in the batch.
        probe: usize,
        /// Position of the sample in the probe.
        sample: usize,
    },
    /// A probe's coefficients overflow `f64` (values near the `f64` limit).
    Overflow {
        /// Position of the probe in the batch.
        probe: usize,
    },
}

impl core::fmt::Display for ProbeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ProbeError::Length {
                samples,
                channels,
                got,
            } => write!(
                f,
                "{got} values are not a whole number of probes of {samples} samples x {channels} channels"
            ),
            ProbeError::Channels(c) => write!(f, "{c} channels; 1 to 4 are supported"),
            ProbeError::NonFinite { probe, sample } => {
                write!(f, "probe {probe} has a non-finite value at sample {sample}")
            }
            ProbeError::Overflow { probe } => write!(
                f,
                "the coefficients of probe {probe} overflow f64: its values are too large; scale them down"
            ),
        }
    }
}

impl std::error::Error for ProbeError {}

/// The fit of one basis on one direction set, ready for any number of probes sampled there.
///
/// ```
/// use sfr_core::{Basis, Family, Samples};
/// use sfr_core::quadrature::SphereQuadrature;
/// use sfr_fit::{FitOptions, ProbeFitter};
/// let q = SphereQuadrature::sphere(8, 16);
/// let grid = Samples::new(q.dirs.clone(), vec![0.0; q.dirs.len()], 1, Some(q.weights.clone())).unwrap();
/// let fitter = ProbeFitter::new(&grid, &Basis::new(Family::Sh, 2).unwrap(), &FitOptions::default()).unwrap();
/// // two probes, one channel each: a constant 1 and the function z, probe after probe
/// let mut values: Vec<f64> = vec![1.0; q.dirs.len()];
/// values.extend(q.dirs.iter().map(|d| d[2]));
/// let fits = fitter.fit(&values, 1).unwrap();
/// assert!((fits[0].coefficients()[0][0] - 2.0 * core::f64::consts::PI.sqrt()).abs() < 1e-12);
/// assert!((fits[1].coefficients()[0][2] - (4.0 * core::f64::consts::PI / 3.0).sqrt()).abs() < 1e-12);
/// ```
#[derive(Clone, Debug)]
pub struct ProbeFitter {
    basis: Basis,
    options: FitOptions,
    /// Samples of the direction set (every probe has this many).
    samples: usize,
    /// The samples used (positive weight, in the domain), increasing.
    used: Vec<usize>,
    engine: Engine,
    condition: Option<f64>,
}

/// How the coefficients of a probe are computed.
#[derive(Clone, Debug)]
enum Engine {
    /// `n x used.len()`: coefficients = operator · values at the used samples.
    Operator(Mat<f64>),
    /// Projection by separation of variables ([`Basis::project_lat_long`]) over the rows `first..` of the
    /// direction set's latitude-longitude grid (`grid` holds those rows), the sums scaled by `scale`: fewer
    /// operations per probe than the dense operator.
    LatLong {
        grid: LatLong,
        first: usize,
        scale: f64,
    },
}

impl ProbeFitter {
    /// Builds the fit of `basis` on the directions and weights of `grid` (its values are not used): the checks of
    /// [`crate::fit`] (domain, rank, window, regularization, memory at [`crate::DEFAULT_MEMORY_LIMIT`]) run here,
    /// once for every probe.
    pub fn new(grid: &Samples, basis: &Basis, options: &FitOptions) -> Result<Self, FitError> {
        Self::within(grid, basis, options, crate::DEFAULT_MEMORY_LIMIT)
    }

    /// [`ProbeFitter::new`] with a memory limit in bytes for the operator and its factorization
    /// (`3 · 8 · n · samples` bytes: the weighted basis matrix, its left singular vectors and the operator).
    pub fn within(
        grid: &Samples,
        basis: &Basis,
        options: &FitOptions,
        memory_limit: u64,
    ) -> Result<Self, FitError> {
        let family = basis.family();
        crate::check_options(family, options)?;
        let used = in_domain(grid, family);
        let n = basis.len();
        crate::check_sample_count(family, options, used.len(), n)?;
        let needed = 24 * n as u64 * used.len() as u64;
        if needed > memory_limit {
            return Err(FitError::MemoryLimit {
                needed,
                limit: memory_limit,
                coefficients: n,
            });
        }
        let (engine, condition) = match options.method {
            FitMethod::Projection => {
                if !family.is_orthonormal() {
                    return Err(FitError::ProjectionNotOrthonormal { family });
                }
                let engine = match (grid.lat_long(), crate::grid_rows(grid, &used)) {
                    (Some(g), Some((first, count))) => Engine::LatLong {
                        grid: LatLong::new(
                            g.theta()[first..first + count].to_vec(),
                            g.phi().to_vec(),
                            g.row_weights()[first..first + count].to_vec(),
                        )
                        .expect("rows of a valid grid"),
                        first,
                        scale: area(basis) / used.iter().map(|&i| grid.weights()[i]).sum::<f64>(),
                    },
                    _ => Engine::Operator(projection_operator(grid, basis, &used)),
                };
                (engine, None)
            }
            FitMethod::LeastSquares => {
                let (p, c) = least_squares_operator(grid, basis, &used, options.regularization)?;
                (Engine::Operator(p), Some(c))
            }
        };
        if let Engine::Operator(p) = &engine
            && (0..p.ncols()).any(|j| (0..n).any(|k| !p[(k, j)].is_finite()))
        {
            return Err(FitError::Overflow);
        }
        Ok(ProbeFitter {
            basis: basis.clone(),
            options: *options,
            samples: grid.len(),
            used,
            engine,
            condition,
        })
    }

    /// The basis fitted.
    pub fn basis(&self) -> &Basis {
        &self.basis
    }

    /// The options of the fit.
    pub fn options(&self) -> &FitOptions {
        &self.options
    }

    /// Samples per probe: the length of the direction set.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Samples that count (positive weight, in the family's domain).
    pub fn samples_used(&self) -> usize {
        self.used.len()
    }

    /// Fits every probe of a batch: `values` holds probe after probe, each [`ProbeFitter::samples`] samples of
    /// `channels` values in the direction set's order (`values[(probe · samples + sample) · channels + c]`).
    /// Returns one fit per probe, in order.
    pub fn fit(&self, values: &[f64], channels: usize) -> Result<Vec<FittedBasis>, ProbeError> {
        if !(1..=4).contains(&channels) {
            return Err(ProbeError::Channels(channels));
        }
        let per_probe = self.samples * channels;
        if !values.len().is_multiple_of(per_probe) {
            return Err(ProbeError::Length {
                samples: self.samples,
                channels,
                got: values.len(),
            });
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ProbeError::NonFinite {
                probe: i / per_probe,
                sample: i % per_probe / channels,
            });
        }
        let probes = values.len() / per_probe;
        let n = self.basis.len();
        let coefficients = match &self.engine {
            Engine::Operator(p) => self.apply_operator(p, values, channels, probes),
            Engine::LatLong { grid, first, scale } => {
                let rows = grid.len() * channels;
                (0..probes)
                    .into_par_iter()
                    .map(|probe| {
                        let start = (probe * self.samples + first * grid.phi().len()) * channels;
                        let mut sums = vec![0.0; n * channels];
                        self.basis
                            .project_lat_long(
                                grid,
                                &values[start..start + rows],
                                channels,
                                &mut sums,
                            )
                            .expect(
                                "the rows lie in the domain and the lengths agree by construction",
                            );
                        (0..channels)
                            .map(|c| (0..n).map(|k| sums[k * channels + c] * scale).collect())
                            .collect()
                    })
                    .collect()
            }
        };
        let info = FitInfo {
            method: self.options.method,
            regularization: self.options.regularization,
            condition: self.condition,
            samples_used: self.used.len(),
        };
        coefficients
            .into_iter()
            .enumerate()
            .map(|(probe, coefficients)| {
                let mut fitted = FittedBasis::new(self.basis.clone(), coefficients)
                    .map_err(|_| ProbeError::Overflow { probe })?
                    .with_info(info);
                fitted
                    .apply_window(self.options.window)
                    .expect("the window was checked against the family when the fitter was built");
                Ok(fitted)
            })
            .collect()
    }
}

impl ProbeFitter {
    /// `C = P F` in fixed blocks of [`COLUMN_BLOCK`] columns in parallel; returns `[probe][channel][k]`.
    fn apply_operator(
        &self,
        operator: &Mat<f64>,
        values: &[f64],
        channels: usize,
        probes: usize,
    ) -> Vec<Vec<Vec<f64>>> {
        let n = self.basis.len();
        let columns = probes * channels;
        // column j = probe · channels + c of F and of C
        let blocks: Vec<Mat<f64>> = (0..columns)
            .step_by(COLUMN_BLOCK)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|j0| {
                let width = COLUMN_BLOCK.min(columns - j0);
                let f = Mat::from_fn(self.used.len(), width, |i, j| {
                    let (probe, c) = ((j0 + j) / channels, (j0 + j) % channels);
                    values[(probe * self.samples + self.used[i]) * channels + c]
                });
                crate::cpu::faer_call(|| operator * &f)
            })
            .collect();
        (0..probes)
            .map(|probe| {
                (0..channels)
                    .map(|c| {
                        let j = probe * channels + c;
                        let block = &blocks[j / COLUMN_BLOCK];
                        (0..n).map(|k| block[(k, j % COLUMN_BLOCK)]).collect()
                    })
                    .collect()
            })
            .collect()
    }
}

/// The area of the basis's domain.
fn area(basis: &Basis) -> f64 {
    match basis.domain() {
        Domain::Sphere => 4.0 * core::f64::consts::PI,
        Domain::UpperHemisphere => 2.0 * core::f64::consts::PI,
    }
}

/// The weighted basis matrix of the used samples, `used.len() x n`: row `i` is `weight(i) · B(d_i)`, rows in
/// parallel.
fn weighted_basis(
    grid: &Samples,
    basis: &Basis,
    used: &[usize],
    weight: impl Fn(f64) -> f64 + Sync,
) -> Mat<f64> {
    let n = basis.len();
    let rows: Vec<Vec<f64>> = used
        .par_chunks(1024)
        .map(|chunk| {
            let mut b = vec![0.0; n];
            let mut out = Vec::with_capacity(chunk.len() * n);
            for &i in chunk {
                basis.eval_unit(basis.domain().clamp(grid.dirs()[i]), &mut b);
                let w = weight(grid.weights()[i]);
                out.extend(b.iter().map(|x| w * x));
            }
            out
        })
        .collect();
    let flat: Vec<&[f64]> = rows.iter().flat_map(|r| r.chunks_exact(n)).collect();
    Mat::from_fn(used.len(), n, |i, k| flat[i][k])
}

fn projection_operator(grid: &Samples, basis: &Basis, used: &[usize]) -> Mat<f64> {
    let wsum: f64 = used.iter().map(|&i| grid.weights()[i]).sum();
    let scale = area(basis) / wsum;
    weighted_basis(grid, basis, used, |w| scale * w)
        .transpose()
        .to_owned()
}

fn least_squares_operator(
    grid: &Samples,
    basis: &Basis,
    used: &[usize],
    lambda: f64,
) -> Result<(Mat<f64>, f64), FitError> {
    let n = basis.len();
    let a = weighted_basis(grid, basis, used, f64::sqrt);
    let svd =
        crate::cpu::faer_call(|| a.thin_svd()).map_err(|e| FitError::Solver(format!("{e:?}")))?;
    let s: Vec<f64> = (0..n).map(|i| svd.S().column_vector()[i]).collect();
    let condition = crate::spectrum_condition(&s, lambda)?;
    let (u, v) = (svd.U(), svd.V());
    // P = V diag(s / (s² + λ)) Uᵀ √W: scale V's columns, multiply by Uᵀ, scale the columns by √w
    let vs = Mat::from_fn(n, n, |j, k| v[(j, k)] * s[k] / (s[k] * s[k] + lambda));
    let mut p = crate::cpu::faer_call(|| &vs * u.transpose());
    for (col, &i) in used.iter().enumerate() {
        let sw = grid.weights()[i].sqrt();
        for k in 0..n {
            p[(k, col)] *= sw;
        }
    }
    Ok((p, condition))
}

/// Fitters kept by direction set, for fitting many sample sets of which several share one (a folder of maps of
/// a few sizes): [`ProbeFitters::fit`] groups its inputs by directions, weights and channel count, builds a
/// [`ProbeFitter`] for each direction set not seen before, and fits every group in one batch.
///
/// ```
/// use sfr_core::{Basis, Family, Samples};
/// use sfr_fit::{FitOptions, ProbeFitters};
/// let dirs = vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
/// let set = |v: f64| Samples::new(dirs.clone(), vec![v; 6], 1, None).unwrap();
/// let mut fitters = ProbeFitters::new(Basis::new(Family::Sh, 1).unwrap(), FitOptions::default());
/// let fits = fitters.fit(&[&set(1.0), &set(2.0)]).unwrap();
/// assert_eq!(fitters.direction_sets(), 1);
/// assert!((fits[1].coefficients()[0][0] - 2.0 * fits[0].coefficients()[0][0]).abs() < 1e-14);
/// ```
#[derive(Debug)]
pub struct ProbeFitters {
    basis: Basis,
    options: FitOptions,
    memory_limit: u64,
    fitters: Vec<(Samples, ProbeFitter)>,
}

/// Why one of the sample sets given to [`ProbeFitters::fit`] could not be fitted.
#[derive(Clone, Debug, PartialEq)]
pub struct SetError {
    /// Position of the sample set among the inputs.
    pub index: usize,
    /// What went wrong.
    pub error: FitError,
}

impl core::fmt::Display for SetError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "sample set {}: {}", self.index, self.error)
    }
}

impl std::error::Error for SetError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

impl ProbeFitters {
    /// No fitter yet; fits with `options` and the memory limit [`crate::DEFAULT_MEMORY_LIMIT`] per fitter.
    pub fn new(basis: Basis, options: FitOptions) -> Self {
        Self::within(basis, options, crate::DEFAULT_MEMORY_LIMIT)
    }

    /// [`ProbeFitters::new`] with a memory limit per fitter ([`ProbeFitter::within`]).
    pub fn within(basis: Basis, options: FitOptions, memory_limit: u64) -> Self {
        ProbeFitters {
            basis,
            options,
            memory_limit,
            fitters: Vec::new(),
        }
    }

    /// Direction sets seen so far (fitters built).
    pub fn direction_sets(&self) -> usize {
        self.fitters.len()
    }

    /// Fits every sample set, in order; the fits of one direction set are one batch.
    pub fn fit(&mut self, sets: &[&Samples]) -> Result<Vec<FittedBasis>, SetError> {
        let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
        for (index, s) in sets.iter().enumerate() {
            let found = self.fitters.iter().position(|(r, _)| {
                r.channels() == s.channels() && r.dirs() == s.dirs() && r.weights() == s.weights()
            });
            let g = match found {
                Some(g) => g,
                None => {
                    let fitter =
                        ProbeFitter::within(s, &self.basis, &self.options, self.memory_limit)
                            .map_err(|error| SetError { index, error })?;
                    self.fitters.push(((*s).clone(), fitter));
                    self.fitters.len() - 1
                }
            };
            match groups.iter_mut().find(|(k, _)| *k == g) {
                Some((_, members)) => members.push(index),
                None => groups.push((g, vec![index])),
            }
        }
        let mut out: Vec<Option<FittedBasis>> = vec![None; sets.len()];
        for (g, members) in groups {
            let values: Vec<f64> = members
                .iter()
                .flat_map(|&i| sets[i].values().iter().copied())
                .collect();
            let fitted = self.fitters[g]
                .1
                .fit(&values, sets[members[0]].channels())
                // the sets are validated samples of one length and channel count: only overflow can occur
                .map_err(|e| SetError {
                    index: match e {
                        ProbeError::NonFinite { probe, .. } | ProbeError::Overflow { probe } => {
                            members[probe]
                        }
                        _ => members[0],
                    },
                    error: FitError::Overflow,
                })?;
            for (i, f) in members.into_iter().zip(fitted) {
                out[i] = Some(f);
            }
        }
        Ok(out.into_iter().flatten().collect())
    }
}
