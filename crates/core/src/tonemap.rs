//! The one tone mapping sfr uses, for SSIM and for PNG output: Reinhard et al. 2002 global operator with the
//! exposure set from the log-average luminance of a reference image, so an original and its reconstruction are
//! mapped identically.
//!
//! - luminance `L = 0.2126 R + 0.7152 G + 0.0722 B` (Rec. 709 primaries), negative values clamped to 0;
//! - exposure `s = 0.18 / exp(mean(ln(1e-4 + L)))` over the reference's in-domain pixels;
//! - display value `d = sL / (1 + sL)` in [0, 1) (SSIM uses `d` with dynamic range 1);
//! - PNG: each channel `c` mapped as `sc / (1 + sc)`, then the sRGB transfer function, 8 bits.

/// Rec. 709 luminance of one pixel (one channel: the value itself).
pub fn luminance(pixel: &[f64]) -> f64 {
    match pixel {
        [v] => *v,
        [r, g, b, ..] => 0.2126 * r + 0.7152 * g + 0.0722 * b,
        _ => pixel.iter().sum::<f64>() / pixel.len() as f64,
    }
}

/// A fixed exposure, derived once from a reference image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneMap {
    /// Multiplies radiance before the Reinhard curve.
    pub exposure: f64,
}

impl ToneMap {
    /// The exposure that maps the log-average luminance of `pixels` (`channels` per pixel, only those with
    /// `mask` true) to 0.18.
    pub fn from_reference(pixels: &[f64], channels: usize, mask: &[bool]) -> ToneMap {
        let (mut sum, mut n) = (0.0, 0usize);
        for (p, &m) in pixels.chunks_exact(channels).zip(mask) {
            if m {
                sum += (1e-4 + luminance(p).max(0.0)).ln();
                n += 1;
            }
        }
        let log_avg = if n == 0 { 1.0 } else { (sum / n as f64).exp() };
        ToneMap {
            exposure: 0.18 / log_avg,
        }
    }

    /// Display luminance in [0, 1).
    pub fn display(&self, pixel: &[f64]) -> f64 {
        let l = self.exposure * luminance(pixel).max(0.0);
        l / (1.0 + l)
    }

    /// 8-bit sRGB of one channel value.
    pub fn srgb8(&self, value: f64) -> u8 {
        let v = self.exposure * value.max(0.0);
        let d = v / (1.0 + v);
        let e = if d <= 0.003_130_8 {
            12.92 * d
        } else {
            1.055 * d.powf(1.0 / 2.4) - 0.055
        };
        (e * 255.0 + 0.5).clamp(0.0, 255.0) as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_average_maps_to_key() {
        let pixels = [2.0, 2.0, 2.0, 2.0, 2.0, 2.0];
        let t = ToneMap::from_reference(&pixels, 3, &[true, true]);
        let key = t.exposure * (2.0 + 1e-4);
        assert!((key - 0.18).abs() < 1e-4);
        assert!(t.display(&[2.0, 2.0, 2.0]) > 0.15 && t.display(&[2.0, 2.0, 2.0]) < 0.16);
        assert_eq!(t.srgb8(-1.0), 0);
        assert!(t.srgb8(1e9) == 255);
    }
}
