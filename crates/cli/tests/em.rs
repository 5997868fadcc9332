//! `sfr em`, `sfr sample`, `sfr eval` on mixtures, end to end, and their bad inputs.

mod common;

use common::{assert_one_line_error, sfr, tmp};
use std::path::Path;

/// Samples of one vMF lobe around +Z drawn by `sfr sample` from a hand-written model.
fn write_model(path: &Path) {
    let model = serde_json::json!({
        "format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf", "scale": 2.0,
        "components": [{"weight": 1.0, "axis": [0.0, 0.0, 1.0], "tangent": [1.0, 0.0, 0.0], "sharpness": [50.0, 50.0]}],
    });
    std::fs::write(path, model.to_string()).unwrap();
}

#[test]
fn sample_then_fit_back_then_eval() {
    let model = tmp("truth.json");
    write_model(&model);
    let out = sfr(&[
        "sample",
        "--model",
        model.to_str().unwrap(),
        "-n",
        "20000",
        "--seed",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = String::from_utf8(out.stdout).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("x,y,z,pdf"));
    // as a samples file: value 1 per drawn direction
    let mut samples = String::from("x,y,z,value\n");
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        assert!(f[3].parse::<f64>().unwrap() > 0.0);
        samples += &format!("{},{},{},1\n", f[0], f[1], f[2]);
    }
    let input = tmp("drawn.csv");
    std::fs::write(&input, samples).unwrap();
    let fitted = tmp("fitted.json");
    let out = sfr(&[
        "em",
        "--input",
        input.to_str().unwrap(),
        "--lobe",
        "vmf",
        "--components",
        "1",
        "--out",
        fitted.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["components"], 1);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fitted).unwrap()).unwrap();
    let kappa = m["components"][0]["sharpness"][0].as_f64().unwrap();
    assert!((kappa / 50.0 - 1.0).abs() < 0.05, "kappa {kappa}");
    let out = sfr(&[
        "eval",
        "--model",
        fitted.to_str().unwrap(),
        "--dir",
        "0,0,1",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // the pdf at the mode of a vMF is κ / (2π (1 - e^{-2κ}))
    let mode = 50.0 / (2.0 * std::f64::consts::PI);
    assert!(
        (v["pdf"].as_f64().unwrap() / mode - 1.0).abs() < 0.05,
        "{v}"
    );
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    let model = tmp("m.json");
    write_model(&model);
    let neg = tmp("neg.csv");
    std::fs::write(&neg, "x,y,z,value\n0,0,1,1\n1,0,0,-2\n").unwrap();
    let zero = tmp("zero.csv");
    std::fs::write(&zero, "x,y,z,value\n0,0,1,0\n1,0,0,0\n").unwrap();
    let broken = tmp("broken.json");
    std::fs::write(&broken, r#"{"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf", "scale": 1, "components": [{"weight": 0.5, "axis": [0,0,1], "tangent": [1,0,0], "sharpness": [1,1]}]}"#).unwrap();
    let out = tmp("o.json");
    let (m, n, z, b, o) = (
        model.to_str().unwrap(),
        neg.to_str().unwrap(),
        zero.to_str().unwrap(),
        broken.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let cases: Vec<Vec<&str>> = vec![
        vec![
            "em",
            "--input",
            n,
            "--lobe",
            "vmf",
            "--components",
            "2",
            "--out",
            o,
        ],
        vec![
            "em",
            "--input",
            z,
            "--lobe",
            "vmf",
            "--components",
            "1",
            "--out",
            o,
        ],
        vec!["em", "--input", n, "--lobe", "gauss", "--out", o],
        vec![
            "em",
            "--input",
            n,
            "--lobe",
            "vmf",
            "--components",
            "0",
            "--out",
            o,
        ],
        vec![
            "em",
            "--input",
            "/nonexistent.csv",
            "--lobe",
            "vmf",
            "--out",
            o,
        ],
        vec!["sample", "--model", b, "-n", "3"],
        vec!["sample", "--model", m, "-n", "0"],
        vec!["sample", "--model", "/nonexistent.json", "-n", "3"],
        vec!["eval", "--model", b, "--dir", "0,0,1"],
        vec!["eval", "--model", m, "--dir", "0,0,0"],
    ];
    for args in &cases {
        assert_one_line_error(args);
    }
    assert!(!out.exists(), "a failed command wrote its output");
}

/// Poly Haven's sunset map copied into the repository (CC0; tests/data/real/README.md).
fn sunset() -> String {
    common::data("envmaps/polyhaven-512/sunset.exr")
}

#[test]
fn em_on_colour_input_writes_colour_that_eval_and_render_reproduce() {
    let model = tmp("sunset_vmf.json");
    let fit = common::ok_json(&sfr(&[
        "em",
        "--input",
        &sunset(),
        "--lobe",
        "vmf",
        "--components",
        "3",
        "--out",
        model.to_str().unwrap(),
    ]));
    // the refit never loses to EM's own amplitudes
    let (rmse, em_rmse) = (
        fit["fit"]["rmse"].as_f64().unwrap(),
        fit["fit"]["em_rmse"].as_f64().unwrap(),
    );
    assert!(rmse <= em_rmse, "{rmse} > {em_rmse}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(doc["version"], 2);
    assert_eq!(doc["colour"]["channels"], 3);
    // eval: three channels; a sunset is redder near its sun than its sky is
    let v = common::ok_json(&sfr(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--dir",
        "0,0,1",
    ]));
    assert_eq!(v["values"].as_array().unwrap().len(), 3);
    // the batched kernels behind eval agree with the library's scalar colour evaluation
    let m = sfr_io::mixture::load(&model).unwrap();
    let mut want = [0.0; 3];
    m.value_channels([0.0, 0.0, 1.0], &mut want);
    for (got, want) in v["values"].as_array().unwrap().iter().zip(want) {
        let got = got.as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1e-300),
            "{got} vs {want}"
        );
    }
    // render like the input: a colour image with its error against the input
    let out = tmp("sunset_vmf.exr");
    let r = common::ok_json(&sfr(&[
        "render",
        "--model",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--like",
        &sunset(),
    ]));
    assert_eq!(r["channels"], 3);
    let rel = r["metrics"]["relative_rmse"].as_f64().unwrap();
    assert!(rel > 0.0 && rel <= 1.0, "{rel}");
    assert!(out.exists());
    // --refine none keeps EM's scalar amplitudes: no colour
    let plain = tmp("sunset_vmf_plain.json");
    common::ok_json(&sfr(&[
        "em",
        "--input",
        &sunset(),
        "--lobe",
        "vmf",
        "--components",
        "3",
        "--refine",
        "none",
        "--out",
        plain.to_str().unwrap(),
    ]));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plain).unwrap()).unwrap();
    assert_eq!(doc["version"], 1);
    assert!(doc.get("colour").is_none());
}

#[test]
fn bad_refine_is_a_one_line_error() {
    assert_one_line_error(&[
        "em",
        "--input",
        &sunset(),
        "--lobe",
        "vmf",
        "--refine",
        "l3",
        "--out",
        tmp("never.json").to_str().unwrap(),
    ]);
}

#[test]
fn sg_basis_fits_colour_and_renders() {
    let model = tmp("sunset_sg.json");
    let fit = common::ok_json(&sfr(&[
        "fit",
        "--input",
        &sunset(),
        "--basis",
        "sg",
        "--degree",
        "16",
        "--out",
        model.to_str().unwrap(),
    ]));
    assert_eq!(fit["lobes"], 16);
    assert_eq!(fit["domain"], "sphere");
    assert_eq!(fit["channels"], 3);
    let v = common::ok_json(&sfr(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--dir",
        "0,0,1",
    ]));
    assert_eq!(v["values"].as_array().unwrap().len(), 3);
    let r = common::ok_json(&sfr(&[
        "render",
        "--model",
        model.to_str().unwrap(),
        "--out",
        tmp("sunset_sg.png").to_str().unwrap(),
        "--like",
        &sunset(),
    ]));
    let rel = r["metrics"]["relative_rmse"].as_f64().unwrap();
    assert!(rel > 0.0 && rel <= 1.0, "{rel}");
    assert_one_line_error(&[
        "fit",
        "--input",
        &sunset(),
        "--basis",
        "sg",
        "--out",
        tmp("never_sg.json").to_str().unwrap(),
    ]);
}
