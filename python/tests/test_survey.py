"""sfr.survey, sfr.error_metrics and sfr.ssim: the survey's rows equal the CLI's survey.json, the metrics equal
their formulas computed here with numpy and scipy, and bad arguments raise typed errors."""

import json

import numpy as np
import pytest
from conftest import fibonacci_sphere
from scipy.ndimage import correlate
from test_fit import write_csv, write_png

import sfr


def linear_samples(n=400):
    dirs = fibonacci_sphere(n)
    return dirs, 1.0 + dirs[:, 2]


def test_survey_of_samples_has_the_rows_of_the_cli(cli, tmp_path):
    dirs, values = linear_samples()
    result = sfr.survey(dirs, values, representations=["sh", "vmf"], quick=True)
    assert result["domain"] == "sphere" and result["samples"] == 400
    rows = result["rows"]
    assert {r["representation"] for r in rows} == {"sh", "vmf"}
    degree1 = next(r for r in rows if r["representation"] == "sh" and r["size"] == 1)
    assert degree1["rmse"] < 1e-12 and degree1["floats"] == 4  # 1 + z is a degree-1 function
    csv = tmp_path / "linear.csv"
    write_csv(csv, dirs, values)
    cli.run("survey", "--input", csv, "--family", "sh", "--family", "vmf", "--quick", "--out", tmp_path / "out")
    (report,) = (tmp_path / "out").rglob("survey.json")
    theirs = json.loads(report.read_text())["rows"]
    assert len(theirs) == len(rows)
    for ours, other in zip(rows, theirs):
        assert (ours["representation"], ours["size"], ours["floats"]) == (other["representation"], other["size"], other["floats"])
        assert ours["rmse"] == other["rmse"] and ours["status"] == other["status"]


def test_survey_of_an_image_measures_ssim(tmp_path):
    img = tmp_path / "env.png"
    write_png(img, np.random.default_rng(1).integers(0, 256, size=(32, 64, 3), dtype=np.uint8))
    result = sfr.survey(image=img, representations=["sh"], quick=True)
    assert result["input"] == "env" and result["domain"] == "sphere"
    assert all(r["ssim"] is not None and -1 <= r["ssim"] <= 1 for r in result["rows"])
    hemi = sfr.survey(image=img, representations=["hsh"], domain="hemisphere", quick=True)
    assert hemi["domain"] == "hemisphere"


def test_survey_errors():
    dirs, values = linear_samples()
    with pytest.raises(sfr.ArrayError):
        sfr.survey(dirs)
    with pytest.raises(sfr.ArrayError):
        sfr.survey(dirs, values, image="x.exr")
    with pytest.raises(sfr.FitError, match="nope"):
        sfr.survey(dirs, values, representations=["nope"])
    with pytest.raises(sfr.FitError):
        sfr.survey(dirs, values, representations=["hsh"], domain="sphere")
    with pytest.raises(sfr.FitError):
        sfr.survey(dirs, values, domain="torus")
    with pytest.raises(sfr.ModelError):
        sfr.survey(image="missing.exr")


def test_error_metrics_are_their_formulas():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(500, 3)), rng.normal(size=(500, 3))
    w = rng.uniform(0, 2, size=500)
    w[:50] = 0.0
    m = sfr.error_metrics(a, b, w)
    keep = w > 0
    mse = np.sum(w[keep, None] * (a[keep] - b[keep]) ** 2) / (3 * w[keep].sum())
    ms = np.sum(w[keep, None] * a[keep] ** 2) / (3 * w[keep].sum())
    assert m["rmse"] == pytest.approx(np.sqrt(mse), rel=1e-13)
    assert m["relative_rmse"] == pytest.approx(np.sqrt(mse / ms), rel=1e-13)
    assert m["max_error"] == np.abs(a[keep] - b[keep]).max()
    assert sfr.error_metrics(a[:, 0], a[:, 0])["rmse"] == 0.0
    for bad in [(a, b[:, :2]), (a, b[:10]), (np.full(3, np.nan), np.ones(3))]:
        with pytest.raises(sfr.ArrayError):
            sfr.error_metrics(*bad)
    with pytest.raises(sfr.ArrayError):
        sfr.error_metrics(a, b, -w)


def reference_ssim(a, b):
    """Wang et al. 2004 with scipy: 11x11 Gaussian window, sigma 1.5, L = 1, averaged over the valid region."""
    g = np.exp(-0.5 * (np.arange(11) - 5) ** 2 / 1.5**2)
    win = np.outer(g, g) / np.outer(g, g).sum()

    def f(x):
        return correlate(x, win, mode="constant")[5:-5, 5:-5]

    mu_a, mu_b = f(a), f(b)
    va, vb, cov = f(a * a) - mu_a**2, f(b * b) - mu_b**2, f(a * b) - mu_a * mu_b
    c1, c2 = 0.01**2, 0.03**2
    s = (2 * mu_a * mu_b + c1) * (2 * cov + c2) / ((mu_a**2 + mu_b**2 + c1) * (va + vb + c2))
    return s.mean()


def test_ssim_is_wangs():
    rng = np.random.default_rng(5)
    a = rng.uniform(size=(40, 60))
    b = np.clip(a + rng.normal(scale=0.1, size=a.shape), 0, 1)
    assert sfr.ssim(a, b) == pytest.approx(reference_ssim(a, b), rel=1e-12)
    assert sfr.ssim(a, a) == pytest.approx(1.0, rel=1e-15)
    assert sfr.ssim(a[:10], a[:10]) is None  # under 11 pixels high: no valid window
    mask = np.zeros(a.shape, dtype=bool)
    assert sfr.ssim(a, b, mask) is None
    with pytest.raises(sfr.ArrayError):
        sfr.ssim(a, b[:, :-1])
    with pytest.raises(sfr.ArrayError):
        sfr.ssim(a.ravel(), b.ravel())
