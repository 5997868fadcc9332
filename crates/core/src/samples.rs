//! Weighted samples of a spherical function: directions, values with one or more channels, weights.

use core::fmt;
use std::io::{BufRead, Read};
use std::path::Path;

use crate::ReadLimits;

/// Why a sample set is rejected.
#[derive(Clone, Debug, PartialEq)]
pub enum SampleError {
    /// The set has no sample.
    Empty,
    /// `values.len()` is not `dirs.len() * channels`, or `weights.len() != dirs.len()`.
    LengthMismatch {
        /// What the lengths should have been.
        expected: usize,
        /// What they were.
        got: usize,
    },
    /// Channels must be 1..=4.
    BadChannelCount(usize),
    /// Sample `index` has a zero or non-finite direction.
    BadDirection {
        /// Position of the sample.
        index: usize,
    },
    /// Sample `index` has a non-finite value.
    NonFiniteValue {
        /// Position of the sample.
        index: usize,
    },
    /// Sample `index` has a negative or non-finite weight.
    BadWeight {
        /// Position of the sample.
        index: usize,
        /// The weight.
        weight: f64,
    },
    /// Every weight is zero.
    AllZeroWeights,
    /// A CSV line could not be read.
    Csv {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The file could not be read.
    Io(String),
    /// A CSV line is longer than [`ReadLimits::max_line_bytes`] (it was not read further).
    LineTooLong {
        /// 1-based line number.
        line: usize,
        /// The limit, in bytes without the line ending.
        max_line_bytes: usize,
    },
    /// Sample `index` is not pixel `index` of the latitude-longitude grid it was said to lie on (direction
    /// off by more than 1e-12, or another weight), or the grid has another number of pixels.
    NotOnGrid {
        /// Position of the first sample that differs (the grid's pixel count if the counts differ).
        index: usize,
    },
}

impl fmt::Display for SampleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SampleError::Empty => f.write_str("the sample set is empty"),
            SampleError::LengthMismatch { expected, got } => {
                write!(
                    f,
                    "sample arrays have inconsistent lengths (expected {expected}, got {got})"
                )
            }
            SampleError::BadChannelCount(c) => write!(f, "{c} channels; 1 to 4 are supported"),
            SampleError::BadDirection { index } => {
                write!(f, "sample {index} has a zero or non-finite direction")
            }
            SampleError::NonFiniteValue { index } => {
                write!(f, "sample {index} has a non-finite value")
            }
            SampleError::BadWeight { index, weight } => {
                write!(
                    f,
                    "sample {index} has weight {weight}; weights must be finite and >= 0"
                )
            }
            SampleError::AllZeroWeights => f.write_str("all sample weights are zero"),
            SampleError::Csv { line, message } => write!(f, "CSV line {line}: {message}"),
            SampleError::Io(e) => write!(f, "{e}"),
            SampleError::LineTooLong {
                line,
                max_line_bytes,
            } => write!(
                f,
                "CSV line {line} is longer than {max_line_bytes} bytes (ReadLimits::max_line_bytes)"
            ),
            SampleError::NotOnGrid { index } => {
                write!(
                    f,
                    "sample {index} is not the matching pixel of the latitude-longitude grid"
                )
            }
        }
    }
}

impl std::error::Error for SampleError {}

/// A validated set of weighted samples: unit directions, `channels` values per sample (row-major), weights >= 0
/// not all zero. Weights are solid angles for samples taken from an image (so sums approximate integrals) and 1
/// for plain sample sets.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    dirs: Vec<[f64; 3]>,
    values: Vec<f64>,
    channels: usize,
    weights: Vec<f64>,
    /// The grid the samples are the pixels of, row by row, if they are (projection then separates variables).
    lat_long: Option<crate::LatLong>,
}

impl Samples {
    /// Validates and builds a sample set; directions are normalized, missing weights are 1.
    ///
    /// ```
    /// use sfr_core::Samples;
    /// let s = Samples::new(vec![[0.0, 0.0, 2.0]], vec![1.5], 1, None).unwrap();
    /// assert_eq!(s.dirs()[0], [0.0, 0.0, 1.0]);
    /// assert!(Samples::new(vec![], vec![], 1, None).is_err());
    /// ```
    pub fn new(
        dirs: Vec<[f64; 3]>,
        values: Vec<f64>,
        channels: usize,
        weights: Option<Vec<f64>>,
    ) -> Result<Samples, SampleError> {
        if !(1..=4).contains(&channels) {
            return Err(SampleError::BadChannelCount(channels));
        }
        if dirs.is_empty() {
            return Err(SampleError::Empty);
        }
        if values.len() != dirs.len() * channels {
            return Err(SampleError::LengthMismatch {
                expected: dirs.len() * channels,
                got: values.len(),
            });
        }
        let weights = weights.unwrap_or_else(|| vec![1.0; dirs.len()]);
        if weights.len() != dirs.len() {
            return Err(SampleError::LengthMismatch {
                expected: dirs.len(),
                got: weights.len(),
            });
        }
        let mut dirs = dirs;
        for (index, d) in dirs.iter_mut().enumerate() {
            // the rule of `sfr_core::unit_direction`: finite and not all zero, whatever the magnitude
            *d = crate::direction::normalize(*d).ok_or(SampleError::BadDirection { index })?;
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(SampleError::NonFiniteValue {
                index: i / channels,
            });
        }
        if let Some((index, &weight)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
        {
            return Err(SampleError::BadWeight { index, weight });
        }
        if weights.iter().all(|&w| w == 0.0) {
            return Err(SampleError::AllZeroWeights);
        }
        Ok(Samples {
            dirs,
            values,
            channels,
            weights,
            lat_long: None,
        })
    }

    /// Reads `x,y,z,value[,g,b][,weight]` with a header line naming the columns: `x,y,z` then either `value`
    /// or `r,g,b` (or any 1..=4 value columns), and optionally a last column named `weight`; with the default
    /// [`ReadLimits`] ([`Samples::from_csv_with`]).
    pub fn from_csv_path(path: impl AsRef<Path>) -> Result<Samples, SampleError> {
        let path = path.as_ref();
        let file = std::fs::File::open(path)
            .map_err(|e| SampleError::Io(format!("{}: {e}", path.display())))?;
        Samples::from_csv(std::io::BufReader::new(file))
    }

    /// [`Samples::from_csv_path`] from any reader, with the default [`ReadLimits`].
    pub fn from_csv(reader: impl BufRead) -> Result<Samples, SampleError> {
        Samples::from_csv_with(reader, &ReadLimits::default())
    }

    /// [`Samples::from_csv`] with explicit limits: a line longer than `limits.max_line_bytes` (without its
    /// `\n` or `\r\n`) is [`SampleError::LineTooLong`], and no more than that (plus 2 bytes) of one line is
    /// ever buffered, so input without line breaks cannot exhaust memory. Lines must be UTF-8; a leading
    /// UTF-8 byte order mark is skipped; blank lines are ignored; fields may have spaces around them. Every
    /// direction must be finite and not all zero (any magnitude: [`crate::unit_direction`]'s rule), every value
    /// and weight finite, weights `>= 0`.
    ///
    /// ```
    /// use sfr_core::{ReadLimits, SampleError, Samples};
    /// let csv = "\u{feff}x,y,z,value\r\n1e308,1e308,1e308,2\r\n\r\n1e-320,0,0,3\n";
    /// let s = Samples::from_csv_with(csv.as_bytes(), &ReadLimits::default())?;
    /// assert_eq!((s.len(), s.dirs()[1]), (2, [1.0, 0.0, 0.0]));
    /// let tight = ReadLimits { max_line_bytes: 12, ..ReadLimits::default() };
    /// assert_eq!(
    ///     Samples::from_csv_with("x,y,z,value\n0.5,0.5,0.5,1.25\n".as_bytes(), &tight),
    ///     Err(SampleError::LineTooLong { line: 2, max_line_bytes: 12 })
    /// );
    /// # Ok::<(), SampleError>(())
    /// ```
    pub fn from_csv_with(
        reader: impl BufRead,
        limits: &ReadLimits,
    ) -> Result<Samples, SampleError> {
        let mut lines = CsvLines {
            reader,
            max: limits.max_line_bytes,
            buf: Vec::new(),
            number: 0,
        };
        let (header_line, names) = loop {
            match lines.next_line()? {
                None => return Err(SampleError::Empty),
                Some((i, line)) => {
                    if !line.trim().is_empty() {
                        let names: Vec<String> = line
                            .split(',')
                            .map(|s| s.trim().to_ascii_lowercase())
                            .collect();
                        break (i, names);
                    }
                }
            }
        };
        if names.len() < 4 || names[..3] != ["x", "y", "z"] {
            return Err(SampleError::Csv {
                line: header_line,
                message: "header must start with x,y,z".into(),
            });
        }
        let has_weight = names.last().is_some_and(|n| n == "weight");
        let channels = names.len() - 3 - usize::from(has_weight);
        if !(1..=4).contains(&channels) {
            return Err(SampleError::BadChannelCount(channels));
        }
        let (mut dirs, mut values, mut weights) = (Vec::new(), Vec::new(), Vec::new());
        let mut nums = Vec::with_capacity(names.len());
        while let Some((i, line)) = lines.next_line()? {
            if line.trim().is_empty() {
                continue;
            }
            let count = line.split(',').count();
            if count != names.len() {
                return Err(SampleError::Csv {
                    line: i,
                    message: format!("{count} fields, the header has {}", names.len()),
                });
            }
            nums.clear();
            for f in line.split(',').map(str::trim) {
                nums.push(f.parse::<f64>().map_err(|_| SampleError::Csv {
                    line: i,
                    message: format!("'{}' is not a number", crate::direction::shorten(f)),
                })?);
            }
            dirs.push([nums[0], nums[1], nums[2]]);
            values.extend_from_slice(&nums[3..3 + channels]);
            if has_weight {
                weights.push(nums[3 + channels]);
            }
        }
        Samples::new(dirs, values, channels, has_weight.then_some(weights))
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// Always false: a validated set has at least one sample.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Unit directions.
    pub fn dirs(&self) -> &[[f64; 3]] {
        &self.dirs
    }

    /// Values, `channels()` per sample.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Values per sample.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Weights (solid angles for image samples).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The same samples, known to be the pixels of `grid` row by row: sample `j · columns + i` at direction
    /// `(sin θ_j cos φ_i, sin θ_j sin φ_i, cos θ_j)` (to 1e-12) with weight `row_weights[j]`. Fitting by
    /// projection then uses [`crate::Basis::project_lat_long`]. Errors with [`SampleError::NotOnGrid`] if not.
    ///
    /// ```
    /// use sfr_core::{LatLong, Samples};
    /// let g = LatLong::equirect(4, 2).unwrap();
    /// let mut dirs = Vec::new();
    /// for &t in g.theta() {
    ///     for &p in g.phi() {
    ///         dirs.push([t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]);
    ///     }
    /// }
    /// let w: Vec<f64> = (0..8).map(|i| g.row_weights()[i / 4]).collect();
    /// let s = Samples::new(dirs, vec![1.0; 8], 1, Some(w)).unwrap().on_lat_long(g).unwrap();
    /// assert!(s.lat_long().is_some());
    /// ```
    pub fn on_lat_long(mut self, grid: crate::LatLong) -> Result<Samples, SampleError> {
        if grid.len() != self.len() {
            return Err(SampleError::NotOnGrid {
                index: grid.len().min(self.len()),
            });
        }
        let columns = grid.phi().len();
        let azimuths: Vec<(f64, f64)> = grid.phi().iter().map(|p| p.sin_cos()).collect();
        for (j, (&theta, &w)) in grid.theta().iter().zip(grid.row_weights()).enumerate() {
            let (st, ct) = theta.sin_cos();
            for (i, &(sp, cp)) in azimuths.iter().enumerate() {
                let index = j * columns + i;
                let d = self.dirs[index];
                let want = [st * cp, st * sp, ct];
                if self.weights[index] != w || (0..3).any(|c| (d[c] - want[c]).abs() > 1e-12) {
                    return Err(SampleError::NotOnGrid { index });
                }
            }
        }
        self.lat_long = Some(grid);
        Ok(self)
    }

    /// The latitude-longitude grid these samples are the pixels of, if [`Samples::on_lat_long`] said so.
    pub fn lat_long(&self) -> Option<&crate::LatLong> {
        self.lat_long.as_ref()
    }

    /// The same samples with every negative value set to 0, and how many values were negative (EM fits
    /// non-negative functions; images decoded from lossy EXR carry small negative ringing).
    ///
    /// ```
    /// use sfr_core::Samples;
    /// let s = Samples::new(vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], vec![-0.5, 2.0], 1, None).unwrap();
    /// let (clamped, negative) = s.clamp_negative();
    /// assert_eq!((clamped.values(), negative), (&[0.0, 2.0][..], 1));
    /// ```
    pub fn clamp_negative(&self) -> (Samples, usize) {
        let mut out = self.clone();
        let mut negative = 0;
        for v in &mut out.values {
            if *v < 0.0 {
                *v = 0.0;
                negative += 1;
            }
        }
        (out, negative)
    }
}

/// The lines of a CSV input, each read through a `take` bound so that at most `max + 2` bytes of one line are
/// ever buffered.
struct CsvLines<R> {
    reader: R,
    max: usize,
    buf: Vec<u8>,
    /// 1-based number of the last line read.
    number: usize,
}

impl<R: BufRead> CsvLines<R> {
    /// The next line (its 1-based number and its text without `\n`, `\r\n` or a leading byte order mark),
    /// `None` at the end of the input.
    fn next_line(&mut self) -> Result<Option<(usize, &str)>, SampleError> {
        self.buf.clear();
        // the line, its `\r\n`, and nothing more
        let bound = u64::try_from(self.max)
            .unwrap_or(u64::MAX)
            .saturating_add(2);
        let n = (&mut self.reader)
            .take(bound)
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| SampleError::Io(e.to_string()))?;
        if n == 0 {
            return Ok(None);
        }
        self.number += 1;
        let mut line = self.buf.as_slice();
        if let Some(rest) = line.strip_suffix(b"\n") {
            line = rest;
        }
        if let Some(rest) = line.strip_suffix(b"\r") {
            line = rest;
        }
        if line.len() > self.max {
            return Err(SampleError::LineTooLong {
                line: self.number,
                max_line_bytes: self.max,
            });
        }
        if self.number == 1
            && let Some(rest) = line.strip_prefix(b"\xef\xbb\xbf")
        {
            line = rest;
        }
        let text = std::str::from_utf8(line).map_err(|_| SampleError::Csv {
            line: self.number,
            message: "not UTF-8 text".into(),
        })?;
        Ok(Some((self.number, text)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_and_errors() {
        let s =
            Samples::from_csv("x,y,z,r,g,b,weight\n0,0,1,1,2,3,0.5\n1,0,0,4,5,6,1\n".as_bytes())
                .unwrap();
        assert_eq!((s.len(), s.channels()), (2, 3));
        assert_eq!(s.values(), &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(s.weights(), &[0.5, 1.0]);
        let s = Samples::from_csv("x,y,z,value\n0,0,1,7\n".as_bytes()).unwrap();
        assert_eq!((s.channels(), s.weights()), (1, &[1.0][..]));
        for bad in [
            "",
            "a,b,c,d\n",
            "x,y,z,value\n0,0,1\n",
            "x,y,z,value\n0,0,0,1\n",
            "x,y,z,value\n0,0,1,nan\n",
            "x,y,z,value,weight\n0,0,1,1,-1\n",
            "x,y,z,value,weight\n0,0,1,1,0\n",
            "x,y,z,value\n0,0,1,abc\n",
            "x,y,z,value\n",
        ] {
            assert!(Samples::from_csv(bad.as_bytes()).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn csv_without_line_breaks_is_refused_after_the_limit() {
        // an endless line (an infinite reader): refused, not read until memory runs out
        let endless = std::io::BufReader::new(std::io::repeat(b'7'));
        assert_eq!(
            Samples::from_csv(endless),
            Err(SampleError::LineTooLong {
                line: 1,
                max_line_bytes: ReadLimits::DEFAULT.max_line_bytes
            })
        );
        let rows = std::io::BufReader::new(
            "x,y,z,value\n0,0,1,"
                .as_bytes()
                .chain(std::io::repeat(b'1')),
        );
        let e = Samples::from_csv(rows).unwrap_err();
        assert_eq!(
            e,
            SampleError::LineTooLong {
                line: 2,
                max_line_bytes: 65536
            }
        );
        assert!(e.to_string().contains("line 2") && e.to_string().contains("65536"));
        // a line of exactly the limit is read, with either line ending, and at the end without one
        let limits = ReadLimits {
            max_line_bytes: 11,
            ..ReadLimits::DEFAULT
        };
        for csv in [
            "x,y,z,value\n0,0,1,1.5\n",
            "x,y,z,value\r\n0,0,1,01.5\r\n",
            "x,y,z,value\r\n0,0,1,1.5",
            "x,y,z,value\n0,0,1,001.5\r",
        ] {
            let s = Samples::from_csv_with(csv.as_bytes(), &limits).unwrap();
            assert_eq!(s.values(), &[1.5], "{csv:?}");
        }
        for (csv, line) in [
            ("x,y,z,value \n0,0,1,1.5\n", 1),
            ("x,y,z,value\n0,0,1,0001.5\r\n", 2),
            ("x,y,z,value\n\n0,0,1,001.50", 3),
        ] {
            assert_eq!(
                Samples::from_csv_with(csv.as_bytes(), &limits),
                Err(SampleError::LineTooLong {
                    line,
                    max_line_bytes: 11
                }),
                "{csv:?}"
            );
        }
    }

    #[test]
    fn csv_bom_extreme_directions_and_bad_text() {
        let s = Samples::from_csv("\u{feff}x,y,z,value\n0,0,1,7\n".as_bytes()).unwrap();
        assert_eq!(s.values(), &[7.0]);
        // a BOM elsewhere is not a header
        assert!(Samples::from_csv("\n\u{feff}x,y,z,value\n0,0,1,7\n".as_bytes()).is_err());
        // finite nonzero directions of any magnitude
        let s = Samples::from_csv(
            "x,y,z,value\n1e308,1e308,1e308,1\n1e-320,0,0,2\n-5e-324,0,0,3\n0,-1.7976931348623157e308,0,4\n"
                .as_bytes(),
        )
        .unwrap();
        let r = 1.0 / 3f64.sqrt();
        assert!(s.dirs()[0].iter().all(|c| (c - r).abs() < 1e-15));
        assert_eq!(
            &s.dirs()[1..],
            &[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
        );
        // and the same rule as the direction parser
        for d in ["0,0,0", "0,0,1e999", "nan,0,1", "inf,0,0"] {
            let csv = format!("x,y,z,value\n{d},1\n");
            let from_csv = Samples::from_csv(csv.as_bytes()).is_ok();
            assert_eq!(from_csv, crate::parse_direction(d).is_ok(), "{d}");
            assert!(!from_csv, "{d}");
        }
        // not UTF-8: a typed error with the line
        assert_eq!(
            Samples::from_csv(&b"x,y,z,value\n0,0,1,\xff\n"[..]),
            Err(SampleError::Csv {
                line: 2,
                message: "not UTF-8 text".into()
            })
        );
        // a long bad field is not echoed whole
        let long = format!("x,y,z,value\n0,0,1,{}\n", "a".repeat(5000));
        let e = Samples::from_csv(long.as_bytes()).unwrap_err().to_string();
        assert!(e.len() < 100, "{e}");
    }
}
