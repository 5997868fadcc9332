//! End-to-end tests of `sfr survey` and of model selection (`sfr fit --max-rmse`).

mod common;

use common::{assert_one_line_error, ok_json, sfr, tmp};
use serde_json::Value;
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::Path;

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every output file of one survey folder exists and decodes; returns survey.json.
fn check_folder(dir: &Path, image: bool) -> Value {
    let survey = read_json(&dir.join("survey.json"));
    assert_eq!(survey["format"], "sfr-survey");
    let md = std::fs::read_to_string(dir.join("survey.md")).unwrap();
    assert!(md.contains("| floats ≤ |") && md.contains("★"), "{md}");
    for stem in ["error_vs_size", "error_vs_time"] {
        let png = image::open(dir.join(format!("{stem}.png"))).expect("the PNG chart decodes");
        assert_eq!((png.width(), png.height()), (1400, 560));
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("the SVG chart is well-formed XML");
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        // every representation with a measured row is named in the legend
        let texts: HashSet<String> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text().map(|t| t.trim().to_string()))
            .collect();
        for row in survey["rows"].as_array().unwrap() {
            if row["rmse"].is_f64() {
                let name = row["representation"].as_str().unwrap();
                assert!(
                    texts.contains(name),
                    "{stem}.svg has no legend entry {name}"
                );
            }
        }
    }
    if image {
        let sheet = image::open(dir.join("contact_sheet.png")).expect("the contact sheet decodes");
        assert!(sheet.width() > 1000 && sheet.height() > 300);
    }
    // the charts plot exactly the survey's numbers
    let charts = read_json(&dir.join("chart_data.json"));
    let rows = survey["rows"].as_array().unwrap();
    let mut plotted = 0;
    for series in charts["error_vs_size"].as_array().unwrap() {
        let name = series["representation"].as_str().unwrap();
        for p in series["points"].as_array().unwrap() {
            let row = rows
                .iter()
                .find(|r| r["representation"] == name && r["floats"] == p[0])
                .unwrap_or_else(|| panic!("no row for {name} at {} floats", p[0]));
            assert_eq!(row["rmse"], p[1], "{name}");
            assert_eq!(row["ssim"], p[2], "{name}");
            plotted += 1;
        }
    }
    let measured = rows
        .iter()
        .filter(|r| r["rmse"].as_f64().is_some_and(|e| e > 0.0))
        .count();
    assert_eq!(plotted, measured);
    for p in charts["error_vs_time"].as_array().unwrap() {
        assert!(
            rows.iter()
                .any(|r| r["representation"] == p["representation"]
                    && r["size"] == p["size"]
                    && r["eval_ns"] == p["eval_ns"]
                    && r["rmse"] == p["rmse"])
        );
    }
    assert!(!charts["pareto_front"].as_array().unwrap().is_empty());
    survey
}

/// RMSE of the least-squares fits of each nested basis family never grows with the degree.
fn check_nested(survey: &Value) {
    let rows = survey["rows"].as_array().unwrap();
    for family in [
        "sh",
        "hsh",
        "hbasis",
        "zernike",
        "makhotkin",
        "makhotkin-orthogonal",
        "makhotkin-modified",
    ] {
        let errors: Vec<f64> = rows
            .iter()
            .filter(|r| r["representation"] == family && r["kind"] == "basis")
            .filter_map(|r| r["rmse"].as_f64())
            .collect();
        for w in errors.windows(2) {
            // nested spaces, the same weighted samples: the optimum cannot get worse (up to rounding)
            assert!(w[1] <= w[0] * (1.0 + 1e-9), "{family}: {errors:?}");
        }
    }
}

#[test]
fn quick_survey_of_the_embedded_scene() {
    let out = tmp("survey-default");
    let report = ok_json(&sfr(&["survey", "--quick", "--out", out.to_str().unwrap()]));
    let inputs = report["inputs"].as_array().unwrap();
    assert_eq!(inputs.len(), 2, "sphere and hemisphere");
    let mut seen = HashSet::new();
    for (name, domain) in [
        ("apartment-sphere", "sphere"),
        ("apartment-hemisphere", "hemisphere"),
    ] {
        let survey = check_folder(&out.join(name), true);
        assert_eq!(survey["domain"], domain);
        check_nested(&survey);
        for row in survey["rows"].as_array().unwrap() {
            assert_ne!(row["status"], "failed", "{row}");
            seen.insert(row["representation"].as_str().unwrap().to_string());
        }
    }
    // a row for every representation family: all bases and every lobe kind
    for name in [
        "sh",
        "hsh",
        "hbasis",
        "h4",
        "h6",
        "zernike",
        "makhotkin",
        "makhotkin-orthogonal",
        "makhotkin-modified",
        "cosine",
        "cosine-aniso",
        "beckmann",
        "beckmann-aniso",
        "vmf",
        "gaussian-a",
    ] {
        assert!(seen.contains(name), "no row for {name}");
    }
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["inputs"].as_array().unwrap().len(), 2);
    assert!(
        std::fs::read_to_string(out.join("summary.md"))
            .unwrap()
            .contains("apartment-hemisphere")
    );
}

/// `x,y,z,value` rows on a golden-angle lattice of the sphere (or the upper hemisphere).
fn lattice_csv(path: &Path, n: usize, hemisphere: bool, f: impl Fn([f64; 3], usize) -> f64) {
    let mut text = String::from("x,y,z,value\n");
    for i in 0..n {
        let t = (i as f64 + 0.5) / n as f64;
        let z = if hemisphere { 1.0 - t } else { 1.0 - 2.0 * t };
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.399_963_229_728_653 * i as f64;
        let d = [r * phi.cos(), r * phi.sin(), z];
        let _ = writeln!(text, "{},{},{},{}", d[0], d[1], d[2], f(d, i));
    }
    std::fs::write(path, text).unwrap();
}

/// A degree-3 SH function (fixed coefficients) plus a small deterministic noise.
fn sh3_plus_noise(d: [f64; 3], i: usize) -> f64 {
    let [x, y, z] = d;
    let clean = 1.0 + 0.5 * z - 0.3 * x
        + 0.4 * x * y
        + 0.2 * (3.0 * z * z - 1.0)
        + 0.3 * z * (5.0 * z * z - 3.0)
        - 0.25 * y * (3.0 * x * x - y * y);
    // a hash in [-1, 1): deterministic, uncorrelated with low-degree harmonics
    let h = ((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
    clean + 1e-3 * (2.0 * h - 1.0)
}

#[test]
fn selection_picks_the_size_of_the_known_model() {
    let input = tmp("sh3.csv");
    lattice_csv(&input, 4000, false, sh3_plus_noise);
    let model = tmp("chosen.json");
    // the noise has RMS 1e-3/√3 ≈ 5.8e-4: degree 3 meets 1e-3, degree 2 leaves the degree-3 part (RMS ~0.1)
    let report = ok_json(&sfr(&[
        "fit",
        "--input",
        input.to_str().unwrap(),
        "--max-rmse",
        "1e-3",
        "--family",
        "sh",
        "--out",
        model.to_str().unwrap(),
    ]));
    assert_eq!(report["chosen"]["representation"], "sh");
    assert_eq!(report["chosen"]["degree"], 3, "{report}");
    assert!(report["chosen"]["rmse"].as_f64().unwrap() < 1e-3);
    let written = read_json(&model);
    assert_eq!(written["family"], "sh");
    assert_eq!(written["degree"], 3);
    // several families: the smallest that meets the target wins; the runners-up are listed
    let report = ok_json(&sfr(&[
        "fit",
        "--input",
        input.to_str().unwrap(),
        "--max-rmse",
        "1e-3",
        "--family",
        "vmf",
        "--family",
        "sh",
        "--out",
        model.to_str().unwrap(),
    ]));
    assert_eq!(report["chosen"]["representation"], "sh");
    assert_eq!(report["chosen"]["degree"], 3);
    // an unreachable target names the closest and writes nothing
    let none = tmp("none.json");
    let out = sfr(&[
        "fit",
        "--input",
        input.to_str().unwrap(),
        "--max-rmse",
        "1e-9",
        "--family",
        "sh",
        "--out",
        none.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("no representation meets rmse <= 0.000000001")
            && stderr.contains("closest is sh degree"),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(!none.exists());
}

#[test]
fn a_failing_representation_is_reported_in_its_row_and_the_others_go_on() {
    // 20 samples: least squares of degree >= 4 (25 coefficients) is rank deficient
    let input = tmp("few.csv");
    lattice_csv(&input, 20, true, |d, _| 1.0 + d[2]);
    let out = tmp("survey-few");
    ok_json(&sfr(&[
        "survey",
        "--quick",
        "--input",
        input.to_str().unwrap(),
        "--family",
        "hsh",
        "--family",
        "vmf",
        "--out",
        out.to_str().unwrap(),
    ]));
    let survey = check_folder(&out.join("few"), false);
    let rows = survey["rows"].as_array().unwrap();
    for row in rows {
        let degree = row["size"].as_u64().unwrap();
        if row["representation"] == "hsh" && degree >= 4 {
            assert_eq!(row["status"], "failed");
            assert!(
                row["failure"].as_str().unwrap().contains("rank deficient"),
                "{row}"
            );
        } else {
            assert_ne!(row["status"], "failed", "{row}");
        }
    }
    assert!(
        rows.iter()
            .any(|r| r["representation"] == "vmf" && r["status"] != "failed")
    );
}

#[test]
fn a_zero_function_is_surveyed_without_failing_the_run() {
    // EM has nothing to fit (a typed error in each mixture row); every basis reproduces 0 exactly
    let input = tmp("zero.csv");
    lattice_csv(&input, 300, false, |_, _| 0.0);
    let out = tmp("survey-zero");
    ok_json(&sfr(&[
        "survey",
        "--quick",
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let survey = read_json(&out.join("zero/survey.json"));
    for row in survey["rows"].as_array().unwrap() {
        if row["kind"] == "mixture" {
            assert_eq!(row["status"], "failed", "{row}");
            assert!(row["failure"].as_str().unwrap().contains("zero"), "{row}");
        } else {
            assert_eq!(row["rmse"], 0.0, "{row}");
        }
    }
    let charts = read_json(&out.join("zero/chart_data.json"));
    assert!(charts["error_vs_size"].as_array().unwrap().is_empty());
    image::open(out.join("zero/error_vs_size.png")).expect("an empty chart still decodes");
}

#[test]
fn several_inputs_give_one_folder_each_and_a_summary() {
    let a = tmp("a.csv");
    let b = tmp("b.csv");
    lattice_csv(&a, 600, false, |d, _| 2.0 + d[0]);
    lattice_csv(&b, 600, true, |d, _| (4.0 * (d[2] - 1.0)).exp());
    let out = tmp("survey-two");
    let report = ok_json(&sfr(&[
        "survey",
        "--quick",
        "--input",
        a.to_str().unwrap(),
        "--input",
        b.to_str().unwrap(),
        "--family",
        "sh",
        "--family",
        "vmf",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(report["inputs"].as_array().unwrap().len(), 2);
    assert_eq!(check_folder(&out.join("a"), false)["domain"], "sphere");
    // a sphere of samples surveyed on the hemisphere: the lower half is left out, with a note
    let out2 = tmp("survey-half");
    let run = sfr(&[
        "survey",
        "--quick",
        "--input",
        a.to_str().unwrap(),
        "--domain",
        "hemisphere",
        "--family",
        "hsh",
        "--out",
        out2.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("300 samples lie outside the hemisphere"),
        "{stderr}"
    );
    let half = ok_json(&run);
    assert_eq!(half["inputs"][0]["domain"], "hemisphere");
    assert_eq!(
        read_json(&out2.join("a/survey.json"))["source"]["outside_domain"],
        300
    );
    assert_eq!(check_folder(&out.join("b"), false)["domain"], "hemisphere");
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains("a (sphere)") && summary.contains("b (hemisphere)"),
        "{summary}"
    );
}

#[test]
fn bad_input_is_a_one_line_error() {
    let csv = tmp("ok.csv");
    lattice_csv(&csv, 100, false, |d, _| 1.0 + d[2]);
    let c = csv.to_str().unwrap();
    let out = tmp("bad-survey");
    let o = out.to_str().unwrap();
    let m = tmp("bad-model.json");
    let model = m.to_str().unwrap();
    let junk = tmp("junk.exr");
    std::fs::write(&junk, b"not an OpenEXR file").unwrap();
    let j = junk.to_str().unwrap();
    for args in [
        vec!["survey", "--input", "/nonexistent/map.exr", "--out", o],
        vec!["survey", "--input", j, "--out", o],
        vec!["fit", "--input", j, "--max-rmse", "0.1", "--out", model],
        vec![
            "survey",
            "--input",
            c,
            "--family",
            "spherical-wavelets",
            "--out",
            o,
        ],
        // the empty sweep: a hemispherical family on the sphere leaves nothing to fit
        vec![
            "survey", "--input", c, "--family", "hsh", "--domain", "sphere", "--out", o,
        ],
        vec!["survey", "--input", c, "--domain", "torus", "--out", o],
        vec!["survey", "--input", c, "--sheet-floats", "0", "--out", o],
        vec!["fit", "--input", c, "--max-rmse", "-1", "--out", model],
        vec!["fit", "--input", c, "--max-rmse", "nan", "--out", model],
        vec![
            "fit",
            "--input",
            c,
            "--max-rmse",
            "0.1",
            "--family",
            "nope",
            "--out",
            model,
        ],
        vec![
            "fit",
            "--input",
            c,
            "--max-rmse",
            "0.1",
            "--metric",
            "psnr",
            "--out",
            model,
        ],
        vec![
            "fit",
            "--input",
            c,
            "--max-rmse",
            "0.1",
            "--metric",
            "ssim",
            "--out",
            model,
        ],
        vec![
            "fit",
            "--input",
            c,
            "--max-rmse",
            "0.1",
            "--basis",
            "sh",
            "--out",
            model,
        ],
        vec!["fit", "--input", c, "--out", model],
    ] {
        assert_one_line_error(&args);
    }
    assert!(!out.exists(), "a failed survey wrote its folder");
    assert!(!m.exists());
}
