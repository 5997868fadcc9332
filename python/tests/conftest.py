"""Shared fixtures: the `sfr` CLI binary (for the Python-against-Rust comparisons) and direction sets."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.special import sph_harm_y

REPO = Path(__file__).resolve().parents[2]


def _find_cli():
    """The `sfr` binary: $SFR_CLI, else a built one in the repository's or $CARGO_TARGET_DIR's target."""
    if os.environ.get("SFR_CLI"):
        return Path(os.environ["SFR_CLI"])
    targets = [REPO / "target"]
    if os.environ.get("CARGO_TARGET_DIR"):
        targets.insert(0, Path(os.environ["CARGO_TARGET_DIR"]))
    for target in targets:
        for profile in ("release", "debug"):
            candidate = target / profile / "sfr"
            if candidate.is_file():
                return candidate
    found = shutil.which("sfr")
    return Path(found) if found else None


class Cli:
    """Runs the `sfr` binary and parses its output."""

    def __init__(self, path):
        self.path = path

    def run(self, *args):
        done = subprocess.run(
            [str(self.path), *map(str, args)], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0, done.stderr
        return done.stdout

    def json(self, *args):
        return json.loads(self.run(*args))


@pytest.fixture(scope="session")
def cli():
    """The CLI; skipped when none is built, except under CI (CI=true), where its absence fails."""
    path = _find_cli()
    if path is None or not path.is_file():
        if os.environ.get("CI") == "true":
            pytest.fail("CI: no sfr CLI found (set SFR_CLI)")
        pytest.skip("no sfr CLI built (cargo build -p sfr-cli, or set SFR_CLI)")
    return Cli(path)


def fibonacci_sphere(n, hemisphere=False):
    """n well-spread unit directions (float64, (n, 3)); on z >= 0 when `hemisphere`."""
    i = np.arange(n) + 0.5
    z = 1.0 - i / n if hemisphere else 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = i * np.pi * (3.0 - np.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def random_dirs(n, seed, hemisphere=False):
    """n random unit directions (float64), uniform on the sphere (or the upper hemisphere)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    if hemisphere:
        d[:, 2] = np.abs(d[:, 2])
    return d


def real_sh_scipy(degree, dirs):
    """sfr's real SH (docs/BASES.md) from scipy's complex ones: Condon-Shortley phase in both;
    sqrt(2) Re Y_l^m for m > 0, sqrt(2) Im Y_l^|m| for m < 0; scipy's order is (l, m, polar, azimuth)."""
    theta = np.arccos(np.clip(dirs[:, 2], -1.0, 1.0))
    phi = np.arctan2(dirs[:, 1], dirs[:, 0])
    cols = []
    for l in range(degree + 1):
        for m in range(-l, l + 1):
            y = sph_harm_y(l, abs(m), theta, phi)
            if m > 0:
                cols.append(np.sqrt(2.0) * y.real)
            elif m < 0:
                cols.append(np.sqrt(2.0) * y.imag)
            else:
                cols.append(y.real)
    return np.stack(cols, axis=1)
