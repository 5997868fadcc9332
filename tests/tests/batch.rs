//! Batched and fused kernels against the scalar generated code: every family, every generated degree (and
//! one runtime degree), every instruction set this CPU runs, every tail length of a block, poles and horizon.
//!
//! Agreement is measured in units of `eps · max_k |B_k(d)|` (the rounding unit of the largest value of the
//! basis at that direction): the SSE2 and portable levels round exactly like the scalar code (no
//! contraction: equal bits), AVX2 and AVX-512 contract `a · b ± c` into one rounding, which moves a value by a
//! few such units. The bound `FMA_UNITS` is 4x the largest deviation measured over these inputs.

use sfr_core::batch::{BLOCK, BatchError, UnitDirs, WeightedValues};
use sfr_core::{Basis, BasisBlocks, BatchLevel, Domain, Family, GENERATED_MAX_DEGREE};

/// Largest measured deviation of the contracted kernels over these inputs: 27 units (f32), 33 (f64); the test
/// prints it. 4x margin.
const FMA_UNITS: f64 = 128.0;

/// Pseudo-random unit directions of the domain, led by the poles and horizon points.
fn directions(domain: Domain, n: usize, seed: u64) -> Vec<[f64; 3]> {
    let s2 = std::f64::consts::FRAC_1_SQRT_2;
    let mut d: Vec<[f64; 3]> = vec![
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [-s2, s2, 0.0],
        [0.0, -1.0, 0.0],
        [1e-9, 0.0, (1.0f64 - 1e-18).sqrt()],
    ];
    if domain == Domain::Sphere {
        d.push([0.0, 0.0, -1.0]);
        d.push([s2, 0.0, -s2]);
    }
    let mut s = seed | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    while d.len() < n {
        let z = match domain {
            Domain::Sphere => 2.0 * next() - 1.0,
            Domain::UpperHemisphere => next(),
        };
        let phi = 2.0 * std::f64::consts::PI * next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        d.push([r * phi.cos(), r * phi.sin(), z]);
    }
    d.truncate(n);
    d
}

fn soa<T: Copy>(d: &[[f64; 3]], f: impl Fn(f64) -> T) -> [Vec<T>; 3] {
    [0, 1, 2].map(|c| d.iter().map(|v| f(v[c])).collect())
}

fn bases() -> Vec<Basis> {
    let mut v = Vec::new();
    for family in Family::ALL {
        match family.fixed_degree() {
            Some(d) => v.push(Basis::new(family, d).unwrap()),
            None => {
                for degree in 0..=GENERATED_MAX_DEGREE {
                    v.push(Basis::new(family, degree).unwrap());
                }
            }
        }
    }
    // beyond the generated degrees the batched calls fall back to the runtime recurrence
    v.push(Basis::new(Family::Sh, 12).unwrap());
    v.push(Basis::new(Family::Hsh, 11).unwrap());
    v
}

/// Deviation of `got` from `want` in units of `eps · max |want|`.
fn units(want: &[f64], got: &[f64], eps: f64) -> f64 {
    let scale = want
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    want.iter()
        .zip(got)
        .map(|(w, g)| {
            if w.to_bits() == g.to_bits() {
                0.0
            } else {
                (w - g).abs() / (eps * scale)
            }
        })
        .fold(0.0, f64::max)
}

fn allowed(level: BatchLevel, generated: bool) -> f64 {
    match level {
        _ if !generated => 0.0,
        BatchLevel::Portable | BatchLevel::Sse2 => 0.0,
        BatchLevel::Avx2 | BatchLevel::Avx512 => FMA_UNITS,
    }
}

#[test]
fn batched_evaluation_agrees_with_scalar_code_at_every_level_degree_and_tail() {
    let levels = BatchLevel::available();
    assert!(levels.contains(&BatchLevel::detect()));
    let mut worst = [0.0f64; 2];
    for basis in bases() {
        let n_fn = basis.len();
        // every tail length of the last block, plus several blocks
        let lengths: Vec<usize> = (0..=2 * BLOCK + 1).chain([100, 257]).collect();
        let all = directions(basis.domain(), 257, 7 + n_fn as u64);
        for &level in &levels {
            let b = basis.clone().at_batch_level(level).unwrap();
            assert_eq!(b.batch_level(), level);
            let tol = allowed(level, b.is_generated());
            let mut out64 = BasisBlocks::new();
            let mut out32 = BasisBlocks::new();
            for &n in &lengths {
                let d = &all[..n];
                let [x, y, z] = soa(d, |v| v);
                b.eval_batch(&UnitDirs::new(&x, &y, &z).unwrap(), &mut out64)
                    .unwrap();
                let [xf, yf, zf] = soa(d, |v| v as f32);
                b.eval_batch(&UnitDirs::new(&xf, &yf, &zf).unwrap(), &mut out32)
                    .unwrap();
                assert_eq!((out64.directions(), out64.functions()), (n, n_fn));
                assert_eq!(out64.rows().len(), n.div_ceil(BLOCK) * n_fn);
                let (mut want, mut got) = (vec![0.0; n_fn], vec![0.0; n_fn]);
                let (mut want32, mut got32) = (vec![0.0f32; n_fn], vec![0.0f32; n_fn]);
                for i in 0..n {
                    b.eval_unit(d[i], &mut want);
                    out64.direction_into(i, &mut got);
                    let u = units(&want, &got, f64::EPSILON);
                    worst[1] = worst[1].max(u);
                    assert!(
                        u <= tol,
                        "{} {} f64 {}: n {n} direction {i} {:?}: {u} units",
                        b.name(),
                        b.degree(),
                        level.name(),
                        d[i]
                    );
                    b.eval_unit_f32([xf[i], yf[i], zf[i]], &mut want32);
                    out32.direction_into(i, &mut got32);
                    let (w, g): (Vec<f64>, Vec<f64>) = want32
                        .iter()
                        .zip(&got32)
                        .map(|(&w, &g)| (f64::from(w), f64::from(g)))
                        .unzip();
                    let u = units(&w, &g, f64::from(f32::EPSILON));
                    worst[0] = worst[0].max(u);
                    assert!(
                        u <= tol,
                        "{} {} f32 {}: n {n} direction {i}: {u} units",
                        b.name(),
                        b.degree(),
                        level.name()
                    );
                    // every value is finite (poles and horizon included)
                    assert!(got.iter().chain(&w).all(|v| v.is_finite()));
                }
                // padding lanes of the last block hold the basis at (0, 0, 1)
                if n % BLOCK != 0 {
                    b.eval_unit([0.0, 0.0, 1.0], &mut want);
                    let last = n.div_ceil(BLOCK) - 1;
                    for (k, w) in want.iter().enumerate() {
                        let v = out64.rows()[last * n_fn + k].0[BLOCK - 1];
                        assert!((v - w).abs() <= 1e-12 * (1.0 + w.abs()));
                    }
                }
            }
        }
    }
    eprintln!(
        "largest deviation: f32 {:.2} units, f64 {:.2} units",
        worst[0], worst[1]
    );
}

#[test]
fn fused_reconstruction_and_projection_agree_with_the_materialized_values() {
    for basis in bases() {
        let n_fn = basis.len();
        for level in BatchLevel::available() {
            let b = basis.clone().at_batch_level(level).unwrap();
            for channels in [1usize, 2, 3, 4] {
                for n in [0usize, 1, 15, 16, 17, 63, 64, 65, 200, 2049] {
                    let d = directions(b.domain(), n, 11 + n as u64);
                    let [x, y, z] = soa(&d, |v| v);
                    let coef: Vec<f64> = (0..n_fn * channels)
                        .map(|i| ((i * 7919) % 13) as f64 / 13.0 - 0.4)
                        .collect();
                    let values: Vec<f64> = (0..n * channels)
                        .map(|i| ((i * 104_729) % 17) as f64 / 17.0)
                        .collect();
                    let weights: Vec<f64> = (0..n).map(|i| 1.0 + (i % 5) as f64).collect();
                    // the reference: materialize, then sum in f64 with the scalar code's values
                    let mut v = vec![0.0; n_fn];
                    let mut want_r = vec![0.0; n * channels];
                    let mut want_p = vec![0.0; n_fn * channels];
                    let mut bound_r = vec![0.0; n * channels];
                    let mut bound_p = vec![0.0; n_fn * channels];
                    for i in 0..n {
                        b.eval_unit(d[i], &mut v);
                        for c in 0..channels {
                            for k in 0..n_fn {
                                want_r[i * channels + c] += coef[k * channels + c] * v[k];
                                bound_r[i * channels + c] += (coef[k * channels + c] * v[k]).abs();
                                let wf = weights[i] * values[i * channels + c];
                                want_p[k * channels + c] += wf * v[k];
                                bound_p[k * channels + c] += (wf * v[k]).abs();
                            }
                        }
                    }
                    let mut got_r = vec![f64::NAN; n * channels];
                    b.reconstruct_batch(
                        &coef,
                        channels,
                        &UnitDirs::new(&x, &y, &z).unwrap(),
                        &mut got_r,
                    )
                    .unwrap();
                    let mut got_p = vec![0.0; n_fn * channels];
                    b.project_batch(
                        WeightedValues {
                            values: &values,
                            weights: &weights,
                            channels,
                        },
                        &UnitDirs::new(&x, &y, &z).unwrap(),
                        &mut got_p,
                    )
                    .unwrap();
                    // a sum of products in another order, over values a few units apart: within
                    // (terms + FMA_UNITS) eps of the sum of magnitudes
                    let terms = (n_fn.max(n) as f64) + FMA_UNITS;
                    for (i, ((w, g), m)) in want_r.iter().zip(&got_r).zip(&bound_r).enumerate() {
                        assert!(
                            (w - g).abs() <= terms * f64::EPSILON * m.max(1e-300),
                            "{} {} {} reconstruct C={channels} n={n} [{i}]: {w} vs {g}",
                            b.name(),
                            b.degree(),
                            level.name()
                        );
                    }
                    for (k, ((w, g), m)) in want_p.iter().zip(&got_p).zip(&bound_p).enumerate() {
                        assert!(
                            (w - g).abs() <= terms * f64::EPSILON * m.max(1e-300),
                            "{} {} {} project C={channels} n={n} [{k}]: {w} vs {g}",
                            b.name(),
                            b.degree(),
                            level.name()
                        );
                    }
                    // f32: the same within f32 rounding
                    let [xf, yf, zf] = soa(&d, |v| v as f32);
                    let coef32: Vec<f32> = coef.iter().map(|&c| c as f32).collect();
                    let mut got32 = vec![f32::NAN; n * channels];
                    b.reconstruct_batch(
                        &coef32,
                        channels,
                        &UnitDirs::new(&xf, &yf, &zf).unwrap(),
                        &mut got32,
                    )
                    .unwrap();
                    for (i, ((w, g), m)) in want_r.iter().zip(&got32).zip(&bound_r).enumerate() {
                        assert!(
                            (w - f64::from(*g)).abs() <= 1e-5 * m.max(1e-30) + 1e-6,
                            "{} {} {} f32 reconstruct C={channels} n={n} [{i}]: {w} vs {g}",
                            b.name(),
                            b.degree(),
                            level.name()
                        );
                    }
                    let v32: Vec<f32> = values.iter().map(|&v| v as f32).collect();
                    let w32: Vec<f32> = weights.iter().map(|&v| v as f32).collect();
                    let mut got_p32 = vec![0.0; n_fn * channels];
                    b.project_batch(
                        WeightedValues {
                            values: &v32,
                            weights: &w32,
                            channels,
                        },
                        &UnitDirs::new(&xf, &yf, &zf).unwrap(),
                        &mut got_p32,
                    )
                    .unwrap();
                    for (k, ((w, g), m)) in want_p.iter().zip(&got_p32).zip(&bound_p).enumerate() {
                        assert!(
                            (w - g).abs() <= 1e-5 * m.max(1e-30) + 1e-6,
                            "{} {} {} f32 project C={channels} n={n} [{k}]: {w} vs {g}",
                            b.name(),
                            b.degree(),
                            level.name()
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn projection_adds_to_the_sums_it_is_given() {
    let b = Basis::new(Family::Sh, 3).unwrap();
    let d = directions(Domain::Sphere, 40, 3);
    let [x, y, z] = soa(&d, |v| v);
    let (values, weights) = (vec![1.5; 40], vec![0.5; 40]);
    let mut once = vec![0.0; 16];
    b.project_batch(
        WeightedValues {
            values: &values,
            weights: &weights,
            channels: 1,
        },
        &UnitDirs::new(&x, &y, &z).unwrap(),
        &mut once,
    )
    .unwrap();
    let mut twice = once.clone();
    b.project_batch(
        WeightedValues {
            values: &values,
            weights: &weights,
            channels: 1,
        },
        &UnitDirs::new(&x, &y, &z).unwrap(),
        &mut twice,
    )
    .unwrap();
    for (a, t) in once.iter().zip(&twice) {
        assert!((2.0 * a - t).abs() <= 1e-14 * a.abs().max(1.0));
    }
}

#[test]
fn bad_batched_input_is_a_typed_error_and_writes_nothing() {
    use sfr_core::BasisError;
    let b = Basis::new(Family::Hsh, 2).unwrap();
    let mut out = BasisBlocks::new();
    let e = UnitDirs::new(&[0.0, 1.0], &[0.0], &[1.0, 0.0]).unwrap_err();
    assert!(matches!(e, BatchError::LengthMismatch { .. }), "{e}");
    let below = UnitDirs::new(&[0.0, 0.0], &[0.0, 0.0], &[1.0, -1.0]).unwrap();
    let e = b.eval_batch(&below, &mut out).unwrap_err();
    assert!(
        matches!(e, BatchError::BelowHorizon { index: 1, .. }),
        "{e}"
    );
    // the sphere takes it
    Basis::new(Family::Sh, 2)
        .unwrap()
        .eval_batch(&below, &mut BasisBlocks::new())
        .unwrap();
    let e = UnitDirs::new(&[0.0, f64::NAN], &[0.0, 0.0], &[1.0, 1.0]).unwrap_err();
    assert!(matches!(e, BatchError::NotUnit { index: 1, .. }), "{e}");
    let e = UnitDirs::new(&[0.5f32], &[0.0], &[0.5]).unwrap_err();
    assert!(e.to_string().contains("not a unit vector"), "{e}");
    // no clamping in batched calls: a hemispherical family needs z >= 0
    let e = b
        .eval_batch(&UnitDirs::new(&[1.0], &[0.0], &[-1e-9]).unwrap(), &mut out)
        .unwrap_err();
    assert!(
        matches!(e, BatchError::BelowHorizon { index: 0, .. }),
        "{e}"
    );
    assert_eq!(out.directions(), 0, "nothing written");
    // the fused calls check their lengths instead of panicking
    let up = UnitDirs::new(&[0.0, 0.6], &[0.0, 0.0], &[1.0, 0.8]).unwrap();
    let mut two = [f64::NAN; 2];
    let e = b
        .reconstruct_batch(&[1.0; 8], 1, &up, &mut two)
        .unwrap_err();
    assert!(
        matches!(
            e,
            BatchError::LengthMismatch {
                what: "coefficients",
                ..
            }
        ),
        "{e}"
    );
    let e = b
        .reconstruct_batch(&[1.0; 9], 1, &up, &mut [0.0; 3])
        .unwrap_err();
    assert!(
        matches!(e, BatchError::LengthMismatch { what: "out", .. }),
        "{e}"
    );
    let e = b.reconstruct_batch(&[], 0, &up, &mut two).unwrap_err();
    assert!(matches!(e, BatchError::BadChannelCount(0)), "{e}");
    assert!(two.iter().all(|v| v.is_nan()), "nothing written");
    let samples = WeightedValues {
        values: &[1.0, 2.0],
        weights: &[1.0],
        channels: 1,
    };
    let mut sums = [0.0; 9];
    let e = b.project_batch(samples, &up, &mut sums).unwrap_err();
    assert!(
        matches!(
            e,
            BatchError::LengthMismatch {
                what: "weights",
                ..
            }
        ),
        "{e}"
    );
    let e = b
        .project_batch(
            WeightedValues {
                values: &[1.0, 2.0],
                weights: &[1.0, 1.0],
                channels: 1,
            },
            &below,
            &mut sums,
        )
        .unwrap_err();
    assert!(
        matches!(e, BatchError::BelowHorizon { index: 1, .. }),
        "{e}"
    );
    assert_eq!(sums, [0.0; 9], "nothing added");
    // a level this build or CPU lacks is refused
    let missing = [
        BatchLevel::Portable,
        BatchLevel::Sse2,
        BatchLevel::Avx2,
        BatchLevel::Avx512,
    ]
    .into_iter()
    .find(|l| !BatchLevel::available().contains(l))
    .expect("no build has every level (portable exists only off x86-64)");
    let e = b.clone().at_batch_level(missing).unwrap_err();
    assert!(matches!(e, BasisError::BatchLevelUnavailable(_)), "{e}");
    // empty input is fine
    b.eval_batch(&UnitDirs::<f64>::new(&[], &[], &[]).unwrap(), &mut out)
        .unwrap();
    assert_eq!(out.rows().len(), 0);
}
