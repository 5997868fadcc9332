//! Batched mixture evaluation (`MixtureBatch`) against the scalar `Mixture::value`, at every batch level this
//! CPU runs, in `f32` and `f64`, for every lobe kind; the shared `exp`/`ln` against `std`.
//!
//! Tolerance of a direction `d` (precision `eps`: 2.2e-16 or 1.2e-7), the sum of
//! - arithmetic: `Σ_i scale w_i p_i(d) · 64 eps (1 + |ln C_i| + |ln p_i(d)|)`: the kernel forms each
//!   log-density `ln C_i + (terms)` in the working precision, so its absolute error is a few eps of the
//!   magnitudes involved (`|terms| <= |ln C_i| + |ln p_i|`), and `exp` turns an absolute error of the
//!   log into a relative one of the value (exp and ln themselves: a few eps, tested below);
//! - input sensitivity: 4 × the largest change of the exact value when `d` moves by `8 eps` along a
//!   coordinate axis. The kernel works with the lobe frames and the direction rounded to the working
//!   precision, and its local coordinates carry errors of a few eps of `|d| = 1`; a sharp lobe (vMF κ = 1e6,
//!   Beckmann λ = 1e-3) magnifies them by `|∇ ln p| ~ κ sin θ`. In `f32` that is up to ~1e-3 relative at
//!   κ = 1e6 — what the `f32` inputs themselves resolve — and ~1e-12 in `f64`;
//! - the horizon: where a hemispherical lobe's local `z` is within `16 eps` of 0, either side may be taken
//!   (a cosine lobe of small exponent is discontinuous there), so that lobe's value just above the horizon;
//! - a floor: `scale · 1e-300` (`f64`), `scale · 1e-35` (`f32`): `exp` gives 0 below `e^-708` (`e^-87`).

use sfr_core::BatchLevel;
use sfr_core::expln;
use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_core::mixture::{Mixture, MixtureBatch, MixtureBatchError};

use sfr_core::rng::SplitMix64 as Rng;

fn norm(d: [f64; 3]) -> [f64; 3] {
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    d.map(|v| v / n)
}

fn add(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Sharpness values spanning each kind's range, its ends included.
fn grid(kind: LobeKind) -> Vec<f64> {
    match kind {
        LobeKind::Beckmann => vec![1e-3, 1e-2, 0.1, 0.5, 1.0, 3.0, 10.0, 100.0],
        LobeKind::BeckmannAniso => vec![1e-4, 1e-2, 1.0, 30.0, 1e4, 1e6],
        _ => vec![0.0, 1e-9, 1e-3, 0.5, 1.0, 7.0, 100.0, 1e4, 1e6],
    }
}

fn random_lobe(kind: LobeKind, rng: &mut Rng, sharpness: [f64; 2]) -> Lobe {
    let frame = loop {
        if let Ok(f) = Frame::new(rng.unit_vector(), rng.unit_vector()) {
            break f;
        }
    };
    Lobe::new(kind, frame, sharpness).expect("valid lobe")
}

/// Mixtures of 1, 4 and 16 lobes: every grid value (pair, anisotropic) in one-lobe mixtures, random ones
/// (grid ends included) in the larger ones.
fn mixtures(kind: LobeKind, rng: &mut Rng) -> Vec<Mixture> {
    let g = grid(kind);
    let mut out = Vec::new();
    let pick = |rng: &mut Rng| g[(rng.next_u64() % g.len() as u64) as usize];
    for (i, &a) in g.iter().enumerate() {
        let b = if kind.is_anisotropic() {
            g[(i + 2) % g.len()]
        } else {
            a
        };
        let l = random_lobe(kind, rng, [a, b]);
        out.push(Mixture::new(kind, vec![1.0], vec![l], 1.5).expect("mixture"));
    }
    for k in [4usize, 16] {
        for _ in 0..3 {
            let lobes: Vec<Lobe> = (0..k)
                .map(|j| {
                    let s = match j {
                        0 => [g[0], g[0]],
                        1 => [g[g.len() - 1], g[g.len() - 1]],
                        2 => [g[0], g[g.len() - 1]],
                        _ => [pick(rng), pick(rng)],
                    };
                    random_lobe(kind, rng, s)
                })
                .collect();
            let mut w: Vec<f64> = (0..k).map(|_| 0.1 + rng.uniform()).collect();
            let sum: f64 = w.iter().sum();
            w.iter_mut().for_each(|v| *v /= sum);
            out.push(Mixture::new(kind, w, lobes, 0.5 + 3.0 * rng.uniform()).expect("mixture"));
        }
    }
    out
}

/// Test directions: the coordinate poles, each lobe's axis and its opposite, directions at `k/√s` from the
/// axis, on the horizon (tangent, bitangent, their bisector), just above and below it, and random ones.
fn directions(m: &Mixture, rng: &mut Rng) -> Vec<[f64; 3]> {
    let mut d = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    for l in &m.lobes {
        let f = l.frame;
        let s = l.sharpness[0].max(l.sharpness[1]).max(1e-6);
        let s = if l.kind == LobeKind::Beckmann {
            1.0 / (s * s)
        } else {
            s
        };
        d.push(f.axis);
        d.push(f.axis.map(|v| -v));
        for k in [0.3, 1.0, 3.0] {
            let t = (k / s.sqrt()).min(3.0);
            let (sp, cp) = (2.0 * std::f64::consts::PI * rng.uniform()).sin_cos();
            d.push(f.to_world([t.sin() * cp, t.sin() * sp, t.cos()]));
        }
        d.push(f.tangent);
        d.push(f.bitangent);
        d.push(norm(add(f.tangent, f.bitangent, 1.0)));
        for e in [1e-3, -1e-3, 1e-7, -1e-7] {
            d.push(norm(add(f.tangent, f.axis, e)));
        }
    }
    for _ in 0..64 {
        d.push(rng.unit_vector());
    }
    d
}

/// The tolerance of the header at `d` (already in the input precision, as f64).
fn tolerance(m: &Mixture, d: [f64; 3], eps: f64) -> f64 {
    let dn = norm(d);
    let reference = m.value(d);
    let mut tol = 0.0;
    for (w, l) in m.weights.iter().zip(&m.lobes) {
        let lp = l.ln_pdf(d);
        if lp > f64::NEG_INFINITY {
            tol +=
                m.scale * w * lp.exp() * 64.0 * eps * (1.0 + l.ln_normalization().abs() + lp.abs());
        }
        if l.kind.is_hemispherical() && dot(dn, l.frame.axis).abs() <= 16.0 * eps {
            tol += m.scale * w * l.pdf(add(dn, l.frame.axis, 32.0 * eps));
        }
    }
    let mut spread: f64 = 0.0;
    for k in 0..3 {
        for s in [-1.0, 1.0] {
            let mut e = [0.0; 3];
            e[k] = s * 8.0 * eps;
            spread = spread.max((m.value(add(d, e, 1.0)) - reference).abs());
        }
    }
    let floor = m.scale * if eps > 1e-10 { 1e-35 } else { 1e-300 };
    tol + 4.0 * spread + floor
}

/// Checks `batch` (f64 and f32) against `m.value` at `dirs`; returns the largest error / tolerance.
fn check(m: &Mixture, batch: &MixtureBatch, dirs: &[[f64; 3]], scale_input: f64) -> f64 {
    let mut worst: f64 = 0.0;
    let n = dirs.len();
    let [x, y, z] = [0, 1, 2].map(|k| {
        dirs.iter()
            .map(|d| d[k] * scale_input)
            .collect::<Vec<f64>>()
    });
    let mut out = vec![f64::NAN; n];
    batch.value_batch(&x, &y, &z, &mut out).expect("valid");
    for i in 0..n {
        let d = [x[i], y[i], z[i]];
        let (v, r) = (out[i], m.value(d));
        let tol = tolerance(m, d, f64::EPSILON);
        assert!(
            (v - r).abs() <= tol,
            "{} f64 {}: d = {d:?}: batched {v:e}, scalar {r:e}, tolerance {tol:e}\n{m:?}",
            m.kind,
            batch.batch_level().name()
        );
        worst = worst.max((v - r).abs() / tol);
    }
    let [x, y, z] = [x, y, z].map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
    let mut out = vec![f32::NAN; n];
    batch.value_batch(&x, &y, &z, &mut out).expect("valid");
    for i in 0..n {
        let d = [x[i], y[i], z[i]].map(f64::from);
        let (v, r) = (f64::from(out[i]), m.value(d));
        let tol = tolerance(m, d, f64::from(f32::EPSILON));
        assert!(
            (v - r).abs() <= tol,
            "{} f32 {}: d = {d:?}: batched {v:e}, scalar {r:e}, tolerance {tol:e}\n{m:?}",
            m.kind,
            batch.batch_level().name()
        );
        worst = worst.max((v - r).abs() / tol);
    }
    worst
}

#[test]
fn batched_equals_scalar_for_every_kind_level_and_precision() {
    let mut rng = Rng::new(7);
    let levels = BatchLevel::available();
    for kind in LobeKind::ALL {
        let mut worst: f64 = 0.0;
        for m in mixtures(kind, &mut rng) {
            let dirs = directions(&m, &mut rng);
            for &level in &levels {
                let batch = m.prepared_batch().at_batch_level(level).expect("available");
                assert_eq!(batch.kind(), kind);
                worst = worst.max(check(&m, &batch, &dirs, 1.0));
            }
            // non-unit directions are normalized
            worst = worst.max(check(&m, &m.prepared_batch(), &dirs, 3.0));
        }
        println!("{kind}: largest error / tolerance {worst:.3}");
    }
}

#[test]
fn exponent_zero_cosine_lobes_include_their_horizon() {
    // the scalar code: C at z == 0 for exponent 0, -inf (value 0) for a positive exponent
    let f = Frame::from_axis([0.0, 0.0, 1.0]);
    let (x, y, z) = ([1.0f64, 0.0], [0.0, 0.0], [0.0, -1.0]);
    for (kind, s) in [
        (LobeKind::Cosine, [0.0, 0.0]),
        (LobeKind::Cosine, [2.0, 2.0]),
        (LobeKind::CosineAniso, [0.0, 0.0]),
        (LobeKind::CosineAniso, [0.0, 5.0]),
        (LobeKind::CosineAniso, [5.0, 0.0]),
    ] {
        let m = Mixture::new(kind, vec![1.0], vec![Lobe::new(kind, f, s).unwrap()], 1.0).unwrap();
        for level in BatchLevel::available() {
            let b = m.prepared_batch().at_batch_level(level).unwrap();
            let mut out = [f64::NAN; 2];
            b.value_batch(&x, &y, &z, &mut out).unwrap();
            let want = [m.value([1.0, 0.0, 0.0]), m.value([0.0, 0.0, -1.0])];
            assert_eq!(want[1], 0.0);
            assert!(
                (out[0] - want[0]).abs() <= 1e-15 * want[0],
                "{kind} {s:?}: {out:?} {want:?}"
            );
            assert_eq!(out[1], 0.0);
            let mut out32 = [f32::NAN; 2];
            let (x, y, z) = ([1.0f32, 0.0], [0.0f32, 0.0], [0.0f32, -1.0]);
            b.value_batch(&x, &y, &z, &mut out32).unwrap();
            assert!((f64::from(out32[0]) - want[0]).abs() <= 1e-6 * want[0]);
            assert_eq!(out32[1], 0.0);
        }
    }
}

#[test]
fn every_length_and_tail() {
    let mut rng = Rng::new(11);
    for kind in LobeKind::ALL {
        let m = &mixtures(kind, &mut rng)[grid(kind).len() + 1]; // 4 lobes
        let dirs: Vec<[f64; 3]> = (0..200).map(|_| rng.unit_vector()).collect();
        for level in BatchLevel::available() {
            let b = m.prepared_batch().at_batch_level(level).unwrap();
            for n in (0..=70).chain([127, 128, 129, 200]) {
                let d = &dirs[..n];
                let [x, y, z] = [0, 1, 2].map(|k| d.iter().map(|v| v[k]).collect::<Vec<f64>>());
                let mut out = vec![-7.0; n + 3];
                b.value_batch(&x, &y, &z, &mut out).unwrap();
                for i in 0..n {
                    let r = m.value(d[i]);
                    assert!(
                        (out[i] - r).abs() <= tolerance(m, d[i], f64::EPSILON),
                        "{kind} n = {n}"
                    );
                }
                assert_eq!(&out[n..], &[-7.0; 3], "past the end untouched");
                let [x, y, z] =
                    [x, y, z].map(|v| v.iter().map(|&c| c as f32).collect::<Vec<f32>>());
                let mut out = vec![-7.0f32; n + 1];
                b.value_batch(&x, &y, &z, &mut out).unwrap();
                for i in 0..n {
                    let di = [x[i], y[i], z[i]].map(f64::from);
                    let tol = tolerance(m, di, f64::from(f32::EPSILON));
                    assert!(
                        (f64::from(out[i]) - m.value(di)).abs() <= tol,
                        "{kind} f32 n = {n}"
                    );
                }
                assert_eq!(out[n], -7.0);
            }
        }
    }
}

#[test]
fn errors_are_typed_and_write_nothing() {
    let mut rng = Rng::new(3);
    let m = &mixtures(LobeKind::Vmf, &mut rng)[0];
    let b = m.prepared_batch();
    let mut out = [5.0f64; 4];
    let e = b.value_batch(&[0.0; 3], &[0.0; 2], &[1.0; 3], &mut out);
    assert!(matches!(
        e,
        Err(MixtureBatchError::LengthMismatch {
            expected: 3,
            got: 2,
            ..
        })
    ));
    let e = b.value_batch(&[0.0; 3], &[0.0; 3], &[1.0; 2], &mut out);
    assert!(matches!(
        e,
        Err(MixtureBatchError::LengthMismatch {
            expected: 3,
            got: 2,
            ..
        })
    ));
    let e = b.value_batch(&[0.0; 5], &[0.0; 5], &[1.0; 5], &mut out);
    assert_eq!(
        e,
        Err(MixtureBatchError::OutputTooShort { needed: 5, got: 4 })
    );
    let e = b.value_batch(
        &[0.0, 0.0, 0.0],
        &[0.0, 0.0, 0.0],
        &[1.0, 0.0, 1.0],
        &mut out,
    );
    assert_eq!(e, Err(MixtureBatchError::ZeroDirection { index: 1 }));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let e = b.value_batch(&[0.0, bad], &[0.0, 0.0], &[1.0, 1.0], &mut out);
        assert!(matches!(
            e,
            Err(MixtureBatchError::NonFiniteDirection { index: 1, .. })
        ));
    }
    assert_eq!(out, [5.0; 4], "nothing written on error");
    let mut out32 = [5.0f32; 2];
    let e = b.value_batch(&[0.0f32, f32::NAN], &[0.0, 0.0], &[1.0, 1.0], &mut out32);
    assert!(matches!(
        e,
        Err(MixtureBatchError::NonFiniteDirection { index: 1, .. })
    ));
    let e = b.value_batch(&[0.0f32, 0.0], &[0.0, 0.0], &[0.0, 1.0], &mut out32);
    assert_eq!(e, Err(MixtureBatchError::ZeroDirection { index: 0 }));
    assert_eq!(out32, [5.0; 2]);
    // a bad or non-unit direction anywhere in a long call (the vector part of the check and its tail)
    for level in BatchLevel::available() {
        let b = m.prepared_batch().at_batch_level(level).unwrap();
        for at in [0, 5, 17, 38, 39] {
            let (mut x, y, mut z) = (vec![0.0f64; 40], vec![0.0f64; 40], vec![1.0f64; 40]);
            let mut out = vec![5.0; 40];
            z[at] = 0.0;
            let e = b.value_batch(&x, &y, &z, &mut out);
            assert_eq!(e, Err(MixtureBatchError::ZeroDirection { index: at }));
            x[at] = f64::NAN;
            let e = b.value_batch(&x, &y, &z, &mut out);
            assert!(
                matches!(e, Err(MixtureBatchError::NonFiniteDirection { index, .. }) if index == at)
            );
            assert!(out.iter().all(|&v| v == 5.0));
            x[at] = 0.0;
            z[at] = 1.0 + 1e-9; // non-unit beyond 1e-12 in f64: normalized
            b.value_batch(&x, &y, &z, &mut out).unwrap();
            let want = m.value([0.0, 0.0, 1.0]);
            assert!(
                out.iter().all(|&v| (v - want).abs() <= 1e-13 * want),
                "{level:?} {at}"
            );
            let (xf, yf, mut zf) = (vec![0.0f32; 40], vec![0.0f32; 40], vec![1.0f32; 40]);
            let mut outf = vec![5.0f32; 40];
            zf[at] = f32::INFINITY;
            let e = b.value_batch(&xf, &yf, &zf, &mut outf);
            assert!(
                matches!(e, Err(MixtureBatchError::NonFiniteDirection { index, .. }) if index == at)
            );
            zf[at] = 2.0;
            b.value_batch(&xf, &yf, &zf, &mut outf).unwrap();
            assert!(
                outf.iter()
                    .all(|&v| (f64::from(v) - want).abs() <= 1e-5 * want)
            );
        }
    }
    // tiny and huge finite directions are normalized, not errors
    let (x, y, z) = ([1e-200, 0.0], [0.0, 1e200], [1e-200, 1e200]);
    b.value_batch(&x, &y, &z, &mut out[..2]).unwrap();
    let want = [m.value([1.0, 0.0, 1.0]), m.value([0.0, 1.0, 1.0])];
    for i in 0..2 {
        assert!((out[i] - want[i]).abs() <= 1e-13 * want[i] + 1e-300);
    }
    // a level this build or CPU lacks
    let missing = [
        BatchLevel::Portable,
        BatchLevel::Sse2,
        BatchLevel::Avx2,
        BatchLevel::Avx512,
    ]
    .into_iter()
    .find(|l| !BatchLevel::available().contains(l));
    if let Some(l) = missing {
        assert_eq!(
            m.prepared_batch().at_batch_level(l).err(),
            Some(MixtureBatchError::BatchLevelUnavailable(l))
        );
    }
    for e in [
        MixtureBatchError::ZeroDirection { index: 1 },
        MixtureBatchError::OutputTooShort { needed: 2, got: 1 },
    ] {
        assert!(!e.to_string().is_empty());
    }
}

/// Arguments of exp: a dense grid over the range and random ones.
fn exp_args(lo: f64, hi: f64, rng: &mut Rng) -> Vec<f64> {
    let mut v: Vec<f64> = (0..=200_000)
        .map(|i| (lo + (hi - lo) * f64::from(i) / 200_000.0).min(hi))
        .collect();
    v.extend((0..100_000).map(|_| (lo + (hi - lo) * rng.uniform()).min(hi)));
    v.extend([
        0.0,
        -0.0,
        1e-300,
        -1e-300,
        1e-10,
        -1e-10,
        0.5f64.ln(),
        2f64.ln(),
    ]);
    v
}

#[test]
fn exp_matches_std() {
    let mut rng = Rng::new(5);
    // f64 over [-708, 709]: relative error in units of f64::EPSILON
    let mut worst = [0.0f64; 2];
    for t in exp_args(-707.999_999, 709.0, &mut rng) {
        let want = t.exp();
        for (k, got) in [expln::exp_f64::<false>(t), expln::exp_f64::<true>(t)]
            .into_iter()
            .enumerate()
        {
            worst[k] = worst[k].max((got - want).abs() / want / f64::EPSILON);
        }
    }
    println!(
        "exp f64: largest relative error {:.2} eps (separate), {:.2} eps (fma)",
        worst[0], worst[1]
    );
    assert!(worst[0] <= 4.0 && worst[1] <= 4.0, "{worst:?}");
    // f32 over [-87, 88] against f64 exp: in units of f32::EPSILON
    let mut worst = [0.0f64; 2];
    for t in exp_args(-86.999_99, 88.0, &mut rng) {
        let t = t as f32;
        let want = f64::from(t).exp();
        for (k, got) in [expln::exp_f32::<false>(t), expln::exp_f32::<true>(t)]
            .into_iter()
            .enumerate()
        {
            worst[k] = worst[k].max((f64::from(got) - want).abs() / want / f64::from(f32::EPSILON));
        }
    }
    println!(
        "exp f32: largest relative error {:.2} eps (separate), {:.2} eps (fma)",
        worst[0], worst[1]
    );
    assert!(worst[0] <= 4.0 && worst[1] <= 4.0, "{worst:?}");
    // outside the range: 0 and +inf, never NaN
    for t in [-708.0, -708.5, -1e6, f64::NEG_INFINITY, f64::NAN] {
        assert_eq!(expln::exp_f64::<false>(t), 0.0, "{t}");
        assert_eq!(expln::exp_f64::<true>(t), 0.0, "{t}");
    }
    for t in [709.5, 1e6, f64::INFINITY] {
        assert_eq!(expln::exp_f64::<false>(t), f64::INFINITY, "{t}");
    }
    for t in [-87.0f32, -87.5, -1e6, f32::NEG_INFINITY, f32::NAN] {
        assert_eq!(expln::exp_f32::<false>(t), 0.0, "{t}");
        assert_eq!(expln::exp_f32::<true>(t), 0.0, "{t}");
    }
    for t in [88.5f32, 1e6, f32::INFINITY] {
        assert_eq!(expln::exp_f32::<false>(t), f32::INFINITY, "{t}");
    }
}

#[test]
fn ln_matches_std() {
    let mut rng = Rng::new(9);
    // log-uniform over the whole positive range, subnormals included, and around 1
    let mut xs: Vec<f64> = (0..300_000)
        .map(|_| (rng.uniform() * 1400.0 - 720.0).exp2())
        .collect();
    xs.extend((0..100_000).map(|_| 1.0 + (rng.uniform() - 0.5) * 0.1));
    xs.extend([f64::MIN_POSITIVE, 5e-324, 1e-310, 1.0, 2.0, 0.5, f64::MAX]);
    // error in units of eps · max(1, |ln x|): relative away from 1, absolute near it
    let mut worst = [0.0f64; 2];
    for &x in &xs {
        if x == 0.0 || !x.is_finite() {
            continue;
        }
        let want = x.ln();
        for (k, got) in [expln::ln_f64::<false>(x), expln::ln_f64::<true>(x)]
            .into_iter()
            .enumerate()
        {
            worst[k] = worst[k].max((got - want).abs() / want.abs().max(1.0) / f64::EPSILON);
        }
    }
    println!(
        "ln f64: largest error {:.2} eps max(1, |ln x|) (separate), {:.2} (fma)",
        worst[0], worst[1]
    );
    assert!(worst[0] <= 4.0 && worst[1] <= 4.0, "{worst:?}");
    let mut worst = [0.0f64; 2];
    for &x in &xs {
        let x = x as f32;
        if x == 0.0 || !x.is_finite() {
            continue;
        }
        let want = f64::from(x).ln();
        for (k, got) in [expln::ln_f32::<false>(x), expln::ln_f32::<true>(x)]
            .into_iter()
            .enumerate()
        {
            worst[k] = worst[k]
                .max((f64::from(got) - want).abs() / want.abs().max(1.0) / f64::from(f32::EPSILON));
        }
    }
    println!(
        "ln f32: largest error {:.2} eps max(1, |ln x|) (separate), {:.2} (fma)",
        worst[0], worst[1]
    );
    assert!(worst[0] <= 4.0 && worst[1] <= 4.0, "{worst:?}");
    // any input gives a finite value
    for x in [0.0, -0.0, -1.0, f64::INFINITY, f64::NAN, f64::NEG_INFINITY] {
        assert!(expln::ln_f64::<false>(x).is_finite(), "{x}");
    }
    for x in [0.0f32, -1.0, f32::INFINITY, f32::NAN] {
        assert!(expln::ln_f32::<true>(x).is_finite(), "{x}");
    }
}

#[test]
fn ln_cos_is_relatively_accurate_near_the_pole() {
    // ln cos θ from (sin²θ, cos θ): against ln_1p(-sin²θ / (1 + cos θ)), relative
    let mut worst = [0.0f64; 2];
    for i in 1..20_000 {
        let theta = 1.57 * (f64::from(i) / 20_000.0).powi(3);
        let (s, z) = theta.sin_cos();
        let s2 = s * s;
        // the scalar lobes' ln_cos: ln z itself away from the pole
        let reference = |s2: f64, z: f64| {
            if z > 0.5 {
                (-s2 / (1.0 + z)).ln_1p()
            } else {
                z.ln()
            }
        };
        let want = reference(s2, z);
        let got = expln::ln_cos_f64::<true>(s2, z);
        worst[0] = worst[0].max((got - want).abs() / want.abs() / f64::EPSILON);
        let (s2f, zf) = (s2 as f32, z as f32);
        let want = reference(f64::from(s2f), f64::from(zf));
        let got = f64::from(expln::ln_cos_f32::<false>(s2f, zf));
        worst[1] = worst[1].max((got - want).abs() / want.abs() / f64::from(f32::EPSILON));
    }
    println!(
        "ln_cos: largest relative error {:.2} eps (f64), {:.2} eps (f32)",
        worst[0], worst[1]
    );
    assert!(worst[0] <= 8.0 && worst[1] <= 8.0, "{worst:?}");
}

#[test]
fn lobe_op_counts_are_positive() {
    for kind in LobeKind::ALL {
        let o = MixtureBatch::lobe_ops::<f64>(kind);
        let f = MixtureBatch::lobe_ops::<f32>(kind);
        assert!(o.fma > f.fma, "f64's polynomials are longer");
        assert!(o.fma + o.mul + o.add > 10);
    }
}
