//! The survey's pictures, each as PNG and SVG, drawn with plotters (no system libraries: the DejaVu Sans font
//! is embedded):
//!
//! - `error_vs_size`: RMSE (log) and SSIM against stored floats per channel (log), one line per representation,
//!   as in the seed's Figure 2;
//! - `error_vs_time`: RMSE (log) against evaluation time (log), one point per representation and size, with the
//!   Pareto front (the points no other point beats in both time and error);
//! - `contact_sheet.png`: the input and each representation's reconstruction at one size, tone-mapped alike.
//!
//! `chart_data.json` holds exactly the numbers plotted, so a test can compare them with `survey.json`.

use crate::SurveyError;
use crate::report::sig;
use crate::sweep::{Status, Survey};
use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::prelude::*;
use serde::Serialize;
use sfr_core::image::EnvImage;
use sfr_core::tonemap::ToneMap;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// One representation's line of the error-against-size chart: `(floats, rmse, ssim)` per size.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SizeSeries {
    /// Representation name.
    pub representation: String,
    /// `basis` or `mixture` (bases are drawn with circles, mixtures with triangles).
    pub kind: String,
    /// `[floats, rmse, ssim]` for each measured size, ascending (SSIM `null` without an image).
    pub points: Vec<(usize, f64, Option<f64>)>,
}

/// One point of the error-against-time chart.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct TimePoint {
    /// Representation name.
    pub representation: String,
    /// Degree or component count.
    pub size: u32,
    /// Evaluation time, ns per direction.
    pub eval_ns: f64,
    /// RMSE.
    pub rmse: f64,
}

/// Everything the charts plot.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ChartData {
    /// The scene and domain.
    pub title: String,
    /// Lines of the error-against-size chart.
    pub error_vs_size: Vec<SizeSeries>,
    /// Points of the error-against-time chart.
    pub error_vs_time: Vec<TimePoint>,
    /// The Pareto front of `error_vs_time`, by increasing time.
    pub pareto_front: Vec<TimePoint>,
}

/// The numbers the charts plot, from the survey's measured rows (failed rows and zero errors, which a log
/// axis cannot show, are left out).
pub fn chart_data(survey: &Survey) -> ChartData {
    let mut series: Vec<SizeSeries> = vec![];
    let mut time = vec![];
    for row in &survey.rows {
        let (Some(rmse), true) = (row.rmse, row.status != Status::Failed) else {
            continue;
        };
        if rmse <= 0.0 {
            continue;
        }
        match series
            .iter_mut()
            .find(|s| s.representation == row.representation)
        {
            Some(s) => s.points.push((row.floats, rmse, row.ssim)),
            None => series.push(SizeSeries {
                representation: row.representation.to_string(),
                kind: row.kind.to_string(),
                points: vec![(row.floats, rmse, row.ssim)],
            }),
        }
        if let Some(ns) = row.eval_ns {
            time.push(TimePoint {
                representation: row.representation.to_string(),
                size: row.size,
                eval_ns: ns,
                rmse,
            });
        }
    }
    let mut front: Vec<TimePoint> = time
        .iter()
        .filter(|p| {
            !time.iter().any(|q| {
                q.eval_ns <= p.eval_ns
                    && q.rmse <= p.rmse
                    && (q.eval_ns < p.eval_ns || q.rmse < p.rmse)
            })
        })
        .cloned()
        .collect();
    front.sort_by(|a, b| a.eval_ns.total_cmp(&b.eval_ns));
    ChartData {
        title: format!("{} ({})", survey.input, survey.domain),
        error_vs_size: series,
        error_vs_time: time,
        pareto_front: front,
    }
}

const FONT: &str = "sans-serif";

fn register_font() -> Result<(), SurveyError> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| SurveyError::Io("the embedded font does not load".into()));
    });
    result
}

/// 16 colours that stay apart on white (Tableau 10 and 6 darker ones), one per representation in order.
const PALETTE: [(u8, u8, u8); 16] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
    (0, 0, 128),
    (128, 0, 0),
    (0, 100, 0),
    (255, 0, 255),
    (90, 90, 0),
    (0, 128, 128),
];

fn colour(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

fn draw_err<E: std::fmt::Debug>(e: E) -> SurveyError {
    SurveyError::Io(format!("drawing a chart failed: {e:?}"))
}

/// Bounds of a log axis holding `values` (all positive), with a margin.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return 0.1..10.0;
    }
    let (lo, hi) = if hi / lo < 2.0 {
        (lo / 1.5, hi * 1.5)
    } else {
        (lo, hi)
    };
    lo / 1.3..hi * 1.3
}

/// Tick values of a log axis over `range`: powers of two for counts (`counts`), else 1-2-5 per decade — or
/// 1..9 per decade when that gives fewer than four ticks.
fn log_ticks(range: &std::ops::Range<f64>, counts: bool) -> Vec<f64> {
    let inside = |v: &f64| *v >= range.start && *v <= range.end;
    if counts {
        return (0..20)
            .map(|k| f64::from(1u32 << k))
            .filter(inside)
            .collect();
    }
    let (lo, hi) = (
        range.start.log10().floor() as i32,
        range.end.log10().ceil() as i32,
    );
    let decade = |steps: &[f64]| -> Vec<f64> {
        (lo..=hi)
            .flat_map(|e| steps.iter().map(move |m| m * 10f64.powi(e)))
            .filter(inside)
            .collect()
    };
    let coarse = decade(&[1.0, 2.0, 5.0]);
    if coarse.len() >= 4 {
        coarse
    } else {
        decade(&[1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    }
}

fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: &str,
    at: (i32, i32),
    c: RGBColor,
) -> Result<(), SurveyError> {
    if kind == "mixture" {
        area.draw(&TriangleMarker::new(at, 5, c.filled()))
    } else {
        area.draw(&Circle::new(at, 4, c.filled()))
    }
    .map_err(draw_err)
}

fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, String, RGBColor)],
) -> Result<(), SurveyError> {
    for (i, (name, kind, c)) in entries.iter().enumerate() {
        let y = 60 + 24 * i as i32;
        area.draw(&PathElement::new(vec![(8, y), (40, y)], c.stroke_width(2)))
            .map_err(draw_err)?;
        marker(area, kind, (24, y), *c)?;
        area.draw(&Text::new(name.clone(), (48, y - 8), (FONT, 15)))
            .map_err(draw_err)?;
    }
    Ok(())
}

fn plot_line<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    points: &[(f64, f64)],
    c: RGBColor,
    kind: &str,
) -> Result<(), SurveyError>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .draw_series(LineSeries::new(points.to_vec(), c.stroke_width(2)))
        .map_err(draw_err)?;
    if kind == "mixture" {
        chart
            .draw_series(
                points
                    .iter()
                    .map(|&p| TriangleMarker::new(p, 5, c.filled())),
            )
            .map_err(draw_err)?;
    } else {
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(draw_err)?;
    }
    Ok(())
}

fn error_vs_size<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    data: &ChartData,
) -> Result<(), SurveyError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let root = root
        .titled(&format!("{}: error against size", data.title), (FONT, 24))
        .map_err(draw_err)?;
    let (plots, legend_area) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 230);
    let panels = plots.split_evenly((1, 2));
    let points = || data.error_vs_size.iter().flat_map(|s| s.points.iter());
    let x = log_range(points().map(|p| p.0 as f64));
    let y = log_range(points().map(|p| p.1));
    let mut rmse = ChartBuilder::on(&panels[0])
        .caption("RMSE (lower is better)", (FONT, 18))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(
            x.clone().log_scale().with_key_points(log_ticks(&x, true)),
            y.clone().log_scale().with_key_points(log_ticks(&y, false)),
        )
        .map_err(draw_err)?;
    rmse.configure_mesh()
        .x_desc("stored floats per channel (log)")
        .y_desc("RMSE, solid-angle weighted (log)")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| sig(*v))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(draw_err)?;
    let ssim_points: Vec<f64> = points().filter_map(|p| p.2).collect();
    let ssim_lo = ssim_points.iter().copied().fold(1.0f64, f64::min);
    let ssim_lo = (ssim_lo - 0.05 * (1.0 - ssim_lo).max(0.02)).max(-1.0);
    let mut ssim = ChartBuilder::on(&panels[1])
        .caption(
            "SSIM of the tone-mapped luminance (higher is better)",
            (FONT, 18),
        )
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(60)
        .build_cartesian_2d(
            x.clone().log_scale().with_key_points(log_ticks(&x, true)),
            ssim_lo..1.0,
        )
        .map_err(draw_err)?;
    ssim.configure_mesh()
        .x_desc("stored floats per channel (log)")
        .y_desc("SSIM")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(draw_err)?;
    let mut entries = vec![];
    for (i, s) in data.error_vs_size.iter().enumerate() {
        let c = colour(i);
        let line: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0 as f64, p.1)).collect();
        let ssim_line: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter_map(|p| p.2.map(|v| (p.0 as f64, v)))
            .collect();
        plot_line(&mut rmse, &line, c, &s.kind)?;
        plot_line(&mut ssim, &ssim_line, c, &s.kind)?;
        entries.push((s.representation.clone(), s.kind.clone(), c));
    }
    legend(&legend_area, &entries)?;
    no_data_note(&legend_area, data)?;
    root.present().map_err(draw_err)
}

/// Says so when there is nothing to plot (every fit failed, or every error is exactly 0).
fn no_data_note<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    data: &ChartData,
) -> Result<(), SurveyError> {
    if data.error_vs_size.is_empty() {
        area.draw(&Text::new("no positive error to plot", (8, 40), (FONT, 15)))
            .map_err(draw_err)?;
    }
    Ok(())
}

fn error_vs_time<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    data: &ChartData,
) -> Result<(), SurveyError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let root = root
        .titled(
            &format!("{}: error against evaluation time", data.title),
            (FONT, 24),
        )
        .map_err(draw_err)?;
    let (plot, legend_area) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 230);
    let x = log_range(data.error_vs_time.iter().map(|p| p.eval_ns));
    let y = log_range(data.error_vs_time.iter().map(|p| p.rmse));
    let mut chart = ChartBuilder::on(&plot)
        .caption(
            "one point per representation and size; the line is the Pareto front",
            (FONT, 18),
        )
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(
            x.clone().log_scale().with_key_points(log_ticks(&x, false)),
            y.clone().log_scale().with_key_points(log_ticks(&y, false)),
        )
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("evaluation time, ns per direction, one thread (log)")
        .y_desc("RMSE, solid-angle weighted (log)")
        .x_label_formatter(&|v| sig(*v))
        .y_label_formatter(&|v| sig(*v))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(draw_err)?;
    // the front as a staircase: a point stays best until a faster-to-reach better one
    let mut stairs = vec![];
    for (i, p) in data.pareto_front.iter().enumerate() {
        if i > 0 {
            stairs.push((p.eval_ns, data.pareto_front[i - 1].rmse));
        }
        stairs.push((p.eval_ns, p.rmse));
    }
    chart
        .draw_series(LineSeries::new(stairs, BLACK.stroke_width(2)))
        .map_err(draw_err)?;
    let mut entries: Vec<(String, String, RGBColor)> = vec![];
    for s in &data.error_vs_size {
        let c = colour(entries.len());
        let pts: Vec<(f64, f64)> = data
            .error_vs_time
            .iter()
            .filter(|p| p.representation == s.representation)
            .map(|p| (p.eval_ns, p.rmse))
            .collect();
        if s.kind == "mixture" {
            chart
                .draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 6, c.filled())))
                .map_err(draw_err)?;
        } else {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 5, c.filled())))
                .map_err(draw_err)?;
        }
        entries.push((s.representation.clone(), s.kind.clone(), c));
    }
    legend(&legend_area, &entries)?;
    legend_area
        .draw(&PathElement::new(
            vec![
                (8, 60 + 24 * entries.len() as i32),
                (40, 60 + 24 * entries.len() as i32),
            ],
            BLACK.stroke_width(2),
        ))
        .map_err(draw_err)?;
    legend_area
        .draw(&Text::new(
            "Pareto front",
            (48, 52 + 24 * entries.len() as i32),
            (FONT, 15),
        ))
        .map_err(draw_err)?;
    no_data_note(&legend_area, data)?;
    root.present().map_err(draw_err)
}

/// Chart size in pixels.
pub const CHART_SIZE: (u32, u32) = (1400, 560);

fn write_png(path: &Path, size: (u32, u32), buffer: Vec<u8>) -> Result<(), SurveyError> {
    let img = image::RgbImage::from_raw(size.0, size.1, buffer)
        .ok_or_else(|| SurveyError::Io("chart buffer has the wrong size".into()))?;
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| SurveyError::Io(format!("cannot write {}: {e}", path.display())))
}

/// Draws one chart with `draw` into `DIR/STEM.png` and `DIR/STEM.svg`, pushing both paths onto `written`.
macro_rules! png_and_svg {
    ($draw:ident, $dir:expr, $stem:expr, $data:expr, $written:expr) => {{
        let (w, h) = CHART_SIZE;
        let mut buffer = vec![0u8; (w * h * 3) as usize];
        $draw(
            BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area(),
            $data,
        )?;
        let png_path = $dir.join(format!("{}.png", $stem));
        write_png(&png_path, (w, h), buffer)?;
        let mut text = String::new();
        $draw(
            SVGBackend::with_string(&mut text, (w, h)).into_drawing_area(),
            $data,
        )?;
        let svg_path = $dir.join(format!("{}.svg", $stem));
        std::fs::write(&svg_path, text)
            .map_err(|e| SurveyError::Io(format!("cannot write {}: {e}", svg_path.display())))?;
        $written.push(png_path);
        $written.push(svg_path);
    }};
}

/// Writes `error_vs_size.{png,svg}`, `error_vs_time.{png,svg}` and `chart_data.json` into `dir`; returns the
/// paths written.
pub fn write_charts(survey: &Survey, dir: &Path) -> Result<Vec<PathBuf>, SurveyError> {
    register_font()?;
    let data = chart_data(survey);
    let mut written = vec![];
    png_and_svg!(error_vs_size, dir, "error_vs_size", &data, written);
    png_and_svg!(error_vs_time, dir, "error_vs_time", &data, written);
    let json_path = dir.join("chart_data.json");
    let text = serde_json::to_string_pretty(&data).expect("chart data serializes");
    std::fs::write(&json_path, text)
        .map_err(|e| SurveyError::Io(format!("cannot write {}: {e}", json_path.display())))?;
    written.push(json_path);
    Ok(written)
}

/// The rows of `mask` holding a domain pixel (the hemisphere of an equirectangular map is its upper half).
fn row_range(width: usize, mask: &[bool]) -> std::ops::Range<usize> {
    let rows: Vec<usize> = mask
        .chunks(width)
        .enumerate()
        .filter(|(_, r)| r.iter().any(|m| *m))
        .map(|(i, _)| i)
        .collect();
    match (rows.first(), rows.last()) {
        (Some(&a), Some(&b)) => a..b + 1,
        _ => 0..0,
    }
}

/// Writes the contact sheet: the scene's luminance and each [`Survey::sheet`] entry, tone-mapped with the
/// scene's exposure (sRGB grey), labelled with the representation, its size, RMSE and SSIM. Needs an image scene.
pub fn write_contact_sheet(
    survey: &Survey,
    scene_image: &EnvImage,
    mask: &[bool],
    path: &Path,
) -> Result<(), SurveyError> {
    register_font()?;
    let tone = ToneMap::from_reference(scene_image.data(), 1, mask);
    let rows = row_range(scene_image.width(), mask);
    let (src_w, src_h) = (scene_image.width(), rows.len().max(1));
    let tile_w = 320usize;
    let tile_h = (tile_w * src_h).div_ceil(src_w).min(320);
    let label_h = 44usize;
    let cols = 4usize;
    let mut tiles: Vec<(String, String, &EnvImage)> = vec![(
        "input (luminance)".into(),
        survey.input.clone(),
        scene_image,
    )];
    for e in &survey.sheet {
        let r = &survey.rows[e.row];
        tiles.push((
            e.label.clone(),
            format!(
                "RMSE {}  SSIM {}",
                r.rmse.map_or("–".into(), sig),
                r.ssim.map_or("–".into(), sig)
            ),
            &e.image,
        ));
    }
    let grid_rows = tiles.len().div_ceil(cols);
    let header = 44usize;
    let (w, h) = (
        cols * tile_w + (cols + 1) * 8,
        header + grid_rows * (tile_h + label_h + 8),
    );
    let mut buffer = vec![255u8; w * h * 3];
    for (t, (_, _, img)) in tiles.iter().enumerate() {
        let (x0, y0) = (
            8 + (t % cols) * (tile_w + 8),
            header + (t / cols) * (tile_h + label_h + 8),
        );
        for ty in 0..tile_h {
            let sy = rows.start + (ty * src_h / tile_h).min(src_h - 1);
            for tx in 0..tile_w {
                let sx = (tx * src_w / tile_w).min(src_w - 1);
                let p = sy * src_w + sx;
                let g = if mask[p] {
                    tone.srgb8(img.data()[p])
                } else {
                    255
                };
                let q = ((y0 + ty) * w + x0 + tx) * 3;
                buffer[q..q + 3].fill(g);
            }
        }
    }
    {
        let root =
            BitMapBackend::with_buffer(&mut buffer, (w as u32, h as u32)).into_drawing_area();
        root.draw(&Text::new(
            format!(
                "{} ({}): reconstructions at the size closest to the contact-sheet target, tone-mapped alike",
                survey.input, survey.domain
            ),
            (8, 12),
            (FONT, 20),
        ))
        .map_err(draw_err)?;
        for (t, (label, metrics, _)) in tiles.iter().enumerate() {
            let (x0, y0) = (
                8 + (t % cols) * (tile_w + 8),
                header + (t / cols) * (tile_h + label_h + 8) + tile_h,
            );
            root.draw(&Text::new(
                label.clone(),
                (x0 as i32, y0 as i32 + 4),
                (FONT, 16),
            ))
            .map_err(draw_err)?;
            root.draw(&Text::new(
                metrics.clone(),
                (x0 as i32, y0 as i32 + 23),
                (FONT, 14),
            ))
            .map_err(draw_err)?;
        }
        root.present().map_err(draw_err)?;
    }
    write_png(path, (w as u32, h as u32), buffer)
}
