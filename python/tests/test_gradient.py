"""sfr.Basis.gradient: surface gradients against central differences of Basis.eval along great circles, against
sphericart's gradients of its normalized real SH (after mapping its index order and signs, derived from the
values), the layout of the output, and the errors."""

import os

import numpy as np
import pytest
from conftest import random_dirs

import sfr


@pytest.fixture(scope="module")
def sphericart():
    """The sphericart module: CI installs it (python/requirements-ci.txt) and must run the comparisons;
    elsewhere they are skipped without it."""
    if os.environ.get("CI") == "true":
        import sphericart

        return sphericart
    return pytest.importorskip("sphericart")


# every family, at degrees up to the generated maximum (10)
FAMILIES = [
    ("sh", 0),
    ("sh", 1),
    ("sh", 4),
    ("sh", 10),
    ("hsh", 3),
    ("hsh", 10),
    ("hbasis", 5),
    ("h4", None),
    ("h6", None),
    ("zernike", 6),
    ("makhotkin", 4),
    ("makhotkin-orthogonal", 4),
    ("makhotkin-modified", 4),
]


def smooth_dirs(n, seed, hemisphere):
    """Random unit directions where every family's gradient is bounded (docs/SHADERS.md "Gradients"): away
    from the poles (|z| < 0.98; makhotkin-modified's azimuth) and, on the hemisphere, from the horizon
    (z >= 0.05; the odd-m functions of hsh and makhotkin grow like 1/sqrt(z) towards it)."""
    d = random_dirs(4 * n, seed, hemisphere=hemisphere)
    keep = (np.abs(d[:, 2]) < 0.98) & ((d[:, 2] >= 0.05) if hemisphere else True)
    return d[keep][:n]


def tangents(dirs, seed):
    """Two unit tangents at each direction, orthogonal to each other: (t1, t2)."""
    a = np.random.default_rng(seed).normal(size=dirs.shape)
    t1 = np.cross(dirs, a)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(dirs, t1)


def great_circle_derivative(basis, dirs, t, h=1e-3):
    """d/ds f(cos(s) d + sin(s) t) at s = 0 by central differences at steps h and h/2, Richardson-extrapolated
    (error O(h^4))."""

    def central(step):
        plus = basis.eval(np.cos(step) * dirs + np.sin(step) * t)
        minus = basis.eval(np.cos(step) * dirs - np.sin(step) * t)
        return (plus - minus) / (2.0 * step)

    return (4.0 * central(h / 2) - central(h)) / 3.0


@pytest.mark.parametrize(("family", "degree"), FAMILIES)
def test_gradient_matches_central_differences(family, degree):
    basis = sfr.Basis(family, degree)
    dirs = smooth_dirs(300, seed=len(family) + (degree or 0), hemisphere=basis.domain == "hemisphere")
    values, grads = basis.gradient(dirs)
    assert values.shape == (len(dirs), len(basis)) and values.dtype == np.float64
    assert grads.shape == (len(dirs), len(basis), 3) and grads.dtype == np.float64
    # the values are the evaluation's (the gradient code's own statements: equal to rounding)
    np.testing.assert_allclose(values, basis.eval(dirs), rtol=0, atol=1e-13)
    # tangent to the sphere
    scale = max(1.0, np.abs(grads).max())
    np.testing.assert_allclose(np.einsum("nkj,nj->nk", grads, dirs), 0.0, rtol=0, atol=1e-13 * scale)
    # and along two tangents, the derivative of eval along the great circle
    for t in tangents(dirs, seed=5):
        want = great_circle_derivative(basis, dirs, t)
        got = np.einsum("nkj,nj->nk", grads, t)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-8 * scale)


@pytest.mark.parametrize(("family", "degree"), [("sh", 6), ("hsh", 5), ("zernike", 4), ("makhotkin", 3)])
def test_float32_close_to_float64(family, degree):
    basis = sfr.Basis(family, degree)
    dirs = smooth_dirs(200, seed=9, hemisphere=basis.domain == "hemisphere")
    v64, g64 = basis.gradient(dirs)
    v32, g32 = basis.gradient(dirs.astype(np.float32))
    assert v32.dtype == np.float32 and g32.dtype == np.float32
    assert g32.shape == g64.shape
    scale = max(1.0, np.abs(g64).max())
    np.testing.assert_allclose(v32, v64, rtol=0, atol=1e-5)
    np.testing.assert_allclose(g32, g64, rtol=0, atol=2e-5 * scale)


def test_layout_strides_and_chunks():
    """Strided and Fortran-ordered input read in place; n above the internal chunk (256 directions) and not a
    multiple of the 16-direction block: each row equals the same direction evaluated alone."""
    dirs = random_dirs(3 * 256 + 37, seed=7)
    b = sfr.Basis("sh", 5)
    v, g = b.gradient(dirs)
    for other in (np.asfortranarray(dirs), np.repeat(dirs, 2, axis=1)[:, ::2]):
        v2, g2 = b.gradient(other)
        assert np.array_equal(v2, v) and np.array_equal(g2, g)
    v2, g2 = b.gradient(dirs[::-1])
    assert np.array_equal(v2[::-1], v) and np.array_equal(g2[::-1], g)
    for i in (0, 15, 16, 255, 256, 257, len(dirs) - 1):
        vi, gi = b.gradient(dirs[i : i + 1])
        assert np.array_equal(vi[0], v[i]) and np.array_equal(gi[0], g[i])


def test_non_unit_and_empty_input():
    dirs = random_dirs(50, seed=3)
    b = sfr.Basis("sh", 4)
    v, g = b.gradient(dirs)
    v2, g2 = b.gradient(dirs * 7.5)  # normalized: the gradient at the unit direction
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-14)
    np.testing.assert_allclose(g2, g, rtol=0, atol=1e-13)
    v, g = sfr.Basis("hsh", 2).gradient(np.zeros((0, 3), dtype=np.float32))
    assert v.shape == (0, 9) and g.shape == (0, 9, 3) and g.dtype == np.float32


def test_gil_released_threads_agree():
    from concurrent.futures import ThreadPoolExecutor

    dirs = random_dirs(20000, seed=11)
    b = sfr.Basis("sh", 6)
    v, g = b.gradient(dirs)
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: b.gradient(dirs), range(4)))
    assert all(np.array_equal(r[0], v) and np.array_equal(r[1], g) for r in results)


# --- sphericart ------------------------------------------------------------------------------------------


def sphericart_mapping(basis, sfr_values, sc_values):
    """For each sfr function k: the sphericart column j and the sign s with sc[:, j] == s * sfr[:, k],
    found from the values alone."""
    cols, signs = [], []
    for k in range(len(basis)):
        found = [
            (j, s)
            for j in range(sc_values.shape[1])
            for s in (1.0, -1.0)
            if np.abs(sc_values[:, j] - s * sfr_values[:, k]).max() < 1e-12
        ]
        assert len(found) == 1, (basis.indices()[k], found)
        cols.append(found[0][0])
        signs.append(found[0][1])
    assert sorted(cols) == list(range(len(basis)))  # a permutation
    return np.array(cols), np.array(signs)


@pytest.mark.parametrize("degree", range(11))
def test_sh_matches_sphericart(sphericart, degree):
    dirs = random_dirs(200, seed=40 + degree)
    basis = sfr.Basis("sh", degree)
    values, grads = basis.gradient(dirs)
    sc_values, sc_grads = sphericart.SphericalHarmonics(degree).compute_with_gradients(dirs)
    assert sc_values.shape == (200, (degree + 1) ** 2) and sc_grads.shape == (200, 3, (degree + 1) ** 2)
    cols, signs = sphericart_mapping(basis, values, sc_values)
    # what the values say is sfr_core::convention's `sphericart` mapping: the same index l(l+1)+m, and
    # sphericart's functions are sfr's times (-1)^m (they have no Condon-Shortley phase)
    assert list(cols) == list(range(len(basis)))
    assert list(signs) == [(-1.0) ** abs(m) for _, m in basis.indices()]
    # the gradients, mapped the same way: (n, 3, len) -> (n, len, 3)
    mapped = np.transpose(sc_grads[:, :, cols], (0, 2, 1)) * signs[None, :, None]
    np.testing.assert_allclose(grads, mapped, rtol=0, atol=1e-12)
    # float32: both in single precision
    v32, g32 = basis.gradient(dirs.astype(np.float32))
    s32, sg32 = sphericart.SphericalHarmonics(degree).compute_with_gradients(dirs.astype(np.float32))
    mapped32 = np.transpose(sg32[:, :, cols], (0, 2, 1)) * signs[None, :, None]
    np.testing.assert_allclose(g32, mapped32, rtol=0, atol=1e-4)


def test_sphericart_non_unit_scales_by_one_over_r(sphericart):
    """sphericart's normalized harmonics are functions of xyz/|xyz|: at r |d| their gradient is 1/r times
    the surface gradient that sfr returns at the normalized direction."""
    dirs = random_dirs(100, seed=77)
    basis = sfr.Basis("sh", 5)
    _, grads = basis.gradient(3.0 * dirs)
    _, sc = sphericart.SphericalHarmonics(5).compute_with_gradients(3.0 * dirs)
    signs = np.array([(-1.0) ** abs(m) for _, m in basis.indices()])
    np.testing.assert_allclose(grads, 3.0 * np.transpose(sc, (0, 2, 1)) * signs[None, :, None], atol=1e-12)


# --- errors ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("family", "degree"), [("sh", 11), ("hsh", 12), ("zernike", 11)])
def test_no_gradient_code_above_degree_10(family, degree):
    b = sfr.Basis(family, degree)
    assert len(b.eval(np.array([[0.0, 0.0, 1.0]]))) == 1  # it evaluates (runtime recurrences)
    with pytest.raises(sfr.BasisError, match="no gradient code") as info:
        b.gradient(np.array([[0.0, 0.0, 1.0]]))
    assert not isinstance(info.value, sfr.DirectionError)


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(3),
        np.zeros((2, 2)),
        np.zeros((2, 4)),
        np.zeros((1, 3, 1)),
        np.ones((2, 3), dtype=np.int64),
        np.ones((2, 3), dtype=np.float16),
        [[0.0, 0.0, 1.0]],
        None,
    ],
    ids=["1d", "n2", "n4", "3d", "int64", "float16", "list", "none"],
)
def test_bad_arrays(bad):
    with pytest.raises(sfr.ArrayError):
        sfr.Basis("sh", 3).gradient(bad)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("row", [[np.nan, 0.0, 1.0], [0.0, np.inf, 1.0], [0.0, 0.0, 0.0]])
def test_bad_directions(dtype, row):
    dirs = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], row], dtype=dtype)
    with pytest.raises(sfr.DirectionError, match="direction 2"):
        sfr.Basis("sh", 3).gradient(dirs)


@pytest.mark.parametrize("family", ["hsh", "h4", "zernike", "makhotkin"])
def test_below_horizon(family):
    b = sfr.Basis(family) if family == "h4" else sfr.Basis(family, 2)
    dirs = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, -0.8]])
    with pytest.raises(sfr.DirectionError, match="direction 1.*horizon"):
        b.gradient(dirs)
    # within the tolerance: clamped onto the horizon, as eval
    v, _ = b.gradient(np.array([[1.0, 0.0, -1e-13]]))
    assert np.array_equal(v, b.gradient(np.array([[1.0, 0.0, 0.0]]))[0])
