"""sfr.fit_probes, sfr.ProbeFitter and sfr.fit_images: many probes in one call give each probe's own fit, agree
with a numpy least-squares solution and with the CLI's batch bit for bit, and refuse bad arrays with typed errors."""

import json
import pickle

import numpy as np
import pytest
from conftest import random_dirs, real_sh_scipy
from test_fit import gauss_product_grid

import sfr


def probes(dirs, n_probes, channels, seed):
    """Smooth random probes: degree-3 SH expansions plus a sharp lobe, (n_probes, n, channels)."""
    rng = np.random.default_rng(seed)
    b = sfr.Basis("sh", 3).eval(dirs)
    out = np.einsum("nk,pkc->pnc", b, rng.normal(size=(n_probes, b.shape[1], channels)))
    axes = rng.normal(size=(n_probes, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return out + np.exp(8.0 * (axes @ dirs.T - 1.0))[:, :, None]


@pytest.mark.parametrize(
    ("family", "degree", "method"),
    [("sh", 6, "lsq"), ("sh", 6, "projection"), ("hsh", 4, "lsq"), ("makhotkin", 3, "lsq"), ("zernike", 4, "projection")],
)
def test_each_probe_is_its_own_fit(family, degree, method):
    dirs, weights = gauss_product_grid(16, 32)
    if family != "sh":
        keep = dirs[:, 2] > 0
        dirs, weights = dirs[keep], weights[keep]
    values = probes(dirs, 6, 3, seed=degree)
    fits = sfr.fit_probes(dirs, values, weights, family=family, degree=degree, method=method)
    assert len(fits) == 6
    for p, got in enumerate(fits):
        alone = sfr.fit(dirs, values[p], weights, family=family, degree=degree, method=method)
        np.testing.assert_allclose(got.coefficients, alone.coefficients, rtol=0, atol=1e-10)
        assert got.info["method"] == method


def test_one_channel_probes_and_a_reused_fitter():
    dirs = random_dirs(500, seed=3)
    fitter = sfr.ProbeFitter(dirs, family="sh", degree=4)
    assert (fitter.samples, fitter.samples_used, len(fitter.basis)) == (500, 500, 25)
    values = probes(dirs, 4, 1, seed=1)[:, :, 0]
    first, second = fitter.fit(values), fitter.fit(values[::-1])
    assert [f.channels for f in first] == [1] * 4
    for a, b in zip(first, reversed(second)):
        np.testing.assert_array_equal(a.coefficients, b.coefficients)
    assert "ProbeFitter('sh', 4" in repr(fitter)


def test_agrees_with_numpy_least_squares():
    # the reference: scipy's SH and numpy's lstsq with every probe as a right-hand side
    dirs = random_dirs(800, seed=11)
    weights = np.random.default_rng(2).uniform(0.5, 1.5, size=800)
    values = probes(dirs, 5, 2, seed=4)
    a = real_sh_scipy(5, dirs) * np.sqrt(weights)[:, None]
    rhs = (values * np.sqrt(weights)[None, :, None]).transpose(1, 0, 2).reshape(800, -1)
    ref = np.linalg.lstsq(a, rhs, rcond=None)[0].reshape(36, 5, 2).transpose(1, 2, 0)
    fits = sfr.fit_probes(dirs, values, weights, family="sh", degree=5)
    np.testing.assert_allclose(np.stack([f.coefficients for f in fits]), ref, rtol=0, atol=1e-11)


def test_expansions_pickle_exactly():
    dirs, weights = gauss_product_grid(8, 16)
    fit = sfr.fit_probes(dirs, probes(dirs, 1, 3, seed=0), weights, family="sh", degree=3, window="hann")[0]
    back = pickle.loads(pickle.dumps(fit))
    np.testing.assert_array_equal(back.coefficients, fit.coefficients)
    assert (back.family, back.degree, back.info["window"]) == ("sh", 3, "hann")
    assert json.loads(fit.to_json())["kind"] == "basis"
    with pytest.raises(sfr.ModelError):
        sfr.Expansion.from_json("{}")


def test_bad_batches_raise_typed_errors():
    dirs = random_dirs(50, seed=1)
    fitter = sfr.ProbeFitter(dirs, family="sh", degree=2)
    for bad in (np.ones(50), np.ones((3, 49)), np.ones((3, 50, 5)), np.ones((2, 50, 0)), np.ones((1, 1, 50, 1))):
        with pytest.raises(sfr.ArrayError):
            fitter.fit(bad)
    values = np.ones((3, 50))
    values[2, 17] = np.nan
    with pytest.raises(sfr.ArrayError, match="probe 2 .* sample 17"):
        fitter.fit(values)
    with pytest.raises(sfr.ArrayError):
        fitter.fit("not an array")
    assert fitter.fit(np.ones((0, 50))) == []
    # a Fortran-ordered or strided array is converted, not misread
    values = probes(dirs, 3, 2, seed=5)
    np.testing.assert_array_equal(
        np.stack([f.coefficients for f in fitter.fit(np.asfortranarray(values))]),
        np.stack([f.coefficients for f in fitter.fit(values)]),
    )
    with pytest.raises(sfr.FitError, match="rank deficient"):
        sfr.ProbeFitter(dirs, family="sh", degree=10)
    # as sfr.fit: a bad sample direction is a FitError (of the sample set)
    with pytest.raises(sfr.FitError, match="direction"):
        sfr.ProbeFitter(np.zeros((50, 3)), family="sh", degree=1)
    with pytest.raises(sfr.ArrayError):
        sfr.fit_probes(dirs[:, :2], np.ones((1, 50)), family="sh", degree=1)
    with pytest.raises(sfr.FitError, match="overflow"):
        sfr.fit_probes(dirs, np.full((1, 50), 1e308), family="sh", degree=1)


def test_fit_images_matches_the_cli_batch(cli, tmp_path):
    from test_fit import write_png

    rng = np.random.default_rng(9)
    paths = []
    for i, (w, h) in enumerate([(32, 16), (32, 16), (16, 8)]):
        p = tmp_path / f"probe{i}.png"
        write_png(p, rng.integers(0, 256, size=(h, w, 3), dtype=np.uint8))
        paths.append(p)
    fits = sfr.fit_images(paths, "sh", 3)
    summary = cli.json("fit", "--input", tmp_path, "--basis", "sh", "--degree", "3", "--out", tmp_path / "models")
    assert summary["direction_sets"] == 2
    for path, fit in zip(paths, fits):
        model = json.loads((tmp_path / "models" / f"{path.stem}.json").read_text())
        np.testing.assert_array_equal(fit.coefficients, np.array(model["coefficients"]))
    with pytest.raises(sfr.ModelError, match="missing.exr"):
        sfr.fit_images([paths[0], tmp_path / "missing.exr"], "sh", 2)
