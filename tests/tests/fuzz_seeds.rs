//! The committed fuzz seeds (`fuzz/corpus/<target>/`) through their readers, in the normal test suite: the
//! crafted valid files parse, the hostile headers are refused with a typed error, and no input panics.

use sfr_core::image::{EquirectConvention, Projection};
use sfr_core::parse_direction;
use sfr_io::ReadLimits;
use sfr_io::image::{ImageFileError, ImageFormat};
use sfr_io::model::BasisModel;
use std::path::PathBuf;

fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target);
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let path = e.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&path).unwrap())
        })
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{target}");
    files
}

/// Seeds that must be refused: hostile headers, invalid content, inputs that once crashed a reader.
fn must_fail(name: &str) -> bool {
    ["huge_", "zero_", "crash-", "bad_"]
        .iter()
        .any(|p| name.starts_with(p))
}

#[test]
fn image_seeds() {
    let p = Projection::Equirect(EquirectConvention::radiance());
    for (target, format) in [
        ("decode_exr", ImageFormat::Exr),
        ("decode_hdr", ImageFormat::Hdr),
        ("decode_png", ImageFormat::Png),
    ] {
        for (name, bytes) in corpus(target) {
            let result = sfr_io::image::decode(&bytes, format, p, &ReadLimits::DEFAULT);
            println!(
                "{target}/{name}: {:?}",
                result
                    .as_ref()
                    .map(|i| (i.width(), i.height(), i.channels()))
            );
            if name.starts_with("huge_") {
                assert!(
                    matches!(
                        result,
                        Err(ImageFileError::TooLarge {
                            width: 100_000,
                            height: 100_000,
                            ..
                        })
                    ),
                    "{name}: {result:?}"
                );
            } else if !must_fail(&name) {
                let img = result.unwrap_or_else(|e| panic!("{target}/{name}: {e}"));
                assert!(img.data().iter().all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn text_seeds() {
    for (name, bytes) in corpus("csv") {
        let result = sfr_io::samples::read_csv(&bytes[..]);
        assert_eq!(result.is_err(), must_fail(&name), "csv/{name}: {result:?}");
    }
    for (name, bytes) in corpus("basis_model_json") {
        let result = BasisModel::from_json(&String::from_utf8_lossy(&bytes));
        assert_eq!(
            result.is_err(),
            must_fail(&name),
            "basis_model_json/{name}: {result:?}"
        );
    }
    for (name, bytes) in corpus("mixture_json") {
        let result = sfr_io::mixture::from_json(&String::from_utf8_lossy(&bytes));
        assert_eq!(
            result.is_err(),
            must_fail(&name),
            "mixture_json/{name}: {result:?}"
        );
    }
    for (name, bytes) in corpus("parse_direction") {
        // every outcome is fine; none may panic
        let _ = parse_direction(&String::from_utf8_lossy(&bytes));
        let _ = name;
    }
}
