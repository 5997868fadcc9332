//! `sfr shader` end to end: a fitted model's coefficients and a mixture model's lobes baked into shader code,
//! uniform-buffer code from a family, `--out` written atomically, and one-line errors for bad arguments.
//! (The emitted code itself is validated and checked numerically by sfr-shader's tests.)

mod common;

use common::{assert_one_line_error, ok_json, sfr, tmp};
use std::path::Path;

fn write_csv(path: &Path) {
    let mut text = String::from("x,y,z,value\n");
    for i in 0..40 {
        for j in 0..20 {
            let (phi, z) = (i as f64 * 0.157, -0.95 + j as f64 * 0.1);
            let r = (1.0 - z * z).sqrt();
            text += &format!(
                "{},{},{z},{}\n",
                r * phi.cos(),
                r * phi.sin(),
                1.0 + 0.5 * z
            );
        }
    }
    std::fs::write(path, text).unwrap();
}

fn stdout(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

#[test]
fn a_fitted_model_is_baked_in() {
    let csv = tmp("shader.csv");
    write_csv(&csv);
    let model = tmp("shader-sh2.json");
    let (csv, model_s) = (csv.to_str().unwrap(), model.to_str().unwrap());
    ok_json(&sfr(&[
        "fit", "--input", csv, "--basis", "sh", "--degree", "2", "--out", model_s,
    ]));
    let fitted: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    let c0 = fitted["coefficients"][0][0].as_f64().unwrap();
    for lang in ["wgsl", "glsl", "glsl-es", "hlsl"] {
        let code = stdout(&sfr(&["shader", "--model", model_s, "--lang", lang]));
        assert!(
            code.contains("sfr_sh2_eval") && code.contains("sfr_sh2_reconstruct"),
            "{lang}"
        );
        // the constant term's coefficient appears as a literal, rounded to f32
        let lit = format!("{}", c0 as f32);
        assert!(code.contains(&lit), "{lang}: {lit} not in\n{code}");
    }
    // --out: atomically written, a JSON summary on stdout; the model itself is refused as --out
    let out = tmp("sh2.wgsl");
    let summary = ok_json(&sfr(&[
        "shader",
        "--model",
        model_s,
        "--lang",
        "wgsl",
        "--precision",
        "f16",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(summary["precision"], "f16");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("// sfr-shader") && text.contains("enable f16;"));
    assert_eq!(summary["bytes"].as_u64().unwrap() as usize, text.len());
    assert_one_line_error(&[
        "shader", "--model", model_s, "--lang", "wgsl", "--out", model_s,
    ]);
    assert_one_line_error(&[
        "shader", "--model", model_s, "--lang", "wgsl", "--family", "hsh",
    ]);
}

#[test]
fn a_mixture_model_is_baked_in() {
    let model = tmp("shader-mixture.json");
    let json = serde_json::json!({
        "format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf", "scale": 2.0,
        "components": [{"weight": 1.0, "axis": [0.0, 0.0, 1.0], "tangent": [1.0, 0.0, 0.0], "sharpness": [50.0, 50.0]}],
    });
    std::fs::write(&model, json.to_string()).unwrap();
    let code = stdout(&sfr(&[
        "shader",
        "--model",
        model.to_str().unwrap(),
        "--lang",
        "glsl",
    ]));
    assert!(code.contains("vec4 sfr_mixture_sample(vec2 u)") && code.contains("50.0"));
    assert_one_line_error(&[
        "shader",
        "--model",
        model.to_str().unwrap(),
        "--lang",
        "glsl",
        "--precision",
        "f16",
    ]);
}

#[test]
fn families_and_lobes_from_uniforms() {
    let code = stdout(&sfr(&[
        "shader",
        "--family",
        "h6",
        "--lang",
        "hlsl",
        "--channels",
        "3",
    ]));
    assert!(code.contains("float3 sfr_h62_reconstruct(float3 d)"));
    let code = stdout(&sfr(&[
        "shader",
        "--lobe",
        "beckmann-aniso",
        "--components",
        "4",
        "--lang",
        "wgsl",
    ]));
    assert!(code.contains("var<uniform> sfr_mixture_data: array<vec4<f32>, 20>"));
}

#[test]
fn gradients_on_request() {
    let code = stdout(&sfr(&[
        "shader",
        "--family",
        "hsh",
        "--degree",
        "3",
        "--lang",
        "wgsl",
        "--gradient",
    ]));
    assert!(code.contains("fn sfr_hsh3_reconstruct(d: vec3<f32>) -> f32"));
    assert!(code.contains("fn sfr_hsh3_gradient(d: vec3<f32>) -> array<f32, 64>"));
    let plain = stdout(&sfr(&[
        "shader", "--family", "hsh", "--degree", "3", "--lang", "wgsl",
    ]));
    assert!(!plain.contains("_gradient"));
    assert_one_line_error(&[
        "shader",
        "--lobe",
        "vmf",
        "--components",
        "2",
        "--lang",
        "wgsl",
        "--gradient",
    ]);
}

#[test]
fn bad_arguments_are_one_line_errors() {
    for args in [
        &[
            "shader", "--family", "nope", "--degree", "2", "--lang", "wgsl",
        ][..],
        &[
            "shader", "--family", "sh", "--degree", "11", "--lang", "wgsl",
        ],
        &["shader", "--family", "sh", "--lang", "wgsl"],
        &[
            "shader", "--family", "h6", "--degree", "3", "--lang", "wgsl",
        ],
        &[
            "shader", "--family", "sh", "--degree", "2", "--lang", "cuda",
        ],
        &[
            "shader",
            "--family",
            "sh",
            "--degree",
            "2",
            "--lang",
            "wgsl",
            "--precision",
            "f8",
        ],
        &[
            "shader",
            "--family",
            "sh",
            "--degree",
            "2",
            "--lang",
            "wgsl",
            "--channels",
            "5",
        ],
        &["shader", "--lobe", "vmf", "--lang", "wgsl"],
        &[
            "shader",
            "--lobe",
            "phong",
            "--components",
            "2",
            "--lang",
            "wgsl",
        ],
        &["shader", "--lang", "wgsl"],
        &[
            "shader",
            "--model",
            "/nonexistent/model.json",
            "--lang",
            "wgsl",
        ],
    ] {
        assert_one_line_error(args);
    }
}
