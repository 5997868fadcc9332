//! The default quick survey against the one before mixture amplitudes were refitted and EM was accelerated
//! (`tests/data/survey_before_quick.json`, with the command that made it), on both domains of the embedded scene:
//! basis rows unchanged; mixture rows better by a factor of at least 1.25 in geometric mean, and no mixture row
//! worse than before by more than 0.2 %. That allowance is for convergence alone: EM now stops at a relative
//! tolerance of 1e-6 on the likelihood instead of 1e-7, and rows that end in the same optimum as before differ by
//! what is left of it (at most +0.05 % on this scene, sphere vmf 3, while the best row fell to a fifth; the test
//! prints both with `-- --nocapture`). A row in a worse local optimum differed by 3.5 % before the survey added
//! its plain-EM candidate.

use serde_json::Value;
use sfr_core::Domain;
use sfr_survey::scene::Scene;
use sfr_survey::sweep::{SurveyOptions, run};
use std::time::Duration;

#[test]
fn no_row_of_the_quick_survey_is_worse_than_before() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/survey_before_quick.json"
    );
    let before: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let options = SurveyOptions {
        quick: true,
        timing_budget: Some(Duration::from_micros(100)),
        ..SurveyOptions::default()
    };
    let mut worse = vec![];
    let mut log_ratio = vec![];
    for (name, domain) in [
        ("sphere", Domain::Sphere),
        ("hemisphere", Domain::UpperHemisphere),
    ] {
        let scene = Scene::default_scene(domain);
        let survey = run(&scene, &options, &|_| {}).unwrap();
        let rows = before["domains"][name].as_array().unwrap();
        for old in rows {
            // every recorded row is still surveyed; rows of representations added since have no before
            let new = survey
                .rows
                .iter()
                .find(|r| old["representation"] == r.representation && old["size"] == r.size)
                .unwrap_or_else(|| {
                    panic!(
                        "{name}: {} {} is no longer surveyed",
                        old["representation"], old["size"]
                    )
                });
            let (was, now) = (old["rmse"].as_f64().unwrap(), new.rmse.unwrap());
            let allowed = if new.kind == "basis" {
                // fitted as before: equal to rounding
                1.0 + 1e-12
            } else {
                log_ratio.push((now / was).ln());
                1.002
            };
            if now > was * allowed {
                worse.push(format!(
                    "{name} {} {}: RMSE {was} -> {now}",
                    new.representation, new.size
                ));
            }
        }
    }
    let (best, worst) = log_ratio
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &r| {
            (lo.min(r), hi.max(r))
        });
    eprintln!(
        "mixture rows, RMSE after / before: best {:.4}, worst {:.6}",
        best.exp(),
        worst.exp()
    );
    assert!(worse.is_empty(), "rows got worse:\n{}", worse.join("\n"));
    let mean = (log_ratio.iter().sum::<f64>() / log_ratio.len() as f64).exp();
    assert!(
        mean <= 0.8,
        "mixture rows: geometric mean of RMSE after/before {mean}"
    );
}
