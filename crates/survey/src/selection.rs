//! Model selection: the smallest representation that meets an error target.
//!
//! Every candidate representation is fitted at its sizes in ascending order until one meets the target (the
//! sweep of [`Representation::sizes`](crate::representation::Representation::sizes), full, not quick); sizes with more floats than the best choice found so
//! far are not tried, since they cannot win. The choice has the fewest stored floats; ties go to the faster
//! evaluation. The runners-up are the other representations' first sizes that met the target.

use crate::SurveyError;
use crate::representation::Model;
use crate::scene::Scene;
use crate::sweep::{Measured, Row, SurveyOptions, measure, representations};
use crate::timing::timing_directions;
use std::time::Duration;

/// What the target bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// The solid-angle-weighted RMSE.
    Rmse,
    /// RMSE relative to the scene's weighted RMS.
    RelativeRmse,
    /// `1 − SSIM` of the tone-mapped luminance (needs an image scene).
    Ssim,
}

impl Metric {
    /// `rmse`, `relative-rmse`, `ssim`.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Rmse => "rmse",
            Metric::RelativeRmse => "relative-rmse",
            Metric::Ssim => "ssim",
        }
    }

    /// The error of a measured row under this metric (`None` when it was not measured).
    pub fn error(self, row: &Row) -> Option<f64> {
        match self {
            Metric::Rmse => row.rmse,
            Metric::RelativeRmse => row.relative_rmse,
            Metric::Ssim => row.ssim.map(|s| 1.0 - s),
        }
    }

    fn describe(self, target: f64) -> String {
        match self {
            Metric::Ssim => format!("1 - ssim <= {target}"),
            m => format!("{} <= {target}", m.name()),
        }
    }
}

impl std::str::FromStr for Metric {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "rmse" => Ok(Metric::Rmse),
            "relative-rmse" | "relative" => Ok(Metric::RelativeRmse),
            "ssim" => Ok(Metric::Ssim),
            other => Err(format!(
                "--metric must be rmse, relative-rmse or ssim, not '{other}'"
            )),
        }
    }
}

/// The chosen representation and the evidence.
#[derive(Clone, Debug)]
pub struct Selection {
    /// The chosen row.
    pub chosen: Row,
    /// Its model, to be written.
    pub model: Model,
    /// Other representations' smallest sizes that met the target, best first.
    pub runners_up: Vec<Row>,
    /// Every row fitted, in order.
    pub tried: Vec<Row>,
}

/// Picks the smallest representation (fewest floats; ties: faster evaluation) among `options.representations`
/// (empty: all that fit the scene's domain) whose `metric` error is at most `target`.
pub fn select(
    scene: &Scene,
    metric: Metric,
    target: f64,
    options: &SurveyOptions,
    progress: &(dyn Fn(&Row) + Sync),
) -> Result<Selection, SurveyError> {
    if !(target.is_finite() && target >= 0.0) {
        return Err(SurveyError::BadTarget(target));
    }
    if metric == Metric::Ssim && scene.image.is_none() {
        return Err(SurveyError::EmptyScene(
            "--metric ssim needs an image input (SSIM compares images)".into(),
        ));
    }
    let candidates = representations(scene, options)?;
    if candidates.is_empty() {
        return Err(SurveyError::EmptySweep("no representation to try".into()));
    }
    let budget = options.timing_budget.unwrap_or(Duration::from_millis(10));
    let timing_dirs = timing_directions(scene);
    let mut tried = vec![];
    let mut passing: Vec<(Row, Model)> = vec![];
    for r in candidates {
        for size in r.sizes(false) {
            let best = passing.iter().map(|(row, _)| row.floats).min();
            if best.is_some_and(|b| r.floats(size) > b) {
                break;
            }
            let Measured { row, model, .. } =
                measure(r, size, scene, options, budget, &timing_dirs, None);
            progress(&row);
            tried.push(row.clone());
            if let (Some(e), Some(model)) = (metric.error(&row), model)
                && e <= target
            {
                passing.push((row, model));
                break;
            }
        }
    }
    if passing.is_empty() {
        let closest = tried
            .iter()
            .filter_map(|r| metric.error(r).map(|e| (e, r)))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.floats.cmp(&b.1.floats)));
        return Err(SurveyError::Unreachable {
            target: metric.describe(target),
            closest: match closest {
                Some((e, r)) => format!(
                    "{} {} {} ({} floats) with {} = {e:.4e}",
                    r.representation,
                    r.size_name,
                    r.size,
                    r.floats,
                    if metric == Metric::Ssim {
                        "1 - ssim"
                    } else {
                        metric.name()
                    },
                ),
                None => "none: every fit failed".into(),
            },
        });
    }
    passing.sort_by(|a, b| {
        a.0.floats.cmp(&b.0.floats).then(
            a.0.eval_ns
                .unwrap_or(f64::INFINITY)
                .total_cmp(&b.0.eval_ns.unwrap_or(f64::INFINITY)),
        )
    });
    let mut passing = passing.into_iter();
    let (chosen, model) = passing.next().expect("not empty");
    Ok(Selection {
        chosen,
        model,
        runners_up: passing.map(|(row, _)| row).collect(),
        tried,
    })
}
