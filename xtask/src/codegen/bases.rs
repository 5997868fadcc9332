//! The seven basis families as exact recurrences: for each family, chains of normalized three-term recurrences
//! in an argument `t` (one chain per order m, or per function for the generalized H basis), with all
//! normalization constants folded in exactly. `docs/BASES.md` states the definitions these derive from.

use super::exact::{Poly, Q, Surd, factorial, q, qq};

/// The variable a chain recurs in.
#[derive(Clone, Debug)]
pub enum Arg {
    /// `t = z`.
    Z,
    /// `t = 2z - 1` (shared by every chain of the function).
    Shifted,
    /// `t = a z + b`, this chain's own (the generalized H basis).
    Affine(Surd, Surd),
}

/// `p_k = (alpha t + beta) p_{k-1} + gamma p_{k-2}`.
#[derive(Clone, Debug)]
pub struct Step {
    /// Coefficient of `t p_{k-1}`.
    pub alpha: Surd,
    /// Coefficient of `p_{k-1}`.
    pub beta: Surd,
    /// Coefficient of `p_{k-2}` (zero for k = 1).
    pub gamma: Surd,
}

/// A normalized recurrence at fixed order `m`: `p_0` is a constant, later values follow from `steps`.
#[derive(Clone, Debug)]
pub struct Chain {
    /// The order |m|.
    pub m: u32,
    /// The recurrence variable.
    pub arg: Arg,
    /// `p_0`.
    pub start: Surd,
    /// `steps[k - 1]` yields `p_k`.
    pub steps: Vec<Step>,
    /// `(k, l)`: `p_k` is the z-part of the functions of degree `l` and order ±m.
    pub outputs: Vec<(usize, u32)>,
    /// For the generalized H basis: `(w0, w1)` such that the function carries `((w0 + w1 z) / (1 + z))^(m/2)`.
    pub scale: Option<(Surd, Surd)>,
    #[cfg_attr(not(test), expect(dead_code, reason = "read by the exactness tests"))]
    /// Unnormalized polynomials `q_k(t)` (exact, rational arguments only) and norms `N_k` with `p_k = N_k q_k`.
    pub exact: Option<(Vec<Poly>, Vec<Surd>)>,
}

/// How `x` and `y` are scaled before the complex power `(x + i y)^m` supplies the azimuthal part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Azimuth {
    /// `(x + i y)^m = sin^m θ e^{imφ}`.
    Plain,
    /// times `(z / (1 + z))^{m/2}`: `(z (1 - z))^{m/2} e^{imφ}`.
    SqrtZOver1pZ,
    /// times `(1 + z)^{-m/2}`: `(1 - z)^{m/2} e^{imφ}` (Zernike's ρ^m).
    InvSqrt1pZ,
    /// divided by `sin^m θ`: `e^{imφ}`, with φ = 0 at the pole.
    Unit,
}

/// Everything the emitter needs to know about one family.
pub struct FamilySpec {
    /// The family's name (`docs/BASES.md`).
    pub name: &'static str,
    /// Rust identifier stem for the generated module and functions.
    pub ident: &'static str,
    /// One line for the generated docs.
    pub title: &'static str,
    /// Prescaling of the azimuthal complex power.
    pub azimuth: Azimuth,
    /// Makhotkin's assignment: cos for m <= 0, sin for m > 0 (instead of cos for m > 0, sin for m < 0).
    pub trig_swapped: bool,
    /// Whether every function carries an extra `√z` (the orthogonalized Makhotkin basis).
    pub sqrt_z: bool,
    /// Index of (l, m).
    pub index: fn(u32, i32) -> usize,
    /// Function count at degree L.
    pub count: fn(u32) -> usize,
    /// The chains up to the generator's maximum degree.
    pub chains: Vec<Chain>,
}

fn index_square(l: u32, m: i32) -> usize {
    ((l * l + l) as i64 + i64::from(m)) as usize
}
fn count_square(degree: u32) -> usize {
    ((degree + 1) * (degree + 1)) as usize
}
fn index_zernike(l: u32, m: i32) -> usize {
    (l * (l + 1) / 2) as usize + ((l as i64 + i64::from(m)) / 2) as usize
}
fn count_zernike(degree: u32) -> usize {
    ((degree + 1) * (degree + 2) / 2) as usize
}

/// `(2m - 1)!!`
fn double_factorial_odd(m: u32) -> Q {
    (1..=m as i64).fold(q(1), |acc, k| acc * q(2 * k - 1))
}

/// `1 / x` for a single-term surd.
fn recip(x: &Surd) -> Surd {
    assert_eq!(x.terms.len(), 1, "reciprocal of a sum of surds");
    let (c, r) = &x.terms[0];
    let rq = Q::from_integer(r.clone());
    // 1 / (c √r) = √r / (c r)
    Surd::sqrt_times(q(1) / (c * &rq), &rq).times_sqrt_pi_pow(-x.pi_half)
}

/// Folds norms into raw recurrence coefficients `(A_k, B_k, C_k)` (rational, `q_k = (A t + B) q_{k-1} + C q_{k-2}`).
fn fold(raw: &[(Q, Q, Q)], q0: &Q, norms: &[Surd]) -> (Surd, Vec<Step>) {
    let start = &norms[0] * q0;
    let steps = raw
        .iter()
        .enumerate()
        .map(|(i, (a, b, c))| {
            let k = i + 1;
            let r1 = &norms[k] * &recip(&norms[k - 1]);
            let gamma = if k >= 2 {
                &(&norms[k] * &recip(&norms[k - 2])) * c
            } else {
                Surd::zero()
            };
            Step {
                alpha: &r1 * a,
                beta: &r1 * b,
                gamma,
            }
        })
        .collect();
    (start, steps)
}

/// Runs a raw recurrence exactly: `q_0 = q0`, `q_k = (A t + B) q_{k-1} + C q_{k-2}`.
fn run(raw: &[(Q, Q, Q)], q0: &Q) -> Vec<Poly> {
    let mut out = vec![Poly::constant(q0.clone())];
    for (k, (a, b, c)) in raw.iter().enumerate().map(|(i, s)| (i + 1, s)) {
        let lin = Poly::linear(a.clone(), b.clone());
        let mut next = &lin * &out[k - 1];
        if k >= 2 {
            next = &next + &out[k - 2].scale(c);
        }
        out.push(next);
    }
    out
}

/// Associated Legendre recurrence of the seed (§2.1) at order m, `kmax` steps: `P_{m+k}^m = (1-t²)^{m/2} q_k(t)`.
fn legendre_raw(m: u32, kmax: usize) -> Vec<(Q, Q, Q)> {
    (1..=kmax)
        .map(|k| {
            let l = i64::from(m) + k as i64;
            let lm = l - i64::from(m);
            if k == 1 {
                (q(2 * i64::from(m) + 1), q(0), q(0))
            } else {
                (qq(2 * l - 1, lm), q(0), -qq(l + i64::from(m) - 1, lm))
            }
        })
        .collect()
}

/// Jacobi recurrence `P_k^{(α,β)}(t)` (DLMF 18.9.1, 18.9.2), `kmax` steps, `q_0 = 1`.
fn jacobi_raw(alpha: i64, beta: i64, kmax: usize) -> Vec<(Q, Q, Q)> {
    (1..=kmax)
        .map(|k| {
            if k == 1 {
                return (qq(alpha + beta + 2, 2), qq(alpha - beta, 2), q(0));
            }
            let n = k as i64;
            let s = 2 * n + alpha + beta;
            let d = q(2 * n * (n + alpha + beta) * (s - 2));
            let a = q((s - 1) * s * (s - 2)) / &d;
            let b = q((s - 1) * (alpha * alpha - beta * beta)) / &d;
            let c = -q(2 * (n + alpha - 1) * (n + beta - 1) * s) / &d;
            (a, b, c)
        })
        .collect()
}

/// `√((2 - δ_m0)(2l + 1)(l - m)! / (denom (l + m)!)) / √π`: the SH (denom 4) and HSH (denom 2) normalization.
fn legendre_norm(l: u32, m: u32, denom: i64) -> Surd {
    let two = if m == 0 { 1 } else { 2 };
    let r = q(two * (2 * i64::from(l) + 1)) * factorial(l - m) / (q(denom) * factorial(l + m));
    Surd::sqrt(&r).times_sqrt_pi_pow(-1)
}

/// The chains of a Legendre-type family in the shared argument (`sh`: t = z, `hsh`: t = 2z - 1).
fn legendre_family(max: u32, hemisphere: bool) -> Vec<Chain> {
    (0..=max)
        .map(|m| {
            let kmax = (max - m) as usize;
            let raw = legendre_raw(m, kmax);
            // (1 - t²)^{m/2} = 2^m (z (1 - z))^{m/2} for t = 2z - 1: fold the 2^m into q_0.
            let sign = if m % 2 == 0 { q(1) } else { q(-1) };
            let q0 = sign * double_factorial_odd(m) * if hemisphere { q(1i64 << m) } else { q(1) };
            let norms: Vec<Surd> = (0..=kmax)
                .map(|k| legendre_norm(m + k as u32, m, if hemisphere { 2 } else { 4 }))
                .collect();
            let (start, steps) = fold(&raw, &q0, &norms);
            let polys = run(&raw, &q0);
            Chain {
                m,
                arg: if hemisphere { Arg::Shifted } else { Arg::Z },
                start,
                steps,
                outputs: (0..=kmax).map(|k| (k, m + k as u32)).collect(),
                scale: None,
                exact: Some((polys, norms)),
            }
        })
        .collect()
}

/// Real spherical harmonics (seed §2.1).
pub fn sh(max: u32) -> FamilySpec {
    FamilySpec {
        name: "sh",
        ident: "sh",
        title: "Real spherical harmonics (seed §2.1), whole sphere, Condon-Shortley phase",
        azimuth: Azimuth::Plain,
        trig_swapped: false,
        sqrt_z: false,
        index: index_square,
        count: count_square,
        chains: legendre_family(max, false),
    }
}

/// Hemispherical harmonics (Gautron et al. 2004; seed §2.2).
pub fn hsh(max: u32) -> FamilySpec {
    FamilySpec {
        name: "hsh",
        ident: "hsh",
        title: "Hemispherical harmonics (Gautron et al. 2004; seed §2.2), upper hemisphere",
        azimuth: Azimuth::SqrtZOver1pZ,
        trig_swapped: false,
        sqrt_z: false,
        index: index_square,
        count: count_square,
        chains: legendre_family(max, true),
    }
}

/// The generalized H basis (seed §2.3): each (l, m) has its own argument `t = (1 + s) z - s`.
pub fn hbasis(max: u32) -> FamilySpec {
    // m = 0: s = 1 for every l, so all share HSH's chain in t = 2z - 1.
    let mut chains: Vec<Chain> = legendre_family(max, true).into_iter().take(1).collect();
    for l in 1..=max {
        for m in 1..=l {
            // s = √((l - m) / l)
            let s = Surd::sqrt(&qq(i64::from(l - m), i64::from(l)));
            let one = Surd::rational(q(1));
            let a = &one + &s;
            let kmax = (l - m) as usize;
            let raw = legendre_raw(m, kmax);
            let sign = if m % 2 == 0 { q(1) } else { q(-1) };
            let q0 = sign * double_factorial_odd(m);
            let norms: Vec<Surd> = (0..=kmax)
                .map(|k| legendre_norm(m + k as u32, m, 2))
                .collect();
            let (start, steps) = fold(&raw, &q0, &norms);
            // 1 - t² = (1 - z) w with w = (1 - s²) + (1 + s)² z; the Cartesian form carries (w / (1 + z))^{m/2}.
            let scale = (m > 0 && m < l).then(|| (&one - &(&s * &s), &a * &a));
            chains.push(Chain {
                m,
                arg: if kmax == 0 {
                    Arg::Z
                } else {
                    Arg::Affine(a.clone(), -&s)
                },
                start,
                steps,
                outputs: vec![(kmax, l)],
                scale,
                exact: None,
            });
        }
    }
    FamilySpec {
        name: "hbasis",
        ident: "hbasis",
        title: "Generalized H basis (Habel and Wimmer 2010, generalized in the survey; seed §2.3), upper hemisphere",
        azimuth: Azimuth::Plain,
        trig_swapped: false,
        sqrt_z: false,
        index: index_square,
        count: count_square,
        chains,
    }
}

/// Zernike polynomials lifted to the hemisphere (seed §2.4), via `R_l^m(ρ) = (-1)^k ρ^m P_k^{(m,0)}(2z - 1)`,
/// `k = (l - m)/2`, `ρ² = 1 - z`.
pub fn zernike(max: u32) -> FamilySpec {
    let chains = (0..=max)
        .map(|m| {
            let kmax = ((max - m) / 2) as usize;
            let raw = jacobi_raw(i64::from(m), 0, kmax);
            let norms: Vec<Surd> = (0..=kmax)
                .map(|k| {
                    let l = m + 2 * k as u32;
                    let two = if m == 0 { 1 } else { 2 };
                    let sign = if k % 2 == 0 { q(1) } else { q(-1) };
                    Surd::sqrt_times(sign, &qq(two * (i64::from(l) + 1), 2)).times_sqrt_pi_pow(-1)
                })
                .collect();
            let (start, steps) = fold(&raw, &q(1), &norms);
            Chain {
                m,
                arg: Arg::Shifted,
                start,
                steps,
                outputs: (0..=kmax).map(|k| (k, m + 2 * k as u32)).collect(),
                scale: None,
                exact: Some((run(&raw, &q(1)), norms)),
            }
        })
        .collect();
    FamilySpec {
        name: "zernike",
        ident: "zernike",
        title: "Zernike polynomials lifted to the hemisphere (seed §2.4), ρ = √2 sin(θ/2)",
        azimuth: Azimuth::InvSqrt1pZ,
        trig_swapped: false,
        sqrt_z: false,
        index: index_zernike,
        count: count_zernike,
        chains,
    }
}

/// Which Makhotkin variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Makhotkin {
    /// `(z (1 - z))^{m/2} J`.
    Plain,
    /// `√z (z (1 - z))^{m/2} J`.
    Orthogonal,
    /// `J` alone.
    Modified,
}

/// Makhotkin's basis and its variants (seed §2.5, `shared/design/MAKHOTKIN.md`):
/// `J_l^m(z) = P_{l-m}^{(m, m+1)}(2z - 1)`, unit norm in solid angle on the hemisphere.
pub fn makhotkin(max: u32, variant: Makhotkin) -> FamilySpec {
    let chains = (0..=max)
        .map(|m| {
            let kmax = (max - m) as usize;
            let raw = jacobi_raw(i64::from(m), i64::from(m) + 1, kmax);
            let polys = run(&raw, &q(1));
            // weight of the squared z-part in plain solid angle, as a polynomial in z
            let z = Poly::monomial(1);
            let one_minus_z = Poly::linear(q(-1), q(1));
            let weight = match variant {
                Makhotkin::Plain => &z.pow(m) * &one_minus_z.pow(m),
                Makhotkin::Orthogonal => &z.pow(m + 1) * &one_minus_z.pow(m),
                Makhotkin::Modified => Poly::constant(q(1)),
            };
            let shift = Poly::linear(q(2), q(-1));
            let norms: Vec<Surd> = polys
                .iter()
                .map(|p| {
                    let pz = p.compose(&shift);
                    let integral = (&(&pz * &pz) * &weight).integral_01();
                    let azimuth = if m == 0 { q(2) } else { q(1) }; // ∫ T_m² dφ = π (1 + δ_m0)
                    Surd::sqrt(&(q(1) / (azimuth * integral))).times_sqrt_pi_pow(-1)
                })
                .collect();
            let (start, steps) = fold(&raw, &q(1), &norms);
            Chain {
                m,
                arg: Arg::Shifted,
                start,
                steps,
                outputs: (0..=kmax).map(|k| (k, m + k as u32)).collect(),
                scale: None,
                exact: Some((polys, norms)),
            }
        })
        .collect();
    let (name, ident, title, azimuth, sqrt_z) = match variant {
        Makhotkin::Plain => (
            "makhotkin",
            "makhotkin",
            "Makhotkin's hemispherical basis (Makhotkin 1996; seed §2.5)",
            Azimuth::SqrtZOver1pZ,
            false,
        ),
        Makhotkin::Orthogonal => (
            "makhotkin-orthogonal",
            "makhotkin_orthogonal",
            "Makhotkin's basis orthogonalized by √z (seed §2.5), orthonormal on the hemisphere",
            Azimuth::SqrtZOver1pZ,
            true,
        ),
        Makhotkin::Modified => (
            "makhotkin-modified",
            "makhotkin_modified",
            "The seed's modified Makhotkin basis M̌ (seed §2.5), φ = 0 at the pole",
            Azimuth::Unit,
            false,
        ),
    };
    FamilySpec {
        name,
        ident,
        title,
        azimuth,
        trig_swapped: true,
        sqrt_z,
        index: index_square,
        count: count_square,
        chains,
    }
}

/// All generated families, up to degree `max`.
pub fn all(max: u32) -> Vec<FamilySpec> {
    vec![
        sh(max),
        hsh(max),
        hbasis(max),
        zernike(max),
        makhotkin(max, Makhotkin::Plain),
        makhotkin(max, Makhotkin::Orthogonal),
        makhotkin(max, Makhotkin::Modified),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `∫ (weight) (N q)^2` over the family's domain, as an exact rational (π cancels).
    fn norm_sq(weight: &Poly, poly_z: &Poly, norm: &Surd, m: u32, interval_pm1: bool) -> Q {
        let n2 = (norm * norm)
            .times_sqrt_pi_pow(2)
            .as_rational()
            .expect("N² π is rational");
        let integrand = &(poly_z * poly_z) * weight;
        let integral = if interval_pm1 {
            integrand.integral_pm1()
        } else {
            integrand.integral_01()
        };
        let azimuth = if m == 0 { q(2) } else { q(1) };
        n2 * azimuth * integral
    }

    /// Exact orthonormality of every chain of the orthonormal families: unit norm of each function and
    /// orthogonality of the functions of equal m (different m are orthogonal through the azimuth).
    #[test]
    fn orthonormal_families_are_exactly_orthonormal() {
        let z = Poly::monomial(1);
        let omz = Poly::linear(q(-1), q(1));
        let opz = Poly::linear(q(1), q(1));
        let shift = Poly::linear(q(2), q(-1));
        for (spec, domain) in [(sh(10), "sphere"), (hsh(10), "hemi"), (zernike(10), "hemi")] {
            for chain in &spec.chains {
                let (polys, norms) = chain.exact.as_ref().unwrap();
                let m = chain.m;
                let (weight, to_z) = match spec.name {
                    "sh" => (&omz.pow(m) * &opz.pow(m), Poly::monomial(1)),
                    "hsh" => (&z.pow(m) * &omz.pow(m), shift.clone()),
                    _ => (omz.pow(m), shift.clone()),
                };
                for (i, (pi, ni)) in polys.iter().zip(norms).enumerate() {
                    let pz = pi.compose(&to_z);
                    assert_eq!(
                        norm_sq(&weight, &pz, ni, m, domain == "sphere"),
                        q(1),
                        "{} m={m} k={i}",
                        spec.name
                    );
                    for pj in polys.iter().take(i) {
                        let cross = &(&pz * &pj.compose(&to_z)) * &weight;
                        let v = if domain == "sphere" {
                            cross.integral_pm1()
                        } else {
                            cross.integral_01()
                        };
                        assert_eq!(v, q(0), "{} m={m}", spec.name);
                    }
                }
            }
        }
        // The orthogonalized Makhotkin basis: orthogonal in plain solid angle with weight z^{m+1} (1-z)^m.
        for chain in makhotkin(10, Makhotkin::Orthogonal).chains {
            let (polys, _) = chain.exact.as_ref().unwrap();
            let m = chain.m;
            let weight = &z.pow(m + 1) * &omz.pow(m);
            for i in 0..polys.len() {
                for j in 0..i {
                    let cross = &(&polys[i].compose(&shift) * &polys[j].compose(&shift)) * &weight;
                    assert_eq!(cross.integral_01(), q(0));
                }
            }
        }
    }

    /// The recurrences agree with independent closed forms: Jacobi polynomials by their explicit sum
    /// (DLMF 18.5.8), Legendre P_l^m by Rodrigues' formula, Zernike R by the seed's explicit sum.
    #[test]
    fn recurrences_match_closed_forms() {
        fn binom(n: i64, k: i64) -> Q {
            if k < 0 || k > n {
                return q(0);
            }
            factorial(n as u32) / (factorial(k as u32) * factorial((n - k) as u32))
        }
        // Jacobi: P_n^{(a,b)}(t) = Σ_s C(n+a, n-s) C(n+b, s) ((t-1)/2)^s ((t+1)/2)^{n-s}
        for (a, b) in [(0, 0), (1, 2), (3, 4), (2, 0), (5, 0), (4, 5)] {
            let polys = run(&jacobi_raw(a, b, 8), &q(1));
            for (n, p) in polys.iter().enumerate() {
                let n = n as i64;
                let tm = Poly::linear(qq(1, 2), qq(-1, 2));
                let tp = Poly::linear(qq(1, 2), qq(1, 2));
                let mut sum = Poly::constant(q(0));
                for s in 0..=n {
                    let term = (&tm.pow(s as u32) * &tp.pow((n - s) as u32))
                        .scale(&(binom(n + a, n - s) * binom(n + b, s)));
                    sum = &sum + &term;
                }
                assert_eq!(*p, sum, "P_{n}^({a},{b})");
            }
        }
        // Legendre: q_k for order m is (-1)^m d^m/dt^m P_l(t), P_l(t) = 1/(2^l l!) d^l/dt^l (t²-1)^l.
        fn derivative(p: &Poly) -> Poly {
            Poly(
                p.0.iter()
                    .enumerate()
                    .skip(1)
                    .map(|(k, c)| c * q(k as i64))
                    .collect(),
            )
        }
        for m in 0..=5u32 {
            let polys = run(
                &legendre_raw(m, 6),
                &(double_factorial_odd(m) * if m % 2 == 0 { q(1) } else { q(-1) }),
            );
            for (k, p) in polys.iter().enumerate() {
                let l = m + k as u32;
                let mut rod = Poly::linear(q(0), q(-1));
                rod = &rod + &Poly::monomial(2);
                let mut d = rod.pow(l);
                for _ in 0..(l + m) {
                    d = derivative(&d);
                }
                let sign = if m % 2 == 0 { q(1) } else { q(-1) };
                let expected = d.scale(&(sign / (q(1i64 << l) * factorial(l))));
                assert_eq!(*p, expected, "P_{l}^{m}");
            }
        }
        // Zernike: R_l^m(ρ) = ρ^m Σ_k (-1)^k (l-k)! / (k! ((l+m)/2-k)! ((l-m)/2-k)!) ρ^{l-m-2k}, ρ² = 1 - z
        let spec = zernike(10);
        for chain in &spec.chains {
            let (polys, norms) = chain.exact.as_ref().unwrap();
            let m = chain.m;
            for (&(k, l), poly) in chain.outputs.iter().zip(polys) {
                let mut sum = Poly::constant(q(0));
                for j in 0..=((l - m) / 2) {
                    let c = factorial(l - j)
                        / (factorial(j) * factorial((l + m) / 2 - j) * factorial((l - m) / 2 - j))
                        * if j % 2 == 0 { q(1) } else { q(-1) };
                    // ρ^{l-m-2j} = (1 - z)^{(l-m)/2 - j}
                    sum = &sum + &Poly::linear(q(-1), q(1)).pow((l - m) / 2 - j).scale(&c);
                }
                let sign = if k % 2 == 0 { q(1) } else { q(-1) };
                let ours = poly.compose(&Poly::linear(q(2), q(-1))).scale(&sign);
                assert_eq!(ours, sum, "R_{l}^{m}");
                // the (-1)^k of R_l^m lives in the norm
                assert_eq!(
                    norms[k].round(53) > 0.0,
                    k % 2 == 0,
                    "sign of N_{k} for m={m}"
                );
            }
        }
    }

    /// The seed's own Makhotkin table entries that are not typos: M_1^0 = (3z - 2)/√(2π), M_2^0 = (10z²-12z+3)/√(2π).
    #[test]
    fn makhotkin_low_orders() {
        let spec = makhotkin(3, Makhotkin::Plain);
        let (polys, norms) = spec.chains[0].exact.as_ref().unwrap();
        let shift = Poly::linear(q(2), q(-1));
        let n = |k: usize| (&norms[k] * &Surd::rational(q(1)).times_sqrt_pi_pow(1)).round(53);
        assert_eq!(polys[1].compose(&shift), Poly(vec![q(-2), q(3)]));
        assert_eq!(polys[2].compose(&shift), Poly(vec![q(3), q(-12), q(10)]));
        assert!(
            (n(1) - 1.0 / 2f64.sqrt()).abs() < 1e-15 && (n(2) - 1.0 / 2f64.sqrt()).abs() < 1e-15
        );
    }
}
