//! Amplitudes fitted to the function (non-negative least squares after EM) on real maps: never worse than EM's
//! own amplitudes, never worse than the zero function, and the RMSE the fit reports is the one measured.

use sfr_core::Domain;
use sfr_core::image::Projection;
use sfr_core::lobes::LobeKind;
use sfr_fit::metrics::error_metrics;
use sfr_survey::representation::{Model, Representation, fit_representation};
use sfr_survey::scene::{Scene, downsample};
use sfr_survey::sweep::{SurveyOptions, reconstruct};
use std::path::Path;

/// A real map copied into the repository (`tests/data/real/`, provenance and licences in its README).
fn data(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/real")
        .join(rel)
}

/// The embedded interior on the sphere, a low sun (downsampled to 128x64) and a matcap (on the hemisphere).
fn scenes() -> Vec<Scene> {
    let sunset = sfr_io::image::load(
        &data("envmaps/polyhaven-512/sunset.exr"),
        sfr_io::image::default_projection(Path::new("x.exr")),
    )
    .unwrap();
    let sunset = downsample(&sunset, 4).unwrap();
    let matcap =
        sfr_io::image::load(&data("matcaps/blender/basic_1.exr"), Projection::Matcap).unwrap();
    vec![
        Scene::default_scene(Domain::Sphere),
        Scene::from_image("sunset", &sunset, None, serde_json::Value::Null).unwrap(),
        Scene::from_image("matcap", &matcap, None, serde_json::Value::Null).unwrap(),
    ]
}

#[test]
fn fitted_amplitudes_are_never_worse_than_em_on_real_maps() {
    let options = SurveyOptions {
        em_iterations: 60,
        em_max_samples: 8192,
        ..SurveyOptions::default()
    };
    for scene in scenes() {
        for kind in LobeKind::ALL {
            for k in [1, 2, 4] {
                let fit =
                    fit_representation(Representation::Mixture(kind), k, &scene, &options, None)
                        .unwrap_or_else(|e| panic!("{} {kind} x{k}: {e}", scene.name));
                let em_rmse = fit.details["em_rmse"].as_f64().unwrap();
                let refit = fit.details["refit_rmse"].as_f64().unwrap();
                let Model::Mixture(m, _) = &fit.model else {
                    panic!("a mixture row holds a mixture")
                };
                assert!(m.scale.is_finite() && m.scale >= 0.0);
                let recon = reconstruct(&fit.model, &scene);
                let e = error_metrics(scene.samples.values(), &recon, 1, scene.samples.weights());
                let label = format!("{} {kind} x{k}", scene.name);
                // the reported RMSE is the measured one (two summation orders: 1e-9 relative)
                assert!(
                    (e.rmse - refit).abs() <= 1e-9 * e.rmse.max(1e-300),
                    "{label}: measured {} reported {refit}",
                    e.rmse
                );
                // EM's amplitudes are a feasible point of the problem the fit solves exactly
                assert!(
                    refit <= em_rmse * (1.0 + 1e-12),
                    "{label}: refit {refit} > EM {em_rmse}"
                );
                // so is zero: the relative RMSE cannot exceed 1
                assert!(
                    e.relative_rmse <= 1.0 + 1e-12,
                    "{label}: relative RMSE {}",
                    e.relative_rmse
                );
            }
        }
    }
}
