//! Reading and writing [`EnvImage`]s: OpenEXR (`.exr`, with the `exr` crate, which decodes DWAB), Radiance
//! RGBE (`.hdr`, with the `image` crate) and PNG (`.png`, written as 8-bit sRGB through a [`ToneMap`], read as
//! sRGB display values decoded to linear ones, the tone mapping not inverted). Readers take [`ReadLimits`]
//! ([`load_with`], [`decode`] for bytes in memory): a header that claims more pixels than the limit is
//! refused before anything of its size is allocated.
//!
//! ```no_run
//! use sfr_core::image::{EquirectConvention, Projection};
//! use std::path::Path;
//! let env = sfr_io::image::load(Path::new("city.exr"), Projection::Equirect(EquirectConvention::blender()))?;
//! let samples = env.to_samples()?;
//! # Ok::<(), sfr_io::image::ImageFileError>(())
//! ```

use core::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use crate::ReadLimits;
use sfr_core::image::{EnvImage, EquirectConvention, ImageError, Projection};
use sfr_core::tonemap::ToneMap;

/// Why an image file could not be read or written. `Display` is one line.
#[derive(Debug)]
#[non_exhaustive]
pub enum ImageFileError {
    /// The file could not be opened, read or written.
    Io {
        /// The file (or the in-memory source).
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a valid image of its format (path and reason).
    Decode(String),
    /// The extension, or a feature of the file, is not supported.
    UnsupportedFormat(String),
    /// The number of channels cannot be written in this format (`what` names it).
    UnsupportedChannels {
        /// Channels of the image.
        channels: usize,
        /// What was attempted.
        what: &'static str,
    },
    /// The file's header claims more pixels than [`ReadLimits::max_pixels`] (or, counting every channel,
    /// more than `4 · max_pixels` samples); it was refused before anything of that size was allocated.
    TooLarge {
        /// Width claimed by the header.
        width: u64,
        /// Height claimed by the header.
        height: u64,
        /// Channels in the file.
        channels: u64,
        /// The limit.
        max_pixels: u64,
    },
    /// The decoded pixels are not a valid image (non-finite values, a non-square matcap, no pixel).
    Image(ImageError),
}

impl fmt::Display for ImageFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImageFileError::Io { path, source } => write!(f, "{path}: {source}"),
            ImageFileError::Decode(e) => write!(f, "cannot decode {e}"),
            ImageFileError::UnsupportedFormat(e) => write!(f, "unsupported format: {e}"),
            ImageFileError::UnsupportedChannels { channels, what } => {
                write!(f, "{channels} channels are not supported for {what}")
            }
            ImageFileError::TooLarge {
                width,
                height,
                channels,
                max_pixels,
            } => {
                write!(f, "the image claims {width}x{height} pixels")?;
                if *channels > 4 {
                    write!(f, " of {channels} channels")?;
                }
                write!(
                    f,
                    ", above the limit of {max_pixels} pixels of up to 4 channels (ReadLimits::max_pixels)"
                )
            }
            ImageFileError::Image(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ImageFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ImageFileError::Io { source, .. } => Some(source),
            ImageFileError::Image(e) => Some(e),
            _ => None,
        }
    }
}

impl From<ImageError> for ImageFileError {
    fn from(e: ImageError) -> Self {
        ImageFileError::Image(e)
    }
}

/// The file formats [`load`] and [`decode`] read.
///
/// ```
/// use sfr_io::image::ImageFormat;
/// use std::path::Path;
/// assert_eq!(ImageFormat::from_path(Path::new("sky.HDR")), Some(ImageFormat::Hdr));
/// assert_eq!(ImageFormat::from_extension("pic"), Some(ImageFormat::Hdr));
/// assert_eq!(ImageFormat::from_extension("jpg"), None);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ImageFormat {
    /// OpenEXR (`.exr`).
    Exr,
    /// Radiance RGBE (`.hdr`, `.pic`).
    Hdr,
    /// PNG (`.png`), 8 or 16 bits, sRGB.
    Png,
}

impl ImageFormat {
    /// The format of an extension (without the dot, case-insensitive).
    pub fn from_extension(extension: &str) -> Option<ImageFormat> {
        match extension.to_ascii_lowercase().as_str() {
            "exr" => Some(ImageFormat::Exr),
            "hdr" | "pic" => Some(ImageFormat::Hdr),
            "png" => Some(ImageFormat::Png),
            _ => None,
        }
    }

    /// The format of a path by its extension.
    pub fn from_path(path: &Path) -> Option<ImageFormat> {
        extension(path)
            .as_deref()
            .and_then(ImageFormat::from_extension)
    }

    /// `"OpenEXR"`, `"Radiance HDR"` or `"PNG"`.
    pub fn name(self) -> &'static str {
        match self {
            ImageFormat::Exr => "OpenEXR",
            ImageFormat::Hdr => "Radiance HDR",
            ImageFormat::Png => "PNG",
        }
    }
}

/// Reads an image by its extension (case-insensitive, [`ImageFormat::from_path`]) with the default
/// [`ReadLimits`] ([`load_with`]):
///
/// - `.exr` with the `exr` crate (any compression it decodes, DWAB included; the first valid layer at full
///   resolution): channels `R`, `G`, `B` in that order whatever their order in the file (a layer prefix such
///   as `diffuse.R` is accepted), `A` and others ignored; a file with `Y` and no `R,G,B`, or with a single
///   channel, gives 1 channel. f16, f32 and u32 samples are converted to f64.
/// - `.hdr` / `.pic` (Radiance RGBE) with the `image` crate: 3 channels.
/// - `.png` (8 or 16 bits, any colour type) with the `image` crate: grey (with or without alpha) gives 1
///   channel, colour 3 (alpha dropped); the stored values are taken as sRGB-encoded display values in
///   `[0, 1]` and decoded to linear ones by the sRGB transfer function (a PNG written by
///   [`save`] loads as its tone-mapped values: the tone mapping is not inverted).
///
/// Fails with a typed error, never a panic, on a missing or unreadable file, a corrupt file, another
/// extension, a subsampled or cropped (data window != display window) EXR, non-finite values, a
/// non-square image given [`Projection::Matcap`], and a header claiming more than the limits allow
/// ([`ImageFileError::TooLarge`]).
pub fn load(path: &Path, projection: Projection) -> Result<EnvImage, ImageFileError> {
    load_with(path, projection, &ReadLimits::default())
}

/// [`load`] with explicit limits: the header's size is checked against
/// [`ReadLimits::max_pixels`] before anything proportional to it is allocated.
pub fn load_with(
    path: &Path,
    projection: Projection,
    limits: &ReadLimits,
) -> Result<EnvImage, ImageFileError> {
    let format = ImageFormat::from_path(path).ok_or_else(|| {
        ImageFileError::UnsupportedFormat(format!(
            "{}: expected .exr, .hdr or .png",
            path.display()
        ))
    })?;
    let file = File::open(path).map_err(|e| io_error(path.display(), e))?;
    let source = path.display().to_string();
    let (width, height, channels, data) =
        read_image(BufReader::new(file), format, &source, limits)?;
    Ok(EnvImage::new(width, height, channels, data, projection)?)
}

/// Decodes an image held in memory, with the same rules and errors as [`load_with`] (messages
/// name the format instead of a path).
///
/// ```
/// use sfr_core::image::{EquirectConvention, Projection};
/// use sfr_io::ReadLimits;
/// use sfr_io::image::{ImageFileError, ImageFormat, decode};
/// let p = Projection::Equirect(EquirectConvention::radiance());
/// // a Radiance header claiming 100000 x 100000 pixels, without data: refused before decoding
/// let hostile = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 100000\n";
/// let e = decode(hostile, ImageFormat::Hdr, p, &ReadLimits::default()).unwrap_err();
/// assert!(matches!(e, ImageFileError::TooLarge { width: 100000, height: 100000, .. }));
/// assert!(decode(b"not an image", ImageFormat::Exr, p, &ReadLimits::default()).is_err());
/// ```
pub fn decode(
    bytes: &[u8],
    format: ImageFormat,
    projection: Projection,
    limits: &ReadLimits,
) -> Result<EnvImage, ImageFileError> {
    let source = format!("in-memory {}", format.name());
    let (width, height, channels, data) = read_image(Cursor::new(bytes), format, &source, limits)?;
    Ok(EnvImage::new(width, height, channels, data, projection)?)
}

/// The projection to assume for a file when the user names none: `.exr` -> [`EquirectConvention::blender`]
/// (the EXR environments of the shared data come from Blender), anything else (`.hdr`) ->
/// [`EquirectConvention::radiance`]. A matcap is never assumed: ask for [`Projection::Matcap`].
///
/// ```
/// use sfr_core::image::{EquirectConvention, Projection};
/// use std::path::Path;
/// assert_eq!(
///     sfr_io::image::default_projection(Path::new("city.EXR")),
///     Projection::Equirect(EquirectConvention::blender())
/// );
/// ```
pub fn default_projection(path: &Path) -> Projection {
    match extension(path).as_deref() {
        Some("exr") => Projection::Equirect(EquirectConvention::blender()),
        _ => Projection::Equirect(EquirectConvention::radiance()),
    }
}

/// Writes the image by the extension of `path` (case-insensitive):
///
/// - `.exr`: f32, ZIP (16 scan lines per block) compression, channels `R,G,B` (3 channels) or `Y` (1);
/// - `.hdr`: Radiance RGBE (run-length encoded for widths 8..=32768); 3 channels, or 1 written as grey
///   (it loads back as 3 equal channels). RGBE has no sign and an 8-bit mantissa per channel (relative
///   error below 1/128 of the pixel's largest channel, by truncation): negative values, NaN and values
///   below `2^-126` are written as 0, values from `2^127` on (infinities too) as `1.7e38`;
/// - `.png`: 8-bit sRGB after `tonemap` ([`ToneMap::srgb8`] per channel); 3 channels (RGB) or 1 (grey).
///
/// `tonemap` is used for PNG only.
pub fn save(image: &EnvImage, path: &Path, tonemap: &ToneMap) -> Result<(), ImageFileError> {
    if image.width() == 0 || image.height() == 0 {
        return Err(ImageError::Empty.into());
    }
    let expected = image.width() * image.height() * image.channels();
    if image.data().len() != expected {
        return Err(ImageFileError::Image(ImageError::LengthMismatch {
            expected,
            got: image.data().len(),
        }));
    }
    match extension(path).as_deref() {
        Some("exr") => write_exr(image, path),
        Some("hdr" | "pic") => write_hdr(image, path),
        Some("png") => write_png(image, path, tonemap),
        _ => Err(ImageFileError::UnsupportedFormat(format!(
            "{}: expected .exr, .hdr or .png",
            path.display()
        ))),
    }
}

/// One channel as f32, row-major.
fn channel_f32(image: &EnvImage, k: usize) -> Vec<f32> {
    image
        .data()
        .chunks_exact(image.channels())
        .map(|p| p[k] as f32)
        .collect()
}

fn write_exr(image: &EnvImage, path: &Path) -> Result<(), ImageFileError> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes,
        WritableImage,
    };
    let names: &[&str] = match image.channels() {
        1 => &["Y"],
        3 => &["R", "G", "B"],
        channels => {
            return Err(ImageFileError::UnsupportedChannels {
                channels,
                what: "EXR output (1 or 3)",
            });
        }
    };
    let list = names
        .iter()
        .enumerate()
        .map(|(k, name)| AnyChannel::new(*name, FlatSamples::F32(channel_f32(image, k))))
        .collect();
    let layer = Layer::new(
        (image.width(), image.height()),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    Image::from_layer(layer)
        .write()
        .to_file(path)
        .map_err(|e| exr_error(path.display(), e))
}

fn write_hdr(image: &EnvImage, path: &Path) -> Result<(), ImageFileError> {
    let c = image.channels();
    if c != 1 && c != 3 {
        return Err(ImageFileError::UnsupportedChannels {
            channels: c,
            what: "Radiance HDR output (1 or 3)",
        });
    }
    // RGBE has no sign, and exponents outside -126..=127 would wrap in the encoder: NaN and values below
    // 2^-126 become 0, values from 2^127 on (and infinities) the largest RGBE value below 2^127
    const RGBE_MAX: f32 = 1.7e38;
    let clean = |v: f64| {
        let v = v as f32;
        if v >= f32::MIN_POSITIVE {
            v.min(RGBE_MAX)
        } else {
            0.0
        }
    };
    let pixels: Vec<::image::Rgb<f32>> = image
        .data()
        .chunks_exact(c)
        .map(|p| {
            let rgb = if c == 1 {
                [p[0]; 3]
            } else {
                [p[0], p[1], p[2]]
            };
            let rgb = rgb.map(clean);
            let m = rgb[0].max(rgb[1]).max(rgb[2]);
            // a pixel whose largest channel is tiny is black (its exponent would not fit in RGBE)
            ::image::Rgb(if m < f32::MIN_POSITIVE * 4.0 {
                [0.0; 3]
            } else {
                rgb
            })
        })
        .collect();
    let file = File::create(path).map_err(|e| io_error(path.display(), e))?;
    let mut writer = BufWriter::new(file);
    ::image::codecs::hdr::HdrEncoder::new(&mut writer)
        .encode(&pixels, image.width(), image.height())
        .map_err(|e| image_error(path.display(), e))?;
    std::io::Write::flush(&mut writer).map_err(|e| io_error(path.display(), e))
}

fn write_png(image: &EnvImage, path: &Path, tonemap: &ToneMap) -> Result<(), ImageFileError> {
    use ::image::ImageEncoder;
    let color = match image.channels() {
        1 => ::image::ExtendedColorType::L8,
        3 => ::image::ExtendedColorType::Rgb8,
        channels => {
            return Err(ImageFileError::UnsupportedChannels {
                channels,
                what: "PNG output (1 or 3)",
            });
        }
    };
    let (w, h) = match (u32::try_from(image.width()), u32::try_from(image.height())) {
        (Ok(w), Ok(h)) => (w, h),
        _ => {
            return Err(ImageFileError::UnsupportedFormat(
                "image too large for PNG".into(),
            ));
        }
    };
    let bytes: Vec<u8> = image.data().iter().map(|&v| tonemap.srgb8(v)).collect();
    let file = File::create(path).map_err(|e| io_error(path.display(), e))?;
    let mut writer = BufWriter::new(file);
    ::image::codecs::png::PngEncoder::new(&mut writer)
        .write_image(&bytes, w, h, color)
        .map_err(|e| image_error(path.display(), e))?;
    std::io::Write::flush(&mut writer).map_err(|e| io_error(path.display(), e))
}
/// Lower-case extension of a path.
fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

fn io_error(source: impl fmt::Display, e: std::io::Error) -> ImageFileError {
    ImageFileError::Io {
        path: source.to_string(),
        source: e,
    }
}

fn exr_error(source: impl fmt::Display, e: exr::error::Error) -> ImageFileError {
    match e {
        exr::error::Error::Io(e) if e.kind() != std::io::ErrorKind::UnexpectedEof => {
            io_error(source, e)
        }
        exr::error::Error::NotSupported(m) => {
            ImageFileError::UnsupportedFormat(format!("{source}: {m}"))
        }
        e => ImageFileError::Decode(format!("{source} as OpenEXR: {e}")),
    }
}

fn image_error(source: impl fmt::Display, e: ::image::ImageError) -> ImageFileError {
    match e {
        ::image::ImageError::IoError(e) if e.kind() != std::io::ErrorKind::UnexpectedEof => {
            io_error(source, e)
        }
        ::image::ImageError::Unsupported(m) => {
            ImageFileError::UnsupportedFormat(format!("{source}: {m}"))
        }
        e => ImageFileError::Decode(format!("{source}: {e}")),
    }
}

/// Width, height, channels and row-major values.
type Decoded = (usize, usize, usize, Vec<f64>);

/// Decodes `reader` as `format`; `source` names it in messages.
fn read_image<R: BufRead + Seek>(
    reader: R,
    format: ImageFormat,
    source: &str,
    limits: &ReadLimits,
) -> Result<Decoded, ImageFileError> {
    match format {
        ImageFormat::Exr => read_exr(reader, source, limits),
        ImageFormat::Hdr => read_hdr(reader, source, limits),
        ImageFormat::Png => read_png(reader, source, limits),
    }
}

/// The size a header claims against the limits: `width × height <= max_pixels`, and at most
/// `4 · max_pixels` samples over all `channels`.
fn check_size(
    width: u64,
    height: u64,
    channels: u64,
    limits: &ReadLimits,
) -> Result<(), ImageFileError> {
    let pixels = u128::from(width) * u128::from(height);
    let max = u128::from(limits.max_pixels);
    if pixels > max || pixels * u128::from(channels) > 4 * max {
        return Err(ImageFileError::TooLarge {
            width,
            height,
            channels,
            max_pixels: limits.max_pixels,
        });
    }
    Ok(())
}

fn read_exr<R: BufRead + Seek>(
    mut reader: R,
    source: &str,
    limits: &ReadLimits,
) -> Result<Decoded, ImageFileError> {
    use exr::prelude::{FlatSamples, ReadChannels, ReadLayers};
    // the headers first: every layer's claimed size against the limits, before any pixel is allocated
    let meta = exr::meta::MetaData::read_from_buffered(&mut reader, false)
        .map_err(|e| exr_error(source, e))?;
    for header in meta.headers.iter() {
        check_size(
            header.layer_size.0 as u64,
            header.layer_size.1 as u64,
            header.channels.list.len() as u64,
            limits,
        )?;
    }
    reader
        .seek(SeekFrom::Start(0))
        .map_err(|e| io_error(source, e))?;
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(reader)
        .map_err(|e| exr_error(source, e))?;
    let layer = &image.layer_data;
    let (width, height) = (layer.size.0, layer.size.1);
    let display = image.attributes.display_window;
    if display.size.0 != width
        || display.size.1 != height
        || display.position.0 != layer.attributes.layer_position.0
        || display.position.1 != layer.attributes.layer_position.1
    {
        return Err(ImageFileError::UnsupportedFormat(format!(
            "{source}: the data window ({width}x{height}) differs from the display window ({}x{})",
            display.size.0, display.size.1
        )));
    }
    let list = &layer.channel_data.list;
    let base = |name: &str| name.rsplit('.').next().unwrap_or(name).to_owned();
    let find = |want: &str| list.iter().position(|c| base(&c.name.to_string()) == want);
    let picked: Vec<usize> = match (find("R"), find("G"), find("B"), find("Y")) {
        (Some(r), Some(g), Some(b), _) => vec![r, g, b],
        (_, _, _, Some(y)) => vec![y],
        _ if list.len() == 1 => vec![0],
        _ => {
            let names: Vec<String> = list
                .iter()
                .map(|c| sfr_core::text::shorten(&c.name.to_string()))
                .take(8)
                .collect();
            return Err(ImageFileError::UnsupportedFormat(format!(
                "{source}: no R,G,B or Y channels (found {}{})",
                names.join(","),
                if list.len() > 8 { ",…" } else { "" }
            )));
        }
    };
    let n = width * height;
    if n == 0 {
        return Err(ImageError::Empty.into());
    }
    let channels = picked.len();
    let mut data = vec![0.0; n * channels];
    for (k, &index) in picked.iter().enumerate() {
        let channel = &list[index];
        if channel.sampling.0 != 1 || channel.sampling.1 != 1 || channel.sample_data.len() != n {
            return Err(ImageFileError::UnsupportedFormat(format!(
                "{source}: channel {} is subsampled",
                sfr_core::text::shorten(&channel.name.to_string())
            )));
        }
        let out = data.iter_mut().skip(k).step_by(channels);
        match &channel.sample_data {
            FlatSamples::F16(v) => out.zip(v).for_each(|(o, s)| *o = f64::from(s.to_f32())),
            FlatSamples::F32(v) => out.zip(v).for_each(|(o, s)| *o = f64::from(*s)),
            FlatSamples::U32(v) => out.zip(v).for_each(|(o, s)| *o = f64::from(*s)),
        }
    }
    Ok((width, height, channels, data))
}

fn read_hdr<R: BufRead + Seek>(
    reader: R,
    source: &str,
    limits: &ReadLimits,
) -> Result<Decoded, ImageFileError> {
    use ::image::ImageDecoder;
    // `new` reads the header only: its size is checked before the pixels are allocated
    let decoder =
        ::image::codecs::hdr::HdrDecoder::new(reader).map_err(|e| image_error(source, e))?;
    let (w, h) = decoder.dimensions();
    check_size(u64::from(w), u64::from(h), 3, limits)?;
    let image = ::image::DynamicImage::from_decoder(decoder).map_err(|e| image_error(source, e))?;
    let rgb = image.into_rgb32f();
    let (width, height) = (rgb.width() as usize, rgb.height() as usize);
    if width == 0 || height == 0 {
        return Err(ImageError::Empty.into());
    }
    let data = rgb.into_raw().into_iter().map(f64::from).collect();
    Ok((width, height, 3, data))
}

/// The sRGB transfer function's inverse: an encoded value in `[0, 1]` to a linear one.
fn srgb_to_linear(c: f32) -> f64 {
    let c = f64::from(c);
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Refuses a PNG with a `PLTE` chunk that is empty, longer than 256 entries or not a whole number of RGB
/// entries (the PNG specification forbids them): png 0.18 panics on such a palette when it expands it (an
/// out-of-range slice in `create_rgba_palette`, found by the `decode_png` fuzz target). Walks the chunk
/// headers only, seeking over the data; leaves the reader at the start.
fn check_png_palette<R: Read + Seek>(reader: &mut R, source: &str) -> Result<(), ImageFileError> {
    let mut signature = [0u8; 8];
    if reader.read_exact(&mut signature).is_ok() {
        let mut head = [0u8; 8];
        while reader.read_exact(&mut head).is_ok() {
            let len = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
            let kind = &head[4..8];
            if kind == b"PLTE" && (len == 0 || len % 3 != 0 || len > 768) {
                return Err(ImageFileError::Decode(format!(
                    "{source}: the PLTE chunk has {len} bytes, not 3 to 768 in whole RGB entries"
                )));
            }
            if kind == b"IEND" {
                break;
            }
            // the data and the CRC
            reader
                .seek(SeekFrom::Current(i64::from(len) + 4))
                .map_err(|e| io_error(source, e))?;
        }
    }
    reader
        .seek(SeekFrom::Start(0))
        .map_err(|e| io_error(source, e))?;
    Ok(())
}

fn read_png<R: BufRead + Seek>(
    reader: R,
    source: &str,
    limits: &ReadLimits,
) -> Result<Decoded, ImageFileError> {
    use ::image::ImageDecoder;
    // the decoder's own allocation bound: the decoded pixels (at most 8 bytes each, RGBA16) and its buffers
    let mut image_limits = ::image::Limits::default();
    image_limits.max_alloc = Some(limits.max_pixels.saturating_mul(16).max(1 << 26));
    let mut reader = reader;
    check_png_palette(&mut reader, source)?;
    // `with_limits` reads the header only: its size is checked before the pixels are allocated
    let decoder = ::image::codecs::png::PngDecoder::with_limits(reader, image_limits)
        .map_err(|e| image_error(source, e))?;
    let (w, h) = decoder.dimensions();
    let channels = u64::from(decoder.color_type().channel_count());
    check_size(u64::from(w), u64::from(h), channels, limits)?;
    let image = ::image::DynamicImage::from_decoder(decoder).map_err(|e| image_error(source, e))?;
    let (width, height) = (image.width() as usize, image.height() as usize);
    if width == 0 || height == 0 {
        return Err(ImageError::Empty.into());
    }
    Ok(if image.color().has_color() {
        let raw = image.into_rgb32f().into_raw();
        (
            width,
            height,
            3,
            raw.into_iter().map(srgb_to_linear).collect(),
        )
    } else {
        let raw = image.to_luma32f().into_raw();
        (
            width,
            height,
            1,
            raw.into_iter().map(srgb_to_linear).collect(),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::TAU;
    use std::path::PathBuf;

    /// The real maps copied into the repository (`tests/data/real/`, provenance and licences in its README).
    fn data_dir() -> PathBuf {
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/real"
        ))
    }

    fn temp_path(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("sfr-image-test-{}-{name}", std::process::id()))
    }

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
        let n = (dot(a, a) * dot(b, b)).sqrt();
        (dot(a, b) / n).clamp(-1.0, 1.0).acos()
    }

    fn test_image(projection: Projection, w: usize, h: usize) -> EnvImage {
        let mut data = Vec::with_capacity(w * h * 3);
        for row in 0..h {
            for col in 0..w {
                let t = (row * w + col) as f64;
                data.extend([
                    0.01 + (t * 0.37).sin().abs() * 50.0,
                    1e-3 * (1.0 + t),
                    (col as f64 + 1.0) / (row as f64 + 1.0),
                ]);
            }
        }
        EnvImage::new(w, h, 3, data, projection).unwrap()
    }

    #[test]
    fn exr_round_trip() {
        let img = test_image(Projection::Equirect(EquirectConvention::blender()), 37, 19);
        let path = temp_path("round.exr");
        save(&img, &path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = load(&path, img.projection()).unwrap();
        assert_eq!((back.width(), back.height(), back.channels()), (37, 19, 3));
        for (a, b) in img.data().iter().zip(back.data()) {
            assert_eq!(*b, f64::from(*a as f32));
        }
        // one channel: Y
        let grey = img.render(1, |d, out| out[0] = d[2] + 2.0);
        save(&grey, &path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = load(&path, img.projection()).unwrap();
        assert_eq!(back.channels(), 1);
        assert!(
            back.data()
                .iter()
                .zip(grey.data())
                .all(|(a, b)| (a - b).abs() < 1e-6)
        );
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn hdr_round_trip() {
        let img = test_image(Projection::Equirect(EquirectConvention::radiance()), 40, 20);
        let path = temp_path("round.HDR");
        save(&img, &path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = load(&path, img.projection()).unwrap();
        assert_eq!((back.width(), back.height(), back.channels()), (40, 20, 3));
        for (a, b) in img.data().chunks(3).zip(back.data().chunks(3)) {
            let m = a.iter().copied().fold(0.0, f64::max);
            for (x, y) in a.iter().zip(b) {
                // RGBE: 8-bit mantissa shared with the pixel's largest channel, truncated
                assert!((x - y).abs() <= m / 128.0 + 1e-30, "{a:?} {b:?}");
            }
        }
        // negative and tiny values become 0; a 1-channel image is written grey
        let grey = EnvImage::new(
            8,
            2,
            1,
            vec![
                -1.0, 1e-40, 0.5, 2.0, 0.0, 1.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0,
                12.0,
            ],
            img.projection(),
        )
        .unwrap();
        save(&grey, &path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = load(&path, img.projection()).unwrap();
        assert_eq!(back.channels(), 3);
        assert_eq!(
            &back.data()[..9],
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5]
        );
        // values beyond RGBE's range are capped, not wrapped
        let mut huge = grey.clone();
        huge.data_mut().copy_from_slice(&[
            1e39,
            3e38,
            f64::INFINITY,
            1.0,
            2.0,
            3.0,
            4.0,
            5.0,
            6.0,
            7.0,
            8.0,
            9.0,
            10.0,
            11.0,
            12.0,
            13.0,
        ]);
        save(&huge, &path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = load(&path, img.projection()).unwrap();
        for k in 0..3 {
            assert!(back.data()[3 * k] > 1.6e38, "{:?}", &back.data()[..9]);
        }
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn png_output() {
        let img = test_image(Projection::Matcap, 16, 16);
        let path = temp_path("out.png");
        save(&img, &path, &ToneMap { exposure: 0.5 }).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // and reads back as its sRGB values decoded to linear (the tone mapping is not inverted)
        let tone = ToneMap { exposure: 0.5 };
        let back = load(&path, Projection::Matcap).unwrap();
        assert_eq!((back.width(), back.height(), back.channels()), (16, 16, 3));
        for (v, b) in img.data().iter().zip(back.data()) {
            let want = srgb_to_linear(f32::from(tone.srgb8(*v)) / 255.0);
            assert!((b - want).abs() < 1e-6, "{v} {b} {want}");
        }
        let bytes = std::fs::read(&path).unwrap();
        let decoded = decode(
            &bytes,
            ImageFormat::Png,
            Projection::Matcap,
            &ReadLimits::DEFAULT,
        )
        .unwrap();
        assert_eq!(decoded, back);
        std::fs::remove_file(&path).unwrap();
        // grey
        let grey = img.render(1, |d, out| out[0] = d[2]);
        save(&grey, &path, &tone).unwrap();
        let back = load(&path, Projection::Matcap).unwrap();
        assert_eq!(back.channels(), 1);
        assert!(back.data().iter().all(|v| (0.0..=1.0).contains(v)));
        std::fs::remove_file(&path).unwrap();
        let four = EnvImage::new(2, 2, 4, vec![0.0; 16], Projection::Matcap).unwrap();
        for ext in ["png", "exr", "hdr"] {
            assert!(matches!(
                save(
                    &four,
                    &temp_path(&format!("four.{ext}")),
                    &ToneMap { exposure: 1.0 }
                ),
                Err(ImageFileError::UnsupportedChannels { channels: 4, .. })
            ));
        }
        assert!(matches!(
            save(&img, &temp_path("x.jpg"), &ToneMap { exposure: 1.0 }),
            Err(ImageFileError::UnsupportedFormat(_))
        ));
        assert!(matches!(
            save(
                &img,
                Path::new("/nonexistent-dir/x.exr"),
                &ToneMap { exposure: 1.0 }
            ),
            Err(ImageFileError::Io { .. })
        ));
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let p = Projection::Equirect(EquirectConvention::radiance());
        for ext in ["exr", "hdr"] {
            let missing = temp_path(&format!("missing.{ext}"));
            let e = load(&missing, p).unwrap_err();
            assert!(matches!(e, ImageFileError::Io { .. }), "{e:?}");
            println!("{e}");
            let garbage = temp_path(&format!("garbage.{ext}"));
            std::fs::write(&garbage, b"\x76\x2f\x31\x01garbage bytes\n\x00\xff").unwrap();
            let e = load(&garbage, p).unwrap_err();
            assert!(
                matches!(
                    e,
                    ImageFileError::Decode(_) | ImageFileError::UnsupportedFormat(_)
                ),
                "{e:?}"
            );
            println!("{e}");
            std::fs::write(&garbage, b"").unwrap();
            let e = load(&garbage, p).unwrap_err();
            println!("{e}");
            std::fs::remove_file(&garbage).unwrap();
        }
        // truncated real files
        for (rel, ext) in [
            ("envmaps/blender/city.exr", "exr"),
            ("skies/radiance/sky_equirect.hdr", "hdr"),
        ] {
            let bytes = std::fs::read(data_dir().join(rel)).unwrap();
            let cut = temp_path(&format!("cut.{ext}"));
            for len in [bytes.len() / 2, 400, 60] {
                std::fs::write(&cut, &bytes[..len]).unwrap();
                let e = load(&cut, p).unwrap_err();
                println!("{rel} cut to {len} bytes: {e}");
                assert!(
                    !matches!(e, ImageFileError::Image(ImageError::Empty)),
                    "{e:?}"
                );
            }
            std::fs::remove_file(&cut).unwrap();
        }
        let e = load(Path::new("image.jpg"), p).unwrap_err();
        assert!(matches!(e, ImageFileError::UnsupportedFormat(_)));
        let e = load(Path::new("no_extension"), p).unwrap_err();
        assert!(matches!(e, ImageFileError::UnsupportedFormat(_)));
        // a non-square matcap
        let e = load(
            &data_dir().join("envmaps/blender/city.exr"),
            Projection::Matcap,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            ImageFileError::Image(ImageError::NotSquareMatcap {
                width: 1024,
                height: 512
            })
        ));
        assert!(!e.to_string().contains('\n'));
    }

    fn stats(img: &EnvImage) -> (f64, f64, usize, usize) {
        let (mut lo, mut hi, mut at) = (f64::INFINITY, f64::NEG_INFINITY, 0);
        for (k, p) in img.data().chunks(img.channels()).enumerate() {
            let l = sfr_core::tonemap::luminance(p);
            lo = lo.min(p.iter().copied().fold(f64::INFINITY, f64::min));
            if l > hi {
                hi = l;
                at = k;
            }
        }
        (lo, hi, at % img.width(), at / img.width())
    }

    #[test]
    fn real_blender_envmaps() {
        let dir = data_dir().join("envmaps/blender");
        // two of the six Blender environments, the ones copied into the repository: an outdoor map with a sun
        // (asserted below) and a soft indoor one; the other four are the same format and decoder path
        for name in ["city", "studio"] {
            let path = dir.join(format!("{name}.exr"));
            let img = load(&path, default_projection(&path)).unwrap();
            assert_eq!((img.width(), img.height(), img.channels()), (1024, 512, 3));
            assert!(img.data().iter().all(|v| v.is_finite()));
            let (lo, hi, col, row) = stats(&img);
            let d = img.direction(col, row).unwrap();
            let elevation = d[2].asin().to_degrees();
            let azimuth = d[1].atan2(d[0]).to_degrees();
            println!(
                "{name}.exr: min {lo:.4}, max luminance {hi:.4e} at (col {col}, row {row}) -> \
                 direction [{:.4}, {:.4}, {:.4}], elevation {elevation:.2} deg, azimuth {azimuth:.2} deg",
                d[0], d[1], d[2]
            );
            if name == "city" {
                // the sun: far brighter than the sky, above the horizon
                assert!(hi > 1e3 && d[2] > 0.0, "{hi} {d:?}");
            }
        }
    }

    #[test]
    fn real_polyhaven_envmap() {
        let path = data_dir().join("envmaps/polyhaven-512/sky.exr");
        let img = load(&path, default_projection(&path)).unwrap();
        assert_eq!((img.width(), img.height(), img.channels()), (512, 256, 3));
        let (lo, hi, col, row) = stats(&img);
        println!("polyhaven sky.exr (half): min {lo:.1}, max luminance {hi:.1} at ({col}, {row})");
    }

    #[test]
    fn real_matcaps() {
        let dir = data_dir().join("matcaps/blender");
        // three of Blender's 18 matcaps, the ones copied into the repository (same format, 512x512 DWAB half):
        // a plain shaded one, a metal and the normal-encoding one
        let names = ["basic_1.exr", "metal_lead.exr", "check_normal+y.exr"].map(|n| dir.join(n));
        for path in names {
            let img = load(&path, Projection::Matcap).unwrap();
            assert_eq!((img.width(), img.height(), img.channels()), (512, 512, 3));
            assert!(img.data().iter().all(|v| v.is_finite()));
            let s = img.to_samples().unwrap();
            let total: f64 = s.weights().iter().sum();
            assert!((total - TAU).abs() < 1e-10);
            // what is outside the disk in the file (the corners)
            let corner = &img.data()[..3];
            let (lo, hi, col, row) = stats(&img);
            println!(
                "{}: min {lo:.4}, max luminance {hi:.4} at ({col}, {row}), corner pixel {corner:?}, {} samples",
                path.file_name().unwrap().to_string_lossy(),
                s.len()
            );
        }
    }

    #[test]
    fn matcap_orientation_from_normal_matcap() {
        // `check_normal+y.exr` shows the view-space normal as colour, sRGB-encoded `(n + 1) / 2` stored linear:
        // decoding it must give back the direction of each pixel (x right, y up, z toward the viewer)
        let path = data_dir().join("matcaps/blender/check_normal+y.exr");
        let img = load(&path, Projection::Matcap).unwrap();
        let srgb = |c: f64| {
            if c <= 0.003_130_8 {
                12.92 * c
            } else {
                1.055 * c.powf(1.0 / 2.4) - 0.055
            }
        };
        let mut errors = Vec::new();
        for (col, row) in img.sample_pixels() {
            let d = img.direction(col, row).unwrap();
            if d[2] < 0.5 {
                continue; // the rim is soft in this matcap
            }
            let k = (row * img.width() + col) * 3;
            let n = [0, 1, 2].map(|c| 2.0 * srgb(img.data()[k + c]) - 1.0);
            errors.push(angle(n, d).to_degrees());
        }
        errors.sort_by(f64::total_cmp);
        let (median, p99) = (errors[errors.len() / 2], errors[errors.len() * 99 / 100]);
        println!(
            "check_normal+y.exr: decoded normal vs pixel direction, median {median:.3} deg, 99% {p99:.3} deg, \
             max {:.3} deg over {} pixels",
            errors[errors.len() - 1],
            errors.len()
        );
        assert!(
            median < 1.0 && errors[errors.len() - 1] < 3.0,
            "{median} {p99}"
        );
    }

    /// The sun direction stated by a Radiance scene file: the `solar source sun` line's 3 direction values.
    fn rad_sun(path: &Path) -> [f64; 3] {
        let text = std::fs::read_to_string(path).unwrap();
        let after = text.split("source sun").nth(1).unwrap();
        let line = after
            .lines()
            .find(|l| l.trim_start().starts_with('4'))
            .unwrap();
        let v: Vec<f64> = line
            .split_whitespace()
            .skip(1)
            .map(|t| t.parse().unwrap())
            .collect();
        [v[0], v[1], v[2]]
    }

    #[test]
    fn radiance_sun_matches_rad_file() {
        let dir = data_dir().join("skies/radiance");
        // the flat and the run-length encoded file of the same scene, the two copied into the repository
        // (`perez_equirect.hdr` is a second sky model in the flat layout of `sky_equirect.hdr`)
        for (hdr, rad) in [
            ("sky_equirect.hdr", "sky.rad"),
            ("sky_small_rle.hdr", "sky.rad"),
        ] {
            let path = dir.join(hdr);
            let img = load(&path, default_projection(&path)).unwrap();
            assert!(img.data().iter().all(|v| v.is_finite()));
            let (lo, hi, col, row) = stats(&img);
            let d = img.direction(col, row).unwrap();
            let sun = rad_sun(&dir.join(rad));
            let err = angle(d, sun).to_degrees();
            let pixel = 360.0 / img.width() as f64;
            println!(
                "{hdr} ({}x{}): min {lo:.4}, max luminance {hi:.4e} at (col {col}, row {row}) -> \
                 [{:.4}, {:.4}, {:.4}]; {rad} sun [{:.4}, {:.4}, {:.4}]; {err:.3} deg apart (pixel {pixel:.3} deg)",
                img.width(),
                img.height(),
                d[0],
                d[1],
                d[2],
                sun[0],
                sun[1],
                sun[2]
            );
            assert!(err < 1.5 * pixel, "{hdr}: {err} deg");
            // and under Blender's convention it would not be there
            let other = EnvImage::new(
                img.width(),
                img.height(),
                img.channels(),
                img.data().to_vec(),
                Projection::Equirect(EquirectConvention::blender()),
            )
            .unwrap();
            assert!(angle(other.direction(col, row).unwrap(), sun).to_degrees() > 5.0 * pixel);
        }
    }

    /// An uncompressed scanline OpenEXR header with one float channel `Y` claiming `width x height` pixels,
    /// without offset table or data (`fuzz/corpus/decode_exr/huge_header.exr` is this at 100000 x 100000).
    pub(crate) fn exr_header(width: i32, height: i32) -> Vec<u8> {
        fn attribute(out: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
            out.extend_from_slice(name.as_bytes());
            out.push(0);
            out.extend_from_slice(kind.as_bytes());
            out.push(0);
            out.extend_from_slice(&(value.len() as i32).to_le_bytes());
            out.extend_from_slice(value);
        }
        let mut bytes = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
        // channel Y: FLOAT, linear 0, reserved, sampling 1 x 1; then the list's terminator
        let mut channels = b"Y\0".to_vec();
        channels.extend_from_slice(&2i32.to_le_bytes());
        channels.extend_from_slice(&[0, 0, 0, 0]);
        channels.extend_from_slice(&1i32.to_le_bytes());
        channels.extend_from_slice(&1i32.to_le_bytes());
        channels.push(0);
        attribute(&mut bytes, "channels", "chlist", &channels);
        attribute(&mut bytes, "compression", "compression", &[0]);
        let mut window = Vec::new();
        for v in [0, 0, width - 1, height - 1] {
            window.extend_from_slice(&i32::to_le_bytes(v));
        }
        attribute(&mut bytes, "dataWindow", "box2i", &window);
        attribute(&mut bytes, "displayWindow", "box2i", &window);
        attribute(&mut bytes, "lineOrder", "lineOrder", &[0]);
        attribute(&mut bytes, "pixelAspectRatio", "float", &1f32.to_le_bytes());
        attribute(&mut bytes, "screenWindowCenter", "v2f", &[0; 8]);
        attribute(
            &mut bytes,
            "screenWindowWidth",
            "float",
            &1f32.to_le_bytes(),
        );
        bytes.push(0);
        bytes
    }

    #[test]
    fn hostile_headers_are_refused_before_allocation() {
        let p = Projection::Equirect(EquirectConvention::radiance());
        let limits = ReadLimits::DEFAULT;
        // 100000 x 100000 claimed, no data: a typed error naming the size, not an abort
        let exr = exr_header(100_000, 100_000);
        let hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 100000\n";
        assert_eq!(hdr.len(), 55);
        for (bytes, format, channels) in [
            (&exr[..], ImageFormat::Exr, 1),
            (&hdr[..], ImageFormat::Hdr, 3),
        ] {
            let e = decode(bytes, format, p, &limits).unwrap_err();
            assert!(
                matches!(
                    e,
                    ImageFileError::TooLarge {
                        width: 100_000,
                        height: 100_000,
                        channels: c,
                        max_pixels: 134_217_728
                    } if c == channels
                ),
                "{e:?}"
            );
            let text = e.to_string();
            assert!(
                text.contains("100000x100000") && text.contains("134217728"),
                "{text}"
            );
            // and from a file
            let path = temp_path(&format!(
                "huge.{}",
                if format == ImageFormat::Exr {
                    "exr"
                } else {
                    "hdr"
                }
            ));
            std::fs::write(&path, bytes).unwrap();
            assert_eq!(load(&path, p).unwrap_err().to_string(), e.to_string());
            std::fs::remove_file(&path).unwrap();
        }
        // a PNG header (IHDR) claiming 100000 x 100000 RGB
        let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend_from_slice(&100_000u32.to_be_bytes());
        ihdr.extend_from_slice(&100_000u32.to_be_bytes());
        ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
        png.extend_from_slice(&13u32.to_be_bytes());
        png.extend_from_slice(&ihdr);
        png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
        // the decoder reads the header up to the first data chunk: one empty zlib stream, then the end
        for (kind, data) in [
            (&b"IDAT"[..], &b"\x78\x9c\x03\x00\x00\x00\x00\x01"[..]),
            (b"IEND", b""),
        ] {
            let body = [kind, data].concat();
            png.extend_from_slice(&(data.len() as u32).to_be_bytes());
            png.extend_from_slice(&body);
            png.extend_from_slice(&crc32(&body).to_be_bytes());
        }
        let e = decode(&png, ImageFormat::Png, p, &limits).unwrap_err();
        assert!(
            matches!(
                e,
                ImageFileError::TooLarge {
                    width: 100_000,
                    height: 100_000,
                    channels: 3,
                    ..
                }
            ),
            "{e:?}"
        );
        // within the limit, the missing data is a decoding error
        let e = decode(&exr_header(64, 32), ImageFormat::Exr, p, &limits).unwrap_err();
        assert!(matches!(e, ImageFileError::Decode(_)), "{e:?}");
        // a smaller limit refuses a real file
        let city = data_dir().join("envmaps/blender/city.exr");
        let small = ReadLimits {
            max_pixels: 1024 * 512 - 1,
            ..limits
        };
        assert!(matches!(
            load_with(&city, p, &small),
            Err(ImageFileError::TooLarge {
                width: 1024,
                height: 512,
                ..
            })
        ));
        let exact = ReadLimits {
            max_pixels: 1024 * 512,
            ..limits
        };
        assert!(load_with(&city, p, &exact).is_ok());
        // more channels than 4 count against the limit
        assert!(matches!(
            check_size(
                100,
                100,
                9,
                &ReadLimits {
                    max_pixels: 20_000,
                    ..limits
                }
            ),
            Err(ImageFileError::TooLarge {
                width: 100,
                height: 100,
                channels: 9,
                max_pixels: 20_000
            })
        ));
        assert!(
            check_size(
                100,
                100,
                8,
                &ReadLimits {
                    max_pixels: 20_000,
                    ..limits
                }
            )
            .is_ok()
        );
        assert!(check_size(u64::MAX, u64::MAX, u64::MAX, &limits).is_err());
    }

    /// CRC-32 (ISO-HDLC) of PNG chunks.
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    #[test]
    fn every_test_image_loads_with_the_default_limits() {
        let mut n = 0;
        for dir in [
            "envmaps/blender",
            "envmaps/polyhaven-512",
            "matcaps/blender",
            "skies/radiance",
        ] {
            for entry in std::fs::read_dir(data_dir().join(dir)).unwrap() {
                let path = entry.unwrap().path();
                if ImageFormat::from_path(&path).is_none() {
                    continue;
                }
                let bytes = std::fs::read(&path).unwrap();
                let format = ImageFormat::from_path(&path).unwrap();
                let p = default_projection(&path);
                let img = decode(&bytes, format, p, &ReadLimits::DEFAULT).unwrap();
                assert!(img.width() * img.height() <= 1 << 19, "{}", path.display());
                n += 1;
            }
        }
        // the 11 maps of tests/data/real (the 41 of the shared data folder load too: scripts/fuzz.sh seeds its
        // corpora with them)
        assert_eq!(n, 11);
    }

    #[test]
    fn png_with_a_bad_palette_is_refused_not_a_panic() {
        // found by the decode_png fuzz target: a PLTE chunk of 1 byte made png 0.18 panic while expanding the
        // palette (fuzz/corpus/decode_png/crash-plte-length-1.png); here a 2 x 2 palette image built alike
        let p = Projection::Equirect(EquirectConvention::radiance());
        let chunk = |kind: &[u8], data: &[u8]| {
            let body = [kind, data].concat();
            let mut out = (data.len() as u32).to_be_bytes().to_vec();
            out.extend_from_slice(&body);
            out.extend_from_slice(&crc32(&body).to_be_bytes());
            out
        };
        // zlib of the two rows [0, 0, 0] (filter byte, two indices)
        let idat = [120, 156, 99, 96, 0, 1, 0, 0, 6, 0, 1];
        for (palette, ok) in [
            (&[2u8][..], false),
            (&[][..], false),
            (&[1, 2, 3, 4][..], false),
            (&[9, 9, 9][..], true),
        ] {
            let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
            png.extend(chunk(b"IHDR", &[0, 0, 0, 2, 0, 0, 0, 2, 8, 3, 0, 0, 0]));
            png.extend(chunk(b"PLTE", palette));
            png.extend(chunk(b"IDAT", &idat));
            png.extend(chunk(b"IEND", b""));
            let result = decode(&png, ImageFormat::Png, p, &ReadLimits::DEFAULT);
            assert_eq!(result.is_ok(), ok, "{palette:?}: {result:?}");
            if !ok {
                assert!(
                    matches!(result, Err(ImageFileError::Decode(ref m)) if m.contains("PLTE")),
                    "{result:?}"
                );
            }
        }
        let crash = include_bytes!("../../../fuzz/corpus/decode_png/crash-plte-length-1.png");
        assert!(matches!(
            decode(crash, ImageFormat::Png, p, &ReadLimits::DEFAULT),
            Err(ImageFileError::Decode(_))
        ));
    }
}
