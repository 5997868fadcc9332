//! Error metrics between an original spherical function and its reconstruction.
//!
//! - [`error_metrics`]: solid-angle-weighted RMSE, relative RMSE and maximum error over the samples of the
//!   family's domain (the caller gives samples outside the domain weight 0);
//! - [`ssim`]: mean structural similarity (Wang et al. 2004) of two single-channel images, e.g. the tone-mapped
//!   display luminance of [`sfr_core::tonemap`], averaged over a mask (the domain's pixels).
//!
//! ```
//! use sfr_fit::metrics::{error_metrics, ssim};
//! let m = error_metrics(&[1.0, 2.0], &[1.0, 1.0], 1, &[1.0, 3.0]);
//! assert_eq!(m.max_error, 1.0);
//! let (w, h) = (16, 12);
//! let a: Vec<f64> = (0..w * h).map(|i| (i % 7) as f64 / 7.0).collect();
//! assert_eq!(ssim(&a, &a, w, h, &vec![true; w * h]), Some(1.0));
//! // no pixel of a 10x10 image has its whole 11x11 window inside the image
//! assert_eq!(ssim(&a[..100], &a[..100], 10, 10, &[true; 100]), None);
//! ```

use sfr_core::image::EnvImage;
use sfr_core::tonemap::ToneMap;

/// Errors of a reconstruction against the original, over the samples with positive weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorMetrics {
    /// Solid-angle-weighted root mean square error over all channels.
    pub rmse: f64,
    /// `rmse` divided by the weighted RMS of the original.
    pub relative_rmse: f64,
    /// Largest absolute error of any channel of any sample with positive weight.
    pub max_error: f64,
}

/// Weighted error metrics of `reconstruction` against `original`.
///
/// Both hold `channels` values per sample (sample-major: `[s0c0, s0c1, .., s1c0, ..]`), `weights` one weight per
/// sample (the solid angle it stands for, 0 outside the domain). Only samples with `w > 0` count:
///
/// - `rmse = sqrt(Σ_i w_i Σ_c (a_ic - b_ic)² / (C Σ_i w_i))`;
/// - `relative_rmse = rmse / sqrt(Σ_i w_i Σ_c a_ic² / (C Σ_i w_i))`; when the original's RMS is 0 it is 0 if
///   `rmse` is 0 and `+∞` otherwise;
/// - `max_error = max |a_ic - b_ic|`.
///
/// When no sample has a positive weight there is nothing to compare and every field is 0. The values are assumed
/// finite (as [`sfr_core::Samples`] guarantees); a NaN in a counted sample propagates.
///
/// # Panics
/// If `channels` is 0, `original` and `reconstruction` differ in length, or their length is not
/// `weights.len() * channels`.
pub fn error_metrics(
    original: &[f64],
    reconstruction: &[f64],
    channels: usize,
    weights: &[f64],
) -> ErrorMetrics {
    assert!(channels > 0, "error_metrics: channels must be positive");
    assert_eq!(
        original.len(),
        reconstruction.len(),
        "error_metrics: original and reconstruction differ in length"
    );
    assert_eq!(
        original.len(),
        weights.len() * channels,
        "error_metrics: {} values are not {} samples of {channels} channels",
        original.len(),
        weights.len()
    );
    let (mut sum_w, mut sum_err, mut sum_orig, mut max_error) = (0.0, 0.0, 0.0, 0.0_f64);
    let samples = original
        .chunks_exact(channels)
        .zip(reconstruction.chunks_exact(channels));
    for ((a, b), &w) in samples.zip(weights) {
        if w.is_nan() || w <= 0.0 {
            continue;
        }
        let (mut err, mut orig) = (0.0, 0.0);
        for (&a, &b) in a.iter().zip(b) {
            let d = a - b;
            err += d * d;
            orig += a * a;
            // NaN-propagating maximum
            let e = d.abs();
            if e > max_error || e.is_nan() {
                max_error = e;
            }
        }
        sum_w += w;
        sum_err += w * err;
        sum_orig += w * orig;
    }
    if sum_w == 0.0 {
        return ErrorMetrics {
            rmse: 0.0,
            relative_rmse: 0.0,
            max_error: 0.0,
        };
    }
    let norm = channels as f64 * sum_w;
    let rmse = (sum_err / norm).sqrt();
    let rms = (sum_orig / norm).sqrt();
    let relative_rmse = if rms > 0.0 {
        rmse / rms
    } else if rmse == 0.0 {
        0.0
    } else {
        f64::INFINITY
    };
    ErrorMetrics {
        rmse,
        relative_rmse,
        max_error,
    }
}

/// Side of the SSIM window (Wang et al. 2004: 11x11).
pub const SSIM_WINDOW: usize = 11;
/// Standard deviation of the Gaussian SSIM window, in pixels.
pub const SSIM_SIGMA: f64 = 1.5;
/// SSIM stabilizer `C1 = (K1 L)²` with `K1 = 0.01` and dynamic range `L = 1`.
pub const SSIM_C1: f64 = 0.01 * 0.01;
/// SSIM stabilizer `C2 = (K2 L)²` with `K2 = 0.03` and dynamic range `L = 1`.
pub const SSIM_C2: f64 = 0.03 * 0.03;

const RADIUS: usize = SSIM_WINDOW / 2;

/// The normalized 1-D Gaussian taps; the 2-D window is their outer product (MATLAB's
/// `fspecial('gaussian', 11, 1.5)`, `scipy.ndimage.gaussian_filter(sigma=1.5, truncate=3.5)`).
fn gaussian_taps() -> [f64; SSIM_WINDOW] {
    let mut g = [0.0; SSIM_WINDOW];
    for (k, g) in g.iter_mut().enumerate() {
        let x = k as f64 - RADIUS as f64;
        *g = (-0.5 * x * x / (SSIM_SIGMA * SSIM_SIGMA)).exp();
    }
    let sum: f64 = g.iter().sum();
    g.map(|v| v / sum)
}

/// [`ssim`] of two images of one layout as sfr compares them: both mapped to display luminance with the one
/// tone mapping ([`ToneMap::from_reference`] of `reference` over `mask`, then [`ToneMap::display`]), averaged
/// over the pixels of `mask`.
///
/// # Panics
/// If the two images differ in size or `mask` does not have one entry per pixel.
pub fn tone_mapped_ssim(
    reference: &EnvImage,
    reconstruction: &EnvImage,
    mask: &[bool],
) -> Option<f64> {
    assert_eq!(
        (reference.width(), reference.height()),
        (reconstruction.width(), reconstruction.height()),
        "tone_mapped_ssim: the images differ in size"
    );
    let tone = ToneMap::from_reference(reference.data(), reference.channels(), mask);
    let display = |img: &EnvImage| -> Vec<f64> {
        img.data()
            .chunks_exact(img.channels())
            .map(|p| tone.display(p))
            .collect()
    };
    ssim(
        &display(reference),
        &display(reconstruction),
        reference.width(),
        reference.height(),
        mask,
    )
}

/// Mean SSIM (Wang, Bovik, Sheikh and Simoncelli 2004) of two single-channel images.
///
/// `a`, `b` and `mask` are row-major, `width` x `height` (index `y * width + x`), values in [0, 1] (dynamic range
/// `L = 1`, `K1 = 0.01`, `K2 = 0.03`). The local means, (biased, population) variances and covariance are taken
/// with the normalized 11x11 Gaussian window of σ = 1.5, as in Wang's `ssim_index.m`, and the SSIM map
///
/// `S = (2 μa μb + C1)(2 σab + C2) / ((μa² + μb² + C1)(σa² + σb² + C2))`
///
/// is averaged over the pixels whose whole window lies inside the image (`5 <= x < width - 5`,
/// `5 <= y < height - 5`, Wang's "valid" region, which is also what scikit-image averages after cropping
/// `(win_size - 1) / 2` pixels from each border) **and** whose `mask` entry is true. Pixels outside the mask still
/// enter the windows of their neighbours.
///
/// Returns `None` when no pixel qualifies (an image narrower or lower than 11 pixels, or a mask that excludes the
/// whole valid region), and when the mean is not finite (a NaN or infinity inside a window that is averaged);
/// never NaN. The filtering is separable, `O(width · height · 11)` per moment, with a ring of 11 filtered rows.
///
/// # Panics
/// If `a`, `b` or `mask` does not have `width * height` entries.
pub fn ssim(a: &[f64], b: &[f64], width: usize, height: usize, mask: &[bool]) -> Option<f64> {
    let n = width
        .checked_mul(height)
        .expect("ssim: width * height overflows");
    assert_eq!(
        a.len(),
        n,
        "ssim: a has {} pixels, not {width} x {height}",
        a.len()
    );
    assert_eq!(
        b.len(),
        n,
        "ssim: b has {} pixels, not {width} x {height}",
        b.len()
    );
    assert_eq!(
        mask.len(),
        n,
        "ssim: mask has {} entries, not {width} x {height}",
        mask.len()
    );
    if width < SSIM_WINDOW || height < SSIM_WINDOW {
        return None;
    }
    let mut sum = Neumaier::default();
    let mut count = 0usize;
    for_each_valid_ssim(a, b, width, height, |x, y, s| {
        if mask[y * width + x] {
            sum.add(s);
            count += 1;
        }
    });
    if count == 0 {
        return None;
    }
    let mean = sum.value() / count as f64;
    mean.is_finite().then_some(mean)
}

/// Calls `f(x, y, S(x, y))` for every pixel of the valid region, row by row. Requires both sides >= 11.
fn for_each_valid_ssim(
    a: &[f64],
    b: &[f64],
    width: usize,
    height: usize,
    mut f: impl FnMut(usize, usize, f64),
) {
    const MOMENTS: usize = 5;
    let g = gaussian_taps();
    let out_w = width - 2 * RADIUS;
    // ring[slot][moment][x]: horizontally filtered rows; image row r lives in slot r % 11
    let mut ring = vec![0.0; SSIM_WINDOW * MOMENTS * out_w];
    let mut products = vec![0.0; MOMENTS * width];
    let mut acc = vec![0.0; MOMENTS * out_w];

    let mut filter_row = |row: usize, ring: &mut [f64]| {
        let (ra, rb) = (
            &a[row * width..(row + 1) * width],
            &b[row * width..(row + 1) * width],
        );
        let (pa, rest) = products.split_at_mut(width);
        let (pb, rest) = rest.split_at_mut(width);
        let (paa, rest) = rest.split_at_mut(width);
        let (pbb, pab) = rest.split_at_mut(width);
        for x in 0..width {
            let (u, v) = (ra[x], rb[x]);
            pa[x] = u;
            pb[x] = v;
            paa[x] = u * u;
            pbb[x] = v * v;
            pab[x] = u * v;
        }
        let slot = row % SSIM_WINDOW;
        let dst = &mut ring[slot * MOMENTS * out_w..(slot + 1) * MOMENTS * out_w];
        for (src, dst) in products
            .chunks_exact(width)
            .zip(dst.chunks_exact_mut(out_w))
        {
            for (x, d) in dst.iter_mut().enumerate() {
                let window = &src[x..x + SSIM_WINDOW];
                let mut s = 0.0;
                for (&gk, &v) in g.iter().zip(window) {
                    s += gk * v;
                }
                *d = s;
            }
        }
    };

    for row in 0..SSIM_WINDOW - 1 {
        filter_row(row, &mut ring);
    }
    for y in RADIUS..height - RADIUS {
        // rows y - 5 ..= y + 5 are needed; the last one is new
        filter_row(y + RADIUS, &mut ring);
        acc.fill(0.0);
        for (k, &gk) in g.iter().enumerate() {
            let slot = (y - RADIUS + k) % SSIM_WINDOW;
            let src = &ring[slot * MOMENTS * out_w..(slot + 1) * MOMENTS * out_w];
            for (d, &s) in acc.iter_mut().zip(src) {
                *d += gk * s;
            }
        }
        let (ma, rest) = acc.split_at(out_w);
        let (mb, rest) = rest.split_at(out_w);
        let (maa, rest) = rest.split_at(out_w);
        let (mbb, mab) = rest.split_at(out_w);
        for x in 0..out_w {
            let (mx, my) = (ma[x], mb[x]);
            let vx = maa[x] - mx * mx;
            let vy = mbb[x] - my * my;
            let vxy = mab[x] - mx * my;
            let s = ((2.0 * mx * my + SSIM_C1) * (2.0 * vxy + SSIM_C2))
                / ((mx * mx + my * my + SSIM_C1) * (vx + vy + SSIM_C2));
            f(x + RADIUS, y, s);
        }
    }
}

/// Neumaier's compensated sum.
#[derive(Default)]
struct Neumaier {
    sum: f64,
    compensation: f64,
}

impl Neumaier {
    fn add(&mut self, v: f64) {
        let t = self.sum + v;
        if self.sum.abs() >= v.abs() {
            self.compensation += (self.sum - t) + v;
        } else {
            self.compensation += (v - t) + self.sum;
        }
        self.sum = t;
    }

    fn value(&self) -> f64 {
        self.sum + self.compensation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic textured image in [0, 1] (hash noise plus a smooth pattern).
    fn texture(width: usize, height: usize, seed: u64) -> Vec<f64> {
        (0..width * height)
            .map(|i| {
                let (x, y) = ((i % width) as f64, (i / width) as f64);
                let mut h = (i as u64 ^ seed.wrapping_mul(0x9e37_79b9_7f4a_7c15))
                    .wrapping_mul(0xbf58_476d_1ce4_e5b9);
                h ^= h >> 31;
                h = h.wrapping_mul(0x94d0_49bb_1331_11eb);
                h ^= h >> 29;
                let noise = (h >> 11) as f64 / (1u64 << 53) as f64;
                (0.45 + 0.3 * (x / 5.0 + seed as f64).sin() * (y / 3.7).cos() + 0.2 * (noise - 0.5))
                    .clamp(0.0, 1.0)
            })
            .collect()
    }

    /// Direct 2-D evaluation of the SSIM map at (x, y) (window fully inside), for comparison.
    fn naive_map(a: &[f64], b: &[f64], width: usize, x: usize, y: usize) -> (f64, f64, f64) {
        let g = gaussian_taps();
        let (mut ma, mut mb, mut maa, mut mbb, mut mab) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (j, gj) in g.iter().enumerate() {
            for (i, gi) in g.iter().enumerate() {
                let p = (y + j - RADIUS) * width + (x + i - RADIUS);
                let w = gi * gj;
                ma += w * a[p];
                mb += w * b[p];
                maa += w * a[p] * a[p];
                mbb += w * b[p] * b[p];
                mab += w * a[p] * b[p];
            }
        }
        let (vx, vy, vxy) = (maa - ma * ma, mbb - mb * mb, mab - ma * mb);
        let s = ((2.0 * ma * mb + SSIM_C1) * (2.0 * vxy + SSIM_C2))
            / ((ma * ma + mb * mb + SSIM_C1) * (vx + vy + SSIM_C2));
        let luminance = (2.0 * ma * mb + SSIM_C1) / (ma * ma + mb * mb + SSIM_C1);
        (s, luminance, ma)
    }

    fn naive_mean(a: &[f64], b: &[f64], width: usize, height: usize, mask: &[bool]) -> Option<f64> {
        let (mut sum, mut n) = (0.0, 0);
        for y in RADIUS..height.saturating_sub(RADIUS) {
            for x in RADIUS..width.saturating_sub(RADIUS) {
                if mask[y * width + x] {
                    sum += naive_map(a, b, width, x, y).0;
                    n += 1;
                }
            }
        }
        (n > 0).then(|| sum / n as f64)
    }

    #[test]
    fn gaussian_window_is_normalized_and_symmetric() {
        let g = gaussian_taps();
        assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        for k in 0..SSIM_WINDOW {
            assert_eq!(g[k], g[SSIM_WINDOW - 1 - k]);
        }
        // numpy: g = exp(-x²/4.5) / Σ over x = -5..=5
        assert!((g[5] - 0.266_011_724_861_794_36).abs() < 1e-15);
        assert!((g[0] - 0.001_028_380_084_479_109_2).abs() < 1e-17);
    }

    #[test]
    fn identical_images_give_one() {
        let (w, h) = (37, 23);
        let a = texture(w, h, 1);
        assert_eq!(ssim(&a, &a, w, h, &vec![true; w * h]), Some(1.0));
        let b = vec![0.3; w * h];
        assert_eq!(ssim(&b, &b, w, h, &vec![true; w * h]), Some(1.0));
    }

    #[test]
    fn symmetric() {
        let (w, h) = (40, 31);
        let (a, b) = (texture(w, h, 2), texture(w, h, 3));
        let mask: Vec<bool> = (0..w * h).map(|i| i % 3 != 0).collect();
        let ab = ssim(&a, &b, w, h, &mask).unwrap();
        assert_eq!(Some(ab), ssim(&b, &a, w, h, &mask));
        assert!(ab < 0.9, "{ab}");
    }

    #[test]
    fn separable_filtering_matches_the_direct_window() {
        let (w, h) = (29, 18);
        let (a, b) = (texture(w, h, 4), texture(w, h, 5));
        for mask in [
            vec![true; w * h],
            (0..w * h).map(|i| (i * 7919) % 5 < 2).collect::<Vec<_>>(),
        ] {
            let fast = ssim(&a, &b, w, h, &mask).unwrap();
            let slow = naive_mean(&a, &b, w, h, &mask).unwrap();
            assert!((fast - slow).abs() < 1e-13, "{fast} vs {slow}");
        }
        // the map itself, pixel by pixel
        let mut seen = 0;
        for_each_valid_ssim(&a, &b, w, h, |x, y, s| {
            let (expected, _, _) = naive_map(&a, &b, w, x, y);
            assert!(
                (s - expected).abs() < 1e-13,
                "({x}, {y}): {s} vs {expected}"
            );
            seen += 1;
        });
        assert_eq!(seen, (w - 10) * (h - 10));
    }

    #[test]
    fn constant_shift_lowers_ssim_as_predicted() {
        // constant images: S = (2 v (v + c) + C1) / (v² + (v + c)² + C1) exactly (the variances vanish)
        let (w, h) = (20, 15);
        let mask = vec![true; w * h];
        for (v, c) in [(0.3, 0.1), (0.5, -0.2), (0.05, 0.02)] {
            let a = vec![v; w * h];
            let b = vec![v + c; w * h];
            let expected = (2.0 * v * (v + c) + SSIM_C1) / (v * v + (v + c) * (v + c) + SSIM_C1);
            let got = ssim(&a, &b, w, h, &mask).unwrap();
            assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
            assert!(got < 1.0);
        }
        // textured image: a shift leaves the variances and the covariance unchanged, so the map is the
        // luminance term of the local means alone
        let (w, h) = (33, 27);
        let a = texture(w, h, 6);
        let c = 0.08;
        let b: Vec<f64> = a.iter().map(|v| v + c).collect();
        let (mut sum, mut n) = (0.0, 0);
        for y in RADIUS..h - RADIUS {
            for x in RADIUS..w - RADIUS {
                let (_, _, mu) = naive_map(&a, &a, w, x, y);
                sum += (2.0 * mu * (mu + c) + SSIM_C1) / (mu * mu + (mu + c) * (mu + c) + SSIM_C1);
                n += 1;
            }
        }
        let expected = sum / n as f64;
        let got = ssim(&a, &b, w, h, &vec![true; w * h]).unwrap();
        assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
        assert!(got < 1.0);
        // a larger shift lowers it further
        let b2: Vec<f64> = a.iter().map(|v| v + 2.0 * c).collect();
        assert!(ssim(&a, &b2, w, h, &vec![true; w * h]).unwrap() < got);
    }

    #[test]
    fn no_qualifying_pixel_is_none() {
        // too small for one full window
        let a = texture(10, 30, 7);
        assert_eq!(ssim(&a, &a, 10, 30, &[true; 300]), None);
        assert_eq!(ssim(&a, &a, 30, 10, &[true; 300]), None);
        assert_eq!(ssim(&[], &[], 0, 0, &[]), None);
        // 11x11: exactly one pixel, the centre
        let a = texture(11, 11, 8);
        let b = texture(11, 11, 9);
        let mut mask = vec![false; 121];
        assert_eq!(ssim(&a, &b, 11, 11, &mask), None);
        mask[5 * 11 + 5] = true;
        let one = ssim(&a, &b, 11, 11, &mask).unwrap();
        assert!((one - naive_map(&a, &b, 11, 5, 5).0).abs() < 1e-14);
        // a mask true only on the border strip excluded by the valid region
        let (w, h) = (30, 20);
        let a = texture(w, h, 10);
        let border: Vec<bool> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                x < 5 || y < 5 || x >= w - 5 || y >= h - 5
            })
            .collect();
        assert_eq!(ssim(&a, &a, w, h, &border), None);
        // a NaN inside an averaged window gives None, not NaN; outside every averaged window it is harmless
        let mut b = a.clone();
        b[10 * w + 15] = f64::NAN;
        assert_eq!(ssim(&a, &b, w, h, &vec![true; w * h]), None);
        let mut b = a.clone();
        b[0] = f64::NAN; // a corner: inside the window of the valid pixel (5, 5) only
        let mut mask = vec![true; w * h];
        for y in 0..h {
            for x in 0..w {
                if x <= 10 && y <= 10 {
                    mask[y * w + x] = false;
                }
            }
        }
        assert_eq!(ssim(&a, &b, w, h, &mask), Some(1.0));
    }

    #[test]
    #[should_panic(expected = "mask has")]
    fn mask_length_is_checked() {
        let a = vec![0.5; 12 * 12];
        let _ = ssim(&a, &a, 12, 12, &[true; 10]);
    }

    #[test]
    fn error_metrics_of_known_arrays() {
        // two samples, two channels; weights 1 and 3
        let original = [1.0, 2.0, 3.0, 4.0];
        let reconstruction = [1.5, 2.0, 2.0, 4.0];
        let m = error_metrics(&original, &reconstruction, 2, &[1.0, 3.0]);
        // Σ w Σ d² = 1·0.25 + 3·1 = 3.25; C Σ w = 8
        let rmse = (3.25_f64 / 8.0).sqrt();
        // Σ w Σ a² = 1·5 + 3·25 = 80
        let rms = (80.0_f64 / 8.0).sqrt();
        assert!((m.rmse - rmse).abs() < 1e-15);
        assert!((m.relative_rmse - rmse / rms).abs() < 1e-15);
        assert_eq!(m.max_error, 1.0);

        // samples with zero weight are ignored everywhere, including the maximum
        let m2 = error_metrics(
            &[1.0, 2.0, 3.0, 4.0, 100.0, 100.0],
            &[1.5, 2.0, 2.0, 4.0, 0.0, 0.0],
            2,
            &[1.0, 3.0, 0.0],
        );
        assert_eq!(m, m2);

        // one channel, equal weights: the plain RMSE
        let m = error_metrics(&[0.0, 0.0, 0.0, 0.0], &[1.0, -1.0, 1.0, -1.0], 1, &[0.5; 4]);
        assert_eq!(m.rmse, 1.0);
        assert_eq!(m.relative_rmse, f64::INFINITY);
        assert_eq!(m.max_error, 1.0);

        // exact reconstruction
        let m = error_metrics(&[0.0, 2.0], &[0.0, 2.0], 1, &[1.0, 1.0]);
        assert_eq!(
            m,
            ErrorMetrics {
                rmse: 0.0,
                relative_rmse: 0.0,
                max_error: 0.0
            }
        );
        let m = error_metrics(&[0.0], &[0.0], 1, &[1.0]);
        assert_eq!(m.relative_rmse, 0.0);

        // nothing weighted
        let m = error_metrics(&[1.0, 2.0], &[3.0, 4.0], 1, &[0.0, 0.0]);
        assert_eq!(m.rmse, 0.0);
        assert_eq!(m.max_error, 0.0);
        let m = error_metrics(&[], &[], 3, &[]);
        assert_eq!(m.rmse, 0.0);
    }

    #[test]
    #[should_panic(expected = "samples of 3 channels")]
    fn error_metrics_checks_lengths() {
        let _ = error_metrics(&[1.0; 5], &[1.0; 5], 3, &[1.0, 1.0]);
    }

    /// The numbers of `"key": [ ... ]` (a flat list) in `text`, starting the search at `from`.
    fn json_numbers(text: &str, key: &str, from: usize) -> Vec<f64> {
        let pattern = format!("\"{key}\":");
        let start = from + text[from..].find(&pattern).expect(key) + pattern.len();
        let open = start + text[start..].find('[').unwrap();
        let close = open + text[open..].find(']').unwrap();
        text[open + 1..close]
            .split(',')
            .map(|s| s.trim().parse::<f64>().expect(s))
            .collect()
    }

    fn json_number(text: &str, key: &str, from: usize) -> f64 {
        let pattern = format!("\"{key}\":");
        let start = from + text[from..].find(&pattern).expect(key) + pattern.len();
        let end = start + text[start..].find([',', '\n', '}']).unwrap();
        text[start..end].trim().parse().unwrap()
    }

    #[test]
    fn golden_scikit_image_values() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/golden_ssim.json"
        );
        let text = std::fs::read_to_string(path).expect(path);
        let mut cases = 0;
        let mut from = 0;
        while let Some(pos) = text[from..].find("\"name\":") {
            let at = from + pos;
            let width = json_number(&text, "width", at) as usize;
            let height = json_number(&text, "height", at) as usize;
            let a = json_numbers(&text, "a", at);
            let b = json_numbers(&text, "b", at);
            let mask: Vec<bool> = json_numbers(&text, "mask", at)
                .into_iter()
                .map(|v| v != 0.0)
                .collect();
            assert_eq!(a.len(), width * height);
            let expected = json_number(&text, "mean_ssim", at);
            let expected_masked = json_number(&text, "mean_ssim_masked", at);
            let got = ssim(&a, &b, width, height, &vec![true; width * height]).unwrap();
            assert!((got - expected).abs() < 1e-10, "{got} vs {expected}");
            let got = ssim(&a, &b, width, height, &mask).unwrap();
            assert!(
                (got - expected_masked).abs() < 1e-10,
                "{got} vs {expected_masked}"
            );
            cases += 1;
            from = at + 1;
        }
        assert_eq!(cases, 2);
    }
}
