//! `sfr fit`, `sfr eval`, `sfr render`: argument handling and I/O around `sfr_fit`.

use serde_json::{Value, json};
use sfr_core::image::{EnvImage, EquirectConvention, Projection, UpAxis};
use sfr_core::tonemap::ToneMap;
use sfr_core::{Basis, Domain, Family, Samples};
use sfr_fit::metrics::{error_metrics, tone_mapped_ssim};
use sfr_fit::{FitMethod, FitOptions, FittedBasis, Window, fit_within, sloan_strength_for_minimum};
use sfr_io::model::{BasisModel, MetricsRecord};
use std::path::Path;

/// Options of the input's layout.
#[derive(Clone)]
pub struct Layout {
    /// `auto`, `equirect` or `matcap`.
    pub projection: String,
    /// `auto`, `blender` or `radiance`.
    pub convention: String,
    /// `z` or `y`.
    pub up: String,
    /// The layout flags given on the command line (they apply to images only).
    pub given: Vec<&'static str>,
}

/// The largest magnitude of an input value or weight (`1e100`): squares and weighted sums of squares of up to
/// ~1e100 samples stay finite in `f64`, so fits and metrics cannot overflow.
pub const MAX_MAGNITUDE: f64 = 1e100;

/// Refuses values or weights beyond [`MAX_MAGNITUDE`], naming the first one.
pub fn check_magnitudes(samples: &Samples) -> Result<(), String> {
    let ch = samples.channels();
    if let Some(i) = samples
        .values()
        .iter()
        .position(|v| v.abs() > MAX_MAGNITUDE)
    {
        return Err(format!(
            "value {:e} (sample {}) is beyond the supported magnitude {MAX_MAGNITUDE:e}: squares and sums would \
             overflow; scale the input down",
            samples.values()[i],
            i / ch + 1
        ));
    }
    if let Some(i) = samples.weights().iter().position(|w| *w > MAX_MAGNITUDE) {
        return Err(format!(
            "weight {:e} (sample {}) is beyond the supported magnitude {MAX_MAGNITUDE:e}: scale the weights down",
            samples.weights()[i],
            i + 1
        ));
    }
    Ok(())
}

/// The input: samples, and the image they came from if any.
pub struct Input {
    pub samples: Samples,
    pub image: Option<EnvImage>,
    pub record: Value,
}

/// The lower-case extension of `path` ("" without one).
pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Reads a CSV of samples or an image.
pub fn read_input(path: &Path, layout: &Layout) -> Result<Input, String> {
    if !path.exists() {
        return Err(format!("input file {} does not exist", path.display()));
    }
    if extension(path) == "csv" {
        if let Some(flag) = layout.given.first() {
            return Err(format!(
                "{flag} describes an image's layout and does not apply to the samples CSV {}",
                path.display()
            ));
        }
        let samples =
            sfr_io::samples::read_csv_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
        check_magnitudes(&samples).map_err(|e| format!("{}: {e}", path.display()))?;
        let record = json!({"path": path.display().to_string(), "kind": "samples", "samples": samples.len()});
        return Ok(Input {
            samples,
            image: None,
            record,
        });
    }
    let mut projection = sfr_io::image::default_projection(path);
    let up = match layout.up.as_str() {
        "z" => UpAxis::Z,
        "y" => UpAxis::Y,
        other => return Err(format!("--up must be z or y, not '{other}'")),
    };
    let convention = match layout.convention.as_str() {
        "auto" => match projection {
            Projection::Equirect(c) => c,
            Projection::Matcap => EquirectConvention::blender(),
        },
        "blender" => EquirectConvention::blender(),
        "radiance" => EquirectConvention::radiance(),
        other => {
            return Err(format!(
                "--convention must be auto, blender or radiance, not '{other}'"
            ));
        }
    };
    let convention = EquirectConvention { up, ..convention };
    projection = match layout.projection.as_str() {
        "equirect" => Projection::Equirect(convention),
        "matcap" => Projection::Matcap,
        "auto" => Projection::Equirect(convention),
        other => {
            return Err(format!(
                "--projection must be auto, equirect or matcap, not '{other}'"
            ));
        }
    };
    let mut image =
        sfr_io::image::load(path, projection).map_err(|e| format!("{}: {e}", path.display()))?;
    if layout.projection == "auto" && image.width() == image.height() {
        // a square image is a matcap (the unit disk); equirectangular maps are 2:1
        image = sfr_io::image::load(path, Projection::Matcap)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let kind = match image.projection() {
        Projection::Matcap => "matcap",
        Projection::Equirect(_) => "equirect",
    };
    let samples = image
        .to_samples()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let record = json!({
        "path": path.display().to_string(), "kind": kind, "width": image.width(), "height": image.height(),
        "channels": image.channels(), "convention": format!("{:?}", image.projection()), "samples": samples.len(),
    });
    Ok(Input {
        samples,
        image: Some(image),
        record,
    })
}

/// Parses `none`, `hann`, `lanczos`, `sloan` (strength solved for a non-negative reconstruction) or `sloan:λ`.
pub fn parse_window(text: &str) -> Result<(Window, bool), String> {
    match text {
        "none" => Ok((Window::None, false)),
        "hann" => Ok((Window::Hann, false)),
        "lanczos" => Ok((Window::Lanczos, false)),
        "sloan" => Ok((Window::None, true)),
        _ => match text.strip_prefix("sloan:").map(str::parse::<f64>) {
            Some(Ok(lambda)) if lambda.is_finite() && lambda >= 0.0 => {
                Ok((Window::Sloan { lambda }, false))
            }
            _ => Err(format!(
                "--window must be none, hann, lanczos, sloan or sloan:LAMBDA (>= 0), not '{text}'"
            )),
        },
    }
}

/// Reconstruction values at every sample (0 outside the family's domain), by the fused batched kernel.
fn reconstruct(fitted: &FittedBasis, samples: &Samples) -> Vec<f64> {
    use rayon::prelude::*;
    let ch = samples.channels();
    let mut out = vec![0.0; samples.len() * ch];
    out.par_chunks_mut(4096 * ch)
        .zip(samples.dirs().par_chunks(4096))
        .for_each(|(o, d)| fitted.eval_many(d, o));
    out
}

/// Metrics over the family's domain: weighted RMSE etc. at the samples, SSIM on the image if there is one.
pub fn measure(fitted: &FittedBasis, input: &Input) -> MetricsRecord {
    let family = fitted.basis().family();
    let s = &input.samples;
    let recon = reconstruct(fitted, s);
    let in_domain = |d: &[f64; 3]| family.domain().contains(*d);
    let weights: Vec<f64> = s
        .dirs()
        .iter()
        .zip(s.weights())
        .map(|(d, w)| if in_domain(d) { *w } else { 0.0 })
        .collect();
    let e = error_metrics(s.values(), &recon, s.channels(), &weights);
    let ssim = input.image.as_ref().and_then(|image| {
        // the image's samples are its in-domain pixels, in `sample_pixels` order: scatter the reconstruction
        // already computed at them instead of evaluating the model a second time
        let mut rendered = image.like(s.channels());
        for ((col, row), r) in image
            .sample_pixels()
            .into_iter()
            .zip(recon.chunks_exact(s.channels()))
        {
            let p = (row * image.width() + col) * s.channels();
            rendered.data_mut()[p..p + s.channels()].copy_from_slice(r);
        }
        let mask: Vec<bool> = image
            .domain_mask()
            .iter()
            .enumerate()
            .map(|(p, &m)| {
                m && image
                    .direction(p % image.width(), p / image.width())
                    .is_some_and(|d| in_domain(&d))
            })
            .collect();
        tone_mapped_ssim(image, &rendered, &mask).filter(|s| s.is_finite())
    });
    MetricsRecord {
        rmse: e.rmse,
        relative_rmse: e.relative_rmse,
        max_error: e.max_error,
        ssim,
    }
}

/// Error metrics as report JSON; the relative RMSE is left out when it is undefined (a zero reference with a
/// nonzero reconstruction), never written as `null`.
pub fn metrics_json(e: &sfr_fit::metrics::ErrorMetrics, ssim: Option<f64>) -> Value {
    let mut v = json!({"rmse": e.rmse, "max_error": e.max_error});
    if e.relative_rmse.is_finite() {
        v["relative_rmse"] = json!(e.relative_rmse);
    }
    if let Some(s) = ssim.filter(|s| s.is_finite()) {
        v["ssim"] = json!(s);
    }
    v
}

/// Renders a fitted basis in the layout of `like` (0 outside the family's domain), row by row through the
/// fused batched kernel.
pub fn render_like(fitted: &FittedBasis, like: &EnvImage) -> EnvImage {
    use rayon::prelude::*;
    let channels = fitted.coefficients().len();
    let mut out = like.like(channels);
    let width = like.width();
    if width == 0 {
        return out;
    }
    out.data_mut()
        .par_chunks_mut(width * channels)
        .enumerate()
        .for_each(|(row, line)| {
            // a pixel without a direction (outside a matcap's disc) gets a NaN direction, which evaluates to 0
            let d: Vec<[f64; 3]> = (0..width)
                .map(|col| like.direction(col, row).unwrap_or([f64::NAN; 3]))
                .collect();
            fitted.eval_many(&d, line);
        });
    out
}

/// Everything `sfr fit` takes.
#[derive(Clone)]
pub struct FitArgs<'a> {
    pub input: &'a Path,
    pub basis: &'a str,
    pub degree: Option<u32>,
    pub method: &'a str,
    pub window: &'a str,
    pub regularization: f64,
    pub layout: Layout,
    pub out: &'a Path,
}

/// `sfr fit`: returns the JSON report.
pub fn fit_command(args: &FitArgs<'_>) -> Result<String, String> {
    if args.basis == "sg" {
        return fit_sg_command(args);
    }
    let (basis, options, solve_sloan) = fit_setup(args)?;
    crate::io::Inputs::new([args.input]).check_output(args.out, "--out")?;
    let input = read_input(args.input, &args.layout)?;
    let progress = crate::progress::Spinner::start("fitting");
    let limit = crate::io::memory_limit()?;
    let mut fitted = fit_within(&input.samples, &basis, &options, limit).map_err(|e| match e {
        sfr_fit::FitError::MemoryLimit { .. } => format!("{e} (SFR_MEMORY_LIMIT)"),
        e => e.to_string(),
    })?;
    if solve_sloan {
        solve_sloan_window(&mut fitted, &input.samples)?;
    }
    let metrics = measure(&fitted, &input);
    progress.finish();
    let model = BasisModel::from_fit(&fitted, Some(metrics.clone()), input.record.clone());
    crate::io::write_file(args.out, |tmp| model.save(tmp).map_err(|e| e.to_string()))?;
    Ok(fit_report(args.out, &fitted, &model, &metrics).to_string())
}

/// The basis, the fit options and whether the Sloan window's strength is to be solved for, from the arguments of
/// `sfr fit` (any but `--basis sg`).
pub fn fit_setup(args: &FitArgs<'_>) -> Result<(Basis, FitOptions, bool), String> {
    let family: Family = args
        .basis
        .parse()
        .map_err(|e: sfr_core::UnknownFamily| e.to_string())?;
    let degree = args
        .degree
        .or(family.fixed_degree())
        .ok_or_else(|| format!("--degree is required for '{family}'"))?;
    let basis = Basis::new(family, degree).map_err(|e| e.to_string())?;
    let method = match args.method {
        "lsq" => FitMethod::LeastSquares,
        "projection" => FitMethod::Projection,
        other => return Err(format!("--method must be projection or lsq, not '{other}'")),
    };
    let (window, solve_sloan) = parse_window(args.window)?;
    if solve_sloan && family != Family::Sh {
        return Err(format!(
            "windowing is defined for 'sh' only, not '{family}'"
        ));
    }
    let options = FitOptions {
        method,
        regularization: args.regularization,
        window,
    };
    Ok((basis, options, solve_sloan))
}

/// `--window sloan`: the weakest Sloan window that makes the reconstruction non-negative at the samples.
pub fn solve_sloan_window(fitted: &mut FittedBasis, samples: &Samples) -> Result<(), String> {
    let lambda = sloan_strength_for_minimum(fitted, samples, 0.0)
        .ok_or("no Sloan window strength up to 1e4 makes the reconstruction non-negative")?;
    fitted
        .apply_window(Window::Sloan { lambda })
        .map_err(|e| e.to_string())
}

/// The JSON report of one fit written to `out`.
pub fn fit_report(
    out: &Path,
    fitted: &FittedBasis,
    model: &BasisModel,
    metrics: &MetricsRecord,
) -> Value {
    let basis = fitted.basis();
    json!({
        "model": out.display().to_string(), "basis": basis.family().name(), "degree": basis.degree(),
        "coefficients": basis.len(), "channels": fitted.coefficients().len(), "method": fitted.info().method.name(),
        "window": fitted.window().name(), "window_strength": model.fit.window_strength,
        "condition": fitted.info().condition, "samples_used": fitted.info().samples_used, "metrics": metrics,
    })
}

/// `sfr fit --basis sg --degree K`: the `K`-lobe spherical Gaussian basis (`sfr_em::sg`) of the input's domain
/// (the hemisphere for matcaps and for samples with z >= 0, else the sphere), every channel's amplitudes by
/// non-negative least squares; written as a (colour) mixture model.
fn fit_sg_command(args: &FitArgs<'_>) -> Result<String, String> {
    let k = args
        .degree
        .ok_or("--degree is required for 'sg': the number of lobes")? as usize;
    if !(1..=10_000).contains(&k) {
        return Err(format!(
            "--degree for 'sg' is a lobe count from 1 to 10000, not {k}"
        ));
    }
    if args.method != "lsq" || args.window != "none" || args.regularization != 0.0 {
        return Err("'sg' is fitted by non-negative least squares: --method, --window and --regularization do not apply".into());
    }
    crate::io::Inputs::new([args.input]).check_output(args.out, "--out")?;
    let input = read_input(args.input, &args.layout)?;
    let hemisphere = match &input.image {
        Some(image) => image.projection() == sfr_core::image::Projection::Matcap,
        None => input
            .samples
            .dirs()
            .iter()
            .all(|d| Domain::UpperHemisphere.contains(*d)),
    };
    let domain = if hemisphere {
        Domain::UpperHemisphere
    } else {
        Domain::Sphere
    };
    let progress = crate::progress::Spinner::start("fitting");
    let fit = sfr_em::sg::fit_sg(&input.samples, k, domain).map_err(|e| e.to_string())?;
    progress.finish();
    let sharpness = sfr_em::sg::neighbour_sharpness(k, domain);
    let record = json!({
        "method": "nnls", "basis": "sg", "lobes": k, "domain": domain.name(), "sharpness": sharpness,
        "rmse": fit.rmse,
    });
    crate::io::write_file(args.out, |tmp| {
        sfr_io::mixture::save_with(&fit.mixture, tmp, Some(record.clone()), Some(input.record))
            .map_err(|e| e.to_string())
    })?;
    Ok(json!({
        "model": args.out.display().to_string(), "basis": "sg", "lobes": k, "domain": domain.name(),
        "channels": fit.mixture.channels(), "fit": record,
    })
    .to_string())
}

/// The checks of a render's `--out` before anything is read: a known image extension, not an input.
pub fn check_render_out(out: &Path, model: &Path, like: Option<&Path>) -> Result<(), String> {
    let ext = extension(out);
    if !["exr", "hdr", "png"].contains(&ext.as_str()) {
        return Err(format!(
            "--out must end in .exr, .hdr or .png, not '{}'",
            out.display()
        ));
    }
    crate::io::Inputs::new([model].into_iter().chain(like)).check_output(out, "--out")
}

/// Writes a rendered image atomically, tone-mapped by `tone` (or by its own log-average), after checking that
/// every pixel is finite and, for `.exr` and `.hdr`, within the `f32` range they store.
pub fn save_render(image: &EnvImage, tone: Option<ToneMap>, out: &Path) -> Result<(), String> {
    let largest = image.data().iter().fold(0.0f64, |m, v| {
        if v.is_nan() {
            f64::INFINITY
        } else {
            m.max(v.abs())
        }
    });
    if !largest.is_finite() || (extension(out) != "png" && largest > f64::from(f32::MAX)) {
        return Err(format!(
            "the render reaches {largest:e}, beyond the f32 range of an image file (the model's coefficients are \
             too large)"
        ));
    }
    let tone = tone.unwrap_or_else(|| {
        ToneMap::from_reference(image.data(), image.channels(), &image.domain_mask())
    });
    crate::io::write_file(out, |tmp| {
        sfr_io::image::save(image, tmp, &tone).map_err(|e| format!("{}: {e}", out.display()))
    })
}

/// Refuses an evaluation that overflowed (a model with coefficients near the `f64` limit).
pub fn check_finite_values(values: &[f64], pdf: f64) -> Result<(), String> {
    if values.iter().all(|v| v.is_finite()) && pdf.is_finite() {
        Ok(())
    } else {
        Err(
            "the model's value overflows f64 at this direction (its coefficients are too large)"
                .into(),
        )
    }
}

/// `sfr eval --model`: `{"values": [...]}`.
pub fn eval_command(fitted: &FittedBasis, dir: [f64; 3]) -> Result<String, String> {
    let d =
        sfr_core::direction_in_domain(fitted.basis().family(), dir).map_err(|e| e.to_string())?;
    let mut scratch = vec![0.0; fitted.basis().len()];
    let mut values = vec![0.0; fitted.coefficients().len()];
    fitted.eval_unit(d, &mut scratch, &mut values);
    check_finite_values(&values, 0.0)?;
    Ok(json!({ "values": values }).to_string())
}

/// `sfr render`: writes an image of the model. The caller has checked `out` ([`check_render_out`]).
pub fn render_command(
    fitted: &FittedBasis,
    out: &Path,
    like: Option<&Path>,
    layout: Layout,
) -> Result<String, String> {
    let mut metrics = None;
    let (template, tone) = match like {
        Some(path) => {
            let input = read_input(path, &layout)?;
            if input.image.is_none() {
                return Err("--like must be an image, not a sample file".into());
            }
            if input.samples.channels() == fitted.coefficients().len() {
                // the model against the image it is rendered like
                metrics = Some(measure(fitted, &input));
            }
            let image = input.image.expect("checked above");
            let tone =
                ToneMap::from_reference(image.data(), image.channels(), &image.domain_mask());
            (image.like(fitted.coefficients().len()), Some(tone))
        }
        None => {
            let projection = match fitted.basis().domain() {
                Domain::Sphere => Projection::Equirect(EquirectConvention::blender()),
                Domain::UpperHemisphere => Projection::Matcap,
            };
            let (w, h) = if projection == Projection::Matcap {
                (512, 512)
            } else {
                (1024, 512)
            };
            let blank =
                EnvImage::new(w, h, 1, vec![0.0; w * h], projection).expect("a valid blank image");
            (blank.like(fitted.coefficients().len()), None)
        }
    };
    let image = render_like(fitted, &template);
    save_render(&image, tone, out)?;
    Ok(
        json!({"out": out.display().to_string(), "width": image.width(), "height": image.height(), "metrics": metrics})
            .to_string(),
    )
}
