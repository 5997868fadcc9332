//! The one rule for directions given by users (`--dir X,Y,Z`, CSV rows, API calls): a direction is valid if and
//! only if its three components are finite and not all zero, whatever their magnitude. It is normalized by
//! scaling with the largest `|component|` first, so `1e308,1e308,1e308` and `1e-320,0,0` are the valid
//! directions they look like, not an overflow or an underflow.

use core::fmt;

/// How long a piece of user text may be when it is quoted in an error message; longer text is cut, with an
/// ellipsis.
const QUOTE_CHARS: usize = 40;

/// Why a direction was rejected ([`unit_direction`], [`parse_direction`]). `Display` is one line and quotes
/// at most about 40 characters of the input.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum DirectionError {
    /// The text does not have three comma-separated parts.
    WrongCount {
        /// How many parts it has.
        parts: usize,
        /// The text, shortened to about 40 characters.
        text: String,
    },
    /// A component is not a number.
    NotANumber {
        /// Which component (0 = x).
        component: usize,
        /// The component's text, shortened to about 40 characters.
        text: String,
    },
    /// A component is NaN or infinite.
    NonFinite {
        /// Which component (0 = x).
        component: usize,
    },
    /// All three components are zero.
    Zero,
}

impl fmt::Display for DirectionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DirectionError::WrongCount { parts, text } => write!(
                f,
                "direction '{text}' must be three comma-separated numbers X,Y,Z (it has {parts} parts)"
            ),
            DirectionError::NotANumber { component, text } => write!(
                f,
                "direction component {} '{text}' is not a number",
                ["x", "y", "z"][(*component).min(2)]
            ),
            DirectionError::NonFinite { component } => write!(
                f,
                "direction component {} is not finite",
                ["x", "y", "z"][(*component).min(2)]
            ),
            DirectionError::Zero => f.write_str("direction is the zero vector"),
        }
    }
}

impl std::error::Error for DirectionError {}

/// `text` cut to at most `QUOTE_CHARS` (40) characters (on a character boundary), with `…` if it was cut, and
/// control characters shown as `?`, so that error messages stay one short line.
pub fn shorten(text: &str) -> String {
    let mut out: String = text
        .chars()
        .take(QUOTE_CHARS)
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    if text.chars().nth(QUOTE_CHARS).is_some() {
        out.push('…');
    }
    out
}

/// The unit vector of a direction: valid if and only if every component is finite and not all are zero.
///
/// The vector is first divided by its largest `|component|` (exact up to rounding, and then its length lies
/// in `[1, √3]`), so no magnitude overflows or underflows. A vector that is unit to within 4 ulp of its
/// squared length is returned as given (this is the rule of [`crate::direction_in_domain`] and of every
/// basis evaluation).
///
/// ```
/// use sfr_core::{DirectionError, unit_direction};
/// assert_eq!(unit_direction([0.0, 0.0, 2.0]), Ok([0.0, 0.0, 1.0]));
/// let huge = unit_direction([1e308, 1e308, 1e308])?;
/// assert!((huge[0] - 1.0 / 3f64.sqrt()).abs() < 1e-15);
/// assert_eq!(unit_direction([1e-320, 0.0, 0.0]), Ok([1.0, 0.0, 0.0]));
/// assert_eq!(unit_direction([0.0; 3]), Err(DirectionError::Zero));
/// assert_eq!(unit_direction([0.0, f64::NAN, 1.0]), Err(DirectionError::NonFinite { component: 1 }));
/// # Ok::<(), DirectionError>(())
/// ```
pub fn unit_direction(d: [f64; 3]) -> Result<[f64; 3], DirectionError> {
    if let Some(component) = d.iter().position(|c| !c.is_finite()) {
        return Err(DirectionError::NonFinite { component });
    }
    let scale = d.iter().fold(0.0f64, |a, c| a.max(c.abs()));
    if scale == 0.0 {
        return Err(DirectionError::Zero);
    }
    let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if (len2 - 1.0).abs() <= 4.0 * f64::EPSILON {
        return Ok(d);
    }
    Ok(scaled_unit(d, scale))
}

/// `d / |d|` computed as `s / |s|` with `s = d / scale`; `scale` is the largest `|component|`, positive.
fn scaled_unit(d: [f64; 3], scale: f64) -> [f64; 3] {
    let s = d.map(|c| c / scale);
    let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    s.map(|c| c / len)
}

/// `d / |d|` by the plain formula where it is accurate (the squared length neither overflows nor falls below
/// the normal range; this keeps the results of existing callers bit for bit), by [`unit_direction`]'s scaling
/// otherwise; `None` if the direction is invalid (non-finite or zero).
pub(crate) fn normalize(d: [f64; 3]) -> Option<[f64; 3]> {
    let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if len2.is_finite() && len2 >= f64::MIN_POSITIVE {
        let n = len2.sqrt();
        return Some(d.map(|c| c / n));
    }
    if !d.iter().all(|c| c.is_finite()) {
        return None;
    }
    let scale = d.iter().fold(0.0f64, |a, c| a.max(c.abs()));
    (scale > 0.0).then(|| scaled_unit(d, scale))
}

/// Parses a direction `X,Y,Z` (three comma-separated numbers, spaces around them allowed) and returns its unit
/// vector by the rule of [`unit_direction`]: any finite components, not all zero. Errors quote at most about
/// 40 characters of the input.
///
/// ```
/// use sfr_core::{DirectionError, parse_direction};
/// assert_eq!(parse_direction(" 0, 0 ,2"), Ok([0.0, 0.0, 1.0]));
/// assert_eq!(parse_direction("1e-320,0,0"), Ok([1.0, 0.0, 0.0]));
/// assert!(parse_direction("1e308,1e308,1e308").is_ok());
/// assert!(matches!(parse_direction("0,0"), Err(DirectionError::WrongCount { parts: 2, .. })));
/// assert!(matches!(parse_direction("0,nan,1"), Err(DirectionError::NonFinite { component: 1 })));
/// assert!(matches!(parse_direction("0,0,1e999"), Err(DirectionError::NonFinite { component: 2 })));
/// assert_eq!(parse_direction("0,0,0"), Err(DirectionError::Zero));
/// // long input is not echoed whole
/// let long = "x".repeat(10_000);
/// assert!(parse_direction(&format!("{long},0,0")).unwrap_err().to_string().len() < 120);
/// ```
pub fn parse_direction(text: &str) -> Result<[f64; 3], DirectionError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(DirectionError::WrongCount {
            parts: parts.len(),
            text: shorten(text),
        });
    }
    let mut d = [0.0; 3];
    for (component, (slot, part)) in d.iter_mut().zip(&parts).enumerate() {
        *slot = part
            .parse::<f64>()
            .map_err(|_| DirectionError::NotANumber {
                component,
                text: shorten(part),
            })?;
    }
    unit_direction(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extreme_magnitudes_are_directions() {
        let r = 1.0 / 3f64.sqrt();
        for d in [
            [1e308, 1e308, 1e308],
            [-f64::MAX, -f64::MAX, -f64::MAX],
            [1e-320, 1e-320, 1e-320],
            [5e-324, 5e-324, 5e-324],
        ] {
            let u = unit_direction(d).unwrap();
            let s = d[0].signum();
            assert!(u.iter().all(|c| (c - s * r).abs() < 1e-15), "{d:?} {u:?}");
            assert_eq!(normalize(d), Some(u));
        }
        assert_eq!(unit_direction([5e-324, 0.0, 0.0]), Ok([1.0, 0.0, 0.0]));
        assert_eq!(unit_direction([0.0, -f64::MAX, 0.0]), Ok([0.0, -1.0, 0.0]));
        assert_eq!(normalize([0.0; 3]), None);
        assert_eq!(normalize([f64::INFINITY, 0.0, 0.0]), None);
        assert_eq!(normalize([1e300, f64::NAN, 0.0]), None);
        // the plain formula where it is accurate
        let d = [0.3, -0.4, 1.2];
        let n = (0.09f64 + 0.16 + 1.44).sqrt();
        assert_eq!(normalize(d), Some(d.map(|c| c / n)));
    }

    #[test]
    fn messages_are_short_and_one_line() {
        let long = "9".repeat(100_000);
        for text in [
            long.clone(),
            format!("{long},0"),
            format!("a{long},0,0"),
            format!("0,0,{long}"),
            "é".repeat(50) + ",0,0",
            "1\n2,3\r,4".to_owned(),
        ] {
            let e = parse_direction(&text).unwrap_err().to_string();
            assert!(e.chars().count() < 120 && !e.contains(['\n', '\r']), "{e}");
        }
        // 9...9 (100000 digits) parses as infinity
        assert_eq!(
            parse_direction(&format!("0,0,{long}")),
            Err(DirectionError::NonFinite { component: 2 })
        );
        assert_eq!(shorten("abc"), "abc");
        assert_eq!(shorten(&"b".repeat(41)), "b".repeat(40) + "…");
    }
}
