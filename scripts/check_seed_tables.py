#!/usr/bin/env python3
"""Check the seed's basis-polynomial tables against the definitions in docs/BASES.md.

Run from the repository root:

    python3 scripts/check_seed_tables.py                 # print the disagreements
    python3 scripts/check_seed_tables.py --errata ERRATA.md   # also compare with ERRATA.md (exit 1 on mismatch)
    python3 scripts/check_seed_tables.py --seed ../shared/seed/000_65b54ad5555a4e44.txt
                                                          # also re-derive every entry from the seed's LaTeX

It reads tests/data/seed_tables.txt (the seed's tables transcribed verbatim, typos included), evaluates every
entry and the definition of its family (implemented here from docs/BASES.md with mpmath, independently of the
Rust code) at 50 random directions (upper hemisphere z > 0 for the hemispherical families, the whole sphere for
sh) and flags an entry when the max abs difference exceeds 1e-9 (a non-real value, e.g. the square root of a
negative number, counts as a disagreement). For each flagged entry it prints evidence: the ratio table/definition
when it is constant, whether the other column of the same row agrees with the definition, and the squared norm
of the table's function on its domain. It also checks the corrected closed forms listed in CORRECTIONS (the
"definition gives" column of ERRATA.md) against the definition.

With --seed it converts each table row of the seed's LaTeX mechanically to sympy and checks that the data file
says the same thing (a check of the transcription, independent of the hand transcription).

Requires mpmath (and sympy for --seed): `pip install mpmath sympy`.
"""

from __future__ import annotations

import argparse
import math
import random
import re
import sys
from pathlib import Path

import mpmath as mp

mp.mp.dps = 30

DATA = Path("tests/data/seed_tables.txt")
DEFAULT_SEED = Path("../shared/seed/000_65b54ad5555a4e44.txt")
TOL = 1e-9
N_DIRS = 50
HEMI = {"hsh", "hbasis", "zernike", "makhotkin"}
FAMILIES = ["sh", "hsh", "hbasis", "zernike", "makhotkin"]

# --------------------------------------------------------------------------------------------------------------
# Data file
# --------------------------------------------------------------------------------------------------------------


def load_table(path: Path = DATA):
    entries = []
    for lineno, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        parts = [p.strip() for p in line.split("|")]
        if len(parts) != 5:
            raise SystemExit(f"{path}:{lineno}: expected 5 '|'-separated fields, got {len(parts)}: {raw!r}")
        fam, l, m, col, expr = parts
        entries.append(dict(family=fam, l=int(l), m=int(m), column=col, expr=expr, line=lineno))
    return entries


def _sqrt(v):
    v = mp.mpf(v) if not isinstance(v, mp.mpf) else v
    return mp.sqrt(v) if v >= 0 else mp.nan


ENV = {"sqrt": _sqrt, "sin": mp.sin, "cos": mp.cos, "pi": mp.pi, "__builtins__": {}}
_ALLOWED = re.compile(r"^[0-9a-z_+\-*/^(). ]*$")


def compile_expr(text: str):
    """The data file's syntax is Python's once ^ becomes **; integer literals become mpf so / is exact enough."""
    if not _ALLOWED.match(text):
        raise ValueError(f"unexpected character in {text!r}")
    py = text.replace("^", "**")
    py = re.sub(r"(?<![a-z_.0-9])(\d+(?:\.\d+)?)", r"mp.mpf('\1')", py)
    return compile(py, "<expr>", "eval")


def eval_expr(code, x, y, z, theta, phi):
    env = dict(ENV, mp=mp, x=x, y=y, z=z, theta=theta, phi=phi)
    try:
        v = eval(code, env)  # noqa: S307 - the text was checked against _ALLOWED
    except (ValueError, ZeroDivisionError):
        return mp.nan
    if isinstance(v, mp.mpc):
        return mp.nan
    return mp.mpf(v)


# --------------------------------------------------------------------------------------------------------------
# Definitions (docs/BASES.md)
# --------------------------------------------------------------------------------------------------------------


def legendre(l: int, m: int, t):
    """P_l^m(t) with the Condon-Shortley phase, by the seed's recurrence (checked against mpmath.legenp)."""
    pmm = (-1) ** m * mp.fprod(range(1, 2 * m, 2)) * (1 - t * t) ** (mp.mpf(m) / 2)
    if l == m:
        return pmm
    pm1 = t * (2 * m + 1) * pmm
    if l == m + 1:
        return pm1
    for ll in range(m + 2, l + 1):
        pmm, pm1 = pm1, (t * (2 * ll - 1) * pm1 - (ll + m - 1) * pmm) / (ll - m)
    return pm1


def azimuth(m: int, phi, makhotkin: bool = False):
    a = abs(m)
    if m == 0:
        return mp.mpf(1)
    if makhotkin:
        return mp.cos(a * phi) if m < 0 else mp.sin(a * phi)
    return mp.cos(a * phi) if m > 0 else mp.sin(a * phi)


def k_norm(l: int, a: int, four_pi: bool):
    return mp.sqrt((2 * l + 1) * mp.factorial(l - a) / ((4 if four_pi else 2) * mp.pi * mp.factorial(l + a)))


def zernike_radial(l: int, a: int, rho):
    total = mp.mpf(0)
    for k in range((l - a) // 2 + 1):
        total += (
            (-1) ** k
            * mp.factorial(l - k)
            / (mp.factorial(k) * mp.factorial((l + a) // 2 - k) * mp.factorial((l - a) // 2 - k))
            * rho ** (l - 2 * k)
        )
    return total


_MAK_C: dict[tuple[int, int], mp.mpf] = {}


def makhotkin_c(l: int, a: int):
    """C > 0 with int_{z>=0} M^2 domega = 1: pi (or 2 pi for a = 0) * int_0^1 (z(1-z))^a J^2 dz = 1/C^2."""
    if (l, a) not in _MAK_C:
        radial = mp.quad(lambda z: (z * (1 - z)) ** a * mp.jacobi(l - a, a, a + 1, 2 * z - 1) ** 2, [0, 1])
        _MAK_C[(l, a)] = 1 / mp.sqrt((2 if a == 0 else 1) * mp.pi * radial)
    return _MAK_C[(l, a)]


def definition(family: str, l: int, m: int, theta, phi):
    a = abs(m)
    z = mp.cos(theta)
    sq = mp.sqrt(2) if m != 0 else mp.mpf(1)
    if family == "sh":
        return sq * k_norm(l, a, True) * azimuth(m, phi) * legendre(l, a, z)
    if family == "hsh":
        return sq * k_norm(l, a, False) * azimuth(m, phi) * legendre(l, a, 2 * z - 1)
    if family == "hbasis":
        s = mp.sqrt(mp.mpf(l - a) / l) if l > 0 else mp.mpf(1)
        return sq * k_norm(l, a, False) * azimuth(m, phi) * legendre(l, a, (1 + s) * z - s)
    if family == "zernike":
        c = mp.sqrt((2 if m != 0 else 1) * (l + 1) / (2 * mp.pi))
        return c * azimuth(m, phi) * zernike_radial(l, a, mp.sqrt(1 - z))
    if family == "makhotkin":
        j = mp.jacobi(l - a, a, a + 1, 2 * z - 1)
        return makhotkin_c(l, a) * azimuth(m, phi, True) * (z * (1 - z)) ** (mp.mpf(a) / 2) * j
    raise ValueError(family)


# --------------------------------------------------------------------------------------------------------------
# Corrected closed forms ("definition gives" in ERRATA.md), verified against the definition by this script
# --------------------------------------------------------------------------------------------------------------

CORRECTIONS = {
    ("sh", 2, -1, "polar"): "-sqrt(15)*sin(phi)*cos(theta)*sin(theta)/(2*sqrt(pi))",
    ("sh", 2, 1, "polar"): "-sqrt(15)*cos(phi)*cos(theta)*sin(theta)/(2*sqrt(pi))",
    ("sh", 3, -3, "cartesian"): "-sqrt(35)*y*(3*x^2-y^2)/(4*sqrt(2*pi))",
    ("sh", 3, -2, "polar"): "sqrt(210)*sin(2*phi)*cos(theta)*sin(theta)^2/(4*sqrt(2*pi))",
    ("sh", 3, 2, "polar"): "sqrt(210)*cos(2*phi)*cos(theta)*sin(theta)^2/(4*sqrt(2*pi))",
    ("hsh", 1, -1, "polar"): "-sqrt(12)*sin(phi)*sqrt(cos(theta)-cos(theta)^2)/sqrt(2*pi)",
    ("hsh", 1, 1, "polar"): "-sqrt(12)*cos(phi)*sqrt(cos(theta)-cos(theta)^2)/sqrt(2*pi)",
    ("hsh", 3, -2, "polar"): "2*sqrt(105)*sin(2*phi)*(2*cos(theta)-1)*(cos(theta)-cos(theta)^2)/sqrt(2*pi)",
    ("hbasis", 2, -1, "polar"):
        "-sqrt(15)*sin(phi)*((1+sqrt(2))*cos(theta)-1)*sqrt(2-((1+sqrt(2))*cos(theta)-1)^2)/(2*sqrt(2*pi))",
    ("hbasis", 2, 1, "polar"):
        "-sqrt(15)*cos(phi)*((1+sqrt(2))*cos(theta)-1)*sqrt(2-((1+sqrt(2))*cos(theta)-1)^2)/(2*sqrt(2*pi))",
    ("hbasis", 3, -3, "polar"): "-sqrt(70)*sin(3*phi)*sin(theta)^3/(4*sqrt(2*pi))",
    ("hbasis", 3, -2, "cartesian"): "sqrt(35)*x*y*((6*sqrt(3)+10)*z^2-2*z-2)/(3*sqrt(2*pi)*(z+1))",
    ("hbasis", 3, -2, "polar"):
        "sqrt(35)*sin(2*phi)*((1+sqrt(3))*cos(theta)-1)*(3-((1+sqrt(3))*cos(theta)-1)^2)/(6*sqrt(2*pi))",
    ("hbasis", 3, 2, "cartesian"): "sqrt(35)*(x^2-y^2)*((6*sqrt(3)+10)*z^2-2*z-2)/(6*sqrt(2*pi)*(z+1))",
    ("hbasis", 3, 2, "polar"):
        "sqrt(35)*cos(2*phi)*((1+sqrt(3))*cos(theta)-1)*(3-((1+sqrt(3))*cos(theta)-1)^2)/(6*sqrt(2*pi))",
    ("hbasis", 3, 3, "polar"): "-sqrt(70)*cos(3*phi)*sin(theta)^3/(4*sqrt(2*pi))",
    ("zernike", 1, -1, "cartesian"): "2*y/(sqrt(2*pi)*sqrt(z+1))",
    ("zernike", 1, -1, "polar"): "2*sqrt(2)*sin(phi)*sin(theta/2)/sqrt(2*pi)",
    ("zernike", 2, -2, "cartesian"): "2*sqrt(6)*x*y/(sqrt(2*pi)*(z+1))",
    ("zernike", 2, -2, "polar"): "2*sqrt(6)*sin(2*phi)*sin(theta/2)^2/sqrt(2*pi)",
    ("zernike", 3, -3, "cartesian"): "sqrt(8)*y*(3*x^2-y^2)/(sqrt(2*pi)*sqrt((z+1)^3))",
    ("zernike", 3, -3, "polar"): "8*sin(3*phi)*sin(theta/2)^3/sqrt(2*pi)",
    ("zernike", 3, -1, "cartesian"): "sqrt(8)*y*(1-3*z)/(sqrt(2*pi)*sqrt(z+1))",
    ("zernike", 3, -1, "polar"): "8*sin(phi)*(3*sin(theta/2)^3-sin(theta/2))/sqrt(2*pi)",
    ("zernike", 3, 1, "cartesian"): "sqrt(8)*x*(1-3*z)/(sqrt(2*pi)*sqrt(z+1))",
    ("zernike", 3, 3, "cartesian"): "sqrt(8)*x*(x^2-3*y^2)/(sqrt(2*pi)*sqrt((z+1)^3))",
    ("zernike", 4, -4, "cartesian"): "4*sqrt(10)*x*y*(x^2-y^2)/(sqrt(2*pi)*(z+1)^2)",
    ("zernike", 4, -4, "polar"): "4*sqrt(10)*sin(4*phi)*sin(theta/2)^4/sqrt(2*pi)",
    ("zernike", 4, -2, "cartesian"): "sqrt(10)*x*y*(2-8*z)/(sqrt(2*pi)*(z+1))",
    ("zernike", 4, -2, "polar"): "sqrt(10)*sin(2*phi)*(16*sin(theta/2)^4-6*sin(theta/2)^2)/sqrt(2*pi)",
    ("zernike", 4, 0, "cartesian"): "sqrt(5)*(6*z^2-6*z+1)/sqrt(2*pi)",
    ("makhotkin", 2, -2, "cartesian"): "sqrt(30)*z*(x^2-y^2)/(sqrt(pi)*(z+1))",
    ("makhotkin", 2, 2, "cartesian"): "2*sqrt(30)*x*y*z/(sqrt(pi)*(z+1))",
    ("makhotkin", 3, -3, "polar"): "sqrt(140)*sqrt((cos(theta)-cos(theta)^2)^3)*cos(3*phi)/sqrt(pi)",
    ("makhotkin", 3, -1, "cartesian"): "sqrt(30*z)*(7*z^2-8*z+2)*x/(sqrt(pi)*sqrt(z+1))",
    ("makhotkin", 3, -1, "polar"):
        "sqrt(30)*sqrt(cos(theta)-cos(theta)^2)*(7*cos(theta)^2-8*cos(theta)+2)*cos(phi)/sqrt(pi)",
    ("makhotkin", 3, 1, "cartesian"): "sqrt(30*z)*(7*z^2-8*z+2)*y/(sqrt(pi)*sqrt(z+1))",
    ("makhotkin", 3, 1, "polar"):
        "sqrt(30)*sqrt(cos(theta)-cos(theta)^2)*(7*cos(theta)^2-8*cos(theta)+2)*sin(phi)/sqrt(pi)",
    ("makhotkin", 3, 3, "polar"): "sqrt(140)*sqrt((cos(theta)-cos(theta)^2)^3)*sin(3*phi)/sqrt(pi)",
}


# --------------------------------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------------------------------


def directions(family: str, n: int = N_DIRS, seed: int = 20240613):
    rng = random.Random(seed + FAMILIES.index(family))
    out = []
    for _ in range(n):
        z = rng.uniform(0.001, 0.999) if family in HEMI else rng.uniform(-0.999, 0.999)
        phi = rng.uniform(0, 2 * math.pi)
        theta = mp.acos(z)
        s = mp.sin(theta)
        out.append((s * mp.cos(phi), s * mp.sin(phi), mp.mpf(z), theta, mp.mpf(phi)))
    return out


def entry_values(code, family):
    return [eval_expr(code, *d) for d in directions(family)]


def def_values(family, l, m):
    return [definition(family, l, m, d[3], d[4]) for d in directions(family)]


def max_diff(vals, ref):
    worst = mp.mpf(0)
    for v, r in zip(vals, ref):
        if mp.isnan(v):
            return mp.inf
        worst = max(worst, abs(v - r))
    return worst


def describe_ratio(vals, ref):
    """If table/definition is a constant, name it (e.g. -1, 2, 1/sqrt(2)); else None."""
    ratios = [v / r for v, r in zip(vals, ref) if abs(r) > 1e-6 and not mp.isnan(v)]
    if len(ratios) < len(ref) // 2:
        return None
    k = ratios[0]
    if any(abs(r - k) > 1e-9 * max(1, abs(k)) for r in ratios):
        return None
    ident = mp.identify(k, ["sqrt(2)", "sqrt(3)", "sqrt(5)", "sqrt(7)"], tol=1e-20)
    return ident or mp.nstr(k, 12)


def hemisphere_norm2(code, family, column, n=96):
    """int f^2 domega over the family's domain by a Gauss-Legendre product rule in (z, phi)."""
    zs, wz = gauss_legendre(n)
    lo, hi = (0.0, 1.0) if family in HEMI else (-1.0, 1.0)
    nphi = 2 * n
    total = mp.mpf(0)
    for zi, wi in zip(zs, wz):
        z = lo + (hi - lo) * (zi + 1) / 2
        theta = mp.acos(z)
        s = mp.sin(theta)
        for j in range(nphi):
            phi = 2 * mp.pi * (j + 0.5) / nphi
            v = eval_expr(code, s * mp.cos(phi), s * mp.sin(phi), z, theta, phi)
            if mp.isnan(v):
                return mp.nan
            total += wi * (hi - lo) / 2 * (2 * mp.pi / nphi) * v * v
    return total


_GL: dict[int, tuple[list, list]] = {}


def gauss_legendre(n):
    if n not in _GL:
        xs, ws = [], []
        for i in range(1, n + 1):
            x = mp.cos(mp.pi * (i - 0.25) / (n + 0.5))
            for _ in range(100):
                p0, p1 = mp.mpf(1), x
                for k in range(2, n + 1):
                    p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
                dp = n * (x * p1 - p0) / (x * x - 1)
                dx = p1 / dp
                x -= dx
                if abs(dx) < mp.mpf(10) ** -25:
                    break
            xs.append(x)
            ws.append(2 / ((1 - x * x) * dp * dp))
        _GL[n] = (xs, ws)
    return _GL[n]


def check(entries, with_norms=True):
    by_key = {(e["family"], e["l"], e["m"], e["column"]): e for e in entries}
    bad = []
    for e in entries:
        code = compile_expr(e["expr"])
        vals = entry_values(code, e["family"])
        ref = def_values(e["family"], e["l"], e["m"])
        d = max_diff(vals, ref)
        e["maxdiff"] = d
        if d > TOL:
            ev = []
            if d == mp.inf:
                ev.append("not real at some directions (square root of a negative number)")
            k = describe_ratio(vals, ref)
            if k is not None:
                ev.append(f"table/definition = {k}")
            other = "polar" if e["column"] == "cartesian" else "cartesian"
            o = by_key.get((e["family"], e["l"], e["m"], other))
            if o is not None:
                ov = entry_values(compile_expr(o["expr"]), e["family"])
                if max_diff(ov, ref) <= TOL:
                    ev.append(f"the {other} column agrees with the definition")
                else:
                    ko = describe_ratio(vals, ov)
                    ev.append(f"the {other} column is also wrong" + (f"; this/{other} = {ko}" if ko else ""))
            if with_norms:
                n2 = hemisphere_norm2(code, e["family"], e["column"])
                dom = "hemisphere" if e["family"] in HEMI else "sphere"
                msg = f"norm^2 of the table's function on the {dom} = {mp.nstr(n2, 6)}"
                if e["family"] == "hbasis":
                    # the generalized H functions beyond H6 are not unit-norm: give the definition's norm too
                    fix = CORRECTIONS.get((e["family"], e["l"], e["m"], e["column"]))
                    if fix:
                        msg += f" (definition: {mp.nstr(hemisphere_norm2(compile_expr(fix), e['family'], ''), 6)})"
                ev.append(msg)
            bad.append((e, ev))
    return bad


def check_corrections():
    ok = True
    for (fam, l, m, col), text in CORRECTIONS.items():
        d = max_diff(entry_values(compile_expr(text), fam), def_values(fam, l, m))
        if d > TOL:
            ok = False
            print(f"CORRECTION WRONG: {fam} {l} {m} {col}: {text} (max diff {mp.nstr(d, 3)})")
    return ok


def self_test():
    """The recurrence equals mpmath.legenp (Condon-Shortley phase)."""
    for l in range(6):
        for m in range(l + 1):
            for t in (-0.7, 0.1, 0.55):
                assert abs(legendre(l, m, mp.mpf(t)) - mp.legenp(l, m, mp.mpf(t))) < 1e-20, (l, m, t)


def formula_checks():
    """Evidence for the "Seed formulas and text" section of ERRATA.md."""
    print("\nformulas and text (seed §2):")
    # §2.1: P_m^m with prod_1^m (2m-1) read literally, (2m-1)^m, against the double factorial.
    lit = [(2 * m - 1) ** m for m in range(4)]
    dfac = [int(mp.fprod(range(1, 2 * m, 2))) for m in range(4)]
    sh22 = mp.sqrt(15) / (4 * mp.sqrt(mp.pi))  # the table's sh (2,2): sqrt(15)(x^2-y^2)/(4 sqrt(pi))
    via_lit = mp.sqrt(2) * k_norm(2, 2, True) * 9  # coefficient of (x^2-y^2) with P_2^2 = 9 (1-t^2)
    via_dfac = mp.sqrt(2) * k_norm(2, 2, True) * 3
    print(f"  §2.1 P_m^m factor for m = 0..3: (2m-1)^m = {lit}, (2m-1)!! = {dfac}; table sh (2,2) coefficient "
          f"{mp.nstr(sh22, 10)}, with (2m-1)!! {mp.nstr(via_dfac, 10)}, with (2m-1)^m {mp.nstr(via_lit, 10)}")
    # §2.2: K~ with 4 pi against 2 pi.
    h00_4pi = k_norm(0, 0, True)
    print(f"  §2.2 H_0^0 with the printed 4 pi: {mp.nstr(h00_4pi, 10)} (hemisphere norm^2 "
          f"{mp.nstr(2 * mp.pi * h00_4pi ** 2, 6)}); the table's 1/sqrt(2 pi) = {mp.nstr(1 / mp.sqrt(2 * mp.pi), 10)} "
          f"(norm^2 1)")
    # §2.5: which weight makes Makhotkin's functions orthogonal: Gram matrices per m for l <= 4.
    for name, w in (("1 (plain solid angle)", lambda z: 1), ("cos theta = z", lambda z: z),
                    ("2 cos theta", lambda z: 2 * z), ("1 + z", lambda z: 1 + z)):
        worst = mp.mpf(0)
        for a in range(4):
            ls = range(a, 5)
            g = {}
            for i in ls:
                for j in ls:
                    if j >= i:
                        g[(i, j)] = mp.quad(lambda z: w(z) * (z * (1 - z)) ** a * mp.jacobi(i - a, a, a + 1, 2 * z - 1)
                                            * mp.jacobi(j - a, a, a + 1, 2 * z - 1), [0, 1])
            for i in ls:
                for j in ls:
                    if j > i:
                        worst = max(worst, abs(g[(i, j)]) / mp.sqrt(g[(i, i)] * g[(j, j)]))
        print(f"  §2.5 Makhotkin, l <= 4, weight {name}: max |normalized off-diagonal Gram entry| = "
              f"{mp.nstr(worst, 3)}")
    eq = [mp.sqrt(1 + 0), mp.sqrt(2 * 0)]
    print(f"  §2.5 at the equator z = 0: sqrt(1+z) = {eq[0]}, sqrt(2 cos theta) = {eq[1]} "
          f"(the seed: 'for the orthogonalized variant the equator is always zero')")


# --------------------------------------------------------------------------------------------------------------
# ERRATA.md comparison
# --------------------------------------------------------------------------------------------------------------


def load_errata(path: Path):
    text = path.read_text()
    sec = text.split("## Seed table entries", 1)
    if len(sec) != 2:
        raise SystemExit(f"{path}: no '## Seed table entries' section")
    keys = []
    for line in sec[1].split("\n## ", 1)[0].splitlines():
        line = line.strip()
        if not line.startswith("|"):
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0] in ("family", "") or set(cells[0]) <= set("-: "):
            continue
        keys.append((cells[0].strip("`"), int(cells[1]), int(cells[2]), cells[3].strip("`")))
    return keys


# --------------------------------------------------------------------------------------------------------------
# Transcription check against the seed's LaTeX (--seed)
# --------------------------------------------------------------------------------------------------------------

SEED_SECTIONS = [
    ("sh", "## 2.1."),
    ("hsh", "## 2.2."),
    ("hbasis", "### 2.3."),
    ("zernike", "## 2.4."),
    ("makhotkin", "### 2.5."),
]


def _brace(s: str, i: int):
    """s[i] == '{': return (content, index after the matching '}')."""
    assert s[i] == "{", s[i:]
    depth = 0
    for j in range(i, len(s)):
        if s[j] == "{":
            depth += 1
        elif s[j] == "}":
            depth -= 1
            if depth == 0:
                return s[i + 1 : j], j + 1
    raise ValueError(f"unbalanced braces in {s!r}")


def latex_to_tokens(s: str):
    """A converter for exactly the LaTeX subset of the seed's tables, to a list of Python tokens."""
    out = []
    i = 0
    s = s.replace("^*", "")
    while i < len(s):
        ch = s[i]
        if ch.isspace():
            i += 1
        elif s.startswith("\\frac", i):
            num, i = _brace(s, i + 5)
            den, i = _brace(s, i)
            out += ["(", "(", *latex_to_tokens(num), ")", "/", "(", *latex_to_tokens(den), ")", ")"]
        elif s.startswith("\\sqrt", i):
            arg, i = _brace(s, i + 5)
            out += ["sqrt", "(", *latex_to_tokens(arg), ")"]
        elif s.startswith("\\sin", i) or s.startswith("\\cos", i):
            fn = s[i + 1 : i + 4]
            i += 4
            power = None
            if s[i] == "^":
                if s[i + 1] == "{":
                    power, i = _brace(s, i + 1)
                else:
                    power, i = s[i + 1], i + 2
            while s[i].isspace():
                i += 1
            j = i
            while s[j].isdigit():
                j += 1
            coeff = s[i:j]
            i = j
            while s[i].isspace():
                i += 1
            if s.startswith("\\frac", i):
                num, i2 = _brace(s, i + 5)
                den, i2 = _brace(s, i2)
                arg = ["(", *latex_to_tokens(num), ")", "/", "(", *latex_to_tokens(den), ")"]
                i = i2
            elif s.startswith("\\theta", i):
                arg, i = ["theta"], i + 6
            elif s.startswith("\\varphi", i):
                arg, i = ["phi"], i + 7
            else:
                raise ValueError(f"cannot read the argument of \\{fn} at {s[i:]!r}")
            tok = [fn, "("] + ([coeff, "*"] if coeff else []) + arg + [")"]
            if power:
                tok = ["(", *tok, ")", "**", "(", power, ")"]
            out += tok
        elif s.startswith("\\theta", i):
            out.append("theta")
            i += 6
        elif s.startswith("\\varphi", i):
            out.append("phi")
            i += 7
        elif s.startswith("\\pi", i):
            out.append("pi")
            i += 3
        elif s.startswith("\\left", i):
            i += 5
        elif s.startswith("\\right", i):
            i += 6
        elif ch == "^":
            if s[i + 1] == "{":
                p, i = _brace(s, i + 1)
                out += ["**", "(", *latex_to_tokens(p), ")"]
            else:
                out += ["**", s[i + 1]]
                i += 2
        elif ch.isdigit():
            j = i
            while j < len(s) and (s[j].isdigit() or s[j] == "."):
                j += 1
            out.append(s[i:j])
            i = j
        elif ch in "xyzc":
            out.append(ch)
            i += 1
        elif ch in "+-()/*":
            out.append(ch)
            i += 1
        else:
            raise ValueError(f"unexpected {s[i:]!r}")
    return out


def tokens_to_python(tokens):
    """Insert the implicit multiplications."""
    out = []
    for t in tokens:
        if out:
            prev = out[-1]
            ends = prev == ")" or prev[0].isdigit() or prev in ("x", "y", "z", "c", "theta", "phi", "pi")
            starts = t == "(" or t[0].isdigit() or t[0].isalpha()
            if ends and starts and prev != "**":
                out.append("*")
        out.append(t)
    return " ".join(out)


def seed_rows(seed_text: str):
    rows = {}
    bounds = [seed_text.index(h) for _, h in SEED_SECTIONS] + [seed_text.index("## References")]
    for k, (fam, _) in enumerate(SEED_SECTIONS):
        chunk = seed_text[bounds[k] : bounds[k + 1]]
        fam_rows = []
        for line in chunk.splitlines():
            cells = line.split("\t")
            maths = [c for c in cells if c.startswith("$") and c.endswith("$") and not c.startswith("$$")]
            if len(maths) == 2:
                fam_rows.append((maths[0][1:-1], maths[1][1:-1]))
        if fam == "zernike":
            keys = [(l, m) for l in range(5) for m in range(-l, l + 1, 2)]
        else:
            keys = [(l, m) for l in range(4) for m in range(-l, l + 1)]
        if len(keys) != len(fam_rows):
            raise SystemExit(f"{fam}: {len(fam_rows)} rows in the seed, expected {len(keys)}")
        for (l, m), (cart, pol) in zip(keys, fam_rows):
            rows[(fam, l, m, "cartesian")] = cart
            rows[(fam, l, m, "polar")] = pol
    return rows


def verify_transcription(entries, seed_path: Path):
    import sympy as sp

    x, y, z, theta, phi = sp.symbols("x y z theta phi", real=True)
    ns = {"x": x, "y": y, "z": z, "theta": theta, "phi": phi, "pi": sp.pi, "sqrt": sp.sqrt, "sin": sp.sin,
          "cos": sp.cos}
    rows = seed_rows(seed_path.read_text())
    keys = {(e["family"], e["l"], e["m"], e["column"]) for e in entries}
    ok = keys == set(rows)
    if not ok:
        print("TRANSCRIPTION: key sets differ:", sorted(keys ^ set(rows)))
    rng = random.Random(7)
    for e in entries:
        key = (e["family"], e["l"], e["m"], e["column"])
        latex = rows.get(key)
        if latex is None:
            continue
        py = tokens_to_python(latex_to_tokens(latex))
        expr = sp.sympify(py, locals=dict(ns, c=sp.Symbol("c")))
        if e["family"] == "hbasis":
            cval = (sp.sqrt(sp.Rational(2, 3)) + 1) * (1 - (z if e["column"] == "cartesian" else sp.cos(theta)))
            expr = expr.subs(sp.Symbol("c"), cval)
        mine = sp.sympify(e["expr"].replace("^", "**"), locals=ns)
        for _ in range(8):
            zz = rng.uniform(0.05, 0.95)
            pp = rng.uniform(0, 2 * math.pi)
            th = math.acos(zz)
            subs = {x: math.sin(th) * math.cos(pp), y: math.sin(th) * math.sin(pp), z: zz, theta: th, phi: pp}
            a = complex(expr.evalf(20, subs=subs))
            b = complex(mine.evalf(20, subs=subs))
            if abs(a - b) > 1e-12 * max(1, abs(a)):
                ok = False
                print(f"TRANSCRIPTION MISMATCH line {e['line']}: {key}\n  seed:  {latex}\n  as:    {py}\n"
                      f"  data:  {e['expr']}\n  values {a} vs {b}")
                break
    print(f"transcription check against {seed_path}: {'OK' if ok else 'FAILED'} ({len(entries)} entries)")
    return ok


# --------------------------------------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--errata", type=Path, help="compare the disagreements with this ERRATA.md")
    ap.add_argument("--seed", type=Path, nargs="?", const=DEFAULT_SEED,
                    help="also check the transcription against the seed's LaTeX")
    ap.add_argument("--no-norms", action="store_true", help="skip the (slow) norm computations")
    args = ap.parse_args()

    self_test()
    entries = load_table(args.data)
    counts = {f: sum(1 for e in entries if e["family"] == f) for f in FAMILIES}
    print(f"{len(entries)} entries: " + ", ".join(f"{f} {n}" for f, n in counts.items()))
    ok = True
    if args.seed:
        ok &= verify_transcription(entries, args.seed)
    bad = check(entries, with_norms=not args.no_norms)
    print(f"\n{len(bad)} entries disagree with docs/BASES.md (max abs diff > {TOL} at {N_DIRS} directions):")
    for e, ev in bad:
        d = "inf" if e["maxdiff"] == mp.inf else mp.nstr(e["maxdiff"], 3)
        print(f"{e['family']} {e['l']} {e['m']} {e['column']}  (line {e['line']}, max diff {d})")
        print(f"    table: {e['expr']}")
        fix = CORRECTIONS.get((e["family"], e["l"], e["m"], e["column"]))
        if fix:
            print(f"    fix:   {fix}")
        for s in ev:
            print(f"    - {s}")
    ok &= check_corrections()
    formula_checks()
    flagged = {(e["family"], e["l"], e["m"], e["column"]) for e, _ in bad}
    missing_fix = sorted(flagged - set(CORRECTIONS))
    if missing_fix:
        print("no corrected form in CORRECTIONS for:", missing_fix)
    if args.errata:
        listed = load_errata(args.errata)
        if len(set(listed)) != len(listed):
            ok = False
            print(f"{args.errata}: duplicate rows")
        if set(listed) != flagged:
            ok = False
            print(f"{args.errata} differs: only in ERRATA {sorted(set(listed) - flagged)}, "
                  f"not in ERRATA {sorted(flagged - set(listed))}")
        else:
            print(f"{args.errata}: the listed entries are exactly the disagreements ({len(listed)})")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
