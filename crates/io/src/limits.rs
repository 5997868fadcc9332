//! How much a reader may take from its input before it refuses: image sizes claimed by headers, CSV line
//! lengths. Every reader checks the claim before it allocates anything proportional to it.

/// Bounds on what the input readers accept ([`crate::image::load_with`],
/// [`crate::image::decode`], [`crate::samples::read_csv_with`]). Input beyond a bound is a typed
/// error naming the claim and the bound, returned before any allocation proportional to the claim.
///
/// The defaults ([`ReadLimits::DEFAULT`]) take every real map of the shared data (the largest is 1024 x 512,
/// `2^19` pixels) with a margin of 256 and refuse what would exhaust a workstation:
///
/// - `max_pixels = 2^27` (134 217 728 pixels: a 16384 x 8192 "16K" panorama, or a 11585 x 11585 matcap).
///   Loading costs about 36 bytes a pixel (the decoder's `f32` samples and the image's `f64` values, 3
///   channels), so a hostile header at the bound makes a reader allocate at most about 5 GB before it finds
///   the data missing, rather than the 120 GB of a `100000 x 100000` claim. An EXR may also carry at most
///   `4 · max_pixels` channel samples in total (RGBA at the bound), since the reader decodes every channel
///   before it picks `R,G,B`.
/// - `max_line_bytes = 65536`: a CSV sample row `x,y,z,r,g,b,weight` with 17 significant digits per number is
///   under 200 bytes; a line longer than 64 KiB (without its line ending) is refused, and a reader never
///   buffers more than that of one line, so a file without line breaks cannot exhaust memory.
///
/// Raise a bound for larger inputs by building the struct (its fields are public):
///
/// ```
/// use sfr_io::ReadLimits;
/// let big = ReadLimits { max_pixels: 1 << 30, ..ReadLimits::default() };
/// assert_eq!(big.max_line_bytes, 65536);
/// assert_eq!(ReadLimits::default(), ReadLimits::DEFAULT);
/// assert_eq!(ReadLimits::DEFAULT.max_pixels, 1 << 27);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ReadLimits {
    /// The largest `width × height` an image reader accepts.
    pub max_pixels: u64,
    /// The longest CSV line, in bytes without its line ending (`\n` or `\r\n`).
    pub max_line_bytes: usize,
}

impl ReadLimits {
    /// The defaults: `2^27` pixels, 64 KiB lines (see [`ReadLimits`] for why).
    pub const DEFAULT: ReadLimits = ReadLimits {
        max_pixels: 1 << 27,
        max_line_bytes: 1 << 16,
    };
}

impl Default for ReadLimits {
    fn default() -> ReadLimits {
        ReadLimits::DEFAULT
    }
}
