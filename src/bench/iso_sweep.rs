//! The iso-sweep benchmark (`isocast bench --iso-sweep N`): what a new iso value costs.
//! Per dataset, N iso values across its data range in a seeded random order; for each,
//! the first frame (GPU time of its dispatch, and wall time from the iso value being set
//! to the frame being read back) against the steady frame of the same view (median of a
//! few frames once the pending distance build is finished). Records, table and plot.

use std::path::Path;
use std::time::Instant;

use plotters::prelude::*;

use super::{cameras, datasets, median, provenance};
use crate::error::{Error, Result};
use crate::render::{Method, RenderSettings, Renderer};
use crate::vk::Context;

/// What to sweep.
#[derive(Clone, Debug)]
pub struct IsoSweepConfig {
    /// Dataset names: the paper's or built-ins.
    pub datasets: Vec<String>,
    /// Iso values per dataset.
    pub count: u32,
    /// Seed of the order they are visited in.
    pub seed: u64,
    /// Intersection method.
    pub method: Method,
    /// Its bisections.
    pub bisections: u32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Timed steady frames per iso value (after one untimed).
    pub steady_frames: u32,
    /// Directory holding the paper's raw files.
    pub data_dir: std::path::PathBuf,
}

/// One iso value's first and steady frame.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct IsoRecord {
    /// Dataset measured (the substitute's name, when one stood in).
    pub dataset: String,
    /// Position in the visiting order.
    pub order: u32,
    /// Iso value (data units).
    pub iso: f32,
    /// Intersection method.
    pub method: Method,
    /// Its bisections.
    pub bisections: u32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// GPU time of the first frame's ray-cast dispatch, ms.
    pub first_gpu_ms: f64,
    /// Host time from `render` being called with the new iso value to the frame read
    /// back, ms.
    pub first_wall_ms: f64,
    /// Median GPU time of the steady frames, ms.
    pub steady_gpu_ms: f64,
    /// Median host time of the steady frames, ms.
    pub steady_wall_ms: f64,
    /// GPU time of the whole per-cell distance build for the iso value, ms.
    pub build_ms: Option<f64>,
    /// Frames the deferred build took to complete at the budget's share (after the first).
    pub build_frames: u32,
    /// Name of the device measured on.
    pub device: String,
    /// Its driver name and info.
    pub driver: String,
    /// `git rev-parse HEAD` of the checkout measured.
    pub commit: String,
    /// Whether it had uncommitted changes (`None`: unknown).
    pub dirty: Option<bool>,
}

/// The iso values of the sweep for data in `[lo, hi]`: `count` midpoints of equal bins,
/// in an order shuffled by `seed` (xorshift Fisher–Yates, the same on every host).
pub fn iso_values(lo: f64, hi: f64, count: u32, seed: u64) -> Vec<f32> {
    let mut isos: Vec<f32> = (0..count)
        .map(|i| (lo + (hi - lo) * (f64::from(i) + 0.5) / f64::from(count)) as f32)
        .collect();
    let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    for i in (1..isos.len()).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        isos.swap(i, (state % (i as u64 + 1)) as usize);
    }
    isos
}

/// Most frames the sweep renders to finish one deferred build.
const MAX_BUILD_FRAMES: u32 = 1000;

/// Runs the sweep; `progress(done, total, label)` after each iso value.
pub fn run(
    ctx: &Context,
    config: &IsoSweepConfig,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<Vec<IsoRecord>> {
    let info = ctx.info().clone();
    let checkout = provenance::current();
    let mut renderer = Renderer::new(ctx)?;
    let total = config.datasets.len() * config.count as usize;
    let mut records = Vec::new();
    for name in &config.datasets {
        let dataset = datasets::find(name)?;
        let loaded = datasets::load(&dataset, &config.data_dir)?;
        renderer.set_volume(&loaded.volume)?;
        let camera = cameras(loaded.volume.extent(), loaded.up_axis, 1)[0];
        let (lo, hi) = loaded.volume.value_range();
        let at = |iso: f32| RenderSettings {
            width: config.width,
            height: config.height,
            iso,
            method: config.method,
            bisections: config.bisections,
            skipping: true,
            ..RenderSettings::default()
        };
        // Warm-up, at an iso value the sweep does not visit: both kernel variants
        // (without and with the per-cell map) and the distance kernels are built.
        let warm = (lo + (hi - lo) * 0.25 / f64::from(config.count)) as f32;
        renderer.render(&camera, &at(warm))?;
        renderer.render(&camera, &at(warm))?;
        renderer.finish_distance_builds()?;
        renderer.render(&camera, &at(warm))?;
        let isos = iso_values(lo, hi, config.count, config.seed);
        for (order, &iso) in isos.iter().enumerate() {
            let settings = at(iso);
            let started = Instant::now();
            let first = renderer.render(&camera, &settings)?;
            let first_wall = started.elapsed();
            // The deferred build to its end, frame by frame, then the steady frames.
            let mut build_frames = 0;
            let mut before = renderer.distance_build_time();
            loop {
                renderer.render(&camera, &settings)?;
                let now = renderer.distance_build_time();
                if now == before || build_frames == MAX_BUILD_FRAMES {
                    break;
                }
                build_frames += 1;
                before = now;
            }
            renderer.finish_distance_builds()?;
            let (mut gpu, mut wall) = (Vec::new(), Vec::new());
            for _ in 0..config.steady_frames.max(1) {
                let started = Instant::now();
                let frame = renderer.render(&camera, &settings)?;
                wall.push(started.elapsed().as_secs_f64() * 1e3);
                gpu.push(frame.gpu_time.map_or(f64::NAN, |d| d.as_secs_f64() * 1e3));
            }
            records.push(IsoRecord {
                dataset: loaded.measured.clone(),
                order: order as u32,
                iso,
                method: config.method,
                bisections: config.bisections,
                width: config.width,
                height: config.height,
                first_gpu_ms: first.gpu_time.map_or(f64::NAN, |d| d.as_secs_f64() * 1e3),
                first_wall_ms: first_wall.as_secs_f64() * 1e3,
                steady_gpu_ms: median(&mut gpu),
                steady_wall_ms: median(&mut wall),
                build_ms: renderer
                    .distance_build_time()
                    .map(|d| d.as_secs_f64() * 1e3),
                build_frames,
                device: info.name.clone(),
                driver: info.driver.clone(),
                commit: checkout.commit.clone(),
                dirty: checkout.dirty,
            });
            progress(
                records.len(),
                total,
                &format!("{} iso {iso:.3}", loaded.measured),
            );
        }
    }
    Ok(records)
}

/// Per dataset, the medians over iso values of first/steady (GPU and wall) and the
/// largest first/steady ratio.
pub fn summary(records: &[IsoRecord]) -> Vec<(String, [f64; 4], f64)> {
    let mut names: Vec<String> = Vec::new();
    for r in records {
        if !names.contains(&r.dataset) {
            names.push(r.dataset.clone());
        }
    }
    names
        .into_iter()
        .map(|name| {
            let of: Vec<&IsoRecord> = records.iter().filter(|r| r.dataset == name).collect();
            let column = |f: &dyn Fn(&IsoRecord) -> f64| {
                median(&mut of.iter().map(|r| f(r)).collect::<Vec<_>>())
            };
            let medians = [
                column(&|r| r.first_gpu_ms),
                column(&|r| r.steady_gpu_ms),
                column(&|r| r.first_gpu_ms / r.steady_gpu_ms),
                column(&|r| r.first_wall_ms / r.steady_wall_ms),
            ];
            let worst = of
                .iter()
                .map(|r| r.first_gpu_ms / r.steady_gpu_ms)
                .fold(0.0, f64::max);
            (name, medians, worst)
        })
        .collect()
}

/// The text report: one row per iso value, then the per-dataset medians.
pub fn table(records: &[IsoRecord]) -> String {
    let mut out = String::new();
    if let Some(r) = records.first() {
        out += &format!(
            "first frame at a new iso value vs steady frame, {}x{}, {} N={}, on {} ({})\n",
            r.width,
            r.height,
            r.method.name(),
            r.bisections,
            r.device,
            r.driver
        );
    }
    out += &format!(
        "{:<10} {:>5} {:>9} {:>10} {:>10} {:>7} {:>11} {:>11} {:>7} {:>10} {:>6}\n",
        "dataset",
        "order",
        "iso",
        "first gpu",
        "steady gpu",
        "ratio",
        "first wall",
        "steady wall",
        "ratio",
        "build ms",
        "frames"
    );
    for r in records {
        out += &format!(
            "{:<10} {:>5} {:>9.3} {:>10.1} {:>10.1} {:>7.2} {:>11.1} {:>11.1} {:>7.2} {:>10.1} {:>6}\n",
            r.dataset,
            r.order,
            r.iso,
            r.first_gpu_ms,
            r.steady_gpu_ms,
            r.first_gpu_ms / r.steady_gpu_ms,
            r.first_wall_ms,
            r.steady_wall_ms,
            r.first_wall_ms / r.steady_wall_ms,
            r.build_ms.unwrap_or(f64::NAN),
            r.build_frames
        );
    }
    out +=
        "medians over iso values: first / steady GPU ms, GPU ratio, wall ratio; worst GPU ratio\n";
    for (name, [first, steady, ratio, wall], worst) in summary(records) {
        out += &format!(
            "{name:<10} {first:>10.1} {steady:>10.1} {ratio:>7.2} {wall:>7.2} {worst:>7.2}\n"
        );
    }
    out
}

/// The records as CSV, one row per iso value.
pub fn csv(records: &[IsoRecord]) -> String {
    let mut out = String::from("dataset,order,iso,method,bisections,width,height,first_gpu_ms,first_wall_ms,steady_gpu_ms,steady_wall_ms,build_ms,build_frames,device,commit\n");
    for r in records {
        out += &format!(
            "{},{},{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{},{},\"{}\",{}\n",
            r.dataset,
            r.order,
            r.iso,
            r.method.name(),
            r.bisections,
            r.width,
            r.height,
            r.first_gpu_ms,
            r.first_wall_ms,
            r.steady_gpu_ms,
            r.steady_wall_ms,
            r.build_ms.map_or(String::new(), |b| format!("{b:.3}")),
            r.build_frames,
            r.device,
            r.commit
        );
    }
    out
}

/// First and steady GPU time against iso value, one panel per dataset.
pub fn plot(records: &[IsoRecord], path: &Path) -> Result<()> {
    super::plot::ensure_font()?;
    let summary = summary(records);
    let panels = summary.len().max(1);
    let root = BitMapBackend::new(path, (480 * panels as u32, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(super::plot::plot_error)?;
    let device = records.first().map_or("", |r| r.device.as_str());
    let areas = root.split_evenly((1, panels));
    for ((name, _, _), area) in summary.iter().zip(&areas) {
        let of: Vec<&IsoRecord> = records.iter().filter(|r| &r.dataset == name).collect();
        let (lo, hi) = of.iter().fold((f32::MAX, f32::MIN), |(a, b), r| {
            (a.min(r.iso), b.max(r.iso))
        });
        let top = of
            .iter()
            .map(|r| r.first_gpu_ms.max(r.steady_gpu_ms))
            .fold(1.0, f64::max);
        let pad = f64::from((hi - lo).max(1e-3)) * 0.05;
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{name}: GPU ms per frame"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d((f64::from(lo) - pad)..(f64::from(hi) + pad), 0.0..top * 1.1)
            .map_err(super::plot::plot_error)?;
        chart
            .configure_mesh()
            .x_desc(format!("iso value ({device})"))
            .y_desc("GPU ms")
            .draw()
            .map_err(super::plot::plot_error)?;
        let mut sorted = of.clone();
        sorted.sort_by(|a, b| a.iso.total_cmp(&b.iso));
        for (label, colour, value) in [
            (
                "first frame",
                RGBColor(214, 39, 40),
                (|r: &IsoRecord| r.first_gpu_ms) as fn(&IsoRecord) -> f64,
            ),
            ("steady frame", RGBColor(31, 119, 180), |r: &IsoRecord| {
                r.steady_gpu_ms
            }),
        ] {
            let points: Vec<(f64, f64)> = sorted
                .iter()
                .map(|r| (f64::from(r.iso), value(r)))
                .collect();
            chart
                .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
                .map_err(super::plot::plot_error)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(super::plot::plot_error)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(super::plot::plot_error)?;
    }
    root.present().map_err(|e| Error::Io {
        context: format!("writing {}", path.display()),
        source: std::io::Error::other(e.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_values_cover_the_range_once_each_in_a_seeded_order() {
        let a = iso_values(0.0, 10.0, 10, 7);
        let mut sorted = a.clone();
        sorted.sort_by(f32::total_cmp);
        let expected: Vec<f32> = (0..10).map(|i| i as f32 + 0.5).collect();
        assert_eq!(sorted, expected);
        assert_eq!(a, iso_values(0.0, 10.0, 10, 7), "same seed, same order");
        assert_ne!(a, expected, "shuffled");
        assert_ne!(
            a,
            iso_values(0.0, 10.0, 10, 8),
            "another seed, another order"
        );
    }
}
