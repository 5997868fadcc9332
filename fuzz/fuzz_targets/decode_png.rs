//! `sfr_io::image::decode` of arbitrary bytes as PNG: never a panic, an abort or an allocation beyond the limits;
//! on success the post-conditions of `sfr_fuzz::decode_image`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sfr_io::image::ImageFormat;

fuzz_target!(|data: &[u8]| sfr_fuzz::decode_image(data, ImageFormat::Png));
