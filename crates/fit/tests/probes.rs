//! Fitting many probes on one direction set ([`ProbeFitter`]) gives what fitting each probe alone ([`fit`])
//! gives, for every family, method and option, and refuses bad batches with typed errors.

use sfr_core::image::{EnvImage, EquirectConvention, Projection};
use sfr_core::quadrature::SphereQuadrature;
use sfr_core::rng::SplitMix64;
use sfr_core::{Basis, Domain, Family, Samples};
use sfr_fit::{FitError, FitMethod, FitOptions, ProbeError, ProbeFitter, Window, fit};

/// `probes` random smooth functions (a random expansion of degree 3 plus a sharp lobe) at `dirs`, probe after
/// probe, `channels` values per sample.
fn random_probes(dirs: &[[f64; 3]], probes: usize, channels: usize, seed: u64) -> Vec<f64> {
    let sh = Basis::new(Family::Sh, 3).unwrap();
    let mut rng = SplitMix64::new(seed);
    let mut b = vec![0.0; sh.len()];
    let mut out = Vec::with_capacity(probes * dirs.len() * channels);
    for _ in 0..probes {
        let coefs: Vec<Vec<f64>> = (0..channels)
            .map(|_| (0..sh.len()).map(|_| rng.uniform() - 0.5).collect())
            .collect();
        let axis = rng.unit_vector();
        for d in dirs {
            sh.eval_unit(*d, &mut b);
            let lobe = (8.0 * (d[0] * axis[0] + d[1] * axis[1] + d[2] * axis[2] - 1.0)).exp();
            for c in &coefs {
                out.push(c.iter().zip(&b).map(|(c, b)| c * b).sum::<f64>() + lobe);
            }
        }
    }
    out
}

/// The largest coefficient difference between the batch fit and the fits one probe at a time.
fn batch_vs_single(
    grid: &Samples,
    values: &[f64],
    channels: usize,
    basis: &Basis,
    options: &FitOptions,
) -> f64 {
    let fitter = ProbeFitter::new(grid, basis, options).unwrap();
    let batch = fitter.fit(values, channels).unwrap();
    let per_probe = grid.len() * channels;
    assert_eq!(batch.len(), values.len() / per_probe);
    let mut worst = 0.0f64;
    for (p, fitted) in batch.iter().enumerate() {
        let samples = Samples::new(
            grid.dirs().to_vec(),
            values[p * per_probe..(p + 1) * per_probe].to_vec(),
            channels,
            Some(grid.weights().to_vec()),
        )
        .unwrap();
        let single = fit(&samples, basis, options).unwrap();
        assert_eq!(fitted.window(), single.window());
        assert_eq!(fitted.info().samples_used, single.info().samples_used);
        if let (Some(a), Some(b)) = (fitted.info().condition, single.info().condition) {
            assert!((a - b).abs() <= 1e-6 * b, "condition {a} vs {b}");
        }
        for (ca, cb) in fitted.coefficients().iter().zip(single.coefficients()) {
            for (a, b) in ca.iter().zip(cb) {
                worst = worst.max((a - b).abs());
            }
        }
    }
    worst
}

/// The spherical quadrature and its directions and weights as a direction set (values 0).
fn sphere_grid() -> (SphereQuadrature, Samples) {
    let q = quadrature(Domain::Sphere);
    let grid = Samples::new(
        q.dirs.clone(),
        vec![0.0; q.dirs.len()],
        1,
        Some(q.weights.clone()),
    )
    .unwrap();
    (q, grid)
}

fn quadrature(domain: Domain) -> SphereQuadrature {
    match domain {
        Domain::Sphere => SphereQuadrature::sphere(24, 48),
        Domain::UpperHemisphere => SphereQuadrature::hemisphere(24, 48),
    }
}

#[test]
fn every_family_and_method_agrees_with_single_fits() {
    for family in Family::ALL {
        let degree = family.fixed_degree().unwrap_or(6);
        let basis = Basis::new(family, degree).unwrap();
        let q = quadrature(family.domain());
        let grid = Samples::new(
            q.dirs.clone(),
            vec![0.0; q.dirs.len()],
            1,
            Some(q.weights.clone()),
        )
        .unwrap();
        let values = random_probes(&q.dirs, 5, 2, 7);
        let mut methods = vec![FitMethod::LeastSquares];
        if family.is_orthonormal() {
            methods.push(FitMethod::Projection);
        }
        for method in methods {
            let options = FitOptions {
                method,
                ..FitOptions::default()
            };
            let worst = batch_vs_single(&grid, &values, 2, &basis, &options);
            // coefficients are O(1); the non-orthonormal families' least squares have condition numbers up
            // to ~1e4 at degree 6, which the two solution orders (SVD of √W B, SVD of its QR factor) see alike
            assert!(worst < 1e-10, "{family} {method:?}: {worst:e}");
        }
    }
}

#[test]
fn an_image_grid_with_a_hemispherical_family_uses_the_upper_rows() {
    // 3 channels on a 32x16 equirect map; HSH uses only the upper half of it
    let (w, h) = (32, 16);
    let blank = EnvImage::new(
        w,
        h,
        3,
        vec![0.0; w * h * 3],
        Projection::Equirect(EquirectConvention::blender()),
    )
    .unwrap();
    let grid = blank.to_samples().unwrap();
    let values = random_probes(grid.dirs(), 4, 3, 11);
    for (family, degree) in [(Family::Hsh, 4), (Family::Sh, 5)] {
        let basis = Basis::new(family, degree).unwrap();
        for method in [FitMethod::LeastSquares, FitMethod::Projection] {
            let options = FitOptions {
                method,
                ..FitOptions::default()
            };
            let worst = batch_vs_single(&grid, &values, 3, &basis, &options);
            assert!(worst < 1e-11, "{family} {method:?}: {worst:e}");
        }
    }
}

#[test]
fn windows_and_regularization_agree_with_single_fits() {
    let (q, grid) = sphere_grid();
    let values = random_probes(&q.dirs, 3, 1, 3);
    let basis = Basis::new(Family::Sh, 8).unwrap();
    for options in [
        FitOptions {
            window: Window::Hann,
            ..FitOptions::default()
        },
        FitOptions {
            window: Window::Sloan { lambda: 0.01 },
            method: FitMethod::Projection,
            ..FitOptions::default()
        },
        FitOptions {
            regularization: 1e-3,
            ..FitOptions::default()
        },
    ] {
        let worst = batch_vs_single(&grid, &values, 1, &basis, &options);
        assert!(worst < 1e-11, "{options:?}: {worst:e}");
    }
}

#[test]
fn the_batch_does_not_depend_on_the_thread_count() {
    let (q, grid) = sphere_grid();
    // 70 probes x 3 channels: several column blocks
    let values = random_probes(&q.dirs, 70, 3, 5);
    let basis = Basis::new(Family::Sh, 6).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let fitter = ProbeFitter::new(&grid, &basis, &FitOptions::default()).unwrap();
            fitter
                .fit(&values, 3)
                .unwrap()
                .into_iter()
                .map(|f| f.into_coefficients())
                .collect::<Vec<_>>()
        })
    };
    assert_eq!(run(1), run(4));
}

#[test]
fn bad_batches_are_typed_errors() {
    let (q, grid) = sphere_grid();
    let m = q.dirs.len();
    let fitter = ProbeFitter::new(
        &grid,
        &Basis::new(Family::Sh, 4).unwrap(),
        &FitOptions::default(),
    )
    .unwrap();
    assert_eq!(fitter.samples(), m);
    assert_eq!(
        fitter.fit(&[], 1).unwrap().len(),
        0,
        "an empty batch has no fits"
    );
    assert_eq!(
        fitter.fit(&vec![1.0; 2 * m + 1], 1).unwrap_err(),
        ProbeError::Length {
            samples: m,
            channels: 1,
            got: 2 * m + 1
        }
    );
    assert_eq!(
        fitter.fit(&vec![1.0; 5 * m], 5).unwrap_err(),
        ProbeError::Channels(5)
    );
    assert_eq!(fitter.fit(&[], 0).unwrap_err(), ProbeError::Channels(0));
    let mut values = vec![1.0; 3 * m * 2];
    values[(2 * m + 17) * 2 + 1] = f64::NAN;
    assert_eq!(
        fitter.fit(&values, 2).unwrap_err(),
        ProbeError::NonFinite {
            probe: 2,
            sample: 17
        }
    );
    // probe 2 at the f64 limit everywhere: its sums overflow, probe 1 is unaffected
    for v in &mut values[2 * m * 2..] {
        *v = f64::MAX;
    }
    assert_eq!(
        fitter.fit(&values, 2).unwrap_err(),
        ProbeError::Overflow { probe: 2 }
    );
    assert!(
        !ProbeError::NonFinite {
            probe: 2,
            sample: 17
        }
        .to_string()
        .is_empty()
    );
}

#[test]
fn bad_fits_are_refused_when_the_fitter_is_built() {
    let (_, grid) = sphere_grid();
    let lsq = FitOptions::default();
    let projection = FitOptions {
        method: FitMethod::Projection,
        ..lsq
    };
    let big = Basis::new(Family::Sh, 40).unwrap(); // 1681 coefficients on 1152 samples
    assert!(matches!(
        ProbeFitter::new(&grid, &big, &lsq),
        Err(FitError::RankDeficient { .. })
    ));
    assert!(matches!(
        ProbeFitter::new(&grid, &big, &projection),
        Err(FitError::TooFewSamples { .. })
    ));
    let makhotkin = Basis::new(Family::Makhotkin, 3).unwrap();
    assert!(matches!(
        ProbeFitter::new(&grid, &makhotkin, &projection),
        Err(FitError::ProjectionNotOrthonormal { .. })
    ));
    let hann = FitOptions {
        window: Window::Hann,
        ..lsq
    };
    assert!(matches!(
        ProbeFitter::new(&grid, &makhotkin, &hann),
        Err(FitError::WindowNotSupported { .. })
    ));
    let sh = Basis::new(Family::Sh, 4).unwrap();
    assert!(matches!(
        ProbeFitter::within(&grid, &sh, &lsq, 1 << 10),
        Err(FitError::MemoryLimit { .. })
    ));
    let below = Samples::new(vec![[0.0, 0.0, -1.0]; 40], vec![1.0; 40], 1, None).unwrap();
    assert!(matches!(
        ProbeFitter::new(&below, &Basis::new(Family::Hsh, 2).unwrap(), &lsq),
        Err(FitError::NoSamplesInDomain { .. })
    ));
    // every sample in one direction: rank 1
    let one = Samples::new(vec![[0.0, 0.0, 1.0]; 100], vec![1.0; 100], 1, None).unwrap();
    assert!(matches!(
        ProbeFitter::new(&one, &sh, &lsq),
        Err(FitError::RankDeficient { rank: 1, .. })
    ));
}

#[test]
fn a_probe_fits_the_same_alone_and_in_any_batch() {
    // what lets a batch be split across processes (Dask) without changing a bit of the result
    let (q, grid) = sphere_grid();
    let per_probe = q.dirs.len() * 3;
    let values = random_probes(&q.dirs, 70, 3, 13);
    for method in [FitMethod::LeastSquares, FitMethod::Projection] {
        let options = FitOptions {
            method,
            ..FitOptions::default()
        };
        let fitter =
            ProbeFitter::new(&grid, &Basis::new(Family::Sh, 6).unwrap(), &options).unwrap();
        let all = fitter.fit(&values, 3).unwrap();
        for (start, len) in [(0, 1), (5, 2), (21, 22), (69, 1)] {
            let part = fitter
                .fit(&values[start * per_probe..(start + len) * per_probe], 3)
                .unwrap();
            for (i, f) in part.iter().enumerate() {
                assert_eq!(
                    f.coefficients(),
                    all[start + i].coefficients(),
                    "{method:?} probe {}",
                    start + i
                );
            }
        }
    }
}
