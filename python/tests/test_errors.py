"""Bad input raises a typed exception (never a crash, never NaN): every bad-array case of Basis.eval,
Expansion.eval and Mixture.pdf, bad names and degrees, and the exception hierarchy."""

import numpy as np
import pytest

import sfr


def test_hierarchy():
    for cls in (sfr.ArrayError, sfr.BasisError, sfr.FitError, sfr.MixtureError, sfr.ModelError):
        assert issubclass(cls, sfr.SfrError)
    for cls in (sfr.ArrayError, sfr.BasisError, sfr.DirectionError, sfr.FitError, sfr.MixtureError):
        assert issubclass(cls, ValueError)
    assert issubclass(sfr.DirectionError, sfr.BasisError)
    assert not issubclass(sfr.ModelError, ValueError)


def _evaluators():
    sh = sfr.Basis("sh", 3)
    hsh = sfr.Basis("hsh", 3)
    dirs = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.6, 0.8]])
    expansion = sfr.fit(dirs, np.ones(3), family="sh", degree=0)
    mixture = sfr.Mixture("vmf", [1.0], [[0.0, 0.0, 1.0]], [5.0])
    return {"sh": sh.eval, "hsh": hsh.eval, "expansion": expansion.eval, "mixture": mixture.pdf}


EVALUATORS = ["sh", "hsh", "expansion", "mixture"]


@pytest.mark.parametrize("which", EVALUATORS)
@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(3),  # 1-d
        np.zeros((2, 2)),  # wrong width
        np.zeros((2, 4)),
        np.zeros((1, 3, 1)),  # 3-d
        np.ones((2, 3), dtype=np.int64),  # integer dtype
        np.ones((2, 3), dtype=np.float16),  # another float
        np.ones((2, 3), dtype=np.complex128),
        [[0.0, 0.0, 1.0]],  # a list, not an array
        "0,0,1",
        None,
    ],
    ids=["1d", "n2", "n4", "3d", "int64", "float16", "complex", "list", "str", "none"],
)
def test_bad_arrays(which, bad):
    with pytest.raises(sfr.ArrayError):
        _evaluators()[which](bad)


@pytest.mark.parametrize("which", EVALUATORS)
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize(
    ("row", "what"),
    [
        ([np.nan, 0.0, 1.0], "non-finite"),
        ([0.0, np.inf, 1.0], "non-finite"),
        ([0.0, 0.0, -np.inf], "non-finite"),
        ([0.0, 0.0, 0.0], "zero"),
    ],
)
def test_bad_directions(which, dtype, row, what):
    dirs = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], row], dtype=dtype)
    with pytest.raises(sfr.DirectionError, match="direction 2"):
        _evaluators()[which](dirs)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("family", ["hsh", "hbasis", "h4", "zernike", "makhotkin"])
def test_below_horizon(family, dtype):
    b = sfr.Basis(family)if family == "h4" else sfr.Basis(family, 2)
    dirs = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, -0.8]], dtype=dtype)
    with pytest.raises(sfr.DirectionError, match="direction 1.*horizon"):
        b.eval(dirs)
    # the same direction is fine on the sphere
    assert np.isfinite(sfr.Basis("sh", 2).eval(dirs)).all()


def test_below_horizon_expansion():
    dirs = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.6, 0.8], [0.3, 0.3, 0.9]])
    e = sfr.fit(dirs, np.ones(4), family="hsh", degree=0)
    with pytest.raises(sfr.DirectionError):
        e.eval(np.array([[0.0, 0.0, -1.0]]))


def test_hemispherical_mixture_below_horizon_is_zero_not_error():
    m = sfr.Mixture("cosine", [1.0], [[0.0, 0.0, 1.0]], [3.0])
    assert m.pdf(np.array([[0.0, 0.0, -1.0]]))[0] == 0.0


def test_huge_and_tiny_are_fine():
    dirs = np.array([[1e308, 1e308, 1e308], [1e-320, 0.0, 0.0], [-3.0, 4.0, 0.0]])
    v = sfr.Basis("sh", 4).eval(dirs)
    assert np.isfinite(v).all()


def test_read_only_input_is_fine():
    dirs = np.array([[0.0, 0.0, 1.0]])
    dirs.flags.writeable = False
    assert np.isfinite(sfr.Basis("sh", 2).eval(dirs)).all()


@pytest.mark.parametrize(
    ("family", "degree", "match"),
    [("nope", 2, "nope"), ("sh", 100000, "degree"), ("h4", 3, "h4"), ("hsh", None, "degree is required")],
)
def test_bad_basis(family, degree, match):
    with pytest.raises(sfr.BasisError, match=match):
        sfr.Basis(family, degree)


def test_negative_degree_is_a_type_error():
    with pytest.raises(OverflowError):
        sfr.Basis("sh", -1)


def test_bad_mixture():
    with pytest.raises(sfr.MixtureError):
        sfr.Mixture("nope", [1.0], [[0, 0, 1]], [1.0])
    with pytest.raises(sfr.MixtureError):
        sfr.Mixture("vmf", [0.5], [[0, 0, 1]], [1.0])  # weights do not sum to 1
    with pytest.raises(sfr.MixtureError):
        sfr.Mixture("vmf", [1.0], [[0, 0, 0]], [1.0])  # zero axis
    with pytest.raises(sfr.MixtureError):
        sfr.Mixture("vmf", [1.0], [[0, 0, 1]], [-1.0])  # negative sharpness
    with pytest.raises(sfr.ArrayError):
        sfr.Mixture("vmf", [1.0], [[0, 0, 1], [1, 0, 0]], [1.0])
