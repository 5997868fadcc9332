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
