//! `sfr fit`, `sfr eval`, `sfr render` end to end, including every bad input the CLI promises to reject.

mod common;

use common::{assert_one_line_error, data, ok_json, sfr, tmp};
use std::path::Path;

/// A CSV of an SH degree-1 function on a grid of directions.
fn write_csv(path: &Path, weights: &str) {
    let mut text = String::from("x,y,z,value,weight\n");
    for i in 0..40 {
        for j in 0..20 {
            let (phi, z) = (i as f64 * 0.157, -0.95 + j as f64 * 0.1);
            let r = (1.0 - z * z).sqrt();
            let (x, y) = (r * phi.cos(), r * phi.sin());
            let w = match weights {
                "negative" if i == 3 => -1.0,
                "zero" => 0.0,
                _ => 1.0,
            };
            text += &format!("{x},{y},{z},{},{w}\n", 1.0 + 0.5 * z);
        }
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn fit_eval_and_render_a_samples_file() {
    let csv = tmp("lin.csv");
    write_csv(&csv, "ones");
    let before = std::fs::read(&csv).unwrap();
    let model = tmp("lin.json");
    let v = ok_json(&sfr(&[
        "fit",
        "--input",
        csv.to_str().unwrap(),
        "--basis",
        "sh",
        "--degree",
        "2",
        "--out",
        model.to_str().unwrap(),
    ]));
    assert_eq!(v["coefficients"], 9);
    assert!(v["metrics"]["rmse"].as_f64().unwrap() < 1e-12, "{v}");
    assert_eq!(
        std::fs::read(&csv).unwrap(),
        before,
        "the input was modified"
    );
    let e = ok_json(&sfr(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--dir",
        "0,0,1",
    ]));
    assert!(
        (e["values"][0].as_f64().unwrap() - 1.5).abs() < 1e-12,
        "{e}"
    );
    for ext in ["png", "exr", "hdr"] {
        let out = tmp(&format!("lin.{ext}"));
        ok_json(&sfr(&[
            "render",
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]));
        assert!(std::fs::metadata(&out).unwrap().len() > 100);
    }
}

#[test]
fn fit_real_maps_reports_metrics() {
    let model = tmp("matcap.json");
    let v = ok_json(&sfr(&[
        "fit",
        "--input",
        &data("matcaps/blender/basic_1.exr"),
        "--basis",
        "zernike",
        "--degree",
        "6",
        "--out",
        model.to_str().unwrap(),
    ]));
    let ssim = v["metrics"]["ssim"].as_f64().unwrap();
    assert!(ssim > 0.9 && ssim <= 1.0, "{v}");
    // rendering like the input reports the same metrics as the fit
    let png = tmp("matcap.png");
    let r = ok_json(&sfr(&[
        "render",
        "--model",
        model.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
        "--like",
        &data("matcaps/blender/basic_1.exr"),
    ]));
    assert_eq!(r["metrics"]["ssim"].as_f64(), Some(ssim), "{r}");
    assert_eq!(r["metrics"]["rmse"], v["metrics"]["rmse"]);
    let model = tmp("sky.json");
    let v = ok_json(&sfr(&[
        "fit",
        "--input",
        &data("envmaps/polyhaven-512/studio.exr"),
        "--basis",
        "sh",
        "--degree",
        "4",
        "--window",
        "hann",
        "--method",
        "projection",
        "--out",
        model.to_str().unwrap(),
    ]));
    assert_eq!(v["window"], "hann");
    assert_eq!(v["method"], "projection");
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    let neg = tmp("neg.csv");
    write_csv(&neg, "negative");
    let zero = tmp("zero.csv");
    write_csv(&zero, "zero");
    let corrupt = tmp("corrupt.exr");
    std::fs::write(&corrupt, b"\x76\x2f\x31\x01garbage").unwrap();
    let bad_model = tmp("bad_model.json");
    std::fs::write(
        &bad_model,
        r#"{"format": "sfr-model", "version": 1, "kind": "basis", "family": "sh"}"#,
    )
    .unwrap();
    let good = tmp("good.csv");
    write_csv(&good, "ones");
    let model = tmp("good.json");
    ok_json(&sfr(&[
        "fit",
        "--input",
        good.to_str().unwrap(),
        "--basis",
        "sh",
        "--degree",
        "1",
        "--out",
        model.to_str().unwrap(),
    ]));
    let out = tmp("o.json");
    let o = out.to_str().unwrap();
    let (g, n, z, c, m, b) = (
        good.to_str().unwrap(),
        neg.to_str().unwrap(),
        zero.to_str().unwrap(),
        corrupt.to_str().unwrap(),
        model.to_str().unwrap(),
        bad_model.to_str().unwrap(),
    );
    let cases: Vec<Vec<&str>> = vec![
        vec![
            "fit",
            "--input",
            "/nonexistent/x.exr",
            "--basis",
            "sh",
            "--degree",
            "2",
            "--out",
            o,
        ],
        vec![
            "fit", "--input", c, "--basis", "sh", "--degree", "2", "--out", o,
        ],
        vec![
            "fit", "--input", g, "--basis", "legendre", "--degree", "2", "--out", o,
        ],
        vec![
            "fit", "--input", g, "--basis", "sh", "--degree", "5000", "--out", o,
        ],
        vec![
            "fit", "--input", n, "--basis", "sh", "--degree", "1", "--out", o,
        ],
        vec![
            "fit", "--input", z, "--basis", "sh", "--degree", "1", "--out", o,
        ],
        vec![
            "fit", "--input", g, "--basis", "sh", "--degree", "30", "--out", o,
        ],
        vec![
            "fit",
            "--input",
            g,
            "--basis",
            "makhotkin",
            "--degree",
            "2",
            "--method",
            "projection",
            "--out",
            o,
        ],
        vec![
            "fit", "--input", g, "--basis", "hsh", "--degree", "2", "--window", "hann", "--out", o,
        ],
        vec![
            "fit", "--input", g, "--basis", "sh", "--degree", "2", "--window", "gauss", "--out", o,
        ],
        vec![
            "fit",
            "--input",
            g,
            "--basis",
            "sh",
            "--degree",
            "2",
            "--regularization",
            "-1",
            "--out",
            o,
        ],
        vec![
            "fit", "--input", g, "--basis", "sh", "--degree", "2", "--out", g,
        ],
        vec!["eval", "--model", b, "--dir", "0,0,1"],
        vec!["eval", "--model", "/nonexistent.json", "--dir", "0,0,1"],
        vec!["eval", "--model", m, "--dir", "0,0,0"],
        vec!["render", "--model", m, "--out", "/tmp/x.bmp"],
    ];
    for args in &cases {
        assert_one_line_error(args);
    }
    assert_eq!(
        std::fs::read_to_string(&good).unwrap().lines().count(),
        801,
        "the input was overwritten"
    );
}
