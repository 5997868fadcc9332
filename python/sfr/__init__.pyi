"""Type stubs of sfr (the classes and functions are implemented in the native module sfr._sfr)."""

from collections.abc import Sequence
from os import PathLike
from typing import Any, Literal, TypeAlias, TypedDict, overload

import numpy as np
import numpy.typing as npt

from ._errors import (
    ArrayError as ArrayError,
    BasisError as BasisError,
    DirectionError as DirectionError,
    FitError as FitError,
    MixtureError as MixtureError,
    ModelError as ModelError,
    SfrError as SfrError,
)

_Path: TypeAlias = str | PathLike[str]
_F32: TypeAlias = npt.NDArray[np.float32]
_F64: TypeAlias = npt.NDArray[np.float64]
_Dirs: TypeAlias = _F32 | _F64
_ArrayLike: TypeAlias = npt.ArrayLike
_Family: TypeAlias = Literal[
    "sh", "hsh", "hbasis", "h4", "h6", "zernike", "makhotkin", "makhotkin-orthogonal", "makhotkin-modified"
]
_Lobe: TypeAlias = Literal["cosine", "cosine-aniso", "beckmann", "beckmann-aniso", "vmf", "gaussian-a"]
_Method: TypeAlias = Literal["lsq", "projection"]
_Window: TypeAlias = Literal["none", "hann", "lanczos", "sloan"]

GENERATED_MAX_DEGREE: int
"""The highest degree evaluated by generated straight-line code (runtime recurrences above)."""

class Basis:
    """A basis family at a degree: ``Basis("sh", 3)``; ``h4`` and ``h6`` need no degree.

    Raises BasisError for an unknown family, a degree above the supported range or a missing degree.
    """

    def __init__(self, family: str, degree: int | None = None) -> None: ...
    def __len__(self) -> int:
        """Number of functions."""
    @property
    def family(self) -> str:
        """The family's name."""
    @property
    def degree(self) -> int:
        """The highest degree l."""
    @property
    def domain(self) -> Literal["sphere", "hemisphere"]:
        """The domain: the sphere or the upper hemisphere (z >= 0)."""
    @property
    def is_generated(self) -> bool:
        """Whether generated straight-line code evaluates it."""
    @property
    def batch_level(self) -> str:
        """The batched kernels' instruction set: "avx512", "avx2+fma", "sse2" or "portable"."""
    def indices(self) -> list[tuple[int, int]]:
        """The (l, m) of every function in index order (docs/BASES.md)."""
    def index_of(self, l: int, m: int) -> int | None:
        """The index of function (l, m), or None."""
    @overload
    def eval(self, dirs: _F64) -> _F64: ...
    @overload
    def eval(self, dirs: _F32) -> _F32: ...
    def eval(self, dirs: _Dirs) -> _Dirs:
        """Every function at every direction: dirs (n, 3) float32/float64 -> (n, len) of the same dtype.

        Directions are normalized (any finite nonzero vector); below the horizon of a hemispherical family by
        more than 1e-12 raises DirectionError, closer is clamped. Raises ArrayError for a wrong shape or dtype.
        """
    @overload
    def gradient(self, dirs: _F64) -> tuple[_F64, _F64]: ...
    @overload
    def gradient(self, dirs: _F32) -> tuple[_F32, _F32]: ...
    def gradient(self, dirs: _Dirs) -> tuple[_Dirs, _Dirs]:
        """Values and surface gradients: dirs (n, 3) float32/float64 -> (values (n, len), gradients (n, len, 3)),
        both of the dtype of dirs.

        ``gradients[i, k]`` is the surface gradient of function k at the unit direction ``dirs[i] / |dirs[i]|``:
        the tangent vector whose dot product with a unit tangent t is the function's derivative along the great
        circle towards t: sphericart's gradients of its normalized harmonics (its SH are sfr's times (-1)^m, in
        the same order; docs/GRADIENTS.md). The gradient of ``f(d / |d|)`` at a non-unit d is this divided by
        |d|. Values equal ``eval``'s to rounding. Directions as for ``eval``; batched SIMD kernels, one thread,
        without the GIL.

        Raises BasisError for a basis without gradient code (degree above 10), ArrayError for a wrong shape or
        dtype, DirectionError as ``eval``.
        """

class Expansion:
    """A basis expansion, coefficients per channel (from fit, fit_image or load_model)."""

    @property
    def basis(self) -> Basis:
        """The basis."""
    @property
    def family(self) -> str:
        """The family's name."""
    @property
    def degree(self) -> int:
        """The degree."""
    @property
    def channels(self) -> int:
        """Number of channels (1 to 4)."""
    @property
    def coefficients(self) -> _F64:
        """The coefficients, (channels, len(basis)) float64 (a copy)."""
    @property
    def info(self) -> dict[str, Any]:
        """method, regularization, window, condition (None for projection)."""
    def eval(self, dirs: _Dirs) -> _F64:
        """The expansion at every direction: (n, 3) -> (n, channels) float64 (directions as in Basis.eval)."""
    def save(self, path: _Path) -> None:
        """Writes the sfr model file (read by ``sfr eval --model``). Raises ModelError."""
    def to_json(self) -> str:
        """The model file's JSON text (exact: floats round-trip)."""
    @staticmethod
    def from_json(text: str) -> Expansion:
        """The expansion of a basis model's JSON text. Raises ModelError."""

class ProbeFitter:
    """The fit of one basis on one direction set, built once, then applied to any number of probes."""

    def __init__(
        self,
        dirs: _ArrayLike,
        weights: _ArrayLike | None = None,
        *,
        family: _Family | str = "sh",
        degree: int | None = None,
        method: _Method = "lsq",
        regularization: float = 0.0,
        window: _Window = "none",
        window_strength: float | None = None,
    ) -> None: ...
    @property
    def samples(self) -> int:
        """Directions per probe."""
    @property
    def samples_used(self) -> int:
        """Directions that count (positive weight, in the family's domain)."""
    @property
    def basis(self) -> Basis:
        """The basis fitted."""
    def fit(self, values: _ArrayLike) -> list[Expansion]:
        """One expansion per probe: values (n_probes, n) or (n_probes, n, channels)."""

class Mixture:
    """A mixture ``scale * sum_i w_i p_i(d)`` of lobes of one kind."""

    def __init__(
        self, kind: _Lobe | str, weights: _ArrayLike, axes: _ArrayLike, sharpness: _ArrayLike, scale: float = 1.0
    ) -> None: ...
    def __len__(self) -> int:
        """Number of components."""
    @property
    def kind(self) -> str:
        """The lobe kind."""
    @property
    def weights(self) -> _F64:
        """Component weights (k,)."""
    @property
    def axes(self) -> _F64:
        """Lobe axes (k, 3)."""
    @property
    def sharpness(self) -> _F64:
        """Sharpness parameters (k, 2)."""
    @property
    def scale(self) -> float:
        """Total mass."""
    @property
    def channels(self) -> int:
        """Colour channels (1 for a scalar mixture)."""
    def pdf(self, dirs: _Dirs) -> _F64:
        """Density per unit solid angle, (n,); 0 outside the lobes' domain."""
    def value(self, dirs: _Dirs) -> _F64:
        """``scale * pdf``, (n,)."""
    def value_channels(self, dirs: _Dirs) -> _F64:
        """The colour, (n, channels)."""
    def sample(self, n: int, seed: int = 0) -> tuple[_F64, _F64]:
        """n directions (n, 3) and their pdf (n,); deterministic per seed (as ``sfr sample --seed``)."""
    def save(self, path: _Path) -> None:
        """Writes the sfr mixture model file. Raises ModelError."""

class Event(TypedDict, total=False):
    """One EM event: kind (the variant's name in snake case), message, and the event's own fields (a move is a
    dict whose "move" is "split" or "merge", beside its fields)."""

    kind: str
    message: str

class EmResult(TypedDict):
    """fit_mixture's record of the fit."""

    log_likelihood: float
    bic: float
    n_eff: float
    iterations: int
    converged: bool
    history: list[float]
    stopped_at_cap: bool
    events: list[Event]

def fit(
    dirs: _ArrayLike,
    values: _ArrayLike,
    weights: _ArrayLike | None = None,
    *,
    family: _Family | str = "sh",
    degree: int | None = None,
    method: _Method = "lsq",
    regularization: float = 0.0,
    window: _Window = "none",
    window_strength: float | None = None,
) -> Expansion:
    """Fits a basis expansion to samples: dirs (n, 3), values (n,) or (n, channels), weights (n,)."""

def fit_image(
    path: _Path,
    family: _Family | str = "sh",
    degree: int | None = None,
    *,
    projection: Literal["equirect", "equirect-blender", "equirect-radiance", "matcap"] = "equirect",
    method: _Method = "lsq",
    regularization: float = 0.0,
    window: _Window = "none",
    window_strength: float | None = None,
) -> Expansion:
    """Fits a basis expansion to an .exr, .hdr or .png image (pixels weighted by solid angle)."""

def fit_probes(
    dirs: _ArrayLike,
    values: _ArrayLike,
    weights: _ArrayLike | None = None,
    *,
    family: _Family | str = "sh",
    degree: int | None = None,
    method: _Method = "lsq",
    regularization: float = 0.0,
    window: _Window = "none",
    window_strength: float | None = None,
) -> list[Expansion]:
    """One expansion per probe on a shared direction set: values (n_probes, n) or (n_probes, n, channels)."""

def fit_images(
    paths: Sequence[_Path],
    family: _Family | str = "sh",
    degree: int | None = None,
    *,
    projection: Literal["equirect", "equirect-blender", "equirect-radiance", "matcap"] = "equirect",
    method: _Method = "lsq",
    regularization: float = 0.0,
    window: _Window = "none",
    window_strength: float | None = None,
) -> list[Expansion]:
    """One expansion per image file; images of one size and projection share one factored fit."""

def load_model(path: _Path) -> Expansion | Mixture:
    """Reads an sfr model file of either kind. Raises ModelError."""

def fit_mixture(
    dirs: _ArrayLike,
    values: _ArrayLike,
    weights: _ArrayLike | None = None,
    *,
    kind: _Lobe | str = "vmf",
    components: int | Literal["auto"] | None = None,
    seed: int = 0,
    max_components: int = 8,
    max_iterations: int = 500,
    tolerance: float = 1e-7,
) -> tuple[Mixture, EmResult]:
    """Fits a lobe mixture by EM (components None or "auto": chosen by BIC up to max_components)."""

def survey(
    dirs: _ArrayLike | None = None,
    values: _ArrayLike | None = None,
    weights: _ArrayLike | None = None,
    *,
    image: _Path | None = None,
    projection: Literal["equirect", "equirect-blender", "equirect-radiance", "matcap"] = "equirect",
    domain: Literal["sphere", "hemisphere"] | None = None,
    representations: Sequence[str] | None = None,
    quick: bool = True,
    seed: int = 0,
    name: str | None = None,
) -> dict[str, Any]:
    """The survey of an image or samples: a dict with ``rows``, a list of dicts (the columns of survey.json)."""

def error_metrics(
    reference: _ArrayLike, reconstruction: _ArrayLike, weights: _ArrayLike | None = None
) -> dict[str, float]:
    """Weighted rmse, relative_rmse and max_error of a reconstruction, (n,) or (n, channels)."""

def ssim(a: _ArrayLike, b: _ArrayLike, mask: _ArrayLike | None = None) -> float | None:
    """Mean SSIM (Wang et al. 2004) of two (height, width) images over the valid region and the mask."""
