//! The sample CSV format: `x,y,z,value` (or `x,y,z,r,g,b`, any 1..=4 value columns) and an optional last
//! `weight` column, a header line naming them; read into [`Samples`] within [`ReadLimits`].

use crate::ReadLimits;
use core::fmt;
use sfr_core::text::shorten;
use sfr_core::{SampleError, Samples};
use std::io::{BufRead, Read};
use std::path::Path;

/// Why a sample CSV was rejected. `Display` is one line.
#[derive(Debug)]
#[non_exhaustive]
pub enum CsvError {
    /// The file could not be opened or read.
    Io {
        /// The file (or `"input"` for a reader).
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A line is not valid CSV of the expected shape.
    Syntax {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A line is longer than [`ReadLimits::max_line_bytes`] (it was not read further).
    LineTooLong {
        /// 1-based line number.
        line: usize,
        /// The limit, in bytes without the line ending.
        max_line_bytes: usize,
    },
    /// The rows are not a valid sample set (no row, bad direction, value or weight).
    Samples(SampleError),
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CsvError::Io { path, source } => write!(f, "{path}: {source}"),
            CsvError::Syntax { line, message } => write!(f, "CSV line {line}: {message}"),
            CsvError::LineTooLong {
                line,
                max_line_bytes,
            } => write!(
                f,
                "CSV line {line} is longer than {max_line_bytes} bytes (ReadLimits::max_line_bytes)"
            ),
            CsvError::Samples(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for CsvError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CsvError::Io { source, .. } => Some(source),
            CsvError::Samples(e) => Some(e),
            _ => None,
        }
    }
}

/// Equal when of the same variant with equal fields; I/O errors compare by path, kind and message.
impl PartialEq for CsvError {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (CsvError::Io { path: p, source: s }, CsvError::Io { path: q, source: t }) => {
                p == q && s.kind() == t.kind() && s.to_string() == t.to_string()
            }
            (
                CsvError::Syntax {
                    line: a,
                    message: m,
                },
                CsvError::Syntax {
                    line: b,
                    message: n,
                },
            ) => a == b && m == n,
            (
                CsvError::LineTooLong {
                    line: a,
                    max_line_bytes: m,
                },
                CsvError::LineTooLong {
                    line: b,
                    max_line_bytes: n,
                },
            ) => a == b && m == n,
            (CsvError::Samples(a), CsvError::Samples(b)) => a == b,
            _ => false,
        }
    }
}

impl From<SampleError> for CsvError {
    fn from(e: SampleError) -> Self {
        CsvError::Samples(e)
    }
}

/// Reads `x,y,z,value[,g,b][,weight]` with a header line naming the columns: `x,y,z` then either `value`
/// or `r,g,b` (or any 1..=4 value columns), and optionally a last column named `weight`; with the default
/// [`ReadLimits`] ([`read_csv_with`]).
pub fn read_csv_path(path: impl AsRef<Path>) -> Result<Samples, CsvError> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|source| CsvError::Io {
        path: path.display().to_string(),
        source,
    })?;
    read_csv(std::io::BufReader::new(file))
}

/// [`read_csv_path`] from any reader, with the default [`ReadLimits`].
pub fn read_csv(reader: impl BufRead) -> Result<Samples, CsvError> {
    read_csv_with(reader, &ReadLimits::default())
}

/// [`read_csv`] with explicit limits: a line longer than `limits.max_line_bytes` (without its
/// `\n` or `\r\n`) is [`CsvError::LineTooLong`], and no more than that (plus 2 bytes) of one line is
/// ever buffered, so input without line breaks cannot exhaust memory. Lines must be UTF-8; a leading
/// UTF-8 byte order mark is skipped; blank lines are ignored; fields may have spaces around them. Every
/// direction must be finite and not all zero (any magnitude: [`sfr_core::unit_direction`]'s rule), every value
/// and weight finite, weights `>= 0`.
///
/// ```
/// use sfr_io::ReadLimits;
/// use sfr_io::samples::{CsvError, read_csv_with};
/// let csv = "\u{feff}x,y,z,value\r\n1e308,1e308,1e308,2\r\n\r\n1e-320,0,0,3\n";
/// let s = read_csv_with(csv.as_bytes(), &ReadLimits::default())?;
/// assert_eq!((s.len(), s.dirs()[1]), (2, [1.0, 0.0, 0.0]));
/// let tight = ReadLimits { max_line_bytes: 12, ..ReadLimits::default() };
/// assert!(matches!(
///     read_csv_with("x,y,z,value\n0.5,0.5,0.5,1.25\n".as_bytes(), &tight),
///     Err(CsvError::LineTooLong { line: 2, max_line_bytes: 12 })
/// ));
/// # Ok::<(), CsvError>(())
/// ```
pub fn read_csv_with(reader: impl BufRead, limits: &ReadLimits) -> Result<Samples, CsvError> {
    let mut lines = CsvLines {
        reader,
        max: limits.max_line_bytes,
        buf: Vec::new(),
        number: 0,
    };
    let (header_line, names) = loop {
        match lines.next_line()? {
            None => return Err(SampleError::Empty.into()),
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
        return Err(CsvError::Syntax {
            line: header_line,
            message: "header must start with x,y,z".into(),
        });
    }
    let has_weight = names.last().is_some_and(|n| n == "weight");
    let channels = names.len() - 3 - usize::from(has_weight);
    if !(1..=4).contains(&channels) {
        return Err(SampleError::BadChannelCount(channels).into());
    }
    let (mut dirs, mut values, mut weights) = (Vec::new(), Vec::new(), Vec::new());
    let mut nums = Vec::with_capacity(names.len());
    while let Some((i, line)) = lines.next_line()? {
        if line.trim().is_empty() {
            continue;
        }
        let count = line.split(',').count();
        if count != names.len() {
            return Err(CsvError::Syntax {
                line: i,
                message: format!("{count} fields, the header has {}", names.len()),
            });
        }
        nums.clear();
        for f in line.split(',').map(str::trim) {
            nums.push(f.parse::<f64>().map_err(|_| CsvError::Syntax {
                line: i,
                message: format!("'{}' is not a number", shorten(f)),
            })?);
        }
        dirs.push([nums[0], nums[1], nums[2]]);
        values.extend_from_slice(&nums[3..3 + channels]);
        if has_weight {
            weights.push(nums[3 + channels]);
        }
    }
    Ok(Samples::new(
        dirs,
        values,
        channels,
        has_weight.then_some(weights),
    )?)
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
    fn next_line(&mut self) -> Result<Option<(usize, &str)>, CsvError> {
        self.buf.clear();
        // the line, its `\r\n`, and nothing more
        let bound = u64::try_from(self.max)
            .unwrap_or(u64::MAX)
            .saturating_add(2);
        let n = (&mut self.reader)
            .take(bound)
            .read_until(b'\n', &mut self.buf)
            .map_err(|source| CsvError::Io {
                path: "input".into(),
                source,
            })?;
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
            return Err(CsvError::LineTooLong {
                line: self.number,
                max_line_bytes: self.max,
            });
        }
        if self.number == 1
            && let Some(rest) = line.strip_prefix(b"\xef\xbb\xbf")
        {
            line = rest;
        }
        let text = std::str::from_utf8(line).map_err(|_| CsvError::Syntax {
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
            read_csv("x,y,z,r,g,b,weight\n0,0,1,1,2,3,0.5\n1,0,0,4,5,6,1\n".as_bytes()).unwrap();
        assert_eq!((s.len(), s.channels()), (2, 3));
        assert_eq!(s.values(), &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(s.weights(), &[0.5, 1.0]);
        let s = read_csv("x,y,z,value\n0,0,1,7\n".as_bytes()).unwrap();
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
            assert!(read_csv(bad.as_bytes()).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn csv_without_line_breaks_is_refused_after_the_limit() {
        // an endless line (an infinite reader): refused, not read until memory runs out
        let endless = std::io::BufReader::new(std::io::repeat(b'7'));
        assert_eq!(
            read_csv(endless),
            Err(CsvError::LineTooLong {
                line: 1,
                max_line_bytes: ReadLimits::DEFAULT.max_line_bytes
            })
        );
        let rows = std::io::BufReader::new(
            "x,y,z,value\n0,0,1,"
                .as_bytes()
                .chain(std::io::repeat(b'1')),
        );
        let e = read_csv(rows).unwrap_err();
        assert_eq!(
            e,
            CsvError::LineTooLong {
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
            let s = read_csv_with(csv.as_bytes(), &limits).unwrap();
            assert_eq!(s.values(), &[1.5], "{csv:?}");
        }
        for (csv, line) in [
            ("x,y,z,value \n0,0,1,1.5\n", 1),
            ("x,y,z,value\n0,0,1,0001.5\r\n", 2),
            ("x,y,z,value\n\n0,0,1,001.50", 3),
        ] {
            assert_eq!(
                read_csv_with(csv.as_bytes(), &limits),
                Err(CsvError::LineTooLong {
                    line,
                    max_line_bytes: 11
                }),
                "{csv:?}"
            );
        }
    }

    #[test]
    fn csv_bom_extreme_directions_and_bad_text() {
        let s = read_csv("\u{feff}x,y,z,value\n0,0,1,7\n".as_bytes()).unwrap();
        assert_eq!(s.values(), &[7.0]);
        // a BOM elsewhere is not a header
        assert!(read_csv("\n\u{feff}x,y,z,value\n0,0,1,7\n".as_bytes()).is_err());
        // finite nonzero directions of any magnitude
        let s = read_csv(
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
            let from_csv = read_csv(csv.as_bytes()).is_ok();
            assert_eq!(from_csv, sfr_core::parse_direction(d).is_ok(), "{d}");
            assert!(!from_csv, "{d}");
        }
        // not UTF-8: a typed error with the line
        assert_eq!(
            read_csv(&b"x,y,z,value\n0,0,1,\xff\n"[..]),
            Err(CsvError::Syntax {
                line: 2,
                message: "not UTF-8 text".into()
            })
        );
        // a long bad field is not echoed whole
        let long = format!("x,y,z,value\n0,0,1,{}\n", "a".repeat(5000));
        let e = read_csv(long.as_bytes()).unwrap_err().to_string();
        assert!(e.len() < 100, "{e}");
    }
}
