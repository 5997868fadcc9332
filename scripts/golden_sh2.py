#!/usr/bin/env python3
"""Independent reference for fitting real SH (degree 2) to an equirectangular environment map.

Reads shared/data/envmaps/blender/city.exr (1024x512, DWAB, channels B,G,R stored as FLOAT) with the OpenEXR
PyPI package (3.x), maps each pixel to a direction with Blender's convention, weights it by its exact solid angle
and computes, per channel R, G, B (in that order):

- the projection coefficients c_k = sum_i w_i f_i Y_k(d_i);
- the weighted least-squares solution argmin_c sum_i w_i (f_i - sum_k c_k Y_k(d_i))^2 (numpy.linalg.lstsq of
  sqrt(w) Y against sqrt(w) f).

Real SH as in docs/BASES.md (`sh`): y_l^m = sqrt(2 - delta_m0) K_l^|m| T_m(phi) P_l^|m|(z), Condon-Shortley phase
(scipy.special.lpmv), T_m = cos(|m| phi) for m > 0, sin(|m| phi) for m < 0, index l^2 + l + m. The fit uses
the explicit Cartesian polynomials of (x, y, z); they are checked against the definition evaluated with lpmv
(which agree to ~2e-14: lpmv forms sqrt(1 - z^2), which loses a few digits next to the poles).

It also records raw decoded pixel values (and whole-image sums) so that a Rust EXR decoder can be checked
against the OpenEXR library's DWAB decoder.

Writes tests/data/golden_sh2_city.json. Usage: python3 scripts/golden_sh2.py  (pip install numpy scipy OpenEXR)
"""

import importlib.metadata
import json
import math
import os
import struct

import numpy as np
import OpenEXR
from scipy.special import lpmv

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INPUT_REL = "shared/data/envmaps/blender/city.exr"
INPUT = os.path.join(os.path.dirname(ROOT), INPUT_REL)
OUTPUT = os.path.join(ROOT, "tests", "data", "golden_sh2_city.json")
DEGREE = 2

# Measured once (not by this script) by decoding the same file with the Rust `exr` crate 1.74.3 and comparing its
# f32 values with OpenEXR 3.5.3's bit for bit.
DECODER_NOTES = [
    "DWAB is lossy and its decoders are not bit-identical: the Rust exr crate 1.74.3 differs from OpenEXR 3.5.3 "
    "in 137 (R), 133 (G), 124 (B) of 524288 values, by 1 to 5 half-float ulps (max abs 0.0117 at (645, 117) R: "
    "OpenEXR 4.9335938, exr 4.9453125; max rel 4.1e-3), in 374 scattered 8x8 DCT blocks; all other values and "
    "every pixel listed under 'pixels' except the 'decoder_sensitive_*' ones are identical.",
    "Effect measured on the degree-2 projection: max abs difference 1.1e-6 (max rel 6e-7); whole-channel sums "
    "differ by about 0.18 (3e-7 relative). Compare a Rust fit with a relative tolerance of about 1e-5, or "
    "decode with OpenEXR's values, not 1e-10.",
    "All decoded values are exactly representable as half floats although the channels are stored as FLOAT "
    "(DWA codes FLOAT R, G, B channels lossily through half).",
]


def read_rgb(path):
    """(H, W) float32 arrays R, G, B as decoded by OpenEXR; row 0 = top (data window min y)."""
    f = OpenEXR.File(path, separate_channels=True)
    header = f.header()
    channels = f.channels()
    rgb = [np.asarray(channels[n].pixels) for n in ("R", "G", "B")]
    for c in rgb:
        assert c.dtype == np.float32, c.dtype
    return header, rgb


def directions(width, height):
    """Blender equirectangular: theta = pi (j + 0.5)/H, phi = pi - 2 pi (i + 0.5)/W; arrays of shape (H, W)."""
    i = np.arange(width, dtype=np.float64)
    j = np.arange(height, dtype=np.float64)
    theta = math.pi * (j + 0.5) / height
    phi = math.pi - 2.0 * math.pi * (i + 0.5) / width
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    return th, ph


def solid_angles(width, height):
    """Exact solid angle of each pixel: dphi (cos theta_top - cos theta_bottom), shape (H, W)."""
    j = np.arange(height, dtype=np.float64)
    top = math.pi * j / height
    bottom = math.pi * (j + 1.0) / height
    row = (2.0 * math.pi / width) * (np.cos(top) - np.cos(bottom))
    return np.repeat(row[:, None], width, axis=1)


def sh_index():
    return [(l, m) for l in range(DEGREE + 1) for m in range(-l, l + 1)]


def real_sh(theta, phi):
    """Y[k, ...] for k = l^2 + l + m, from lpmv (Condon-Shortley phase included)."""
    z = np.cos(theta)
    out = []
    for l, m in sh_index():
        a = abs(m)
        k = math.sqrt((2 * l + 1) * math.factorial(l - a) / (4.0 * math.pi * math.factorial(l + a)))
        if m == 0:
            t = 1.0
        elif m > 0:
            t = math.sqrt(2.0) * np.cos(a * phi)
        else:
            t = math.sqrt(2.0) * np.sin(a * phi)
        out.append(k * t * lpmv(a, l, z))
    return np.array(out)


def real_sh_cartesian(x, y, z):
    """The same nine functions as explicit polynomials (Condon-Shortley phase: odd m > 0 and m < 0 negated)."""
    c0 = 0.5 / math.sqrt(math.pi)
    c1 = math.sqrt(3.0 / (4.0 * math.pi))
    c2 = 0.5 * math.sqrt(15.0 / math.pi)
    c20 = 0.25 * math.sqrt(5.0 / math.pi)
    c22 = 0.25 * math.sqrt(15.0 / math.pi)
    return np.array([
        c0 * np.ones_like(z),
        -c1 * y,
        c1 * z,
        -c1 * x,
        c2 * x * y,
        -c2 * y * z,
        c20 * (3.0 * z * z - 1.0),
        -c2 * x * z,
        c22 * (x * x - y * y),
    ])


def f32_bits(v):
    return struct.unpack("<I", struct.pack("<f", float(v)))[0]


def pixel_record(rgb, i, j):
    vals = [float(c[j, i]) for c in rgb]
    return {"i": int(i), "j": int(j), "rgb": vals, "rgb_f32_bits": [f"0x{f32_bits(v):08x}" for v in vals]}


def to_json(value, indent=0):
    """JSON with lists of numbers (or of short strings) on one line; floats in shortest round-trip form."""
    pad = " " * (indent + 1)
    if isinstance(value, dict):
        items = [f"{pad}{json.dumps(k)}: {to_json(v, indent + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"
    if isinstance(value, list):
        if all(isinstance(v, (int, float)) or (isinstance(v, str) and len(v) < 16) for v in value):
            return "[" + ", ".join(json.dumps(v) for v in value) + "]"
        return "[\n" + ",\n".join(pad + to_json(v, indent + 1) for v in value) + "\n" + " " * indent + "]"
    return json.dumps(value)


def main():
    header, rgb = read_rgb(INPUT)
    height, width = rgb[0].shape
    assert (width, height) == (1024, 512), (width, height)
    theta, phi = directions(width, height)
    w = solid_angles(width, height)
    x = np.sin(theta) * np.cos(phi)
    y = np.sin(theta) * np.sin(phi)
    z = np.cos(theta)

    Y = real_sh_cartesian(x, y, z)  # (9, H, W)
    Y_lpmv = real_sh(theta, phi)
    sh_formula_max_diff = float(np.max(np.abs(Y - Y_lpmv)))
    assert sh_formula_max_diff < 1e-13, sh_formula_max_diff

    f = np.stack([c.astype(np.float64) for c in rgb])  # (3, H, W)
    n_basis = Y.shape[0]
    Yf = Y.reshape(n_basis, -1)  # (9, N)
    ff = f.reshape(3, -1)  # (3, N)
    wf = w.reshape(-1)

    projection = (ff * wf) @ Yf.T  # (3, 9): c[ch, k] = sum_i w_i f_i Y_k(d_i)

    sw = np.sqrt(wf)
    A = (Yf * sw).T  # (N, 9)
    B = (ff * sw).T  # (N, 3)
    lsq, _, rank, _ = np.linalg.lstsq(A, B, rcond=None)
    assert rank == n_basis
    lsq = lsq.T  # (3, 9)

    gram = (Yf * wf) @ Yf.T
    gram_max_offdiag_or_diag_error = float(np.max(np.abs(gram - np.eye(n_basis))))

    # raw decoded pixels for a decoder cross-check
    stacked = np.stack(rgb)  # (3, H, W) float32
    max_channel = stacked.max(axis=0)
    jmax, imax = np.unravel_index(int(np.argmax(max_channel)), max_channel.shape)
    min_channel = stacked.min(axis=0)
    jmin, imin = np.unravel_index(int(np.argmin(min_channel)), min_channel.shape)
    pixels = {
        "note": "rgb = decoded float32 values (R, G, B) as float64; (i, j) = (column, row), row 0 = top",
        "at_0_0": pixel_record(rgb, 0, 0),
        "at_512_100": pixel_record(rgb, 512, 100),
        "at_1023_511": pixel_record(rgb, 1023, 511),
        "at_300_250": pixel_record(rgb, 300, 250),
        "max_channel_pixel": pixel_record(rgb, imax, jmax),
        "min_channel_pixel": pixel_record(rgb, imin, jmin),
        # two pixels where the exr crate's DWA decoder (1.74.3) gives other values (see notes)
        "decoder_sensitive_126_3": pixel_record(rgb, 126, 3),
        "decoder_sensitive_645_117": pixel_record(rgb, 645, 117),
    }

    channel_sums = {
        name: {
            "sum": float(np.sum(f[c])),
            "sum_of_squares": float(np.sum(f[c] * f[c])),
            "min": float(f[c].min()),
            "max": float(f[c].max()),
            "negative_count": int(np.count_nonzero(f[c] < 0)),
            "weighted_sum": float(np.sum(w * f[c])),
        }
        for c, name in enumerate("RGB")
    }
    all_half_exact = bool(all(np.array_equal(c.astype(np.float16).astype(np.float32), c) for c in rgb))

    versions = {p: importlib.metadata.version(p) for p in ("numpy", "scipy", "OpenEXR")}

    doc = {
        "generator": "python3 scripts/golden_sh2.py",
        "input": INPUT_REL,
        "versions": versions,
        "image": {
            "width": int(width),
            "height": int(height),
            "compression": str(header.get("compression")),
            "file_channel_order": [c.name for c in header["channels"]],
            "stored_type": "FLOAT",
            "all_values_exactly_representable_in_half": all_half_exact,
        },
        "convention": (
            "pixel (i = column, j = row, row 0 = top) of a W x H equirectangular map: theta = pi (j + 0.5) / H, "
            "phi = pi - 2 pi (i + 0.5) / W, d = (sin theta cos phi, sin theta sin phi, cos theta) (Blender); "
            "weight = exact pixel solid angle (2 pi / W) (cos(pi j / H) - cos(pi (j + 1) / H)); "
            "real SH of docs/BASES.md `sh` (Condon-Shortley phase, cos for m > 0, sin for m < 0), index l^2 + l + m; "
            "projection[c][k] = sum_i w_i f_c(i) Y_k(d_i); lsq[c] = argmin sum_i w_i (f_c(i) - sum_k x_k Y_k(d_i))^2; "
            "channels in the order R, G, B; all sums in float64"
        ),
        "degree": DEGREE,
        "index": [[l, m] for l, m in sh_index()],
        "channels": ["R", "G", "B"],
        "projection": projection.tolist(),
        "lsq": lsq.tolist(),
        "pixel_sum_check": {
            "weight_sum": float(np.sum(w)),
            "weight_sum_expected": 4.0 * math.pi,
            "gram_max_abs_deviation_from_identity": gram_max_offdiag_or_diag_error,
            "sh_lpmv_vs_cartesian_max_abs_diff": sh_formula_max_diff,
            "channels": channel_sums,
        },
        "pixels": pixels,
        "notes": DECODER_NOTES,
    }
    text = to_json(doc)
    with open(OUTPUT, "w") as out:
        out.write(text)
        out.write("\n")
    print(f"wrote {os.path.relpath(OUTPUT, ROOT)}")
    print("projection R:", projection[0])
    print("lsq R:       ", lsq[0])


if __name__ == "__main__":
    main()
