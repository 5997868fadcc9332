"""sfr: spherical function representations (Python bindings of the Rust crates).

Bases evaluated by batched SIMD kernels, fitting of basis expansions to samples and images, sfr model files,
lobe mixtures and their EM fit. See ``python/README.md``.
"""

from ._errors import (
    ArrayError,
    BasisError,
    DirectionError,
    FitError,
    MixtureError,
    ModelError,
    SfrError,
)
from ._sfr import (
    GENERATED_MAX_DEGREE,
    Basis,
    Expansion,
    Mixture,
    fit,
    fit_image,
    fit_mixture,
    load_model,
)

__all__ = [
    "GENERATED_MAX_DEGREE",
    "ArrayError",
    "Basis",
    "BasisError",
    "DirectionError",
    "Expansion",
    "FitError",
    "Mixture",
    "MixtureError",
    "ModelError",
    "SfrError",
    "fit",
    "fit_image",
    "fit_mixture",
    "load_model",
]
