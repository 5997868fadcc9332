//! `sfr em`, `sfr sample`, and `sfr eval` for mixture models: I/O around `sfr_em` and `sfr_core::mixture`.

use crate::fitting::{Layout, read_input};
use serde_json::json;
use sfr_core::Samples;
use sfr_core::lobes::LobeKind;
use sfr_core::mixture::Mixture;
use sfr_em::{Components, EmOptions, Refine, fit_amplitudes, fit_mixture};
use sfr_io::model::Model;
use std::path::Path;

/// Everything `sfr em` takes.
pub struct EmArgs<'a> {
    pub input: &'a Path,
    pub lobe: &'a str,
    pub components: &'a str,
    pub max_components: usize,
    pub refine: &'a str,
    pub seed: u64,
    pub layout: Layout,
    pub out: &'a Path,
}

/// Images may hold negative pixels (DWAB ringing); EM needs f >= 0: clamp them and say so on stderr.
fn clamp_negative(samples: Samples) -> Samples {
    let (clamped, negative) = samples.clamp_negative();
    if negative > 0 {
        eprintln!(
            "note: clamped {negative} negative pixel values to 0 (EM fits non-negative functions)"
        );
    }
    clamped
}

/// The most lobes `sfr em` fits: each EM iteration costs samples x components lobe evaluations, so this bounds a
/// run on a 1024x512 map at a few minutes.
pub const MAX_COMPONENTS: usize = 256;

/// `sfr em`: fits a mixture and writes its model file; returns the JSON report.
pub fn em_command(args: &EmArgs<'_>) -> Result<String, String> {
    let kind: LobeKind = args
        .lobe
        .parse()
        .map_err(|e: sfr_core::lobes::UnknownLobe| e.to_string())?;
    let components = match args.components {
        "auto" => Components::Auto {
            max: args.max_components,
        },
        k => match k.parse::<usize>() {
            Ok(k) if (1..=MAX_COMPONENTS).contains(&k) => Components::Fixed(k),
            _ => {
                return Err(format!(
                    "--components must be a count from 1 to {MAX_COMPONENTS} or 'auto', not '{k}'"
                ));
            }
        },
    };
    if args.max_components > MAX_COMPONENTS {
        return Err(format!(
            "--max-components must be at most {MAX_COMPONENTS}, not {}",
            args.max_components
        ));
    }
    let refine: Refine = args.refine.parse().map_err(|e| format!("--refine: {e}"))?;
    if args.max_components == 0 {
        return Err("--max-components must be at least 1".into());
    }
    crate::io::Inputs::new([args.input]).check_output(args.out, "--out")?;
    let input = read_input(args.input, &args.layout)?;
    let samples = if input.image.is_some() {
        clamp_negative(input.samples)
    } else {
        input.samples
    };
    let options = EmOptions {
        components,
        seed: args.seed,
        ..EmOptions::default()
    };
    let progress = crate::progress::Spinner::start("fitting a mixture");
    let result = fit_mixture(&samples, kind, &options).map_err(|e| e.to_string())?;
    let mut fit = json!({
        "method": "em", "log_likelihood": result.log_likelihood, "n_eff": result.n_eff, "bic": result.bic,
        "iterations": result.iterations, "converged": result.converged, "events": result.events.iter().map(ToString::to_string).collect::<Vec<_>>(), "seed": args.seed,
        "refine": refine.name(),
    });
    let mixture = match refine {
        Refine::None => result.mixture,
        Refine::Amplitudes => {
            let refit = fit_amplitudes(&samples, &result.mixture).map_err(|e| e.to_string())?;
            fit["em_rmse"] = json!(refit.start_rmse);
            fit["rmse"] = json!(refit.rmse);
            fit["amplitudes_kept_from_em"] = json!(refit.kept_start);
            refit.mixture
        }
    };
    progress.finish();
    if result.stopped_at_cap {
        eprintln!(
            "note: --components auto stopped at the cap of {} components while the BIC still falls; \
             raise --max-components to allow more",
            args.max_components
        );
    }
    for &i in &result.sharpness_at_limit {
        eprintln!(
            "note: component {i} ended with its sharpness at a limit of the {} range ({:e})",
            kind.name(),
            mixture.lobes[i].sharpness[0]
        );
    }
    crate::io::write_file(args.out, |tmp| {
        sfr_io::mixture::save_with(&mixture, tmp, Some(fit.clone()), Some(input.record))
            .map_err(|e| e.to_string())
    })?;
    Ok(json!({
        "model": args.out.display().to_string(), "lobe": kind.name(), "components": mixture.len(), "fit": fit,
    })
    .to_string())
}

/// The mixture of a model file (read by [`crate::io::read_model`]); a basis model is an error naming the
/// command that needs a mixture.
fn load(path: &Path, command: &str) -> Result<Mixture, String> {
    match crate::io::read_model(path)? {
        Model::Mixture(m) => Ok(m.mixture),
        Model::Basis(_) => Err(format!(
            "{}: a basis model; sfr {command} needs a mixture model (sfr em, sfr fit --basis sg)",
            path.display()
        )),
    }
}

/// `sfr eval` on a mixture: the value (scale times pdf) and the pdf.
pub fn eval_command(mixture: &Mixture, dir: [f64; 3]) -> Result<String, String> {
    // the one direction rule of the library (scaled first: 1e308,1e308,1e308 is a direction)
    let d = sfr_core::unit_direction(dir).map_err(|e| e.to_string())?;
    let mut values = vec![0.0; mixture.channels()];
    eval_channels(&channel_batches(mixture), &[Some(d)], &mut values)?;
    let pdf = mixture.pdf(d);
    crate::fitting::check_finite_values(&values, pdf)?;
    Ok(json!({ "values": values, "pdf": pdf }).to_string())
}

/// `sfr render` of a mixture model: every channel of its colour (one channel without), on the `--like` image's
/// layout or a 1024x512 equirectangular map; with `--like`, the error against that image when the channel counts
/// agree. The caller has checked `out` ([`crate::fitting::check_render_out`]).
pub fn render_command(
    mixture: &Mixture,
    out: &Path,
    like: Option<&Path>,
    layout: Layout,
) -> Result<String, String> {
    use sfr_core::image::{EnvImage, EquirectConvention, Projection};
    use sfr_core::tonemap::ToneMap;
    let channels = mixture.channels();
    let mut metrics = None;
    let (template, tone) = match like {
        Some(path) => {
            let input = read_input(path, &layout)?;
            let Some(image) = input.image else {
                return Err("--like must be an image, not a sample file".into());
            };
            let s = &input.samples;
            if s.channels() == channels {
                let mut recon = vec![0.0; s.len() * channels];
                let dirs: Vec<Option<[f64; 3]>> = s.dirs().iter().map(|&d| Some(d)).collect();
                eval_channels(&channel_batches(mixture), &dirs, &mut recon)?;
                let e = sfr_fit::metrics::error_metrics(s.values(), &recon, channels, s.weights());
                metrics = Some(crate::fitting::metrics_json(&e, None));
            }
            let tone =
                ToneMap::from_reference(image.data(), image.channels(), &image.domain_mask());
            (image, Some(tone))
        }
        None => {
            let (w, h) = (1024, 512);
            let blank = EnvImage::new(
                w,
                h,
                1,
                vec![0.0; w * h],
                Projection::Equirect(EquirectConvention::blender()),
            )
            .expect("a valid blank image");
            (blank, None)
        }
    };
    // row by row through the batched kernels, in parallel over rows
    let batches = channel_batches(mixture);
    let mut image = template.like(channels);
    {
        use rayon::prelude::*;
        let width = template.width().max(1);
        image
            .data_mut()
            .par_chunks_mut(width * channels)
            .enumerate()
            .try_for_each(|(row, line)| {
                let dirs: Vec<Option<[f64; 3]>> =
                    (0..width).map(|col| template.direction(col, row)).collect();
                eval_channels(&batches, &dirs, line)
            })?;
    }
    crate::fitting::save_render(&image, tone, out)?;
    Ok(json!({
        "out": out.display().to_string(), "width": image.width(), "height": image.height(),
        "channels": channels, "metrics": metrics,
    })
    .to_string())
}

/// One scalar mixture per channel sharing the lobes (`Mixture::value_channels` as mixtures), each with its
/// batched evaluator: the colour evaluated by the batched kernels.
fn channel_batches(m: &Mixture) -> Vec<sfr_core::mixture::MixtureBatch> {
    match &m.colour {
        None => vec![m.prepared_batch()],
        Some(c) => (0..c.channels)
            .map(|ch| {
                let a: Vec<f64> = (0..m.len())
                    .map(|i| c.amplitudes[i * c.channels + ch])
                    .collect();
                let total: f64 = a.iter().sum();
                let one = Mixture {
                    weights: if total > 0.0 {
                        a.iter().map(|v| v / total).collect()
                    } else {
                        m.weights.clone()
                    },
                    scale: total,
                    colour: None,
                    ..m.clone()
                };
                one.prepared_batch()
            })
            .collect(),
    }
}

/// Every channel of `m` at unit directions `dirs` (interleaved into `out`, `channels` per direction) by the
/// batched kernels; `None` entries (pixels without a direction) get 0.
fn eval_channels(
    batches: &[sfr_core::mixture::MixtureBatch],
    dirs: &[Option<[f64; 3]>],
    out: &mut [f64],
) -> Result<(), String> {
    let c = batches.len();
    let pick: Vec<usize> = (0..dirs.len()).filter(|&i| dirs[i].is_some()).collect();
    let [mut x, mut y, mut z] = [const { Vec::new() }; 3];
    for &i in &pick {
        let d = dirs[i].expect("picked");
        x.push(d[0]);
        y.push(d[1]);
        z.push(d[2]);
    }
    out.fill(0.0);
    let mut v = vec![0.0; pick.len()];
    for (ch, b) in batches.iter().enumerate() {
        b.value_batch(&x, &y, &z, &mut v)
            .map_err(|e| e.to_string())?;
        for (&i, &value) in pick.iter().zip(&v) {
            out[i * c + ch] = value;
        }
    }
    Ok(())
}

/// `sfr sample`: `n` directions with their pdf, streamed as CSV on stdout (constant memory for any `n`).
pub fn sample_command(model: &Path, n: usize, seed: u64) -> Result<String, String> {
    let mixture = load(model, "sample")?;
    if n == 0 {
        return Err("-n must be at least 1".into());
    }
    let mut rng = sfr_core::rng::SplitMix64::new(seed);
    let mut uniform = move || rng.uniform();
    let mut out = crate::io::Stdout::new();
    out.write(format_args!("x,y,z,pdf\n"))?;
    for _ in 0..n {
        let (d, pdf) = mixture.sample([uniform(), uniform(), uniform()]);
        out.write(format_args!("{},{},{},{}\n", d[0], d[1], d[2], pdf))?;
    }
    out.flush()?;
    Ok(String::new())
}
