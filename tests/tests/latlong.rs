//! The separable projection of latitude-longitude grids (`Basis::project_lat_long`) against the direct sum
//! `Σ w f B_k` with the scalar code's values at every pixel: every family and generated degree (and two
//! runtime degrees), every level this CPU runs, 1 to 4 channels, widths that are not multiples of a vector or
//! of the column chunk, poles and horizon rows, arbitrary azimuths. A wrong azimuthal convention (sine and
//! cosine swapped, a wrong order) moves a sum by the size of the sum, a lane or residue error likewise.

use sfr_core::batch::BatchError;
use sfr_core::image::{EnvImage, EquirectConvention, Projection};
use sfr_core::{Basis, BatchLevel, Domain, Family, GENERATED_MAX_DEGREE, LatLong, Samples};
use sfr_fit::{FitMethod, FitOptions, fit};
use std::f64::consts::{FRAC_PI_2, PI};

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
    v.push(Basis::new(Family::Sh, 12).unwrap());
    v.push(Basis::new(Family::Zernike, 11).unwrap());
    v
}

/// Grids of the domain: rows from pole to the equator (hemisphere) or the south pole, odd widths, one
/// wider than a chunk of 128 columns, azimuths not evenly spaced.
fn grids(domain: Domain) -> Vec<LatLong> {
    let top = match domain {
        Domain::Sphere => PI,
        Domain::UpperHemisphere => FRAC_PI_2,
    };
    let mut out = Vec::new();
    for (w, h) in [(1usize, 1usize), (5, 3), (37, 6), (300, 4)] {
        let theta: Vec<f64> = (0..h)
            .map(|j| {
                if h == 1 {
                    0.3
                } else {
                    top * j as f64 / (h - 1) as f64
                }
            })
            .collect();
        let phi: Vec<f64> = (0..w)
            .map(|i| -2.0 + 6.5 * i as f64 / w as f64 + 0.01 * (i * i % 7) as f64)
            .collect();
        let weights: Vec<f64> = (0..h).map(|j| 0.5 + j as f64).collect();
        out.push(LatLong::new(theta, phi, weights).unwrap());
    }
    out
}

#[test]
fn lat_long_projection_equals_the_direct_sum_for_every_family_degree_level_and_channel_count() {
    for basis in bases() {
        let n_fn = basis.len();
        for grid in grids(basis.domain()) {
            let (rows, cols) = (grid.theta().len(), grid.phi().len());
            for channels in 1..=4usize {
                let values: Vec<f64> = (0..grid.len() * channels)
                    .map(|i| ((i * 104_729) % 17) as f64 / 17.0 - 0.3)
                    .collect();
                let mut want = vec![0.0; n_fn * channels];
                let mut bound = vec![0.0; n_fn * channels];
                let mut v = vec![0.0; n_fn];
                for j in 0..rows {
                    let (st, ct) = grid.theta()[j].sin_cos();
                    for i in 0..cols {
                        let (sp, cp) = grid.phi()[i].sin_cos();
                        basis.eval_unit([st * cp, st * sp, ct], &mut v);
                        for c in 0..channels {
                            let wf = grid.row_weights()[j] * values[(j * cols + i) * channels + c];
                            for k in 0..n_fn {
                                want[k * channels + c] += wf * v[k];
                                bound[k * channels + c] += (wf * v[k]).abs();
                            }
                        }
                    }
                }
                let v32: Vec<f32> = values.iter().map(|&x| x as f32).collect();
                for level in BatchLevel::available() {
                    let b = basis.clone().at_batch_level(level).unwrap();
                    let mut got = vec![0.0; n_fn * channels];
                    b.project_lat_long(&grid, &values, channels, &mut got)
                        .unwrap();
                    let mut got32 = vec![0.0; n_fn * channels];
                    b.project_lat_long(&grid, &v32, channels, &mut got32)
                        .unwrap();
                    for k in 0..n_fn * channels {
                        let m = bound[k].max(1e-300);
                        // f64: sums of a few hundred terms and an order-a trig recurrence, each within
                        // 1e-12 of the sum of magnitudes; f32: values rounded to f32 and summed in f32
                        // over at most 128 columns
                        assert!(
                            (want[k] - got[k]).abs() <= 1e-12 * m,
                            "{} {} {} {rows}x{cols} C={channels} [{k}]: {} vs {}",
                            b.name(),
                            b.degree(),
                            level.name(),
                            want[k],
                            got[k]
                        );
                        assert!(
                            (want[k] - got32[k]).abs() <= 3e-5 * m,
                            "{} {} {} f32 {rows}x{cols} C={channels} [{k}]: {} vs {}",
                            b.name(),
                            b.degree(),
                            level.name(),
                            want[k],
                            got32[k]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn lat_long_projection_adds_and_integrates_the_equirect_sphere() {
    // ∫ Y00 dω = √(4π) over the exact pixel solid angles; the sums are added to what `out` holds
    let g = LatLong::equirect(64, 32).unwrap();
    let sh = Basis::new(Family::Sh, 4).unwrap();
    let ones = vec![1.0f64; g.len()];
    let mut sums = vec![1.0; sh.len()];
    sh.project_lat_long(&g, &ones, 1, &mut sums).unwrap();
    assert!(
        (sums[0] - 1.0 - (4.0 * PI).sqrt()).abs() < 1e-12,
        "{}",
        sums[0]
    );
    // the functions with m != 0 sum to 0 over every evenly spaced ring of 64 > 2|m| azimuths
    for (k, s) in sums.iter().enumerate() {
        if sh.lm(k).1 != 0 {
            assert!((s - 1.0).abs() < 1e-12, "[{k}] {s}");
        }
    }
}

#[test]
fn bad_grids_and_lengths_are_typed_errors_and_add_nothing() {
    assert!(matches!(
        LatLong::new(vec![], vec![0.0], vec![]),
        Err(BatchError::BadGrid { rows: 0, .. })
    ));
    assert!(matches!(
        LatLong::new(vec![0.1, 4.0], vec![0.0], vec![1.0, 1.0]),
        Err(BatchError::BadGrid {
            bad_row: Some(1),
            ..
        })
    ));
    assert!(matches!(
        LatLong::new(vec![0.1], vec![f64::NAN], vec![1.0]),
        Err(BatchError::BadGrid {
            bad_column: Some(0),
            ..
        })
    ));
    assert!(matches!(
        LatLong::new(vec![0.1], vec![0.0], vec![-1.0]),
        Err(BatchError::BadGrid {
            bad_row: Some(0),
            ..
        })
    ));
    assert!(matches!(
        LatLong::new(vec![0.1], vec![0.0], vec![1.0, 2.0]),
        Err(BatchError::LengthMismatch { .. })
    ));
    let g = LatLong::equirect(8, 4).unwrap();
    let sh = Basis::new(Family::Sh, 2).unwrap();
    let mut out = vec![0.0; 9];
    for channels in [0usize, 5] {
        let e = sh.project_lat_long(&g, &vec![1.0; 32 * channels], channels, &mut out);
        assert_eq!(e, Err(BatchError::BadChannelCount(channels)));
    }
    assert!(matches!(
        sh.project_lat_long(&g, &[1.0; 31], 1, &mut out),
        Err(BatchError::LengthMismatch { .. })
    ));
    assert!(matches!(
        sh.project_lat_long(&g, &[1.0; 32], 1, &mut out[..8]),
        Err(BatchError::LengthMismatch { .. })
    ));
    // the equirect grid reaches below the horizon of a hemispherical family
    let hsh = Basis::new(Family::Hsh, 2).unwrap();
    let e = hsh.project_lat_long(&g, &[1.0; 32], 1, &mut out);
    assert!(
        matches!(
            e,
            Err(BatchError::BadGrid {
                bad_row: Some(2),
                ..
            })
        ),
        "{e:?}"
    );
    assert!(e.unwrap_err().to_string().contains("row 2"));
    assert!(out.iter().all(|&v| v == 0.0));
}

#[test]
fn fitting_an_equirect_image_by_projection_takes_the_grid_and_agrees_with_the_sample_path() {
    // a smooth RGB map; its samples carry the grid, a copy without it takes `project_batch`
    let (w, h) = (96usize, 48usize);
    let data: Vec<f64> = (0..w * h * 3)
        .map(|i| {
            let (px, c) = (i / 3, i % 3);
            let (col, row) = (px % w, px / w);
            1.0 + 0.5 * ((col as f64 * 0.13 + c as f64).sin() * (row as f64 * 0.21).cos())
        })
        .collect();
    let image = EnvImage::new(
        w,
        h,
        3,
        data,
        Projection::Equirect(EquirectConvention::blender()),
    )
    .unwrap();
    let on_grid = image.to_samples().unwrap();
    assert!(
        on_grid.lat_long().is_some(),
        "equirect samples carry their grid"
    );
    let plain = Samples::new(
        on_grid.dirs().to_vec(),
        on_grid.values().to_vec(),
        3,
        Some(on_grid.weights().to_vec()),
    )
    .unwrap();
    assert!(plain.lat_long().is_none());
    let options = FitOptions {
        method: FitMethod::Projection,
        ..FitOptions::default()
    };
    // sphere: every row; hemisphere: the upper half of the rows
    for basis in [
        Basis::new(Family::Sh, 8).unwrap(),
        Basis::new(Family::Hsh, 5).unwrap(),
        Basis::new(Family::Zernike, 6).unwrap(),
    ] {
        let a = fit(&on_grid, &basis, &options).unwrap();
        let b = fit(&plain, &basis, &options).unwrap();
        assert_eq!(a.info().samples_used, b.info().samples_used);
        let scale = b
            .coefficients()
            .iter()
            .flatten()
            .fold(0.0f64, |m, c| m.max(c.abs()));
        for (ca, cb) in a
            .coefficients()
            .iter()
            .flatten()
            .zip(b.coefficients().iter().flatten())
        {
            assert!(
                (ca - cb).abs() <= 1e-12 * scale,
                "{}: {ca} vs {cb}",
                basis.name()
            );
        }
    }
}
