//! The zonal kernels of `sfr_core::convolution` against mpmath (`scripts/render_reference.py`,
//! `tests/data/render_reference.json`).

use sfr_core::convolution::{ZonalKernel, clamped_cosine_eigenvalue};

fn reference() -> serde_json::Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/render_reference.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("tests/data/render_reference.json"))
        .expect("JSON")
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn vmf_eigenvalues_match_mpmath() {
    let data = reference();
    let sets = data["vmf"].as_array().expect("vmf");
    assert_eq!(sets.len(), 4);
    for set in sets {
        let kappa = set["kappa"].as_f64().unwrap();
        let want = floats(&set["eigenvalues"]);
        let k = ZonalKernel::vmf(kappa, (want.len() - 1) as u32).unwrap();
        for (l, &w) in want.iter().enumerate() {
            let got = k.eigenvalue(l as u32);
            // relative: the product of l ratios, each within a few ulps
            let tol = 1e-14 * (1.0 + l as f64) * w.abs();
            assert!(
                (got - w).abs() <= tol.max(1e-300),
                "κ = {kappa}, l = {l}: {got:e} vs {w:e} (rel {:e})",
                (got - w).abs() / w.abs()
            );
        }
    }
}

#[test]
fn clamped_cosine_eigenvalues_match_mpmath() {
    let want = floats(&reference()["clamped_cosine"]);
    let k = ZonalKernel::clamped_cosine((want.len() - 1) as u32);
    for (l, &w) in want.iter().enumerate() {
        let l = l as u32;
        for got in [k.eigenvalue(l), clamped_cosine_eigenvalue(l)] {
            assert!(
                (got - w).abs() <= 4e-16 * w.abs().max(1e-3),
                "l = {l}: {got:e} vs {w:e}"
            );
        }
    }
}
