//! The public evaluation API: a [`Basis`] is a family at a degree; it evaluates every function of the family at
//! a direction into a caller's slice, through the generated straight-line code up to
//! [`GENERATED_MAX_DEGREE`](crate::GENERATED_MAX_DEGREE) and through the runtime [`Recurrence`] beyond.

use crate::HORIZON_TOLERANCE;
use crate::batch::{BatchLevel, Kernels};
use crate::family::{Domain, Family};
#[cfg(target_arch = "x86_64")]
use crate::generated::EvalUnchecked;
use crate::generated::{self, Eval, Ops};
use crate::recurrence::Recurrence;
use core::fmt;
use glam::{DVec3, Vec3};

/// Why a basis could not be built or evaluated at a direction (batched calls: [`crate::batch::BatchError`]).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum BasisError {
    /// The degree is above what sfr evaluates for this family.
    DegreeTooHigh {
        /// The family asked for.
        family: Family,
        /// The degree asked for.
        degree: u32,
        /// The highest supported degree.
        max: u32,
    },
    /// `h4` and `h6` exist at one degree only.
    FixedDegree {
        /// The family asked for.
        family: Family,
        /// The degree asked for.
        degree: u32,
        /// The family's only degree.
        required: u32,
    },
    /// The output slice is shorter than the number of functions.
    OutputTooShort {
        /// Number of functions of the basis.
        needed: usize,
        /// Length of the slice given.
        got: usize,
    },
    /// A component of the direction is NaN or infinite.
    NonFiniteDirection([f64; 3]),
    /// The direction is the zero vector.
    ZeroDirection,
    /// The CPU (or this build) has no kernels of the requested batch level.
    BatchLevelUnavailable(crate::BatchLevel),
    /// The direction is below the horizon of a hemispherical family (`z < -HORIZON_TOLERANCE` after
    /// normalization).
    BelowHorizon {
        /// The family, defined on the upper hemisphere only.
        family: Family,
        /// The normalized direction's z.
        z: f64,
    },
    /// No gradient code for this basis (`Basis::gradient`): gradients are generated for degrees up to
    /// [`GENERATED_MAX_DEGREE`](crate::GENERATED_MAX_DEGREE) and built with sfr-core's `gradient` feature
    /// and the family's own.
    NoGradient {
        /// The family.
        family: Family,
        /// Its degree.
        degree: u32,
    },
}

impl fmt::Display for BasisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BasisError::DegreeTooHigh {
                family,
                degree,
                max,
            } => {
                write!(
                    f,
                    "degree {degree} is above the highest supported degree {max} of '{family}'"
                )
            }
            BasisError::FixedDegree {
                family,
                degree,
                required,
            } => {
                write!(
                    f,
                    "'{family}' exists only at degree {required}, not {degree}"
                )
            }
            BasisError::OutputTooShort { needed, got } => {
                write!(
                    f,
                    "output slice holds {got} values but the basis has {needed} functions"
                )
            }
            BasisError::NonFiniteDirection(d) => write!(f, "direction {d:?} is not finite"),
            BasisError::ZeroDirection => f.write_str("direction is the zero vector"),
            BasisError::BatchLevelUnavailable(level) => write!(
                f,
                "this CPU or build has no '{}' batch kernels",
                level.name()
            ),
            BasisError::NoGradient { family, degree } => write!(
                f,
                "no gradient code for '{family}' at degree {degree}: gradients are generated for degrees 0 to \
                 {} with sfr-core's 'gradient' feature and the family's",
                crate::GENERATED_MAX_DEGREE
            ),
            BasisError::BelowHorizon { family, z } => {
                write!(
                    f,
                    "direction with z = {z} is below the horizon of the hemispherical basis '{family}'"
                )
            }
        }
    }
}

impl std::error::Error for BasisError {}

impl Family {
    /// The highest degree [`Basis::new`] accepts: 1000 for `sh` (the runtime recurrence is tested there),
    /// 100 for the hemispherical families, the fixed degree for `h4`/`h6`.
    pub const fn max_degree(self) -> u32 {
        match self {
            Family::Sh => 1000,
            Family::H4 => 1,
            Family::H6 => 2,
            _ => 100,
        }
    }
}

/// Checks a direction and brings it to the family's domain: a finite nonzero vector, normalized (a vector
/// that is unit to within 4 ulp is used as given, so unit inputs are evaluated exactly where they are), and
/// for hemispherical families `z >= -HORIZON_TOLERANCE`, with `z < 0` clamped to the horizon `z = 0`.
///
/// ```
/// use sfr_core::{Family, BasisError, direction_in_domain};
/// assert_eq!(direction_in_domain(Family::Sh, [0.0, 0.0, 2.0]), Ok([0.0, 0.0, 1.0]));
/// assert!(matches!(direction_in_domain(Family::Hsh, [0.0, 0.0, -1.0]), Err(BasisError::BelowHorizon { .. })));
/// assert_eq!(direction_in_domain(Family::Sh, [0.0; 3]), Err(BasisError::ZeroDirection));
/// ```
pub fn direction_in_domain(family: Family, d: [f64; 3]) -> Result<[f64; 3], BasisError> {
    // the one rule for directions (finite, not all zero, normalized without overflow or underflow)
    let mut u = crate::direction::unit_direction(d).map_err(|e| match e {
        crate::DirectionError::Zero => BasisError::ZeroDirection,
        _ => BasisError::NonFiniteDirection(d),
    })?;
    if family.domain() == Domain::UpperHemisphere && u[2] < 0.0 {
        if u[2] < -HORIZON_TOLERANCE {
            return Err(BasisError::BelowHorizon { family, z: u[2] });
        }
        u[2] = 0.0;
    }
    Ok(u)
}

/// One generated evaluator, at the widest instruction set the CPU offers.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
enum Kernel<T: 'static> {
    /// Baseline code (SSE2 on x86-64), any CPU.
    Portable(Eval<T>),
    /// The same code compiled for AVX2 + FMA; only constructed after the CPU reported both features.
    #[cfg(target_arch = "x86_64")]
    Avx2(EvalUnchecked<T>),
}

impl<T> Kernel<T> {
    #[inline]
    fn call(self, x: T, y: T, z: T, out: &mut [T]) {
        match self {
            Kernel::Portable(f) => f(x, y, z, out),
            // SAFETY: `Avx2` kernels are only built by `generated_engine` after `is_x86_feature_detected!`
            // found both avx2 and fma on this CPU; the function is otherwise an ordinary safe function.
            #[cfg(target_arch = "x86_64")]
            #[allow(
                unsafe_code,
                reason = "calling a target_feature function after feature detection"
            )]
            Kernel::Avx2(f) => unsafe { f(x, y, z, out) },
        }
    }
}

/// Whether the AVX2 + FMA kernels may run here (detected by std once and cached).
#[cfg(target_arch = "x86_64")]
fn avx2_fma_available() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

#[derive(Clone, Debug)]
enum Engine {
    /// Straight-line code; for `h6` it evaluates `hbasis` degree 2 and picks.
    Generated {
        f32: Kernel<f32>,
        f64: Kernel<f64>,
        ops: Ops,
    },
    Runtime(Box<Recurrence>),
}

/// The generated engine of (family, degree), `None` above the generated degrees or when the family's cargo
/// feature is off. `f32` uses the AVX2 + FMA kernels if allowed and available; `f64` always uses the portable
/// kernels, which measured as fast or faster (BENCHMARKS.md).
fn generated_engine(family: Family, degree: u32, allow_avx2: bool) -> Option<Engine> {
    if degree > generated::MAX_DEGREE {
        return None;
    }
    let t = generated::tables(family)?;
    let d = degree as usize;
    let mut f32 = Kernel::Portable(t.f32[d]);
    #[cfg(target_arch = "x86_64")]
    if allow_avx2 && avx2_fma_available() {
        f32 = Kernel::Avx2(t.avx2_f32[d]);
    }
    let _ = allow_avx2;
    Some(Engine::Generated {
        f32,
        f64: Kernel::Portable(t.f64[d]),
        ops: t.ops[d],
    })
}

/// A basis family at a degree: its metadata and its evaluators.
///
/// ```
/// use sfr_core::{Basis, Family};
/// let basis = Basis::new(Family::Sh, 2).unwrap();
/// assert_eq!(basis.len(), 9);
/// assert_eq!(basis.lm(6), (2, 0));
/// let mut out = [0.0; 9];
/// basis.eval([0.0, 0.0, 1.0], &mut out).unwrap();
/// // Y_2^0 at the north pole is √5 / (2√π)
/// assert!((out[6] - 5f64.sqrt() / (2.0 * core::f64::consts::PI.sqrt())).abs() < 1e-15);
/// ```
#[derive(Clone, Debug)]
pub struct Basis {
    family: Family,
    degree: u32,
    engine: Engine,
    batch: BatchLevel,
    /// The batched kernels of a generated basis at `batch`.
    kernels: Option<Kernels>,
}

/// Positions of `h6` within `hbasis` degree 2.
const H6_FROM_HBASIS: [usize; 6] = [0, 1, 2, 3, 4, 8];

impl Basis {
    /// The family at `degree`. Degrees up to [`GENERATED_MAX_DEGREE`](crate::GENERATED_MAX_DEGREE) use the
    /// generated code; higher ones the runtime recurrence, up to [`Family::max_degree`].
    pub fn new(family: Family, degree: u32) -> Result<Basis, BasisError> {
        if let Some(required) = family.fixed_degree()
            && degree != required
        {
            return Err(BasisError::FixedDegree {
                family,
                degree,
                required,
            });
        }
        if degree > family.max_degree() {
            return Err(BasisError::DegreeTooHigh {
                family,
                degree,
                max: family.max_degree(),
            });
        }
        let batch = BatchLevel::detect();
        let (engine, kernels) = match generated_engine(family, degree, true) {
            Some(engine) => (engine, Kernels::of(family, degree, batch)),
            None => (
                Engine::Runtime(Box::new(Recurrence::new(family, degree))),
                None,
            ),
        };
        Ok(Basis {
            family,
            degree,
            engine,
            batch,
            kernels,
        })
    }

    /// The instruction set of the batched kernels ([`Basis::eval_batch`] and the fused kernels): the widest
    /// this CPU runs unless changed by [`Basis::at_batch_level`].
    pub fn batch_level(&self) -> BatchLevel {
        self.batch
    }

    /// The batched kernels of a generated basis at its level.
    pub(crate) fn batch_kernels(&self) -> Option<&Kernels> {
        self.kernels.as_ref()
    }

    /// The same basis at instruction-set `level` (for comparisons, benchmarks and tests): the batched kernels
    /// of that level, and the scalar `f32` evaluator compiled with AVX2 + FMA only from [`BatchLevel::Avx2`]
    /// up (results are bit-identical either way); an error if this CPU or build lacks the level
    /// ([`BatchLevel::available`]). [`BatchLevel::baseline`] restricts a basis to the baseline instruction set.
    pub fn at_batch_level(mut self, level: BatchLevel) -> Result<Basis, BasisError> {
        if !BatchLevel::available().contains(&level) {
            return Err(BasisError::BatchLevelUnavailable(level));
        }
        self.batch = level;
        if self.kernels.is_some() {
            self.kernels = Kernels::of(self.family, self.degree, level);
            if let Some(engine) =
                generated_engine(self.family, self.degree, level >= BatchLevel::Avx2)
            {
                self.engine = engine;
            }
        }
        Ok(self)
    }

    /// The family.
    pub fn family(&self) -> Family {
        self.family
    }

    /// The family's name.
    pub fn name(&self) -> &'static str {
        self.family.name()
    }

    /// Where the family is defined.
    pub fn domain(&self) -> Domain {
        self.family.domain()
    }

    /// The highest degree l of the basis.
    pub fn degree(&self) -> u32 {
        self.degree
    }

    /// Number of functions (coefficients per channel).
    pub fn len(&self) -> usize {
        self.family.len(self.degree)
    }

    /// Always false: every basis has at least the constant function.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// (l, m) of the function at `index`. Panics if `index >= self.len()`.
    pub fn lm(&self, index: usize) -> (u32, i32) {
        self.family
            .lm(self.degree, index)
            .expect("index below len()")
    }

    /// All (l, m) in index order.
    pub fn indices(&self) -> impl Iterator<Item = (u32, i32)> + '_ {
        (0..self.len()).map(|i| self.lm(i))
    }

    /// The index of (l, m), if the basis has that function.
    pub fn index_of(&self, l: u32, m: i32) -> Option<usize> {
        self.family.index_of(self.degree, l, m)
    }

    /// Whether this basis evaluates through generated straight-line code (degree <= 10).
    pub fn is_generated(&self) -> bool {
        matches!(self.engine, Engine::Generated { .. })
    }

    /// The arithmetic the generated evaluator performs per direction, if it is generated.
    pub fn ops(&self) -> Option<Ops> {
        match self.engine {
            Engine::Generated { ops, .. } => Some(ops),
            Engine::Runtime(_) => None,
        }
    }

    fn check_len(&self, got: usize) -> Result<(), BasisError> {
        let needed = self.len();
        if got < needed {
            Err(BasisError::OutputTooShort { needed, got })
        } else {
            Ok(())
        }
    }

    /// Evaluates every function at direction `d` into `out[..self.len()]` (f64), after
    /// [`direction_in_domain`]: any finite nonzero vector is accepted and normalized; a direction below the
    /// horizon of a hemispherical family is an error. No allocation.
    pub fn eval(&self, d: impl Into<DVec3>, out: &mut [f64]) -> Result<(), BasisError> {
        self.check_len(out.len())?;
        let d = direction_in_domain(self.family, d.into().to_array())?;
        self.eval_unit(d, out);
        Ok(())
    }

    /// Every function's value into `values[k]` and its surface gradient into `gradients[k]` at direction `d`:
    /// [`Basis::gradient`] and [`Gradient::eval`](crate::gradient::Gradient::eval) in one call (keep the
    /// [`Gradient`](crate::gradient::Gradient) for many calls). Cargo feature `gradient`.
    ///
    /// ```
    /// use sfr_core::{Basis, Family};
    /// let sh = Basis::new(Family::Sh, 2)?;
    /// let (mut values, mut gradients) = ([0.0; 9], [[0.0; 3]; 9]);
    /// sh.eval_gradient([1.0, 0.0, 0.0], &mut values, &mut gradients)?;
    /// // Y_1^0 = c z rises towards +z at the equator, with slope c
    /// assert!((gradients[2][2] - 0.4886025119029199).abs() < 1e-15);
    /// # Ok::<(), sfr_core::BasisError>(())
    /// ```
    #[cfg(feature = "gradient")]
    pub fn eval_gradient(
        &self,
        d: impl Into<DVec3>,
        values: &mut [f64],
        gradients: &mut [[f64; 3]],
    ) -> Result<(), BasisError> {
        self.gradient()?.eval(d, values, gradients)
    }

    /// [`Basis::eval_gradient`] in `f32`. Cargo feature `gradient`.
    #[cfg(feature = "gradient")]
    pub fn eval_gradient_f32(
        &self,
        d: impl Into<Vec3>,
        values: &mut [f32],
        gradients: &mut [[f32; 3]],
    ) -> Result<(), BasisError> {
        self.gradient()?.eval_f32(d, values, gradients)
    }

    /// Evaluates in `f32` with the generated `f32` code (the direction is checked and normalized in `f64`).
    /// Above the generated degrees it evaluates in `f64` and rounds, through a per-thread scratch buffer.
    pub fn eval_f32(&self, d: impl Into<Vec3>, out: &mut [f32]) -> Result<(), BasisError> {
        self.check_len(out.len())?;
        let d = direction_in_domain(self.family, d.into().as_dvec3().to_array())?;
        self.eval_unit_f32(d.map(|c| c as f32), out);
        Ok(())
    }

    /// Evaluates at a direction the caller guarantees to be unit length and in the family's domain (as
    /// [`direction_in_domain`] returns). Outside that contract the values are unspecified (possibly NaN).
    /// Panics if `out` is shorter than [`Basis::len`].
    #[inline]
    pub fn eval_unit(&self, d: [f64; 3], out: &mut [f64]) {
        match &self.engine {
            Engine::Generated { f64, .. } => self.dispatch_to(d, out, *f64),
            Engine::Runtime(r) => r.eval(d, out),
        }
    }

    /// `f32` version of [`Basis::eval_unit`].
    #[inline]
    pub fn eval_unit_f32(&self, d: [f32; 3], out: &mut [f32]) {
        match &self.engine {
            Engine::Generated { f32, .. } => self.dispatch_to(d, out, *f32),
            Engine::Runtime(r) => {
                thread_local! {
                    static SCRATCH: core::cell::RefCell<Vec<f64>> = const { core::cell::RefCell::new(Vec::new()) };
                }
                SCRATCH.with_borrow_mut(|s| {
                    s.resize(self.len(), 0.0);
                    r.eval(d.map(f64::from), s);
                    for (o, v) in out.iter_mut().zip(s.iter()) {
                        *o = *v as f32;
                    }
                });
            }
        }
    }

    #[inline]
    fn dispatch_to<T: Copy + Default>(&self, d: [T; 3], out: &mut [T], f: Kernel<T>) {
        match self.family {
            Family::H6 => {
                let mut full = [T::default(); 9];
                f.call(d[0], d[1], d[2], &mut full);
                let out = &mut out[..6];
                for (o, &i) in out.iter_mut().zip(H6_FROM_HBASIS.iter()) {
                    *o = full[i];
                }
            }
            _ => f.call(d[0], d[1], d[2], out),
        }
    }
}
