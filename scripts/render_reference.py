#!/usr/bin/env python3
"""Reference values of the zonal kernels of sfr_core::convolution (golden data).

What it computes
    vmf: lambda_l = I_{l+1/2}(kappa) / I_{1/2}(kappa) for kappa in 1, 10, 100, 1000 and l = 0..=30, with
         mpmath.besseli at mp.dps = 60 (the ratio is formed in high precision, so no overflow at kappa = 1000).
    clamped_cosine: lambda_l = 2 pi int_0^1 t P_l(t) dt for l = 0..=30 by mpmath.quad of mpmath.legendre at
         mp.dps = 60 (independent of the recurrence and of Ramamoorthi-Hanrahan's closed form in the Rust code).
    Values are rounded to the nearest double and written with repr (shortest round trip).
Output: tests/data/render_reference.json
Run: python3 scripts/render_reference.py   (needs mpmath; 1.3.0 was used)
"""
import json
import os

import mpmath as mp

mp.mp.dps = 60
KAPPAS = [1, 10, 100, 1000]
LMAX = 30


def vmf(kappa):
    k = mp.mpf(kappa)
    base = mp.besseli(mp.mpf(1) / 2, k)
    return [float(mp.besseli(l + mp.mpf(1) / 2, k) / base) for l in range(LMAX + 1)]


def clamped_cosine():
    out = []
    for l in range(LMAX + 1):
        v = 2 * mp.pi * mp.quad(lambda t: t * mp.legendre(l, t), [0, 1])
        out.append(float(v))
    return out


def main():
    data = {
        "source": "scripts/render_reference.py (mpmath %s, mp.dps = 60)" % mp.__version__,
        "vmf": [{"kappa": k, "eigenvalues": vmf(k)} for k in KAPPAS],
        "clamped_cosine": clamped_cosine(),
    }
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.path.join(root, "tests", "data", "render_reference.json")
    with open(path, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
