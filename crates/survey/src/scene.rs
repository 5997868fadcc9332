//! The function a survey compares representations on: one channel (the luminance of colour input), on one
//! domain, as solid-angle-weighted samples, with the image it came from when there is one (for SSIM and the
//! contact sheet).
//!
//! The survey works on luminance because lobe mixtures are scalar: comparing a colour basis expansion with a
//! scalar mixture would not compare like with like. A basis fitted per channel costs the same per channel, so the
//! survey's size measure is *stored floats per channel*.

use crate::SurveyError;
use serde_json::{Value, json};
use sfr_core::image::{EnvImage, EquirectConvention, Projection};
use sfr_core::{Domain, Samples};

/// The embedded default scene: Poly Haven's `apartment.exr` (CC0, an interior with windows), downsampled to
/// 256x128, Radiance RGBE. Provenance, licence and the command that made it: `crates/survey/data/README.md`.
pub const DEFAULT_SCENE_HDR: &[u8] = include_bytes!("../data/apartment_256x128.hdr");

/// The default scene's name in reports.
pub const DEFAULT_SCENE_NAME: &str = "apartment";

/// A scalar function on a domain, sampled.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Name used in reports and file names.
    pub name: String,
    /// The domain the representations are fitted and measured on.
    pub domain: Domain,
    /// One channel, only samples in the domain, weights = solid angles (or the input's weights).
    pub samples: Samples,
    /// The one-channel image the samples came from (pixels outside the domain are 0), if any.
    pub image: Option<EnvImage>,
    /// Pixel index (row-major) of each sample in `image`.
    pub pixels: Vec<usize>,
    /// Where the scene came from (recorded in survey.json and model files).
    pub source: Value,
}

/// Whether a direction lies in `domain` (within the horizon tolerance for the hemisphere).
pub fn in_domain(domain: Domain, d: &[f64; 3]) -> bool {
    domain.contains(*d)
}

fn luminance(v: &[f64]) -> f64 {
    sfr_core::tonemap::luminance(v)
}

impl Scene {
    /// The luminance of `image` on `domain` (default: the sphere for an equirectangular map, the upper
    /// hemisphere for a matcap). A matcap cannot be surveyed on the whole sphere.
    pub fn from_image(
        name: &str,
        image: &EnvImage,
        domain: Option<Domain>,
        source: Value,
    ) -> Result<Scene, SurveyError> {
        let natural = match image.projection() {
            Projection::Matcap => Domain::UpperHemisphere,
            Projection::Equirect(_) => Domain::Sphere,
        };
        let domain = domain.unwrap_or(natural);
        if natural == Domain::UpperHemisphere && domain == Domain::Sphere {
            return Err(SurveyError::EmptyScene(format!(
                "{name} is a matcap (a hemisphere); it cannot be surveyed on the sphere"
            )));
        }
        let c = image.channels();
        let mut lum = image.like(1);
        let (mut dirs, mut values, mut weights, mut pixels) = (vec![], vec![], vec![], vec![]);
        for (col, row) in image.sample_pixels() {
            let p = row * image.width() + col;
            let Some(d) = image.direction(col, row) else {
                continue;
            };
            if !in_domain(domain, &d) {
                continue;
            }
            let v = luminance(&image.data()[p * c..(p + 1) * c]);
            lum.data_mut()[p] = v;
            dirs.push(d);
            values.push(v);
            weights.push(image.solid_angle(col, row));
            pixels.push(p);
        }
        if dirs.is_empty() {
            return Err(SurveyError::EmptyScene(format!(
                "{name} has no pixel on the {}",
                domain.name()
            )));
        }
        let samples = Samples::new(dirs, values, 1, Some(weights))
            .map_err(|e| SurveyError::EmptyScene(format!("{name}: {e}")))?;
        Ok(Scene {
            name: name.to_string(),
            domain,
            samples,
            image: Some(lum),
            pixels,
            source,
        })
    }

    /// The luminance of a sample set on `domain` (default: the upper hemisphere when every sample has `z >= 0`,
    /// else the sphere); samples outside the domain are left out, and their number is recorded in
    /// [`Scene::source`] as `outside_domain`.
    pub fn from_samples(
        name: &str,
        samples: &Samples,
        domain: Option<Domain>,
    ) -> Result<Scene, SurveyError> {
        let domain = domain.unwrap_or_else(|| {
            if samples
                .dirs()
                .iter()
                .all(|d| in_domain(Domain::UpperHemisphere, d))
            {
                Domain::UpperHemisphere
            } else {
                Domain::Sphere
            }
        });
        let c = samples.channels();
        let (mut dirs, mut values, mut weights) = (vec![], vec![], vec![]);
        for (i, d) in samples.dirs().iter().enumerate() {
            if in_domain(domain, d) {
                dirs.push(*d);
                values.push(luminance(&samples.values()[i * c..(i + 1) * c]));
                weights.push(samples.weights()[i]);
            }
        }
        if dirs.is_empty() {
            return Err(SurveyError::EmptyScene(format!(
                "{name} has no sample on the {}",
                domain.name()
            )));
        }
        let dirs_len = dirs.len();
        let kept = Samples::new(dirs, values, 1, Some(weights))
            .map_err(|e| SurveyError::EmptyScene(format!("{name}: {e}")))?;
        Ok(Scene {
            name: name.to_string(),
            domain,
            samples: kept,
            image: None,
            pixels: vec![],
            source: json!({
                "name": name, "kind": "samples",
                "outside_domain": samples.len() - dirs_len,
            }),
        })
    }

    /// The embedded default scene on `domain` (named `apartment-sphere` / `apartment-hemisphere`).
    pub fn default_scene(domain: Domain) -> Scene {
        let image = default_image();
        let source = json!({
            "name": DEFAULT_SCENE_NAME, "kind": "embedded",
            "file": "crates/survey/data/apartment_256x128.hdr",
            "derived_from": "npm @pmndrs/assets 1.7.0 hdri/apartment.exr.js (Poly Haven, CC0-1.0)",
            "width": image.width(), "height": image.height(),
        });
        let name = format!("{DEFAULT_SCENE_NAME}-{}", domain.name());
        Scene::from_image(&name, &image, Some(domain), source)
            .expect("the embedded scene covers both domains")
    }

    /// Whether pixel `p` of [`Scene::image`] belongs to the scene (has a sample).
    pub fn mask(&self) -> Vec<bool> {
        let mut mask = vec![false; self.image.as_ref().map_or(0, |i| i.width() * i.height())];
        for &p in &self.pixels {
            mask[p] = true;
        }
        mask
    }
}

/// The embedded default scene as an image (3 channels, the equirectangular convention of Blender and Poly Haven,
/// Z up).
pub fn default_image() -> EnvImage {
    let decoder = image::codecs::hdr::HdrDecoder::new(std::io::Cursor::new(DEFAULT_SCENE_HDR))
        .expect("the embedded scene is a valid Radiance file");
    let rgb = image::DynamicImage::from_decoder(decoder)
        .expect("the embedded scene decodes")
        .to_rgb32f();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let data = rgb.into_raw().into_iter().map(f64::from).collect();
    EnvImage::new(
        w,
        h,
        3,
        data,
        Projection::Equirect(EquirectConvention::blender()),
    )
    .expect("the embedded scene is finite")
}

/// Downsamples an equirectangular map by an integer `factor` in both directions: each output pixel is the
/// solid-angle-weighted mean of its `factor x factor` block (so the integral over every block is kept). Used to
/// make the embedded default scene (`cargo run -p sfr-survey --example default_scene`).
pub fn downsample(image: &EnvImage, factor: usize) -> Result<EnvImage, String> {
    if !matches!(image.projection(), Projection::Equirect(_)) {
        return Err("only equirectangular maps are downsampled".into());
    }
    if factor == 0
        || !image.width().is_multiple_of(factor)
        || !image.height().is_multiple_of(factor)
    {
        return Err(format!(
            "{}x{} is not divisible by {factor}",
            image.width(),
            image.height()
        ));
    }
    let (w, h, c) = (
        image.width() / factor,
        image.height() / factor,
        image.channels(),
    );
    let mut data = vec![0.0; w * h * c];
    for row in 0..h {
        for col in 0..w {
            let mut sum = vec![0.0; c];
            let mut total = 0.0;
            for r in row * factor..(row + 1) * factor {
                for q in col * factor..(col + 1) * factor {
                    let omega = image.solid_angle(q, r);
                    let p = (r * image.width() + q) * c;
                    for (s, v) in sum.iter_mut().zip(&image.data()[p..p + c]) {
                        *s += omega * v;
                    }
                    total += omega;
                }
            }
            let q = (row * w + col) * c;
            for (d, s) in data[q..q + c].iter_mut().zip(&sum) {
                *d = s / total;
            }
        }
    }
    EnvImage::new(w, h, c, data, image.projection()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_scene_covers_both_domains_with_exact_solid_angles() {
        let sphere = Scene::default_scene(Domain::Sphere);
        let hemi = Scene::default_scene(Domain::UpperHemisphere);
        let total = |s: &Scene| s.samples.weights().iter().sum::<f64>();
        assert!((total(&sphere) - 4.0 * std::f64::consts::PI).abs() < 1e-12);
        assert!((total(&hemi) - 2.0 * std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(sphere.samples.len(), 256 * 128);
        assert_eq!(hemi.samples.len(), 256 * 64);
        assert!(hemi.samples.dirs().iter().all(|d| d[2] >= 0.0));
    }

    #[test]
    fn downsampling_keeps_block_integrals() {
        let image = default_image();
        let small = downsample(&image, 4).unwrap();
        assert_eq!((small.width(), small.height()), (64, 32));
        let integral = |im: &EnvImage| -> f64 {
            (0..im.height())
                .flat_map(|r| (0..im.width()).map(move |q| (q, r)))
                .map(|(q, r)| im.solid_angle(q, r) * im.data()[(r * im.width() + q) * 3 + 1])
                .sum()
        };
        let (a, b) = (integral(&image), integral(&small));
        assert!((a - b).abs() <= 1e-12 * a.abs(), "{a} vs {b}");
        assert!(downsample(&image, 3).is_err());
    }
}
