//! `sfr survey` and `sfr fit --max-rmse`: I/O, progress bars and file writing around `sfr_survey`.

use crate::fitting::{Layout, read_input};
use serde_json::{Value, json};
use sfr_core::Domain;
use sfr_io::model::{BasisModel, MetricsRecord};
use sfr_survey::representation::{Model, Representation};
use sfr_survey::scene::Scene;
use sfr_survey::selection::{Metric, select};
use sfr_survey::sweep::{Row, Status, Survey, SurveyOptions, jobs, run};
use sfr_survey::{charts, report};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Everything `sfr survey` takes.
pub struct SurveyArgs<'a> {
    pub inputs: &'a [PathBuf],
    pub domain: &'a str,
    pub out: &'a Path,
    pub quick: bool,
    pub families: &'a [String],
    pub seed: u64,
    pub sheet_floats: usize,
    pub refine: &'a str,
    pub em_iterations: Option<usize>,
    pub em_samples: Option<usize>,
    pub em_tolerance: Option<f64>,
    pub layout: Layout,
}

/// The command line as run, for the reports.
fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("sfr {}", args.join(" "))
}

fn parse_domain(text: &str) -> Result<Option<Domain>, String> {
    match text {
        "auto" => Ok(None),
        "sphere" => Ok(Some(Domain::Sphere)),
        "hemisphere" => Ok(Some(Domain::UpperHemisphere)),
        other => Err(format!(
            "--domain must be auto, sphere or hemisphere, not '{other}'"
        )),
    }
}

fn parse_representations(names: &[String]) -> Result<Vec<Representation>, String> {
    let mut out: Vec<Representation> = vec![];
    for name in names {
        let r: Representation = name
            .parse()
            .map_err(|e: sfr_survey::SurveyError| e.to_string())?;
        if !out.contains(&r) {
            out.push(r);
        }
    }
    Ok(out)
}

/// Reads one input as a scene.
fn scene_of(
    path: &Path,
    domain: Option<Domain>,
    layout: &Layout,
    name: &str,
) -> Result<Scene, String> {
    let input = read_input(path, layout)?;
    let scene = match &input.image {
        Some(image) => Scene::from_image(name, image, domain, input.record.clone()),
        None => Scene::from_samples(name, &input.samples, domain).map(|mut s| {
            let outside = s.source["outside_domain"].as_u64().unwrap_or(0);
            if outside > 0 {
                eprintln!(
                    "note: {}: {outside} samples lie outside the {} and are left out",
                    path.display(),
                    s.domain.name()
                );
            }
            let mut source = input.record.clone();
            source["outside_domain"] = outside.into();
            s.source = source;
            s
        }),
    };
    scene.map_err(|e| format!("{}: {e}", path.display()))
}

/// A progress bar over `n` fits (hidden unless stderr is a terminal).
fn bar(n: usize, what: &str) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(n as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    crate::io::write_text(path, text)
}

/// Writes one survey's files into `dir` (a fresh folder); returns their names.
fn write_survey(
    survey: &Survey,
    scene: &Scene,
    dir: &Path,
    command: &str,
) -> Result<Vec<PathBuf>, String> {
    let mut files = vec![];
    let json_path = dir.join("survey.json");
    let text = serde_json::to_string_pretty(&report::survey_json(survey, command))
        .map_err(|e| format!("cannot write JSON: {e}"))?;
    write(&json_path, &text)?;
    files.push(json_path);
    let md = dir.join("survey.md");
    write(&md, &report::survey_markdown(survey, command))?;
    files.push(md);
    files.extend(charts::write_charts(survey, dir).map_err(|e| e.to_string())?);
    if let Some(image) = &scene.image {
        let sheet = dir.join("contact_sheet.png");
        charts::write_contact_sheet(survey, image, &scene.mask(), &sheet)
            .map_err(|e| e.to_string())?;
        files.push(sheet);
    }
    Ok(files)
}

/// `sfr survey`: returns the JSON report.
pub fn survey_command(args: &SurveyArgs<'_>) -> Result<String, String> {
    let domain = parse_domain(args.domain)?;
    let representations = parse_representations(args.families)?;
    if args.sheet_floats == 0 {
        return Err("--sheet-floats must be at least 1".into());
    }
    for input in args.inputs {
        if !input.exists() {
            return Err(format!("input file {} does not exist", input.display()));
        }
    }
    let inputs = crate::io::Inputs::new(args.inputs.iter().map(PathBuf::as_path));
    for name in ["summary.json", "summary.md"] {
        inputs.check_output(&args.out.join(name), "--out")?;
    }
    if args.out.is_file() {
        return Err(format!(
            "--out {} is a file, not a folder",
            args.out.display()
        ));
    }
    let options = SurveyOptions {
        representations,
        quick: args.quick,
        seed: args.seed,
        sheet_floats: args.sheet_floats,
        refine: args.refine.parse().map_err(|e| format!("--refine: {e}"))?,
        ..SurveyOptions::default()
    };
    let mut options = options;
    if let Some(n) = args.em_iterations {
        options.em_iterations = n;
    }
    if let Some(n) = args.em_samples {
        if n == 0 {
            return Err("--em-samples must be at least 1".into());
        }
        options.em_max_samples = n;
    }
    if let Some(t) = args.em_tolerance {
        if !(t.is_finite() && t >= 0.0) {
            return Err(format!("--em-tolerance must be finite and >= 0, not {t}"));
        }
        options.em_tolerance = t;
    }
    // every scene is read and validated before the first fit
    let mut scenes = vec![];
    if args.inputs.is_empty() {
        let domains = match domain {
            Some(d) => vec![d],
            None => vec![Domain::Sphere, Domain::UpperHemisphere],
        };
        scenes.extend(domains.into_iter().map(Scene::default_scene));
    } else {
        let mut names: Vec<String> = vec![];
        for path in args.inputs {
            let stem = path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("input")
                .to_string();
            let mut name = stem.clone();
            let mut k = 2;
            while names.contains(&name) {
                name = format!("{stem}-{k}");
                k += 1;
            }
            names.push(name.clone());
            inputs.check_folder(&args.out.join(&name), "--out")?;
            scenes.push(scene_of(path, domain, &args.layout, &name)?);
        }
    }
    // the sweep of every scene is validated before the first fit; its length sizes the progress bar
    let counts = scenes
        .iter()
        .map(|scene| {
            jobs(scene, &options)
                .map(|j| j.len())
                .map_err(|e| format!("{}: {e}", scene.name))
        })
        .collect::<Result<Vec<usize>, String>>()?;
    let command = command_line();
    let mut surveys = vec![];
    let mut report_inputs = vec![];
    for (scene, n) in scenes.iter().zip(counts) {
        let progress = bar(n, &scene.name);
        let survey = run(scene, &options, &|row: &Row| {
            progress.set_message(format!(
                "{} {} {}",
                row.representation, row.size_name, row.size
            ));
            progress.inc(1);
        })
        .map_err(|e| format!("{}: {e}", scene.name))?;
        progress.finish_and_clear();
        std::fs::create_dir_all(args.out)
            .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
        let dir = args.out.join(&scene.name);
        // the folder appears whole or not at all: a killed survey leaves the previous results intact
        let files: Vec<PathBuf> =
            crate::io::write_folder(&dir, |tmp| write_survey(&survey, scene, tmp, &command))?
                .into_iter()
                .filter_map(|f| f.file_name().map(|n| dir.join(n)))
                .collect();
        report_inputs.push(json!({
            "input": scene.name, "domain": scene.domain.name(), "rows": survey.rows.len(),
            "failed": survey.rows.iter().filter(|r| r.status == Status::Failed).map(|r| format!(
                "{} {} {}: {}", r.representation, r.size_name, r.size, r.failure.as_deref().unwrap_or(""))).collect::<Vec<_>>(),
            "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
        }));
        surveys.push(survey);
    }
    let summary_json = args.out.join("summary.json");
    let text = serde_json::to_string_pretty(&report::summary_json(&surveys))
        .map_err(|e| format!("cannot write JSON: {e}"))?;
    write(&summary_json, &text)?;
    write(
        &args.out.join("summary.md"),
        &report::summary_markdown(&surveys, &command),
    )?;
    Ok(json!({"out": args.out.display().to_string(), "inputs": report_inputs}).to_string())
}

/// Everything `sfr fit --max-rmse` takes.
pub struct SelectArgs<'a> {
    pub input: &'a Path,
    pub target: f64,
    pub metric: &'a str,
    pub families: &'a [String],
    pub domain: &'a str,
    pub seed: u64,
    pub layout: Layout,
    pub out: &'a Path,
}

fn row_json(r: &Row) -> Value {
    json!({
        "representation": r.representation, r.size_name: r.size, "floats": r.floats, "rmse": r.rmse,
        "relative_rmse": r.relative_rmse, "ssim": r.ssim, "eval_ns": r.eval_ns, "warnings": r.warnings,
    })
}

/// `sfr fit --max-rmse`: picks the smallest representation that meets the target, writes its model.
pub fn select_command(args: &SelectArgs<'_>) -> Result<String, String> {
    let metric: Metric = args.metric.parse()?;
    if !(args.target.is_finite() && args.target >= 0.0) {
        return Err(format!(
            "--max-rmse {} must be a finite number >= 0",
            args.target
        ));
    }
    let domain = parse_domain(args.domain)?;
    let representations = parse_representations(args.families)?;
    crate::io::Inputs::new([args.input]).check_output(args.out, "--out")?;
    let name = args
        .input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("input")
        .to_string();
    let scene = scene_of(args.input, domain, &args.layout, &name)?;
    let options = SurveyOptions {
        representations,
        seed: args.seed,
        ..SurveyOptions::default()
    };
    let progress = crate::progress::Spinner::start("selecting");
    let selection =
        select(&scene, metric, args.target, &options, &|_| {}).map_err(|e| e.to_string())?;
    progress.finish();
    let c = &selection.chosen;
    let (Some(rmse), Some(max_error)) = (c.rmse, c.max_error) else {
        return Err(format!(
            "the chosen {} {} {} has no error metrics",
            c.representation, c.size_name, c.size
        ));
    };
    let metrics = MetricsRecord {
        rmse,
        // undefined for a zero scene: left out of the file
        relative_rmse: c.relative_rmse.unwrap_or(f64::INFINITY),
        max_error,
        ssim: c.ssim.filter(|s| s.is_finite()),
    };
    let input_record =
        json!({"source": scene.source, "channel": "luminance", "domain": scene.domain.name()});
    crate::io::write_file(args.out, |tmp| {
        match &selection.model {
        Model::Basis(fitted) => BasisModel::from_fit(fitted, Some(metrics), input_record)
            .save(tmp)
            .map_err(|e| e.to_string()),
        Model::Mixture(mixture, _) => sfr_io::mixture::save_with(
                mixture,
                tmp,
                Some(json!({"method": "em", "selected_by": metric.name(), "target": args.target, "details": c.details})),
                Some(input_record),
            )
            .map_err(|e| e.to_string()),
    }
    })?;
    let error = metric.error(c).unwrap_or(f64::NAN);
    Ok(json!({
        "model": args.out.display().to_string(),
        "message": format!(
            "{} {} {} ({} floats) meets {} <= {} with {}",
            c.representation, c.size_name, c.size, c.floats,
            if metric == Metric::Ssim { "1 - ssim" } else { metric.name() }, args.target, error
        ),
        "target": {"metric": metric.name(), "max": args.target},
        "chosen": row_json(c),
        "runners_up": selection.runners_up.iter().map(row_json).collect::<Vec<_>>(),
        "tried": selection.tried.len(),
        "channel": "luminance",
    })
    .to_string())
}
