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
//! Files (OpenEXR, Radiance RGBE, PNG) are read and written by the `sfr-io` crate; this module is only the
//! geometry and needs no dependency.
//!
//! ```
//! use sfr_core::image::{EnvImage, EquirectConvention, Projection};
//! // a constant 8 x 4 environment: the weights of its samples integrate the constant over the sphere
//! let env = EnvImage::new(8, 4, 1, vec![1.0; 32], Projection::Equirect(EquirectConvention::radiance()))?;
//! let samples = env.to_samples()?;
//! let total: f64 = samples.weights().iter().sum();
//! assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-12);
//!
//! // a matcap: only the pixels that meet the unit disk are samples
//! let matcap = EnvImage::new(8, 8, 1, vec![1.0; 64], Projection::Matcap)?;
//! assert_eq!(matcap.direction(0, 0), None); // the corner pixel lies outside the disk
//! assert_eq!(matcap.solid_angle(0, 0), 0.0);
//! let n = matcap.sample_pixels().len();
//! assert!(n > 50 && n < 64);
//! let total: f64 = matcap.to_samples()?.weights().iter().sum();
//! assert!((total - 2.0 * std::f64::consts::PI).abs() < 1e-13);
//! # Ok::<(), sfr_core::image::ImageError>(())
//! ```

use core::f64::consts::{FRAC_PI_2, PI, TAU};
use core::fmt;

use crate::{SampleError, Samples};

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

/// Why an image could not be built or turned into samples. `Display` is one line.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ImageError {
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
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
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
        }
    }
}

impl std::error::Error for ImageError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ImageError::Samples(e) => Some(e),
            _ => None,
        }
    }
}

impl From<SampleError> for ImageError {
    fn from(e: SampleError) -> ImageError {
        ImageError::Samples(e)
    }
}

/// A pixel grid with a projection: environment map or matcap.
///
/// The values are row-major, row 0 at the top, [`EnvImage::channels`] values per pixel (RGB = 3; 1 channel is
/// allowed). Built by [`EnvImage::new`] (and so by `sfr-io`'s readers), which checks the sizes, so every
/// method works on any value of the type; the values can be changed in place ([`EnvImage::data_mut`]), the
/// sizes cannot.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvImage {
    width: usize,
    height: usize,
    channels: usize,
    /// `width * height * channels` values, row-major, row 0 at the top.
    data: Vec<f64>,
    projection: Projection,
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

    /// Pixels per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Values per pixel.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Pixel to direction.
    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// The `width · height · channels` values, row-major, row 0 at the top.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// The values, to change in place (their count is fixed). [`EnvImage::to_samples`] checks that they are
    /// finite.
    pub fn data_mut(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// The values, consuming the image.
    pub fn into_data(self) -> Vec<f64> {
        self.data
    }

    /// The values of pixel `(col, row)` (one per channel), or `None` outside the image.
    ///
    /// ```
    /// use sfr_core::image::{EnvImage, EquirectConvention, Projection};
    /// // 2x1 RGB, row-major: pixel (1, 0) holds the last three values
    /// let data = vec![0.0, 0.1, 0.2, 1.0, 1.1, 1.2];
    /// let im = EnvImage::new(2, 1, 3, data, Projection::Equirect(EquirectConvention::blender()))?;
    /// assert_eq!(im.pixel_values(1, 0), Some(&[1.0, 1.1, 1.2][..]));
    /// assert_eq!(im.pixel_values(2, 0), None);
    /// # Ok::<(), sfr_core::image::ImageError>(())
    /// ```
    pub fn pixel_values(&self, col: usize, row: usize) -> Option<&[f64]> {
        if col >= self.width || row >= self.height {
            return None;
        }
        let k = (row * self.width + col) * self.channels;
        Some(&self.data[k..k + self.channels])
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
    /// Fails when `channels` is not in 1..=4 (the limit of [`Samples`]), when a value is not finite, or when no
    /// pixel lies in the domain.
    pub fn to_samples(&self) -> Result<Samples, ImageError> {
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
        rows_flat_map(self.height, |row| {
            (0..self.width)
                .filter_map(move |col| self.pixel(col, row).map(|(d, w)| (col, row, d, w)))
        })
    }

    /// Pixels with positive solid angle (row-major, one per pixel): all of an equirect image, the pixels that
    /// meet the unit disk in a matcap.
    pub fn domain_mask(&self) -> Vec<bool> {
        rows_flat_map(self.height, |row| {
            (0..self.width).map(move |col| self.solid_angle(col, row) > 0.0)
        })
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
    /// zero and pixels outside the domain stay zero. Rows are evaluated in parallel (rayon) with the `parallel`
    /// feature, in order without it.
    ///
    /// ```
    /// use sfr_core::image::{EnvImage, EquirectConvention, Projection};
    /// let env = EnvImage::new(16, 8, 3, vec![0.0; 384], Projection::Equirect(EquirectConvention::radiance()))?;
    /// let z = env.render(1, |d, out| out[0] = d[2]);
    /// assert!(z.data()[0] > 0.9 && z.data()[16 * 8 - 1] < -0.9); // top row looks up, bottom row down
    /// # Ok::<(), sfr_core::image::ImageError>(())
    /// ```
    pub fn render(&self, channels: usize, f: impl Fn([f64; 3], &mut [f64]) + Sync) -> EnvImage {
        let mut out = self.like(channels);
        if channels == 0 || self.width == 0 {
            return out;
        }
        for_each_row(&mut out.data, self.width * channels, |row, line| {
            for (col, px) in line.chunks_exact_mut(channels).enumerate() {
                if let Some(d) = self.direction(col, row) {
                    f(d, px);
                }
            }
        });
        out
    }
}

/// `f(row)` for rows `0..height`, flattened in row order: in parallel with the `parallel` feature.
fn rows_flat_map<T: Send, I: Iterator<Item = T>>(
    height: usize,
    f: impl Fn(usize) -> I + Sync + Send,
) -> Vec<T> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        (0..height).into_par_iter().flat_map_iter(f).collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        (0..height).flat_map(f).collect()
    }
}

/// `f(row, line)` for each line of `row_len` values of `data`: in parallel with the `parallel` feature.
fn for_each_row(data: &mut [f64], row_len: usize, f: impl Fn(usize, &mut [f64]) + Sync + Send) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        data.par_chunks_mut(row_len)
            .enumerate()
            .for_each(|(row, line)| f(row, line));
    }
    #[cfg(not(feature = "parallel"))]
    {
        data.chunks_mut(row_len)
            .enumerate()
            .for_each(|(row, line)| f(row, line));
    }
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
        let s = img.to_samples().unwrap();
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
        let bad = EnvImage::new(6, 6, 5, vec![0.0; 180], Projection::Matcap).unwrap();
        assert!(matches!(bad.to_samples(), Err(ImageError::Samples(_))));
        let mut nan = img.clone();
        nan.data_mut()[7] = f64::NAN;
        assert!(matches!(nan.to_samples(), Err(ImageError::Samples(_))));
        assert!(matches!(
            EnvImage::new(2, 2, 1, vec![0.0, f64::NAN, 0.0, 0.0], Projection::Matcap),
            Err(ImageError::NonFinite { col: 1, row: 0 })
        ));
    }
}
