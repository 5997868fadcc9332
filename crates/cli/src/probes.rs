//! `sfr fit` over many inputs (several `--input` files, or folders of them): one model per input in the `--out`
//! folder and a summary. Inputs that share a direction set (images of one size and layout, sample files with the
//! same directions and weights) are fitted together by one `ProbeFitter`: the basis is evaluated and the fit
//! factored once for all of them (`sfr_fit::ProbeFitters`).

use crate::fitting::{
    FitArgs, Input, fit_report, fit_setup, measure, read_input, solve_sloan_window,
};
use rayon::prelude::*;
use serde_json::{Value, json};
use sfr_core::Samples;
use sfr_fit::{FitError, ProbeFitters};
use sfr_io::model::BasisModel;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Inputs read and held in memory at a time (their values and the fitted models).
const CHUNK: usize = 256;

/// The files `paths` name: files as given, folders replaced by their `.exr`, `.hdr`, `.png` and `.csv` files (sorted by
/// name, not recursive).
pub fn expand_inputs(paths: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| format!("cannot list the folder {}: {e}", path.display()))?
                .filter_map(|entry| entry.ok().map(|e| e.path()))
                .filter(|p| {
                    p.is_file()
                        && matches!(
                            crate::fitting::extension(p).as_str(),
                            "exr" | "hdr" | "png" | "csv"
                        )
                })
                .collect();
            if found.is_empty() {
                return Err(format!(
                    "the folder {} holds no .exr, .hdr, .png or .csv file",
                    path.display()
                ));
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(path.clone());
        }
    }
    Ok(files)
}

/// The model file of each input: `<out>/<file stem>.json`; two inputs with one stem are refused.
fn model_paths(inputs: &[PathBuf], out: &Path) -> Result<Vec<PathBuf>, String> {
    let mut seen = std::collections::HashMap::new();
    inputs
        .iter()
        .map(|input| {
            let stem = input
                .file_stem()
                .and_then(|s| s.to_str())
                .ok_or_else(|| format!("the input {} has no usable file name", input.display()))?;
            if let Some(other) = seen.insert(stem.to_owned(), input) {
                return Err(format!(
                    "the inputs {} and {} would both write {stem}.json in {}: rename one",
                    other.display(),
                    input.display(),
                    out.display()
                ));
            }
            Ok(out.join(format!("{stem}.json")))
        })
        .collect()
}

/// `sfr fit` with many inputs: `args.out` is the output folder (created if missing). Returns the JSON summary.
pub fn fit_many_command(inputs: &[PathBuf], args: &FitArgs<'_>) -> Result<String, String> {
    let inputs = expand_inputs(inputs)?;
    let out = args.out;
    if out.exists() && !out.is_dir() {
        return Err(format!(
            "--out {} is a file; with several inputs it names the folder of their models",
            out.display()
        ));
    }
    let models = model_paths(&inputs, out)?;
    if args.basis == "sg" {
        std::fs::create_dir_all(out)
            .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
        let fits = inputs
            .iter()
            .zip(&models)
            .map(|(input, model)| {
                let report = crate::fitting::fit_command(&FitArgs {
                    input,
                    out: model,
                    ..args.clone()
                })?;
                serde_json::from_str::<Value>(&report).map_err(|e| e.to_string())
            })
            .collect::<Result<Vec<_>, String>>()?;
        return Ok(json!({"inputs": inputs.len(), "fits": fits}).to_string());
    }
    let (basis, options, solve_sloan) = fit_setup(args)?;
    let limit = crate::io::memory_limit()?;
    let checks = crate::io::Inputs::new(inputs.iter().map(PathBuf::as_path));
    for model in &models {
        checks.check_output(model, "the model")?;
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let progress = crate::progress::Spinner::start("fitting");
    let start = Instant::now();
    // one fitter per direction set, kept across chunks
    let mut fitters = ProbeFitters::within(basis, options, limit);
    let mut fits = Vec::with_capacity(inputs.len());
    for (chunk, chunk_models) in inputs.chunks(CHUNK).zip(models.chunks(CHUNK)) {
        let read: Vec<Input> = chunk
            .par_iter()
            .map(|p| read_input(p, &args.layout))
            .collect::<Result<_, _>>()?;
        let sets: Vec<&Samples> = read.iter().map(|input| &input.samples).collect();
        let fitted = fitters.fit(&sets).map_err(|e| match e.error {
            FitError::MemoryLimit { .. } => format!(
                "{}: {} (SFR_MEMORY_LIMIT)",
                chunk[e.index].display(),
                e.error
            ),
            _ => format!("{}: {}", chunk[e.index].display(), e.error),
        })?;
        let reports: Vec<Value> = fitted
            .into_par_iter()
            .enumerate()
            .map(|(i, mut fitted)| {
                let input = &read[i];
                if solve_sloan {
                    solve_sloan_window(&mut fitted, &input.samples)
                        .map_err(|e| format!("{}: {e}", chunk[i].display()))?;
                }
                let metrics = measure(&fitted, input);
                let model =
                    BasisModel::from_fit(&fitted, Some(metrics.clone()), input.record.clone());
                crate::io::write_file(&chunk_models[i], |tmp| {
                    model.save(tmp).map_err(|e| e.to_string())
                })?;
                let mut report = fit_report(&chunk_models[i], &fitted, &model, &metrics);
                report["input"] = json!(chunk[i].display().to_string());
                Ok(report)
            })
            .collect::<Result<_, String>>()?;
        fits.extend(reports);
    }
    let seconds = start.elapsed().as_secs_f64();
    progress.finish();
    Ok(json!({
        "inputs": inputs.len(), "direction_sets": fitters.direction_sets(), "seconds": seconds,
        "inputs_per_second": inputs.len() as f64 / seconds, "out": out.display().to_string(), "fits": fits,
    })
    .to_string())
}
