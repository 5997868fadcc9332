//! Generated code and runtime recurrences against the independent mpmath reference values
//! (`scripts/reference_values.py`), and against each other.

mod common;

use common::{REFERENCE_FAMILIES, directions, reference, tol};
use sfr_core::recurrence::Recurrence;
use sfr_core::{Basis, Family};

/// Largest absolute difference and where it occurs.
fn worst(a: &[f64], b: &[f64]) -> (f64, usize) {
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| ((x - y).abs(), i))
        .fold((0.0, 0), |w, c| if c.0 > w.0 { c } else { w })
}

#[test]
fn generated_f64_matches_reference_for_every_family_and_degree() {
    for family in REFERENCE_FAMILIES {
        let r = reference(family.name());
        for degree in 0..=sfr_core::GENERATED_MAX_DEGREE {
            let basis = Basis::new(family, degree).unwrap();
            let n = basis.len();
            assert_eq!(
                &r.index[..n],
                basis.indices().collect::<Vec<_>>().as_slice(),
                "{family} index order"
            );
            let mut out = vec![0.0; n];
            for (d, want) in r.directions.iter().zip(&r.values) {
                basis.eval(*d, &mut out).unwrap();
                let (err, i) = worst(&out, &want[..n]);
                assert!(
                    err <= tol::F64_ABS,
                    "{family} L={degree} at {d:?}: {:?} off by {err:e}",
                    basis.lm(i)
                );
            }
        }
    }
}

#[test]
fn generated_f32_matches_reference_for_every_family_and_degree() {
    for family in REFERENCE_FAMILIES {
        let r = reference(family.name());
        for degree in 0..=sfr_core::GENERATED_MAX_DEGREE {
            let basis = Basis::new(family, degree).unwrap();
            let n = basis.len();
            let mut out = vec![0.0f32; n];
            for (d, want) in r.directions.iter().zip(&r.values) {
                // evaluate exactly at the f32-rounded direction the reference... the reference is at the f64
                // direction; rounding it to f32 moves it by 6e-8, which the tolerance covers.
                basis.eval_f32(d.map(|c| c as f32), &mut out).unwrap();
                let got: Vec<f64> = out.iter().map(|&v| f64::from(v)).collect();
                let (err, i) = worst(&got, &want[..n]);
                assert!(
                    err <= tol::F32_ABS,
                    "{family} L={degree} f32 at {d:?}: {:?} off by {err:e}",
                    basis.lm(i)
                );
            }
        }
    }
}

#[test]
fn runtime_recurrence_matches_reference_to_degree_12() {
    for family in REFERENCE_FAMILIES {
        let r = reference(family.name());
        let rec = Recurrence::new(family, 12);
        let mut out = vec![0.0; rec.len()];
        assert_eq!(rec.len(), r.index.len());
        for (d, want) in r.directions.iter().zip(&r.values) {
            let d = sfr_core::direction_in_domain(family, *d).unwrap();
            rec.eval(d, &mut out);
            let (err, i) = worst(&out, want);
            assert!(
                err <= tol::F64_ABS,
                "{family} runtime at {d:?}: {:?} off by {err:e}",
                r.index[i]
            );
        }
    }
}

#[test]
fn generated_and_runtime_agree_at_random_directions() {
    for family in sfr_core::Family::ALL {
        let degrees: Vec<u32> = match family.fixed_degree() {
            Some(d) => vec![d],
            None => (0..=sfr_core::GENERATED_MAX_DEGREE).collect(),
        };
        for degree in degrees {
            let basis = Basis::new(family, degree).unwrap();
            let rec = Recurrence::new(family, degree);
            let (mut a, mut b) = (vec![0.0; basis.len()], vec![0.0; rec.len()]);
            for d in directions(family.domain(), 200, u64::from(degree) + 7) {
                basis.eval(d, &mut a).unwrap();
                rec.eval(d, &mut b);
                let (err, i) = worst(&a, &b);
                assert!(
                    err <= tol::GENERATED_VS_RUNTIME,
                    "{family} L={degree} at {d:?}: {:?} off by {err:e}",
                    basis.lm(i)
                );
            }
        }
    }
}

#[test]
fn h4_and_h6_are_the_original_subsets_of_hbasis() {
    let full = Basis::new(Family::HBasis, 2).unwrap();
    for (family, picks) in [
        (Family::H4, vec![(0, 0), (1, -1), (1, 0), (1, 1)]),
        (
            Family::H6,
            vec![(0, 0), (1, -1), (1, 0), (1, 1), (2, -2), (2, 2)],
        ),
    ] {
        let basis = Basis::new(family, family.fixed_degree().unwrap()).unwrap();
        assert_eq!(basis.indices().collect::<Vec<_>>(), picks);
        let (mut a, mut b) = (vec![0.0; basis.len()], vec![0.0; full.len()]);
        for d in directions(family.domain(), 50, 3) {
            basis.eval(d, &mut a).unwrap();
            full.eval(d, &mut b).unwrap();
            for (i, &(l, m)) in picks.iter().enumerate() {
                assert!(
                    (a[i] - b[full.index_of(l, m).unwrap()]).abs() < 1e-15,
                    "{family} ({l}, {m})"
                );
            }
        }
    }
}

#[test]
fn dispatched_kernels_are_bit_identical_to_portable_ones() {
    // The AVX2 + FMA copies are the same code compiled for wider registers; Rust never contracts a * b + c
    // into an FMA, so the results must agree bit for bit.
    for family in sfr_core::Family::ALL {
        let degrees: Vec<u32> = match family.fixed_degree() {
            Some(d) => vec![d],
            None => (0..=sfr_core::GENERATED_MAX_DEGREE).collect(),
        };
        for degree in degrees {
            let fast = Basis::new(family, degree).unwrap();
            let base = fast
                .clone()
                .at_batch_level(sfr_core::BatchLevel::baseline())
                .unwrap();
            assert_eq!(base.batch_level(), sfr_core::BatchLevel::baseline());
            let (mut a, mut b) = (vec![0.0; fast.len()], vec![0.0; fast.len()]);
            let (mut a32, mut b32) = (vec![0.0f32; fast.len()], vec![0.0f32; fast.len()]);
            for d in directions(family.domain(), 64, 11) {
                fast.eval(d, &mut a).unwrap();
                base.eval(d, &mut b).unwrap();
                assert!(
                    a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{family} L={degree} f64"
                );
                let d32 = d.map(|c| c as f32);
                fast.eval_f32(d32, &mut a32).unwrap();
                base.eval_f32(d32, &mut b32).unwrap();
                assert!(
                    a32.iter()
                        .zip(&b32)
                        .all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{family} L={degree} f32"
                );
            }
        }
    }
}
