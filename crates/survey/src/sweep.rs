//! The survey: every representation, every size of its sweep, fitted to one scene, reconstructed at every
//! sample, measured, and timed. One [`Row`] per representation and size; a fit that fails (or panics) is
//! recorded in its row with the reason, and the others go on.

use crate::SurveyError;
use crate::representation::{Model, Representation, fit_representation};
use crate::scene::Scene;
use crate::timing::{eval_ns, timing_directions};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;
use sfr_core::batch::UnitDirs;
use sfr_core::image::EnvImage;
use sfr_core::mixture::Mixture;
use sfr_em::Refine;
use sfr_fit::metrics::{error_metrics, tone_mapped_ssim};
use std::time::{Duration, Instant};

/// What to survey and how.
#[derive(Clone, Debug)]
pub struct SurveyOptions {
    /// The representations to compare; empty means every one that fits the scene's domain.
    pub representations: Vec<Representation>,
    /// Shorter sweeps ([`Representation::sizes`]) and timing (2 ms per row instead of 5).
    pub quick: bool,
    /// Seed of every EM initialization.
    pub seed: u64,
    /// Timing budget per row; `None`: 5 ms (2 ms quick): five rounds of at least 1 ms over the same 4096
    /// directions, the best kept.
    pub timing_budget: Option<Duration>,
    /// The contact sheet shows each representation at the size closest to this many floats (default 16).
    pub sheet_floats: usize,
    /// Iteration cap of every EM fit (default 500, as `sfr-em`; a fit that reaches it is reported as not
    /// converged).
    pub em_iterations: usize,
    /// EM fits at most this many samples (default 65536): every k-th sample, its weight times k (a coarser
    /// quadrature of the same integral); errors are still measured at every sample.
    pub em_max_samples: usize,
    /// Convergence tolerance of every EM fit ([`sfr_em::EmOptions::tolerance`]; default 1e-6, ten times that
    /// of `sfr-em`: the survey refits the amplitudes afterwards, and the last digits of the likelihood move no row
    /// by more than a few per cent while costing a third of the time).
    pub em_tolerance: f64,
    /// How mixture amplitudes are chosen after EM (default [`Refine::Amplitudes`]: non-negative least squares
    /// against every sample of the scene; EM's own RMSE is kept in the row's details).
    pub refine: Refine,
}

impl Default for SurveyOptions {
    fn default() -> Self {
        SurveyOptions {
            representations: vec![],
            quick: false,
            seed: 0,
            timing_budget: None,
            sheet_floats: 16,
            em_iterations: 500,
            em_max_samples: 65536,
            em_tolerance: 1e-6,
            refine: Refine::Amplitudes,
        }
    }
}

/// Whether a row's fit worked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Fitted and measured, nothing to report.
    Ok,
    /// Fitted and measured, but a failure mode was met (see `warnings`).
    Warning,
    /// No model: see `failure`.
    Failed,
}

/// One representation at one size.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The scene's name.
    pub input: String,
    /// `sphere` or `hemisphere`.
    pub domain: &'static str,
    /// Family or lobe name.
    pub representation: &'static str,
    /// `basis` or `mixture`.
    pub kind: &'static str,
    /// `degree` or `components`.
    pub size_name: &'static str,
    /// The degree or the component count.
    pub size: u32,
    /// Stored floats per channel.
    pub floats: usize,
    /// Whether the fit worked.
    pub status: Status,
    /// Why there is no model (failed rows).
    pub failure: Option<String>,
    /// Failure modes met by a fit that still produced a model.
    pub warnings: Vec<String>,
    /// Solid-angle-weighted RMSE over the scene's samples.
    pub rmse: Option<f64>,
    /// RMSE divided by the weighted RMS of the scene.
    pub relative_rmse: Option<f64>,
    /// Largest absolute error at a sample.
    pub max_error: Option<f64>,
    /// Mean SSIM of the tone-mapped luminance over the domain's pixels (image scenes only).
    pub ssim: Option<f64>,
    /// Evaluation time, ns per direction, one thread, a batch of up to 4096 directions (a measurement: varies
    /// between runs).
    pub eval_ns: Option<f64>,
    /// Wall time of the fit in milliseconds (all threads; a measurement).
    pub fit_ms: Option<f64>,
    /// Best for its size: no other row with at most as many floats has a lower RMSE.
    pub pareto: bool,
    /// Fit method and settings.
    pub parameters: Value,
    /// What the fit reported.
    pub details: Value,
}

/// A contact-sheet entry: a reconstruction rendered in the scene's layout.
#[derive(Clone, Debug)]
pub struct SheetEntry {
    /// Label, e.g. `sh 3 (16 floats)`.
    pub label: String,
    /// Index of the row in [`Survey::rows`].
    pub row: usize,
    /// One channel, the scene's layout, zero outside the domain.
    pub image: EnvImage,
}

/// The result of [`run`].
#[derive(Clone, Debug, Serialize)]
pub struct Survey {
    /// The scene's name.
    pub input: String,
    /// `sphere` or `hemisphere`.
    pub domain: &'static str,
    /// Number of samples.
    pub samples: usize,
    /// Where the scene came from.
    pub source: Value,
    /// Whether the quick sweep was run.
    pub quick: bool,
    /// The EM seed.
    pub seed: u64,
    /// Rows, in the order representations were given and sizes ascending.
    pub rows: Vec<Row>,
    /// Contact sheet entries (not serialized).
    #[serde(skip)]
    pub sheet: Vec<SheetEntry>,
}

/// The representations a survey of `scene` with `options` compares (validated against the scene's domain).
pub fn representations(
    scene: &Scene,
    options: &SurveyOptions,
) -> Result<Vec<Representation>, SurveyError> {
    if options.representations.is_empty() {
        return Ok(Representation::all_for(scene.domain));
    }
    for r in &options.representations {
        if !r.fits(scene.domain) {
            return Err(SurveyError::WrongDomain {
                representation: r.name().to_string(),
                domain: scene.domain.name(),
            });
        }
    }
    Ok(options.representations.clone())
}

/// Every (representation, size) the survey fits, in order.
pub fn jobs(
    scene: &Scene,
    options: &SurveyOptions,
) -> Result<Vec<(Representation, u32)>, SurveyError> {
    let jobs: Vec<_> = representations(scene, options)?
        .into_iter()
        .flat_map(|r| r.sizes(options.quick).into_iter().map(move |s| (r, s)))
        .collect();
    if jobs.is_empty() {
        return Err(SurveyError::EmptySweep("no representation to fit".into()));
    }
    Ok(jobs)
}

/// The model's values at every sample of the scene (in parallel, deterministic); NaN where a chunk of samples
/// was refused (a direction below the horizon of a hemispherical basis), which the row reports as a failure.
pub fn reconstruct(model: &Model, scene: &Scene) -> Vec<f64> {
    let dirs = scene.samples.dirs();
    let mut out = vec![0.0; dirs.len()];
    out.par_chunks_mut(1024)
        .zip(dirs.par_chunks(1024))
        .for_each(|(o, d)| {
            let [x, y, z] = crate::representation::soa(d);
            let done = UnitDirs::new(&x, &y, &z).and_then(|dirs| model.eval_batch(&dirs, o));
            if done.is_err() {
                o.fill(f64::NAN);
            }
        });
    out
}

/// The reconstruction scattered into the scene's image layout (zero outside the domain).
pub fn render(scene: &Scene, recon: &[f64]) -> Option<EnvImage> {
    let image = scene.image.as_ref()?;
    let mut out = image.like(1);
    for (&p, &v) in scene.pixels.iter().zip(recon) {
        out.data_mut()[p] = v;
    }
    Some(out)
}

/// SSIM of two one-channel images of the scene after the scene's tone mapping, over the domain's pixels.
pub fn scene_ssim(scene: &Scene, rendered: &EnvImage) -> Option<f64> {
    let image = scene.image.as_ref()?;
    tone_mapped_ssim(image, rendered, &scene.mask())
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Which size of each representation the contact sheet shows: the one with floats closest to the target in
/// ratio (ties to the smaller).
fn sheet_size(r: Representation, quick: bool, target: usize) -> u32 {
    let sizes = r.sizes(quick);
    let distance = |s: &u32| {
        ((r.floats(*s).max(1) as f64) / target.max(1) as f64)
            .ln()
            .abs()
    };
    *sizes
        .iter()
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))
        .expect("sweeps are not empty")
}

/// Marks every row that is best for its size (see [`Row::pareto`]).
pub fn mark_pareto(rows: &mut [Row]) {
    let measured: Vec<(usize, f64)> = rows
        .iter()
        .filter_map(|r| r.rmse.map(|e| (r.floats, e)))
        .collect();
    for row in rows.iter_mut() {
        row.pareto = row.rmse.is_some_and(|e| {
            !measured
                .iter()
                .any(|&(floats, other)| floats <= row.floats && other < e)
        });
    }
}

/// One representation at one size, fitted and measured.
pub struct Measured {
    /// The row (failed, with the reason, when there is no model).
    pub row: Row,
    /// The model, when the fit worked and its reconstruction is finite.
    pub model: Option<Model>,
    /// The reconstruction in the scene's image layout (image scenes with a model).
    pub rendered: Option<EnvImage>,
}

/// Fits `representation` at `size` (a panic is caught and reported as the row's failure; `warm`: a smaller
/// mixture of the same kind to grow, see [`fit_representation`]), reconstructs it at every sample, measures it,
/// and times its evaluation at `timing_dirs` for `budget`.
pub fn measure(
    representation: Representation,
    size: u32,
    scene: &Scene,
    options: &SurveyOptions,
    budget: Duration,
    timing_dirs: &[[f64; 3]],
    warm: Option<&Mixture>,
) -> Measured {
    let mut measured = fit_and_measure(representation, size, scene, options, warm);
    if let Some(model) = &measured.model {
        measured.row.eval_ns = Some(eval_ns(model, timing_dirs, budget));
    }
    measured
}

/// [`measure`] without the timing: the row's `eval_ns` is left `None`.
fn fit_and_measure(
    representation: Representation,
    size: u32,
    scene: &Scene,
    options: &SurveyOptions,
    warm: Option<&Mixture>,
) -> Measured {
    let start = Instant::now();
    let fitted = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        fit_representation(representation, size, scene, options, warm)
    }))
    .unwrap_or_else(|p| Err(format!("internal error (panic): {}", panic_message(&*p))));
    let fit_ms = start.elapsed().as_secs_f64() * 1e3;
    let mut row = Row {
        input: scene.name.clone(),
        domain: scene.domain.name(),
        representation: representation.name(),
        kind: representation.kind(),
        size_name: representation.size_name(),
        size,
        floats: representation.floats(size),
        status: Status::Failed,
        failure: None,
        warnings: vec![],
        rmse: None,
        relative_rmse: None,
        max_error: None,
        ssim: None,
        eval_ns: None,
        fit_ms: None,
        pareto: false,
        parameters: Value::Null,
        details: Value::Null,
    };
    let fit = match fitted {
        Err(reason) => {
            row.failure = Some(reason);
            return Measured {
                row,
                model: None,
                rendered: None,
            };
        }
        Ok(fit) => fit,
    };
    row.parameters = fit.parameters;
    row.details = fit.details;
    row.warnings = fit.warnings;
    row.fit_ms = Some(fit_ms);
    let recon = reconstruct(&fit.model, scene);
    if let Some(i) = recon.iter().position(|v| !v.is_finite()) {
        row.failure = Some(format!(
            "the reconstruction is not finite at sample {i} ({})",
            recon[i]
        ));
        return Measured {
            row,
            model: None,
            rendered: None,
        };
    }
    let e = error_metrics(scene.samples.values(), &recon, 1, scene.samples.weights());
    row.rmse = Some(e.rmse);
    row.relative_rmse = Some(e.relative_rmse);
    row.max_error = Some(e.max_error);
    let rendered = render(scene, &recon);
    row.ssim = rendered.as_ref().and_then(|im| scene_ssim(scene, im));
    row.status = if row.warnings.is_empty() {
        Status::Ok
    } else {
        Status::Warning
    };
    Measured {
        row,
        model: Some(fit.model),
        rendered,
    }
}

/// The timing budget per row: `options.timing_budget`, else 5 ms (2 ms quick).
pub fn timing_budget(options: &SurveyOptions) -> Duration {
    options.timing_budget.unwrap_or(if options.quick {
        Duration::from_millis(2)
    } else {
        Duration::from_millis(5)
    })
}

/// Runs the survey. `progress` is called after each row's fit (from any thread; its `eval_ns` is not measured
/// yet).
///
/// The representations are fitted in parallel, each one's sizes in ascending order (a mixture grows from the
/// previous size); every fit's result depends only on its inputs, so the rows do not depend on the thread count.
/// The evaluation times are measured afterwards, one row at a time, with no fit running beside them.
pub fn run(
    scene: &Scene,
    options: &SurveyOptions,
    progress: &(dyn Fn(&Row) + Sync),
) -> Result<Survey, SurveyError> {
    let jobs = jobs(scene, options)?;
    let budget = timing_budget(options);
    let timing_dirs = timing_directions(scene);
    // one chain per representation, in the order given
    let mut chains: Vec<(Representation, Vec<u32>)> = vec![];
    for (representation, size) in jobs {
        match chains.last_mut() {
            Some((r, sizes)) if *r == representation => sizes.push(size),
            _ => chains.push((representation, vec![size])),
        }
    }
    let fitted: Vec<Vec<Measured>> = chains
        .par_iter()
        .map(|(representation, sizes)| {
            // the last mixture fitted, grown into the next size of its kind
            let mut warm: Option<Mixture> = None;
            let mut done = Vec::with_capacity(sizes.len());
            for &size in sizes {
                let measured =
                    fit_and_measure(*representation, size, scene, options, warm.as_ref());
                warm = match (representation, &measured.model) {
                    (Representation::Mixture(_), Some(Model::Mixture(m, _))) => Some(m.clone()),
                    _ => None,
                };
                progress(&measured.row);
                done.push(measured);
            }
            done
        })
        .collect();
    let mut rows = Vec::new();
    let mut sheet = Vec::new();
    for ((representation, _), chain) in chains.iter().zip(fitted) {
        for Measured {
            mut row,
            rendered,
            model,
        } in chain
        {
            if let Some(model) = &model {
                row.eval_ns = Some(eval_ns(model, &timing_dirs, budget));
            }
            if row.size == sheet_size(*representation, options.quick, options.sheet_floats)
                && let Some(image) = rendered
            {
                sheet.push(SheetEntry {
                    label: format!("{} ({} floats)", representation.label(row.size), row.floats),
                    row: rows.len(),
                    image,
                });
            }
            rows.push(row);
        }
    }
    mark_pareto(&mut rows);
    Ok(Survey {
        input: scene.name.clone(),
        domain: scene.domain.name(),
        samples: scene.samples.len(),
        source: scene.source.clone(),
        quick: options.quick,
        seed: options.seed,
        rows,
        sheet,
    })
}
