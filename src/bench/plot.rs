//! The paper's Figure 4 (frames per second against bisections) and the error-versus-time
//! tradeoff, drawn as PNG with plotters. Text needs a TrueType font: DejaVu Sans from
//! Debian's fonts-dejavu-core, or the file named by ISOCAST_FONT.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;

use super::Record;
use crate::error::{Error, Result};
use crate::render::Method;

const FONT_PATHS: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

pub(crate) fn plot_error(e: impl std::fmt::Display) -> Error {
    Error::Io {
        context: "drawing a plot".into(),
        source: std::io::Error::other(e.to_string()),
    }
}

/// Registers a font for plotters once per process.
pub(crate) fn ensure_font() -> Result<()> {
    static FONT: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<String> = std::env::var("ISOCAST_FONT").into_iter().chain(FONT_PATHS.iter().map(|s| s.to_string())).collect();
        for path in &candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(format!("no TrueType font for plot labels (tried {}); apt-get install fonts-dejavu-core or set ISOCAST_FONT", candidates.join(", ")))
    })
    .clone()
    .map_err(plot_error)
}

fn series_colour(i: usize) -> RGBColor {
    const COLOURS: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    COLOURS[i % COLOURS.len()]
}

/// One line of a chart: its label, colour index (method), marker (dataset), points.
struct Series {
    label: String,
    colour: usize,
    marker: usize,
    points: Vec<(f64, f64)>,
}

fn datasets_of(records: &[&Record]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for r in records {
        if !names.contains(&r.dataset) {
            names.push(r.dataset.clone());
        }
    }
    names
}

/// Draws the series on one drawing area with log x (and optionally log y) axes.
fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
    log_y: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(plot_error("nothing to plot"));
    }
    let x_range = (x0 * 0.9).max(1e-6)..x1 * 1.1;
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(76);
    let style_of = |s: &Series| ShapeStyle {
        color: series_colour(s.colour).to_rgba(),
        filled: true,
        stroke_width: 2,
    };
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(x_desc)
                .y_desc(y_desc)
                .label_style(("sans-serif", 15))
                .draw()
                .map_err(plot_error)?;
            for s in series {
                let style = style_of(s);
                chart
                    .draw_series(LineSeries::new(s.points.clone(), style))
                    .map_err(plot_error)?
                    .label(s.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                match s.marker % 3 {
                    0 => chart
                        .draw_series(s.points.iter().map(|&p| Circle::new(p, 4, style)))
                        .map(|_| ()),
                    1 => chart
                        .draw_series(s.points.iter().map(|&p| TriangleMarker::new(p, 5, style)))
                        .map(|_| ()),
                    _ => chart
                        .draw_series(s.points.iter().map(|&p| Cross::new(p, 4, style)))
                        .map(|_| ()),
                }
                .map_err(plot_error)?;
            }
            chart
                .configure_series_labels()
                .border_style(BLACK)
                .background_style(WHITE.mix(0.85))
                .label_font(("sans-serif", 13))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(plot_error)?;
        }};
    }
    if log_y {
        draw!(builder
            .build_cartesian_2d(
                x_range.log_scale(),
                ((y0 * 0.5).max(1e-12)..y1 * 2.0).log_scale()
            )
            .map_err(plot_error)?);
    } else {
        draw!(builder
            .build_cartesian_2d(x_range.log_scale(), 0.0..y1 * 1.15)
            .map_err(plot_error)?);
    }
    Ok(())
}

/// Figure 4: bisections on x (log), frames per second (from GPU time) on y, a line per
/// method and dataset; one panel per skipping setting in the records.
pub fn figure4(records: &[Record], path: &Path, title: &str) -> Result<()> {
    ensure_font()?;
    let settings: Vec<bool> = [false, true]
        .into_iter()
        .filter(|s| records.iter().any(|r| r.skipping == *s))
        .collect();
    let root =
        BitMapBackend::new(path, (900 * settings.len().max(1) as u32, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let (top, body) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 24)).map_err(plot_error)?;
    let panels = body.split_evenly((1, settings.len().max(1)));
    let max_n = records
        .iter()
        .map(|r| r.bisections)
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    for (panel, skipping) in panels.iter().zip(settings) {
        let subset: Vec<&Record> = records.iter().filter(|r| r.skipping == skipping).collect();
        let mut series = Vec::new();
        for (di, dataset) in datasets_of(&subset).iter().enumerate() {
            for (mi, method) in Method::ALL.iter().enumerate() {
                let mut points: Vec<(f64, f64)> = subset
                    .iter()
                    .filter(|r| {
                        &r.dataset == dataset && r.method == *method && r.gpu_ms_median > 0.0
                    })
                    .map(|r| (f64::from(r.bisections.max(1)), 1000.0 / r.gpu_ms_median))
                    .collect();
                if points.is_empty() {
                    continue;
                }
                if !method.uses_bisections() {
                    // The midpoint does not bisect: a flat line across the range.
                    points = vec![(1.0, points[0].1), (max_n, points[0].1)];
                }
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                series.push(Series {
                    label: format!("{dataset} {}", method.name()),
                    colour: mi,
                    marker: di,
                    points,
                });
            }
        }
        let name = if skipping {
            "empty-space skipping on"
        } else {
            "skipping off (the paper's algorithm)"
        };
        draw_chart(
            panel,
            name,
            "bisections (log scale)",
            "frames per second",
            &series,
            false,
        )?;
    }
    root.present().map_err(plot_error)
}

/// Mean depth error (log) against GPU ms per frame (log): one line per method and
/// dataset through its bisection counts, from the skipping-on records when present.
pub fn error_vs_time(records: &[Record], path: &Path, title: &str) -> Result<()> {
    ensure_font()?;
    let skipping = records.iter().any(|r| r.skipping);
    let subset: Vec<&Record> = records
        .iter()
        .filter(|r| {
            r.skipping == skipping
                && r.mean_depth_error.is_some_and(|e| e > 0.0)
                && r.gpu_ms_median > 0.0
        })
        .collect();
    if subset.is_empty() {
        return Err(plot_error(
            "no records carry accuracy (run the sweep with accuracy on)",
        ));
    }
    let mut series = Vec::new();
    for (di, dataset) in datasets_of(&subset).iter().enumerate() {
        for (mi, method) in Method::ALL.iter().enumerate() {
            let mut line: Vec<(u32, f64, f64)> = subset
                .iter()
                .filter(|r| &r.dataset == dataset && r.method == *method)
                .map(|r| {
                    (
                        r.bisections,
                        r.gpu_ms_median,
                        r.mean_depth_error.unwrap_or(f64::NAN),
                    )
                })
                .collect();
            if line.is_empty() {
                continue;
            }
            line.sort_by_key(|p| p.0);
            series.push(Series {
                label: format!("{dataset} {}", method.name()),
                colour: mi,
                marker: di,
                points: line.iter().map(|p| (p.1, p.2)).collect(),
            });
        }
    }
    let root = BitMapBackend::new(path, (1100, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let subtitle = format!(
        "{title} (points in bisection order; skipping {})",
        if skipping { "on" } else { "off" }
    );
    draw_chart(
        &root,
        &subtitle,
        "GPU ms per frame (log)",
        "mean |t - t_exact| in voxels (log)",
        &series,
        true,
    )?;
    root.present().map_err(plot_error)
}
