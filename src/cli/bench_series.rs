//! `isocast bench --time-series FILE`: the series opened as `--volume` would open it, the
//! measurement (bench/time_series.rs), its table and JSON.

use std::path::Path;

use anyhow::{bail, Context as _, Result};

use super::output::write_atomically;
use super::stdout::say;
use crate::bench::time_series::{self, TimeSeriesConfig, TimeSeriesReport};
use crate::render::series::read_step;
use crate::render::{Camera, Method};
use crate::vk::{Context, ContextOptions};
use crate::volume::{stats::summarize, RawOptions, TimeSeries};

/// The `isocast bench` flags a time series takes.
pub struct SeriesBench<'a> {
    pub path: &'a Path,
    pub from_json: Option<&'a Path>,
    pub json: Option<&'a Path>,
    pub method: Option<Method>,
    pub bisections: Option<u32>,
    pub size: Option<[u32; 2]>,
    pub iso: Option<f32>,
    pub repeats: Option<u32>,
    pub passes: u32,
}

/// Measures the series (or reports `--from-json`), prints the table and writes the JSON
/// asked for.
pub fn run(args: &SeriesBench) -> Result<()> {
    let path = args.path;
    let report: TimeSeriesReport = match args.from_json {
        Some(json) => {
            let text = std::fs::read_to_string(json)
                .with_context(|| format!("reading {}", json.display()))?;
            serde_json::from_str(&text)
                .with_context(|| format!("{} is not a time-series JSON", json.display()))?
        }
        None => measure(args, path)?,
    };
    say!("{}", time_series::table(&report))?;
    if let Some(json) = args.json {
        write_atomically(json, |p| {
            Ok(std::fs::write(p, serde_json::to_string_pretty(&report)?)?)
        })?;
    }
    Ok(())
}

fn measure(args: &SeriesBench, path: &Path) -> Result<TimeSeriesReport> {
    let series = TimeSeries::open(path, &RawOptions::default(), None)?;
    if series.len() < 2 {
        bail!(
            "{} holds one step: --time-series measures a series of several",
            path.display()
        );
    }
    let method = args.method.unwrap_or(Method::Neubauer);
    let bisections = args.bisections.unwrap_or(6);
    let [width, height] = args.size.unwrap_or([500, 500]);
    let first = read_step(&series, 0)?;
    let iso = match args.iso {
        Some(iso) => iso,
        None => summarize(&first, 16).suggested_iso as f32,
    };
    let camera = Camera::framing_volume(&first, Camera::framing([1.0; 3]).fov_y_deg);
    drop(first);
    let config = TimeSeriesConfig {
        method,
        bisections,
        width,
        height,
        iso,
        steady_frames: args.repeats.unwrap_or(5),
        playback_passes: args.passes.max(1),
    };
    let ctx = Context::new(&ContextOptions::from_env())?;
    eprintln!(
        "time series {} ({} steps) on {}",
        series.name(),
        series.len(),
        ctx.info().describe()
    );
    Ok(time_series::run(
        &ctx,
        &series,
        &camera,
        &config,
        |label| eprintln!("  {label}"),
    )?)
}
