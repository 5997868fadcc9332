"""sfr: spherical function representations (Python bindings of the Rust crates).

Bases evaluated by batched SIMD kernels, fitting of basis expansions to samples and images, sfr model files,
lobe mixtures and their EM fit; many probes at once (``fit_probes``, ``ProbeFitter``) and on a Dask cluster
(``sfr.cluster``). See ``python/README.md``.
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
    ProbeFitter,
    error_metrics,
    fit,
    fit_image,
    fit_images,
    fit_mixture,
    fit_probes,
    load_model,
    ssim,
    survey,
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
    "ProbeFitter",
    "SfrError",
    "error_metrics",
    "fit",
    "fit_image",
    "fit_images",
    "fit_mixture",
    "fit_probes",
    "load_model",
    "ssim",
    "survey",
]
