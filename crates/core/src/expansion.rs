//! A basis expansion: coefficients per channel in a [`Basis`], how they were obtained, SH windowing, and their
//! evaluation at many directions through the batched reconstruction. Fitting them (projection, least squares)
//! is the `sfr-fit` crate's job; storing them, `sfr-io`'s.

use crate::basis::Basis;
use crate::batch::{BatchError, UnitDirs};
use crate::family::Family;
use core::fmt;

/// How coefficients are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FitMethod {
    /// `c_k = (A / Σw) Σ w f B_k` with `A` the domain's area (4π or 2π): exact for quadrature weights.
    Projection,
    /// Weighted linear least squares.
    LeastSquares,
}

impl FitMethod {
    /// `"projection"` or `"lsq"`.
    pub fn name(self) -> &'static str {
        match self {
            FitMethod::Projection => "projection",
            FitMethod::LeastSquares => "lsq",
        }
    }
}

/// Per-band attenuation of SH coefficients against ringing (Sloan 2008, "Stupid Spherical Harmonics Tricks").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Window {
    /// No windowing.
    None,
    /// `h_l = (1 + cos(π l / (L + 1))) / 2`.
    Hann,
    /// Lanczos sigma factors `h_l = sinc(l / (L + 1))`.
    Lanczos,
    /// `h_l = 1 / (1 + λ l² (l + 1)²)`, the minimizer of `‖f - g‖² + λ ‖Δg‖²` (Sloan 2008).
    Sloan {
        /// The strength λ.
        lambda: f64,
    },
}

impl Window {
    /// The factor for band `l` of a degree-`degree` expansion.
    pub fn factor(self, l: u32, degree: u32) -> f64 {
        let x = f64::from(l) / f64::from(degree + 1);
        match self {
            Window::None => 1.0,
            Window::Hann => 0.5 * (1.0 + (core::f64::consts::PI * x).cos()),
            Window::Lanczos => {
                if l == 0 {
                    1.0
                } else {
                    let px = core::f64::consts::PI * x;
                    px.sin() / px
                }
            }
            Window::Sloan { lambda } => {
                let l = f64::from(l);
                1.0 / (1.0 + lambda * l * l * (l + 1.0) * (l + 1.0))
            }
        }
    }

    /// `"none"`, `"hann"`, `"lanczos"` or `"sloan"`.
    pub fn name(self) -> &'static str {
        match self {
            Window::None => "none",
            Window::Hann => "hann",
            Window::Lanczos => "lanczos",
            Window::Sloan { .. } => "sloan",
        }
    }
}

/// Windowing was asked for a family other than SH ([`FittedBasis::apply_window`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct WindowNotSupported {
    /// The family.
    pub family: Family,
}

impl fmt::Display for WindowNotSupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "windowing is defined for 'sh' only, not '{}'",
            self.family
        )
    }
}

impl std::error::Error for WindowNotSupported {}

/// How an expansion's coefficients were obtained: plain data recorded beside them (model files store it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitInfo {
    /// The method used.
    pub method: FitMethod,
    /// Tikhonov weight used.
    pub regularization: f64,
    /// Condition number of the weighted design matrix (least squares only).
    pub condition: Option<f64>,
    /// Samples that lay in the family's domain and were used.
    pub samples_used: usize,
}

impl Default for FitInfo {
    /// A projection with no regularization, no condition number and no samples recorded.
    fn default() -> FitInfo {
        FitInfo {
            method: FitMethod::Projection,
            regularization: 0.0,
            condition: None,
            samples_used: 0,
        }
    }
}

/// Coefficients that cannot form an expansion ([`FittedBasis::new`]).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ExpansionError {
    /// No channel was given.
    NoChannels,
    /// A channel does not have one coefficient per basis function.
    WrongLength {
        /// The channel.
        channel: usize,
        /// The basis's function count.
        expected: usize,
        /// The channel's coefficient count.
        got: usize,
    },
    /// A coefficient is NaN or infinite.
    NonFinite {
        /// The channel.
        channel: usize,
        /// Index of the coefficient.
        index: usize,
    },
}

impl fmt::Display for ExpansionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ExpansionError::NoChannels => write!(f, "an expansion needs at least one channel"),
            ExpansionError::WrongLength {
                channel,
                expected,
                got,
            } => write!(
                f,
                "channel {channel} has {got} coefficients, the basis has {expected} functions"
            ),
            ExpansionError::NonFinite { channel, index } => {
                write!(f, "coefficient {index} of channel {channel} is not finite")
            }
        }
    }
}

impl std::error::Error for ExpansionError {}

/// A fitted expansion: coefficients per channel in a basis, and how they were obtained. Built by
/// [`FittedBasis::new`], which checks that every channel has one finite coefficient per basis function, so
/// every method here works on any value of the type.
///
/// ```
/// use sfr_core::{Basis, Family, expansion::{ExpansionError, FittedBasis}};
/// let basis = Basis::new(Family::Sh, 1).unwrap();
/// let fitted = FittedBasis::new(basis.clone(), vec![vec![1.0, 0.0, 0.5, 0.0]]).unwrap();
/// assert_eq!((fitted.channels(), fitted.coefficients()[0][2]), (1, 0.5));
/// assert_eq!(
///     FittedBasis::new(basis, vec![vec![1.0; 3]]).unwrap_err(),
///     ExpansionError::WrongLength { channel: 0, expected: 4, got: 3 }
/// );
/// ```
#[derive(Clone, Debug)]
pub struct FittedBasis {
    // (crate-visible for the in-place operations of `rotation` and `convolution`, which keep the shape)
    pub(crate) basis: Basis,
    /// `coefficients[channel][k]`.
    pub(crate) coefficients: Vec<Vec<f64>>,
    pub(crate) info: FitInfo,
    /// The window applied after fitting.
    pub(crate) window: Window,
}

impl FittedBasis {
    /// An expansion with `coefficients[channel][k]` in `basis`, recorded as a projection with no window
    /// ([`FittedBasis::with_info`] and [`FittedBasis::with_window_applied`] record more).
    pub fn new(basis: Basis, coefficients: Vec<Vec<f64>>) -> Result<FittedBasis, ExpansionError> {
        if coefficients.is_empty() {
            return Err(ExpansionError::NoChannels);
        }
        for (channel, c) in coefficients.iter().enumerate() {
            if c.len() != basis.len() {
                return Err(ExpansionError::WrongLength {
                    channel,
                    expected: basis.len(),
                    got: c.len(),
                });
            }
            if let Some(index) = c.iter().position(|v| !v.is_finite()) {
                return Err(ExpansionError::NonFinite { channel, index });
            }
        }
        Ok(FittedBasis {
            basis,
            coefficients,
            info: FitInfo::default(),
            window: Window::None,
        })
    }

    /// The same expansion recorded as obtained by `info`.
    #[must_use]
    pub fn with_info(mut self, info: FitInfo) -> FittedBasis {
        self.info = info;
        self
    }

    /// The same coefficients recorded as already windowed by `window` (a model file's): nothing is multiplied.
    /// [`FittedBasis::apply_window`] multiplies.
    #[must_use]
    pub fn with_window_applied(mut self, window: Window) -> FittedBasis {
        self.window = window;
        self
    }

    /// The basis.
    pub fn basis(&self) -> &Basis {
        &self.basis
    }

    /// `coefficients()[channel][k]`: one row of [`Basis::len`] coefficients per channel.
    pub fn coefficients(&self) -> &[Vec<f64>] {
        &self.coefficients
    }

    /// The coefficients as `[channel][k]`, consuming the expansion.
    pub fn into_coefficients(self) -> Vec<Vec<f64>> {
        self.coefficients
    }

    /// Channels (at least one).
    pub fn channels(&self) -> usize {
        self.coefficients.len()
    }

    /// How the coefficients were obtained.
    pub fn info(&self) -> &FitInfo {
        &self.info
    }

    /// The window applied after fitting.
    pub fn window(&self) -> Window {
        self.window
    }

    /// Multiplies band l by the window's factor and records the window (SH only; once).
    pub fn apply_window(&mut self, window: Window) -> Result<(), WindowNotSupported> {
        if window == Window::None {
            return Ok(());
        }
        if self.basis.family() != Family::Sh {
            return Err(WindowNotSupported {
                family: self.basis.family(),
            });
        }
        let degree = self.basis.degree();
        for (k, (l, _)) in self.basis.indices().enumerate() {
            let h = window.factor(l, degree);
            for c in &mut self.coefficients {
                c[k] *= h;
            }
        }
        self.window = window;
        Ok(())
    }

    /// The expansion's values at many directions, `out[i·C + c]` for `C` channels, through the fused batched
    /// reconstruction ([`Basis::reconstruct_batch`]). Each direction is brought to the domain like
    /// [`Basis::eval`] does (normalized; slightly below the horizon clamped); one that is not finite, zero, or
    /// below the horizon of a hemispherical family gets 0 in every channel. Sequential (callers parallelize
    /// over chunks).
    ///
    /// ```
    /// use sfr_core::{Basis, Family, expansion::FittedBasis};
    /// let fitted = FittedBasis::new(Basis::new(Family::Hsh, 1).unwrap(), vec![vec![1.0, 0.0, 0.0, 0.0]]).unwrap();
    /// let mut out = [f64::NAN; 2];
    /// fitted.eval_many(&[[0.0, 0.0, 2.0], [0.0, 0.0, -1.0]], &mut out);
    /// assert!((out[0] - 1.0 / (2.0 * core::f64::consts::PI).sqrt()).abs() < 1e-15);
    /// assert_eq!(out[1], 0.0); // below the horizon of a hemispherical basis
    /// ```
    ///
    /// # Panics
    /// If `out.len() != dirs.len() · channels`.
    pub fn eval_many(&self, dirs: &[[f64; 3]], out: &mut [f64]) {
        const CHUNK: usize = 1024;
        let ch = self.coefficients.len();
        assert_eq!(out.len(), dirs.len() * ch, "out.len()");
        let coefficients = self.interleaved_coefficients();
        let family = self.basis.family();
        let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
        let mut slots = Vec::new();
        let mut values = Vec::new();
        for (chunk, out) in dirs.chunks(CHUNK).zip(out.chunks_mut(CHUNK * ch)) {
            x.clear();
            y.clear();
            z.clear();
            slots.clear();
            for (i, d) in chunk.iter().enumerate() {
                match crate::direction_in_domain(family, *d) {
                    Ok(u) => {
                        x.push(u[0]);
                        y.push(u[1]);
                        z.push(u[2]);
                        slots.push(i);
                    }
                    Err(_) => out[i * ch..(i + 1) * ch].fill(0.0),
                }
            }
            if slots.len() == chunk.len() {
                self.basis
                    .reconstruct_unchecked(&coefficients, ch, &x, &y, &z, out);
            } else {
                values.resize(slots.len() * ch, 0.0);
                self.basis
                    .reconstruct_unchecked(&coefficients, ch, &x, &y, &z, &mut values);
                for (j, &i) in slots.iter().enumerate() {
                    out[i * ch..(i + 1) * ch].copy_from_slice(&values[j * ch..(j + 1) * ch]);
                }
            }
        }
    }

    /// The expansion at checked unit directions, `out[i·C + c]` for `C` channels, through
    /// [`Basis::reconstruct_batch`] (its errors: `out` of the wrong length, a direction below the horizon of a
    /// hemispherical family).
    pub fn eval_batch(&self, dirs: &UnitDirs<'_, f64>, out: &mut [f64]) -> Result<(), BatchError> {
        let coefficients = self.interleaved_coefficients();
        self.basis
            .reconstruct_batch(&coefficients, self.coefficients.len(), dirs, out)
    }

    /// The coefficients in the order of the batched kernels: `[k · channels + c]`.
    fn interleaved_coefficients(&self) -> Vec<f64> {
        let ch = self.coefficients.len();
        (0..self.basis.len() * ch)
            .map(|i| self.coefficients[i % ch][i / ch])
            .collect()
    }

    /// The expansion's value at a unit direction in the domain, one per channel.
    pub fn eval_unit(&self, d: [f64; 3], scratch: &mut [f64], out: &mut [f64]) {
        self.basis.eval_unit(d, scratch);
        for (o, c) in out.iter_mut().zip(&self.coefficients) {
            *o = c.iter().zip(scratch.iter()).map(|(a, b)| a * b).sum();
        }
    }
}
