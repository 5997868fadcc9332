#!/usr/bin/env python3
"""Print the figures that ERRATA.md quotes about the seed's §1 (lobes and EM) and the Makhotkin constant of §2.5.

Run from the repository root:

    python3 scripts/errata_figures.py

Everything here is computed with mpmath at 30 digits (and sympy for the two exact identities), from the formulas
as the seed prints them and as docs/LOBES.md and docs/EM.md implement them, independently of the Rust code.
Each printed line starts with the ERRATA.md item it supports. The figures of the seed's §2 tables and formulas
(norms of the table entries, the P_m^m factor, H_0^0, the Makhotkin Gram matrices) are printed by
scripts/check_seed_tables.py instead; the Rust quadrature residuals ERRATA.md quotes are printed by
`cargo test --release -p sfr-core --lib every_pdf_integrates_to_one -- --nocapture`.

What it prints:

* normalizations: |∫ p dω - 1| of every lobe kind of docs/LOBES.md at a few sharpness values (the densities as
  implemented are normalized in plain solid angle);
* §1.2: the projected-solid-angle integral ∫ p cos θ dω of the Ashikhmin-Shirley density for three (α, β), by
  quadrature and by its closed form √((α+1)(β+1) / ((α+2)(β+2)));
* §1.3: for the Beckmann distribution at λ = 0.1, 0.5, 1, with the microfacet NDF
  D = e^{-tan²θ/λ²} / (π λ² cos⁴θ) and the seed's density p = D cos θ (the printed cos³θ form):
  ∫ p dω = ∫ D cos θ dω (= 1), ∫ D dω (the NDF in plain solid angle, closed form 1 + (λ²/2) I with I below) and
  ∫ p cos θ dω = ∫ D cos²θ dω (the seed's density in projected solid angle, closed form
  I = √π e^{1/λ²} erfc(1/λ) / λ);
* §1.4: ∫ dφ √(αβ) / (2π (α cos²φ + β sin²φ)), the anisotropic Beckmann normalization, at extreme (α, β);
* §1.5, eq. (2): the relative deviation |λ - λ'| / λ of the seed's approximation λ' = (1 - 8r³)/r (as
  intended) and (1 - 8r²)/r (as printed) at λ = 4, 0.5, 1000, the maximum over λ, where the printed form turns
  negative, and the large-λ error 8/λ³; r = G(λ) = 1/λ - 1/(e^λ - 1) is the left side of eq. (1);
* §2.5: the Jacobi polynomial P_2^(1,2)(2z - 1) and the orthogonality integral ∫₀¹ z²(1-z)(7z²-8z+c) dz.

Requires mpmath and sympy (`pip install mpmath sympy`).
"""

import mpmath as mp
import sympy as sp

mp.mp.dps = 30
PI = mp.pi


def hemisphere(f, theta_points=None):
    """∫ f(θ, φ) dω over the upper hemisphere, for f even in φ about 0 and π/2 (integrates one quadrant)."""
    pts = theta_points or [0, PI / 8, PI / 4, 3 * PI / 8, PI / 2]
    return 4 * mp.quad(lambda t, p: f(t, p) * mp.sin(t), pts, [0, PI / 4, PI / 2])


def sphere_iso(f):
    """∫ f(θ) dω over the sphere for a function of θ only."""
    return 2 * PI * mp.quad(lambda t: f(t) * mp.sin(t), [0, PI / 16, PI / 4, PI / 2, PI])


def hemi_iso(f, pts=None):
    """∫ f(θ) dω over the upper hemisphere for a function of θ only."""
    return 2 * PI * mp.quad(lambda t: f(t) * mp.sin(t), pts or [0, PI / 16, PI / 8, PI / 4, 3 * PI / 8, PI / 2])


def show(label, value, digits=6):
    print(f"{label}: {mp.nstr(value, digits)}")


def normalizations():
    print("Normalizations (docs/LOBES.md densities), |∫ p dω - 1|:")
    worst = mp.mpf(0)
    for lam in [0, 1, 10, 100]:
        v = hemi_iso(lambda t: (lam + 1) / (2 * PI) * mp.cos(t) ** lam)
        worst = max(worst, abs(v - 1))
    show("  cosine, λ = 0, 1, 10, 100", worst, 3)
    worst = mp.mpf(0)
    for a, b in [(1, 10), (5, 50), (10, 100)]:
        n = mp.sqrt((a + 1) * (b + 1)) / (2 * PI)
        v = hemisphere(lambda t, p: n * mp.cos(t) ** (a * mp.cos(p) ** 2 + b * mp.sin(p) ** 2))
        worst = max(worst, abs(v - 1))
    show("  cosine-aniso, (α, β) = (1, 10), (5, 50), (10, 100)", worst, 3)
    worst = mp.mpf(0)
    for lam in [mp.mpf("0.1"), mp.mpf("0.5"), 1, 10]:
        v = beckmann_moment(lam, 1)
        worst = max(worst, abs(v - 1))
    show("  beckmann (seed's cos³θ form), λ = 0.1, 0.5, 1, 10", worst, 3)
    worst = mp.mpf(0)
    for a, b in [(1, 1), (mp.mpf("1e-4"), mp.mpf("1e6")), (100, 1)]:
        worst = max(worst, abs(beckmann_aniso_norm(a, b) - 1))
    show("  beckmann-aniso, (α, β) = (1, 1), (1e-4, 1e6), (100, 1)", worst, 3)
    worst = mp.mpf(0)
    for k in [mp.mpf("0.01"), 1, 10, 1000]:
        v = sphere_iso(lambda t: k / (4 * PI * mp.sinh(k)) * mp.exp(k * mp.cos(t)))
        if k >= 100:  # the mass is within a few 1/√κ of the pole
            s = 1 / mp.sqrt(k)
            v = 2 * PI * mp.quad(lambda t: k / (4 * PI * mp.sinh(k)) * mp.exp(k * mp.cos(t)) * mp.sin(t),
                                 [0, s, 4 * s, 16 * s, 64 * s, PI])
        worst = max(worst, abs(v - 1))
    show("  vmf, κ = 0.01, 1, 10, 1000", worst, 3)
    worst = mp.mpf(0)
    for lam in [mp.mpf("0.001"), 1, 10, 100]:
        s = min(PI / 16, 1 / mp.sqrt(lam))
        v = hemi_iso(lambda t: lam * mp.cos(t) * mp.exp(-lam * mp.sin(t) ** 2) / (PI * (1 - mp.exp(-lam))),
                     [0, s / 4, s, 4 * s, PI / 2] if lam > 1 else None)
        worst = max(worst, abs(v - 1))
    show("  gaussian-a, λ = 0.001, 1, 10, 100", worst, 3)


def cosine_aniso_projected():
    print("§1.2, anisotropic cosine: ∫ p cos θ dω (projected solid angle) of √((α+1)(β+1))/(2π) cos^{α cos²φ+β sin²φ} θ:")
    for a, b in [(1, 10), (5, 50), (10, 100)]:
        n = mp.sqrt((a + 1) * (b + 1)) / (2 * PI)
        q = hemisphere(lambda t, p: n * mp.cos(t) ** (a * mp.cos(p) ** 2 + b * mp.sin(p) ** 2 + 1))
        closed = mp.sqrt(mp.mpf((a + 1) * (b + 1)) / ((a + 2) * (b + 2)))
        print(f"  (α, β) = ({a}, {b}): quadrature {mp.nstr(q, 6)}, closed form {mp.nstr(closed, 6)}")


def beckmann_moment(lam, k):
    """∫ D cos^k θ dω over the hemisphere for the NDF D = e^{-tan²θ/λ²} / (π λ² cos⁴θ).

    With u = tan²θ, dω = 2π sin θ dθ and sin θ dθ / cos⁴θ = (1+u)^{1/2} du / 2, this is
    (1/λ²) ∫₀^∞ e^{-u/λ²} (1+u)^{(1-k)/2} du."""
    lam = mp.mpf(lam)
    s = lam ** 2
    return mp.quad(lambda u: mp.exp(-u / s) * (1 + u) ** (mp.mpf(1 - k) / 2), [0, s, 4 * s, 16 * s, 64 * s, mp.inf]) / s


def beckmann():
    print("§1.3, Beckmann, NDF D = e^{-tan²θ/λ²}/(π λ² cos⁴θ), the seed's density p = D cos θ (its cos³θ form):")
    for lam in [mp.mpf("0.1"), mp.mpf("0.5"), mp.mpf(1)]:
        p_plain = beckmann_moment(lam, 1)
        d_plain = beckmann_moment(lam, 0)
        p_proj = beckmann_moment(lam, 2)
        # independent check by quadrature in θ of the first two
        d_theta = hemi_iso(lambda t: mp.exp(-mp.tan(t) ** 2 / lam ** 2) / (PI * lam ** 2 * mp.cos(t) ** 4),
                           [0, lam / 4, lam, 2 * lam, PI / 2] if lam < 1 else None)
        closed_proj = mp.sqrt(PI) * mp.exp(1 / lam ** 2) * mp.erfc(1 / lam) / lam
        closed_plain = 1 + lam ** 2 / 2 * closed_proj
        print(f"  λ = {mp.nstr(lam, 2)}: ∫ p dω = ∫ D cos θ dω = {mp.nstr(p_plain, 10)}; "
              f"∫ D dω = {mp.nstr(d_plain, 6)} (θ quadrature {mp.nstr(d_theta, 6)}, closed form "
              f"{mp.nstr(closed_plain, 6)}); ∫ p cos θ dω = ∫ D cos²θ dω = {mp.nstr(p_proj, 5)} "
              f"(closed form {mp.nstr(closed_proj, 5)})")


def beckmann_aniso_norm(a, b):
    """∫₀^{2π} √(αβ) / (2π (α cos²φ + β sin²φ)) dφ by quadrature, graded towards φ = 0 and π/2."""
    a, b = mp.mpf(a), mp.mpf(b)
    w = mp.sqrt(min(a, b) / max(a, b))
    pts = sorted({mp.mpf(0), PI / 2} | {w * 4 ** i for i in range(-3, 12) if w * 4 ** i < PI / 2}
                 | {PI / 2 - w * 4 ** i for i in range(-3, 12) if w * 4 ** i < PI / 2})
    return 4 * mp.quad(lambda p: mp.sqrt(a * b) / (2 * PI * (a * mp.cos(p) ** 2 + b * mp.sin(p) ** 2)), pts)


def beckmann_aniso():
    print("§1.4, anisotropic Beckmann: ∫ dφ √(αβ)/(2π (α cos²φ + β sin²φ)) (the density's integral after θ):")
    for a, b in [(1, 1), (mp.mpf("1e-4"), mp.mpf("1e6"))]:
        print(f"  (α, β) = ({mp.nstr(a, 2)}, {mp.nstr(b, 2)}): {mp.nstr(beckmann_aniso_norm(a, b), 20)}")


def g(lam):
    """Left side of the seed's eq. (1): (e^λ - λ - 1)/(λ e^λ - λ) = 1/λ - 1/(e^λ - 1)."""
    lam = mp.mpf(lam)
    return 1 / lam - 1 / mp.expm1(lam)


def dev(lam, form):
    lam = mp.mpf(lam)
    r = g(lam)
    approx = (1 - 8 * r ** 3) / r if form == "intended" else (1 - 8 * r ** 2) / r
    return abs(lam - approx) / lam


def gaussian_a():
    print("§1.5, Gaussian A, eq. (2): relative deviation |λ - λ'|/λ, r = G(λ) from eq. (1):")
    for form in ["intended", "printed"]:
        expr = "(1 - 8r³)/r" if form == "intended" else "(1 - 8r²)/r"
        vals = ", ".join(f"{mp.nstr(100 * dev(l, form), 4)} % at λ = {l}" for l in [4, "0.5"])
        print(f"  {form} {expr}: {vals}, {mp.nstr(dev(1000, form), 3)} at λ = 1000")
    # maximum of the intended form's deviation: scan then golden-section refine in ln λ
    grid = [mp.mpf(10) ** (mp.mpf(i) / 50) for i in range(-150, 201)]
    best = max(grid, key=lambda l: dev(l, "intended"))
    lo, hi = mp.log(best / mp.mpf(10) ** 0.02), mp.log(best * mp.mpf(10) ** 0.02)
    phi = (mp.sqrt(5) - 1) / 2
    for _ in range(80):
        m1, m2 = hi - phi * (hi - lo), lo + phi * (hi - lo)
        if dev(mp.exp(m1), "intended") < dev(mp.exp(m2), "intended"):
            lo = m1
        else:
            hi = m2
    at = mp.exp((lo + hi) / 2)
    print(f"  intended: maximum over λ ∈ [1e-3, 1e4]: {mp.nstr(100 * dev(at, 'intended'), 4)} % at λ = {mp.nstr(at, 4)}")
    r0 = 1 / mp.sqrt(8)
    l0 = mp.findroot(lambda l: g(l) - r0, 1)
    print(f"  printed form negative for r > 1/√8 = {mp.nstr(r0, 4)} (λ < {mp.nstr(l0, 4)}); r → 1/2 as λ → 0 "
          f"(G(1e-20) = {mp.nstr(g(mp.mpf('1e-20')), 6)}), where (1 - 8r³)/r = {mp.nstr((1 - 8 * mp.mpf('0.5') ** 3) / mp.mpf('0.5'), 3)}")
    print(f"  intended, large λ: 8/λ³ at λ = 1000 = {mp.nstr(mp.mpf(8) / 1000 ** 3, 3)}")


def makhotkin():
    z, c = sp.symbols("z c")
    j = sp.expand(sp.jacobi(2, 1, 2, 2 * z - 1))
    integral = sp.integrate(z ** 2 * (1 - z) * (7 * z ** 2 - 8 * z + c), (z, 0, 1))
    print("§2.5, Makhotkin (3, ±1) constant term:")
    print(f"  P_2^(1,2)(2z - 1) = {sp.factor(j)}")
    print(f"  ∫₀¹ z²(1-z)(7z²-8z+c) dz = {sp.simplify(integral)}, zero at c = {sp.solve(integral, c)}")


if __name__ == "__main__":
    normalizations()
    cosine_aniso_projected()
    beckmann()
    beckmann_aniso()
    gaussian_a()
    makhotkin()
