//! Batched evaluation: many directions at a time, vectorized across directions.
//!
//! The generator emits every evaluator a second time as a body generic over lane vectors (`Lanes`): the
//! same expansion, with `a · b ± c` contracted to fused multiply-adds and every value handed to a `Sink` in
//! index order (`generated/*::batch`). A sink decides what a value becomes, so one body serves three
//! kernels without ever materializing the basis matrix of a fused one:
//!
//! - [`Basis::eval_batch`]: store it, into [`BasisBlocks`] (blocks of 16 directions, one 64-byte-aligned row of
//!   16 lanes per function);
//! - [`Basis::reconstruct_batch`]: multiply it by its coefficient and add it to a running sum per channel
//!   (the value of a fitted model at each direction);
//! - [`Basis::project_batch`]: multiply it by the sample's weighted value and add it to the function's
//!   accumulator (the projection integral, summed in `f64` every 2048 directions).
//!
//! Drivers are compiled once per instruction set with `#[target_feature]` (SSE2 baseline, AVX2 + FMA,
//! AVX-512F) and chosen once per [`Basis`] by run-time detection ([`BatchLevel::detect`]). Results agree with
//! the scalar generated code to a few ulps: the SSE2 level rounds exactly like it (no contraction), AVX2 and
//! AVX-512 round each contracted `a · b + c` once (tests `tests/tests/batch.rs`).

#![allow(
    clippy::needless_range_loop,
    reason = "loops over lanes, channels and tile vectors index several arrays at once"
)]

mod count;
mod dirs;
pub(crate) mod expln;
mod lanes;
mod latlong;
mod mixture;
mod reconstruct;

pub use count::OpCount;
pub use dirs::{BatchError, UnitDirs, WeightedValues};
pub use latlong::LatLong;
pub(crate) use latlong::ring_solid_angle;
pub use mixture::{MixtureBatch, MixtureBatchError};

use crate::basis::Basis;
use crate::family::Family;
use crate::generated;
pub(crate) use lanes::Lanes;
#[cfg(not(target_arch = "x86_64"))]
use lanes::Scalar;
#[cfg(target_arch = "x86_64")]
use lanes::{F32x4, F32x8, F32x16, F64x2, F64x4, F64x8};
use std::sync::OnceLock;

/// Directions per block of [`BasisBlocks`], for `f32` and `f64` alike (one AVX-512 `f32` vector, two `f64`).
pub const BLOCK: usize = 16;

/// The largest number of functions of a generated basis (degree 10 of the full families).
const MAX_FUNCTIONS: usize = 121;

/// Directions accumulated in the working precision before the projection adds them into its `f64` sums.
const PROJECTION_CHUNK: usize = 2048;

/// Receives the values of one evaluation (in the order the body computes them, not index order).
///
/// Functions of azimuthal order `m > 0` come in pairs `r · cos_m`, `r · sin_m` with the trig factors
/// `(cos_m, sin_m)` shared by every pair of the order (`r` the radial factor of one degree): a sink that
/// only needs linear combinations of the values (the fused reconstruction) sums the `r` and multiplies by
/// `cos_m` and `sin_m` once per order, at [`Sink::end_order`], which follows the order's last pair.
pub(crate) trait Sink<V: Lanes> {
    /// The value of function `k` at the current lanes.
    fn put(&mut self, k: usize, v: V);
    /// The values `r · cos` of function `cos_k` and `r · sin` of `sin_k`.
    #[inline(always)]
    fn put_pair(&mut self, cos_k: usize, sin_k: usize, r: V, cos: V, sin: V) {
        self.put(cos_k, r * cos);
        self.put(sin_k, r * sin);
    }
    /// The pairs with the trig factors `(cos, sin)` are all handed over.
    #[inline(always)]
    fn end_order(&mut self, cos: V, sin: V) {
        let _ = (cos, sin);
    }
}

/// A batched evaluator (a generated marker type per family and degree).
pub(crate) trait Body<T> {
    /// Number of functions.
    const N: usize;
    /// Evaluates at the unit directions `(x, y, z)` of each lane, handing function `k`'s values to `out`.
    /// `tok` proves the instruction set of `V` (every constant is broadcast with it).
    fn eval<V: Lanes<Elem = T>, S: Sink<V>>(tok: V::Token, x: V, y: V, z: V, out: &mut S);
}

/// An operation run with the batched evaluator of a (family, degree) known only at run time.
pub(crate) trait Visit<T> {
    /// What the operation returns.
    type Output;
    /// Runs with evaluator `K`.
    fn visit<K: Body<T>>(self) -> Self::Output;
}

/// `h6`: `hbasis` degree 2 without its functions 5, 6 and 7 (the positions of `H6_FROM_HBASIS`).
#[cfg(feature = "hbasis")]
pub(crate) struct H6;

/// Passes the `h6` subset of `hbasis` degree 2 on, renumbered.
#[cfg(feature = "hbasis")]
struct H6Subset<'a, S>(&'a mut S);

#[cfg(feature = "hbasis")]
impl<V: Lanes, S: Sink<V>> Sink<V> for H6Subset<'_, S> {
    #[inline(always)]
    fn put(&mut self, k: usize, v: V) {
        match k {
            0..=4 => self.0.put(k, v),
            8 => self.0.put(5, v),
            _ => {}
        }
    }
}

#[cfg(feature = "hbasis")]
impl<T> Body<T> for H6
where
    generated::hbasis::batch::Hbasis2: Body<T>,
{
    const N: usize = 6;
    #[inline(always)]
    fn eval<V: Lanes<Elem = T>, S: Sink<V>>(tok: V::Token, x: V, y: V, z: V, out: &mut S) {
        generated::hbasis::batch::Hbasis2::eval(tok, x, y, z, &mut H6Subset(out));
    }
}

/// The instruction set of the batched kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum BatchLevel {
    /// One lane at a time (architectures other than x86-64).
    Portable,
    /// x86-64 baseline: 4 `f32` or 2 `f64` lanes, multiplication and addition rounded separately.
    Sse2,
    /// AVX2 with FMA: 8 `f32` or 4 `f64` lanes, fused multiply-adds.
    Avx2,
    /// AVX-512 F, VL, DQ and BW (with AVX2 and FMA): 16 `f32` or 8 `f64` lanes, fused multiply-adds.
    Avx512,
}

impl BatchLevel {
    /// The widest level this CPU runs (detected once, then cached).
    pub fn detect() -> BatchLevel {
        static LEVEL: OnceLock<BatchLevel> = OnceLock::new();
        *LEVEL.get_or_init(|| {
            #[cfg(target_arch = "x86_64")]
            {
                // the tokens' detection: the one detector of the workspace
                if lanes::Avx512::detect().is_some() {
                    BatchLevel::Avx512
                } else if lanes::Avx2Fma::detect().is_some() {
                    BatchLevel::Avx2
                } else {
                    BatchLevel::Sse2
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            BatchLevel::Portable
        })
    }

    /// The baseline of this architecture, which every CPU of it runs: [`BatchLevel::Sse2`] on x86-64,
    /// [`BatchLevel::Portable`] elsewhere.
    pub fn baseline() -> BatchLevel {
        if cfg!(target_arch = "x86_64") {
            BatchLevel::Sse2
        } else {
            BatchLevel::Portable
        }
    }

    /// Every level this build has kernels for and this CPU runs, narrowest first.
    pub fn available() -> Vec<BatchLevel> {
        let best = BatchLevel::detect();
        [
            BatchLevel::Portable,
            BatchLevel::Sse2,
            BatchLevel::Avx2,
            BatchLevel::Avx512,
        ]
        .into_iter()
        .filter(|l| l.compiled() && *l <= best)
        .collect()
    }

    /// Whether this build has kernels of this level (x86-64: SSE2, AVX2, AVX-512; elsewhere: portable).
    fn compiled(self) -> bool {
        if cfg!(target_arch = "x86_64") {
            self != BatchLevel::Portable
        } else {
            self == BatchLevel::Portable
        }
    }

    /// Lanes of one vector of `f32` (`f64` has half as many).
    pub fn lanes_f32(self) -> usize {
        match self {
            BatchLevel::Portable => 1,
            BatchLevel::Sse2 => 4,
            BatchLevel::Avx2 => 8,
            BatchLevel::Avx512 => 16,
        }
    }

    /// The level's name: `portable`, `sse2`, `avx2+fma` or `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            BatchLevel::Portable => "portable",
            BatchLevel::Sse2 => "sse2",
            BatchLevel::Avx2 => "avx2+fma",
            BatchLevel::Avx512 => "avx512",
        }
    }
}

/// The values of a basis at many directions, in blocks of [`BLOCK`] directions: block `b` holds one row of
/// `BLOCK` lanes per function, function-major, each row 64-byte aligned (for `f32` exactly one cache line).
/// Direction `i` of function `k` is at `rows[(i / BLOCK) * len + k][i % BLOCK]`. Lanes past the last direction
/// hold the basis at `(0, 0, 1)`.
///
/// ```
/// use sfr_core::{Basis, BasisBlocks, Family, batch::UnitDirs};
/// let sh = Basis::new(Family::Sh, 2)?;
/// let (x, y, z) = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]);
/// let mut values = BasisBlocks::new();
/// sh.eval_batch(&UnitDirs::new(&x, &y, &z)?, &mut values)?;
/// let mut one = [0.0; 9];
/// sh.eval([1.0, 0.0, 0.0], &mut one)?; // direction 1 is (x[1], y[1], z[1])
/// for k in 0..9 {
///     assert!((values.get(1, k) - one[k]).abs() < 1e-15);
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, Default)]
pub struct BasisBlocks<T> {
    rows: Vec<Row<T>>,
    directions: usize,
    functions: usize,
}

/// One 64-byte-aligned row of [`BLOCK`] lanes.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub struct Row<T>(pub [T; BLOCK]);

impl<T: Copy + Default> BasisBlocks<T> {
    /// An empty buffer (sized by the first evaluation; reused without reallocating afterwards).
    pub fn new() -> BasisBlocks<T> {
        BasisBlocks {
            rows: Vec::new(),
            directions: 0,
            functions: 0,
        }
    }

    /// Sizes the buffer for `directions` x `functions`; nothing is written when it already has that shape
    /// (a reused buffer: the stores would cost evaluation time, whose limit is the store port).
    #[inline]
    fn reset(&mut self, directions: usize, functions: usize) {
        if self.directions != directions || self.functions != functions {
            self.directions = directions;
            self.functions = functions;
            self.rows
                .resize(directions.div_ceil(BLOCK) * functions, Row::default());
        }
    }

    /// Number of directions evaluated.
    pub fn directions(&self) -> usize {
        self.directions
    }

    /// Number of functions per direction.
    pub fn functions(&self) -> usize {
        self.functions
    }

    /// Value of function `k` at direction `i`. Panics if either is out of range.
    pub fn get(&self, i: usize, k: usize) -> T {
        assert!(
            i < self.directions && k < self.functions,
            "index out of range"
        );
        self.rows[(i / BLOCK) * self.functions + k].0[i % BLOCK]
    }

    /// The rows: block by block, `functions()` rows of [`BLOCK`] lanes each.
    pub fn rows(&self) -> &[Row<T>] {
        &self.rows
    }

    /// The values of direction `i` (all functions) into `out[..functions()]`. Panics if out of range.
    pub fn direction_into(&self, i: usize, out: &mut [T]) {
        assert!(i < self.directions, "index out of range");
        let block = &self.rows[(i / BLOCK) * self.functions..][..self.functions];
        for (o, row) in out[..self.functions].iter_mut().zip(block) {
            *o = row.0[i % BLOCK];
        }
    }
}

/// Scalar types with batched kernels: `f32` and `f64`.
pub(crate) trait Elem: Copy + Default + Into<f64> + expln::Consts + 'static {
    #[cfg(target_arch = "x86_64")]
    type Sse: lanes::LaneBits<Elem = Self, Token = lanes::Sse2>;
    #[cfg(target_arch = "x86_64")]
    type Avx2: lanes::LaneBits<Elem = Self, Token = lanes::Avx2Fma>;
    #[cfg(target_arch = "x86_64")]
    type Avx512: lanes::LaneBits<Elem = Self, Token = lanes::Avx512>
        + lanes::Split3
        + lanes::LaneSum;
    #[cfg(not(target_arch = "x86_64"))]
    type Portable: lanes::LaneBits<Elem = Self, Token = lanes::Free>;
    fn from_f64(v: f64) -> Self;
    /// Runs `f` with this thread's tile buffer of the fused kernels (grown on first use, then reused).
    fn with_tile<R>(f: impl FnOnce(&mut Vec<Row<Self>>) -> R) -> R;
    /// `op` with the batched evaluator of `(family, degree)`, `degree` at most the generated maximum; `None`
    /// when the family's feature is off.
    fn visit_family<O: Visit<Self>>(family: Family, degree: u32, op: O) -> Option<O::Output>;
    /// This precision's kernel of `k`.
    fn kernel_of(k: &Kernels) -> EvalRows<Self>;
}

macro_rules! elem {
    ($t:ident, $visit:ident, $sse:ident, $avx2:ident, $avx512:ident) => {
        impl Elem for $t {
            #[cfg(target_arch = "x86_64")]
            type Sse = $sse;
            #[cfg(target_arch = "x86_64")]
            type Avx2 = $avx2;
            #[cfg(target_arch = "x86_64")]
            type Avx512 = $avx512;
            #[cfg(not(target_arch = "x86_64"))]
            type Portable = Scalar<$t>;
            #[inline(always)]
            fn from_f64(v: f64) -> $t {
                v as $t
            }
            fn with_tile<R>(f: impl FnOnce(&mut Vec<Row<$t>>) -> R) -> R {
                thread_local! {
                    static TILE: core::cell::RefCell<Vec<Row<$t>>> = const { core::cell::RefCell::new(Vec::new()) };
                }
                TILE.with_borrow_mut(f)
            }
            #[inline(always)]
            fn kernel_of(k: &Kernels) -> EvalRows<$t> {
                k.$t
            }
            fn visit_family<O: Visit<$t>>(family: Family, degree: u32, op: O) -> Option<O::Output> {
                generated::$visit(family, degree, op)
            }
        }
    };
}
elem!(f32, visit_family_f32, F32x4, F32x8, F32x16);
elem!(f64, visit_family_f64, F64x2, F64x4, F64x8);

/// The directions of one block, padded with `(0, 0, 1)` (valid in every family's domain) past `n`.
#[inline(always)]
fn padded<T: Elem>(x: &[T], y: &[T], z: &[T], start: usize) -> [[T; BLOCK]; 3] {
    let mut p = [[T::ZERO; BLOCK]; 3];
    p[2] = [T::ONE; BLOCK];
    let n = x.len() - start;
    p[0][..n].copy_from_slice(&x[start..]);
    p[1][..n].copy_from_slice(&y[start..]);
    p[2][..n].copy_from_slice(&z[start..]);
    p
}

// ---------------------------------------------------------------------------------------------------------
// The evaluation kernels: one per (family, degree, precision, instruction set)

/// Stores value `k` into row `k` of one block, at lane offset `off`.
struct Store<'a, T> {
    rows: &'a mut [Row<T>],
    off: usize,
}

impl<V: Lanes> Sink<V> for Store<'_, V::Elem> {
    #[inline(always)]
    fn put(&mut self, k: usize, v: V) {
        v.store(&mut self.rows[k].0[self.off..]);
    }
}

/// Unit directions as structure of arrays, all of one length.
#[derive(Clone, Copy)]
pub(crate) struct Dirs<'a, T> {
    x: &'a [T],
    y: &'a [T],
    z: &'a [T],
}

impl<'a, T: BatchFloat> From<&UnitDirs<'a, T>> for Dirs<'a, T> {
    fn from(d: &UnitDirs<'a, T>) -> Dirs<'a, T> {
        Dirs {
            x: d.x(),
            y: d.y(),
            z: d.z(),
        }
    }
}

impl<'a, T> Dirs<'a, T> {
    /// Runs `kernel` at these directions.
    ///
    /// # Safety
    /// The kernel's instruction set must be present (`KernelOf` serves only levels that
    /// [`BatchLevel::detect`]/[`BatchLevel::available`] vouched for).
    #[inline(always)]
    #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
    unsafe fn run(self, kernel: EvalRows<T>, rows: &mut [Row<T>]) {
        let n = self.x.len();
        assert!(
            self.y.len() == n && self.z.len() == n,
            "x, y, z lengths differ"
        );
        // SAFETY: the instruction set is present: the caller's contract
        unsafe { kernel(self, rows) }
    }

    fn range(self, r: core::ops::Range<usize>) -> Dirs<'a, T> {
        Dirs {
            x: &self.x[r.clone()],
            y: &self.y[r.clone()],
            z: &self.z[r],
        }
    }
}

/// Evaluates `K` at the whole blocks of directions into `rows` and returns the rows of the last, partial
/// block if there is one (`ceil(n / BLOCK) · K::N` rows in all). Inlined into one `#[target_feature]` function
/// per instruction set.
#[inline(always)]
fn eval_blocks<'r, T: Elem, K: Body<T>, V: Lanes<Elem = T>>(
    tok: V::Token,
    d: Dirs<'_, T>,
    rows: &'r mut [Row<T>],
) -> Option<&'r mut [Row<T>]> {
    // whole blocks as arrays: their lengths are constants to LLVM, so the loop has no bounds checks
    let (xs, ys, zs) = (
        d.x.as_chunks::<BLOCK>().0,
        d.y.as_chunks::<BLOCK>().0,
        d.z.as_chunks::<BLOCK>().0,
    );
    let full = xs.len();
    let (whole, last) = rows.split_at_mut(full * K::N);
    for (((block, x), y), z) in whole.chunks_exact_mut(K::N).zip(xs).zip(ys).zip(zs) {
        let mut off = 0;
        while off < BLOCK {
            let (x, y, z) = (
                V::load(tok, &x[off..]),
                V::load(tok, &y[off..]),
                V::load(tok, &z[off..]),
            );
            K::eval(tok, x, y, z, &mut Store { rows: block, off });
            off += V::W;
        }
    }
    (full * BLOCK < d.x.len()).then_some(last)
}

/// A kernel: `kernel(dirs, rows)` evaluates the unit directions `dirs` into `rows` (at least
/// `ceil(n / BLOCK)` times the basis' functions; it panics if fewer). Called through [`Dirs::run`].
///
/// # Safety
/// The instruction set it was compiled for must be present (checked by [`BatchLevel::detect`] before one is
/// taken).
type EvalRows<T> = for<'a, 'b> unsafe fn(Dirs<'a, T>, &'b mut [Row<T>]);

/// The kernel of one level: `$token` makes the level's token, which the compiler allows only inside a function
/// compiled for the level's features. The last, partial block is copied into a padded whole block and
/// evaluated by a call of the kernel itself, so the body is compiled once per kernel, not twice.
macro_rules! level_kernel {
    ($(#[$cfg:meta])* $eval:ident, $lanes:ident, $token:expr $(, $feature:literal)?) => {
        $(#[$cfg])*
        $(#[target_feature(enable = $feature)])?
        #[allow(unsafe_code, reason = "a kernel of an instruction set detected at run time")]
        unsafe fn $eval<T: Elem, K: Body<T>>(d: Dirs<'_, T>, rows: &mut [Row<T>]) {
            let tok = $token;
            let rows = &mut rows[..d.x.len().div_ceil(BLOCK) * K::N];
            if let Some(last) = eval_blocks::<T, K, T::$lanes>(tok, d, rows) {
                // the directions past the whole blocks, padded with (0, 0, 1)
                let p = padded(d.x, d.y, d.z, d.x.len() / BLOCK * BLOCK);
                let whole = Dirs { x: &p[0], y: &p[1], z: &p[2] };
                // SAFETY: this kernel runs, so its instruction set is present; `whole` is one block and
                // `last` its `K::N` rows
                unsafe { $eval::<T, K>(whole, last) };
            }
        }
    };
}

level_kernel!(
    #[cfg(target_arch = "x86_64")]
    eval_sse2,
    Sse,
    lanes::Sse2::new()
);
level_kernel!(
    #[cfg(target_arch = "x86_64")]
    eval_avx2,
    Avx2,
    lanes::Avx2Fma::here(),
    "avx2,fma"
);
level_kernel!(
    #[cfg(target_arch = "x86_64")]
    eval_avx512,
    Avx512,
    lanes::Avx512::here(),
    "avx512f,avx512vl,avx2,fma"
);
level_kernel!(
    #[cfg(not(target_arch = "x86_64"))]
    eval_portable,
    Portable,
    lanes::Free
);

/// Picks the kernel of a level (the visitor of [`Elem::visit_family`]).
struct KernelOf(BatchLevel);

impl<T: Elem> Visit<T> for KernelOf {
    type Output = EvalRows<T>;
    fn visit<K: Body<T>>(self) -> EvalRows<T> {
        match self.0 {
            #[cfg(target_arch = "x86_64")]
            BatchLevel::Sse2 => eval_sse2::<T, K>,
            #[cfg(target_arch = "x86_64")]
            BatchLevel::Avx2 => eval_avx2::<T, K>,
            #[cfg(target_arch = "x86_64")]
            BatchLevel::Avx512 => eval_avx512::<T, K>,
            #[cfg(not(target_arch = "x86_64"))]
            BatchLevel::Portable => eval_portable::<T, K>,
            #[allow(unreachable_patterns, reason = "levels of other architectures")]
            _ => unreachable!("a Basis only holds a level this build compiled and this CPU runs"),
        }
    }
}

/// The evaluation kernels of one generated basis at one level, both precisions, looked up once when the
/// basis or its level is set, so that a call goes straight to its kernel.
#[derive(Clone, Copy)]
pub(crate) struct Kernels {
    f32: EvalRows<f32>,
    f64: EvalRows<f64>,
}

impl Kernels {
    /// The kernels of `(family, degree)` at `level`; `degree` at most the generated maximum and `level` one
    /// this CPU runs (the caller's checks; a kernel is only called through a [`Basis`] holding `level`).
    pub(crate) fn of(family: Family, degree: u32, level: BatchLevel) -> Option<Kernels> {
        Some(Kernels {
            f32: f32::visit_family(family, degree, KernelOf(level))?,
            f64: f64::visit_family(family, degree, KernelOf(level))?,
        })
    }
}

#[cfg(feature = "gradient")]
impl Kernels {
    /// The gradient kernels of `(family, degree)` at `level` (`4 n` functions: each value, then its
    /// surface gradient), under the contract of [`Kernels::of`].
    pub(crate) fn gradient_of(family: Family, degree: u32, level: BatchLevel) -> Option<Kernels> {
        Some(Kernels {
            f32: generated::visit_gradient_family::<f32, _>(family, degree, KernelOf(level))?,
            f64: generated::visit_gradient_family::<f64, _>(family, degree, KernelOf(level))?,
        })
    }
}

/// A scalar gradient evaluator: unit direction `(x, y, z)`, then each function's value and surface gradient
/// (slices at least the basis' length long).
#[cfg(feature = "gradient")]
pub(crate) type GradientEval<T> = fn(T, T, T, &mut [T], &mut [[T; 3]]);

/// The scalar gradient evaluator of `(family, degree)` in precision `T`: the batched body on one lane
/// ([`lanes::Scalar`]); `degree` at most the generated maximum (the caller's check), `None` when the family's
/// feature is off.
#[cfg(feature = "gradient")]
pub(crate) fn scalar_gradient<T: Elem>(family: Family, degree: u32) -> Option<GradientEval<T>>
where
    lanes::Scalar<T>: Lanes<Elem = T, Token = lanes::Free>,
{
    generated::visit_gradient_family(family, degree, ScalarGradientOf)
}

/// Picks the one-lane gradient evaluator (the visitor of [`scalar_gradient`]).
#[cfg(feature = "gradient")]
struct ScalarGradientOf;

#[cfg(feature = "gradient")]
impl<T: Copy> Visit<T> for ScalarGradientOf
where
    lanes::Scalar<T>: Lanes<Elem = T, Token = lanes::Free>,
{
    type Output = GradientEval<T>;
    fn visit<K: Body<T>>(self) -> GradientEval<T> {
        scalar_gradient_of::<T, K>
    }
}

/// Function `4k` of a gradient body into `values[k]`, `4k + 1 ..= 4k + 3` into `gradients[k]`.
#[cfg(feature = "gradient")]
struct SplitGradient<'a, T> {
    values: &'a mut [T],
    gradients: &'a mut [[T; 3]],
}

#[cfg(feature = "gradient")]
impl<T: Copy> Sink<lanes::Scalar<T>> for SplitGradient<'_, T>
where
    lanes::Scalar<T>: Lanes<Elem = T>,
{
    #[inline(always)]
    fn put(&mut self, k: usize, v: lanes::Scalar<T>) {
        match k % 4 {
            0 => self.values[k / 4] = v.0,
            j => self.gradients[k / 4][j - 1] = v.0,
        }
    }
}

#[cfg(feature = "gradient")]
fn scalar_gradient_of<T: Copy, K: Body<T>>(
    x: T,
    y: T,
    z: T,
    values: &mut [T],
    gradients: &mut [[T; 3]],
) where
    lanes::Scalar<T>: Lanes<Elem = T, Token = lanes::Free>,
{
    let n = K::N / 4;
    let mut sink = SplitGradient {
        values: &mut values[..n],
        gradients: &mut gradients[..n],
    };
    K::eval::<lanes::Scalar<T>, _>(
        lanes::Free,
        lanes::Scalar(x),
        lanes::Scalar(y),
        lanes::Scalar(z),
        &mut sink,
    );
}

impl<T: BatchFloat> BasisBlocks<T> {
    /// Evaluates the `functions` functions of the kernels `k` at the directions `d` into these blocks
    /// (resized).
    ///
    /// # Safety
    /// `k`'s instruction set must be present (kernels of a level that [`BatchLevel::available`] lists).
    #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
    pub(crate) unsafe fn fill(&mut self, k: &Kernels, d: Dirs<'_, T>, functions: usize) {
        self.reset(d.x.len(), functions);
        // SAFETY: the caller's contract
        unsafe { d.run(T::kernel_of(k), &mut self.rows) }
    }
}

impl core::fmt::Debug for Kernels {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Kernels { .. }")
    }
}

// ---------------------------------------------------------------------------------------------------------
// Fused kernels: a tile of directions is evaluated into an L1-resident buffer by the kernel above, then
// consumed there; the basis matrix of all directions never exists. One instance per (precision, level,
// channels), independent of the family and degree.

/// Blocks per tile: 64 `f32` or 32 `f64` directions (31 KiB of values at 121 functions).
const fn tile_blocks<T>() -> usize {
    16 / size_of::<T>()
}

/// Row `k` of vector `p` of a tile (vectors numbered across blocks).
#[inline(always)]
fn tile_vector<T: Elem, V: Lanes<Elem = T>>(
    tok: V::Token,
    rows: &[Row<T>],
    n_fn: usize,
    p: usize,
    k: usize,
) -> V {
    let per_block = BLOCK / V::W;
    V::load(
        tok,
        &rows[(p / per_block) * n_fn + k].0[(p % per_block) * V::W..],
    )
}

/// `Σ_k c_{k,ch} B_k` for the `G` (at most 4) vectors of a tile from `p0` on, two partial sums (even and odd
/// `k`) each; entries past `G` are zero.
#[inline(always)]
fn dot<T: Elem, V: Lanes<Elem = T>, const C: usize, const G: usize>(
    tok: V::Token,
    rows: &[Row<T>],
    n_fn: usize,
    p0: usize,
    coefficients: &[T],
) -> [[V; 4]; C] {
    let zero = V::splat(tok, T::ZERO);
    let mut even = [[zero; G]; C];
    let mut odd = [[zero; G]; C];
    let mut k = 0;
    while k + 2 <= n_fn {
        let mut v0 = [zero; G];
        let mut v1 = [zero; G];
        for j in 0..G {
            v0[j] = tile_vector::<T, V>(tok, rows, n_fn, p0 + j, k);
            v1[j] = tile_vector::<T, V>(tok, rows, n_fn, p0 + j, k + 1);
        }
        for c in 0..C {
            let c0 = V::splat(tok, coefficients[k * C + c]);
            let c1 = V::splat(tok, coefficients[(k + 1) * C + c]);
            for j in 0..G {
                even[c][j] = c0.mul_add(v0[j], even[c][j]);
                odd[c][j] = c1.mul_add(v1[j], odd[c][j]);
            }
        }
        k += 2;
    }
    if k < n_fn {
        for j in 0..G {
            let v = tile_vector::<T, V>(tok, rows, n_fn, p0 + j, k);
            for c in 0..C {
                even[c][j] = V::splat(tok, coefficients[k * C + c]).mul_add(v, even[c][j]);
            }
        }
    }
    let mut out = [[zero; 4]; C];
    for c in 0..C {
        for j in 0..G {
            out[c][j] = even[c][j] + odd[c][j];
        }
    }
    out
}

/// `out[i·C + c] = Σ_k coefficients[k·C + c] · B_k(d_i)`.
#[inline(always)]
fn reconstruct_rows<T: Elem, V: Lanes<Elem = T>, const C: usize>(
    tok: V::Token,
    kernel: EvalRows<T>,
    n_fn: usize,
    d: Dirs<'_, T>,
    coefficients: &[T],
    out: &mut [T],
    buf: &mut [Row<T>],
) {
    let tile = tile_blocks::<T>() * BLOCK;
    let coefficients = &coefficients[..n_fn * C];
    let n = d.x.len();
    let mut start = 0;
    while start < n {
        let end = (start + tile).min(n);
        let rows = &mut buf[..(end - start).div_ceil(BLOCK) * n_fn];
        // SAFETY: the kernel's instruction set is present (`KernelOf` is only asked for detected levels)
        #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
        unsafe {
            d.range(start..end).run(kernel, rows)
        };
        // the tile's vectors in groups of 4: one coefficient broadcast serves 4 row loads
        let per_block = BLOCK / V::W;
        let vectors = (end - start).div_ceil(V::W);
        let mut p0 = 0;
        while p0 < vectors {
            // four vectors at a time; the last few of a partial tile one by one
            let g = if vectors - p0 >= 4 { 4 } else { 1 };
            let sums = if g == 4 {
                dot::<T, V, C, 4>(tok, rows, n_fn, p0, coefficients)
            } else {
                dot::<T, V, C, 1>(tok, rows, n_fn, p0, coefficients)
            };
            for j in 0..g {
                let p = p0 + j;
                let o = start + (p / per_block) * BLOCK + (p % per_block) * V::W;
                let valid = (end - o).min(V::W);
                if C == 1 && valid == V::W {
                    sums[0][j].store(&mut out[o..]);
                } else {
                    let mut lanes = [[T::ZERO; BLOCK]; C];
                    for c in 0..C {
                        sums[c][j].store(&mut lanes[c]);
                    }
                    for i in 0..valid {
                        for c in 0..C {
                            out[(o + i) * C + c] = lanes[c][i];
                        }
                    }
                }
            }
            p0 += g;
        }
        start = end;
    }
}

/// `out[k·C + c] += Σ_i w_i f_{i,c} B_k(d_i)`.
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "an inlined kernel body: the token is zero-sized, the rest its operands"
)]
fn project_rows<T: Elem, V: Lanes<Elem = T>, const C: usize>(
    tok: V::Token,
    kernel: EvalRows<T>,
    n_fn: usize,
    d: Dirs<'_, T>,
    values: &[T],
    weights: &[T],
    out: &mut [f64],
    buf: &mut [Row<T>],
) {
    const MAX_VECTORS: usize = 64;
    let tile = tile_blocks::<T>() * BLOCK;
    let zero = V::splat(tok, T::ZERO);
    let mut acc = [[zero; C]; MAX_FUNCTIONS];
    let acc = &mut acc[..n_fn];
    // weight times value per channel for every vector of a tile; entries 0..vectors are set for each tile
    let mut wf = [[zero; MAX_VECTORS]; C];
    let n = d.x.len();
    let mut chunk_start = 0;
    while chunk_start < n {
        let chunk_end = (chunk_start + PROJECTION_CHUNK).min(n);
        acc.fill([zero; C]);
        let mut start = chunk_start;
        while start < chunk_end {
            let end = (start + tile).min(chunk_end);
            let blocks = (end - start).div_ceil(BLOCK);
            let rows = &mut buf[..blocks * n_fn];
            // SAFETY: as in `reconstruct_rows`
            #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
            unsafe {
                d.range(start..end).run(kernel, rows)
            };
            // (0 in lanes past the end)
            let per_block = BLOCK / V::W;
            let vectors = blocks * per_block;
            for p in 0..vectors {
                let o = start + p * V::W;
                let valid = end.saturating_sub(o).min(V::W);
                if C == 1 && valid == V::W {
                    // the product in T equals the f64 product rounded to T (exact in f64 for f32 inputs)
                    wf[0][p] = V::load(tok, &weights[o..]) * V::load(tok, &values[o..]);
                    continue;
                }
                let mut lanes = [[T::ZERO; BLOCK]; C];
                for i in 0..valid {
                    let w: f64 = weights[o + i].into();
                    for c in 0..C {
                        let v: f64 = values[(o + i) * C + c].into();
                        lanes[c][i] = T::from_f64(w * v);
                    }
                }
                for c in 0..C {
                    wf[c][p] = V::load(tok, &lanes[c]);
                }
            }
            let full = tile_blocks::<T>() * per_block;
            if vectors == full {
                // a whole tile: a constant trip count (unrolled), two partial sums
                for (k, a) in acc.iter_mut().enumerate() {
                    for c in 0..C {
                        let (mut s0, mut s1) = (a[c], zero);
                        let mut p = 0;
                        while p + 2 <= full {
                            s0 = wf[c][p].mul_add(tile_vector::<T, V>(tok, rows, n_fn, p, k), s0);
                            s1 = wf[c][p + 1]
                                .mul_add(tile_vector::<T, V>(tok, rows, n_fn, p + 1, k), s1);
                            p += 2;
                        }
                        if p < full {
                            s0 = wf[c][p].mul_add(tile_vector::<T, V>(tok, rows, n_fn, p, k), s0);
                        }
                        a[c] = s0 + s1;
                    }
                }
            } else {
                for (k, a) in acc.iter_mut().enumerate() {
                    for c in 0..C {
                        let mut s = a[c];
                        for p in 0..vectors {
                            s = wf[c][p].mul_add(tile_vector::<T, V>(tok, rows, n_fn, p, k), s);
                        }
                        a[c] = s;
                    }
                }
            }
            start = end;
        }
        for (k, a) in acc.iter().enumerate() {
            for c in 0..C {
                let mut lanes = [T::ZERO; BLOCK];
                a[c].store(&mut lanes);
                out[k * C + c] += lanes[..V::W].iter().map(|&v| v.into()).sum::<f64>();
            }
        }
        chunk_start = chunk_end;
    }
}

/// A fused job.
enum Fused<'a, T> {
    Reconstruct {
        coefficients: &'a [T],
        out: &'a mut [T],
    },
    Project {
        values: &'a [T],
        weights: &'a [T],
        out: &'a mut [f64],
    },
}

#[inline(always)]
fn fused<T: Elem, V: Lanes<Elem = T>, const C: usize>(
    tok: V::Token,
    kernel: EvalRows<T>,
    n_fn: usize,
    d: Dirs<'_, T>,
    job: Fused<'_, T>,
    buf: &mut [Row<T>],
) {
    match job {
        Fused::Reconstruct { coefficients, out } => {
            reconstruct_rows::<T, V, C>(tok, kernel, n_fn, d, coefficients, out, buf);
        }
        Fused::Project {
            values,
            weights,
            out,
        } => project_rows::<T, V, C>(tok, kernel, n_fn, d, values, weights, out, buf),
    }
}

#[cfg(target_arch = "x86_64")]
fn fused_sse2<T: Elem, const C: usize>(
    k: EvalRows<T>,
    n: usize,
    d: Dirs<'_, T>,
    j: Fused<'_, T>,
    buf: &mut [Row<T>],
) {
    fused::<T, T::Sse, C>(lanes::Sse2::new(), k, n, d, j, buf);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn fused_avx2<T: Elem, const C: usize>(
    k: EvalRows<T>,
    n: usize,
    d: Dirs<'_, T>,
    j: Fused<'_, T>,
    buf: &mut [Row<T>],
) {
    fused::<T, T::Avx2, C>(lanes::Avx2Fma::here(), k, n, d, j, buf);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn fused_avx512<T: Elem, const C: usize>(
    k: EvalRows<T>,
    n: usize,
    d: Dirs<'_, T>,
    j: Fused<'_, T>,
    buf: &mut [Row<T>],
) {
    fused::<T, T::Avx512, C>(lanes::Avx512::here(), k, n, d, j, buf);
}

/// Runs a fused job with `C` channels at `level`.
#[allow(
    unsafe_code,
    reason = "calling target_feature functions after feature detection"
)]
fn run_fused<T: Elem, const C: usize>(
    level: BatchLevel,
    kernel: EvalRows<T>,
    n_fn: usize,
    d: Dirs<'_, T>,
    job: Fused<'_, T>,
) {
    // the tile buffer is taken here, outside the `#[target_feature]` functions (a closure inside them would
    // be compiled without their features)
    T::with_tile(|buf| {
        let need = tile_blocks::<T>() * n_fn;
        if buf.len() < need {
            buf.resize(need, Row::default());
        }
        let buf = &mut buf[..need];
        match level {
            #[cfg(target_arch = "x86_64")]
            BatchLevel::Sse2 => fused_sse2::<T, C>(kernel, n_fn, d, job, buf),
            // SAFETY: a `Basis` holds `Avx2` only if `BatchLevel::detect` found avx2 and fma.
            #[cfg(target_arch = "x86_64")]
            BatchLevel::Avx2 => unsafe { fused_avx2::<T, C>(kernel, n_fn, d, job, buf) },
            // SAFETY: a `Basis` holds `Avx512` only if `BatchLevel::detect` found avx512f, avx512vl, avx2,
            // fma.
            #[cfg(target_arch = "x86_64")]
            BatchLevel::Avx512 => unsafe { fused_avx512::<T, C>(kernel, n_fn, d, job, buf) },
            #[cfg(not(target_arch = "x86_64"))]
            BatchLevel::Portable => {
                fused::<T, T::Portable, C>(lanes::Free, kernel, n_fn, d, job, buf)
            }
            #[allow(unreachable_patterns, reason = "levels of other architectures")]
            _ => unreachable!("a Basis only holds a level this build compiled and this CPU runs"),
        }
    });
}

// ---------------------------------------------------------------------------------------------------------
// The public API

/// [`BatchError::LengthMismatch`] unless `got == expected`.
fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), BatchError> {
    if got == expected {
        Ok(())
    } else {
        Err(BatchError::LengthMismatch {
            what,
            expected,
            got,
        })
    }
}

impl Basis {
    /// The generated kernel of this basis at its batch level. Panics for a runtime basis.
    fn kernel<T: Elem>(&self) -> EvalRows<T> {
        T::kernel_of(self.batch_kernels().expect("a generated basis"))
    }

    /// Reconstruction of one or three channels: inside the evaluator where this level has such kernels
    /// ([`reconstruct`]), else by tiles.
    fn reconstruct_fused<T: Elem>(
        &self,
        channels: usize,
        dirs: Dirs<'_, T>,
        coefficients: &[T],
        out: &mut [T],
    ) {
        let (family, degree, level) = (self.family(), self.degree(), self.batch_level());
        let kernel = if channels == 3 {
            T::visit_family(family, degree, reconstruct::ReconstructOf::<3>(level)).flatten()
        } else {
            T::visit_family(family, degree, reconstruct::ReconstructOf::<1>(level)).flatten()
        };
        match kernel {
            Some(kernel) => {
                // SAFETY: `ReconstructOf` returns kernels of this Basis's level only, which
                // `BatchLevel::detect`/`available` vouched for
                #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
                unsafe {
                    kernel(dirs, coefficients, out)
                };
            }
            None => self.run_fused(channels, dirs, Fused::Reconstruct { coefficients, out }),
        }
    }

    /// Runs a fused job of one or three channels.
    fn run_fused<T: Elem>(&self, channels: usize, dirs: Dirs<'_, T>, job: Fused<'_, T>) {
        let (level, kernel, n) = (self.batch_level(), self.kernel::<T>(), self.len());
        if channels == 3 {
            run_fused::<T, 3>(level, kernel, n, dirs, job);
        } else {
            debug_assert_eq!(channels, 1, "other channel counts are split by the caller");
            run_fused::<T, 1>(level, kernel, n, dirs, job);
        }
    }

    /// Evaluates every function at each direction into `out` (resized; see [`BasisBlocks`] for the layout), in
    /// `f32` or `f64`, vectorized across directions at this basis's instruction set ([`Basis::batch_level`]).
    /// Any number of directions works, 0 included. The directions were checked when `dirs` was built
    /// ([`UnitDirs::new`]); a hemispherical basis refuses one below the horizon
    /// ([`BatchError::BelowHorizon`], not clamped, unlike [`Basis::eval`]), and nothing is written then.
    ///
    /// ```
    /// use sfr_core::{Basis, BasisBlocks, Family, batch::UnitDirs};
    /// let sh = Basis::new(Family::Sh, 2)?;
    /// let dirs = UnitDirs::new(&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0], &[1.0, 0.0, 0.0])?;
    /// let mut values = BasisBlocks::new();
    /// sh.eval_batch(&dirs, &mut values)?;
    /// let mut one = [0.0; 9];
    /// sh.eval([1.0, 0.0, 0.0], &mut one)?; // direction 1
    /// assert!((0..9).all(|k| (values.get(1, k) - one[k]).abs() < 1e-15));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn eval_batch<T: BatchFloat>(
        &self,
        dirs: &UnitDirs<'_, T>,
        out: &mut BasisBlocks<T>,
    ) -> Result<(), BatchError> {
        dirs.check_in(self.domain())?;
        self.eval_blocks(dirs.x(), dirs.y(), dirs.z(), out);
        Ok(())
    }

    /// [`Basis::eval_batch`] at directions the caller guarantees to be unit and in the domain (values
    /// unspecified otherwise), as slices of one length.
    #[inline]
    pub(crate) fn eval_blocks<T: BatchFloat>(
        &self,
        x: &[T],
        y: &[T],
        z: &[T],
        out: &mut BasisBlocks<T>,
    ) {
        debug_assert!(x.len() == y.len() && x.len() == z.len());
        match self.batch_kernels() {
            // SAFETY: the kernel's instruction set was detected (`KernelOf` serves only this Basis's level,
            // which `BatchLevel::detect`/`available` vouched for)
            #[allow(unsafe_code, reason = "calling a kernel of a detected instruction set")]
            Some(k) => unsafe { out.fill(k, Dirs { x, y, z }, self.len()) },
            None => {
                out.reset(x.len(), self.len());
                self.eval_batch_runtime(x, y, z, out);
            }
        }
    }

    /// [`Basis::eval_blocks`] of a basis without generated code (degrees past
    /// [`GENERATED_MAX_DEGREE`](crate::GENERATED_MAX_DEGREE)): the runtime recurrence, one direction at a time.
    #[inline(never)]
    fn eval_batch_runtime<T: BatchFloat>(
        &self,
        x: &[T],
        y: &[T],
        z: &[T],
        out: &mut BasisBlocks<T>,
    ) {
        let mut v = vec![0.0f64; self.len()];
        for i in 0..x.len().div_ceil(BLOCK) * BLOCK {
            let d = if i < x.len() {
                [x[i].into(), y[i].into(), z[i].into()]
            } else {
                [0.0, 0.0, 1.0]
            };
            self.eval_unit(d, &mut v);
            for (k, vk) in v.iter().enumerate() {
                out.rows[(i / BLOCK) * self.len() + k].0[i % BLOCK] = T::from_f64(*vk);
            }
        }
    }

    /// The value of a fitted model, `out[i·C + c] = Σ_k coefficients[k·C + c] · B_k(d_i)` for `C = channels`
    /// (coefficients and output interleaved by channel, like RGB pixels), without materializing the basis
    /// values: each is multiplied into the channel sums as soon as it is computed. One and three channels run
    /// fused kernels; other counts run one channel at a time.
    ///
    /// ```
    /// use sfr_core::{Basis, Family, batch::UnitDirs};
    /// let sh = Basis::new(Family::Sh, 1)?;
    /// let c = [1.0, 0.0, 2.0, 0.0]; // Y00 + 2 Y10
    /// let mut out = [0.0; 2];
    /// sh.reconstruct_batch(&c, 1, &UnitDirs::new(&[0.0, 0.0], &[0.0, 0.0], &[1.0, -1.0])?, &mut out)?;
    /// let (y00, y10) = (0.5 / core::f64::consts::PI.sqrt(), 0.5 * (3.0 / core::f64::consts::PI).sqrt());
    /// assert!((out[0] - (y00 + 2.0 * y10)).abs() < 1e-15 && (out[1] - (y00 - 2.0 * y10)).abs() < 1e-15);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// Errors (nothing written): `channels == 0` ([`BatchError::BadChannelCount`]),
    /// `coefficients.len() != len() · channels` or `out.len() != dirs.len() · channels`
    /// ([`BatchError::LengthMismatch`]), a direction below the horizon of a hemispherical basis.
    pub fn reconstruct_batch<T: BatchFloat>(
        &self,
        coefficients: &[T],
        channels: usize,
        dirs: &UnitDirs<'_, T>,
        out: &mut [T],
    ) -> Result<(), BatchError> {
        let n = dirs.len();
        if channels == 0 {
            return Err(BatchError::BadChannelCount(0));
        }
        check_len("coefficients", self.len() * channels, coefficients.len())?;
        check_len("out", n * channels, out.len())?;
        dirs.check_in(self.domain())?;
        self.reconstruct_unchecked(coefficients, channels, dirs.x(), dirs.y(), dirs.z(), out);
        Ok(())
    }

    /// [`Basis::reconstruct_batch`] with every check done by the caller.
    pub(crate) fn reconstruct_unchecked<T: BatchFloat>(
        &self,
        coefficients: &[T],
        channels: usize,
        x: &[T],
        y: &[T],
        z: &[T],
        out: &mut [T],
    ) {
        let n = x.len();
        let dirs = Dirs { x, y, z };
        if !self.is_generated() {
            let mut v = vec![0.0f64; self.len()];
            for i in 0..n {
                self.eval_unit([x[i].into(), y[i].into(), z[i].into()], &mut v);
                for c in 0..channels {
                    let s: f64 = (0..self.len())
                        .map(|k| coefficients[k * channels + c].into() * v[k])
                        .sum();
                    out[i * channels + c] = T::from_f64(s);
                }
            }
        } else if channels == 1 || channels == 3 {
            self.reconstruct_fused(channels, dirs, coefficients, out);
        } else {
            let mut one = vec![T::default(); n];
            for c in 0..channels {
                let coef: Vec<T> = (0..self.len())
                    .map(|k| coefficients[k * channels + c])
                    .collect();
                self.reconstruct_fused(1, dirs, &coef, &mut one);
                for (i, v) in one.iter().enumerate() {
                    out[i * channels + c] = *v;
                }
            }
        }
    }

    /// Adds the projection sums `out[k·C + c] += Σ_i weights[i] · values[i·C + c] · B_k(d_i)` (`C = channels`,
    /// values interleaved by channel) over the directions, without materializing the basis values. Products
    /// are formed in `T`, summed in `T` over at most 2048 directions per lane, then in `f64`. One and three
    /// channels run fused kernels; other counts run one channel at a time.
    ///
    /// ```
    /// use sfr_core::{Basis, Family, batch::{UnitDirs, WeightedValues}};
    /// let sh = Basis::new(Family::Sh, 0)?;
    /// let dirs = UnitDirs::new(&[1.0, 0.0], &[0.0, 0.0], &[0.0, 1.0])?;
    /// let samples = WeightedValues { values: &[2.0, 4.0], weights: &[0.5, 0.25], channels: 1 };
    /// let mut sums = [0.0];
    /// sh.project_batch(samples, &dirs, &mut sums)?;
    /// assert!((sums[0] - 2.0 * 0.5 / core::f64::consts::PI.sqrt()).abs() < 1e-15);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// Errors (nothing added): `channels == 0`, `values`, `weights` or `out` of the wrong length
    /// ([`BatchError::LengthMismatch`]), a direction below the horizon of a hemispherical basis.
    pub fn project_batch<T: BatchFloat>(
        &self,
        samples: WeightedValues<'_, T>,
        dirs: &UnitDirs<'_, T>,
        out: &mut [f64],
    ) -> Result<(), BatchError> {
        let (n, channels) = (dirs.len(), samples.channels);
        if channels == 0 {
            return Err(BatchError::BadChannelCount(0));
        }
        check_len("values", n * channels, samples.values.len())?;
        check_len("weights", n, samples.weights.len())?;
        check_len("out", self.len() * channels, out.len())?;
        dirs.check_in(self.domain())?;
        let (values, weights) = (samples.values, samples.weights);
        let (x, y, z) = (dirs.x(), dirs.y(), dirs.z());
        let dirs = Dirs { x, y, z };
        if !self.is_generated() {
            let mut v = vec![0.0f64; self.len()];
            for i in 0..n {
                self.eval_unit([x[i].into(), y[i].into(), z[i].into()], &mut v);
                let w: f64 = weights[i].into();
                for c in 0..channels {
                    let wf = w * values[i * channels + c].into();
                    for k in 0..self.len() {
                        out[k * channels + c] += wf * v[k];
                    }
                }
            }
        } else if channels == 1 || channels == 3 {
            self.run_fused(
                channels,
                dirs,
                Fused::Project {
                    values,
                    weights,
                    out,
                },
            );
        } else {
            let mut sums = vec![0.0; self.len()];
            for c in 0..channels {
                let vc: Vec<T> = (0..n).map(|i| values[i * channels + c]).collect();
                sums.fill(0.0);
                self.run_fused(
                    1,
                    dirs,
                    Fused::Project {
                        values: &vc,
                        weights,
                        out: &mut sums,
                    },
                );
                for (k, s) in sums.iter().enumerate() {
                    out[k * channels + c] += s;
                }
            }
        }
        Ok(())
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// `f32` or `f64`: the precisions of the batched kernels.
#[allow(
    private_bounds,
    reason = "sealed: the kernels exist for f32 and f64 only"
)]
pub trait BatchFloat: sealed::Sealed + Elem + mixture::MixElem {}
impl BatchFloat for f32 {}
impl BatchFloat for f64 {}
