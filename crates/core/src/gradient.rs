//! Surface gradients of the basis functions, from generated straight-line code (cargo feature `gradient`;
//! degrees 0..=[`GENERATED_MAX_DEGREE`](crate::GENERATED_MAX_DEGREE) of every family with its feature on).
//!
//! The gradient of a function `f` on the sphere at a unit direction `d` is its surface gradient
//! `∇_S f(d) = ∇F(d) − (∇F(d) · d) d` for any extension `F` of `f` off the sphere: a tangent vector, whose
//! product with a unit tangent `t` is the derivative of `f` along the great circle through `d` towards `t`.
//! (sphericart calls it the gradient of the "normalized" harmonics.) The code is the evaluators' own
//! statements differentiated in forward mode by the generator (`xtask/src/codegen/gradient.rs`), the same
//! programs the shader gradients come from (`docs/SHADERS.md`, "Gradients"), then projected onto the tangent
//! plane.
//!
//! Where a gradient is unbounded the code returns what the formula gives there, not a limit: at the pole for
//! `makhotkin-modified` (its `φ = 0` convention), and at the horizon for the functions of odd order `m` of
//! `hsh`, `makhotkin` and `makhotkin-orthogonal` (their `√(1 − z)`-like factors).
//!
//! ```
//! use sfr_core::{Basis, Family};
//! let sh = Basis::new(Family::Sh, 1)?.gradient()?;
//! let (mut values, mut gradients) = ([0.0; 4], [[0.0; 3]; 4]);
//! sh.eval([0.0, 0.0, 1.0], &mut values, &mut gradients)?;
//! // Y_1^0 = c z: its surface gradient vanishes at the pole, Y_1^1 = -c x grows along x there
//! assert!(gradients[2].iter().all(|g| g.abs() < 1e-15));
//! assert!((gradients[3][0] + 0.4886025119029199).abs() < 1e-15);
//! # Ok::<(), sfr_core::BasisError>(())
//! ```

use crate::basis::{BasisError, direction_in_domain};
use crate::batch::{
    BasisBlocks, BatchError, BatchFloat, BatchLevel, GradientEval, Kernels, UnitDirs,
    scalar_gradient,
};
use crate::{Basis, Family};
use glam::{DVec3, Vec3};

/// The gradient evaluators of one basis ([`Basis::gradient`]): scalar `f32` and `f64`, and batched at the
/// basis' instruction-set level.
#[derive(Clone, Copy)]
pub struct Gradient {
    family: Family,
    degree: u32,
    level: BatchLevel,
    f32: GradientEval<f32>,
    f64: GradientEval<f64>,
    kernels: Kernels,
}

impl core::fmt::Debug for Gradient {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Gradient")
            .field("family", &self.family)
            .field("degree", &self.degree)
            .field("level", &self.level)
            .finish_non_exhaustive()
    }
}

impl Basis {
    /// The gradient evaluators of this basis, at its instruction-set level ([`Basis::batch_level`]);
    /// [`BasisError::NoGradient`] past the generated degrees or when the family's feature is off.
    pub fn gradient(&self) -> Result<Gradient, BasisError> {
        let (family, degree) = (self.family(), self.degree());
        let missing = BasisError::NoGradient { family, degree };
        if degree > crate::GENERATED_MAX_DEGREE {
            return Err(missing);
        }
        let level = self.batch_level();
        Ok(Gradient {
            family,
            degree,
            level,
            f32: scalar_gradient(family, degree).ok_or(missing.clone())?,
            f64: scalar_gradient(family, degree).ok_or(missing.clone())?,
            kernels: Kernels::gradient_of(family, degree, level).ok_or(missing)?,
        })
    }
}

impl Gradient {
    /// Number of functions.
    pub fn len(&self) -> usize {
        self.family.len(self.degree)
    }

    /// Always false: every basis has at least the constant function.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The family.
    pub fn family(&self) -> Family {
        self.family
    }

    /// The degree.
    pub fn degree(&self) -> u32 {
        self.degree
    }

    /// The instruction set of [`Gradient::eval_batch`].
    pub fn batch_level(&self) -> BatchLevel {
        self.level
    }

    fn check(&self, values: usize, gradients: usize) -> Result<(), BasisError> {
        let needed = self.len();
        match values.min(gradients) {
            got if got < needed => Err(BasisError::OutputTooShort { needed, got }),
            _ => Ok(()),
        }
    }

    /// Every function's value into `values[k]` and its surface gradient into `gradients[k]` at direction `d`,
    /// after [`direction_in_domain`] (normalized; below the horizon of a hemispherical family an error, within
    /// its tolerance clamped to the horizon). No allocation.
    pub fn eval(
        &self,
        d: impl Into<DVec3>,
        values: &mut [f64],
        gradients: &mut [[f64; 3]],
    ) -> Result<(), BasisError> {
        self.check(values.len(), gradients.len())?;
        let [x, y, z] = direction_in_domain(self.family, d.into().to_array())?;
        (self.f64)(x, y, z, values, gradients);
        Ok(())
    }

    /// [`Gradient::eval`] in `f32` (the direction checked and normalized in `f64`).
    pub fn eval_f32(
        &self,
        d: impl Into<Vec3>,
        values: &mut [f32],
        gradients: &mut [[f32; 3]],
    ) -> Result<(), BasisError> {
        self.check(values.len(), gradients.len())?;
        let d = direction_in_domain(self.family, d.into().as_dvec3().to_array())?;
        let [x, y, z] = d.map(|c| c as f32);
        (self.f32)(x, y, z, values, gradients);
        Ok(())
    }

    /// Values and surface gradients at every direction into `out` (resized; see [`GradientBlocks`]), in
    /// `f32` or `f64`, vectorized across directions as [`Basis::eval_batch`]; a direction below the horizon
    /// of a hemispherical family is [`BatchError::BelowHorizon`].
    ///
    /// ```
    /// use sfr_core::{Basis, Family, batch::UnitDirs, gradient::GradientBlocks};
    /// let g = Basis::new(Family::Hsh, 4)?.gradient()?;
    /// let (x, y, z) = ([0.0, 0.6], [0.0, 0.0], [1.0, 0.8]);
    /// let mut out = GradientBlocks::new();
    /// g.eval_batch(&UnitDirs::new(&x, &y, &z)?, &mut out)?;
    /// let (mut v, mut gr) = ([0.0; 25], [[0.0; 3]; 25]);
    /// g.eval([0.6, 0.0, 0.8], &mut v, &mut gr)?;
    /// assert!((0..25).all(|k| (out.value(1, k) - v[k]).abs() < 1e-13));
    /// assert!((0..25).all(|k| (0..3).all(|j| (out.gradient(1, k)[j] - gr[k][j]).abs() < 1e-12)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn eval_batch<T: BatchFloat>(
        &self,
        dirs: &UnitDirs<'_, T>,
        out: &mut GradientBlocks<T>,
    ) -> Result<(), BatchError> {
        dirs.check_in(self.family.domain())?;
        // SAFETY: the kernels are those of `self.level`, a level `Basis` took from detection or checked
        // against `BatchLevel::available`
        #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
        unsafe {
            out.blocks.fill(&self.kernels, dirs.into(), 4 * self.len())
        };
        Ok(())
    }
}

/// Values and surface gradients of a basis at many directions ([`Gradient::eval_batch`]), in the blocks of
/// [`BasisBlocks`] with four rows per function: its value, then its gradient's `x`, `y` and `z`.
#[derive(Clone, Debug, Default)]
pub struct GradientBlocks<T> {
    blocks: BasisBlocks<T>,
}

impl<T: Copy + Default> GradientBlocks<T> {
    /// An empty buffer (sized by the first evaluation, reused afterwards).
    pub fn new() -> GradientBlocks<T> {
        GradientBlocks {
            blocks: BasisBlocks::new(),
        }
    }

    /// Directions held.
    pub fn directions(&self) -> usize {
        self.blocks.directions()
    }

    /// Functions per direction.
    pub fn functions(&self) -> usize {
        self.blocks.functions() / 4
    }

    /// The value of function `k` at direction `i` (panics outside).
    pub fn value(&self, i: usize, k: usize) -> T {
        self.blocks.get(i, 4 * k)
    }

    /// The surface gradient of function `k` at direction `i` (panics outside).
    pub fn gradient(&self, i: usize, k: usize) -> [T; 3] {
        [1, 2, 3].map(|j| self.blocks.get(i, 4 * k + j))
    }

    /// The blocks themselves: function `4k` is value `k`, `4k + 1 ..= 4k + 3` its gradient.
    pub fn blocks(&self) -> &BasisBlocks<T> {
        &self.blocks
    }
}
