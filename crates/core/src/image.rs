//! HDR environment maps and matcaps as solid-angle-weighted samples, and writing images back.
//!
//! An [`EnvImage`] is a row-major pixel grid (row 0 at the top) with a [`Projection`] that gives every pixel a
//! direction in sfr's frame (right-handed, +Z up) and its **exact** solid angle:
//!
//! - [`Projection::Equirect`]: the whole sphere; row `j` of `H` covers the polar angles `θ ∈ [π j/H, π (j+1)/H]`
//!   from the up axis, column `i` of `W` the azimuths between `phi_at_left + phi_per_width i/W` and
//!   `phi_at_left + phi_per_width (i+1)/W`. The solid angle of a pixel is `|Δφ| (cos θ0 - cos θ1)`, computed as
//!   `|Δφ| 2 sin((θ0+θ1)/2) sin((θ1-θ0)/2)` (no cancellation near the poles); the rows telescope to `4π`.
//! - [`Projection::Matcap`]: the upper hemisphere seen orthographically (a view-space normal map): a square of
//!   side `S` over `[-1, 1]²`, `x` to the right, `y` up, `n = (x, y, sqrt(1 - x² - y²))`. The solid angle is
//!   `dω = dx dy / sqrt(1 - x² - y²)`. A pixel entirely inside the unit disk gets the closed form
//!   `H(x1,y1) - H(x0,y1) - H(x1,y0) + H(x0,y0)` with
//!   `H(x, y) = x asin(y / sqrt(1 - x²)) + y asin(x / sqrt(1 - y²)) - atan(x y / sqrt(1 - x² - y²))`,
//!   `∂²H/∂x∂y = 1/sqrt(1-x²-y²)`. (The last term alone is not enough: `∂²/∂x∂y atan(x y / sqrt(1-x²-y²))`
//!   is `(1-x²-y²)^(-3/2)`, which is not even integrable up to the rim.) A pixel crossing the rim is cut,
//!   along `x`, where the circle crosses its horizontal edges; on each piece its part inside the disk lies
//!   between two boundaries, each a horizontal edge or an arc of the circle, and the integral is closed-form
//!   too (`H` along an edge, `±π/2 x` along the arc). The centroid direction `∫ n dω` of a rim pixel, used as
//!   its sample direction, is computed the same way. The pixels of a 512 x 512 matcap sum to `2π` within
//!   `1e-14` relative (the test `matcap_solid_angles_sum_to_two_pi`; an independent adaptive quadrature
//!   agrees pixel by pixel, `rim_moments_match_quadrature`).
//!
//! Files: OpenEXR (`.exr`, read and written with the `exr` crate, which decodes DWAB) and Radiance RGBE
//! (`.hdr`, read and written with the `image` crate); PNG (`.png`) is written as 8-bit sRGB through a
//! [`ToneMap`] and read as sRGB display values (decoded to linear, the tone mapping not inverted). Readers
//! take [`ReadLimits`] ([`EnvImage::load_with`], [`EnvImage::decode`] for bytes in memory): a header that
//! claims more pixels than the limit is refused before anything of its size is allocated.
//!
//! ```
//! use sfr_core::image::{EnvImage, EquirectConvention, Projection};
//! // a constant 8 x 4 environment: the weights of its samples integrate the constant over the sphere
//! let env = EnvImage::new(8, 4, 1, vec![1.0; 32], Projection::Equirect(EquirectConvention::radiance()))?;
//! let samples = env.to_samples();
//! let total: f64 = samples.weights().iter().sum();
//! assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-12);
//!
//! // a matcap: only the pixels that meet the unit disk are samples
//! let matcap = EnvImage::new(8, 8, 1, vec![1.0; 64], Projection::Matcap)?;
//! assert_eq!(matcap.direction(0, 0), None); // the corner pixel lies outside the disk
//! assert_eq!(matcap.solid_angle(0, 0), 0.0);
//! let n = matcap.sample_pixels().len();
//! assert!(n > 50 && n < 64);
//! let total: f64 = matcap.to_samples().weights().iter().sum();
//! assert!((total - 2.0 * std::f64::consts::PI).abs() < 1e-13);
//! # Ok::<(), sfr_core::image::ImageError>(())
//! ```

use core::f64::consts::{FRAC_PI_2, PI, TAU};
use core::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use rayon::prelude::*;

use crate::tonemap::ToneMap;
use crate::{ReadLimits, SampleError, Samples};

/// Which axis of the file's own frame is "up".
///
/// sfr's frame is always +Z up. A Z-up file is in sfr's frame already; a Y-up file is mapped by the cyclic
/// (handedness-preserving) permutation file `(x, y, z)` -> sfr `(z, x, y)`, so file +Y becomes sfr +Z, file +Z
/// becomes sfr +X and file +X becomes sfr +Y. An [`EquirectConvention`]'s azimuth is measured in the file's
/// frame from the axis that becomes sfr +X toward the one that becomes sfr +Y (for Y up: from file +Z toward
/// file +X), so the direction of a pixel in sfr's frame is the same formula in `θ, φ` for both axes: the axis
/// only says what `θ, φ` mean in the file's own coordinates ([`UpAxis::file_to_sfr`]).
///
/// ```
/// use sfr_core::image::UpAxis;
/// assert_eq!(UpAxis::Y.file_to_sfr([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
/// assert_eq!(UpAxis::Y.sfr_to_file(UpAxis::Y.file_to_sfr([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0]);
/// assert_eq!(UpAxis::Z.file_to_sfr([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UpAxis {
    /// File +Z is up (Blender, Radiance): the file's frame is sfr's frame.
    Z,
    /// File +Y is up: file `(x, y, z)` is sfr `(z, x, y)`.
    Y,
}

impl UpAxis {
    /// A vector in the file's frame, in sfr's frame.
    pub fn file_to_sfr(self, v: [f64; 3]) -> [f64; 3] {
        match self {
            UpAxis::Z => v,
            UpAxis::Y => [v[2], v[0], v[1]],
        }
    }

    /// A vector in sfr's frame, in the file's frame (the inverse of [`UpAxis::file_to_sfr`]).
    pub fn sfr_to_file(self, v: [f64; 3]) -> [f64; 3] {
        match self {
            UpAxis::Z => v,
            UpAxis::Y => [v[1], v[2], v[0]],
        }
    }
}

/// How an equirectangular (latitude-longitude) image maps to directions.
///
/// Row `j` (0 = top) of `H` is at the polar angle `θ = π (j + 0.5) / H` from the up axis; column `i` of `W` at
/// the azimuth `φ = phi_at_left + phi_per_width (i + 0.5) / W`; the direction is
/// `(sin θ cos φ, sin θ sin φ, cos θ)` in sfr's frame (see [`UpAxis`] for what `φ` means in a Y-up file).
/// `phi_per_width` is the azimuth spanned by the image from its left edge to its right edge: `±2π` for a full
/// panorama, negative when the azimuth decreases to the right.
///
/// ```
/// use sfr_core::image::EquirectConvention;
/// let b = EquirectConvention::blender();
/// assert_eq!(b.phi_at_left, std::f64::consts::PI);
/// assert_eq!(b.phi_per_width, -2.0 * std::f64::consts::PI);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquirectConvention {
    /// Which file axis is up (θ = 0).
    pub up: UpAxis,
    /// Azimuth at the left edge of the image (radians).
    pub phi_at_left: f64,
    /// Azimuth change from the left edge to the right edge (radians; `±2π` for a full panorama).
    pub phi_per_width: f64,
}

impl EquirectConvention {
    /// Blender's (Cycles') environment texture: Z up, `φ = π - 2π u` with `u` from the left edge, so the left
    /// edge looks along -X, the centre column along +X, a quarter of the width from the left along +Y and three
    /// quarters along -Y; the top row along +Z.
    ///
    /// Source: Cycles, `intern/cycles/kernel/camera/projection.h` (blender/blender, e.g. commit
    /// `24e016546302f4f174d2356f50ec09d9f9d968a1`): `direction_to_equirectangular(dir)` is
    /// `direction_to_equirectangular_range(dir, (-2π, π, -π, π))` with
    /// `u = (atan2(dir.y, dir.x) - range.y) / range.x = 0.5 - atan2(y, x) / 2π` and
    /// `v = (acos(dir.z) - range.w) / range.z = 1 - acos(z) / π`, and its inverse
    /// `equirectangular_range_to_direction` is `φ = -2π u + π`, `θ = -π v + π`,
    /// `(sin θ cos φ, sin θ sin φ, cos θ)`. Blender's image `v` runs from 0 at the bottom row to 1 at the top, so
    /// `v = 1` (`θ = 0`, +Z) is the first row of the file. The sun of `envmaps/blender/city.exr` lands above
    /// the horizon under this convention (the test `real_blender_envmaps`).
    pub fn blender() -> EquirectConvention {
        EquirectConvention {
            up: UpAxis::Z,
            phi_at_left: PI,
            phi_per_width: -TAU,
        }
    }

    /// The Radiance skies of the shared data: Z up, row -> polar angle from +Z, column -> azimuth from +X
    /// toward +Y (`φ = 2π u`). Checked on `skies/radiance/*.hdr`: the brightest pixel lies on the sun direction
    /// that the scene files (`*.rad`, `solar source sun`) state (the test `radiance_sun_matches_rad_file`).
    pub fn radiance() -> EquirectConvention {
        EquirectConvention {
            up: UpAxis::Z,
            phi_at_left: 0.0,
            phi_per_width: TAU,
        }
    }
}

/// How the pixels of an image map to directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Latitude-longitude map of the whole sphere.
    Equirect(EquirectConvention),
    /// A square image of the unit disk, the orthographic view of the upper hemisphere (view-space normals):
    /// the centre of pixel `(i, j)` of an `S x S` image is at `u = 2(i+0.5)/S - 1` (right),
    /// `v = 1 - 2(j+0.5)/S` (up), direction `n = (u, v, sqrt(1 - u² - v²))`.
    Matcap,
}

/// The file formats [`EnvImage::load`] and [`EnvImage::decode`] read.
///
/// ```
/// use sfr_core::image::ImageFormat;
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

/// Why an image could not be read, built or written. `Display` is one line.
#[derive(Clone, Debug, PartialEq)]
pub enum ImageError {
    /// The file could not be opened, read or written (path and reason).
    Io(String),
    /// The file is not a valid image of its format (path and reason).
    Decode(String),
    /// The extension, or a feature of the file, is not supported.
    UnsupportedFormat(String),
    /// A matcap must be square.
    NotSquareMatcap {
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
    },
    /// The image has no pixel, or no pixel with positive solid angle.
    Empty,
    /// `data.len()` is not `width * height * channels`.
    LengthMismatch {
        /// `width * height * channels`.
        expected: usize,
        /// `data.len()`.
        got: usize,
    },
    /// The number of channels is not supported here (`what` names the operation or format).
    UnsupportedChannels {
        /// Channels of the image.
        channels: usize,
        /// What was attempted.
        what: &'static str,
    },
    /// A pixel value is NaN or infinite.
    NonFinite {
        /// Column of the first such pixel.
        col: usize,
        /// Row of the first such pixel.
        row: usize,
    },
    /// The samples could not be built.
    Samples(SampleError),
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
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImageError::Io(e) => write!(f, "{e}"),
            ImageError::Decode(e) => write!(f, "cannot decode {e}"),
            ImageError::UnsupportedFormat(e) => write!(f, "unsupported format: {e}"),
            ImageError::NotSquareMatcap { width, height } => {
                write!(f, "a matcap must be square; this image is {width}x{height}")
            }
            ImageError::Empty => f.write_str("the image has no pixel in its domain"),
            ImageError::LengthMismatch { expected, got } => {
                write!(
                    f,
                    "image data has {got} values, width x height x channels is {expected}"
                )
            }
            ImageError::UnsupportedChannels { channels, what } => {
                write!(f, "{channels} channels are not supported for {what}")
            }
            ImageError::NonFinite { col, row } => {
                write!(
                    f,
                    "pixel (col {col}, row {row}) has a NaN or infinite value"
                )
            }
            ImageError::Samples(e) => write!(f, "{e}"),
            ImageError::TooLarge {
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
        }
    }
}

impl std::error::Error for ImageError {}

impl From<SampleError> for ImageError {
    fn from(e: SampleError) -> ImageError {
        ImageError::Samples(e)
    }
}

/// A pixel grid with a projection: environment map or matcap.
///
/// `data` is row-major, row 0 at the top, `channels` values per pixel (RGB = 3; 1 channel is allowed).
/// Images made by [`EnvImage::new`] and [`EnvImage::load`] have consistent sizes and finite values; the fields
/// are public, and the geometric methods take any sizes without panicking (a non-square matcap is stretched
/// onto the disk), but [`EnvImage::to_samples`] panics where the samples would be invalid (see there).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvImage {
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Values per pixel.
    pub channels: usize,
    /// `width * height * channels` values, row-major, row 0 at the top.
    pub data: Vec<f64>,
    /// Pixel -> direction.
    pub projection: Projection,
}

impl EnvImage {
    /// Validates and builds an image: positive sizes, `data.len() == width * height * channels`, finite values,
    /// a square matcap.
    ///
    /// ```
    /// use sfr_core::image::{EnvImage, ImageError, Projection};
    /// assert_eq!(
    ///     EnvImage::new(4, 2, 1, vec![0.0; 8], Projection::Matcap),
    ///     Err(ImageError::NotSquareMatcap { width: 4, height: 2 })
    /// );
    /// assert!(EnvImage::new(2, 2, 3, vec![0.0; 11], Projection::Matcap).is_err());
    /// ```
    pub fn new(
        width: usize,
        height: usize,
        channels: usize,
        data: Vec<f64>,
        projection: Projection,
    ) -> Result<EnvImage, ImageError> {
        if width == 0 || height == 0 || channels == 0 {
            return Err(ImageError::Empty);
        }
        let expected = width
            .checked_mul(height)
            .and_then(|n| n.checked_mul(channels))
            .ok_or(ImageError::LengthMismatch {
                expected: usize::MAX,
                got: data.len(),
            })?;
        if data.len() != expected {
            return Err(ImageError::LengthMismatch {
                expected,
                got: data.len(),
            });
        }
        if projection == Projection::Matcap && width != height {
            return Err(ImageError::NotSquareMatcap { width, height });
        }
        if let Some(k) = data.iter().position(|v| !v.is_finite()) {
            let pixel = k / channels;
            return Err(ImageError::NonFinite {
                col: pixel % width,
                row: pixel / width,
            });
        }
        Ok(EnvImage {
            width,
            height,
            channels,
            data,
            projection,
        })
    }

    /// Reads an image by its extension (case-insensitive, [`ImageFormat::from_path`]) with the default
    /// [`ReadLimits`] ([`EnvImage::load_with`]):
    ///
    /// - `.exr` with the `exr` crate (any compression it decodes, DWAB included; the first valid layer at full
    ///   resolution): channels `R`, `G`, `B` in that order whatever their order in the file (a layer prefix such
    ///   as `diffuse.R` is accepted), `A` and others ignored; a file with `Y` and no `R,G,B`, or with a single
    ///   channel, gives 1 channel. f16, f32 and u32 samples are converted to f64.
    /// - `.hdr` / `.pic` (Radiance RGBE) with the `image` crate: 3 channels.
    /// - `.png` (8 or 16 bits, any colour type) with the `image` crate: grey (with or without alpha) gives 1
    ///   channel, colour 3 (alpha dropped); the stored values are taken as sRGB-encoded display values in
    ///   `[0, 1]` and decoded to linear ones by the sRGB transfer function (a PNG written by
    ///   [`EnvImage::save`] loads as its tone-mapped values: the tone mapping is not inverted).
    ///
    /// Fails with a typed error, never a panic, on a missing or unreadable file, a corrupt file, another
    /// extension, a subsampled or cropped (data window != display window) EXR, non-finite values, a
    /// non-square image given [`Projection::Matcap`], and a header claiming more than the limits allow
    /// ([`ImageError::TooLarge`]).
    pub fn load(path: &Path, projection: Projection) -> Result<EnvImage, ImageError> {
        EnvImage::load_with(path, projection, &ReadLimits::default())
    }

    /// [`EnvImage::load`] with explicit limits: the header's size is checked against
    /// [`ReadLimits::max_pixels`] before anything proportional to it is allocated.
    pub fn load_with(
        path: &Path,
        projection: Projection,
        limits: &ReadLimits,
    ) -> Result<EnvImage, ImageError> {
        let format = ImageFormat::from_path(path).ok_or_else(|| {
            ImageError::UnsupportedFormat(format!(
                "{}: expected .exr, .hdr or .png",
                path.display()
            ))
        })?;
        let file = File::open(path).map_err(|e| io_error(path.display(), &e))?;
        let source = path.display().to_string();
        let (width, height, channels, data) =
            read_image(BufReader::new(file), format, &source, limits)?;
        EnvImage::new(width, height, channels, data, projection)
    }

    /// Decodes an image held in memory, with the same rules and errors as [`EnvImage::load_with`] (messages
    /// name the format instead of a path).
    ///
    /// ```
    /// use sfr_core::ReadLimits;
    /// use sfr_core::image::{EnvImage, EquirectConvention, ImageError, ImageFormat, Projection};
    /// let p = Projection::Equirect(EquirectConvention::radiance());
    /// // a Radiance header claiming 100000 x 100000 pixels, without data: refused before decoding
    /// let hostile = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 100000\n";
    /// let e = EnvImage::decode(hostile, ImageFormat::Hdr, p, &ReadLimits::default()).unwrap_err();
    /// assert!(matches!(e, ImageError::TooLarge { width: 100000, height: 100000, .. }));
    /// assert!(EnvImage::decode(b"not an image", ImageFormat::Exr, p, &ReadLimits::default()).is_err());
    /// ```
    pub fn decode(
        bytes: &[u8],
        format: ImageFormat,
        projection: Projection,
        limits: &ReadLimits,
    ) -> Result<EnvImage, ImageError> {
        let source = format!("in-memory {}", format.name());
        let (width, height, channels, data) =
            read_image(Cursor::new(bytes), format, &source, limits)?;
        EnvImage::new(width, height, channels, data, projection)
    }

    /// The projection to assume for a file when the user names none: `.exr` -> [`EquirectConvention::blender`]
    /// (the EXR environments of the shared data come from Blender), anything else (`.hdr`) ->
    /// [`EquirectConvention::radiance`]. A matcap is never assumed: ask for [`Projection::Matcap`].
    ///
    /// ```
    /// use sfr_core::image::{EnvImage, EquirectConvention, Projection};
    /// use std::path::Path;
    /// assert_eq!(
    ///     EnvImage::projection_default_for(Path::new("city.EXR")),
    ///     Projection::Equirect(EquirectConvention::blender())
    /// );
    /// ```
    pub fn projection_default_for(path: &Path) -> Projection {
        match extension(path).as_deref() {
            Some("exr") => Projection::Equirect(EquirectConvention::blender()),
            _ => Projection::Equirect(EquirectConvention::radiance()),
        }
    }

    /// The direction of pixel `(col, row)` as a sample: the pixel centre, except for matcap pixels that cross
    /// the rim of the disk, which get the direction of the solid-angle centroid of their part inside the disk
    /// (`∫ n dω` normalized; the centre of such a pixel may lie outside the disk). `None` for matcap pixels
    /// entirely outside the disk (zero solid angle) and for `(col, row)` outside the image.
    ///
    /// ```
    /// use sfr_core::image::{EnvImage, EquirectConvention, Projection};
    /// let env = EnvImage::new(5, 3, 1, vec![0.0; 15], Projection::Equirect(EquirectConvention::blender()))?;
    /// let d = env.direction(2, 1).unwrap(); // centre column, middle row: +X
    /// assert!((d[0] - 1.0).abs() < 1e-15 && d[1].abs() < 1e-15 && d[2].abs() < 1e-15);
    /// # Ok::<(), sfr_core::image::ImageError>(())
    /// ```
    pub fn direction(&self, col: usize, row: usize) -> Option<[f64; 3]> {
        self.pixel(col, row).map(|(d, _)| d)
    }

    /// The exact solid angle of pixel `(col, row)` (of its part inside the disk for a matcap); 0 outside the
    /// domain or the image.
    pub fn solid_angle(&self, col: usize, row: usize) -> f64 {
        self.pixel(col, row).map_or(0.0, |(_, w)| w)
    }

    /// Direction and solid angle of a pixel with positive solid angle.
    fn pixel(&self, col: usize, row: usize) -> Option<([f64; 3], f64)> {
        if col >= self.width || row >= self.height {
            return None;
        }
        match self.projection {
            Projection::Equirect(c) => {
                let w = self.width as f64;
                let h = self.height as f64;
                let theta0 = PI * row as f64 / h;
                let theta1 = PI * (row + 1) as f64 / h;
                let dphi = (c.phi_per_width / w).abs();
                let omega = crate::batch::ring_solid_angle(dphi, theta0, theta1);
                if omega.is_nan() || omega <= 0.0 {
                    return None;
                }
                let theta = PI * (row as f64 + 0.5) / h;
                let phi = c.phi_at_left + c.phi_per_width * (col as f64 + 0.5) / w;
                let (st, ct) = theta.sin_cos();
                let (sp, cp) = phi.sin_cos();
                Some(([st * cp, st * sp, ct], omega))
            }
            Projection::Matcap => {
                let x0 = 2.0 * col as f64 / self.width as f64 - 1.0;
                let x1 = 2.0 * (col + 1) as f64 / self.width as f64 - 1.0;
                let y1 = 1.0 - 2.0 * row as f64 / self.height as f64;
                let y0 = 1.0 - 2.0 * (row + 1) as f64 / self.height as f64;
                matcap_pixel(x0, x1, y0, y1)
            }
        }
    }

    /// Every pixel with positive solid angle as a sample, in row-major order ([`EnvImage::sample_pixels`]): its
    /// direction ([`EnvImage::direction`]: the centre, or the centroid direction for matcap pixels crossing the
    /// rim), its `channels` values, and its solid angle as the weight, so that weighted sums approximate
    /// integrals over the sphere (equirect) or the upper hemisphere (matcap).
    ///
    /// # Panics
    /// Where [`EnvImage::try_to_samples`] fails: `channels` not in 1..=4, `data` of the wrong length, a
    /// non-finite value, or no pixel in the domain. Images from [`EnvImage::new`] and [`EnvImage::load`] with
    /// 1 to 4 channels never panic here.
    pub fn to_samples(&self) -> Samples {
        match self.try_to_samples() {
            Ok(s) => s,
            Err(e) => panic!("EnvImage::to_samples: {e}"),
        }
    }

    /// [`EnvImage::to_samples`] with the failure as a value.
    pub fn try_to_samples(&self) -> Result<Samples, ImageError> {
        let expected = self.width * self.height * self.channels;
        if self.data.len() != expected {
            return Err(ImageError::LengthMismatch {
                expected,
                got: self.data.len(),
            });
        }
        let pixels = self.geometry();
        if pixels.is_empty() {
            return Err(ImageError::Empty);
        }
        let c = self.channels;
        let mut dirs = Vec::with_capacity(pixels.len());
        let mut values = Vec::with_capacity(pixels.len() * c);
        let mut weights = Vec::with_capacity(pixels.len());
        for &(col, row, d, w) in &pixels {
            let k = (row * self.width + col) * c;
            dirs.push(d);
            values.extend_from_slice(&self.data[k..k + c]);
            weights.push(w);
        }
        let samples = Samples::new(dirs, values, c, Some(weights))?;
        Ok(match self.lat_long() {
            // the pixels of an equirect image are the grid's, row by row (same formulas)
            Some(grid) if grid.len() == samples.len() => samples.on_lat_long(grid)?,
            _ => samples,
        })
    }

    /// The latitude-longitude grid of an equirect image's pixel centres and solid angles.
    pub fn lat_long(&self) -> Option<crate::LatLong> {
        let Projection::Equirect(c) = self.projection else {
            return None;
        };
        let (w, h) = (self.width as f64, self.height as f64);
        let theta = (0..self.height)
            .map(|j| PI * (j as f64 + 0.5) / h)
            .collect();
        let phi = (0..self.width)
            .map(|i| c.phi_at_left + c.phi_per_width * (i as f64 + 0.5) / w)
            .collect();
        let weights = (0..self.height).map(|j| self.solid_angle(0, j)).collect();
        crate::LatLong::new(theta, phi, weights).ok()
    }

    /// `(col, row)` of the samples of [`EnvImage::to_samples`], in the same order.
    pub fn sample_pixels(&self) -> Vec<(usize, usize)> {
        self.geometry()
            .into_iter()
            .map(|(col, row, _, _)| (col, row))
            .collect()
    }

    /// `(col, row, direction, solid angle)` of every pixel with positive solid angle, row-major.
    fn geometry(&self) -> Vec<(usize, usize, [f64; 3], f64)> {
        (0..self.height)
            .into_par_iter()
            .flat_map_iter(|row| {
                (0..self.width)
                    .filter_map(move |col| self.pixel(col, row).map(|(d, w)| (col, row, d, w)))
            })
            .collect()
    }

    /// Pixels with positive solid angle (row-major, one per pixel): all of an equirect image, the pixels that
    /// meet the unit disk in a matcap.
    pub fn domain_mask(&self) -> Vec<bool> {
        (0..self.height)
            .into_par_iter()
            .flat_map_iter(|row| (0..self.width).map(move |col| self.solid_angle(col, row) > 0.0))
            .collect()
    }

    /// An image with the same size and projection, `channels` values per pixel, all zero.
    pub fn like(&self, channels: usize) -> EnvImage {
        EnvImage {
            width: self.width,
            height: self.height,
            channels,
            data: vec![0.0; self.width * self.height * channels],
            projection: self.projection,
        }
    }

    /// An image of the same layout whose in-domain pixels hold `f(direction, pixel)` evaluated at
    /// [`EnvImage::direction`] (the pixel centre; the rim centroid for matcap rim pixels); `pixel` starts at
    /// zero and pixels outside the domain stay zero. Rows are evaluated in parallel (rayon).
    ///
    /// ```
    /// use sfr_core::image::{EnvImage, EquirectConvention, Projection};
    /// let env = EnvImage::new(16, 8, 3, vec![0.0; 384], Projection::Equirect(EquirectConvention::radiance()))?;
    /// let z = env.render(1, |d, out| out[0] = d[2]);
    /// assert!(z.data[0] > 0.9 && z.data[16 * 8 - 1] < -0.9); // top row looks up, bottom row down
    /// # Ok::<(), sfr_core::image::ImageError>(())
    /// ```
    pub fn render(&self, channels: usize, f: impl Fn([f64; 3], &mut [f64]) + Sync) -> EnvImage {
        let mut out = self.like(channels);
        if channels == 0 || self.width == 0 {
            return out;
        }
        out.data
            .par_chunks_mut(self.width * channels)
            .enumerate()
            .for_each(|(row, line)| {
                for (col, px) in line.chunks_exact_mut(channels).enumerate() {
                    if let Some(d) = self.direction(col, row) {
                        f(d, px);
                    }
                }
            });
        out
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
    pub fn save(&self, path: &Path, tonemap: &ToneMap) -> Result<(), ImageError> {
        if self.width == 0 || self.height == 0 {
            return Err(ImageError::Empty);
        }
        let expected = self.width * self.height * self.channels;
        if self.data.len() != expected {
            return Err(ImageError::LengthMismatch {
                expected,
                got: self.data.len(),
            });
        }
        match extension(path).as_deref() {
            Some("exr") => self.write_exr(path),
            Some("hdr" | "pic") => self.write_hdr(path),
            Some("png") => self.write_png(path, tonemap),
            _ => Err(ImageError::UnsupportedFormat(format!(
                "{}: expected .exr, .hdr or .png",
                path.display()
            ))),
        }
    }

    /// One channel as f32, row-major.
    fn channel_f32(&self, k: usize) -> Vec<f32> {
        self.data
            .chunks_exact(self.channels)
            .map(|p| p[k] as f32)
            .collect()
    }

    fn write_exr(&self, path: &Path) -> Result<(), ImageError> {
        use exr::prelude::{
            AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes,
            WritableImage,
        };
        let names: &[&str] = match self.channels {
            1 => &["Y"],
            3 => &["R", "G", "B"],
            channels => {
                return Err(ImageError::UnsupportedChannels {
                    channels,
                    what: "EXR output (1 or 3)",
                });
            }
        };
        let list = names
            .iter()
            .enumerate()
            .map(|(k, name)| AnyChannel::new(*name, FlatSamples::F32(self.channel_f32(k))))
            .collect();
        let layer = Layer::new(
            (self.width, self.height),
            LayerAttributes::default(),
            Encoding::SMALL_LOSSLESS,
            AnyChannels::sort(list),
        );
        Image::from_layer(layer)
            .write()
            .to_file(path)
            .map_err(|e| exr_error(path.display(), e))
    }

    fn write_hdr(&self, path: &Path) -> Result<(), ImageError> {
        let c = self.channels;
        if c != 1 && c != 3 {
            return Err(ImageError::UnsupportedChannels {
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
        let pixels: Vec<::image::Rgb<f32>> = self
            .data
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
        let file = File::create(path).map_err(|e| io_error(path.display(), &e))?;
        let mut writer = BufWriter::new(file);
        ::image::codecs::hdr::HdrEncoder::new(&mut writer)
            .encode(&pixels, self.width, self.height)
            .map_err(|e| image_error(path.display(), e))?;
        std::io::Write::flush(&mut writer).map_err(|e| io_error(path.display(), &e))
    }

    fn write_png(&self, path: &Path, tonemap: &ToneMap) -> Result<(), ImageError> {
        use ::image::ImageEncoder;
        let color = match self.channels {
            1 => ::image::ExtendedColorType::L8,
            3 => ::image::ExtendedColorType::Rgb8,
            channels => {
                return Err(ImageError::UnsupportedChannels {
                    channels,
                    what: "PNG output (1 or 3)",
                });
            }
        };
        let (w, h) = match (u32::try_from(self.width), u32::try_from(self.height)) {
            (Ok(w), Ok(h)) => (w, h),
            _ => {
                return Err(ImageError::UnsupportedFormat(
                    "image too large for PNG".into(),
                ));
            }
        };
        let bytes: Vec<u8> = self.data.iter().map(|&v| tonemap.srgb8(v)).collect();
        let file = File::create(path).map_err(|e| io_error(path.display(), &e))?;
        let mut writer = BufWriter::new(file);
        ::image::codecs::png::PngEncoder::new(&mut writer)
            .write_image(&bytes, w, h, color)
            .map_err(|e| image_error(path.display(), e))?;
        std::io::Write::flush(&mut writer).map_err(|e| io_error(path.display(), &e))
    }
}

/// Lower-case extension of a path.
fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

fn io_error(source: impl fmt::Display, e: &std::io::Error) -> ImageError {
    ImageError::Io(format!("{source}: {e}"))
}

fn exr_error(source: impl fmt::Display, e: exr::error::Error) -> ImageError {
    match e {
        exr::error::Error::Io(e) if e.kind() != std::io::ErrorKind::UnexpectedEof => {
            io_error(source, &e)
        }
        exr::error::Error::NotSupported(m) => {
            ImageError::UnsupportedFormat(format!("{source}: {m}"))
        }
        e => ImageError::Decode(format!("{source} as OpenEXR: {e}")),
    }
}

fn image_error(source: impl fmt::Display, e: ::image::ImageError) -> ImageError {
    match e {
        ::image::ImageError::IoError(e) if e.kind() != std::io::ErrorKind::UnexpectedEof => {
            io_error(source, &e)
        }
        ::image::ImageError::Unsupported(m) => {
            ImageError::UnsupportedFormat(format!("{source}: {m}"))
        }
        e => ImageError::Decode(format!("{source}: {e}")),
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
) -> Result<Decoded, ImageError> {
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
) -> Result<(), ImageError> {
    let pixels = u128::from(width) * u128::from(height);
    let max = u128::from(limits.max_pixels);
    if pixels > max || pixels * u128::from(channels) > 4 * max {
        return Err(ImageError::TooLarge {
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
) -> Result<Decoded, ImageError> {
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
        .map_err(|e| io_error(source, &e))?;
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
        return Err(ImageError::UnsupportedFormat(format!(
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
                .map(|c| crate::direction::shorten(&c.name.to_string()))
                .take(8)
                .collect();
            return Err(ImageError::UnsupportedFormat(format!(
                "{source}: no R,G,B or Y channels (found {}{})",
                names.join(","),
                if list.len() > 8 { ",…" } else { "" }
            )));
        }
    };
    let n = width * height;
    if n == 0 {
        return Err(ImageError::Empty);
    }
    let channels = picked.len();
    let mut data = vec![0.0; n * channels];
    for (k, &index) in picked.iter().enumerate() {
        let channel = &list[index];
        if channel.sampling.0 != 1 || channel.sampling.1 != 1 || channel.sample_data.len() != n {
            return Err(ImageError::UnsupportedFormat(format!(
                "{source}: channel {} is subsampled",
                crate::direction::shorten(&channel.name.to_string())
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
) -> Result<Decoded, ImageError> {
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
        return Err(ImageError::Empty);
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
fn check_png_palette<R: Read + Seek>(reader: &mut R, source: &str) -> Result<(), ImageError> {
    let mut signature = [0u8; 8];
    if reader.read_exact(&mut signature).is_ok() {
        let mut head = [0u8; 8];
        while reader.read_exact(&mut head).is_ok() {
            let len = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
            let kind = &head[4..8];
            if kind == b"PLTE" && (len == 0 || len % 3 != 0 || len > 768) {
                return Err(ImageError::Decode(format!(
                    "{source}: the PLTE chunk has {len} bytes, not 3 to 768 in whole RGB entries"
                )));
            }
            if kind == b"IEND" {
                break;
            }
            // the data and the CRC
            reader
                .seek(SeekFrom::Current(i64::from(len) + 4))
                .map_err(|e| io_error(source, &e))?;
        }
    }
    reader
        .seek(SeekFrom::Start(0))
        .map_err(|e| io_error(source, &e))?;
    Ok(())
}

fn read_png<R: BufRead + Seek>(
    reader: R,
    source: &str,
    limits: &ReadLimits,
) -> Result<Decoded, ImageError> {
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
        return Err(ImageError::Empty);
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

// ---------------------------------------------------------------------------------------------------------------
// Matcap geometry
// ---------------------------------------------------------------------------------------------------------------

/// `H(x, y) = x asin(y / sqrt(1 - x²)) + y asin(x / sqrt(1 - y²)) - atan(x y / sqrt(1 - x² - y²))`, the
/// antiderivative of `1/sqrt(1 - x² - y²)` in `x` and `y` (`∂H/∂x = asin(y / sqrt(1 - x²))`), for
/// `x² + y² <= 1`; each `asin(s / sqrt(…))` is written `atan2(s, sqrt(1 - x² - y²))`.
fn matcap_h(x: f64, y: f64) -> f64 {
    let z = ((1.0 - x) * (1.0 + x) - y * y).max(0.0).sqrt();
    x * y.atan2(z) + y * x.atan2(z) - (x * y).atan2(z)
}

/// Direction and solid angle of the pixel `[x0, x1] x [y0, y1]` of a matcap, `None` if it misses the open disk.
fn matcap_pixel(x0: f64, x1: f64, y0: f64, y1: f64) -> Option<([f64; 3], f64)> {
    // nearest point of the pixel to the origin
    let near = |a: f64, b: f64| {
        if a > 0.0 {
            a
        } else if b < 0.0 {
            -b
        } else {
            0.0
        }
    };
    let (nx, ny) = (near(x0, x1), near(y0, y1));
    if nx * nx + ny * ny >= 1.0 {
        return None;
    }
    let (fx, fy) = (x0.abs().max(x1.abs()), y0.abs().max(y1.abs()));
    if fx * fx + fy * fy < 1.0 {
        // entirely inside the disk: closed form, centre direction
        let omega = matcap_h(x1, y1) - matcap_h(x0, y1) - matcap_h(x1, y0) + matcap_h(x0, y0);
        let (u, v) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let z = ((1.0 - u) * (1.0 + u) - v * v).max(0.0).sqrt();
        return (omega > 0.0).then_some(([u, v, z], omega));
    }
    let [omega, mx, my, mz] = rim_moments(x0, x1, y0, y1);
    let norm = (mx * mx + my * my + mz * mz).sqrt();
    (omega > 0.0 && norm > 0.0).then(|| ([mx / norm, my / norm, mz / norm], omega))
}

/// `[∫ dω, ∫ x dω, ∫ y dω, ∫ z dω]` over the part of the pixel `[x0, x1] x [y0, y1]` inside the unit disk,
/// with `dω = dx dy / sqrt(1 - x² - y²)` and `z = sqrt(1 - x² - y²)`, in closed form.
///
/// The `x` range is cut where the circle crosses the pixel's horizontal edges (`x = ±sqrt(1 - y0²)`,
/// `±sqrt(1 - y1²)`). On each piece the part inside the disk lies between a lower and an upper boundary, each
/// either a horizontal edge `y = c` or the circle `y = ±sqrt(1 - x²)`, and the `y` integrals of the three
/// integrands `1/z`, `y/z`, `1` are `atan2(y, z)`, `-z`, `y` at the boundaries; their antiderivatives in `x`:
///
/// | integrand at the boundary | edge `y = c` | circle `y = ±sqrt(1 - x²)` (`z = 0`) |
/// |---|---|---|
/// | `atan2(y, z)` | `H(x, c)` ([`matcap_h`]) | `±π/2 x` |
/// | `z` | `(x z + (1 - c²) atan2(x, z)) / 2` | `0` |
/// | `y` | `c x` | `±(x sqrt(1 - x²) + asin x) / 2` |
///
/// `∫ x dω` is `∫ y dω` of the pixel mirrored in the diagonal (`x <-> y`).
fn rim_moments(x0: f64, x1: f64, y0: f64, y1: f64) -> [f64; 4] {
    let [omega, my, mz] = rim_moments_y(x0, x1, y0, y1);
    let [_, mx, _] = rim_moments_y(y0, y1, x0, x1);
    [omega, mx, my, mz]
}

/// `[∫ dω, ∫ y dω, ∫ z dω]` of [`rim_moments`].
fn rim_moments_y(x0: f64, x1: f64, y0: f64, y1: f64) -> [f64; 3] {
    let mut cuts = vec![x0, x1];
    for y in [y0, y1] {
        if y.abs() < 1.0 {
            let s = ((1.0 - y) * (1.0 + y)).sqrt();
            cuts.extend([-s, s].into_iter().filter(|&c| c > x0 && c < x1));
        }
    }
    cuts.sort_by(f64::total_cmp);
    let z = |x: f64, y: f64| ((1.0 - x) * (1.0 + x) - y * y).max(0.0).sqrt();
    // antiderivatives in x of z at an edge y = c, and of y along the upper half of the circle
    let z_edge = |x: f64, c: f64| {
        let zz = z(x, c);
        0.5 * (x * zz + (1.0 - c) * (1.0 + c) * x.atan2(zz))
    };
    let y_circle = |x: f64| {
        let a = ((1.0 - x) * (1.0 + x)).max(0.0).sqrt();
        0.5 * (x * a + x.atan2(a))
    };
    let mut total = [0.0; 3];
    for piece in cuts.windows(2) {
        let (p, q) = (piece[0], piece[1]);
        if q <= p {
            continue;
        }
        let m = 0.5 * (p + q);
        let a2 = (1.0 - m) * (1.0 + m);
        if a2 <= 0.0 {
            continue;
        }
        let a = a2.sqrt();
        if y0 >= a || y1 <= -a {
            continue; // this piece of the pixel lies outside the disk
        }
        let (top_on_circle, bottom_on_circle) = (y1 >= a, y0 <= -a);
        // upper boundary minus lower boundary, each integrated from p to q
        let (top_omega, top_z, top_y) = if top_on_circle {
            (FRAC_PI_2 * (q - p), 0.0, y_circle(q) - y_circle(p))
        } else {
            (
                matcap_h(q, y1) - matcap_h(p, y1),
                z_edge(q, y1) - z_edge(p, y1),
                y1 * (q - p),
            )
        };
        let (bottom_omega, bottom_z, bottom_y) = if bottom_on_circle {
            (-FRAC_PI_2 * (q - p), 0.0, -(y_circle(q) - y_circle(p)))
        } else {
            (
                matcap_h(q, y0) - matcap_h(p, y0),
                z_edge(q, y0) - z_edge(p, y0),
                y0 * (q - p),
            )
        };
        // ∫ y/z dy = -z, so ∫ y dω = z(lower) - z(upper)
        total[0] += top_omega - bottom_omega;
        total[1] += bottom_z - top_z;
        total[2] += top_y - bottom_y;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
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

    fn equirect(w: usize, h: usize, c: EquirectConvention) -> EnvImage {
        EnvImage::new(w, h, 1, vec![0.0; w * h], Projection::Equirect(c)).unwrap()
    }

    fn matcap(s: usize) -> EnvImage {
        EnvImage::new(s, s, 1, vec![0.0; s * s], Projection::Matcap).unwrap()
    }

    fn total_solid_angle(img: &EnvImage) -> f64 {
        // pairwise-ish: sum per row, then rows
        (0..img.height)
            .map(|r| (0..img.width).map(|c| img.solid_angle(c, r)).sum::<f64>())
            .sum()
    }

    #[test]
    fn equirect_solid_angles_sum_to_four_pi() {
        for (w, h) in [(1024, 512), (512, 256), (7, 3), (1, 1), (4096, 2048)] {
            for c in [
                EquirectConvention::blender(),
                EquirectConvention::radiance(),
            ] {
                let img = equirect(w, h, c);
                let total = total_solid_angle(&img);
                let err = (total - 4.0 * PI).abs() / (4.0 * PI);
                println!("equirect {w}x{h}: relative error {err:e}");
                assert!(err < 1e-12, "{w}x{h}: {total}");
            }
        }
        // a pixel at the pole is exact: |Δφ| (1 - cos(π/H))
        let img = equirect(8, 4, EquirectConvention::radiance());
        let want = TAU / 8.0 * (1.0 - (PI / 4.0).cos());
        assert!((img.solid_angle(3, 0) - want).abs() < 1e-16);
        assert_eq!(img.solid_angle(8, 0), 0.0);
        assert_eq!(img.direction(0, 4), None);
    }

    #[test]
    fn matcap_solid_angles_sum_to_two_pi() {
        for s in [512, 511, 64, 7, 3, 2, 1] {
            let img = matcap(s);
            let total = total_solid_angle(&img);
            let err = (total - TAU).abs() / TAU;
            println!("matcap {s}x{s}: sum {total}, relative error {err:e}");
            assert!(err < 1e-13, "S = {s}: {total}");
        }
        // ∫ n dω over the hemisphere = (0, 0, π), summed over the pixels of a 64 x 64 matcap
        let s = 64;
        let mut m = [0.0; 4];
        for row in 0..s {
            for col in 0..s {
                let x0 = 2.0 * col as f64 / s as f64 - 1.0;
                let x1 = 2.0 * (col + 1) as f64 / s as f64 - 1.0;
                let y1 = 1.0 - 2.0 * row as f64 / s as f64;
                let y0 = 1.0 - 2.0 * (row + 1) as f64 / s as f64;
                for (acc, v) in m.iter_mut().zip(rim_moments(x0, x1, y0, y1)) {
                    *acc += v;
                }
            }
        }
        assert!(
            (m[0] - TAU).abs() < 1e-13 && m[1].abs() < 1e-14 && m[2].abs() < 1e-14,
            "{m:?}"
        );
        assert!((m[3] - PI).abs() < 1e-13, "{m:?}");
    }

    /// `[∫ dω, ∫ x dω, ∫ y dω, ∫ z dω]` over the part of the pixel inside the disk by quadrature, an
    /// independent check of [`rim_moments`]: the `y` integrals in closed form at each `x`; in `x`, the range cut
    /// where the circle crosses the horizontal edges (the integrands behave like `sqrt` there), each piece
    /// mapped by `x = p + (q-p)(3t² - 2t³)` (which makes them analytic in `t`) and integrated by 20-point
    /// Gauss-Legendre on 8 equal parts in `t`.
    fn moments_by_quadrature(x0: f64, x1: f64, y0: f64, y1: f64) -> [f64; 4] {
        let column = |x: f64| {
            let a2 = (1.0 - x) * (1.0 + x);
            if a2 <= 0.0 {
                return [0.0; 4];
            }
            let a = a2.sqrt();
            let (yl, yh) = (y0.max(-a), y1.min(a));
            if yl >= yh {
                return [0.0; 4];
            }
            // on the circle z is 0 (a * a may differ from a2 by an ulp, and sqrt would magnify it)
            let z = |y: f64, on_circle: bool| {
                if on_circle {
                    0.0
                } else {
                    (a2 - y * y).max(0.0).sqrt()
                }
            };
            let (zl, zh) = (z(yl, y0 <= -a), z(yh, y1 >= a));
            let om = yh.atan2(zh) - yl.atan2(zl);
            [om, x * om, zl - zh, yh - yl]
        };
        let mut cuts = vec![x0, x1];
        for y in [y0, y1] {
            if y.abs() < 1.0 {
                let c = (1.0 - y * y).sqrt();
                cuts.extend([-c, c].into_iter().filter(|&c| c > x0 && c < x1));
            }
        }
        cuts.sort_by(f64::total_cmp);
        let (nodes, weights) = crate::quadrature::gauss_legendre_unit(20);
        let parts = 8;
        let mut total = [0.0; 4];
        for piece in cuts.windows(2) {
            let (p, q) = (piece[0], piece[1]);
            for part in 0..parts {
                for (&u, &w) in nodes.iter().zip(&weights) {
                    let t = (part as f64 + u) / parts as f64;
                    let x = p + (q - p) * t * t * (3.0 - 2.0 * t);
                    let jac = (q - p) * 6.0 * t * (1.0 - t) * w / parts as f64;
                    for (acc, v) in total.iter_mut().zip(column(x)) {
                        *acc += jac * v;
                    }
                }
            }
        }
        total
    }

    #[test]
    fn rim_moments_match_quadrature() {
        // every rim pixel of a 64 x 64 matcap, and of the upper right quadrant of a 512 x 512 one
        for (s, quadrant) in [(64usize, false), (512, true)] {
            let mut worst = 0.0f64;
            for row in 0..s {
                for col in 0..s {
                    let x0 = 2.0 * col as f64 / s as f64 - 1.0;
                    let x1 = 2.0 * (col + 1) as f64 / s as f64 - 1.0;
                    let y1 = 1.0 - 2.0 * row as f64 / s as f64;
                    let y0 = 1.0 - 2.0 * (row + 1) as f64 / s as f64;
                    let (fx, fy) = (x0.abs().max(x1.abs()), y0.abs().max(y1.abs()));
                    if (quadrant && (x0 < 0.0 || y0 < 0.0)) || fx * fx + fy * fy < 1.0 {
                        continue;
                    }
                    let exact = rim_moments(x0, x1, y0, y1);
                    let quad = moments_by_quadrature(x0, x1, y0, y1);
                    let scale = (2.0 / s as f64).powi(2);
                    for k in 0..4 {
                        let e = (exact[k] - quad[k]).abs() / scale;
                        worst = worst.max(e);
                        assert!(
                            e < 1e-9,
                            "S {s} ({col}, {row}) moment {k}: {} vs {}",
                            exact[k],
                            quad[k]
                        );
                    }
                }
            }
            println!("rim moments vs quadrature, S = {s}: worst difference {worst:e} pixel areas");
        }
        // a rim pixel of a 512 x 512 matcap against mpmath (30 digits, the same cuts, mp.quad)
        let (x0, x1, y0, y1) = (0.34765625, 0.3515625, 0.9375, 0.94140625);
        let m = rim_moments(x0, x1, y0, y1);
        assert!(
            (m[0] / 3.5398708529518987808927974883e-6 - 1.0).abs() < 1e-10,
            "{m:?}"
        );
        // inside the disk the rim formulas reduce to H's inclusion-exclusion
        for &(x0, x1, y0, y1) in &[
            (0.1, 0.2, 0.3, 0.4),
            (-0.7, -0.6, 0.5, 0.6),
            (-0.01, 0.01, -0.01, 0.01),
        ] {
            let closed = matcap_h(x1, y1) - matcap_h(x0, y1) - matcap_h(x1, y0) + matcap_h(x0, y0);
            let m = rim_moments(x0, x1, y0, y1);
            assert!(
                (closed - m[0]).abs() < 1e-17 + 1e-14 * closed,
                "{closed} {m:?}"
            );
            let q = moments_by_quadrature(x0, x1, y0, y1);
            assert!(
                (closed - q[0]).abs() < 1e-17 + 1e-12 * closed,
                "{closed} {q:?}"
            );
        }
        // a quarter of the disk in one "pixel": π/2, ∫ n dω = (π/4, π/4, π/4)
        let m = rim_moments(0.0, 1.0, 0.0, 1.0);
        assert!((m[0] - FRAC_PI_2).abs() < 1e-15, "{m:?}");
        assert!(m[1..].iter().all(|v| (v - PI / 4.0).abs() < 1e-15), "{m:?}");
        // the whole disk: 2π, and ∫ n dω = (0, 0, π)
        let m = rim_moments(-1.0, 1.0, -1.0, 1.0);
        assert!((m[0] - TAU).abs() < 1e-14 && m[1].abs() < 1e-15 && m[2].abs() < 1e-15);
        assert!((m[3] - PI).abs() < 1e-14);
    }

    #[test]
    fn matcap_directions() {
        let img = matcap(512);
        // centre pixels look almost at the viewer
        let d = img.direction(256, 255).unwrap();
        assert!(d[2] > 0.9999 && d[0] > 0.0 && d[1] > 0.0);
        // right edge, middle rows: +X; top middle: +Y
        let d = img.direction(511, 255).unwrap();
        assert!(d[0] > 0.99 && d[1] > 0.0, "{d:?}");
        let d = img.direction(255, 0).unwrap();
        assert!(d[1] > 0.99 && d[0] < 0.0, "{d:?}");
        assert_eq!(img.direction(0, 0), None);
        assert_eq!(img.solid_angle(511, 511), 0.0);
        // every sample direction is a unit vector in the upper hemisphere; rim centroids stay by their pixel
        let px = 2.0 / 512.0;
        for (col, row) in img.sample_pixels() {
            let d = img.direction(col, row).unwrap();
            assert!((dot(d, d) - 1.0).abs() < 1e-14 && d[2] >= 0.0);
            let (u, v) = (
                2.0 * (col as f64 + 0.5) / 512.0 - 1.0,
                1.0 - 2.0 * (row as f64 + 0.5) / 512.0,
            );
            assert!(
                (d[0] - u).abs() <= px && (d[1] - v).abs() <= px,
                "({col}, {row}) {d:?}"
            );
        }
        // the mask counts the same pixels, and a pixel with its centre outside the disk can still be a sample
        let mask = img.domain_mask();
        assert_eq!(
            mask.iter().filter(|&&m| m).count(),
            img.sample_pixels().len()
        );
        let outside_centre: Vec<(usize, usize)> = img
            .sample_pixels()
            .into_iter()
            .filter(|&(col, row)| {
                let u = 2.0 * (col as f64 + 0.5) / 512.0 - 1.0;
                let v = 1.0 - 2.0 * (row as f64 + 0.5) / 512.0;
                u * u + v * v > 1.0
            })
            .collect();
        println!(
            "{} of {} matcap samples have their centre outside the disk",
            outside_centre.len(),
            img.sample_pixels().len()
        );
        assert!(!outside_centre.is_empty());
    }

    #[test]
    fn equirect_directions() {
        let b = equirect(1024, 512, EquirectConvention::blender());
        // centre column -> +X (the two middle columns straddle it)
        let d = b.direction(512, 256).unwrap();
        assert!(angle(d, [1.0, 0.0, 0.0]) < 0.01, "{d:?}");
        // row 0 near +Z, last row near -Z
        assert!(b.direction(100, 0).unwrap()[2] > 0.9999);
        assert!(b.direction(100, 511).unwrap()[2] < -0.9999);
        // a quarter width from the left: +Y; three quarters: -Y; left edge: -X
        assert!(angle(b.direction(256, 256).unwrap(), [0.0, 1.0, 0.0]) < 0.01);
        assert!(angle(b.direction(768, 256).unwrap(), [0.0, -1.0, 0.0]) < 0.01);
        assert!(angle(b.direction(0, 256).unwrap(), [-1.0, 0.0, 0.0]) < 0.01);
        // exact with an odd width: blender centre column of 5 is +X exactly
        let d = equirect(5, 3, EquirectConvention::blender())
            .direction(2, 1)
            .unwrap();
        assert!(angle(d, [1.0, 0.0, 0.0]) < 1e-15);
        // Cycles' forward map: u = 0.5 - atan2(y, x) / 2π, v = 1 - acos(z) / π (v = 1 at the top row)
        for (col, row) in [(3, 5), (700, 100), (1000, 400)] {
            let d = b.direction(col, row).unwrap();
            let u = 0.5 - d[1].atan2(d[0]) / TAU;
            let v = 1.0 - d[2].acos() / PI;
            assert!((u * 1024.0 - (col as f64 + 0.5)).abs() < 1e-9, "{u}");
            assert!(((1.0 - v) * 512.0 - (row as f64 + 0.5)).abs() < 1e-9, "{v}");
        }
        // radiance: left edge along +X, a quarter width +Y
        let r = equirect(512, 256, EquirectConvention::radiance());
        assert!(angle(r.direction(0, 128).unwrap(), [1.0, 0.0, 0.0]) < 0.02);
        assert!(angle(r.direction(128, 128).unwrap(), [0.0, 1.0, 0.0]) < 0.01);
        assert!(r.direction(0, 0).unwrap()[2] > 0.9999);
        // a Y-up convention gives the same sfr direction; the file frame is the permutation
        let y = EquirectConvention {
            up: UpAxis::Y,
            ..EquirectConvention::radiance()
        };
        let dy = equirect(512, 256, y).direction(128, 40).unwrap();
        assert_eq!(dy, r.direction(128, 40).unwrap());
        let file = UpAxis::Y.sfr_to_file(dy);
        assert!((file[1] - (PI * 40.5 / 256.0).cos()).abs() < 1e-15);
    }

    #[test]
    fn samples_and_render() {
        let img = EnvImage::new(
            6,
            6,
            3,
            (0..108).map(f64::from).collect(),
            Projection::Matcap,
        )
        .unwrap();
        let s = img.to_samples();
        let pixels = img.sample_pixels();
        assert_eq!(s.len(), pixels.len());
        assert_eq!(s.channels(), 3);
        for (k, &(col, row)) in pixels.iter().enumerate() {
            let p = (row * 6 + col) * 3;
            assert_eq!(&s.values()[3 * k..3 * k + 3], &img.data[p..p + 3]);
            assert_eq!(s.weights()[k], img.solid_angle(col, row));
            let d = img.direction(col, row).unwrap();
            assert!(angle(s.dirs()[k], d) < 1e-15);
        }
        let total: f64 = s.weights().iter().sum();
        assert!((total - TAU).abs() < 1e-12);
        let r = img.render(2, |d, out| {
            out[0] = 1.0;
            out[1] = d[2];
        });
        assert_eq!(
            (r.width, r.height, r.channels, r.projection),
            (6, 6, 2, Projection::Matcap)
        );
        let mask = img.domain_mask();
        for (k, &m) in mask.iter().enumerate() {
            assert_eq!(r.data[2 * k], if m { 1.0 } else { 0.0 });
        }
        assert!(img.like(1).data.iter().all(|&v| v == 0.0));
        // bad images: typed failures
        let bad = EnvImage {
            channels: 5,
            data: vec![0.0; 180],
            ..img.clone()
        };
        assert!(matches!(bad.try_to_samples(), Err(ImageError::Samples(_))));
        let short = EnvImage {
            data: vec![0.0; 3],
            ..img.clone()
        };
        assert!(matches!(
            short.try_to_samples(),
            Err(ImageError::LengthMismatch { .. })
        ));
        assert!(matches!(
            EnvImage::new(2, 2, 1, vec![0.0, f64::NAN, 0.0, 0.0], Projection::Matcap),
            Err(ImageError::NonFinite { col: 1, row: 0 })
        ));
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
        img.save(&path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = EnvImage::load(&path, img.projection).unwrap();
        assert_eq!((back.width, back.height, back.channels), (37, 19, 3));
        for (a, b) in img.data.iter().zip(&back.data) {
            assert_eq!(*b, f64::from(*a as f32));
        }
        // one channel: Y
        let grey = img.render(1, |d, out| out[0] = d[2] + 2.0);
        grey.save(&path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = EnvImage::load(&path, img.projection).unwrap();
        assert_eq!(back.channels, 1);
        assert!(
            back.data
                .iter()
                .zip(&grey.data)
                .all(|(a, b)| (a - b).abs() < 1e-6)
        );
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn hdr_round_trip() {
        let img = test_image(Projection::Equirect(EquirectConvention::radiance()), 40, 20);
        let path = temp_path("round.HDR");
        img.save(&path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = EnvImage::load(&path, img.projection).unwrap();
        assert_eq!((back.width, back.height, back.channels), (40, 20, 3));
        for (a, b) in img.data.chunks(3).zip(back.data.chunks(3)) {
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
            img.projection,
        )
        .unwrap();
        grey.save(&path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = EnvImage::load(&path, img.projection).unwrap();
        assert_eq!(back.channels, 3);
        assert_eq!(
            &back.data[..9],
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5]
        );
        // values beyond RGBE's range are capped, not wrapped
        let huge = EnvImage {
            data: vec![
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
            ],
            ..grey.clone()
        };
        huge.save(&path, &ToneMap { exposure: 1.0 }).unwrap();
        let back = EnvImage::load(&path, img.projection).unwrap();
        for k in 0..3 {
            assert!(back.data[3 * k] > 1.6e38, "{:?}", &back.data[..9]);
        }
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn png_output() {
        let img = test_image(Projection::Matcap, 16, 16);
        let path = temp_path("out.png");
        img.save(&path, &ToneMap { exposure: 0.5 }).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // and reads back as its sRGB values decoded to linear (the tone mapping is not inverted)
        let tone = ToneMap { exposure: 0.5 };
        let back = EnvImage::load(&path, Projection::Matcap).unwrap();
        assert_eq!((back.width, back.height, back.channels), (16, 16, 3));
        for (v, b) in img.data.iter().zip(&back.data) {
            let want = srgb_to_linear(f32::from(tone.srgb8(*v)) / 255.0);
            assert!((b - want).abs() < 1e-6, "{v} {b} {want}");
        }
        let bytes = std::fs::read(&path).unwrap();
        let decoded = EnvImage::decode(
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
        grey.save(&path, &tone).unwrap();
        let back = EnvImage::load(&path, Projection::Matcap).unwrap();
        assert_eq!(back.channels, 1);
        assert!(back.data.iter().all(|v| (0.0..=1.0).contains(v)));
        std::fs::remove_file(&path).unwrap();
        let four = EnvImage::new(2, 2, 4, vec![0.0; 16], Projection::Matcap).unwrap();
        for ext in ["png", "exr", "hdr"] {
            assert!(matches!(
                four.save(
                    &temp_path(&format!("four.{ext}")),
                    &ToneMap { exposure: 1.0 }
                ),
                Err(ImageError::UnsupportedChannels { channels: 4, .. })
            ));
        }
        assert!(matches!(
            img.save(&temp_path("x.jpg"), &ToneMap { exposure: 1.0 }),
            Err(ImageError::UnsupportedFormat(_))
        ));
        assert!(matches!(
            img.save(
                Path::new("/nonexistent-dir/x.exr"),
                &ToneMap { exposure: 1.0 }
            ),
            Err(ImageError::Io(_))
        ));
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let p = Projection::Equirect(EquirectConvention::radiance());
        for ext in ["exr", "hdr"] {
            let missing = temp_path(&format!("missing.{ext}"));
            let e = EnvImage::load(&missing, p).unwrap_err();
            assert!(matches!(e, ImageError::Io(_)), "{e:?}");
            println!("{e}");
            let garbage = temp_path(&format!("garbage.{ext}"));
            std::fs::write(&garbage, b"\x76\x2f\x31\x01garbage bytes\n\x00\xff").unwrap();
            let e = EnvImage::load(&garbage, p).unwrap_err();
            assert!(
                matches!(e, ImageError::Decode(_) | ImageError::UnsupportedFormat(_)),
                "{e:?}"
            );
            println!("{e}");
            std::fs::write(&garbage, b"").unwrap();
            let e = EnvImage::load(&garbage, p).unwrap_err();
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
                let e = EnvImage::load(&cut, p).unwrap_err();
                println!("{rel} cut to {len} bytes: {e}");
                assert!(!matches!(e, ImageError::Empty), "{e:?}");
            }
            std::fs::remove_file(&cut).unwrap();
        }
        let e = EnvImage::load(Path::new("image.jpg"), p).unwrap_err();
        assert!(matches!(e, ImageError::UnsupportedFormat(_)));
        let e = EnvImage::load(Path::new("no_extension"), p).unwrap_err();
        assert!(matches!(e, ImageError::UnsupportedFormat(_)));
        // a non-square matcap
        let e = EnvImage::load(
            &data_dir().join("envmaps/blender/city.exr"),
            Projection::Matcap,
        )
        .unwrap_err();
        assert_eq!(
            e,
            ImageError::NotSquareMatcap {
                width: 1024,
                height: 512
            }
        );
        assert!(!e.to_string().contains('\n'));
    }

    fn stats(img: &EnvImage) -> (f64, f64, usize, usize) {
        let (mut lo, mut hi, mut at) = (f64::INFINITY, f64::NEG_INFINITY, 0);
        for (k, p) in img.data.chunks(img.channels).enumerate() {
            let l = crate::tonemap::luminance(p);
            lo = lo.min(p.iter().copied().fold(f64::INFINITY, f64::min));
            if l > hi {
                hi = l;
                at = k;
            }
        }
        (lo, hi, at % img.width, at / img.width)
    }

    #[test]
    fn real_blender_envmaps() {
        let dir = data_dir().join("envmaps/blender");
        // two of the six Blender environments, the ones copied into the repository: an outdoor map with a sun
        // (asserted below) and a soft indoor one; the other four are the same format and decoder path
        for name in ["city", "studio"] {
            let path = dir.join(format!("{name}.exr"));
            let img = EnvImage::load(&path, EnvImage::projection_default_for(&path)).unwrap();
            assert_eq!((img.width, img.height, img.channels), (1024, 512, 3));
            assert!(img.data.iter().all(|v| v.is_finite()));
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
        let img = EnvImage::load(&path, EnvImage::projection_default_for(&path)).unwrap();
        assert_eq!((img.width, img.height, img.channels), (512, 256, 3));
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
            let img = EnvImage::load(&path, Projection::Matcap).unwrap();
            assert_eq!((img.width, img.height, img.channels), (512, 512, 3));
            assert!(img.data.iter().all(|v| v.is_finite()));
            let s = img.to_samples();
            let total: f64 = s.weights().iter().sum();
            assert!((total - TAU).abs() < 1e-10);
            // what is outside the disk in the file (the corners)
            let corner = &img.data[..3];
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
        let img = EnvImage::load(&path, Projection::Matcap).unwrap();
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
            let k = (row * img.width + col) * 3;
            let n = [0, 1, 2].map(|c| 2.0 * srgb(img.data[k + c]) - 1.0);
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
            let img = EnvImage::load(&path, EnvImage::projection_default_for(&path)).unwrap();
            assert!(img.data.iter().all(|v| v.is_finite()));
            let (lo, hi, col, row) = stats(&img);
            let d = img.direction(col, row).unwrap();
            let sun = rad_sun(&dir.join(rad));
            let err = angle(d, sun).to_degrees();
            let pixel = 360.0 / img.width as f64;
            println!(
                "{hdr} ({}x{}): min {lo:.4}, max luminance {hi:.4e} at (col {col}, row {row}) -> \
                 [{:.4}, {:.4}, {:.4}]; {rad} sun [{:.4}, {:.4}, {:.4}]; {err:.3} deg apart (pixel {pixel:.3} deg)",
                img.width, img.height, d[0], d[1], d[2], sun[0], sun[1], sun[2]
            );
            assert!(err < 1.5 * pixel, "{hdr}: {err} deg");
            // and under Blender's convention it would not be there
            let other = EnvImage {
                projection: Projection::Equirect(EquirectConvention::blender()),
                ..img.clone()
            };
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
            let e = EnvImage::decode(bytes, format, p, &limits).unwrap_err();
            assert_eq!(
                e,
                ImageError::TooLarge {
                    width: 100_000,
                    height: 100_000,
                    channels,
                    max_pixels: 1 << 27
                }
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
            assert_eq!(EnvImage::load(&path, p).unwrap_err(), e);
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
        let e = EnvImage::decode(&png, ImageFormat::Png, p, &limits).unwrap_err();
        assert!(
            matches!(
                e,
                ImageError::TooLarge {
                    width: 100_000,
                    height: 100_000,
                    channels: 3,
                    ..
                }
            ),
            "{e:?}"
        );
        // within the limit, the missing data is a decoding error
        let e = EnvImage::decode(&exr_header(64, 32), ImageFormat::Exr, p, &limits).unwrap_err();
        assert!(matches!(e, ImageError::Decode(_)), "{e:?}");
        // a smaller limit refuses a real file
        let city = data_dir().join("envmaps/blender/city.exr");
        let small = ReadLimits {
            max_pixels: 1024 * 512 - 1,
            ..limits
        };
        assert!(matches!(
            EnvImage::load_with(&city, p, &small),
            Err(ImageError::TooLarge {
                width: 1024,
                height: 512,
                ..
            })
        ));
        let exact = ReadLimits {
            max_pixels: 1024 * 512,
            ..limits
        };
        assert!(EnvImage::load_with(&city, p, &exact).is_ok());
        // more channels than 4 count against the limit
        assert_eq!(
            check_size(
                100,
                100,
                9,
                &ReadLimits {
                    max_pixels: 20_000,
                    ..limits
                }
            ),
            Err(ImageError::TooLarge {
                width: 100,
                height: 100,
                channels: 9,
                max_pixels: 20_000
            })
        );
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
                let p = EnvImage::projection_default_for(&path);
                let img = EnvImage::decode(&bytes, format, p, &ReadLimits::DEFAULT).unwrap();
                assert!(img.width * img.height <= 1 << 19, "{}", path.display());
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
            let result = EnvImage::decode(&png, ImageFormat::Png, p, &ReadLimits::DEFAULT);
            assert_eq!(result.is_ok(), ok, "{palette:?}: {result:?}");
            if !ok {
                assert!(
                    matches!(result, Err(ImageError::Decode(ref m)) if m.contains("PLTE")),
                    "{result:?}"
                );
            }
        }
        let crash = include_bytes!("../../../fuzz/corpus/decode_png/crash-plte-length-1.png");
        assert!(matches!(
            EnvImage::decode(crash, ImageFormat::Png, p, &ReadLimits::DEFAULT),
            Err(ImageError::Decode(_))
        ));
    }
}
