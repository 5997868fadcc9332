//! sfr-core: spherical function representations.
mod family;
pub mod quadrature;
pub mod recurrence;
pub use family::{Domain, Family, UnknownFamily};
/// Directions with `z >= -HORIZON_TOLERANCE` are accepted by hemispherical families (and clamped to `z = 0`).
pub const HORIZON_TOLERANCE: f64 = 1e-12;
