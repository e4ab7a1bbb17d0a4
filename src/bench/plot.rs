//! The paper's Figure 4 (frames per second against bisections) and the error-versus-time
//! tradeoff, drawn as PNG with plotters. Text needs a TrueType font: DejaVu Sans from
//! Debian's fonts-dejavu-core, or the file named by ISOCAST_FONT.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;

use super::Record;
use crate::error::{Error, Result};
use crate::render::Method;

const FONT_PATHS: [&str; 2] = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/dejavu/DejaVuSans.ttf"];

fn plot_error(e: impl std::fmt::Display) -> Error {
    Error::Io { context: "drawing a plot".into(), source: std::io::Error::other(e.to_string()) }
}

/// Registers a font for plotters once per process.
fn ensure_font() -> Result<()> {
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

fn marker_style(dataset_index: usize) -> usize {
    dataset_index % 3
}

/// Figure 4: bisections on x (log), frames per second on y, a line per method and dataset.
pub fn figure4(records: &[Record], path: &Path, title: &str) -> Result<()> {
    ensure_font()?;
    let mut series: Vec<(String, usize, usize, Vec<(f64, f64)>)> = Vec::new();
    let max_n = records.iter().map(|r| r.bisections).max().unwrap_or(1).max(1) as f64;
    let mut datasets: Vec<String> = Vec::new();
    for r in records {
        if !datasets.contains(&r.dataset) {
            datasets.push(r.dataset.clone());
        }
    }
    for (di, dataset) in datasets.iter().enumerate() {
        for (mi, method) in Method::ALL.iter().enumerate() {
            let mut points: Vec<(f64, f64)> = records
                .iter()
                .filter(|r| &r.dataset == dataset && r.method == *method && r.gpu_ms_median > 0.0)
                .map(|r| (f64::from(r.bisections.max(1)), 1000.0 / r.gpu_ms_median))
                .collect();
            if points.is_empty() {
                continue;
            }
            if !method.uses_bisections() {
                // The midpoint does not bisect: draw it flat across the range.
                let fps = points[0].1;
                points = vec![(1.0, fps), (max_n, fps)];
            }
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            series.push((format!("{} {}", dataset, method.name()), mi, di, points));
        }
    }
    let max_fps = series.iter().flat_map(|s| s.3.iter().map(|p| p.1)).fold(1e-3, f64::max) * 1.15;
    let root = BitMapBackend::new(path, (1100, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d((1.0..max_n * 1.1).log_scale(), 0.0..max_fps)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("bisections (log scale)")
        .y_desc("frames per second (GPU time)")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(plot_error)?;
    for (label, mi, di, points) in &series {
        let colour = series_colour(*mi);
        let style = ShapeStyle { color: colour.to_rgba(), filled: true, stroke_width: 2 };
        let drawn = chart.draw_series(LineSeries::new(points.clone(), style)).map_err(plot_error)?;
        drawn.label(label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        match marker_style(*di) {
            0 => chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, style))).map(|_| ()),
            1 => chart.draw_series(points.iter().map(|&p| TriangleMarker::new(p, 5, style))).map(|_| ()),
            _ => chart.draw_series(points.iter().map(|&p| Cross::new(p, 4, style))).map(|_| ()),
        }
        .map_err(plot_error)?;
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_error)?;
    root.present().map_err(plot_error)
}

/// Mean depth error (log) against GPU ms per frame: one point per method/bisection count.
pub fn error_vs_time(records: &[Record], path: &Path, title: &str) -> Result<()> {
    ensure_font()?;
    let points: Vec<&Record> = records.iter().filter(|r| r.mean_depth_error.is_some_and(|e| e > 0.0) && r.gpu_ms_median > 0.0).collect();
    if points.is_empty() {
        return Err(plot_error("no records carry accuracy (run the sweep with accuracy on)"));
    }
    let max_ms = points.iter().map(|r| r.gpu_ms_median).fold(0.0, f64::max) * 1.1;
    let min_ms = points.iter().map(|r| r.gpu_ms_median).fold(f64::INFINITY, f64::min) * 0.9;
    let errs = points.iter().filter_map(|r| r.mean_depth_error);
    let (lo, hi) = errs.fold((f64::INFINITY, 0.0f64), |(lo, hi), e| (lo.min(e), hi.max(e)));
    let root = BitMapBackend::new(path, (1100, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((min_ms.max(1e-3)..max_ms).log_scale(), (lo * 0.5..hi * 2.0).log_scale())
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("GPU ms per frame (log)")
        .y_desc("mean |t - t_exact| (voxels, log)")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(plot_error)?;
    let mut datasets: Vec<String> = Vec::new();
    for r in &points {
        if !datasets.contains(&r.dataset) {
            datasets.push(r.dataset.clone());
        }
    }
    for (di, dataset) in datasets.iter().enumerate() {
        for (mi, method) in Method::ALL.iter().enumerate() {
            let mut line: Vec<(f64, f64)> = points
                .iter()
                .filter(|r| &r.dataset == dataset && r.method == *method)
                .map(|r| (r.gpu_ms_median, r.mean_depth_error.unwrap_or(f64::NAN)))
                .collect();
            if line.is_empty() {
                continue;
            }
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            let style = ShapeStyle { color: series_colour(mi).to_rgba(), filled: true, stroke_width: 2 };
            let drawn = chart.draw_series(LineSeries::new(line.clone(), style)).map_err(plot_error)?;
            drawn.label(format!("{} {}", dataset, method.name())).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            match marker_style(di) {
                0 => chart.draw_series(line.iter().map(|&p| Circle::new(p, 4, style))).map(|_| ()),
                1 => chart.draw_series(line.iter().map(|&p| TriangleMarker::new(p, 5, style))).map(|_| ()),
                _ => chart.draw_series(line.iter().map(|&p| Cross::new(p, 4, style))).map(|_| ()),
            }
            .map_err(plot_error)?;
        }
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_error)?;
    root.present().map_err(plot_error)
}
