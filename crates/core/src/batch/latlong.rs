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

use super::BatchError;
#[cfg(target_arch = "x86_64")]
use super::BatchLevel;
use super::lanes::{LaneSum, Split3};
use super::{BLOCK, Elem, Lanes};
use crate::basis::Basis;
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
    ) -> Result<LatLong, BatchError> {
        if row_weights.len() != theta.len() {
            return Err(BatchError::LengthMismatch {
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
            return Err(BatchError::BadGrid {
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
    pub fn equirect(width: usize, height: usize) -> Result<LatLong, BatchError> {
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

/// Rows per band: one block of the AVX-512 kernel (the vector sums of a band: at most 4 rows · 4 channels · 18
/// factors · 64 B = 18 KiB at degree 8).
const BAND: usize = 4;

/// Factor rows per pass over a chunk.
const GROUP: usize = 6;

/// Rows one pass of the AVX-512 kernel sums together: their `4 · GROUP` sums and the `GROUP` factors of a
/// column take 30 of the 32 vector registers, and each factor loaded serves 4 rows (one row at a time, the
/// kernel would wait on loads: `GROUP + 1` per `GROUP` FMAs). Narrower levels (16 registers) take one row.
const ROWS_AVX512: usize = 4;

/// Lanes of `T` at `level`.
fn lanes<T>(level: super::BatchLevel) -> usize {
    (level.lanes_f32() * 4 / size_of::<T>()).max(1)
}

/// The factor table of a chunk and the sums of one channel of a block of rows that [`block_sums`] adds to:
/// vector sums `vsums[r·vs + t·W + l]` of row `r`, and `f64` sums `tail[r·rs + t·ts]` of the columns past the
/// whole vectors.
struct ChunkSums<'a, T> {
    table: &'a [T],
    tstride: usize,
    factors: usize,
    vsums: &'a mut [T],
    vs: usize,
    tail: &'a mut [f64],
    rs: usize,
    ts: usize,
}

/// Adds one chunk of `RB` rows of one channel to their vector sums: `vsums[r·vs + t·W + l] += Σ_p
/// planes[r][p·W + l] · table[t·tstride + p·W + l]` over the whole vectors `p` of the chunk, for `t <
/// factors` rounded up to whole groups (the table's padding rows are zero); the columns past the whole
/// vectors go to `tail[r·rs + t·ts]` in `f64`.
#[inline(always)]
fn block_sums<T: Elem, V: Lanes<Elem = T>, const RB: usize>(
    tok: V::Token,
    planes: [&[T]; RB],
    s: &mut ChunkSums<'_, T>,
) {
    let (vs, rs, ts) = (s.vs, s.rs, s.ts);
    let n = planes[0].len();
    let vecs = n / V::W;
    let mut t0 = 0;
    while t0 < s.factors {
        let mut acc = [[V::splat(tok, T::ZERO); GROUP]; RB];
        for (r, a) in acc.iter_mut().enumerate() {
            for (g, v) in a.iter_mut().enumerate() {
                *v = V::load(tok, &s.vsums[r * vs + (t0 + g) * V::W..]);
            }
        }
        let rows: [&[T]; GROUP] = core::array::from_fn(|g| &s.table[(t0 + g) * s.tstride..][..n]);
        let planes: [&[T]; RB] = core::array::from_fn(|r| &planes[r][..n]);
        let mut p = 0;
        while p < vecs {
            let o = p * V::W;
            // (loops, not closures: a closure would be compiled without the caller's target features)
            let mut f = [V::splat(tok, T::ZERO); GROUP];
            for (g, x) in f.iter_mut().enumerate() {
                *x = V::load(tok, &rows[g][o..]);
            }
            for (r, a) in acc.iter_mut().enumerate() {
                let v = V::load(tok, &planes[r][o..]);
                for (x, fg) in a.iter_mut().zip(&f) {
                    *x = v.mul_add(*fg, *x);
                }
            }
            p += 1;
        }
        for (r, a) in acc.iter().enumerate() {
            for (g, v) in a.iter().enumerate() {
                v.store(&mut s.vsums[r * vs + (t0 + g) * V::W..]);
            }
        }
        for (g, row) in rows.iter().enumerate().take(s.factors - t0) {
            for (r, plane) in planes.iter().enumerate() {
                for o in vecs * V::W..n {
                    s.tail[r * rs + (t0 + g) * ts] += plane[o].into() * row[o].into();
                }
            }
        }
        t0 += GROUP;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn block_sums_avx2<T: Elem, const RB: usize>(p: [&[T]; RB], s: &mut ChunkSums<'_, T>) {
    block_sums::<T, T::Avx2, RB>(super::lanes::Avx2Fma::here(), p, s);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn block_sums_avx512<T: Elem, const RB: usize>(p: [&[T]; RB], s: &mut ChunkSums<'_, T>) {
    block_sums::<T, T::Avx512, RB>(super::lanes::Avx512::here(), p, s);
}

/// Runs [`block_sums`] at `level`.
#[allow(
    unsafe_code,
    reason = "calling target_feature functions after feature detection"
)]
fn run_block_sums<T: Elem, const RB: usize>(
    level: super::BatchLevel,
    p: [&[T]; RB],
    s: &mut ChunkSums<'_, T>,
) {
    match level {
        // SAFETY: a `Basis` holds `Avx2` only if `BatchLevel::detect` found avx2 and fma.
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Avx2 => unsafe { block_sums_avx2::<T, RB>(p, s) },
        // SAFETY: a `Basis` holds `Avx512` only if `BatchLevel::detect` found avx512f, avx512vl, avx2, fma.
        #[cfg(target_arch = "x86_64")]
        BatchLevel::Avx512 => unsafe { block_sums_avx512::<T, RB>(p, s) },
        #[cfg(target_arch = "x86_64")]
        _ => block_sums::<T, T::Sse, RB>(super::lanes::Sse2::new(), p, s),
        #[cfg(not(target_arch = "x86_64"))]
        _ => block_sums::<T, T::Portable, RB>(super::lanes::Free, p, s),
    }
}

/// Copies the columns `start..start + n` of `rows` rows of interleaved values (`C` channels, rows `stride`
/// values apart) into planes: `planar[(j·C + c)·n + i] = values[j·stride + (start + i)·C + c]`.
fn deinterleave<T: Copy, const C: usize>(
    values: &[T],
    stride: usize,
    rows: usize,
    start: usize,
    n: usize,
    planar: &mut [T],
) {
    for j in 0..rows {
        let src = &values[j * stride + start * C..][..n * C];
        let dst = &mut planar[j * C * n..][..C * n];
        for (i, px) in src.chunks_exact(C).enumerate() {
            for c in 0..C {
                dst[c * n + i] = px[c];
            }
        }
    }
}

/// [`deinterleave`] of three channels on the lanes of `V`: three vector loads, a split in registers and three
/// vector stores per `W` pixels (the scalar loop moves one value at a time); [`Split3::split3`].
#[inline(always)]
fn deinterleave3<T: Elem, V: Split3<Elem = T>>(
    tok: V::Token,
    values: &[T],
    stride: usize,
    rows: usize,
    start: usize,
    n: usize,
    planar: &mut [T],
) {
    let vecs = n / V::W;
    for j in 0..rows {
        let src = &values[j * stride + start * 3..][..n * 3];
        let dst = &mut planar[j * 3 * n..][..3 * n];
        let mut p = 0;
        while p < vecs {
            let o = p * V::W;
            let px = &src[3 * o..];
            let [a, b, c] = V::split3([
                V::load(tok, px),
                V::load(tok, &px[V::W..]),
                V::load(tok, &px[2 * V::W..]),
            ]);
            a.store(&mut dst[o..]);
            b.store(&mut dst[n + o..]);
            c.store(&mut dst[2 * n + o..]);
            p += 1;
        }
        for i in vecs * V::W..n {
            for c in 0..3 {
                dst[c * n + i] = src[3 * i + c];
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn deinterleave3_avx512<T: Elem>(v: &[T], s: usize, r: usize, a: usize, n: usize, p: &mut [T]) {
    deinterleave3::<T, T::Avx512>(super::lanes::Avx512::here(), v, s, r, a, n, p);
}

/// [`deinterleave`] of a run-time channel count (2 to 4) at `level`: three channels at AVX-512 by
/// [`deinterleave3`], the rest by the scalar loop.
#[allow(
    unsafe_code,
    reason = "calling a target_feature function after feature detection"
)]
fn run_deinterleave<T: Elem>(
    level: super::BatchLevel,
    channels: usize,
    (values, stride, rows): (&[T], usize, usize),
    (start, n): (usize, usize),
    planar: &mut [T],
) {
    match channels {
        // SAFETY: a `Basis` holds `Avx512` only if `BatchLevel::detect` found avx512f, avx512vl, avx2, fma.
        #[cfg(target_arch = "x86_64")]
        3 if level == BatchLevel::Avx512 => unsafe {
            deinterleave3_avx512(values, stride, rows, start, n, planar)
        },
        2 => deinterleave::<T, 2>(values, stride, rows, start, n, planar),
        3 => deinterleave::<T, 3>(values, stride, rows, start, n, planar),
        _ => deinterleave::<T, 4>(values, stride, rows, start, n, planar),
    }
}

/// `n` zeros in `storage` from a 64-byte boundary on (vector loads of the kernels never split a cache line;
/// the rows and offsets they load from are multiples of 64 bytes).
fn aligned_zeros<T: Elem>(storage: &mut Vec<T>, n: usize) -> &mut [T] {
    let spare = 64 / size_of::<T>();
    *storage = vec![T::ZERO; n + spare];
    let off = storage.as_ptr().align_offset(64);
    let off = if off <= spare { off } else { 0 };
    &mut storage[off..off + n]
}

/// `f[t·ts] += Σ_l v[t·W + l]` for `t < factors`: a row's vector sums of one channel into `f64`, over
/// `min(W, 8)` independent partial sums (lanes `l` and `l + 8` into the same one; at a constant `W` the loop
/// is straight-line vector code).
#[inline(always)]
fn reduce<T: Elem, const W: usize>(v: &[T], factors: usize, f: &mut [f64], ts: usize) {
    for t in 0..factors {
        let lanes: &[T; W] = v[t * W..][..W].try_into().expect("W lanes");
        let mut acc = [0.0f64; 8];
        for (l, x) in lanes.iter().enumerate() {
            acc[l % 8] += (*x).into();
        }
        f[t * ts] +=
            ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    }
}

/// [`reduce`] on vectors of `V` whose lanes sum in registers ([`LaneSum`]).
#[inline(always)]
fn reduce_lanes<T: Elem, V: LaneSum<Elem = T>>(
    tok: V::Token,
    v: &[T],
    factors: usize,
    f: &mut [f64],
    ts: usize,
) {
    for t in 0..factors {
        f[t * ts] += V::load(tok, &v[t * V::W..]).sum_f64();
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn reduce_avx512<T: Elem>(v: &[T], factors: usize, f: &mut [f64], ts: usize) {
    reduce_lanes::<T, T::Avx512>(super::lanes::Avx512::here(), v, factors, f, ts);
}

/// [`reduce`] at `level` (at AVX-512 each factor's lanes summed in registers, [`reduce_lanes`]).
#[allow(
    unsafe_code,
    reason = "calling a target_feature function after feature detection"
)]
fn run_reduce<T: Elem>(
    level: super::BatchLevel,
    v: &[T],
    factors: usize,
    f: &mut [f64],
    ts: usize,
) {
    match (level, lanes::<T>(level)) {
        // SAFETY: a `Basis` holds `Avx512` only if `BatchLevel::detect` found avx512f, avx512vl, avx2, fma;
        // its vector sums have `T::Avx512::W` lanes (`lanes`)
        #[cfg(target_arch = "x86_64")]
        (BatchLevel::Avx512, _) => unsafe { reduce_avx512::<T>(v, factors, f, ts) },
        (_, 8) => reduce::<T, 8>(v, factors, f, ts),
        (_, 4) => reduce::<T, 4>(v, factors, f, ts),
        (_, 2) => reduce::<T, 2>(v, factors, f, ts),
        _ => reduce::<T, 1>(v, factors, f, ts),
    }
}

/// `out[k·C + c] += Σ_j w_j R_k(θ_j) F_j[t_k·C + c]` over the rows `j` of a band: `radial` holds `B_k` at
/// the `per_row` azimuths of each row (`R_k` is the one at `dir_k`), `fourier` the rows' sums `F_j` (`factors
/// · C` each), `plan[k] = (dir_k, t_k)`; a pole row takes the plain sum `t = 0` (see the caller).
fn contract<const C: usize>(
    radial: &super::BasisBlocks<f64>,
    plan: &[(usize, usize)],
    per_row: usize,
    (fourier, factors): (&[f64], usize),
    rows: &[(f64, bool)],
    out: &mut [f64],
) {
    let nf = plan.len();
    let radial = radial.rows();
    for (k, (&(dir, t), o)) in plan.iter().zip(out.chunks_exact_mut(C)).enumerate() {
        let mut acc = [0.0f64; C];
        for (j, &(weight, pole)) in rows.iter().enumerate() {
            let i = j * per_row + dir;
            let r = radial[(i / BLOCK) * nf + k].0[i % BLOCK] * weight;
            let f = &fourier[j * factors * C + if pole { 0 } else { t * C }..][..C];
            for (a, fc) in acc.iter_mut().zip(f) {
                *a += r * fc;
            }
        }
        for (x, a) in o.iter_mut().zip(acc) {
            *x += a;
        }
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
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// Errors: `channels` outside 1..=4 ([`BatchError::BadChannelCount`]), `values`/`out` of the wrong length
    /// ([`BatchError::LengthMismatch`]), a row below the horizon (`θ > π/2`) for a hemispherical family
    /// ([`BatchError::BadGrid`]). Nothing is added then.
    pub fn project_lat_long<T: super::BatchFloat>(
        &self,
        grid: &LatLong,
        values: &[T],
        channels: usize,
        out: &mut [f64],
    ) -> Result<(), BatchError> {
        let (rows, columns) = (grid.theta.len(), grid.phi.len());
        if !(1..=4).contains(&channels) {
            return Err(BatchError::BadChannelCount(channels));
        }
        if values.len() != grid.len() * channels {
            return Err(BatchError::LengthMismatch {
                what: "values and grid pixels times channels",
                expected: grid.len() * channels,
                got: values.len(),
            });
        }
        if out.len() != self.len() * channels {
            return Err(BatchError::LengthMismatch {
                what: "out and functions times channels",
                expected: self.len() * channels,
                got: out.len(),
            });
        }
        if self.domain() == Domain::UpperHemisphere
            && let Some(j) = grid.theta.iter().position(|t| t.cos() < 0.0)
        {
            return Err(BatchError::BadGrid {
                rows,
                columns,
                bad_row: Some(j),
                bad_column: None,
            });
        }
        let order = self.degree() as usize;
        let factors = 2 * order + 1;
        // factor t: 0 -> 1, 2a - 1 -> cos aφ, 2a -> sin aφ; by the angle-addition recurrence in f64 (error
        // about a·eps); rows padded with zeros to whole groups
        // table rows one cache line (f32) or two (f64) longer than a row: at a power-of-two width the factor
        // rows of a chunk would otherwise lie a multiple of 4 KiB apart and evict each other from the same L1
        // sets
        let stride = columns * channels;
        let tstride = columns.div_ceil(BLOCK) * BLOCK + BLOCK;
        let padded_factors = factors.div_ceil(GROUP) * GROUP;
        let mut table_storage = Vec::new();
        let table = aligned_zeros::<T>(&mut table_storage, padded_factors * tstride);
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
                table[t * tstride + i] = T::from_f64(v);
            }
        }
        // rows in bands, so that every buffer below is small and reused (a buffer of all rows would be
        // fresh memory each call, and its page faults would cost more than the sums)
        let level = self.batch_level();
        let w = lanes::<T>(level);
        #[cfg(target_arch = "x86_64")]
        let block_rows = if level == BatchLevel::Avx512 {
            ROWS_AVX512
        } else {
            1
        };
        #[cfg(not(target_arch = "x86_64"))]
        let block_rows = 1;
        // vector sums of one row and channel
        let vs = padded_factors * w;
        // columns per chunk: a multiple of every lane count
        let chunk = (CHUNK_BYTES / (padded_factors * size_of::<T>()) / BLOCK).max(1) * BLOCK;
        // per function: the azimuth (index a) at which its factor is 1, and the factor's row of the table
        let plan: Vec<(usize, usize)> = self
            .indices()
            .map(|(_, m)| match azimuthal(self.family(), m) {
                (0, _) => (0, 0),
                (a, true) => (a, 2 * a),
                (a, false) => (0, 2 * a - 1),
            })
            .collect();
        // (sin φ, cos φ) of those azimuths: φ = 0 and φ = π / 2a
        let azimuths: Vec<(f64, f64)> = (0..=order)
            .map(|a| {
                if a == 0 {
                    (0.0, 1.0)
                } else {
                    (core::f64::consts::FRAC_PI_2 / a as f64).sin_cos()
                }
            })
            .collect();
        let mut vsums_storage = Vec::new();
        let vsums = aligned_zeros::<T>(&mut vsums_storage, BAND * channels * vs);
        let mut fourier = vec![0.0f64; BAND * factors * channels];
        // the planes of one block of rows (L1 with the factor table's chunk: 4 · 3 · 336 · 4 B = 16 KiB)
        let mut planar_storage = Vec::new();
        let planar = aligned_zeros::<T>(
            &mut planar_storage,
            if channels > 1 {
                ROWS_AVX512 * channels * chunk.min(columns)
            } else {
                0
            },
        );
        let mut dirs = [const { Vec::new() }; 3];
        let mut radial = super::BasisBlocks::<f64>::new();
        for band in (0..rows).step_by(BAND) {
            let band_rows = BAND.min(rows - band);
            // F[j][t][c]: vector sums per row and channel in T over chunks of columns, reduced once per row
            // in f64; the rows of a band in blocks that share the factor loads
            vsums.fill(T::ZERO);
            fourier.fill(0.0);
            let mut start = 0;
            while start < columns {
                let n = chunk.min(columns - start);
                let table = &table[start..];
                let mut j = 0;
                while j < band_rows {
                    let rb = if block_rows <= band_rows - j {
                        block_rows
                    } else {
                        1
                    };
                    let block = &values[(band + j) * stride..(band + j + rb) * stride];
                    // the plane of channel c of row r of the block
                    let (src, src_stride): (&[T], usize) = if channels == 1 {
                        (&block[start..], columns)
                    } else {
                        run_deinterleave(level, channels, (block, stride, rb), (start, n), planar);
                        (&*planar, channels * n)
                    };
                    for c in 0..channels {
                        let plane = |r: usize| &src[r * src_stride + c * n..][..n];
                        let mut sums = ChunkSums {
                            table,
                            tstride,
                            factors,
                            vsums: &mut vsums[(j * channels + c) * vs..],
                            vs: channels * vs,
                            tail: &mut fourier[j * factors * channels + c..],
                            rs: factors * channels,
                            ts: channels,
                        };
                        if rb == ROWS_AVX512 {
                            let planes: [&[T]; ROWS_AVX512] = core::array::from_fn(plane);
                            run_block_sums(level, planes, &mut sums);
                        } else {
                            run_block_sums(level, [plane(0)], &mut sums);
                        }
                    }
                    j += rb;
                }
                start += n;
            }
            for j in 0..band_rows {
                for c in 0..channels {
                    run_reduce(
                        level,
                        &vsums[(j * channels + c) * vs..][..vs],
                        factors,
                        &mut fourier[j * factors * channels + c..],
                        channels,
                    );
                }
            }
            // radial parts: the basis at φ = 0 and at φ = π / 2a, a = 1..=A, of every row
            dirs.iter_mut().for_each(Vec::clear);
            for &theta in &grid.theta[band..band + band_rows] {
                let (st, ct) = theta.sin_cos();
                for &(sp, cp) in &azimuths {
                    dirs[0].push(st * cp);
                    dirs[1].push(st * sp);
                    dirs[2].push(ct);
                }
            }
            self.eval_blocks(&dirs[0], &dirs[1], &dirs[2], &mut radial);
            // a row at a pole is one direction: there B_k does not factor for a family that is discontinuous
            // at the pole (makhotkin-modified takes φ = 0 there), but the sum is B_k(pole) Σ_i f
            let mut band_weights = [(0.0, false); BAND];
            for (j, bw) in band_weights[..band_rows].iter_mut().enumerate() {
                let st = grid.theta[band + j].sin();
                *bw = (grid.row_weights[band + j], st * st == 0.0);
            }
            let contract = match channels {
                1 => contract::<1>,
                2 => contract::<2>,
                3 => contract::<3>,
                _ => contract::<4>,
            };
            contract(
                &radial,
                &plan,
                order + 1,
                (&fourier, factors),
                &band_weights[..band_rows],
                out,
            );
        }
        Ok(())
    }
}
