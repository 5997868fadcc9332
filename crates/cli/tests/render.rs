//! `sfr rotate`, `sfr convolve`, `sfr convert` end to end: models written by hand, results checked through
//! `sfr eval` at directions rotated by the test's own quaternion arithmetic.

mod common;

use common::{assert_one_line_error, ok_json, sfr, tmp};
use serde_json::json;
use std::path::Path;

/// Writes a basis model of `family` at `degree` with one channel of `coefficients`.
fn write_model(path: &Path, family: &str, degree: u32, coefficients: &[f64]) {
    let index: Vec<(u32, i32)> = match family {
        "zernike" => (0..=degree as i32)
            .flat_map(|l| (-l..=l).step_by(2).map(move |m| (l as u32, m)))
            .collect(),
        _ => (0..=degree as i32)
            .flat_map(|l| (-l..=l).map(move |m| (l as u32, m)))
            .collect(),
    };
    assert_eq!(index.len(), coefficients.len());
    let model = json!({
        "format": "sfr-model", "version": 1, "kind": "basis", "family": family, "degree": degree,
        "channels": 1, "index": index, "coefficients": [coefficients],
        "fit": {"method": "projection", "regularization": 0.0, "window": "none", "window_strength": null,
                "condition": null},
        "metrics": null, "input": {"path": "by hand"},
    });
    std::fs::write(path, model.to_string()).unwrap();
}

fn eval(model: &Path, d: [f64; 3]) -> f64 {
    let dir = format!("{},{},{}", d[0], d[1], d[2]);
    let v = ok_json(&sfr(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--dir",
        &dir,
    ]));
    v["values"][0].as_f64().unwrap()
}

/// `q v q*` for a unit quaternion `(w, x, y, z)`, written out: `v + 2 w (u × v) + 2 u × (u × v)`.
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let u = [x, y, z];
    let t = cross(u, v);
    let tt = cross(u, t);
    [0, 1, 2].map(|i| v[i] + 2.0 * w * t[i] + 2.0 * tt[i])
}

fn normalized(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / n)
}

const DIRS: [[f64; 3]; 4] = [
    [0.48, 0.6, 0.64],
    [-0.6, 0.0, 0.8],
    [0.0, -0.28, 0.96],
    [0.36, -0.48, -0.8],
];

#[test]
fn rotate_sh_is_f_of_the_inverse_rotated_direction() {
    let model = tmp("rot-sh.json");
    let coefs: Vec<f64> = (0..16).map(|k| ((k as f64) * 0.71).sin()).collect();
    write_model(&model, "sh", 3, &coefs);
    let out = tmp("rot-sh-out.json");
    let q = normalized([0.9, 0.2, -0.3, 0.25]);
    let quat = format!("{},{},{},{}", 0.9, 0.2, -0.3, 0.25);
    let v = ok_json(&sfr(&[
        "rotate",
        "--model",
        model.to_str().unwrap(),
        "--quat",
        &quat,
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(v["method"], "exact");
    let inv = [q[0], -q[1], -q[2], -q[3]];
    for d in DIRS {
        let (g, f) = (eval(&out, d), eval(&model, rotate(inv, d)));
        assert!((g - f).abs() < 1e-12, "{d:?}: {g} vs {f}");
    }
    // --euler: R = Rz(A) Ry(B) Rz(C); a 90° turn about z maps x to y, so g(y) = f(x)
    let out2 = tmp("rot-sh-euler.json");
    ok_json(&sfr(&[
        "rotate",
        "--model",
        model.to_str().unwrap(),
        "--euler",
        "90,0,0",
        "--out",
        out2.to_str().unwrap(),
    ]));
    let (g, f) = (eval(&out2, [0.0, 1.0, 0.0]), eval(&model, [1.0, 0.0, 0.0]));
    assert!((g - f).abs() < 1e-12, "{g} vs {f}");
    // Euler Z-Y-Z against the quaternion product written out: Ry(B) is (cos B/2, 0, sin B/2, 0)
    let out3 = tmp("rot-sh-euler2.json");
    ok_json(&sfr(&[
        "rotate",
        "--model",
        model.to_str().unwrap(),
        "--euler",
        "0,-40,0",
        "--out",
        out3.to_str().unwrap(),
    ]));
    let h = (-20f64).to_radians();
    let qy = [h.cos(), 0.0, h.sin(), 0.0];
    let inv = [qy[0], -qy[1], -qy[2], -qy[3]];
    for d in DIRS {
        let (g, f) = (eval(&out3, d), eval(&model, rotate(inv, d)));
        assert!((g - f).abs() < 1e-12, "{d:?}: {g} vs {f}");
    }
}

#[test]
fn rotate_hemispherical_models() {
    let model = tmp("rot-hsh.json");
    let coefs: Vec<f64> = (0..9).map(|k| 1.0 / (1.0 + k as f64)).collect();
    write_model(&model, "hsh", 2, &coefs);
    let out = tmp("rot-hsh-out.json");
    // about z: exact
    let v = ok_json(&sfr(&[
        "rotate",
        "--model",
        model.to_str().unwrap(),
        "--euler",
        "30,0,0",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(v["method"], "exact-pole");
    let h = 15f64.to_radians();
    let inv = [h.cos(), 0.0, 0.0, -h.sin()];
    for d in DIRS.iter().filter(|d| d[2] > 0.0) {
        let (g, f) = (eval(&out, *d), eval(&model, rotate(inv, *d)));
        assert!((g - f).abs() < 1e-12, "{d:?}: {g} vs {f}");
    }
    // a tilt: least squares with a stated residual
    let v = ok_json(&sfr(&[
        "rotate",
        "--model",
        model.to_str().unwrap(),
        "--euler",
        "0,20,0",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(v["method"], "least-squares");
    let r = v["relative_residual"][0].as_f64().unwrap();
    assert!(r > 1e-4 && r < 0.5, "{v}");
    // zernike rotates about z too
    let zmodel = tmp("rot-zernike.json");
    write_model(&zmodel, "zernike", 2, &[1.0, 0.5, -0.5, 0.2, 0.3, 0.4]);
    let v = ok_json(&sfr(&[
        "rotate",
        "--model",
        zmodel.to_str().unwrap(),
        "--quat",
        "1,0,0,1",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(v["method"], "exact-pole");
}

#[test]
fn convolve_with_the_clamped_cosine_is_irradiance() {
    let model = tmp("conv.json");
    let radiance = 2.0;
    let mut coefs = vec![0.0; 9];
    coefs[0] = radiance * (4.0 * std::f64::consts::PI).sqrt();
    coefs[2] = 0.3; // plus a linear term along z: y_10 = √(3/4π) z, irradiance 2π/3 times it
    write_model(&model, "sh", 2, &coefs);
    let out = tmp("conv-out.json");
    let v = ok_json(&sfr(&[
        "convolve",
        "--model",
        model.to_str().unwrap(),
        "--kernel",
        "cosine",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!((v["eigenvalues"][0].as_f64().unwrap() - std::f64::consts::PI).abs() < 1e-15);
    let e = eval(&out, [0.0, 0.0, 1.0]);
    let y10 = (3.0 / (4.0 * std::f64::consts::PI)).sqrt();
    let want = std::f64::consts::PI * radiance + 2.0 * std::f64::consts::PI / 3.0 * 0.3 * y10;
    assert!((e - want).abs() < 1e-13, "{e} vs {want}");
    for kernel in ["phong:8", "vmf:10"] {
        let v = ok_json(&sfr(&[
            "convolve",
            "--model",
            model.to_str().unwrap(),
            "--kernel",
            kernel,
            "--out",
            out.to_str().unwrap(),
        ]));
        // normalized kernels keep the mean: λ_0 = 1
        assert!(
            (v["eigenvalues"][0].as_f64().unwrap() - 1.0).abs() < 1e-15,
            "{v}"
        );
    }
}

#[test]
fn convert_exports_other_conventions() {
    let model = tmp("conv3.json");
    let coefs: Vec<f64> = (0..9).map(|k| 0.1 * (k as f64 + 1.0)).collect();
    write_model(&model, "sh", 2, &coefs);
    let out = tmp("conv3-three.json");
    let v = ok_json(&sfr(&[
        "convert",
        "--model",
        model.to_str().unwrap(),
        "--to",
        "threejs",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(v["convention"], "threejs");
    let export: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let c: Vec<f64> = export["coefficients"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    // three.js's getAt at a direction equals sfr's value there
    let [x, y, z] = [0.48, 0.6, 0.64];
    let three = c[0] * 0.282095
        + c[1] * 0.488603 * y
        + c[2] * 0.488603 * z
        + c[3] * 0.488603 * x
        + c[4] * 1.092548 * (x * y)
        + c[5] * 1.092548 * (y * z)
        + c[6] * 0.315392 * (3.0 * z * z - 1.0)
        + c[7] * 1.092548 * (x * z)
        + c[8] * 0.546274 * (x * x - y * y);
    let ours = eval(&model, [x, y, z]);
    assert!((three - ours).abs() < 1e-13, "{three} vs {ours}");
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    let sh = tmp("bad-sh.json");
    write_model(&sh, "sh", 3, &[0.5; 16]);
    let hsh = tmp("bad-hsh.json");
    write_model(&hsh, "hsh", 1, &[0.5; 4]);
    let (sh, hsh) = (sh.to_str().unwrap(), hsh.to_str().unwrap());
    let out = tmp("bad-out.json");
    let out = out.to_str().unwrap();
    let missing = tmp("missing.json");
    let missing = missing.to_str().unwrap();
    let cases: [&[&str]; 15] = [
        &["rotate", "--model", sh, "--out", out],
        &[
            "rotate", "--model", sh, "--quat", "1,0,0,0", "--euler", "0,0,0", "--out", out,
        ],
        &["rotate", "--model", sh, "--quat", "1,0,0", "--out", out],
        &["rotate", "--model", sh, "--quat", "0,0,0,0", "--out", out],
        &["rotate", "--model", sh, "--quat", "nan,0,0,1", "--out", out],
        &["rotate", "--model", sh, "--euler", "a,b,c", "--out", out],
        &["rotate", "--model", sh, "--quat", "1,0,0,0", "--out", sh],
        &[
            "rotate", "--model", missing, "--quat", "1,0,0,0", "--out", out,
        ],
        &["convolve", "--model", sh, "--kernel", "gauss", "--out", out],
        &[
            "convolve", "--model", sh, "--kernel", "vmf:-1", "--out", out,
        ],
        &[
            "convolve", "--model", sh, "--kernel", "phong:x", "--out", out,
        ],
        &[
            "convolve", "--model", hsh, "--kernel", "cosine", "--out", out,
        ],
        &["convert", "--model", sh, "--to", "threejs", "--out", out],
        &["convert", "--model", sh, "--to", "matlab", "--out", out],
        &[
            "convert",
            "--model",
            hsh,
            "--to",
            "orthonormal",
            "--out",
            out,
        ],
    ];
    for args in cases {
        assert_one_line_error(args);
    }
    assert!(
        !Path::new(out).exists(),
        "a failed command wrote its output"
    );
}
