//! The inputs of the batched calls: unit directions as structure of arrays, checked once ([`UnitDirs`]),
//! weighted values to project ([`WeightedValues`]), and why a batched call refuses its input ([`BatchError`]).

use super::BatchFloat;
use crate::Domain;
use core::fmt;

/// Unit directions as structure of arrays (`x[i], y[i], z[i]`), checked once when built: the three slices have
/// one length, every direction is finite and of unit length (`|d|²` within 1e-12 of 1 in `f64`, 1e-6 in `f32`,
/// the rounding of the type). Batched calls do not normalize or clamp; a hemispherical basis refuses a set with
/// a direction below the horizon (`z < 0`), which the set remembers, so a call checks it without a pass.
///
/// ```
/// use sfr_core::{Basis, BasisBlocks, Family};
/// use sfr_core::batch::{BatchError, UnitDirs};
/// let dirs = UnitDirs::new(&[0.0, 0.6], &[0.0, 0.0], &[1.0, -0.8])?;
/// assert_eq!((dirs.len(), dirs.first_below_horizon()), (2, Some(1)));
/// let mut values = BasisBlocks::new();
/// Basis::new(Family::Sh, 2)?.eval_batch(&dirs, &mut values)?; // the sphere: fine
/// let e = Basis::new(Family::Hsh, 2)?.eval_batch(&dirs, &mut values).unwrap_err();
/// assert!(matches!(e, BatchError::BelowHorizon { index: 1, .. }));
/// assert!(matches!(UnitDirs::new(&[1.0], &[1.0], &[0.0]), Err(BatchError::NotUnit { index: 0, .. })));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct UnitDirs<'a, T> {
    x: &'a [T],
    y: &'a [T],
    z: &'a [T],
    /// The first direction with `z < 0`.
    below: Option<usize>,
}

impl<'a, T: BatchFloat> UnitDirs<'a, T> {
    /// Checks and wraps the directions (see [`UnitDirs`]): [`BatchError::LengthMismatch`] or
    /// [`BatchError::NotUnit`] naming the first bad one.
    pub fn new(x: &'a [T], y: &'a [T], z: &'a [T]) -> Result<UnitDirs<'a, T>, BatchError> {
        if x.len() != y.len() || x.len() != z.len() {
            return Err(BatchError::LengthMismatch {
                what: "x, y and z",
                expected: x.len(),
                got: if y.len() != x.len() { y.len() } else { z.len() },
            });
        }
        let tol = if size_of::<T>() == 4 { 1e-6 } else { 1e-12 };
        let mut below = None;
        for i in 0..x.len() {
            let (a, b, c): (f64, f64, f64) = (x[i].into(), y[i].into(), z[i].into());
            let len2 = a * a + b * b + c * c;
            if len2.is_nan() || (len2 - 1.0).abs() > tol {
                return Err(BatchError::NotUnit {
                    index: i,
                    direction: [a, b, c],
                });
            }
            if c < 0.0 && below.is_none() {
                below = Some(i);
            }
        }
        Ok(UnitDirs { x, y, z, below })
    }
}

impl<'a, T: Copy + Into<f64>> UnitDirs<'a, T> {
    /// Number of directions.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there is no direction.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The x components.
    pub fn x(&self) -> &'a [T] {
        self.x
    }

    /// The y components.
    pub fn y(&self) -> &'a [T] {
        self.y
    }

    /// The z components.
    pub fn z(&self) -> &'a [T] {
        self.z
    }

    /// The index of the first direction below the horizon (`z < 0`), if any.
    pub fn first_below_horizon(&self) -> Option<usize> {
        self.below
    }

    /// [`BatchError::BelowHorizon`] for the first direction below the horizon, if there is one and `domain`
    /// is the upper hemisphere.
    pub(crate) fn check_in(&self, domain: Domain) -> Result<(), BatchError> {
        match self.below {
            Some(index) if domain == Domain::UpperHemisphere => Err(BatchError::BelowHorizon {
                index,
                direction: [
                    self.x[index].into(),
                    self.y[index].into(),
                    self.z[index].into(),
                ],
            }),
            _ => Ok(()),
        }
    }
}

/// Weighted samples to project ([`Basis::project_batch`](crate::Basis::project_batch)): `values[i·C + c]` for
/// `C = channels` (interleaved by channel, like RGB pixels) and one weight per direction.
#[derive(Clone, Copy, Debug)]
pub struct WeightedValues<'a, T> {
    /// `values[i·C + c]`.
    pub values: &'a [T],
    /// One weight per direction.
    pub weights: &'a [T],
    /// Values per direction, at least 1.
    pub channels: usize,
}

/// Why a batched call ([`Basis::eval_batch`](crate::Basis::eval_batch), `reconstruct_batch`, `project_batch`,
/// `project_lat_long`) or its input ([`UnitDirs`], [`LatLong`](crate::LatLong)) was refused. Nothing is
/// written then. `Display` is one line.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum BatchError {
    /// Slices that must agree in length do not.
    LengthMismatch {
        /// Which slices.
        what: &'static str,
        /// The length expected.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A direction is not finite or not of unit length (batched calls do not normalize).
    NotUnit {
        /// Its index.
        index: usize,
        /// The direction.
        direction: [f64; 3],
    },
    /// A direction is below the horizon (`z < 0`) of a hemispherical family (batched calls do not clamp).
    BelowHorizon {
        /// Its index.
        index: usize,
        /// The direction.
        direction: [f64; 3],
    },
    /// A channel count outside what the call handles (at least 1; 1 to 4 for grids).
    BadChannelCount(usize),
    /// A latitude-longitude grid ([`LatLong`](crate::LatLong)) without rows or columns, with a row whose polar
    /// angle is outside `[0, π]` (or below the horizon of a hemispherical family) or whose weight is negative
    /// or not finite, or with an azimuth that is not finite.
    BadGrid {
        /// Rows of the grid.
        rows: usize,
        /// Columns of the grid.
        columns: usize,
        /// The first bad row, if a row is bad.
        bad_row: Option<usize>,
        /// The first bad column, if a column is bad.
        bad_column: Option<usize>,
    },
}

impl fmt::Display for BatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BatchError::LengthMismatch {
                what,
                expected,
                got,
            } => write!(f, "{what} differ in length ({expected} and {got})"),
            BatchError::NotUnit { index, direction } => write!(
                f,
                "direction {index} {direction:?} is not a unit vector (finite, of length 1: batched calls do not normalize)"
            ),
            BatchError::BelowHorizon { index, direction } => write!(
                f,
                "direction {index} {direction:?} is below the horizon of a hemispherical family"
            ),
            BatchError::BadChannelCount(c) => write!(f, "{c} channels; 1 to 4 are supported"),
            BatchError::BadGrid {
                rows,
                columns,
                bad_row,
                bad_column,
            } => {
                write!(
                    f,
                    "bad latitude-longitude grid of {rows} rows and {columns} columns"
                )?;
                if let Some(j) = bad_row {
                    write!(
                        f,
                        ": row {j} has a polar angle outside the domain or a bad weight"
                    )?;
                }
                if let Some(i) = bad_column {
                    write!(f, ": column {i} has a non-finite azimuth")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for BatchError {}
