//! What the image targets share: the limits they decode with, and the post-conditions of a decoded image.

use sfr_io::ReadLimits;
use sfr_core::image::{EquirectConvention, Projection};
use sfr_io::image::ImageFormat;

/// Small enough that every accepted input decodes in microseconds to milliseconds (and that a claim beyond it
/// must be refused before allocation: `scripts/fuzz.sh` runs with `-malloc_limit_mb`), large enough for the
/// crafted seeds and truncated real maps.
pub const LIMITS: ReadLimits = ReadLimits {
    max_pixels: 1 << 16,
    max_line_bytes: 1 << 10,
};

/// Decodes `data` as `format` and checks what [`sfr_io::image::decode`] promises on success: a size within the
/// limits, 1 or 3 channels, consistent lengths, finite values, and valid samples.
pub fn decode_image(data: &[u8], format: ImageFormat) {
    let projection = Projection::Equirect(EquirectConvention::radiance());
    let Ok(img) = sfr_io::image::decode(data, format, projection, &LIMITS) else {
        return;
    };
    let pixels = img.width * img.height;
    assert!(pixels > 0 && pixels as u64 <= LIMITS.max_pixels);
    assert!(
        img.channels == 1 || img.channels == 3,
        "{} channels",
        img.channels
    );
    assert_eq!(img.data.len(), pixels * img.channels);
    assert!(img.data.iter().all(|v| v.is_finite()));
    if format == ImageFormat::Png {
        assert!(img.data.iter().all(|v| (0.0..=1.0).contains(v)));
    }
    if pixels <= 4096 {
        let samples = img.try_to_samples().expect("a decoded image gives samples");
        assert_eq!(samples.len(), pixels);
    }
}
