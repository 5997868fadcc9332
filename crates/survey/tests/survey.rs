//! The survey library: determinism, the embedded scene's provenance, Pareto marks.

use sfr_core::Domain;
use sfr_core::image::{EquirectConvention, Projection};
use sfr_core::lobes::LobeKind;
use sfr_core::tonemap::ToneMap;
use sfr_survey::representation::Representation;
use sfr_survey::scene::{DEFAULT_SCENE_HDR, Scene, downsample};
use sfr_survey::sweep::{SurveyOptions, run};
use std::path::Path;

#[test]
fn the_embedded_scene_is_reproducible() {
    // Poly Haven's apartment.exr, copied into the repository (tests/data/real/README.md)
    let source = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/real/envmaps/polyhaven-512/apartment.exr");
    let image =
        sfr_io::image::load(&source, Projection::Equirect(EquirectConvention::blender())).unwrap();
    let small = downsample(&image, 2).unwrap();
    let out = std::env::temp_dir().join(format!("sfr-scene-{}.hdr", std::process::id()));
    sfr_io::image::save(&small, &out, &ToneMap { exposure: 1.0 }).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    let _ = std::fs::remove_file(&out);
    assert!(
        bytes == DEFAULT_SCENE_HDR,
        "crates/survey/data/apartment_256x128.hdr differs from a fresh derivation: rerun the command in \
         crates/survey/data/README.md"
    );
}

#[test]
fn surveys_are_deterministic_apart_from_timings_at_any_thread_count() {
    let scene = Scene::default_scene(Domain::UpperHemisphere);
    let options = SurveyOptions {
        representations: vec![
            Representation::Basis(sfr_core::Family::Zernike),
            Representation::Mixture(LobeKind::Vmf),
            Representation::Mixture(LobeKind::CosineAniso),
        ],
        quick: true,
        seed: 7,
        ..SurveyOptions::default()
    };
    let strip = |v: &mut serde_json::Value| {
        for row in v["rows"].as_array_mut().unwrap() {
            row["eval_ns"] = serde_json::Value::Null;
            row["fit_ms"] = serde_json::Value::Null;
        }
    };
    // the representations are fitted in parallel: the rows may not depend on the thread count or the schedule
    let in_pool = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut v =
            serde_json::to_value(pool.install(|| run(&scene, &options, &|_| {})).unwrap()).unwrap();
        strip(&mut v);
        v
    };
    let one = in_pool(1);
    assert_eq!(one, in_pool(1));
    assert_eq!(one, in_pool(3));
}

#[test]
fn pareto_marks_are_the_best_within_each_size() {
    let scene = Scene::default_scene(Domain::Sphere);
    let options = SurveyOptions {
        representations: vec![
            Representation::Basis(sfr_core::Family::Sh),
            Representation::Mixture(LobeKind::Vmf),
        ],
        quick: true,
        ..SurveyOptions::default()
    };
    let survey = run(&scene, &options, &|_| {}).unwrap();
    for r in &survey.rows {
        let better_or_equal_size = survey
            .rows
            .iter()
            .filter(|s| s.floats <= r.floats)
            .filter_map(|s| s.rmse)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(r.pareto, r.rmse == Some(better_or_equal_size), "{r:?}");
    }
    // degree 0 (one float) is the only 1-float representation: always marked
    assert!(survey.rows[0].pareto);
}
