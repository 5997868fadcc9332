//! The `sfr basis` command end to end: JSON on stdout, one-line errors with a non-zero exit.

mod common;

use common::{assert_one_line_error, ok_json as json, sfr};

#[test]
fn basis_prints_index_and_values_in_documented_order() {
    let v = json(&sfr(&["basis", "sh", "--degree", "1", "--dir", "0,0,2"]));
    assert_eq!(v["basis"], "sh");
    assert_eq!(v["degree"], 1);
    assert_eq!(v["precision"], "f64");
    assert_eq!(
        v["index"],
        serde_json::json!([[0, 0], [1, -1], [1, 0], [1, 1]])
    );
    let values: Vec<f64> = v["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let y10 = (3.0 / (4.0 * std::f64::consts::PI)).sqrt(); // Y_1^0 at the pole; the input is normalized
    assert!(
        (values[2] - y10).abs() < 1e-15 && values[1] == 0.0 && values[3] == 0.0,
        "{values:?}"
    );
}

#[test]
fn every_family_answers_in_f32_and_f64() {
    for name in [
        "sh",
        "hsh",
        "hbasis",
        "zernike",
        "makhotkin",
        "makhotkin-orthogonal",
        "makhotkin-modified",
    ] {
        for precision in ["f32", "f64"] {
            let v = json(&sfr(&[
                "basis",
                name,
                "--degree",
                "3",
                "--dir",
                "0.3,-0.4,0.866",
                "--precision",
                precision,
            ]));
            assert_eq!(v["precision"], precision);
            assert_eq!(
                v["values"].as_array().unwrap().len(),
                v["index"].as_array().unwrap().len()
            );
        }
    }
    let v = json(&sfr(&["basis", "h6", "--dir", "0,0.6,0.8"]));
    assert_eq!(v["values"].as_array().unwrap().len(), 6);
    // beyond the generated degrees the runtime recurrence answers
    let v = json(&sfr(&["basis", "sh", "--degree", "40", "--dir", "1,1,1"]));
    assert_eq!(v["values"].as_array().unwrap().len(), 41 * 41);
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    let cases: [&[&str]; 10] = [
        &["basis", "legendre", "--degree", "2", "--dir", "0,0,1"],
        &["basis", "sh", "--degree", "5000", "--dir", "0,0,1"],
        &["basis", "h4", "--degree", "3", "--dir", "0,0,1"],
        &["basis", "sh", "--degree", "2", "--dir", "0,0"],
        &["basis", "sh", "--degree", "2", "--dir", "a,b,c"],
        &["basis", "sh", "--degree", "2", "--dir", "nan,0,1"],
        &["basis", "sh", "--degree", "2", "--dir", "0,0,0"],
        &["basis", "hsh", "--degree", "2", "--dir", "0,0,-1"],
        &["basis", "sh", "--degree", "-1", "--dir", "0,0,1"],
        &[
            "basis",
            "sh",
            "--degree",
            "2",
            "--dir",
            "0,0,1",
            "--precision",
            "f16",
        ],
    ];
    for args in cases {
        assert_one_line_error(args);
    }
}
