//! The basis families, their domains and their index order.
//!
//! See `docs/BASES.md` for the definition of every family and `ERRATA.md` for where the seed disagrees with itself.

use core::fmt;
use core::str::FromStr;

/// Where a family is defined.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Domain {
    /// The whole unit sphere.
    Sphere,
    /// The upper hemisphere `z >= 0` (directions with `z` slightly below zero, within
    /// [`HORIZON_TOLERANCE`](crate::HORIZON_TOLERANCE), are clamped onto the horizon).
    UpperHemisphere,
}

impl Domain {
    /// `"sphere"` or `"hemisphere"`.
    pub const fn name(self) -> &'static str {
        match self {
            Domain::Sphere => "sphere",
            Domain::UpperHemisphere => "hemisphere",
        }
    }

    /// Whether unit direction `d` lies in the domain: always on the sphere; on the hemisphere when
    /// `z >= -HORIZON_TOLERANCE` (the one "in the domain" rule of fitting, the survey and the CLI).
    ///
    /// ```
    /// use sfr_core::Domain;
    /// assert!(Domain::UpperHemisphere.contains([1.0, 0.0, -1e-13]));
    /// assert!(!Domain::UpperHemisphere.contains([0.0, 0.6, -0.8]));
    /// assert_eq!(Domain::UpperHemisphere.clamp([1.0, 0.0, -1e-13]), [1.0, 0.0, 0.0]);
    /// ```
    pub fn contains(self, d: [f64; 3]) -> bool {
        self == Domain::Sphere || d[2] >= -crate::HORIZON_TOLERANCE
    }

    /// `d` onto the domain: a hemispherical direction with `z < 0` (within the tolerance of
    /// [`Domain::contains`]) gets `z = 0`; anything else is returned as given.
    pub fn clamp(self, d: [f64; 3]) -> [f64; 3] {
        if self == Domain::UpperHemisphere && d[2] < 0.0 {
            [d[0], d[1], 0.0]
        } else {
            d
        }
    }
}

/// A polynomial basis family of the seed (§2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Family {
    /// Real spherical harmonics with the Condon-Shortley phase (seed §2.1).
    Sh,
    /// Hemispherical harmonics of Gautron et al. 2004 (seed §2.2).
    Hsh,
    /// The generalized H basis (seed §2.3).
    HBasis,
    /// The original four-function H basis of Habel and Wimmer 2010 (`hbasis` with l <= 1).
    H4,
    /// The original six-function H basis of Habel and Wimmer 2010 (`h4` plus (2,-2) and (2,2)).
    H6,
    /// Zernike polynomials lifted to the hemisphere (seed §2.4).
    Zernike,
    /// Makhotkin's hemispherical basis (seed §2.5).
    Makhotkin,
    /// Makhotkin's basis times √z, renormalized: orthonormal on the hemisphere (seed §2.5).
    MakhotkinOrthogonal,
    /// The seed's non-orthogonal modification of Makhotkin's basis, M̌ (seed §2.5).
    MakhotkinModified,
}

impl Family {
    /// Every family, in documentation order.
    pub const ALL: [Family; 9] = [
        Family::Sh,
        Family::Hsh,
        Family::HBasis,
        Family::H4,
        Family::H6,
        Family::Zernike,
        Family::Makhotkin,
        Family::MakhotkinOrthogonal,
        Family::MakhotkinModified,
    ];

    /// The family's name as used by the CLI and in model files.
    pub const fn name(self) -> &'static str {
        match self {
            Family::Sh => "sh",
            Family::Hsh => "hsh",
            Family::HBasis => "hbasis",
            Family::H4 => "h4",
            Family::H6 => "h6",
            Family::Zernike => "zernike",
            Family::Makhotkin => "makhotkin",
            Family::MakhotkinOrthogonal => "makhotkin-orthogonal",
            Family::MakhotkinModified => "makhotkin-modified",
        }
    }

    /// Where the family is defined.
    pub const fn domain(self) -> Domain {
        match self {
            Family::Sh => Domain::Sphere,
            _ => Domain::UpperHemisphere,
        }
    }

    /// The only degree a fixed-size family has (`h4`: 1, `h6`: 2), or `None` for families of any degree.
    pub const fn fixed_degree(self) -> Option<u32> {
        match self {
            Family::H4 => Some(1),
            Family::H6 => Some(2),
            _ => None,
        }
    }

    /// Whether the seed (or the family's definition) makes the set orthonormal on its domain in solid angle.
    pub const fn is_orthonormal(self) -> bool {
        matches!(
            self,
            Family::Sh
                | Family::Hsh
                | Family::H4
                | Family::H6
                | Family::Zernike
                | Family::MakhotkinOrthogonal
        )
    }

    /// Number of functions up to and including `degree`.
    pub const fn len(self, degree: u32) -> usize {
        let n = degree as usize + 1;
        match self {
            Family::Zernike => n * (n + 1) / 2,
            Family::H4 => 4,
            Family::H6 => 6,
            _ => n * n,
        }
    }

    /// The (l, m) pair of the function at position `index`, or `None` past the end of `degree`.
    pub fn lm(self, degree: u32, index: usize) -> Option<(u32, i32)> {
        if index >= self.len(degree) {
            return None;
        }
        match self {
            Family::Zernike => {
                // index = l(l+1)/2 + (l+m)/2
                let mut l = 0usize;
                while (l + 1) * (l + 2) / 2 <= index {
                    l += 1;
                }
                let k = index - l * (l + 1) / 2;
                Some((l as u32, 2 * k as i32 - l as i32))
            }
            Family::H6 if index >= 4 => Some((2, if index == 4 { -2 } else { 2 })),
            _ => {
                let l = index.isqrt();
                Some((l as u32, index as i32 - (l * l + l) as i32))
            }
        }
    }

    /// The position of (l, m) within the family's order, or `None` if the family has no such function at `degree`.
    pub fn index_of(self, degree: u32, l: u32, m: i32) -> Option<usize> {
        if l > degree || m.unsigned_abs() > l {
            return None;
        }
        let (lu, a) = (l as usize, m.unsigned_abs() as usize);
        match self {
            Family::Zernike => {
                ((lu - a) % 2 == 0).then(|| lu * (lu + 1) / 2 + (lu as i64 + m as i64) as usize / 2)
            }
            Family::H4 => (l <= 1).then(|| ((lu * lu + lu) as i64 + m as i64) as usize),
            Family::H6 => match (l, m) {
                (0 | 1, _) => Some(((lu * lu + lu) as i64 + m as i64) as usize),
                (2, -2) => Some(4),
                (2, 2) => Some(5),
                _ => None,
            },
            _ => Some(((lu * lu + lu) as i64 + m as i64) as usize),
        }
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The error for a family name that sfr does not know.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownFamily(pub String);

impl fmt::Display for UnknownFamily {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = Family::ALL.iter().map(|f| f.name()).collect();
        write!(
            f,
            "unknown basis family '{}' (known: {})",
            crate::direction::shorten(&self.0),
            names.join(", ")
        )
    }
}

impl std::error::Error for UnknownFamily {}

impl FromStr for Family {
    type Err = UnknownFamily;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Family::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| UnknownFamily(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_round_trips() {
        for family in Family::ALL {
            let degree = family.fixed_degree().unwrap_or(12);
            for i in 0..family.len(degree) {
                let (l, m) = family.lm(degree, i).unwrap();
                assert_eq!(family.index_of(degree, l, m), Some(i), "{family} {i}");
            }
            assert_eq!(family.lm(degree, family.len(degree)), None);
        }
    }

    #[test]
    fn names_round_trip() {
        for family in Family::ALL {
            assert_eq!(family.name().parse::<Family>(), Ok(family));
        }
        assert!("legendre".parse::<Family>().is_err());
    }
}
