//! Makes the embedded default scene from Poly Haven's `apartment.exr` (CC0):
//!
//! ```text
//! cargo run --release -p sfr-survey --example default_scene -- \
//!     ../shared/data/envmaps/polyhaven-512/apartment.exr crates/survey/data/apartment_256x128.hdr
//! ```
//!
//! The 512x256 map is downsampled by 2 (solid-angle-weighted block means, `sfr_survey::scene::downsample`)
//! and written as Radiance RGBE. A test (`tests/survey.rs`, `the_embedded_scene_is_reproducible`) redoes this
//! from the repository's copy of the map (`tests/data/real/envmaps/polyhaven-512/apartment.exr`) and compares.

use sfr_core::image::{EquirectConvention, Projection};
use sfr_core::tonemap::ToneMap;
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let [input, output] = args.as_slice() else {
        eprintln!("usage: default_scene INPUT.exr OUTPUT.hdr");
        return ExitCode::FAILURE;
    };
    let result = sfr_io::image::load(input, Projection::Equirect(EquirectConvention::blender()))
        .map_err(|e| e.to_string())
        .and_then(|image| sfr_survey::scene::downsample(&image, 2))
        .and_then(|small| {
            sfr_io::image::save(&small, output, &ToneMap { exposure: 1.0 })
                .map_err(|e| e.to_string())
                .map(|()| small)
        });
    match result {
        Ok(small) => {
            println!(
                "wrote {} ({}x{})",
                output.display(),
                small.width(),
                small.height()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
