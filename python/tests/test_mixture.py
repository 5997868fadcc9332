"""sfr.Mixture and sfr.fit_mixture: densities integrate to 1, seeded sampling is deterministic and equals the
CLI's bit for bit, EM recovers a known lobe, model files round-trip with the CLI."""

import numpy as np
import pytest
from conftest import fibonacci_sphere

import sfr


def vmf():
    return sfr.Mixture("vmf", [0.3, 0.7], [[0, 0, 1], [1, 0, 0]], [8.0, 20.0], scale=2.0)


def test_attributes():
    m = vmf()
    assert len(m) == 2 and m.kind == "vmf" and m.scale == 2.0 and m.channels == 1
    np.testing.assert_array_equal(m.weights, [0.3, 0.7])
    np.testing.assert_allclose(m.axes, [[0, 0, 1], [1, 0, 0]], atol=1e-15)
    np.testing.assert_array_equal(m.sharpness, [[8.0, 8.0], [20.0, 20.0]])


@pytest.mark.parametrize(
    ("kind", "sharpness", "hemisphere"),
    [("vmf", [5.0], False), ("cosine", [4.0], True), ("beckmann", [0.5], True), ("cosine-aniso", [[3.0, 9.0]], True)],
)
def test_pdf_integrates_to_one(kind, sharpness, hemisphere):
    m = sfr.Mixture(kind, [1.0], [[0.0, 0.0, 1.0]], sharpness)
    dirs = fibonacci_sphere(200000)
    pdf = m.pdf(dirs)
    assert (pdf >= 0).all() and np.isfinite(pdf).all()
    assert abs(pdf.mean() * 4 * np.pi - 1.0) < 2e-3
    if hemisphere:
        assert (pdf[dirs[:, 2] < 0] == 0).all()


def test_value_is_scale_times_pdf():
    m = vmf()
    dirs = fibonacci_sphere(100)
    np.testing.assert_allclose(m.value(dirs), 2.0 * m.pdf(dirs), rtol=1e-15)
    np.testing.assert_allclose(m.value_channels(dirs)[:, 0], m.value(dirs), rtol=1e-14)
    assert m.pdf(dirs.astype(np.float32)).dtype == np.float64


def test_sample_deterministic_and_consistent():
    m = vmf()
    d1, p1 = m.sample(1000, seed=3)
    d2, p2 = m.sample(1000, seed=3)
    d3, _ = m.sample(1000, seed=4)
    assert d1.shape == (1000, 3) and p1.shape == (1000,)
    assert d1.tobytes() == d2.tobytes() and p1.tobytes() == p2.tobytes()
    assert not np.array_equal(d1, d3)
    np.testing.assert_allclose(np.linalg.norm(d1, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(m.pdf(d1), p1, rtol=1e-12)
    # 70% of the mass about +x
    assert abs((d1[:, 0] > 0.5).mean() - 0.7) < 0.06


def test_sample_equals_cli(cli, tmp_path):
    m = vmf()
    path = tmp_path / "m.json"
    m.save(path)
    out = cli.run("sample", "--model", path, "-n", 50, "--seed", 7)
    rows = np.array([[float(v) for v in line.split(",")] for line in out.strip().splitlines()[1:]])
    dirs, pdf = m.sample(50, seed=7)
    assert rows[:, :3].tobytes() == dirs.tobytes()
    assert rows[:, 3].tobytes() == pdf.tobytes()


def test_save_load_round_trip(tmp_path):
    m = vmf()
    path = tmp_path / "m.json"
    m.save(path)
    back = sfr.load_model(path)
    assert isinstance(back, sfr.Mixture)
    dirs = fibonacci_sphere(64)
    assert back.pdf(dirs).tobytes() == m.pdf(dirs).tobytes()


def test_fit_mixture_recovers_a_lobe():
    truth = sfr.Mixture("vmf", [1.0], [[0.0, 0.6, 0.8]], [30.0])
    dirs, _ = truth.sample(4000, seed=1)
    m, result = sfr.fit_mixture(dirs, np.ones(len(dirs)), kind="vmf", components=1, seed=0)
    assert len(m) == 1
    np.testing.assert_allclose(m.axes[0], [0.0, 0.6, 0.8], atol=0.01)
    assert abs(m.sharpness[0, 0] / 30.0 - 1.0) < 0.06
    assert set(result) >= {"log_likelihood", "bic", "iterations", "converged", "events", "n_eff", "history"}
    assert result["converged"] and result["iterations"] >= 1
    assert np.isfinite(result["log_likelihood"]) and np.isfinite(result["bic"])
    for e in result["events"]:
        assert isinstance(e["kind"], str) and isinstance(e["message"], str)


def test_fit_mixture_auto_is_deterministic_and_reports_events():
    truth = sfr.Mixture("vmf", [0.5, 0.5], [[0, 0, 1], [1, 0, 0]], [40.0, 40.0])
    dirs, _ = truth.sample(3000, seed=2)
    a, ra = sfr.fit_mixture(dirs, np.ones(len(dirs)), kind="vmf", components="auto", max_components=4, seed=5)
    b, rb = sfr.fit_mixture(dirs, np.ones(len(dirs)), kind="vmf", components="auto", max_components=4, seed=5)
    assert a.axes.tobytes() == b.axes.tobytes() and ra["bic"] == rb["bic"]
    assert len(a) == 2
    kinds = [e["kind"] for e in ra["events"]]
    assert "start" in kinds
    start = ra["events"][kinds.index("start")]
    assert isinstance(start["components"], int) and isinstance(start["bic"], float)
    assert "other" not in kinds


def test_fit_mixture_errors():
    dirs = fibonacci_sphere(50)
    with pytest.raises(sfr.FitError, match="negative"):
        sfr.fit_mixture(dirs, -np.ones(50), kind="vmf", components=1)
    with pytest.raises(sfr.FitError):
        sfr.fit_mixture(dirs, np.zeros(50), kind="vmf", components=1)
    with pytest.raises(sfr.MixtureError):
        sfr.fit_mixture(dirs, np.ones(50), kind="nope", components=1)
    with pytest.raises(sfr.FitError, match="auto"):
        sfr.fit_mixture(dirs, np.ones(50), kind="vmf", components="many")
    with pytest.raises(sfr.ArrayError):
        sfr.fit_mixture(dirs, np.ones(49), kind="vmf", components=1)
