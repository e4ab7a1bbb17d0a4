//! `isocast bench --time-series FILE`: the series opened as `--volume` would open it, the
//! measurement (bench/time_series.rs), its table and JSON.

use std::path::Path;

use anyhow::{bail, Context as _, Result};

use super::bench::BenchArgs;
use super::output::write_atomically;
use super::stdout::say;
use crate::bench::time_series::{self, TimeSeriesConfig, TimeSeriesReport};
use crate::render::series::read_step;
use crate::render::{Camera, Method};
use crate::vk::{Context, ContextOptions};
use crate::volume::{stats::summarize, RawOptions, TimeSeries};

/// Measures the series at `path` (or reports `--from-json`), prints the table and writes
/// the JSON asked for.
pub fn run(args: &BenchArgs, path: &Path) -> Result<()> {
    let report: TimeSeriesReport = match &args.from_json {
        Some(json) => {
            let text = std::fs::read_to_string(json)
                .with_context(|| format!("reading {}", json.display()))?;
            serde_json::from_str(&text)
                .with_context(|| format!("{} is not a time-series JSON", json.display()))?
        }
        None => measure(args, path)?,
    };
    say!("{}", time_series::table(&report))?;
    if let Some(json) = &args.json {
        write_atomically(json, |p| {
            Ok(std::fs::write(p, serde_json::to_string_pretty(&report)?)?)
        })?;
    }
    Ok(())
}

fn measure(args: &BenchArgs, path: &Path) -> Result<TimeSeriesReport> {
    let series = TimeSeries::open(path, &RawOptions::default(), None)?;
    if series.len() < 2 {
        bail!(
            "{} holds one step: --time-series measures a series of several",
            path.display()
        );
    }
    let method = args
        .methods
        .as_ref()
        .and_then(|m| m.first().copied())
        .unwrap_or(Method::Neubauer);
    let bisections = args
        .bisections
        .as_ref()
        .and_then(|b| b.first().copied())
        .unwrap_or(6);
    let [width, height] = args.size.map_or([500, 500], |s| [s.0[0], s.0[1]]);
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
