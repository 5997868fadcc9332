#!/usr/bin/env python3
"""High-precision reference values for the sfr basis families (golden data).

What it computes
    For the seven evaluable families of docs/BASES.md -- sh, hsh, hbasis, zernike, makhotkin,
    makhotkin-orthogonal, makhotkin-modified -- every function up to degree MAX_DEGREE = 12, in the
    BASES.md index order, at about 24 fixed double-precision unit directions per family. h4 and h6 are
    the first 4 and the first 4 + (2,-2), (2,2) functions of hbasis and are not written separately.
    Output: tests/data/reference_values.json (schema below).

How
    Every family is implemented from its definition in docs/BASES.md, in polar form, with mpmath at
    mp.dps = 50, independently of the Cartesian polynomials and of the recurrences the Rust code uses:
      * a direction is the exact double triple (x, y, z) (each converted with mpmath.mpf(float));
        theta = atan2(sqrt(x^2 + y^2), z) (this is acos(z) of the direction projected onto the sphere,
        and acos(z) itself for an exactly unit triple; the rounded triples differ from unit length by
        ~1e-16, and the script asserts that evaluating with theta = acos(z) instead changes no value by
        more than 1e-12; observed ~3e-15) and phi = atan2(y, x) (phi = 0 at x = y = 0);
      * P_l^a (sh, hsh, hbasis): the Ferrers function with the Condon-Shortley phase, evaluated as
        (-1)^a (1-t^2)^(a/2) d^a/dt^a P_l(t) with the explicit sum
        P_l(t) = 2^-l sum_k (-1)^k C(l,k) C(2l-2k,l) t^(l-2k) (exact rational coefficients), and
        cross-checked at every emitted point against the seed's three-term recurrence and, wherever it
        converges, against mpmath.legenp(l, a, |t|, type=2) times the exact parity (-1)^(l+a) for t < 0
        (type=2 is the Ferrers branch for -1 <= t <= 1 and includes (-1)^a: legenp(1,1,0.5) = -0.866...).
        mpmath.legenp is not used for the stored values because mpmath 1.3.0 cannot evaluate it at several
        points the data needs: at t = +-1 exactly it returns inf/nan for a > 0; at exact zeros (t = 0,
        l + a odd) it raises, and with zeroprec it returns false zeros elsewhere (P_11^11(0.979...) = 0);
        within ~1e-12 of t = +-1 it does not converge with maxprec = 1000 bits (for a >= 9 not even with
        the default limits); and for t < 0 it takes seconds per call;
      * zernike: the finite sum for R_l^a(rho), rho = sqrt(2) sin(theta/2), with mpmath factorials;
      * makhotkin, makhotkin-orthogonal, makhotkin-modified: mpmath.jacobi(l-a, a, a+1, 2z-1)
        (cross-checked against the explicit sum DLMF 18.5.8); the constants C > 0 are
        1/sqrt(Phi_m * integral_0^1 f(z)^2 dz), f the z-part of the function, Phi_m = 2 pi for m = 0 and
        pi otherwise, computed with mpmath.quad and checked against an exact Gauss-Legendre rule.
    Each value is rounded to the nearest double (mpmath's round-to-nearest conversion) and written with
    Python's repr (shortest round trip); the directions are written the same way and are the exact inputs.

Directions (24 per family; sh has its own set, the six hemispherical families share one set)
    16 random: a Gaussian 3-vector from random.Random(20261213) normalized in doubles (hemisphere: z -> |z|);
    sh: north and south pole, z = +-(1 - 2^-53) (theta ~ 1.5e-8) and z = +-(1 - 2^-40) (theta ~ 1.4e-6),
    equator (1,0,0), (0.6,0.8,0); hemisphere: pole (0,0,1), z = 1 - 2^-53 and 1 - 2^-40, horizon (1,0,0),
    (0.6,0.8,0), (cos 2.5, sin 2.5, 0), and z = 1e-9, z = 1e-4 just above it. The near-pole points have an
    exact double z and x, y rounded from sqrt(1 - z^2) (cos phi, sin phi), so acos(z) and the x, y
    components describe the same direction to ~1e-16 (a triple like (1e-9, 2e-9, 1.0) would not).

Self-checks (asserted on every run, before the file is written)
    index formulas; the seed's closed forms of sh for l <= 3 (Cartesian table of seed section 2.1) at a
    random direction; the three P_l^a evaluations agree at every point; hbasis(l, 0) = hsh(l, 0) and
    hbasis(l, +-l) = sqrt(2) sh(l, +-l); Gram matrices by Gauss-Legendre in z times a uniform phi rule
    (exact for these integrands): sh (sphere), hsh, h6, zernike and makhotkin-orthogonal are orthonormal
    up to degree 3 to 1e-40; makhotkin and makhotkin-modified have unit diagonal but are NOT orthogonal
    (largest off-diagonal printed); makhotkin is orthogonal under cos(theta) d(omega); z-only Gram up to
    degree 12 for the Makhotkin variants; hbasis Gram up to degree 3 (printed, not asserted). The
    seed's printed polar columns for sh, hsh, hbasis, zernike and makhotkin (l <= 3) are compared with
    the definitions and the disagreements printed, not asserted (the seed's tables have misprints; its
    sh Cartesian (3,-3) entry has the wrong sign, which the sh check allows for explicitly).

JSON schema
    {"generator": "python3 scripts/reference_values.py", "mpmath_version": str, "dps": 50,
     "max_degree": 12,
     "families": {NAME: {"index": [[l, m], ...],          # BASES.md order, one entry per function
                         "directions": [[x, y, z], ...],  # exact double inputs
                         "values": [[v_0, v_1, ...], ...]  # one row per direction, in index order
                        }, ...}}
    NAME in sh, hsh, hbasis, zernike, makhotkin, makhotkin-orthogonal, makhotkin-modified.

Rerun
    From the repository root: python3 scripts/reference_values.py   (needs only mpmath; about two minutes).
    The output is deterministic (random.Random(20261213), IEEE double arithmetic for the directions).
    `--check` compares the freshly computed JSON with the committed file instead of writing it.
"""

import json
import math
import random
import sys
import time
from fractions import Fraction
from pathlib import Path

import mpmath
from mpmath import mp, mpf

DPS = 50
MAX_DEGREE = 12
SEED = 20261213
GUARD_BITS = 100  # extra working precision inside the explicit polynomial sums

mp.dps = DPS
PI = mp.pi

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / "reference_values.json"

FAMILIES = ["sh", "hsh", "hbasis", "zernike", "makhotkin", "makhotkin-orthogonal", "makhotkin-modified"]
HEMI = set(FAMILIES) - {"sh"}
MAKHOTKIN = {"makhotkin", "makhotkin-orthogonal", "makhotkin-modified"}


# ----------------------------------------------------------------------------------------------------------
# Index order (BASES.md table)


def index_of(family, degree):
    if family == "zernike":
        return [(l, m) for l in range(degree + 1) for m in range(-l, l + 1, 2)]
    return [(l, m) for l in range(degree + 1) for m in range(-l, l + 1)]


def check_index_formulas():
    for fam in FAMILIES:
        idx = index_of(fam, MAX_DEGREE)
        for i, (l, m) in enumerate(idx):
            if fam == "zernike":
                assert (l - abs(m)) % 2 == 0 and i == l * (l + 1) // 2 + (l + m) // 2
            else:
                assert i == l * l + l + m
        n = len(idx)
        L = MAX_DEGREE
        assert n == ((L + 1) * (L + 2) // 2 if fam == "zernike" else (L + 1) ** 2)


# ----------------------------------------------------------------------------------------------------------
# Special functions


_legendre_cache = {}


def legendre_derivative_coeffs(l, a):
    """Exact coefficients {power: Fraction} of d^a/dt^a P_l(t), P_l(t) = 2^-l sum_k (-1)^k C(l,k) C(2l-2k,l) t^(l-2k)."""
    key = (l, a)
    if key not in _legendre_cache:
        coeffs = {}
        for k in range(l // 2 + 1):
            p = l - 2 * k
            if p < a:
                continue
            c = Fraction((-1) ** k * math.comb(l, k) * math.comb(2 * l - 2 * k, l), 2**l)
            c *= math.perm(p, a)  # d^a t^p = p!/(p-a)! t^(p-a)
            coeffs[p - a] = coeffs.get(p - a, 0) + c
        _legendre_cache[key] = sorted(coeffs.items())
    return _legendre_cache[key]


def poly_eval(coeffs, t):
    return mp.fsum(mpf(c.numerator) / c.denominator * t**p for p, c in coeffs)


def ferrers_P(l, a, t, s=None):
    """P_l^a(t), -1 <= t <= 1, with the Condon-Shortley phase; s = sqrt(1 - t^2) may be given."""
    with mp.extraprec(GUARD_BITS):
        t = mpf(t)
        if s is None:
            s = mp.sqrt((1 - t) * (1 + t))
        q = poly_eval(legendre_derivative_coeffs(l, a), t)
        v = (-1) ** a * s**a * q
    return +v


def ferrers_P_recurrence(l, a, t):
    """The seed's recurrence (section 2.1): P_m^m = (-1)^m (2m-1)!! (1-t^2)^(m/2), then upward in l."""
    with mp.extraprec(GUARD_BITS):
        t = mpf(t)
        s = mp.sqrt((1 - t) * (1 + t))
        p = mpf(1)
        for i in range(1, a + 1):
            p *= -(2 * i - 1) * s
        if l == a:
            return +p
        p1 = t * (2 * a + 1) * p
        for ll in range(a + 2, l + 1):
            p, p1 = p1, (t * (2 * ll - 1) * p1 - (ll + a - 1) * p) / (ll - a)
    return +p1


def ferrers_P_legenp(l, a, t):
    """mpmath.legenp (type 2 = Ferrers branch), or None where mpmath 1.3.0 cannot evaluate it."""
    if a > 0 and abs(t) == 1:
        return None  # legenp returns inf/nan at the endpoints
    # legenp is slow (seconds) and often does not converge for t < 0: evaluate it at |t| and use the
    # exact parity P_l^a(-t) = (-1)^(l+a) P_l^a(t)
    sign = (-1) ** (l + a) if t < 0 else 1
    try:
        return sign * mpmath.legenp(l, a, abs(t), type=2, maxprec=1000)
    except (ValueError, ZeroDivisionError, mpmath.libmp.NoConvergence):
        return None


def jacobi_explicit(n, al, be, x):
    """DLMF 18.5.8: P_n^(al,be)(x) = sum_s C(n+al, n-s) C(n+be, s) ((x-1)/2)^s ((x+1)/2)^(n-s)."""
    with mp.extraprec(GUARD_BITS):
        x = mpf(x)
        u, w = (x - 1) / 2, (x + 1) / 2
        v = mp.fsum(math.comb(n + al, n - s) * math.comb(n + be, s) * u**s * w ** (n - s) for s in range(n + 1))
    return +v


def K(l, a, four_pi):
    return mp.sqrt((2 * l + 1) * mp.factorial(l - a) / ((4 if four_pi else 2) * PI * mp.factorial(l + a)))


def azimuth(m, phi, makhotkin):
    a = abs(m)
    if m == 0:
        return mpf(1)
    if makhotkin:  # seed section 2.5: cos for m <= 0, sin for m > 0
        return mp.sin(a * phi) if m > 0 else mp.cos(a * phi)
    return mp.cos(a * phi) if m > 0 else mp.sin(a * phi)


def hbasis_s(l, a):
    return mpf(1) if l == 0 else mp.sqrt(mpf(l - a) / l)


def zernike_R(l, a, rho):
    with mp.extraprec(GUARD_BITS):
        rho = mpf(rho)
        v = mp.fsum(
            (-1) ** k
            * mp.factorial(l - k)
            / (mp.factorial(k) * mp.factorial((l + a) // 2 - k) * mp.factorial((l - a) // 2 - k))
            * rho ** (l - 2 * k)
            for k in range((l - a) // 2 + 1)
        )
    return +v


def makhotkin_J(l, a, z):
    return mpmath.jacobi(l - a, a, a + 1, 2 * z - 1)


def makhotkin_zpart(family, l, a, z):
    """z-dependent factor of the three Makhotkin families (without C and T)."""
    J = makhotkin_J(l, a, z)
    if family == "makhotkin-modified":
        return J
    w = (z * (1 - z)) ** (mpf(a) / 2) if a else mpf(1)
    if family == "makhotkin":
        return w * J
    assert family == "makhotkin-orthogonal"
    return mp.sqrt(z) * w * J


# ----------------------------------------------------------------------------------------------------------
# Gauss-Legendre rule (for the exact checks)

_gl_cache = {}


def gauss_legendre(n, lo, hi):
    """Nodes and weights of the n-point Gauss-Legendre rule on [lo, hi], to the working precision."""
    if n not in _gl_cache:
        nodes = []
        with mp.extraprec(60):
            for i in range(1, n + 1):
                x = mp.cos(PI * (i - mpf(1) / 4) / (n + mpf(1) / 2))
                for _ in range(100):
                    p0, p1 = mpf(1), x
                    for k in range(2, n + 1):
                        p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
                    dp = n * (x * p1 - p0) / (x * x - 1)
                    dx = p1 / dp
                    x -= dx
                    if abs(dx) < mpf(10) ** (-DPS - 15):
                        break
                p0, p1 = mpf(1), x
                for k in range(2, n + 1):
                    p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
                dp = n * (x * p1 - p0) / (x * x - 1)
                nodes.append((x, 2 / ((1 - x * x) * dp * dp)))
        _gl_cache[n] = nodes
    h = (mpf(hi) - lo) / 2
    c = (mpf(hi) + lo) / 2
    return [(c + h * x, h * w) for x, w in _gl_cache[n]]


# ----------------------------------------------------------------------------------------------------------
# Normalization constants of the Makhotkin families

_C_cache = {}


def makhotkin_C(family, l, a):
    key = (family, l, a)
    if key not in _C_cache:
        f2 = lambda z: makhotkin_zpart(family, l, a, z) ** 2
        with mp.extraprec(20):
            integral = mp.quad(f2, [0, 1])
        # the integrand is a polynomial of degree <= 2l + 1: a 20-point rule is exact
        gl = mp.fsum(w * f2(z) for z, w in gauss_legendre(20, 0, 1))
        assert abs(integral - gl) <= mpf(10) ** (-DPS + 5) * gl, (key, integral, gl)
        phi_factor = 2 * PI if a == 0 else PI
        _C_cache[key] = 1 / mp.sqrt(phi_factor * integral)
    return _C_cache[key]


# ----------------------------------------------------------------------------------------------------------
# The families, evaluated at (cos theta, sin theta, phi)


def evaluate(family, degree, ct, st, phi):
    """All functions of `family` up to `degree` in index order at the direction (ct, st, phi)."""
    out = []
    if family in HEMI:
        assert ct >= 0, "hemispherical family evaluated below the horizon"
    if family == "zernike":
        theta = mp.atan2(st, ct)
        rho = mp.sqrt(2) * mp.sin(theta / 2)
    for l, m in index_of(family, degree):
        a = abs(m)
        cs = mp.sqrt(2) if m != 0 else mpf(1)
        if family == "sh":
            v = cs * K(l, a, True) * azimuth(m, phi, False) * ferrers_P(l, a, ct, st)
        elif family == "hsh":
            v = cs * K(l, a, False) * azimuth(m, phi, False) * ferrers_P(l, a, 2 * ct - 1)
        elif family == "hbasis":
            s = hbasis_s(l, a)
            v = cs * K(l, a, False) * azimuth(m, phi, False) * ferrers_P(l, a, (1 + s) * ct - s)
        elif family == "zernike":
            v = mp.sqrt(cs**2 * (l + 1) / (2 * PI)) * azimuth(m, phi, False) * zernike_R(l, a, rho)
        else:
            v = makhotkin_C(family, l, a) * azimuth(m, phi, True) * makhotkin_zpart(family, l, a, ct)
        out.append(v)
    return out


def polar_of(d):
    """(cos theta, sin theta, phi) of the exact double triple d, projected onto the unit sphere."""
    x, y, z = (mpf(c) for c in d)
    rxy = mp.sqrt(x * x + y * y)
    r = mp.sqrt(x * x + y * y + z * z)
    phi = mp.atan2(y, x) if rxy else mpf(0)
    return z / r, rxy / r, phi


def polar_of_literal(d):
    """theta = acos(z) taken literally (ignores the ~1e-16 non-unit length of the triple)."""
    x, y, z = (mpf(c) for c in d)
    phi = mp.atan2(y, x) if (x or y) else mpf(0)
    assert abs(z) <= 1
    return z, mp.sqrt((1 - z) * (1 + z)), phi  # cos(acos z), sin(acos z)


def to_double(v):
    f = mpmath.libmp.to_float(mpf(v)._mpf_, rnd="n")
    assert math.isfinite(f) and (f == 0 or abs(f) >= sys.float_info.min), v  # no subnormals
    return f


# ----------------------------------------------------------------------------------------------------------
# Directions


def direction_from(ct, phi):
    """Unit direction with exact double z = ct and azimuth phi (x, y rounded from the exact values)."""
    ct = float(ct)
    s = mp.sqrt(1 - mpf(ct) ** 2)
    return [to_double(s * mp.cos(phi)), to_double(s * mp.sin(phi)), ct]


def random_direction(rng, hemi):
    while True:
        g = [rng.gauss(0.0, 1.0) for _ in range(3)]
        n = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
        if n > 1e-3:
            break
    d = [g[0] / n, g[1] / n, g[2] / n]
    if hemi and d[2] < 0:
        d[2] = -d[2]
    return d


def make_directions(rng):
    """Returns {"sphere": [...], "hemisphere": [...]} with the reason for each special direction."""
    sphere = [random_direction(rng, False) for _ in range(16)]
    hemi = [random_direction(rng, True) for _ in range(16)]
    near1 = 1.0 - 2.0**-53  # largest double below 1: theta ~ 1.49e-8
    near2 = 1.0 - 2.0**-40  # theta ~ 1.35e-6
    sphere += [
        [0.0, 0.0, 1.0],  # north pole
        [0.0, 0.0, -1.0],  # south pole
        direction_from(near1, mpf("1.1")),  # next to the north pole
        direction_from(near2, mpf("-2.3")),
        direction_from(-near1, mpf("0.4")),  # next to the south pole
        direction_from(-near2, mpf("2.9")),
        [1.0, 0.0, 0.0],  # equator
        [0.6, 0.8, 0.0],
    ]
    hemi += [
        [0.0, 0.0, 1.0],  # pole (phi = 0 there)
        direction_from(near1, mpf("1.1")),  # next to the pole
        direction_from(near2, mpf("-2.3")),
        [1.0, 0.0, 0.0],  # horizon
        [0.6, 0.8, 0.0],
        direction_from(0.0, mpf("2.5")),  # horizon, (cos 2.5, sin 2.5, 0)
        direction_from(1e-9, mpf("-0.7")),  # just above the horizon
        direction_from(1e-4, mpf("1.9")),
    ]
    for d in sphere + hemi:
        assert all(isinstance(c, float) and math.isfinite(c) for c in d)
        assert not any(c == 0 and math.copysign(1, c) < 0 for c in d), "no negative zeros"
        n2 = sum(mpf(c) ** 2 for c in d)
        assert abs(n2 - 1) < 1e-15, (d, n2)
    for d in hemi:
        assert d[2] >= 0
    return {"sphere": sphere, "hemisphere": hemi}


# ----------------------------------------------------------------------------------------------------------
# Self-checks


def close(a, b, tol):
    return abs(a - b) <= tol


def check_legenp_sign():
    v = mpmath.legenp(1, 1, mpf("0.5"), type=2)
    assert v < 0 and close(v, -mp.sqrt(3) / 2, mpf(10) ** -45), v
    assert close(ferrers_P(1, 1, mpf("0.5")), v, mpf(10) ** -45)
    assert close(ferrers_P(2, 1, mpf("0.5")), -3 * mpf("0.5") * mp.sqrt(mpf("0.75")), mpf(10) ** -45)
    return v


def check_seed_sh_closed_forms(d):
    """Seed section 2.1, Cartesian column, l <= 3 (includes the l <= 1 forms, e.g. Y_1^0 = sqrt(3/(4 pi)) z)."""
    x, y, z = (mpf(c) for c in d)
    r = mp.sqrt(x * x + y * y + z * z)
    x, y, z = x / r, y / r, z / r
    sp = mp.sqrt(PI)
    s2p = mp.sqrt(2 * PI)
    seed = {
        (0, 0): 1 / (2 * sp),
        (1, -1): -mp.sqrt(3) * y / (2 * sp),
        (1, 0): mp.sqrt(3) * z / (2 * sp),
        (1, 1): -mp.sqrt(3) * x / (2 * sp),
        (2, -2): mp.sqrt(15) * y * x / (2 * sp),
        (2, -1): -mp.sqrt(15) * y * z / (2 * sp),
        (2, 0): mp.sqrt(5) * (3 * z * z - 1) / (4 * sp),
        (2, 1): -mp.sqrt(15) * x * z / (2 * sp),
        (2, 2): mp.sqrt(15) * (x * x - y * y) / (4 * sp),
        (3, -3): -mp.sqrt(35) * y * (y * y - 3 * x * x) / (4 * s2p),
        (3, -2): 2 * mp.sqrt(210) * x * y * z / (4 * s2p),
        (3, -1): -mp.sqrt(21) * y * (5 * z * z - 1) / (4 * s2p),
        (3, 0): mp.sqrt(14) * z * (5 * z * z - 3) / (4 * s2p),
        (3, 1): -mp.sqrt(21) * x * (5 * z * z - 1) / (4 * s2p),
        (3, 2): mp.sqrt(210) * (x * x - y * y) * z / (4 * s2p),
        (3, 3): -mp.sqrt(35) * x * (x * x - 3 * y * y) / (4 * s2p),
    }
    assert close(seed[(1, 0)], mp.sqrt(3 / (4 * PI)) * z, mpf(10) ** -45)
    # misprint: the seed's Cartesian (3,-3) entry has y (y^2 - 3x^2); its polar column,
    # -sqrt(35) sin(3 phi) sin^3(theta) / (4 sqrt(2 pi)), and the definition give y (3x^2 - y^2)
    misprints = {(3, -3): -1}
    vals = evaluate("sh", 3, *polar_of(d))
    worst = 0
    for (l, m), v in zip(index_of("sh", 3), vals):
        err = abs(v - misprints.get((l, m), 1) * seed[(l, m)])
        assert err < mpf(10) ** -40, ((l, m), v, seed[(l, m)])
        worst = max(worst, err)
    return worst


def seed_table_comparison(d):
    """Compare the seed's printed tables (l <= 3; polar column unless noted) with the definitions.

    Returns a list of (family, (l, m), ratio seed/definition) for the entries that disagree.
    """
    ct, st, phi = polar_of(d)
    c = ct
    q = c - c * c  # cos - cos^2 = z (1 - z)
    s2p = mp.sqrt(2 * PI)
    sp = mp.sqrt(PI)
    cf, sf = (lambda k: mp.cos(k * phi)), (lambda k: mp.sin(k * phi))
    r2, r3 = mp.sqrt(2), mp.sqrt(3)
    u = 2 * c - 1
    h = mp.sin(mp.atan2(st, ct) / 2)  # sin(theta/2)
    cc = (mp.sqrt(mpf(2) / 3) + 1) * (1 - c)  # the seed's footnote c for hbasis (3, +-1)
    t2 = (1 + r2) * c - 1
    sth = st  # sin(theta)
    tables = {
        "sh (polar column)": {
            (0, 0): 1 / (2 * sp),
            (1, -1): -r3 * sf(1) * sth / (2 * sp),
            (1, 0): r3 * c / (2 * sp),
            (1, 1): -r3 * cf(1) * sth / (2 * sp),
            (2, -2): mp.sqrt(15) * sf(2) * sth**2 / (4 * sp),
            (2, -1): -mp.sqrt(15) * sf(1) * c * sth**2 / (2 * sp),
            (2, 0): mp.sqrt(5) * (3 * c * c - 1) / (4 * sp),
            (2, 1): -mp.sqrt(15) * cf(1) * c * sth**2 / (2 * sp),
            (2, 2): mp.sqrt(15) * cf(2) * sth**2 / (4 * sp),
            (3, -3): -mp.sqrt(35) * sf(3) * sth**3 / (4 * s2p),
            (3, -2): mp.sqrt(210) * sf(2) * c * sth**3 / (4 * s2p),
            (3, -1): -mp.sqrt(21) * sf(1) * (5 * c * c - 1) * sth / (4 * s2p),
            (3, 0): mp.sqrt(14) * c * (5 * c * c - 3) / (4 * s2p),
            (3, 1): -mp.sqrt(21) * cf(1) * (5 * c * c - 1) * sth / (4 * s2p),
            (3, 2): mp.sqrt(210) * cf(2) * c * sth**3 / (4 * s2p),
            (3, 3): -mp.sqrt(35) * cf(3) * sth**3 / (4 * s2p),
        },
        "hsh": {
            (0, 0): 1 / s2p,
            (1, -1): -r3 * sf(1) * mp.sqrt(q) / s2p,
            (1, 0): r3 * u / s2p,
            (1, 1): -r3 * cf(1) * mp.sqrt(q) / s2p,
            (2, -2): 2 * mp.sqrt(15) * sf(2) * q / s2p,
            (2, -1): -2 * mp.sqrt(15) * sf(1) * u * mp.sqrt(q) / s2p,
            (2, 0): mp.sqrt(5) * (3 * u * u - 1) / (2 * s2p),
            (2, 1): -2 * mp.sqrt(15) * cf(1) * u * mp.sqrt(q) / s2p,
            (2, 2): 2 * mp.sqrt(15) * cf(2) * q / s2p,
            (3, -3): -2 * mp.sqrt(35) * sf(3) * mp.sqrt(q**3) / sp,
            (3, -2): 4 * mp.sqrt(105) * sf(2) * u * q / s2p,
            (3, -1): -mp.sqrt(42) * sf(1) * (5 * u * u - 1) * mp.sqrt(q) / (2 * s2p),
            (3, 0): mp.sqrt(7) * (20 * c**3 - 30 * c**2 + 12 * c - 1) / s2p,
            (3, 1): -mp.sqrt(42) * cf(1) * (5 * u * u - 1) * mp.sqrt(q) / (2 * s2p),
            (3, 2): 2 * mp.sqrt(105) * cf(2) * u * q / s2p,
            (3, 3): -2 * mp.sqrt(35) * cf(3) * mp.sqrt(q**3) / sp,
        },
        "hbasis": {
            (0, 0): 1 / s2p,
            (1, -1): -r3 * sf(1) * st / s2p,
            (1, 0): r3 * u / s2p,
            (1, 1): -r3 * cf(1) * st / s2p,
            (2, -2): mp.sqrt(15) * sf(2) * st**2 / (2 * s2p),
            (2, -1): -mp.sqrt(15) * sf(1) * t2 * mp.sqrt(2 - t2 * t2) / (2 * sp),
            (2, 0): mp.sqrt(5) * (3 * u * u - 1) / (2 * s2p),
            (2, 1): -mp.sqrt(15) * cf(1) * t2 * mp.sqrt(2 - t2 * t2) / (2 * sp),
            (2, 2): mp.sqrt(15) * cf(2) * st**2 / (2 * s2p),
            (3, -3): -mp.sqrt(70) * sf(3) * mp.sqrt(st**3) / (4 * s2p),
            (3, -2): mp.sqrt(35) * sf(2) * ((1 + r3) * c - 1) * (3 - ((1 + r3) * c - 1) ** 2) / (2 * s2p),
            (3, -1): -mp.sqrt(21) * sf(1) * (5 * cc**2 - 10 * cc + 4) * mp.sqrt(1 - (1 - cc) ** 2) / (4 * sp),
            (3, 0): mp.sqrt(7) * (20 * c**3 - 30 * c**2 + 12 * c - 1) / s2p,
            (3, 1): -mp.sqrt(21) * cf(1) * (5 * cc**2 - 10 * cc + 4) * mp.sqrt(1 - (1 - cc) ** 2) / (4 * sp),
            (3, 2): mp.sqrt(35) * cf(2) * ((1 + r3) * c - 1) * (3 - ((1 + r3) * c - 1) ** 2) / (2 * s2p),
            (3, 3): -mp.sqrt(70) * cf(3) * mp.sqrt(st**3) / (4 * s2p),
        },
        "zernike": {
            (0, 0): 1 / s2p,
            (1, -1): -2 * r2 * sf(1) * h / s2p,
            (1, 1): 2 * r2 * cf(1) * h / s2p,
            (2, -2): -2 * mp.sqrt(6) * sf(2) * h**2 / s2p,
            (2, 0): r3 * (4 * h**2 - 1) / s2p,
            (2, 2): 2 * mp.sqrt(6) * cf(2) * h**2 / s2p,
            (3, -3): -8 * sf(3) * h**3 / s2p,
            (3, -1): -8 * sf(1) * (3 * h**3 - h) / s2p,
            (3, 1): 8 * cf(1) * (3 * h**3 - h) / s2p,
            (3, 3): 8 * cf(3) * h**3 / s2p,
        },
        "makhotkin": {
            (0, 0): 1 / s2p,
            (1, -1): mp.sqrt(6 * q) * cf(1) / sp,
            (1, 0): (3 * c - 2) / s2p,
            (1, 1): mp.sqrt(6 * q) * sf(1) / sp,
            (2, -2): mp.sqrt(30) * q * cf(2) / sp,
            (2, -1): mp.sqrt(q) * (10 * c - 6) * cf(1) / sp,
            (2, 0): (10 * c * c - 12 * c + 3) / s2p,
            (2, 1): mp.sqrt(q) * (10 * c - 6) * sf(1) / sp,
            (2, 2): mp.sqrt(30) * q * sf(2) / sp,
            (3, -3): mp.sqrt(140) * q**3 * cf(3) / sp,
            (3, -2): mp.sqrt(15) * q * (7 * c - 4) * cf(2) / sp,
            (3, -1): mp.sqrt(30) * q * (7 * c * c - 8 * c + 30) * cf(1) / sp,
            (3, 0): (35 * c**3 - 60 * c**2 + 30 * c - 4) / s2p,
            (3, 1): mp.sqrt(30) * q * (7 * c * c - 8 * c + 30) * sf(1) / sp,
            (3, 2): mp.sqrt(15) * q * (7 * c - 4) * sf(2) / sp,
            (3, 3): mp.sqrt(140) * q**3 * sf(3) / sp,
        },
    }
    bad = []
    for fam, table in tables.items():
        name = fam.split()[0]
        vals = dict(zip(index_of(name, 3), evaluate(name, 3, ct, st, phi)))
        for lm, sv in table.items():
            ref = vals[lm]
            if abs(sv - ref) > mpf(10) ** -40 * (1 + abs(ref)):
                bad.append((fam, lm, mp.nstr(sv / ref, 12) if ref else "inf"))
    return bad


def gram_2d(family, degree, nz, nphi):
    """Gram matrix in solid angle: nz-point Gauss-Legendre in z times nphi-point uniform phi."""
    lo = -1 if family == "sh" else 0
    rows = []
    for z, w in gauss_legendre(nz, lo, 1):
        st = mp.sqrt((1 - z) * (1 + z))
        for j in range(nphi):
            phi = 2 * PI * (j + mpf(1) / 2) / nphi
            rows.append((w * 2 * PI / nphi, evaluate(family, degree, z, st, phi)))
    n = len(rows[0][1])
    G = [[mp.fsum(wt * v[i] * v[k] for wt, v in rows) for k in range(n)] for i in range(n)]
    return G


def gram_select(family, G, keep):
    """Restrict a Gram matrix to the index positions in keep."""
    return [[G[i][k] for k in keep] for i in keep]


def gram_z(family, degree, nz, weight=None):
    """Gram matrix with the azimuth integrated exactly (functions with different m are orthogonal in phi)."""
    idx = index_of(family, degree)
    nodes = gauss_legendre(nz, 0, 1)
    cols = []
    for l, m in idx:
        a = abs(m)
        C = makhotkin_C(family, l, a)
        cols.append([C * makhotkin_zpart(family, l, a, z) for z, _ in nodes])
    n = len(idx)
    G = [[mpf(0)] * n for _ in range(n)]
    for i, (l, m) in enumerate(idx):
        for k, (l2, m2) in enumerate(idx):
            if m != m2:
                continue
            phi_factor = 2 * PI if m == 0 else PI
            G[i][k] = phi_factor * mp.fsum(
                w * (weight(z) if weight else 1) * cols[i][j] * cols[k][j] for j, (z, w) in enumerate(nodes)
            )
    return G


def max_offdiag(G, normalize=False):
    n = len(G)
    worst, at = mpf(0), None
    for i in range(n):
        for k in range(n):
            if i != k:
                v = abs(G[i][k])
                if normalize:
                    v /= mp.sqrt(G[i][i] * G[k][k])
                if v > worst:
                    worst, at = v, (i, k)
    return worst, at


def max_diag_dev(G):
    return max(abs(G[i][i] - 1) for i in range(len(G)))


def hbasis_gram_z(degree):
    """hbasis Gram (not polynomial for different l at equal m: tanh-sinh quadrature in z)."""
    idx = index_of("hbasis", degree)
    n = len(idx)
    G = [[mpf(0)] * n for _ in range(n)]
    for i, (l, m) in enumerate(idx):
        for k, (l2, m2) in enumerate(idx):
            if m != m2 or k < i:
                continue
            a = abs(m)
            s1, s2 = hbasis_s(l, a), hbasis_s(l2, a)
            f = lambda z: (
                K(l, a, False) * ferrers_P(l, a, (1 + s1) * z - s1) * K(l2, a, False) * ferrers_P(l2, a, (1 + s2) * z - s2)
            )
            with mp.workdps(30):
                val = mp.quad(f, [0, 1])
            G[i][k] = G[k][i] = 2 * PI * val  # sqrt(2)^2 * pi for m != 0, 2 pi for m = 0
    return G


# ----------------------------------------------------------------------------------------------------------
# Main


def build(report):
    t0 = time.time()
    check_index_formulas()
    v = check_legenp_sign()
    report.append(f"mpmath {mpmath.__version__}, dps {mp.dps}: legenp(1,1,0.5) = {mp.nstr(v, 20)} (Condon-Shortley phase included)")

    rng = random.Random(SEED)
    dirs = make_directions(rng)

    err = check_seed_sh_closed_forms(dirs["sphere"][0])
    report.append(f"sh vs seed closed forms (l <= 3) at {dirs['sphere'][0]}: max |diff| = {mp.nstr(err, 3)}")

    families = {}
    legenp_fail = 0
    legenp_ok = 0
    worst_P = mpf(0)
    worst_conv = 0.0
    for fam in FAMILIES:
        ds = dirs["sphere"] if fam == "sh" else dirs["hemisphere"]
        idx = index_of(fam, MAX_DEGREE)
        rows = []
        for d in ds:
            ct, st, phi = polar_of(d)
            vals = evaluate(fam, MAX_DEGREE, ct, st, phi)
            row = [to_double(v) for v in vals]
            rows.append(row)
            # convention check: theta = acos(z) literally gives the same doubles to ~1e-14
            lit = evaluate(fam, MAX_DEGREE, *polar_of_literal(d))
            for v, w in zip(vals, lit):
                worst_conv = max(worst_conv, float(abs(v - w)))
            # three independent evaluations of P_l^a agree
            if fam in ("sh", "hsh", "hbasis"):
                for l, m in idx:
                    if m < 0:
                        continue
                    a = m
                    if fam == "sh":
                        t = ct
                    elif fam == "hsh":
                        t = 2 * ct - 1
                    else:
                        s = hbasis_s(l, a)
                        t = (1 + s) * ct - s
                    p = ferrers_P(l, a, t)
                    scale = K(l, a, fam == "sh")
                    pr = ferrers_P_recurrence(l, a, t)
                    e = abs(p - pr) * scale
                    pl = ferrers_P_legenp(l, a, t)
                    if pl is None:
                        legenp_fail += 1
                    else:
                        legenp_ok += 1
                        e = max(e, abs(p - pl) * scale)
                    assert e < mpf(10) ** -40, (fam, l, a, t, p, pr, pl)
                    worst_P = max(worst_P, e)
            if fam in MAKHOTKIN:
                for l, m in idx:
                    a = abs(m)
                    J = makhotkin_J(l, a, ct)
                    assert abs(J - jacobi_explicit(l - a, a, a + 1, 2 * ct - 1)) < mpf(10) ** -40 * (1 + abs(J))
        families[fam] = {"index": [[l, m] for l, m in idx], "directions": ds, "values": rows}
        report.append(f"{fam}: {len(idx)} functions x {len(ds)} directions ({time.time() - t0:.0f} s)")
    assert worst_conv < 1e-12, worst_conv
    report.append(
        f"P_l^a: explicit sum vs seed recurrence vs mpmath.legenp agree to {mp.nstr(worst_P, 3)} (normalized); "
        f"legenp evaluated at {legenp_ok} points, could not be evaluated at {legenp_fail} (endpoints / non-convergence)"
    )
    report.append(f"theta = atan2(|xy|, z) vs theta = acos(z): max |value difference| = {worst_conv:.2e}")

    # cross-family identities at the hemisphere directions
    for d in dirs["hemisphere"]:
        p = polar_of(d)
        hb = evaluate("hbasis", MAX_DEGREE, *p)
        hs = evaluate("hsh", MAX_DEGREE, *p)
        sh = evaluate("sh", MAX_DEGREE, *p)
        for i, (l, m) in enumerate(index_of("hbasis", MAX_DEGREE)):
            if m == 0:
                assert abs(hb[i] - hs[i]) < mpf(10) ** -40
            if abs(m) == l:
                assert abs(hb[i] - mp.sqrt(2) * sh[i]) < mpf(10) ** -40
    report.append("hbasis(l,0) = hsh(l,0) and hbasis(l,+-l) = sqrt(2) sh(l,+-l): ok")

    bad = seed_table_comparison(dirs["hemisphere"][0])
    report.append("seed tables (l <= 3) disagreeing with the definitions [family (l,m) seed/definition]:")
    for fam, lm, ratio in bad:
        report.append(f"    {fam} {lm}: {ratio}")

    # Gram matrices, degree 3, GL in z x uniform phi
    tol = mpf(10) ** -40
    for fam, nz in [("sh", 12), ("hsh", 12), ("zernike", 12), ("makhotkin-orthogonal", 12)]:
        G = gram_2d(fam, 3, nz, 16)
        off, _ = max_offdiag(G)
        dd = max_diag_dev(G)
        assert off < tol and dd < tol, (fam, off, dd)
        report.append(f"{fam}: orthonormal up to degree 3, max |G - I| off-diagonal {mp.nstr(off, 3)}, diagonal {mp.nstr(dd, 3)}")
    # h6 = hbasis l <= 1, then (2,-2), (2,2)
    G = gram_2d("hbasis", 2, 12, 16)
    h6 = [0, 1, 2, 3, 4, 8]
    G6 = gram_select("hbasis", G, h6)
    off, _ = max_offdiag(G6)
    dd = max_diag_dev(G6)
    assert off < tol and dd < tol, ("h6", off, dd)
    report.append(f"h6: orthonormal, max off-diagonal {mp.nstr(off, 3)}, diagonal {mp.nstr(dd, 3)}")
    for fam in ["makhotkin", "makhotkin-modified"]:
        G = gram_2d(fam, 3, 12, 16)
        off, at = max_offdiag(G)
        dd = max_diag_dev(G)
        assert dd < tol, (fam, dd)
        assert off > mpf("0.1"), (fam, off)
        idx = index_of(fam, 3)
        report.append(
            f"{fam}: unit norm (diag dev {mp.nstr(dd, 3)}) but NOT orthogonal up to degree 3: "
            f"max |off-diagonal| = {mp.nstr(off, 12)} between {idx[at[0]]} and {idx[at[1]]}"
        )
    # degree-12 z-only Gram of the Makhotkin variants (exact: 24-point rule, integrands of degree <= 25)
    for fam in ["makhotkin", "makhotkin-orthogonal", "makhotkin-modified"]:
        G = gram_z(fam, MAX_DEGREE, 24)
        off, at = max_offdiag(G)
        dd = max_diag_dev(G)
        assert dd < tol, (fam, dd)
        idx = index_of(fam, MAX_DEGREE)
        if fam == "makhotkin-orthogonal":
            assert off < tol
        report.append(
            f"{fam}: degree-12 Gram, max |off-diagonal| = {mp.nstr(off, 12)} at {idx[at[0]]}, {idx[at[1]]}"
        )
    G = gram_z("makhotkin", MAX_DEGREE, 24, weight=lambda z: z)
    off, _ = max_offdiag(G, normalize=True)
    assert off < tol
    report.append(f"makhotkin: orthogonal under cos(theta) d(omega) up to degree 12, max normalized off-diagonal {mp.nstr(off, 3)}")
    G = hbasis_gram_z(3)
    off, at = max_offdiag(G)
    dd = max_diag_dev(G)
    idx = index_of("hbasis", 3)
    report.append(
        f"hbasis (info, tanh-sinh at 30 digits): degree-3 Gram max |off-diagonal| = {mp.nstr(off, 10)} at "
        f"{idx[at[0]]}, {idx[at[1]]}; max |diag - 1| = {mp.nstr(dd, 10)}"
    )

    doc = {
        "generator": "python3 scripts/reference_values.py",
        "mpmath_version": mpmath.__version__,
        "dps": DPS,
        "max_degree": MAX_DEGREE,
        "families": families,
    }
    report.append(f"time {time.time() - t0:.1f} s")
    return doc


def render(doc):
    """JSON text, one direction / one value row per line."""
    dump = lambda v: json.dumps(v, separators=(", ", ": "))
    lines = ["{"]
    for key in ["generator", "mpmath_version", "dps", "max_degree"]:
        lines.append(f"  {dump(key)}: {dump(doc[key])},")
    lines.append('  "families": {')
    fams = list(doc["families"].items())
    for fi, (name, fam) in enumerate(fams):
        lines.append(f"    {dump(name)}: {{")
        lines.append(f'      "index": {dump(fam["index"])},')
        for key in ["directions", "values"]:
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
            print(f"{OUT.relative_to(ROOT)} is stale: run `python3 scripts/reference_values.py` and commit")
            sys.exit(1)
        print(f"{OUT.relative_to(ROOT)} is up to date")
        return
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(f"wrote {OUT.relative_to(ROOT)} ({len(text)} bytes)")


if __name__ == "__main__":
    main()
