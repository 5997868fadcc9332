//! The generated programs compute the bases: run on the CPU by `sfr_shader`'s interpreter (every operation
//! rounded to the shader's precision), they agree with sfr-core's evaluators for all 79 programs (7 families at degrees 0..=10, `h4` and `h6`).

mod common;

use common::{all_programs, directions};
use sfr_core::{Basis, Domain};
use sfr_shader::{BasisShader, Lang, Precision, round_f16};

/// Unit directions on the family's domain (z >= 0 for the hemispherical ones).
fn in_domain(family: sfr_core::Family, d: &[f64; 3]) -> bool {
    family.domain() == Domain::Sphere || d[2] >= 0.0
}

/// The program alone, in f32, at unit f32 directions, against `Basis::eval_unit_f32` (the generated Rust f32
/// code): the same constants and the same operations in the same order, so the same bits.
#[test]
fn f32_programs_are_bit_identical_to_the_rust_f32_evaluators() {
    let dirs = directions(2000);
    let mut values = 0usize;
    for (family, degree) in all_programs() {
        let basis = Basis::new(family, degree).unwrap();
        let program = sfr_shader::program_of(family, degree)
            .unwrap()
            .compile()
            .unwrap();
        let n = basis.len();
        let (mut want, mut got) = (vec![0.0f32; n], vec![0.0f32; n]);
        for d in &dirs {
            if !in_domain(family, d) {
                continue;
            }
            let d32 = d.map(|c| c as f32);
            let d = *d;
            basis.eval_unit_f32(d32, &mut want);
            program.run_f32(d32, &mut got);
            for i in 0..n {
                assert_eq!(
                    got[i].to_bits(),
                    want[i].to_bits(),
                    "{family} {degree} index {i} at {d:?}: program {} vs Rust {}",
                    got[i],
                    want[i]
                );
            }
            values += n;
        }
    }
    eprintln!("{values} f32 values compared bit for bit");
}

/// The same in f64 (no rounding beyond f64's own) against `Basis::eval_unit` (the generated Rust f64 code).
#[test]
fn f64_programs_are_bit_identical_to_the_rust_f64_evaluators() {
    let dirs = directions(500);
    for (family, degree) in all_programs() {
        let basis = Basis::new(family, degree).unwrap();
        let program = sfr_shader::program_of(family, degree)
            .unwrap()
            .compile()
            .unwrap();
        let n = basis.len();
        let (mut want, mut got) = (vec![0.0; n], vec![0.0; n]);
        for d in dirs.iter().filter(|d| in_domain(family, d)) {
            basis.eval_unit(*d, &mut want);
            program.run_rounded(d, &|v| v, &mut got);
            for i in 0..n {
                assert_eq!(
                    got[i].to_bits(),
                    want[i].to_bits(),
                    "{family} {degree} {i} {d:?}"
                );
            }
        }
    }
}

/// The whole emitted function (direction preamble included) at f32, from directions that are not unit
/// (lengths 0.37 to 3.1). Two exact properties: the preamble's `x, y, z` are within 2 ulps (of 1) of the
/// f64-normalized direction, and the function's values are bit for bit `Basis::eval_unit_f32` at the
/// preamble's `x, y, z`. End to end against `Basis::eval_f32` (normalized in f64) the error is then that of
/// moving the direction by about an ulp: bounded by the gradient, at most about 2 L² times the largest value
/// for a degree-L polynomial in `2z - 1` (Markov's inequality); asserted within `4 L² + 8` ulps of the
/// largest value at that direction, printed per family at its highest degree.
#[test]
fn emitted_functions_agree_with_eval_f32_at_unnormalized_directions() {
    let dirs = directions(1500);
    let mut worst_all = 0.0f64;
    for (family, degree) in all_programs() {
        let basis = Basis::new(family, degree).unwrap();
        let shader = BasisShader::new(family, degree, Lang::Wgsl, Precision::F32).unwrap();
        let (cpu, direction) = (shader.cpu().unwrap(), shader.cpu_direction().unwrap());
        let n = basis.len();
        let (mut want, mut got, mut exact) = (vec![0.0f32; n], vec![0.0f64; n], vec![0.0f32; n]);
        let mut unit = [0.0f64; 3];
        let mut worst = 0.0f64;
        for (k, d) in dirs.iter().enumerate() {
            let scale = 0.37 + 2.73 * ((k * 37 % 101) as f64 / 100.0);
            let input = d.map(|c| (c * scale) as f32);
            if basis.eval_f32(input, &mut want).is_err() {
                continue;
            }
            let f32r = |v: f64| v as f32 as f64;
            cpu.run_rounded(&input.map(f64::from), &f32r, &mut got);
            direction.run_rounded(&input.map(f64::from), &f32r, &mut unit);
            let norm = input
                .map(f64::from)
                .iter()
                .map(|c| c * c)
                .sum::<f64>()
                .sqrt();
            for c in 0..3 {
                let e = (unit[c] - f64::from(input[c]) / norm).abs();
                assert!(
                    e <= 2.0 * f64::from(f32::EPSILON),
                    "{family}: preamble {c} off by {e}"
                );
            }
            basis.eval_unit_f32(unit.map(|c| c as f32), &mut exact);
            let top = want.iter().fold(0.0f32, |m, v| m.max(v.abs())) as f64;
            for i in 0..n {
                assert_eq!(got[i] as f32, exact[i], "{family} {degree} {i}");
                let e = (got[i] - f64::from(want[i])).abs() / (top * f64::from(f32::EPSILON));
                worst = worst.max(e);
            }
        }
        let bound = 4.0 * f64::from(degree * degree) + 8.0;
        assert!(
            worst <= bound,
            "{family} {degree}: {worst} ulps of the largest value"
        );
        if degree == 10 || family.fixed_degree() == Some(degree) {
            eprintln!("{family} {degree}: largest error {worst:.1} ulps of the largest value");
        }
        worst_all = worst_all.max(worst);
    }
    eprintln!("largest over all programs: {worst_all:.1} ulps");
}

/// Below the horizon a hemispherical family is evaluated at the horizon direction of the same azimuth, and
/// straight down (and the zero vector) at +x: finite values, never NaN.
#[test]
fn hemispherical_functions_below_the_horizon() {
    for (family, degree) in all_programs() {
        if family.domain() != Domain::UpperHemisphere {
            continue;
        }
        let shader = BasisShader::new(family, degree, Lang::Wgsl, Precision::F32).unwrap();
        let cpu = shader.cpu().unwrap();
        let n = shader.len();
        let f32r = |v: f64| v as f32 as f64;
        let (mut below, mut horizon) = (vec![0.0; n], vec![0.0; n]);
        cpu.run_rounded(&[0.3, -0.4, -0.6], &f32r, &mut below);
        cpu.run_rounded(&[0.6, -0.8, 0.0], &f32r, &mut horizon);
        for i in 0..n {
            assert!(
                (below[i] - horizon[i]).abs() <= 1e-6 * (1.0 + horizon[i].abs()),
                "{family} {degree} {i}"
            );
        }
        let mut x = vec![0.0; n];
        for d in [[0.0, 0.0, -1.0], [0.0, 0.0, 0.0]] {
            cpu.run_rounded(&d, &f32r, &mut below);
            cpu.run_rounded(&[1.0, 0.0, 0.0], &f32r, &mut x);
            assert_eq!(below, x, "{family} {degree} at {d:?}");
        }
    }
}

/// f16 arithmetic (every constant and operation rounded to binary16) against the f64 evaluators: printed
/// per family at degrees 2, 4 and 10 as the largest error relative to the largest basis value over all directions. Asserted to
/// stay finite (no constant or intermediate overflows f16) and within `8 u (L + 1)²` of the largest value
/// (`u = 2^-11`, f16's unit roundoff; a recurrence of L steps over (L + 1)² functions, loosely).
#[test]
fn f16_error_is_measured() {
    let dirs = directions(1000);
    for (family, degree) in all_programs() {
        let basis = Basis::new(family, degree).unwrap();
        let cpu = BasisShader::new(family, degree, Lang::Wgsl, Precision::F16)
            .unwrap()
            .cpu()
            .unwrap();
        let n = basis.len();
        let (mut want, mut got) = (vec![0.0; n], vec![0.0; n]);
        // the largest |value| over all directions: f16's subnormal z near the horizon is a quantization of
        // the input, large relative to values that are themselves tiny there
        let (mut worst, mut top) = (0.0f64, 0.0f64);
        for d in dirs.iter().filter(|d| in_domain(family, d)) {
            // makhotkin-modified's e^{imφ} = (x + iy)^m / |x + iy|^m: x² + y² below f16's smallest normal
            // (2^-14, sin θ < 0.008) loses its bits; docs/SHADERS.md states the limitation
            if family == sfr_core::Family::MakhotkinModified
                && d[0] * d[0] + d[1] * d[1] < 2f64.powi(-14)
            {
                continue;
            }
            basis.eval_unit(*d, &mut want);
            cpu.run_rounded(d, &round_f16, &mut got);
            for i in 0..n {
                assert!(
                    got[i].is_finite(),
                    "{family} {degree}: f16 value {i} at {d:?} is {}",
                    got[i]
                );
                worst = worst.max((got[i] - want[i]).abs());
                top = top.max(want[i].abs());
            }
        }
        let worst = worst / top;
        if [2, 4, 10].contains(&degree) || family.fixed_degree().is_some() {
            eprintln!(
                "f16 {family} {degree}: largest error {:.2e} of the largest value",
                worst
            );
        }
        let bound = 8.0 * 2f64.powi(-11) * f64::from((degree + 1) * (degree + 1));
        assert!(
            worst <= bound,
            "{family} {degree}: f16 error {worst} > {bound}"
        );
    }
}
