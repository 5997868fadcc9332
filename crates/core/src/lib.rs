//! sfr-core: spherical function representations.
//!
//! Seven polynomial basis families of "Spherical Function Representations: a Practical Survey" (Jendersie),
//! evaluated by straight-line code generated from exact recurrences (degrees 0..=10, `f32` and `f64`) and by
//! stable runtime recurrences at any degree. Definitions, conventions and the seed's typos: `docs/BASES.md`
//! and `ERRATA.md`.
//!
//! ```
//! use sfr_core::{Basis, Family};
//! let hsh = Basis::new(Family::Hsh, 3)?;
//! let mut values = vec![0.0; hsh.len()];
//! hsh.eval([0.3, 0.4, 0.866], &mut values)?;
//! // a direction below the horizon of a hemispherical basis is an error, not a NaN
//! assert!(hsh.eval([0.0, 0.0, -1.0], &mut values).is_err());
//! # Ok::<(), sfr_core::BasisError>(())
//! ```

// Without any family feature no generated kernel exists: the batched machinery that runs them is then unused,
// and the dispatch over families has no arm (every family takes the runtime recurrences).
#![cfg_attr(
    not(any(
        feature = "sh",
        feature = "hsh",
        feature = "hbasis",
        feature = "zernike",
        feature = "makhotkin"
    )),
    allow(dead_code, unreachable_code)
)]

mod basis;
pub mod batch;
pub mod convention;
pub mod convolution;
mod direction;
pub mod expansion;
mod family;
#[rustfmt::skip]
mod generated;
#[cfg(feature = "gradient")]
pub mod gradient;
pub mod image;
pub mod lobes;
pub mod mixture;
pub mod product;
pub mod quadrature;
pub mod recurrence;
pub mod rng;
pub mod rotation;
mod samples;
pub mod tonemap;

pub use basis::{Basis, BasisError, direction_in_domain};
pub use batch::{BasisBlocks, BatchFloat, BatchLevel, LatLong};
pub use direction::{DirectionError, parse_direction, unit_direction};
pub use family::{Domain, Family, UnknownFamily};
pub use generated::{MAX_DEGREE as GENERATED_MAX_DEGREE, Ops};
pub use samples::{SampleError, Samples};

/// Error-message helpers shared with the readers of `sfr-io`. Not a stable API.
#[doc(hidden)]
pub mod text {
    pub use crate::direction::shorten;
}

/// The vectorized `exp` and `ln` of the batched mixture kernels as scalar functions over `f64`/`f32` with a
/// `const FMA: bool` (contract with `mul_add`: only inside a function compiled with the `fma` target
/// feature), for auto-vectorized loops elsewhere (the EM E-step); algorithms and accuracy in
/// `docs/SIMD.md`, "Mixtures". Not a stable API.
#[doc(hidden)]
pub mod expln {
    pub use crate::batch::OpCount;
    pub use crate::batch::expln::{exp_f32, exp_f64, ln_cos_f32, ln_cos_f64, ln_f32, ln_f64};
}

/// Generated evaluators' operation counts by family and degree (for benchmarks and docs).
pub mod ops {
    #[cfg(feature = "hbasis")]
    pub use crate::generated::hbasis::OPS as HBASIS;
    #[cfg(feature = "hsh")]
    pub use crate::generated::hsh::OPS as HSH;
    #[cfg(feature = "makhotkin")]
    pub use crate::generated::makhotkin::OPS as MAKHOTKIN;
    #[cfg(feature = "makhotkin")]
    pub use crate::generated::makhotkin_modified::OPS as MAKHOTKIN_MODIFIED;
    #[cfg(feature = "makhotkin")]
    pub use crate::generated::makhotkin_orthogonal::OPS as MAKHOTKIN_ORTHOGONAL;
    #[cfg(feature = "sh")]
    pub use crate::generated::sh::OPS as SH;
    #[cfg(feature = "zernike")]
    pub use crate::generated::zernike::OPS as ZERNIKE;
    /// The batched evaluators' counts per lane vector (`fma` counted apart from `mul` and `add`).
    pub mod batch {
        #[cfg(feature = "hbasis")]
        pub use crate::generated::hbasis::batch::OPS as HBASIS;
        #[cfg(feature = "hsh")]
        pub use crate::generated::hsh::batch::OPS as HSH;
        #[cfg(feature = "makhotkin")]
        pub use crate::generated::makhotkin::batch::OPS as MAKHOTKIN;
        #[cfg(feature = "makhotkin")]
        pub use crate::generated::makhotkin_modified::batch::OPS as MAKHOTKIN_MODIFIED;
        #[cfg(feature = "makhotkin")]
        pub use crate::generated::makhotkin_orthogonal::batch::OPS as MAKHOTKIN_ORTHOGONAL;
        #[cfg(feature = "sh")]
        pub use crate::generated::sh::batch::OPS as SH;
        #[cfg(feature = "zernike")]
        pub use crate::generated::zernike::batch::OPS as ZERNIKE;
    }
}

/// Directions with `z >= -HORIZON_TOLERANCE` are accepted by hemispherical families (and clamped to `z = 0`);
/// farther below the horizon they are rejected with [`BasisError::BelowHorizon`].
pub const HORIZON_TOLERANCE: f64 = 1e-12;
