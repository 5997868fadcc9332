//! Projection of a latitude-longitude grid by separation of variables.
//!
//! Every family factors as `B_k(θ, φ) = R_k(θ) T_k(φ)` with `T_k` one of `1`, `cos aφ`, `sin aφ`
//! (`docs/BASES.md`, "Azimuthal factor"). On a grid of rows `θ_j` and columns `φ_i` the projection sums
//! therefore split:
//!
//! ```text
//! Σ_j Σ_i w_j f_{j,i,c} B_k(θ_j, φ_i) = Σ_j w_j R_k(θ_j) F_{j,c}(T_k),   F_{j,c}(T) = Σ_i f_{j,i,c} T(φ_i)
//! ```
//!
//! The row sums `F` against the `2A + 1` azimuthal factors (A the highest order) cost `2A + 1` FMAs per pixel
//! and channel, against the hundreds of operations of evaluating every function at every pixel; the radial
//! parts `R_k(θ_j)` are the basis evaluated once per row at the `A + 1` azimuths where the factors are 1
//! (`φ = 0`, and `φ = π / 2a` for `sin aφ`). This is how spherical-harmonic transforms on grids are done (the
//! Legendre transform after a Fourier transform of each ring, e.g. Driscoll and Healy 1994); here the Fourier
//! part is a direct sum, since `A` is small.
//!
//! The row sums run on the lanes of the batch level over the values as stored (channels interleaved): with
//! `C` channels and `W` lanes, lane `l` of vector `p` of a row holds channel `(p W + l) mod C`, so `C = 3`
//! keeps one sum per residue `p mod 3` and the others sort the lanes out at the end. Columns are taken in
//! chunks whose table of factors stays in L1 while every row passes over it; each row keeps its vector sums
//! in the working precision from chunk to chunk and reduces them into `f64` once.

#[cfg(target_arch = "x86_64")]
use super::BatchLevel;
use super::{BLOCK, Elem, Lanes};
use crate::basis::{Basis, BasisError};
use crate::family::{Domain, Family};

/// A latitude-longitude grid: `rows` polar angles `θ_j` (from +z), `columns` azimuths `φ_i`, and one weight
/// per row (for an equirectangular image: the solid angle of each pixel of the row). Pixel `(j, i)` is the
/// direction `(sin θ_j cos φ_i, sin θ_j sin φ_i, cos θ_j)`; values are stored row by row, channels
/// interleaved: `values[(j · columns + i) · C + c]`.
///
/// ```
/// use sfr_core::LatLong;
/// let g = LatLong::equirect(8, 4).unwrap();
/// assert_eq!((g.theta().len(), g.phi().len()), (4, 8));
/// let total: f64 = g.row_weights().iter().sum::<f64>() * 8.0;
/// assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct LatLong {
    theta: Vec<f64>,
    phi: Vec<f64>,
    row_weights: Vec<f64>,
}

impl LatLong {
    /// A grid; errors if `row_weights` and `theta` differ in length, either is empty, `phi` is empty, or a
    /// value is not finite, `θ` outside `[0, π]` or a weight negative.
    pub fn new(
        theta: Vec<f64>,
        phi: Vec<f64>,
        row_weights: Vec<f64>,
    ) -> Result<LatLong, BasisError> {
        if row_weights.len() != theta.len() {
            return Err(BasisError::LengthMismatch {
                what: "theta and row_weights",
                expected: theta.len(),
                got: row_weights.len(),
            });
        }
        let bad_theta = theta
            .iter()
            .position(|t| !(0.0..=core::f64::consts::PI).contains(t));
        let bad_phi = phi.iter().position(|p| !p.is_finite());
        let bad_weight = row_weights
            .iter()
            .position(|w| !(w.is_finite() && *w >= 0.0));
        if theta.is_empty()
            || phi.is_empty()
            || bad_theta.is_some()
            || bad_phi.is_some()
            || bad_weight.is_some()
        {
            return Err(BasisError::BadGrid {
                rows: theta.len(),
                columns: phi.len(),
                bad_row: bad_theta.or(bad_weight),
                bad_column: bad_phi,
            });
        }
        Ok(LatLong {
            theta,
            phi,
            row_weights,
        })
    }

    /// The pixel centres of a `width x height` equirectangular image with the azimuth `2π (i + 0.5) / width`
    /// and `θ = π (j + 0.5) / height`, weighted by the exact solid angle of the pixel.
    pub fn equirect(width: usize, height: usize) -> Result<LatLong, BasisError> {
        use core::f64::consts::{PI, TAU};
        let (w, h) = (width as f64, height as f64);
        let theta = (0..height).map(|j| PI * (j as f64 + 0.5) / h).collect();
        let phi = (0..width).map(|i| TAU * (i as f64 + 0.5) / w).collect();
        let weights = (0..height)
            .map(|j| ring_solid_angle(TAU / w, PI * j as f64 / h, PI * (j + 1) as f64 / h))
            .collect();
        LatLong::new(theta, phi, weights)
    }

    /// Polar angle of each row.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Azimuth of each column.
    pub fn phi(&self) -> &[f64] {
        &self.phi
    }

    /// Weight of each row's pixels.
    pub fn row_weights(&self) -> &[f64] {
        &self.row_weights
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.theta.len() * self.phi.len()
    }

    /// Never true: a grid has at least one row and one column.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The solid angle of the part of the ring `θ0 <= θ <= θ1` that spans `dphi` of azimuth,
/// `dphi (cos θ0 - cos θ1)`, written as a product without the cancellation near the poles.
pub(crate) fn ring_solid_angle(dphi: f64, theta0: f64, theta1: f64) -> f64 {
    dphi * 2.0 * (0.5 * (theta0 + theta1)).sin() * (0.5 * (theta1 - theta0)).sin()
}

/// The azimuthal factor of function `(l, m)`: its order `a = |m|` and whether it is `sin aφ` (else `cos aφ`,
/// 1 for `a = 0`). `docs/BASES.md`: the Makhotkin families put the sine at `m > 0`, the others at `m < 0`.
fn azimuthal(family: Family, m: i32) -> (usize, bool) {
    let makhotkin = matches!(
        family,
        Family::Makhotkin | Family::MakhotkinOrthogonal | Family::MakhotkinModified
    );
    (
        m.unsigned_abs() as usize,
        if makhotkin { m > 0 } else { m < 0 },
    )
}

/// Bytes of the factor table per chunk of columns: a chunk stays in L1 while every row passes over it.
const CHUNK_BYTES: usize = 24 * 1024;

/// Chunks are a multiple of this many columns: a whole number of vector groups (`R` vectors of `W` lanes)
/// for every channel count and lane count, so that only a row's last chunk has a scalar tail.
const CHUNK_COLUMNS: usize = 96;

/// Rows per band (the buffers of a band: at most 16 · 18 · 3 · 16 · 8 B = 110 KiB at degree 8).
const BAND: usize = 16;

/// Factor rows per pass over a chunk (the sums of a pass live in registers: `GROUP · R` vectors).
const GROUP: usize = 6;

/// Lanes of `T` at `level`.
fn lanes<T>(level: super::BatchLevel) -> usize {
    (level.lanes_f32() * 4 / size_of::<T>()).max(1)
}

/// Adds one chunk of a row to its vector sums: `vsums[(t·R + r)·BLOCK + l] += Σ_p values[p·W + l] ·
/// table[t][p·W + l]` over the vectors `p ≡ r (mod R)` of whole groups, where `table` rows are `stride` long
/// and hold each factor repeated `C` times (`table[t · stride + i·C + c] = T_t(φ_i)`); the elements past the
/// whole groups go to `tail[t · C + c]` in `f64`. `R · W` is a multiple of `C`, so lane `l` of a residue `r`
/// always holds channel `(r W + l) mod C`.
#[inline(always)]
fn row_sums<T: Elem, V: Lanes<Elem = T>, const C: usize, const R: usize>(
    values: &[T],
    table: &[T],
    stride: usize,
    factors: usize,
    vsums: &mut [T],
    tail: &mut [f64],
) {
    let len = values.len();
    let vectors = len / V::W / R * R;
    let vsums = &mut vsums[..factors.div_ceil(GROUP) * GROUP * R * BLOCK];
    let mut t0 = 0;
    while t0 < factors {
        let mut acc = [[V::splat(T::ZERO); R]; GROUP];
        for (g, a) in acc.iter_mut().enumerate() {
            for (r, v) in a.iter_mut().enumerate() {
                *v = V::load(&vsums[((t0 + g) * R + r) * BLOCK..]);
            }
        }
        let rows: [&[T]; GROUP] = core::array::from_fn(|g| &table[(t0 + g) * stride..][..len]);
        let mut p = 0;
        while p < vectors {
            for r in 0..R {
                let o = (p + r) * V::W;
                let v = V::load(&values[o..]);
                for (g, a) in acc.iter_mut().enumerate() {
                    a[r] = v.mul_add(V::load(&rows[g][o..]), a[r]);
                }
            }
            p += R;
        }
        for (g, a) in acc.iter().enumerate() {
            for (r, v) in a.iter().enumerate() {
                v.store(&mut vsums[((t0 + g) * R + r) * BLOCK..]);
            }
        }
        for g in 0..GROUP.min(factors - t0) {
            for o in vectors * V::W..len {
                tail[(t0 + g) * C + o % C] += values[o].into() * rows[g][o].into();
            }
        }
        t0 += GROUP;
    }
}

/// A row-sum kernel dispatcher of one channel count.
type RowSums<T> = fn(super::BatchLevel, &[T], &[T], usize, usize, &mut [T], &mut [f64]);

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn row_sums_avx2<T: Elem, const C: usize, const R: usize>(
    v: &[T],
    t: &[T],
    s: usize,
    f: usize,
    vs: &mut [T],
    tail: &mut [f64],
) {
    row_sums::<T, T::Avx2, C, R>(v, t, s, f, vs, tail);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn row_sums_avx512<T: Elem, const C: usize, const R: usize>(
    v: &[T],
    t: &[T],
    s: usize,
    f: usize,
    vs: &mut [T],
    tail: &mut [f64],
) {
    row_sums::<T, T::Avx512, C, R>(v, t, s, f, vs, tail);
}

/// Runs the row sums of `C` channels at `level`.
#[allow(
    unsafe_code,
    reason = "calling target_feature functions after feature detection"
)]
fn run_row_sums<T: Elem, const C: usize, const R: usize>(
    level: super::BatchLevel,
    values: &[T],
    table: &[T],
    stride: usize,
    factors: usize,
    vsums: &mut [T],
    tail: &mut [f64],
) {
    match level {
        // SAFETY: a `Basis` holds `Avx2` only if `BatchLevel::detect` found avx2 and fma.
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Avx2 => unsafe {
            row_sums_avx2::<T, C, R>(values, table, stride, factors, vsums, tail)
        },
        // SAFETY: a `Basis` holds `Avx512` only if `BatchLevel::detect` found avx512f, avx512vl, avx2, fma.
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Avx512 => unsafe {
            row_sums_avx512::<T, C, R>(values, table, stride, factors, vsums, tail)
        },
        #[cfg(target_arch = "x86_64")]
        _ => row_sums::<T, T::Sse, C, R>(values, table, stride, factors, vsums, tail),
        #[cfg(not(target_arch = "x86_64"))]
        _ => row_sums::<T, T::Portable, C, R>(values, table, stride, factors, vsums, tail),
    }
}

/// The row sums of `channels` (1 to 4) and their residue count `R`; `R · W` is a multiple of `C` at every
/// lane count `W` (1 included).
fn row_sums_of<T: Elem>(channels: usize) -> (RowSums<T>, usize) {
    match channels {
        1 => (run_row_sums::<T, 1, 2>, 2),
        2 => (run_row_sums::<T, 2, 2>, 2),
        3 => (run_row_sums::<T, 3, 3>, 3),
        _ => (run_row_sums::<T, 4, 4>, 4),
    }
}

impl Basis {
    /// Adds the projection sums `out[k·C + c] += Σ_j w_j Σ_i values[(j·W + i)·C + c] · B_k(θ_j, φ_i)` over the
    /// pixels of a latitude-longitude grid (`W` columns, `C = channels` from 1 to 4), by separation of
    /// variables (module docs of `batch::latlong`): `2A + 1` multiply-adds per pixel and channel (A = the
    /// degree), far below the cost of evaluating the basis at every pixel, which
    /// [`Basis::project_batch`] pays. The same sums up to rounding (sums in `T` per lane over a row,
    /// then in `f64`).
    ///
    /// ```
    /// use sfr_core::{Basis, Family, LatLong};
    /// let g = LatLong::equirect(64, 32)?;
    /// let sh = Basis::new(Family::Sh, 2)?;
    /// let ones = vec![1.0f32; g.len()];
    /// let mut sums = vec![0.0; sh.len()];
    /// sh.project_lat_long(&g, &ones, 1, &mut sums)?;
    /// // ∫ Y00 dω = √(4π) over the exact pixel solid angles; the functions with m != 0 sum to 0 over
    /// // every ring of 64 evenly spaced azimuths
    /// assert!((sums[0] - (4.0 * std::f64::consts::PI).sqrt()).abs() < 1e-5);
    /// assert!((0..sh.len()).all(|k| sh.lm(k).1 == 0 || sums[k].abs() < 1e-5));
    /// # Ok::<(), sfr_core::BasisError>(())
    /// ```
    ///
    /// Errors: `channels` outside 1..=4 ([`BasisError::BadChannelCount`]), `values`/`out` of the wrong length
    /// ([`BasisError::LengthMismatch`]), a row below the horizon (`θ > π/2`) for a hemispherical family
    /// ([`BasisError::BadGrid`]). Nothing is added then.
    pub fn project_lat_long<T: super::BatchFloat>(
        &self,
        grid: &LatLong,
        values: &[T],
        channels: usize,
        out: &mut [f64],
    ) -> Result<(), BasisError> {
        let (rows, columns) = (grid.theta.len(), grid.phi.len());
        if !(1..=4).contains(&channels) {
            return Err(BasisError::BadChannelCount(channels));
        }
        if values.len() != grid.len() * channels {
            return Err(BasisError::LengthMismatch {
                what: "values and grid pixels times channels",
                expected: grid.len() * channels,
                got: values.len(),
            });
        }
        if out.len() != self.len() * channels {
            return Err(BasisError::LengthMismatch {
                what: "out and functions times channels",
                expected: self.len() * channels,
                got: out.len(),
            });
        }
        if self.domain() == Domain::UpperHemisphere
            && let Some(j) = grid.theta.iter().position(|t| t.cos() < 0.0)
        {
            return Err(BasisError::BadGrid {
                rows,
                columns,
                bad_row: Some(j),
                bad_column: None,
            });
        }
        let order = self.degree() as usize;
        let factors = 2 * order + 1;
        // factor t: 0 -> 1, 2a - 1 -> cos aφ, 2a -> sin aφ; by the angle-addition recurrence in f64 (error
        // about a·eps), each value repeated per channel; rows padded to a whole number of passes with zeros
        let stride = columns * channels;
        // table rows one cache line (f32) or two (f64) longer than a row of values: at a power-of-two width
        // the factor rows of a chunk would otherwise lie a multiple of 4 KiB apart and evict each other from
        // the same L1 sets
        let tstride = stride + BLOCK;
        let padded_factors = factors.div_ceil(GROUP) * GROUP;
        let mut table = vec![T::ZERO; padded_factors * tstride];
        for (i, &phi) in grid.phi.iter().enumerate() {
            let (s1, c1) = phi.sin_cos();
            let (mut c, mut s) = (1.0f64, 0.0f64);
            for t in 0..factors {
                let v = if t == 0 {
                    1.0
                } else if t % 2 == 1 {
                    // advance to order (t + 1) / 2
                    (c, s) = (c * c1 - s * s1, s * c1 + c * s1);
                    c
                } else {
                    s
                };
                for ch in 0..channels {
                    table[t * tstride + i * channels + ch] = T::from_f64(v);
                }
            }
        }
        // rows in bands, so that every buffer below is small and reused (a buffer of all rows would be
        // fresh memory each call, and its page faults would cost more than the sums)
        let (sums, residues) = row_sums_of::<T>(channels);
        let level = self.batch_level();
        let w = lanes::<T>(level);
        let per_row = padded_factors * residues * BLOCK;
        let chunk = (CHUNK_BYTES / (padded_factors * channels * size_of::<T>() * CHUNK_COLUMNS))
            .max(1)
            * CHUNK_COLUMNS
            * channels;
        // the channel of lane l of residue r (a table: a division per value would cost more than the sums)
        let channel: Vec<usize> = (0..residues * w).map(|i| i % channels).collect();
        let kinds: Vec<(usize, bool)> = self
            .indices()
            .map(|(_, m)| azimuthal(self.family(), m))
            .collect();
        let mut vsums = vec![T::ZERO; BAND * per_row];
        let mut fourier = vec![0.0f64; BAND * factors * channels];
        let mut dirs = [const { Vec::new() }; 3];
        let mut radial = super::BasisBlocks::<f64>::new();
        for band in (0..rows).step_by(BAND) {
            let band_rows = BAND.min(rows - band);
            // F[j][t][c]: vector sums per row in T over chunks of columns, reduced once per row in f64
            vsums.fill(T::ZERO);
            fourier.fill(0.0);
            let mut start = 0;
            while start < stride {
                let end = (start + chunk).min(stride);
                for j in 0..band_rows {
                    sums(
                        level,
                        &values[(band + j) * stride..][start..end],
                        &table[start..],
                        tstride,
                        factors,
                        &mut vsums[j * per_row..][..per_row],
                        &mut fourier[j * factors * channels..][..factors * channels],
                    );
                }
                start = end;
            }
            for j in 0..band_rows {
                let f = &mut fourier[j * factors * channels..][..factors * channels];
                let v = &vsums[j * per_row..];
                for t in 0..factors {
                    for r in 0..residues {
                        let lanes = &v[(t * residues + r) * BLOCK..][..w];
                        for (l, x) in lanes.iter().enumerate() {
                            f[t * channels + channel[r * w + l]] += (*x).into();
                        }
                    }
                }
            }
            // radial parts: the basis at φ = 0 and at φ = π / 2a, a = 1..=A, of every row
            dirs.iter_mut().for_each(Vec::clear);
            for &theta in &grid.theta[band..band + band_rows] {
                let (st, ct) = theta.sin_cos();
                for a in 0..=order {
                    let phi = if a == 0 {
                        0.0
                    } else {
                        core::f64::consts::FRAC_PI_2 / a as f64
                    };
                    let (sp, cp) = phi.sin_cos();
                    dirs[0].push(st * cp);
                    dirs[1].push(st * sp);
                    dirs[2].push(ct);
                }
            }
            self.eval_batch_unit(&dirs[0], &dirs[1], &dirs[2], &mut radial);
            for j in 0..band_rows {
                let weight = grid.row_weights[band + j];
                let f = &fourier[j * factors * channels..];
                // a row at a pole is one direction: there B_k does not factor for a family that is
                // discontinuous at the pole (makhotkin-modified takes φ = 0 there), but the sum is
                // B_k(pole) Σ_i f
                let st = grid.theta[band + j].sin();
                let pole = st * st == 0.0;
                for (k, &(a, sine)) in kinds.iter().enumerate() {
                    // R_k(θ_j) = B_k at the azimuth where its factor is 1
                    let r = radial.get(j * (order + 1) + if sine { a } else { 0 }, k) * weight;
                    let t = if a == 0 || pole {
                        0
                    } else if sine {
                        2 * a
                    } else {
                        2 * a - 1
                    };
                    for c in 0..channels {
                        out[k * channels + c] += r * f[t * channels + c];
                    }
                }
            }
        }
        Ok(())
    }
}
