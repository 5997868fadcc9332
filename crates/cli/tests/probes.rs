//! `sfr fit` over many inputs: a folder and files together give one model per input, each the model that
//! fitting the input alone writes, and bad batches fail with one line naming the problem.

mod common;

use common::{assert_one_line_error, data, ok_json, sfr, tmp};
use std::path::Path;

fn coefficients(model: &Path) -> Vec<Vec<f64>> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(model).unwrap()).unwrap();
    serde_json::from_value(v["coefficients"].clone()).unwrap()
}

fn write_csv(path: &Path, scale: f64) {
    let mut text = String::from("x,y,z,value\n");
    for i in 0..40 {
        for j in 0..20 {
            let (phi, z) = (i as f64 * 0.157, -0.95 + j as f64 * 0.1);
            let r = (1.0 - z * z).sqrt();
            text += &format!(
                "{},{},{z},{}\n",
                r * phi.cos(),
                r * phi.sin(),
                scale * (1.0 + 0.5 * z)
            );
        }
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn a_folder_and_files_give_the_models_of_single_fits() {
    let folder = tmp("probes-in");
    std::fs::create_dir_all(&folder).unwrap();
    // three 512x256 maps share one direction set; the 64x32 sky and the two CSVs (same directions) are two more
    for name in ["apartment", "sky", "sunset"] {
        std::fs::copy(
            data(&format!("envmaps/polyhaven-512/{name}.exr")),
            folder.join(format!("{name}.exr")),
        )
        .unwrap();
    }
    write_csv(&folder.join("a.csv"), 1.0);
    write_csv(&folder.join("b.csv"), 2.0);
    std::fs::write(folder.join("notes.txt"), "not an input").unwrap();
    let sky = data("skies/radiance/sky_equirect.hdr");
    let out = tmp("probes-out");
    for (method, window) in [("lsq", "none"), ("projection", "hann")] {
        let _ = std::fs::remove_dir_all(&out);
        let summary = ok_json(&sfr(&[
            "fit",
            "--input",
            folder.to_str().unwrap(),
            "--input",
            &sky,
            "--basis",
            "sh",
            "--degree",
            "3",
            "--method",
            method,
            "--window",
            window,
            "--out",
            out.to_str().unwrap(),
        ]));
        assert_eq!(summary["inputs"], 6);
        assert_eq!(summary["direction_sets"], 3);
        let fits = summary["fits"].as_array().unwrap();
        assert_eq!(fits.len(), 6);
        for fit in fits {
            let input = fit["input"].as_str().unwrap();
            let model = Path::new(fit["model"].as_str().unwrap());
            assert!(model.starts_with(&out));
            let alone = tmp("probes-alone.json");
            let single = ok_json(&sfr(&[
                "fit",
                "--input",
                input,
                "--basis",
                "sh",
                "--degree",
                "3",
                "--method",
                method,
                "--window",
                window,
                "--out",
                alone.to_str().unwrap(),
            ]));
            assert_eq!(fit["samples_used"], single["samples_used"], "{input}");
            assert_eq!(fit["window"], single["window"], "{input}");
            let rmse = |v: &serde_json::Value| v["metrics"]["rmse"].as_f64().unwrap();
            // (the CSVs are fitted exactly: their RMSE is rounding, compared in absolute terms)
            assert!(
                (rmse(fit) - rmse(&single)).abs() <= 1e-12 + 1e-9 * rmse(&single),
                "{input}"
            );
            // values up to ~1e3 in the maps: coefficients agree to rounding of their sums
            for (a, b) in coefficients(model).iter().zip(coefficients(&alone)) {
                for (x, y) in a.iter().zip(&b) {
                    assert!(
                        (x - y).abs() <= 1e-11 * y.abs().max(1.0),
                        "{input}: {x} vs {y}"
                    );
                }
            }
        }
    }
}

#[test]
fn bad_batches_fail_with_one_line() {
    let folder = tmp("probes-bad");
    std::fs::create_dir_all(folder.join("other")).unwrap();
    write_csv(&folder.join("a.csv"), 1.0);
    write_csv(&folder.join("other/a.csv"), 1.0);
    let empty = tmp("probes-empty");
    std::fs::create_dir_all(&empty).unwrap();
    let a = folder.join("a.csv");
    let (a, other_a) = (a.to_str().unwrap(), folder.join("other/a.csv"));
    let out = tmp("probes-bad-out");
    let out = out.to_str().unwrap();
    // two inputs writing one model
    fn base<'a>(inputs: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        let mut args = vec!["fit"];
        for i in inputs {
            args.extend(["--input", i]);
        }
        args.extend(extra);
        args
    }
    assert_one_line_error(&base(
        &[a, other_a.to_str().unwrap()],
        &["--basis", "sh", "--degree", "1", "--out", out],
    ));
    // a folder without inputs
    assert_one_line_error(&base(
        &[empty.to_str().unwrap()],
        &["--basis", "sh", "--degree", "1", "--out", out],
    ));
    // model selection takes one input
    assert_one_line_error(&base(
        &[folder.to_str().unwrap()],
        &["--max-rmse", "0.1", "--out", out],
    ));
    // --out names a file
    assert_one_line_error(&base(
        &[folder.to_str().unwrap()],
        &["--basis", "sh", "--degree", "1", "--out", a],
    ));
    // a broken input among good ones names the file
    let broken = tmp("probes-broken");
    std::fs::create_dir_all(&broken).unwrap();
    write_csv(&broken.join("good.csv"), 1.0);
    std::fs::write(broken.join("bad.exr"), b"not an image").unwrap();
    let run = sfr(&base(
        &[broken.to_str().unwrap()],
        &["--basis", "sh", "--degree", "1", "--out", out],
    ));
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("bad.exr"));
    assert_one_line_error(&base(
        &[broken.to_str().unwrap()],
        &["--basis", "sh", "--degree", "1", "--out", out],
    ));
    // too many coefficients for the samples: the fitter's error, with the file
    let run = sfr(&base(
        &[folder.to_str().unwrap()],
        &["--basis", "sh", "--degree", "40", "--out", out],
    ));
    assert!(String::from_utf8_lossy(&run.stderr).contains("rank deficient"));
}
