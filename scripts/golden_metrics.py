#!/usr/bin/env python3
"""Golden mean SSIM values for sfr_core::metrics::ssim, computed with scikit-image.

For each case two deterministic single-channel images in [0, 1] (a smooth pattern plus structured noise from a
fixed-seed generator, and a degraded copy) are generated, and

    skimage.metrics.structural_similarity(a, b, data_range=1, gaussian_weights=True, sigma=1.5,
                                          use_sample_covariance=False, full=True)

gives the mean SSIM and the SSIM map S. skimage filters the whole image (mode 'reflect') and, before averaging,
crops pad = (win_size - 1) // 2 = 5 pixels from every border (win_size = 2 * int(3.5 * sigma + 0.5) + 1 = 11):
exactly the pixels whose 11x11 window lies inside the image, where the reflected border never enters, i.e. Wang's
'valid' region. The masked mean averages S over that region where the mask is true.

The arrays themselves are stored (row-major, shortest round-trip decimal), so the Rust test needs no generator.
Writes tests/data/golden_ssim.json. Usage: python3 scripts/golden_metrics.py  (pip install numpy scikit-image)
"""

import importlib.metadata
import json
import os

import numpy as np
from skimage.metrics import structural_similarity

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUTPUT = os.path.join(ROOT, "tests", "data", "golden_ssim.json")
PAD = 5  # (win_size - 1) // 2 with win_size 11


def smooth_noise(rng, height, width, passes):
    """Uniform noise in [-1, 1] smoothed by `passes` 3-tap box filters along each axis (periodic)."""
    n = rng.uniform(-1.0, 1.0, size=(height, width))
    for _ in range(passes):
        n = (np.roll(n, 1, axis=0) + n + np.roll(n, -1, axis=0)) / 3.0
        n = (np.roll(n, 1, axis=1) + n + np.roll(n, -1, axis=1)) / 3.0
    return n


def pattern_pair(width, height, seed):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    base = 0.5 + 0.3 * np.sin(2 * np.pi * x / 17.0 + 0.4) * np.cos(2 * np.pi * y / 13.0) + 0.1 * (x / width - 0.5)
    a = base + 0.08 * smooth_noise(rng, height, width, 1) + 0.03 * rng.standard_normal((height, width))
    # degraded copy: blur, contrast change, brightness shift, different noise
    blur = (np.roll(a, 1, axis=1) + 2 * a + np.roll(a, -1, axis=1)) / 4.0
    b = 0.9 * blur + 0.07 + 0.05 * smooth_noise(rng, height, width, 2) + 0.02 * rng.standard_normal((height, width))
    a = np.clip(a, 0.0, 1.0)
    b = np.clip(b, 0.0, 1.0)
    # a mask with an irregular hole and a horizon-like cut, as a hemispherical domain might give
    mask = ((x - 0.4 * width) ** 2 + (y - 0.5 * height) ** 2 > (0.18 * min(width, height)) ** 2) & (
        y < 0.8 * height + 3 * np.sin(x / 5.0)
    )
    return a, b, mask


def noise_pair(width, height, seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.0, 1.0, size=(height, width))
    b = np.clip(a + 0.2 * rng.standard_normal((height, width)), 0.0, 1.0)
    mask = rng.uniform(size=(height, width)) < 0.6
    return a, b, mask


def case(name, a, b, mask):
    height, width = a.shape
    mssim, S = structural_similarity(
        a, b, data_range=1.0, gaussian_weights=True, sigma=1.5, use_sample_covariance=False, full=True
    )
    interior = S[PAD:height - PAD, PAD:width - PAD]
    assert interior.shape == (height - 2 * PAD, width - 2 * PAD)
    check = interior.mean(dtype=np.float64)
    assert abs(check - mssim) <= 1e-15, (check, mssim)
    m = mask[PAD:height - PAD, PAD:width - PAD]
    assert m.any()
    masked = float(interior[m].mean(dtype=np.float64))
    return {
        "name": name,
        "width": int(width),
        "height": int(height),
        "mean_ssim": float(mssim),
        "mean_ssim_masked": masked,
        "valid_pixels": int(interior.size),
        "valid_masked_pixels": int(m.sum()),
        "a": [float(v) for v in a.reshape(-1)],
        "b": [float(v) for v in b.reshape(-1)],
        "mask": [int(v) for v in mask.reshape(-1)],
    }


def to_json(value, indent=0, row=None):
    """JSON with the image arrays written one image row per line (floats in shortest round-trip form)."""
    pad = " " * (indent + 1)
    if isinstance(value, dict):
        row = value.get("width", row)
        items = [f"{pad}{json.dumps(k)}: {to_json(v, indent + 1, row)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"
    if isinstance(value, list) and all(isinstance(v, (int, float)) for v in value):
        if row is None or len(value) <= row:
            return "[" + ", ".join(json.dumps(v) for v in value) + "]"
        lines = [", ".join(json.dumps(v) for v in value[k:k + row]) for k in range(0, len(value), row)]
        return "[\n" + ",\n".join(pad + line for line in lines) + "\n" + " " * indent + "]"
    if isinstance(value, list):
        return "[\n" + ",\n".join(pad + to_json(v, indent + 1, row) for v in value) + "\n" + " " * indent + "]"
    return json.dumps(value)


def main():
    cases = [
        case("pattern_64x48", *pattern_pair(64, 48, seed=20040401)),
        case("noise_23x17", *noise_pair(23, 17, seed=7)),
    ]
    doc = {
        "generator": "python3 scripts/golden_metrics.py",
        "versions": {p: importlib.metadata.version(p) for p in ("numpy", "scikit-image")},
        "call": (
            "skimage.metrics.structural_similarity(a, b, data_range=1, gaussian_weights=True, sigma=1.5, "
            "use_sample_covariance=False, full=True)"
        ),
        "averaging": (
            "mean_ssim: mean of the SSIM map over rows 5..height-5 and columns 5..width-5 (skimage crops "
            "(win_size - 1) // 2 = 5 from each border; equal to skimage's returned mean); mean_ssim_masked: the same "
            "region restricted to mask == 1"
        ),
        "layout": "a, b, mask: row-major, index y * width + x, row 0 first",
        "cases": cases,
    }
    with open(OUTPUT, "w") as out:
        out.write(to_json(doc))
        out.write("\n")
    for c in cases:
        print(f"{c['name']}: mean SSIM {c['mean_ssim']!r}, masked {c['mean_ssim_masked']!r}")
    print(f"wrote {os.path.relpath(OUTPUT, ROOT)}")


if __name__ == "__main__":
    main()
