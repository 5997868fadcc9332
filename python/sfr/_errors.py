"""The exception classes of sfr (raised by the native module ``sfr._sfr`` by name).

Every error sfr raises is an :class:`SfrError`; those about bad input values are also :class:`ValueError`.
The message is the Rust error's, one line.
"""


class SfrError(Exception):
    """Base class of every error sfr raises."""


class ArrayError(SfrError, ValueError):
    """An array of the wrong shape, dtype or length (or not an array where one is needed)."""


class BasisError(SfrError, ValueError):
    """A basis that does not exist (unknown family, degree too high) or refuses an evaluation."""


class DirectionError(BasisError):
    """A zero, NaN or infinite direction, or one below the horizon of a hemispherical family."""


class FitError(SfrError, ValueError):
    """A fit (basis or EM) that cannot be made from these samples and options."""


class MixtureError(SfrError, ValueError):
    """An unknown lobe kind, or a mixture whose weights, axes or sharpness are invalid."""


class ModelError(SfrError):
    """A model or image file that cannot be read, parsed or written."""


__all__ = [
    "SfrError",
    "ArrayError",
    "BasisError",
    "DirectionError",
    "FitError",
    "MixtureError",
    "ModelError",
]
