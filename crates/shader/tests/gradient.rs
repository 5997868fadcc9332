//! The gradient programs compute surface gradients: at f64 (the interpreter, nothing rounded beyond f64) their
//! values are the evaluation programs' bits, their gradients are tangent to the sphere and match central
//! differences of sfr-core's f64 evaluators along two tangent directions, and for SH they satisfy the derivative
//! of Unsöld's theorem, `Σ_m |∇Y_l^m|² = l (l + 1) (2l + 1) / 4π`, independent of the direction.

mod common;

use common::{all_programs, directions};
use sfr_core::{Basis, Domain, Family};
use sfr_shader::{gradient_of, program_of};

/// Directions where every family's gradient is bounded: away from the poles (`e^{imφ}` has none there for the
/// families that normalize the azimuth) and, on the hemisphere, away from the horizon (`√z` factors).
fn regular(family: Family, d: &[f64; 3]) -> bool {
    let z = d[2];
    match family.domain() {
        Domain::Sphere => z.abs() < 0.98,
        Domain::UpperHemisphere => (0.05..0.98).contains(&z),
    }
}

fn normalize(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / n)
}

/// Two unit tangents at `d`.
fn tangents(d: [f64; 3]) -> [[f64; 3]; 2] {
    let a = if d[2].abs() < 0.9 {
        [0.0, 0.0, 1.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let cross = |u: [f64; 3], v: [f64; 3]| {
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    };
    let t1 = normalize(cross(d, a));
    [t1, cross(d, t1)]
}

#[test]
fn gradients_are_tangent_and_match_central_differences() {
    let dirs = directions(300);
    let mut checked = 0usize;
    for (family, degree) in all_programs() {
        let basis = Basis::new(family, degree).unwrap();
        let values = program_of(family, degree).unwrap().compile().unwrap();
        let gradient = gradient_of(family, degree).unwrap().compile().unwrap();
        let n = basis.len();
        assert_eq!(gradient_of(family, degree).unwrap().len, 4 * n);
        let (mut v, mut g) = (vec![0.0; n], vec![0.0; 4 * n]);
        let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
        for d in dirs.iter().filter(|d| regular(family, d)) {
            values.run_rounded(d, &|x| x, &mut v);
            gradient.run_rounded(d, &|x| x, &mut g);
            let h = 1e-5;
            for t in tangents(*d) {
                let at = |s: f64| normalize([0, 1, 2].map(|i| d[i] + s * t[i]));
                basis.eval_unit(at(h), &mut plus);
                basis.eval_unit(at(-h), &mut minus);
                for k in 0..n {
                    assert_eq!(
                        g[4 * k].to_bits(),
                        v[k].to_bits(),
                        "{family} {degree} value {k}"
                    );
                    let grad = [g[4 * k + 1], g[4 * k + 2], g[4 * k + 3]];
                    let size = grad.iter().map(|c| c * c).sum::<f64>().sqrt();
                    let radial: f64 = (0..3).map(|i| grad[i] * d[i]).sum();
                    assert!(
                        radial.abs() <= 1e-12 * size.max(1.0),
                        "{family} {degree} {k}: radial {radial}"
                    );
                    // the arc from at(-h) to at(h) is 2 atan(h) long
                    let fd = (plus[k] - minus[k]) / (2.0 * h.atan());
                    let along: f64 = (0..3).map(|i| grad[i] * t[i]).sum();
                    // truncation ~ h² f''' and cancellation ~ 1e-16 |f| / h, both below 1e-6 of max(1, |∇f|)
                    assert!(
                        (fd - along).abs() <= 1e-6 * size.max(1.0),
                        "{family} {degree} value {k} at {d:?}: gradient {along}, central difference {fd}"
                    );
                    checked += 1;
                }
            }
        }
    }
    eprintln!("{checked} directional derivatives checked");
}

#[test]
fn sh_gradients_satisfy_the_derivative_of_unsolds_theorem() {
    for degree in 0..=10u32 {
        let gradient = gradient_of(Family::Sh, degree).unwrap().compile().unwrap();
        let n = ((degree + 1) * (degree + 1)) as usize;
        let mut g = vec![0.0; 4 * n];
        // every direction, poles included: the SH programs are polynomials
        for d in directions(200) {
            gradient.run_rounded(&d, &|x| x, &mut g);
            for l in 0..=degree as usize {
                let band = (l * l..(l + 1) * (l + 1))
                    .map(|k| (1..4).map(|j| g[4 * k + j] * g[4 * k + j]).sum::<f64>())
                    .sum::<f64>();
                let want = (l * (l + 1) * (2 * l + 1)) as f64 / (4.0 * std::f64::consts::PI);
                assert!(
                    (band - want).abs() <= 1e-12 * want.max(1.0),
                    "degree {degree} band {l} at {d:?}: {band} vs {want}"
                );
            }
        }
    }
}
