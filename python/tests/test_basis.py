"""sfr.Basis: its attributes, values against scipy, bit-for-bit agreement with the Rust CLI, layouts."""

import numpy as np
import pytest
from conftest import fibonacci_sphere, random_dirs, real_sh_scipy

import sfr

FAMILIES = [
    ("sh", 3, 16, "sphere"),
    ("hsh", 3, 16, "hemisphere"),
    ("hbasis", 2, 9, "hemisphere"),
    ("h4", None, 4, "hemisphere"),
    ("h6", None, 6, "hemisphere"),
    ("zernike", 3, 10, "hemisphere"),
    ("makhotkin", 2, 9, "hemisphere"),
    ("makhotkin-orthogonal", 2, 9, "hemisphere"),
    ("makhotkin-modified", 2, 9, "hemisphere"),
]


@pytest.mark.parametrize(("family", "degree", "count", "domain"), FAMILIES)
def test_attributes(family, degree, count, domain):
    b = sfr.Basis(family, degree)
    assert len(b) == count
    assert b.family == family
    assert b.domain == domain
    assert len(b.indices()) == count
    assert all(b.index_of(l, m) == k for k, (l, m) in enumerate(b.indices()))
    assert repr(b).startswith(f"Basis('{family}'")


def test_sh_indices_order():
    assert sfr.Basis("sh", 2).indices() == [(0, 0), (1, -1), (1, 0), (1, 1), (2, -2), (2, -1), (2, 0), (2, 1), (2, 2)]




@pytest.mark.parametrize("degree", [0, 1, 4, 10, 14])
def test_sh_matches_scipy_f64(degree):
    dirs = random_dirs(500, seed=degree)
    got = sfr.Basis("sh", degree).eval(dirs)
    assert got.dtype == np.float64 and got.shape == (500, (degree + 1) ** 2)
    np.testing.assert_allclose(got, real_sh_scipy(degree, dirs), rtol=0, atol=1e-12)


@pytest.mark.parametrize("degree", [2, 8])
def test_sh_matches_scipy_f32(degree):
    dirs = random_dirs(500, seed=100 + degree).astype(np.float32)
    got = sfr.Basis("sh", degree).eval(dirs)
    assert got.dtype == np.float32
    # float32 arithmetic: values of size <= ~1.5, a few ulp of 2^-23 per recurrence step
    ref = real_sh_scipy(degree, dirs.astype(np.float64))
    np.testing.assert_allclose(got, ref, rtol=0, atol=2e-5 if degree > 4 else 2e-6)


def test_sh_orthonormal_by_quadrature():
    # a Fibonacci set of 20000 points integrates products of degree <= 8 functions to ~1e-4
    dirs = fibonacci_sphere(20000)
    v = sfr.Basis("sh", 4).eval(dirs)
    gram = v.T @ v * (4.0 * np.pi / len(dirs))
    np.testing.assert_allclose(gram, np.eye(25), atol=2e-3)


@pytest.mark.parametrize(("family", "degree"), [("sh", 3), ("sh", 12), ("hsh", 4), ("zernike", 5), ("makhotkin", 3), ("h6", None)])
@pytest.mark.parametrize("dtype", ["f64", "f32"])
def test_bit_for_bit_with_cli(cli, family, degree, dtype):
    """Python's evaluation equals Rust's batched kernels (`sfr basis --batched`, `Basis::eval_batch`) exactly,
    at directions that are unit and not unit; and Rust's scalar code (`sfr basis`, `Basis::eval`) to a few
    ulp (the batched kernels fuse multiply-adds where the CPU has FMA)."""
    dirs = np.array([[0.48, 0.6, 0.64], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.3, -2.0, 0.5], [-0.1, 0.2, 0.97]])
    basis = sfr.Basis(family, degree)
    arr = dirs.astype(np.float32) if dtype == "f32" else dirs
    got = basis.eval(arr)
    for i, d in enumerate(arr):
        # repr of a float32 as float64 is exact: the CLI reads the same number
        text = ",".join(repr(float(c)) for c in d)
        args = ["basis", family, "--dir", text, "--precision", dtype]
        if degree is not None:
            args += ["--degree", degree]
        ftype = np.float32 if dtype == "f32" else np.float64
        out = cli.json(*args, "--batched")
        want = np.array(out["values"], dtype=ftype)
        assert [tuple(ix) for ix in out["index"]] == basis.indices()
        assert got[i].tobytes() == want.tobytes(), (i, got[i] - want)
        scalar = np.array(cli.json(*args)["values"], dtype=ftype)
        ulp = np.finfo(ftype).eps
        np.testing.assert_allclose(got[i], scalar, rtol=0, atol=(64 if degree and degree > 10 else 16) * ulp)


def test_strided_and_chunked_input_equals_rows():
    """Non-contiguous (strided, Fortran-ordered) input is read in place and gives the same values; n above
    the internal chunk and not a multiple of the 16-direction block gives the same values as one at a time."""
    dirs = random_dirs(2 * 1024 + 37, seed=7)
    b = sfr.Basis("sh", 5)
    whole = b.eval(dirs)
    assert np.array_equal(b.eval(np.asfortranarray(dirs)), whole)
    wide = np.zeros((len(dirs), 6))
    wide[:, ::2] = dirs
    assert np.array_equal(b.eval(wide[:, ::2]), whole)
    assert np.array_equal(b.eval(dirs[::-1])[::-1], whole)
    for i in (0, 15, 16, 1023, 1024, len(dirs) - 1):
        assert np.array_equal(b.eval(dirs[i : i + 1])[0], whole[i])


def test_non_unit_directions_are_normalized():
    dirs = random_dirs(50, seed=3)
    b = sfr.Basis("sh", 4)
    np.testing.assert_allclose(b.eval(dirs * 7.5), b.eval(dirs), rtol=0, atol=1e-14)
    np.testing.assert_allclose(b.eval(dirs * 1e-300), b.eval(dirs), rtol=0, atol=1e-14)


def test_empty_input():
    out = sfr.Basis("hsh", 2).eval(np.zeros((0, 3), dtype=np.float32))
    assert out.shape == (0, 9) and out.dtype == np.float32


def test_hemisphere_near_horizon_is_clamped():
    b = sfr.Basis("hsh", 3)
    below = b.eval(np.array([[1.0, 0.0, -1e-13]]))
    on = b.eval(np.array([[1.0, 0.0, 0.0]]))
    assert np.array_equal(below, on)


def test_gil_released_threads_agree():
    from concurrent.futures import ThreadPoolExecutor

    dirs = random_dirs(20000, seed=11)
    b = sfr.Basis("sh", 6)
    want = b.eval(dirs)
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: b.eval(dirs), range(4)))
    assert all(np.array_equal(r, want) for r in results)
