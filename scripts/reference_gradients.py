#!/usr/bin/env python3
"""High-precision reference values of the SURFACE GRADIENTS of the sfr basis families (golden data).

What it computes
    For the seven evaluable families of docs/BASES.md -- sh, hsh, hbasis, zernike, makhotkin,
    makhotkin-orthogonal, makhotkin-modified -- the surface gradient of every function up to degree
    MAX_DEGREE = 10 (the generated degrees), in the BASES.md index order, at a subset of the directions of
    scripts/reference_values.py (listed below), as Cartesian vectors:
        grad f = (df/dtheta) e_theta + (1 / sin theta) (df/dphi) e_phi,
        e_theta = (cos t cos p, cos t sin p, -sin t),   e_phi = (-sin p, cos p, 0),
    the gradient on the unit sphere (tangent to it; equal to the Euclidean gradient of the extension
    f(d / |d|) at |d| = 1). Output: tests/data/reference_gradients.json (schema below).

How
    The functions are those of scripts/reference_values.py, imported from it (importlib, same folder; its
    polar evaluator `evaluate(family, degree, cos theta, sin theta, phi)`, its direction construction and
    its rounding `to_double` are reused, nothing is copied), at mp.dps = 50:
      * route 1 (stored): df/dtheta at fixed phi and df/dphi at fixed theta by mpmath.diff on that polar
        evaluator (mpmath's default method: a central difference with step 2^-(prec+10), evaluated at
        (prec+20)*2 bits; the evaluations are cached, so each partial costs two evaluations of all
        functions), assembled with e_theta, e_phi and 1/sin theta as above; (cos theta, sin theta, phi)
        of a direction are those of reference_values.polar_of (the exact double triple projected onto
        the unit sphere) at 40 more digits than the differentiation. The differentiation runs at 110
        digits, not 50: next to the pole some components are tiny but not zero (sh (10, 10) has
        gz ~ -1.8e-80 at theta = 1.5e-8; the gradient of a degree-a azimuthal factor vanishes like
        theta^(a-1)), and at 50 digits these would carry only a few correct digits. Route 1 is repeated at
        140 digits and gives the same doubles (asserted). The values themselves, and the "dps" recorded in
        the JSON, are reference_values.py's 50 digits;
      * route 2 (cross-check, asserted): no polar frame at all. u = d/|d| at high precision, two orthonormal
        tangent vectors t1 = (a x u)/|a x u| with the fixed axis a = (1, 2, 3)/sqrt(14) and t2 = u x t1,
        the directional derivatives D_t f = d/ds f(cos(s) u + sin(s) t) at s = 0 by a central difference
        with step 1e-35 at 120 digits (the curve stays on the sphere; each point goes through polar_of and
        the same evaluator), and grad f = (D_t1 f) t1 + (D_t2 f) t2. Every component of route 1 and
        route 2 agree to within 1e-20 max(1, |grad f|) (asserted; observed ~1e-53, printed). This bound is
        absolute at the scale of the gradient; the relative accuracy of the tiny components next to the
        pole is what the repetition of route 1 at 140 digits shows.
    Each component is rounded to the nearest double (mpmath's round-to-nearest conversion) and written with
    Python's repr (shortest round trip); components below 1e-90 max(1, |grad f|) (rounding noise of an exact
    zero, e.g. df/dtheta of an equatorially symmetric function on the equator; the smallest nonzero true
    component is ~1e-81) are written as 0.0.

Directions (the exact double triples of reference_values.py, random.Random(20261213); 15 for sh, 12 per
hemispherical family)
    sh: the first 10 random sphere directions; next to the north and south poles, z = +-(1 - 2^-53)
    (theta ~ 1.5e-8) and z = +-(1 - 2^-40) (theta ~ 1.4e-6); the equator point (0.6, 0.8, 0). The exact
    poles are left out (phi is undefined there and the polar formula is 0/0; the gradient itself exists).
    hemisphere (hsh, hbasis, zernike and the three Makhotkin families): the first 10 random hemisphere
    directions (z from 0.019 to 0.94) and the two next to the pole, z = 1 - 2^-53 and 1 - 2^-40. Left out:
    the exact pole (0/0 as for sh; makhotkin-modified is discontinuous there for m != 0 and its gradient
    grows like 1/sin theta next to it: up to 5.4e8 at theta = 1.5e-8, which the data includes), the horizon and
    z = 1e-9, 1e-4 (z > 1e-3 is kept: the factors sqrt(z), z^(a/2) of hsh (2z - 1 -> 1 - t^2 = 4z(1-z)),
    makhotkin and makhotkin-orthogonal have unbounded derivatives at z = 0).

Self-checks (asserted on every run, before the file is written)
    the directions are those of tests/data/reference_values.json and the values at dps 50 round to
    the doubles stored there (when that file exists); route 1 and route 2 agree as above; route 1 at 110 and
    at 140 digits rounds to the same doubles; every gradient
    is tangent (|grad f . u| < 1e-40 max(1, |grad f|) for both routes); the SH identity
    sum_m |grad Y_l^m|^2 = l(l+1)(2l+1)/(4 pi) (the gradient form of the addition theorem) to 1e-40
    relative at every sh direction and l <= 10; and at the hemisphere directions the cross-family
    identities grad hbasis(l,0) = grad hsh(l,0), grad hbasis(l,+-l) = sqrt(2) grad sh(l,+-l) to 1e-40.

JSON schema
    {"generator": "python3 scripts/reference_gradients.py", "mpmath_version": str, "dps": 50,
     "max_degree": 10,
     "families": {NAME: {"index": [[l, m], ...],            # BASES.md order, one entry per function
                         "directions": [[x, y, z], ...],    # exact double inputs
                         "gradients": [[[gx, gy, gz], ...], ...]  # one row per direction, in index order
                        }, ...}}
    NAME in sh, hsh, hbasis, zernike, makhotkin, makhotkin-orthogonal, makhotkin-modified. The library's
    functions of a degree-L basis are the first len() entries of "index".

Rerun
    From the repository root: python3 scripts/reference_gradients.py   (needs only mpmath and
    scripts/reference_values.py; about 35 s).
    Deterministic. `--check` compares the freshly computed JSON with the committed file instead of writing it.
"""

import importlib.util
import json
import random
import sys
import time
from pathlib import Path

import mpmath
from mpmath import mp, mpf

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("reference_values", HERE / "reference_values.py")
rv = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rv)  # sets mp.dps = 50; its main() is not run

DPS = rv.DPS
MAX_DEGREE = 10
N_RANDOM = 10
FAMILIES = rv.FAMILIES
HEMI = rv.HEMI
ROOT = rv.ROOT
OUT = ROOT / "tests" / "data" / "reference_gradients.json"
VALUES_JSON = rv.OUT

CROSS_TOL = mpf(10) ** -20  # route 1 vs route 2, relative to max(1, |g|) (the brief's bound)
EXACT_TOL = mpf(10) ** -40  # identities at 50 digits
ZERO_FLUSH = mpf(10) ** -90  # route-1 noise of an exact zero is ~1e-110
DIFF_DPS = 110  # route 1: every component, even ~1e-70 next to the pole, to ~40 significant digits
DIFF_DPS_CHECK = 140  # route 1 repeated: the same doubles (correct rounding has converged)
ROUTE2_DPS = 120
ROUTE2_STEP = mpf(10) ** -35

mp.dps = DPS


# ----------------------------------------------------------------------------------------------------------
# Directions: a subset of reference_values.make_directions


def select_directions():
    dirs = rv.make_directions(random.Random(rv.SEED))
    sphere, hemi = dirs["sphere"], dirs["hemisphere"]
    # positions in reference_values.make_directions: 0..15 random, then the special points
    sh = sphere[:N_RANDOM] + [sphere[18], sphere[19], sphere[20], sphere[21], sphere[23]]
    hs = hemi[:N_RANDOM] + [hemi[17], hemi[18]]
    near = [1.0 - 2.0**-53, 1.0 - 2.0**-40]
    assert [abs(d[2]) for d in sh[N_RANDOM : N_RANDOM + 4]] == [near[0], near[1], near[0], near[1]]
    assert sh[-1] == [0.6, 0.8, 0.0]
    assert [d[2] for d in hs[N_RANDOM:]] == near
    for d in hs:
        assert d[2] > 1e-3, d
    for d in sh + hs:
        assert d[0] != 0 or d[1] != 0, "exact pole"
    return sh, hs


# ----------------------------------------------------------------------------------------------------------
# Route 1: mpmath.diff on the polar evaluator


def polar_gradients(family, degree, d, dps):
    """Cartesian surface gradients (mpf triples, dps digits) of all functions at the double triple d, by mpmath.diff.

    The partials are taken at dps digits (mpmath.diff then evaluates at about 2 dps + 12 digits) with
    (cos theta, sin theta, phi) from polar_of at dps + 40 digits: next to the pole the evaluator forms
    1 - cos theta (sqrt(1 - t^2) of hsh and hbasis, z(1 - z) of the Makhotkin families), which loses 16 digits at
    z = 1 - 2^-53, and df/dphi evaluated there, divided by the exact sin theta, would carry that error.
    """
    with mp.workdps(dps + 40):
        ct, st, phi = rv.polar_of(d)
        theta = mp.atan2(st, ct)
    n = len(rv.index_of(family, degree))
    cache = {}

    def along_theta(t):
        key = ("theta", t._mpf_, mp.prec)
        if key not in cache:
            cache[key] = rv.evaluate(family, degree, mp.cos(t), mp.sin(t), phi)
        return cache[key]

    def along_phi(p):
        key = ("phi", p._mpf_, mp.prec)
        if key not in cache:
            cache[key] = rv.evaluate(family, degree, ct, st, p)
        return cache[key]

    with mp.workdps(dps):
        f_theta = [mp.diff(lambda t, k=k: along_theta(t)[k], theta) for k in range(n)]
        f_phi = [mp.diff(lambda p, k=k: along_phi(p)[k], phi) for k in range(n)]
        cp, sp = mp.cos(phi), mp.sin(phi)
        e_theta = (ct * cp, ct * sp, -st)
        e_phi = (-sp, cp, mpf(0))
        grads = []
        for k in range(n):
            a, b = f_theta[k], f_phi[k] / st
            grads.append(tuple(a * et + b * ep for et, ep in zip(e_theta, e_phi)))
    return grads


# ----------------------------------------------------------------------------------------------------------
# Route 2: directional derivatives along great circles, Cartesian, no polar frame


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def unit(v):
    n = mp.sqrt(mp.fsum(c * c for c in v))
    return tuple(c / n for c in v)


def tangent_gradients(family, degree, d):
    with mp.workdps(ROUTE2_DPS):
        u = unit(tuple(mpf(c) for c in d))
        axis = unit((mpf(1), mpf(2), mpf(3)))
        t1 = unit(cross(axis, u))
        t2 = cross(u, t1)
        h = ROUTE2_STEP
        derivs = []
        for t in (t1, t2):
            ch, sh = mp.cos(h), mp.sin(h)
            fp = rv.evaluate(family, degree, *rv.polar_of([ch * uc + sh * tc for uc, tc in zip(u, t)]))
            fm = rv.evaluate(family, degree, *rv.polar_of([ch * uc - sh * tc for uc, tc in zip(u, t)]))
            derivs.append([(a - b) / (2 * h) for a, b in zip(fp, fm)])
        grads = [tuple(+(d1 * c1 + d2 * c2) for c1, c2 in zip(t1, t2)) for d1, d2 in zip(*derivs)]
    return grads, u


def norm(g):
    return mp.sqrt(mp.fsum(c * c for c in g))


def to_double_flushed(c, scale, flushed):
    """Nearest double of c (at c's own precision: no intermediate rounding to 50 digits), or 0.0 for noise."""
    if abs(c) < ZERO_FLUSH * scale:
        if c != 0:
            flushed[0] += 1
        return 0.0
    with mp.workprec(1000):  # holds c exactly
        return rv.to_double(c)


# ----------------------------------------------------------------------------------------------------------
# Main


def load_values_reference():
    if not VALUES_JSON.exists():
        return None
    return json.loads(VALUES_JSON.read_text())["families"]


def build(report):
    t0 = time.time()
    sh_dirs, hemi_dirs = select_directions()
    golden_values = load_values_reference()
    if golden_values is None:
        report.append(f"{VALUES_JSON.relative_to(ROOT)} not found: value cross-check skipped")

    families = {}
    worst_cross = mpf(0)
    worst_tangent = mpf(0)
    worst_identity = mpf(0)
    flushed = [0]
    high = {}  # (family, direction index) -> route-1 gradients (mpf), for the identities
    for fam in FAMILIES:
        ds = sh_dirs if fam == "sh" else hemi_dirs
        idx = rv.index_of(fam, MAX_DEGREE)
        rows = []
        if golden_values is not None:
            gv = golden_values[fam]
            positions = [gv["directions"].index(d) for d in ds]  # raises if a direction is not there
        for j, d in enumerate(ds):
            values = rv.evaluate(fam, MAX_DEGREE, *rv.polar_of(d))  # as reference_values.py
            g1 = polar_gradients(fam, MAX_DEGREE, d, DIFF_DPS)
            g1_more = polar_gradients(fam, MAX_DEGREE, d, DIFF_DPS_CHECK)
            g2, u = tangent_gradients(fam, MAX_DEGREE, d)
            high[(fam, j)] = g1
            if golden_values is not None:
                stored = gv["values"][positions[j]][: len(idx)]
                assert [rv.to_double(v) for v in values] == stored, (fam, d)
            row = []
            for k, (a, b) in enumerate(zip(g1, g2)):
                scale = max(mpf(1), norm(a))
                e = max(abs(x - y) for x, y in zip(a, b)) / scale
                assert e < CROSS_TOL, (fam, idx[k], d, a, b)
                worst_cross = max(worst_cross, e)
                for g in (a, b):
                    tang = abs(mp.fsum(c * uc for c, uc in zip(g, u))) / scale
                    assert tang < EXACT_TOL, (fam, idx[k], d, tang)
                    worst_tangent = max(worst_tangent, tang)
                row.append([to_double_flushed(c, scale, flushed) for c in a])
                again = [to_double_flushed(c, scale, [0]) for c in g1_more[k]]
                assert row[-1] == again, (fam, idx[k], d, row[-1], again)
            rows.append(row)
            if fam == "sh":
                for l in range(MAX_DEGREE + 1):
                    s = mp.fsum(norm(g1[l * l + l + m]) ** 2 for m in range(-l, l + 1))
                    want = mpf(l * (l + 1) * (2 * l + 1)) / (4 * mp.pi)
                    e = abs(s - want) / max(1, want)
                    assert e < EXACT_TOL, ("sh identity", l, d, s, want)
                    worst_identity = max(worst_identity, e)
        families[fam] = {"index": [[l, m] for l, m in idx], "directions": ds, "gradients": rows}
        report.append(f"{fam}: {len(idx)} functions x {len(ds)} directions ({time.time() - t0:.0f} s)")
    report.append(
        f"route 1 (mpmath.diff, polar) vs route 2 (great-circle differences, Cartesian): "
        f"max |difference| / max(1, |g|) = {mp.nstr(worst_cross, 3)} (bound {mp.nstr(CROSS_TOL, 3)})"
    )
    report.append(f"tangency: max |g . u| / max(1, |g|) = {mp.nstr(worst_tangent, 3)}")
    report.append(
        f"sh: sum_m |grad Y_l^m|^2 = l(l+1)(2l+1)/(4 pi) for l <= {MAX_DEGREE} at every direction, "
        f"max relative error {mp.nstr(worst_identity, 3)}"
    )

    # cross-family identities at the hemisphere directions (sh gradients computed there for the purpose)
    worst_x = mpf(0)
    for j, d in enumerate(hemi_dirs):
        gsh = polar_gradients("sh", MAX_DEGREE, d, DIFF_DPS)
        ghb, ghs = high[("hbasis", j)], high[("hsh", j)]
        for i, (l, m) in enumerate(rv.index_of("hbasis", MAX_DEGREE)):
            pairs = []
            if m == 0:
                pairs.append((ghb[i], ghs[i]))
            if abs(m) == l:
                pairs.append((ghb[i], tuple(mp.sqrt(2) * c for c in gsh[i])))
            for a, b in pairs:
                e = max(abs(x - y) for x, y in zip(a, b)) / max(1, norm(a))
                assert e < EXACT_TOL, ("hbasis identity", l, m, d, mp.nstr(e, 5), a, b)
                worst_x = max(worst_x, e)
    report.append(
        f"grad hbasis(l,0) = grad hsh(l,0), grad hbasis(l,+-l) = sqrt(2) grad sh(l,+-l): max error {mp.nstr(worst_x, 3)}"
    )
    if golden_values is not None:
        report.append(f"directions and values agree with {VALUES_JSON.relative_to(ROOT)}")
    report.append(f"components flushed to 0.0 (below 1e-90 max(1, |g|)): {flushed[0]}")
    largest = max(
        max(abs(c) for row in f["gradients"] for g in row for c in g) for f in families.values()
    )
    report.append(f"largest |component| {largest:.3e}")

    doc = {
        "generator": "python3 scripts/reference_gradients.py",
        "mpmath_version": mpmath.__version__,
        "dps": DPS,
        "max_degree": MAX_DEGREE,
        "families": families,
    }
    report.append(f"time {time.time() - t0:.1f} s")
    return doc


def render(doc):
    """JSON text, one direction / one gradient row per line."""
    dump = lambda v: json.dumps(v, separators=(", ", ": "))
    lines = ["{"]
    for key in ["generator", "mpmath_version", "dps", "max_degree"]:
        lines.append(f"  {dump(key)}: {dump(doc[key])},")
    lines.append('  "families": {')
    fams = list(doc["families"].items())
    for fi, (name, fam) in enumerate(fams):
        lines.append(f"    {dump(name)}: {{")
        lines.append(f'      "index": {dump(fam["index"])},')
        for key in ["directions", "gradients"]:
            lines.append(f'      "{key}": [')
            rows = fam[key]
            for ri, row in enumerate(rows):
                lines.append("        " + dump(row) + ("," if ri + 1 < len(rows) else ""))
            lines.append("      ]" + ("," if key == "directions" else ""))
        lines.append("    }" + ("," if fi + 1 < len(fams) else ""))
    lines.append("  }")
    lines.append("}")
    text = "\n".join(lines) + "\n"
    assert json.loads(text) == doc
    return text


def main():
    check = "--check" in sys.argv[1:]
    report = []
    doc = build(report)
    text = render(doc)
    for line in report:
        print(line)
    if check:
        old = OUT.read_text() if OUT.exists() else ""
        if old != text:
            print(f"{OUT.relative_to(ROOT)} is stale: run `python3 scripts/reference_gradients.py` and commit")
            sys.exit(1)
        print(f"{OUT.relative_to(ROOT)} is up to date")
        return
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(f"wrote {OUT.relative_to(ROOT)} ({len(text)} bytes)")


if __name__ == "__main__":
    main()
