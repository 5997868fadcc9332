"""sfr.fit, sfr.fit_image, Expansion and model files: band-limited functions are reproduced, and Python and the
CLI read each other's model files and fit the same data to the same coefficients."""

import struct
import zlib

import numpy as np
import pytest
from conftest import random_dirs

import sfr


def gauss_product_grid(nz=8, nphi=16):
    """A product quadrature of the sphere: Gauss-Legendre in z, uniform in azimuth; weights sum to 4 pi and
    integrate exactly every polynomial up to degree 2 nz - 1 in z and azimuthal frequency nphi - 1."""
    z, wz = np.polynomial.legendre.leggauss(nz)
    phi = (np.arange(nphi) + 0.5) * 2 * np.pi / nphi
    zz, pp = np.meshgrid(z, phi, indexing="ij")
    r = np.sqrt(1 - zz**2)
    dirs = np.stack([r * np.cos(pp), r * np.sin(pp), zz], axis=-1).reshape(-1, 3)
    weights = np.repeat(wz, nphi) * (2 * np.pi / nphi)
    return dirs, weights


def band_limited(degree, channels, seed):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(channels, (degree + 1) ** 2))


@pytest.mark.parametrize("channels", [1, 3])
def test_lsq_reproduces_band_limited(channels):
    coeffs = band_limited(3, channels, seed=channels)
    dirs = random_dirs(400, seed=5)
    values = sfr.Basis("sh", 3).eval(dirs) @ coeffs.T
    e = sfr.fit(dirs, values[:, 0] if channels == 1 else values, family="sh", degree=3)
    assert e.coefficients.shape == (channels, 16)
    assert e.channels == channels and e.family == "sh" and e.degree == 3
    np.testing.assert_allclose(e.coefficients, coeffs, rtol=0, atol=1e-11)
    test = random_dirs(100, seed=6)
    np.testing.assert_allclose(e.eval(test), sfr.Basis("sh", 3).eval(test) @ coeffs.T, rtol=0, atol=1e-11)
    assert e.info["method"] == "lsq"


def test_projection_with_quadrature_weights_is_exact():
    coeffs = band_limited(3, 2, seed=9)
    dirs, weights = gauss_product_grid()
    values = sfr.Basis("sh", 3).eval(dirs) @ coeffs.T
    e = sfr.fit(dirs, values, weights, family="sh", degree=3, method="projection")
    np.testing.assert_allclose(e.coefficients, coeffs, rtol=0, atol=1e-12)
    assert e.info["method"] == "projection" and e.info["condition"] is None


def test_hann_window_scales_bands():
    coeffs = band_limited(2, 1, seed=2)
    dirs = random_dirs(300, seed=1)
    values = sfr.Basis("sh", 2).eval(dirs) @ coeffs.T
    e = sfr.fit(dirs, values, family="sh", degree=2, window="hann")
    bands = np.array([l for l, _ in sfr.Basis("sh", 2).indices()])
    h = 0.5 * (1 + np.cos(np.pi * bands / 3))
    np.testing.assert_allclose(e.coefficients, coeffs * h, rtol=0, atol=1e-11)
    assert e.info["window"] == "hann"


def test_float32_and_list_inputs_are_converted():
    dirs = random_dirs(100, seed=4)
    values = dirs[:, 2] * 2.0 + 1.0
    a = sfr.fit(dirs, values, family="sh", degree=1)
    b = sfr.fit(dirs.tolist(), values.tolist(), family="sh", degree=1)
    assert np.array_equal(a.coefficients, b.coefficients)


def test_fit_errors():
    dirs = random_dirs(10, seed=1)
    with pytest.raises(sfr.FitError, match="method"):
        sfr.fit(dirs, np.ones(10), degree=1, method="magic")
    with pytest.raises(sfr.FitError, match="window"):
        sfr.fit(dirs, np.ones(10), degree=1, window="nope")
    with pytest.raises(sfr.FitError, match="sloan"):
        sfr.fit(dirs, np.ones(10), degree=1, window="sloan")
    with pytest.raises(sfr.FitError):
        sfr.fit(dirs, np.ones(10), family="hsh", degree=1, window="hann")  # SH only
    with pytest.raises(sfr.FitError):
        sfr.fit(dirs[:3], np.ones(3), degree=4)  # fewer samples than coefficients
    with pytest.raises(sfr.ArrayError):
        sfr.fit(dirs, np.ones(9), degree=1)
    with pytest.raises(sfr.ArrayError):
        sfr.fit(dirs, np.ones(10), np.ones(3), degree=1)
    with pytest.raises(sfr.ArrayError):
        sfr.fit(dirs[:, :2], np.ones(10), degree=1)
    with pytest.raises(sfr.FitError):
        sfr.fit(dirs, np.ones((10, 5)), degree=1)  # 5 channels
    with pytest.raises(sfr.SfrError):
        sfr.fit(np.zeros((10, 3)), np.ones(10), degree=1)  # zero directions
    with pytest.raises(sfr.SfrError):
        sfr.fit(dirs, np.full(10, np.nan), degree=1)


def test_save_load_round_trip(tmp_path):
    coeffs = band_limited(2, 3, seed=3)
    dirs = random_dirs(200, seed=2)
    e = sfr.fit(dirs, sfr.Basis("sh", 2).eval(dirs) @ coeffs.T, family="sh", degree=2)
    path = tmp_path / "m.json"
    e.save(path)
    back = sfr.load_model(str(path))
    assert isinstance(back, sfr.Expansion)
    assert back.coefficients.tobytes() == e.coefficients.tobytes()
    assert np.array_equal(back.eval(dirs), e.eval(dirs))


def test_load_model_errors(tmp_path):
    with pytest.raises(sfr.ModelError):
        sfr.load_model(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    with pytest.raises(sfr.ModelError):
        sfr.load_model(bad)
    with pytest.raises(sfr.ModelError):
        sfr.fit_image(tmp_path / "missing.exr", "sh", 2)


def test_python_model_evaluated_by_cli(cli, tmp_path):
    coeffs = band_limited(3, 3, seed=8)
    dirs = random_dirs(300, seed=8)
    e = sfr.fit(dirs, sfr.Basis("sh", 3).eval(dirs) @ coeffs.T, family="sh", degree=3)
    path = tmp_path / "m.json"
    e.save(path)
    test = random_dirs(5, seed=9)
    got = e.eval(test)
    for i, d in enumerate(test):
        want = cli.json("eval", "--model", path, "--dir", ",".join(repr(float(c)) for c in d))["values"]
        # the CLI sums per channel in index order (scalar); Python's fused kernel sums in another order
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-13)


def write_csv(path, dirs, values):
    with open(path, "w") as f:
        f.write("x,y,z,value\n")
        for d, v in zip(dirs, values):
            f.write(",".join(repr(float(c)) for c in (*d, v)) + "\n")


def test_cli_fit_equals_python_fit(cli, tmp_path):
    """The same samples (CSV through the CLI, arrays through Python) give the same coefficients exactly."""
    dirs = random_dirs(150, seed=12)
    values = 1.0 + dirs[:, 0] - 0.5 * dirs[:, 2] ** 2
    csv = tmp_path / "s.csv"
    write_csv(csv, dirs, values)
    for method in ("lsq", "projection"):
        out = tmp_path / f"{method}.json"
        cli.run("fit", "--input", csv, "--basis", "sh", "--degree", 2, "--method", method, "--out", out)
        from_cli = sfr.load_model(out)
        ours = sfr.fit(dirs, values, family="sh", degree=2, method=method)
        assert from_cli.coefficients.tobytes() == ours.coefficients.tobytes(), method


def write_png(path, rgb):
    """An 8-bit RGB PNG (no dependencies): rgb is (h, w, 3) uint8."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[j].tobytes() for j in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    path.write_bytes(png)


def test_fit_image_equals_cli(cli, tmp_path):
    rng = np.random.default_rng(0)
    img = tmp_path / "env.png"
    write_png(img, rng.integers(0, 256, size=(16, 32, 3), dtype=np.uint8))
    ours = sfr.fit_image(img, "sh", 2)
    assert ours.channels == 3 and ours.coefficients.shape == (3, 9)
    out = tmp_path / "env.json"
    cli.run("fit", "--input", img, "--basis", "sh", "--degree", 2, "--out", out)
    assert sfr.load_model(out).coefficients.tobytes() == ours.coefficients.tobytes()


def test_fit_image_matcap(tmp_path):
    img = tmp_path / "mc.png"
    write_png(img, np.full((16, 16, 3), 128, dtype=np.uint8))
    e = sfr.fit_image(img, "hsh", 1, projection="matcap")
    # a constant image: only the constant function remains
    assert abs(e.coefficients[0, 0]) > 0.1
    np.testing.assert_allclose(e.coefficients[:, 1:], 0.0, atol=1e-6)
    with pytest.raises(sfr.FitError, match="projection"):
        sfr.fit_image(img, "hsh", 1, projection="fisheye")
