//! Written results: `survey.json` (every row), `survey.md` (the same as tables, best representation per size
//! marked), and the cross-input summary.

use crate::sweep::{Row, Status, Survey};
use serde_json::{Value, json};
use std::fmt::Write as _;

/// Size budgets (floats per channel) of the "smallest error per budget" tables: the SH sizes up to degree 10.
pub const BUDGETS: [usize; 8] = [4, 9, 16, 25, 36, 64, 100, 121];

/// `x` with 3 significant digits (scientific below 1e-3 and from 1e5 on).
pub fn sig(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{x:.2e}")
    } else {
        let digits = if a == 0.0 {
            2
        } else {
            (2 - a.log10().floor() as i32).max(0) as usize
        };
        format!("{x:.digits$}")
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(|| "–".into(), sig)
}

/// The row with the lowest RMSE among those with at most `budget` floats.
pub fn best_within(rows: &[Row], budget: usize) -> Option<&Row> {
    rows.iter()
        .filter(|r| r.floats <= budget && r.rmse.is_some())
        .min_by(|a, b| {
            a.rmse
                .unwrap()
                .total_cmp(&b.rmse.unwrap())
                .then(a.floats.cmp(&b.floats))
        })
}

/// Above this relative RMSE in every row, RMSE cannot rank a scene's representations: all of them leave nearly
/// the whole squared error (a small, very bright source such as a sun dominates it), and the reports rank by SSIM.
pub const RMSE_CANNOT_RANK: f64 = 0.9;

/// What the reports rank a scene's rows by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ranking {
    /// Lowest RMSE (the default).
    Rmse,
    /// Highest SSIM: every row leaves relative RMSE above [`RMSE_CANNOT_RANK`] and the scene is an image.
    Ssim,
}

/// [`Ranking::Ssim`] when every measured row leaves relative RMSE above [`RMSE_CANNOT_RANK`] and the rows have
/// SSIM (image scenes), else [`Ranking::Rmse`].
pub fn ranking(rows: &[Row]) -> Ranking {
    let measured: Vec<&Row> = rows.iter().filter(|r| r.relative_rmse.is_some()).collect();
    let hopeless = !measured.is_empty()
        && measured
            .iter()
            .all(|r| r.relative_rmse.is_some_and(|e| e > RMSE_CANNOT_RANK));
    if hopeless && measured.iter().any(|r| r.ssim.is_some()) {
        Ranking::Ssim
    } else {
        Ranking::Rmse
    }
}

/// The best row within `budget` floats under `ranking`: [`best_within`] for RMSE, the highest SSIM otherwise.
pub fn best_within_by(rows: &[Row], budget: usize, ranking: Ranking) -> Option<&Row> {
    match ranking {
        Ranking::Rmse => best_within(rows, budget),
        Ranking::Ssim => rows
            .iter()
            .filter(|r| r.floats <= budget && r.ssim.is_some())
            .max_by(|a, b| {
                a.ssim
                    .unwrap()
                    .total_cmp(&b.ssim.unwrap())
                    .then(b.floats.cmp(&a.floats))
            }),
    }
}

/// `survey.json`: the survey, every row with every field.
pub fn survey_json(survey: &Survey, command: &str) -> Value {
    let mut v = serde_json::to_value(survey).expect("rows serialize");
    v["format"] = json!("sfr-survey");
    v["version"] = json!(1);
    v["command"] = json!(command);
    v["ranked_by"] = json!(match ranking(&survey.rows) {
        Ranking::Rmse => "rmse",
        Ranking::Ssim => "ssim",
    });
    v["notes"] = json!([
        "the survey fits the luminance (one channel) of colour input; sizes are stored floats per channel",
        "eval_ns and fit_ms are measurements of this run on this machine; every other field is deterministic",
    ]);
    v
}

/// `survey.md`: the budget table and every row.
pub fn survey_markdown(survey: &Survey, command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Survey of `{}` on the {}\n",
        survey.input, survey.domain
    );
    let _ = writeln!(
        s,
        "{} samples of the luminance, solid-angle weighted; {} sweep; EM seed {}. Made by `{command}`.\n",
        survey.samples,
        if survey.quick { "quick" } else { "full" },
        survey.seed
    );
    let _ = writeln!(
        s,
        "Sizes are stored floats per channel. RMSE is solid-angle weighted over the domain; SSIM compares the \
         tone-mapped luminance images; evaluation time is ns per direction on one thread (a measurement). \
         ★ marks the best representation for its size: none with at most as many floats leaves a lower RMSE.\n"
    );
    let rank = ranking(&survey.rows);
    if rank == Ranking::Ssim {
        let _ = writeln!(
            s,
            "**RMSE cannot rank the representations of this scene**: every one leaves a relative RMSE above \
             {RMSE_CANNOT_RANK} (nearly all of the squared error; a small, very bright source such as a sun \
             dominates it). The budget table ranks them by SSIM instead (highest first).\n"
        );
        let _ = writeln!(s, "## Highest SSIM within a size budget\n");
    } else {
        let _ = writeln!(s, "## Smallest error within a size budget\n");
    }
    let _ = writeln!(s, "| floats ≤ | best | floats | RMSE | rel. RMSE | SSIM |");
    let _ = writeln!(s, "|---:|---|---:|---:|---:|---:|");
    for budget in BUDGETS {
        if let Some(r) = best_within_by(&survey.rows, budget, rank) {
            let _ = writeln!(
                s,
                "| {budget} | {} {} {} | {} | {} | {} | {} |",
                r.representation,
                r.size_name,
                r.size,
                r.floats,
                opt(r.rmse),
                opt(r.relative_rmse),
                opt(r.ssim)
            );
        }
    }
    let _ = writeln!(s, "\n## Every representation and size\n");
    let _ = writeln!(
        s,
        "| | representation | size | floats | RMSE | rel. RMSE | SSIM | eval ns/dir | fit ms | status |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|---:|---:|---|");
    for r in &survey.rows {
        let status = match r.status {
            Status::Ok => "ok".to_string(),
            Status::Warning => format!("warning: {}", r.warnings.join("; ")),
            Status::Failed => format!("failed: {}", r.failure.as_deref().unwrap_or("")),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} {} | {} | {} | {} | {} | {} | {} | {} |",
            if r.pareto { "★" } else { "" },
            r.representation,
            r.size_name,
            r.size,
            r.floats,
            opt(r.rmse),
            opt(r.relative_rmse),
            opt(r.ssim),
            opt(r.eval_ns),
            opt(r.fit_ms),
            status.replace('|', "/")
        );
    }
    s
}

/// `summary.json`: per input, the best representation within each budget.
pub fn summary_json(surveys: &[Survey]) -> Value {
    json!({
        "format": "sfr-survey-summary", "version": 1,
        "inputs": surveys.iter().map(|s| json!({
            "input": s.input, "domain": s.domain, "rows": s.rows.len(),
            "failed": s.rows.iter().filter(|r| r.status == Status::Failed).count(),
            "ranked_by": match ranking(&s.rows) { Ranking::Rmse => "rmse", Ranking::Ssim => "ssim" },
            "best_within": BUDGETS.iter().filter_map(|&b| best_within_by(&s.rows, b, ranking(&s.rows)).map(|r| json!({
                "budget": b, "representation": r.representation, "size": r.size, "floats": r.floats,
                "rmse": r.rmse, "ssim": r.ssim,
            }))).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

/// `summary.md`: one column per input, one row per budget.
pub fn summary_markdown(surveys: &[Survey], command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Survey summary\n\nMade by `{command}`. Each cell: the representation with the lowest RMSE within the budget (stored floats per channel), and that RMSE; on a scene where every row leaves relative RMSE above 0.9, the one with the highest SSIM.\n"
    );
    let _ = write!(s, "| floats ≤ |");
    for survey in surveys {
        let _ = write!(s, " {} ({}) |", survey.input, survey.domain);
    }
    let _ = write!(s, "\n|---:|");
    for _ in surveys {
        let _ = write!(s, "---|");
    }
    s.push('\n');
    for budget in BUDGETS {
        let _ = write!(s, "| {budget} |");
        for survey in surveys {
            let rank = ranking(&survey.rows);
            match best_within_by(&survey.rows, budget, rank) {
                Some(r) if rank == Ranking::Ssim => {
                    let _ = write!(
                        s,
                        " {} {} (SSIM {}) |",
                        r.representation,
                        r.size,
                        opt(r.ssim)
                    );
                }
                Some(r) => {
                    let _ = write!(s, " {} {} ({}) |", r.representation, r.size, opt(r.rmse));
                }
                None => s.push_str(" – |"),
            }
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::{Ranking, ranking, sig};
    use crate::sweep::{Row, Status};

    fn row(rel: f64, ssim: Option<f64>) -> Row {
        Row {
            input: "x".into(),
            domain: "sphere",
            representation: "sh",
            kind: "basis",
            size_name: "degree",
            size: 1,
            floats: 4,
            status: Status::Ok,
            failure: None,
            warnings: vec![],
            rmse: Some(rel),
            relative_rmse: Some(rel),
            max_error: None,
            ssim,
            eval_ns: None,
            fit_ms: None,
            pareto: false,
            parameters: serde_json::Value::Null,
            details: serde_json::Value::Null,
        }
    }

    #[test]
    fn ssim_ranks_only_when_every_row_is_hopeless() {
        assert_eq!(
            ranking(&[row(0.95, Some(0.5)), row(0.99, Some(0.4))]),
            Ranking::Ssim
        );
        assert_eq!(
            ranking(&[row(0.95, Some(0.5)), row(0.5, Some(0.4))]),
            Ranking::Rmse
        );
        // samples scenes have no SSIM
        assert_eq!(ranking(&[row(0.95, None)]), Ranking::Rmse);
        assert_eq!(ranking(&[]), Ranking::Rmse);
    }

    #[test]
    fn three_significant_digits() {
        assert_eq!(sig(0.012345), "0.0123");
        assert_eq!(sig(1.2345), "1.23");
        assert_eq!(sig(123.45), "123");
        assert_eq!(sig(1.5e-5), "1.50e-5");
        assert_eq!(sig(0.0), "0.00");
    }
}
