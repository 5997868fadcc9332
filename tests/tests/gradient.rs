//! The generated gradient code of sfr-core (`sfr_core::gradient`, feature `gradient`): surface gradients against
//! central differences of the evaluators along great circles, the SH identity of Unsöld's theorem
//! differentiated, the values against `Basis::eval`, the batched kernels at every level and tail against the
//! scalar code, and the errors.

mod common;

use common::directions;
use sfr_core::batch::UnitDirs;
use sfr_core::gradient::{Gradient, GradientBlocks};
use sfr_core::{Basis, BasisError, BatchLevel, Domain, Family, GENERATED_MAX_DEGREE};

/// Every family at every generated degree (h4 and h6 at theirs).
fn bases() -> Vec<Basis> {
    let mut v = Vec::new();
    for family in Family::ALL {
        match family.fixed_degree() {
            Some(d) => v.push(Basis::new(family, d).unwrap()),
            None => v.extend((0..=GENERATED_MAX_DEGREE).map(|l| Basis::new(family, l).unwrap())),
        }
    }
    v
}

/// Directions where every gradient is bounded and a step of `H` stays in the domain: away from the horizon
/// (odd orders of hsh and Makhotkin grow like 1/√z there) and from the pole (makhotkin-modified's φ = 0
/// convention makes its gradient jump there).
fn interior(domain: Domain, n: usize, seed: u64) -> Vec<[f64; 3]> {
    directions(domain, 4 * n, seed)
        .into_iter()
        .filter(|d| d[2] < 0.99 && (domain == Domain::Sphere || d[2] > 0.05))
        .take(n)
        .collect()
}

/// Unit tangents at `d`: `e1 ⟂ d` and `e2 = d × e1`.
fn tangents(d: [f64; 3]) -> [[f64; 3]; 2] {
    let a = if d[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let dot = a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
    let e = [a[0] - dot * d[0], a[1] - dot * d[1], a[2] - dot * d[2]];
    let n = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
    let e1 = e.map(|c| c / n);
    let e2 = [
        d[1] * e1[2] - d[2] * e1[1],
        d[2] * e1[0] - d[0] * e1[2],
        d[0] * e1[1] - d[1] * e1[0],
    ];
    [e1, e2]
}

const H: f64 = 1e-5;

#[test]
fn gradients_match_central_differences_along_great_circles() {
    let mut worst: f64 = 0.0;
    for basis in bases() {
        let g = basis.gradient().unwrap();
        let n = basis.len();
        let (mut v, mut gr) = (vec![0.0; n], vec![[0.0; 3]; n]);
        let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
        for d in interior(basis.domain(), 12, 3 + n as u64) {
            g.eval(d, &mut v, &mut gr).unwrap();
            for t in tangents(d) {
                // f(cos(s) d + sin(s) t) at s = ±H; its derivative at 0 is ∇_S f · t
                let at = |s: f64| [0, 1, 2].map(|i| s.cos() * d[i] + s.sin() * t[i]);
                basis.eval(at(H), &mut plus).unwrap();
                basis.eval(at(-H), &mut minus).unwrap();
                for k in 0..n {
                    let fd = (plus[k] - minus[k]) / (2.0 * H);
                    let analytic = gr[k][0] * t[0] + gr[k][1] * t[1] + gr[k][2] * t[2];
                    // truncation H² |f'''| / 6 with |f'''| up to ~ l³ |f|, rounding 1e-16 |f| / H
                    let l = f64::from(basis.degree()) + 1.0;
                    let tol = 1e-9 * l.powi(3) * (1.0 + analytic.abs() + v[k].abs());
                    let err = (fd - analytic).abs();
                    worst = worst.max(err / tol);
                    assert!(
                        err <= tol,
                        "{} {}: function {k} at {d:?} along {t:?}: gradient · t = {analytic}, central difference {fd}",
                        basis.name(),
                        basis.degree()
                    );
                }
            }
            // the gradient is tangent
            for (k, gk) in gr.iter().enumerate() {
                let radial = gk[0] * d[0] + gk[1] * d[1] + gk[2] * d[2];
                assert!(
                    radial.abs() <= 1e-13 * (1.0 + gk.iter().map(|c| c.abs()).sum::<f64>()),
                    "{} {}: function {k}: gradient not tangent at {d:?} (radial part {radial})",
                    basis.name(),
                    basis.degree()
                );
            }
        }
    }
    println!("largest central-difference error: {worst:.3} of the tolerance");
}

#[test]
fn values_are_the_evaluators_and_f32_follows_f64() {
    for basis in bases() {
        let g = basis.gradient().unwrap();
        let n = basis.len();
        let (mut v, mut gr) = (vec![0.0; n], vec![[0.0; 3]; n]);
        let (mut v32, mut gr32) = (vec![0.0f32; n], vec![[0.0f32; 3]; n]);
        let mut want = vec![0.0; n];
        for d in directions(basis.domain(), 40, 11) {
            g.eval(d, &mut v, &mut gr).unwrap();
            basis.eval(d, &mut want).unwrap();
            let d32 = glam::Vec3::from_array(d.map(|c| c as f32));
            g.eval_f32(d32, &mut v32, &mut gr32).unwrap();
            let scale = gr
                .iter()
                .flatten()
                .chain(&v)
                .fold(1.0f64, |a, c| a.max(c.abs()));
            for k in 0..n {
                assert!(
                    (v[k] - want[k]).abs() <= 1e-13 * scale,
                    "{} {}: value {k} at {d:?}: {} vs eval {}",
                    basis.name(),
                    basis.degree(),
                    v[k],
                    want[k]
                );
                // f32: rounding of the direction and of each operation, growing with the degree
                let tol = 2e-5 * (f64::from(basis.degree()) + 1.0) * scale;
                for j in 0..3 {
                    if gr[k][j].is_finite() {
                        assert!(
                            (f64::from(gr32[k][j]) - gr[k][j]).abs() <= tol,
                            "{} {}: f32 gradient {k}.{j} at {d:?}: {} vs {}",
                            basis.name(),
                            basis.degree(),
                            gr32[k][j],
                            gr[k][j]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn sh_gradients_satisfy_the_differentiated_addition_theorem() {
    // Σ_m |∇Y_l^m|² = l (l + 1) (2l + 1) / 4π at every direction (the Laplacian of Unsöld's constant sum)
    for degree in 0..=GENERATED_MAX_DEGREE {
        let g = Basis::new(Family::Sh, degree).unwrap().gradient().unwrap();
        let n = g.len();
        let (mut v, mut gr) = (vec![0.0; n], vec![[0.0; 3]; n]);
        for d in directions(Domain::Sphere, 50, 5) {
            g.eval(d, &mut v, &mut gr).unwrap();
            for l in 0..=degree as usize {
                let sum: f64 = gr[l * l..(l + 1) * (l + 1)]
                    .iter()
                    .map(|g| g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
                    .sum();
                let l = l as f64;
                let want = l * (l + 1.0) * (2.0 * l + 1.0) / (4.0 * std::f64::consts::PI);
                assert!(
                    (sum - want).abs() <= 1e-12 * (1.0 + want),
                    "degree {l} at {d:?}: Σ|∇Y|² = {sum}, want {want}"
                );
            }
        }
    }
}

/// Largest difference between the batched values and gradients and the scalar `f64` ones, in units of
/// `eps · max(1, largest magnitude)` at that direction.
fn batched_units<T: sfr_core::BatchFloat>(
    g: &Gradient,
    d: &[[f64; 3]],
    x: &[T],
    y: &[T],
    z: &[T],
    eps: f64,
) -> f64 {
    let n = g.len();
    let mut out = GradientBlocks::new();
    g.eval_batch(&UnitDirs::new(x, y, z).unwrap(), &mut out)
        .unwrap();
    assert_eq!((out.directions(), out.functions()), (d.len(), n));
    let (mut v, mut gr) = (vec![0.0; n], vec![[0.0; 3]; n]);
    let mut worst: f64 = 0.0;
    for i in 0..d.len() {
        let at = [x[i].into(), y[i].into(), z[i].into()];
        g.eval(at, &mut v, &mut gr).unwrap();
        let scale = gr
            .iter()
            .flatten()
            .chain(&v)
            .fold(1.0f64, |a, c| a.max(c.abs()));
        for k in 0..n {
            worst = worst.max((out.value(i, k).into() - v[k]).abs() / (eps * scale));
            for (got, want) in out.gradient(i, k).into_iter().zip(gr[k]) {
                worst = worst.max((got.into() - want).abs() / (eps * scale));
            }
        }
    }
    worst
}

#[test]
fn batched_gradients_agree_with_the_scalar_code_at_every_level_and_tail() {
    for basis in bases() {
        for level in BatchLevel::available() {
            let b = basis.clone().at_batch_level(level).unwrap();
            let g = b.gradient().unwrap();
            assert_eq!(g.batch_level(), level);
            for count in [0usize, 1, 15, 17, 65] {
                let d = interior(basis.domain(), count, 21);
                let [x, y, z] = [0, 1, 2].map(|c| d.iter().map(|v| v[c]).collect::<Vec<f64>>());
                // f64: the same statements, contracted to fused multiply-adds: a few ulp times the
                // statement count's growth with the degree
                let l = f64::from(basis.degree()) + 1.0;
                let u = batched_units(&g, &d, &x, &y, &z, f64::EPSILON * l * l);
                assert!(
                    u <= 64.0,
                    "{} {} {level:?} n={count}: f64 off by {u} units",
                    basis.name(),
                    basis.degree()
                );
                let [x, y, z] =
                    [&x, &y, &z].map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
                let d32: Vec<[f64; 3]> = (0..d.len())
                    .map(|i| [x[i], y[i], z[i]].map(f64::from))
                    .collect();
                // f32 against f64 at the rounded directions
                let u = batched_units(&g, &d32, &x, &y, &z, f64::from(f32::EPSILON) * l * l);
                assert!(
                    u <= 64.0,
                    "{} {} {level:?} n={count}: f32 off by {u} units",
                    basis.name(),
                    basis.degree()
                );
            }
        }
    }
}

#[test]
fn errors_are_typed() {
    // past the generated degrees there is no gradient code
    assert_eq!(
        Basis::new(Family::Sh, GENERATED_MAX_DEGREE + 1)
            .unwrap()
            .gradient()
            .unwrap_err(),
        BasisError::NoGradient {
            family: Family::Sh,
            degree: GENERATED_MAX_DEGREE + 1
        }
    );
    let g = Basis::new(Family::Hsh, 2).unwrap().gradient().unwrap();
    let (mut v, mut gr) = (vec![0.0; 9], vec![[0.0; 3]; 8]);
    assert_eq!(
        g.eval([0.0, 0.0, 1.0], &mut v, &mut gr),
        Err(BasisError::OutputTooShort { needed: 9, got: 8 })
    );
    let mut gr = vec![[0.0; 3]; 9];
    assert!(matches!(
        g.eval([0.0, 0.0, -1.0], &mut v, &mut gr),
        Err(BasisError::BelowHorizon { .. })
    ));
    assert_eq!(
        g.eval([0.0; 3], &mut v, &mut gr),
        Err(BasisError::ZeroDirection)
    );
    let (x, y, z) = ([0.0, 0.6], [0.0, 0.0], [1.0, -0.8]);
    let mut out = GradientBlocks::new();
    assert!(matches!(
        g.eval_batch(&UnitDirs::new(&x, &y, &z).unwrap(), &mut out),
        Err(sfr_core::batch::BatchError::BelowHorizon { index: 1, .. })
    ));
}
