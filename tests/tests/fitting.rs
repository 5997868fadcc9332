//! Fitting against known answers: band-limited maps at two resolutions, real environment maps (monotone error
//! in the degree), a matcap, and the independent golden SH degree-2 coefficients of `city.exr`.

mod common;

use common::root;
use sfr_core::image::{EnvImage, EquirectConvention, Projection};
use sfr_core::{Basis, Family};
use sfr_fit::{FitMethod, FitOptions, fit};

/// A real map copied into the repository (`tests/data/real/`, provenance and licences in its README).
fn data(rel: &str) -> std::path::PathBuf {
    root().join("tests/data/real").join(rel)
}

/// An equirectangular map of `Σ c_k Y_k` (SH degree 3) at `width x width/2`, values at pixel centres.
fn band_limited_map(width: usize, coeffs: &[f64]) -> EnvImage {
    let template = EnvImage::new(
        width,
        width / 2,
        1,
        vec![0.0; width * width / 2],
        Projection::Equirect(EquirectConvention::blender()),
    )
    .unwrap();
    let basis = Basis::new(Family::Sh, 3).unwrap();
    template.render(1, |d, out| {
        let mut b = vec![0.0; basis.len()];
        basis.eval_unit(d, &mut b);
        out[0] = b.iter().zip(coeffs).map(|(x, c)| x * c).sum();
    })
}

#[test]
fn projection_and_least_squares_agree_on_a_band_limited_map_at_two_resolutions() {
    let truth: Vec<f64> = (0..16)
        .map(|k| ((k * 37 % 11) as f64 - 5.0) / 7.0)
        .collect();
    let basis = Basis::new(Family::Sh, 3).unwrap();
    let mut errors = Vec::new();
    for width in [256, 1024] {
        let samples = band_limited_map(width, &truth).to_samples().unwrap();
        let lsq = fit(&samples, &basis, &FitOptions::default()).unwrap();
        let proj = fit(
            &samples,
            &basis,
            &FitOptions {
                method: FitMethod::Projection,
                ..FitOptions::default()
            },
        )
        .unwrap();
        let err = |c: &[f64]| {
            c.iter()
                .zip(&truth)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        // least squares through the pixel centres is exact for a band-limited function
        assert!(
            err(&lsq.coefficients()[0]) < 1e-10,
            "lsq at {width}: {:e}",
            err(&lsq.coefficients()[0])
        );
        // projection carries the midpoint-rule error of the pixel grid, O(1/W²)
        errors.push(err(&proj.coefficients()[0]));
        let diff = lsq.coefficients()[0]
            .iter()
            .zip(&proj.coefficients()[0])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            diff < 2e-3,
            "projection and lsq differ by {diff} at {width}"
        );
    }
    // quadrupling the resolution cuts the quadrature error by about 16 (second-order rule)
    assert!(
        errors[1] < errors[0] / 8.0,
        "projection errors {errors:?} do not fall as the quadrature error"
    );
}

#[test]
fn sh_fits_of_the_blender_environments_improve_with_degree() {
    // two of the six Blender environments, the ones copied into the repository: an outdoor map with a tiny, very
    // bright sun (the hard case for a polynomial basis) and a soft indoor one
    for name in ["city", "studio"] {
        let image = sfr_io::image::load(
            &data(&format!("envmaps/blender/{name}.exr")),
            Projection::Equirect(EquirectConvention::blender()),
        )
        .unwrap();
        let samples = image.to_samples().unwrap();
        let mut last = f64::INFINITY;
        for degree in 0..=10 {
            let basis = Basis::new(Family::Sh, degree).unwrap();
            let fitted = fit(&samples, &basis, &FitOptions::default()).unwrap();
            // weighted residual sum of squares over all channels
            let mut b = vec![0.0; basis.len()];
            let mut rss = 0.0;
            for (i, d) in samples.dirs().iter().enumerate() {
                basis.eval_unit(*d, &mut b);
                for (c, coeffs) in fitted.coefficients().iter().enumerate() {
                    let r = samples.values()[i * 3 + c]
                        - coeffs.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>();
                    rss += samples.weights()[i] * r * r;
                }
            }
            // nested least squares: the residual can only fall (to rounding: relative 1e-12)
            assert!(
                rss <= last * (1.0 + 1e-12),
                "{name}: degree {degree} rss {rss} > {last}"
            );
            last = rss;
        }
    }
}

#[test]
fn a_hemispherical_family_fits_a_matcap() {
    let path = data("matcaps/blender/basic_1.exr");
    let image = sfr_io::image::load(&path, Projection::Matcap).unwrap();
    let samples = image.to_samples().unwrap();
    let mut previous = f64::INFINITY;
    for degree in [1, 3, 6] {
        let fitted = fit(
            &samples,
            &Basis::new(Family::Hsh, degree).unwrap(),
            &FitOptions::default(),
        )
        .unwrap();
        let m = sfr_fit::metrics::error_metrics(
            samples.values(),
            &reconstruct(&fitted, &samples),
            3,
            samples.weights(),
        );
        assert!(
            m.relative_rmse < previous,
            "hsh {degree}: {}",
            m.relative_rmse
        );
        previous = m.relative_rmse;
    }
    assert!(
        previous < 0.5,
        "hsh degree 6 leaves relative RMSE {previous} on {}",
        path.display()
    );
}

fn reconstruct(fitted: &sfr_fit::FittedBasis, samples: &sfr_core::Samples) -> Vec<f64> {
    let mut scratch = vec![0.0; fitted.basis().len()];
    let mut out = vec![0.0; samples.len() * samples.channels()];
    for (o, d) in out.chunks_exact_mut(samples.channels()).zip(samples.dirs()) {
        let d = sfr_core::direction_in_domain(fitted.basis().family(), *d).unwrap();
        fitted.eval_unit(d, &mut scratch, o);
    }
    out
}

#[test]
fn city_sh2_matches_the_independent_golden_values() {
    let golden: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("tests/data/golden_sh2_city.json")).unwrap(),
    )
    .unwrap();
    let image = sfr_io::image::load(
        &data("envmaps/blender/city.exr"),
        Projection::Equirect(EquirectConvention::blender()),
    )
    .unwrap();
    // the decoders agree on these pixels exactly
    for (_, p) in golden["pixels"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| k.as_str() != "note" && !k.starts_with("decoder_sensitive"))
    {
        let (i, j) = (
            p["i"].as_u64().unwrap() as usize,
            p["j"].as_u64().unwrap() as usize,
        );
        for c in 0..3 {
            assert_eq!(
                image.data()[(j * image.width() + i) * 3 + c],
                p["rgb"][c].as_f64().unwrap(),
                "pixel ({i}, {j})"
            );
        }
    }
    let samples = image.to_samples().unwrap();
    let basis = Basis::new(Family::Sh, 2).unwrap();
    // DWAB decoders differ in ~130 of 524288 values by up to 0.0117 (golden notes); each moves a coefficient by
    // at most |Δf| w max|Y| = 0.0117 * 3.8e-5 * 0.63, so all of them together by < 4e-5.
    const DECODER: f64 = 5e-5;
    for (method, key) in [
        (FitMethod::Projection, "projection"),
        (FitMethod::LeastSquares, "lsq"),
    ] {
        let fitted = fit(
            &samples,
            &basis,
            &FitOptions {
                method,
                ..FitOptions::default()
            },
        )
        .unwrap();
        for c in 0..3 {
            for k in 0..9 {
                let want = golden[key][c][k].as_f64().unwrap();
                let got = fitted.coefficients()[c][k];
                assert!(
                    (got - want).abs() < DECODER,
                    "{key} channel {c} k {k}: {got} vs {want}"
                );
            }
        }
    }
}
