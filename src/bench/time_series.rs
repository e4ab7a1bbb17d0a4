//! The time-series benchmark (`isocast bench --time-series FILE`): what a step costs and
//! how fast a series plays. Per step, in order: making it current (the wait for its
//! samples, the upload and levels), its first frame (GPU and wall, the skipping structures
//! for the new samples included) and its steady frame (median once the per-cell map is
//! complete). Then playback: every step once, one frame each, as the viewer plays it, with
//! the read-ahead on and off in alternate passes, against the still frame rate of the same
//! view (steps set as volumes of their own, steady).

use std::time::{Duration, Instant};

use super::{median, provenance};
use crate::error::Result;
use crate::render::series::read_step;
use crate::render::{
    Camera, Method, RenderSettings, Renderer, SeriesPlayer, StepLevels, VolumeOptions,
};
use crate::vk::Context;
use crate::volume::TimeSeries;

/// What to measure.
#[derive(Clone, Debug)]
pub struct TimeSeriesConfig {
    /// Intersection method.
    pub method: Method,
    /// Its bisections.
    pub bisections: u32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Iso value (data units).
    pub iso: f32,
    /// Timed steady frames per step.
    pub steady_frames: u32,
    /// Playback passes per setting (read-ahead on, off), alternated.
    pub playback_passes: u32,
}

/// One step's costs.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct StepRecord {
    /// The levels the step was rendered with.
    pub levels: StepLevels,
    /// The step (from 0).
    pub step: usize,
    /// Its label (file name, or t=N).
    pub label: String,
    /// Whether its samples were read ahead.
    pub prefetched: bool,
    /// Host time `set_time` waited for the samples, ms.
    pub wait_ms: f64,
    /// Host time of the upload and its levels, ms (`None`: the samples replaced in place).
    pub upload_ms: Option<f64>,
    /// GPU time of the ranges kernels, ms (`None`: levels prepared on the host).
    pub minmax_gpu_ms: Option<f64>,
    /// Host time of the whole `set_time`, ms.
    pub set_time_ms: f64,
    /// GPU time of the step's per-cell distance map, built whole after its first frame, ms
    /// (`None`: kept from an earlier step, with union levels).
    pub distance_build_ms: Option<f64>,
    /// The first frame's ray-cast GPU time, ms.
    pub first_gpu_ms: f64,
    /// Host time from `render` being called to the first frame read back, ms.
    pub first_wall_ms: f64,
    /// Median GPU time of the steady frames, ms.
    pub steady_gpu_ms: f64,
    /// Median host time of the steady frames, ms.
    pub steady_wall_ms: f64,
}

/// One playback pass: every step once, a frame each.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct PlaybackRecord {
    /// The levels the steps were rendered with.
    pub levels: StepLevels,
    /// Whether the next step was read ahead while the current one rendered.
    pub read_ahead: bool,
    /// Steps played.
    pub steps: usize,
    /// Steps per second over the pass.
    pub steps_per_s: f64,
    /// Median host time per step (its `set_time` and its frame), ms.
    pub median_step_ms: f64,
    /// Median of the steps' `set_time`, ms.
    pub median_set_time_ms: f64,
    /// Median of the steps' frames' wall time, ms.
    pub median_frame_ms: f64,
}

/// The whole measurement, with the device and checkout beside it.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct TimeSeriesReport {
    /// The series' name.
    pub series: String,
    /// Samples per step.
    pub dims: [u32; 3],
    /// Steps.
    pub step_count: usize,
    /// Iso value.
    pub iso: f32,
    /// Intersection method.
    pub method: Method,
    /// Its bisections.
    pub bisections: u32,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Per step, in order.
    pub steps: Vec<StepRecord>,
    /// Playback passes, in the order run.
    pub playback: Vec<PlaybackRecord>,
    /// The still frame: the first, middle and last steps each set as a volume of its own
    /// (no player), their steady frames' median wall time, ms.
    pub still_frame_ms: f64,
    /// Name of the device measured on.
    pub device: String,
    /// Its driver name and info.
    pub driver: String,
    /// `git rev-parse HEAD` of the checkout measured.
    pub commit: String,
    /// Whether it had uncommitted changes (`None`: unknown).
    pub dirty: Option<bool>,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Runs the measurement on `series` seen by `camera`; `progress(label)` after each stage.
pub fn run(
    ctx: &Context,
    series: &TimeSeries,
    camera: &Camera,
    config: &TimeSeriesConfig,
    mut progress: impl FnMut(&str),
) -> Result<TimeSeriesReport> {
    let info = ctx.info().clone();
    let checkout = provenance::current();
    let mut renderer = Renderer::new(ctx)?;
    let settings = RenderSettings {
        width: config.width,
        height: config.height,
        iso: config.iso,
        method: config.method,
        bisections: config.bisections,
        skipping: true,
        ..RenderSettings::default()
    };
    let timed_frame = |renderer: &mut Renderer| -> Result<(f64, f64)> {
        let started = Instant::now();
        let frame = renderer.render(camera, &settings)?;
        Ok((frame.gpu_time.map_or(f64::NAN, ms), ms(started.elapsed())))
    };
    let mut steps = Vec::new();
    let mut playback = Vec::new();
    for levels in [StepLevels::Union, StepLevels::PerStep] {
        let mut player = SeriesPlayer::new(series.clone(), VolumeOptions::default());
        player.set_levels(levels);
        // Warm-up (and, with union levels, the bounds): the last step (the loop starts at 0).
        player.set_time(&mut renderer, series.len() - 1)?;
        timed_frame(&mut renderer)?;
        renderer.finish_distance_builds()?;
        timed_frame(&mut renderer)?;
        for t in 0..series.len() {
            let change = player.set_time(&mut renderer, t)?;
            let built_before = renderer.distance_build_time();
            let (first_gpu_ms, first_wall_ms) = timed_frame(&mut renderer)?;
            renderer.finish_distance_builds()?;
            let built = renderer.distance_build_time();
            let distance_build_ms = (change.upload.is_some() || built != built_before)
                .then(|| built.map(ms))
                .flatten();
            let (mut gpu, mut wall) = (Vec::new(), Vec::new());
            for _ in 0..config.steady_frames.max(1) {
                let (g, w) = timed_frame(&mut renderer)?;
                gpu.push(g);
                wall.push(w);
            }
            steps.push(StepRecord {
                levels,
                step: t,
                label: series.step_label(t),
                prefetched: change.prefetched,
                wait_ms: ms(change.wait_for_samples),
                upload_ms: change.upload.map(|u| ms(u.upload_wall_time)),
                minmax_gpu_ms: change.upload.and_then(|u| u.minmax_gpu_time.map(ms)),
                set_time_ms: ms(change.wall_time),
                distance_build_ms,
                first_gpu_ms,
                first_wall_ms,
                steady_gpu_ms: median(&mut gpu),
                steady_wall_ms: median(&mut wall),
            });
            progress(&format!("{levels:?} step {t}"));
        }
        for pass in 0..2 * config.playback_passes.max(1) {
            let read_ahead = pass % 2 == 0;
            let mut record = play(&mut renderer, &mut player, read_ahead, timed_frame)?;
            record.levels = levels;
            playback.push(record);
            progress(&format!("{levels:?} playback pass {pass}"));
        }
    }
    // The still frame rate of the same data: the first, middle and last steps each set as
    // a volume of its own (no player, no worker beside the frames), steady; the median.
    let mut still = Vec::new();
    let n = series.len();
    for t in [0, n / 2, n - 1] {
        renderer.set_volume(&read_step(series, t)?)?;
        timed_frame(&mut renderer)?;
        renderer.finish_distance_builds()?;
        for _ in 0..config.steady_frames.max(3) {
            still.push(timed_frame(&mut renderer)?.1);
        }
        progress(&format!("still frame of step {t}"));
    }
    let still_frame_ms = median(&mut still);
    Ok(TimeSeriesReport {
        series: series.name().to_string(),
        dims: series.dims(),
        step_count: series.len(),
        iso: config.iso,
        method: config.method,
        bisections: config.bisections,
        width: config.width,
        height: config.height,
        steps,
        playback,
        still_frame_ms,
        device: info.name.clone(),
        driver: info.driver.clone(),
        commit: checkout.commit.clone(),
        dirty: checkout.dirty,
    })
}

/// Plays every step once from step 0 (current before the pass starts, so the pass begins
/// as playback does: with step 1 read ahead when `read_ahead`), a frame each.
fn play(
    renderer: &mut Renderer,
    player: &mut SeriesPlayer,
    read_ahead: bool,
    timed_frame: impl Fn(&mut Renderer) -> Result<(f64, f64)>,
) -> Result<PlaybackRecord> {
    let n = player.series().len();
    player.set_overlap(read_ahead);
    player.set_time(renderer, 0)?;
    timed_frame(renderer)?;
    let (mut per_step, mut set_times, mut frames) = (Vec::new(), Vec::new(), Vec::new());
    let started = Instant::now();
    for i in 1..=n {
        let step_started = Instant::now();
        let change = player.set_time(renderer, i % n)?;
        let (_, frame_ms) = timed_frame(renderer)?;
        per_step.push(ms(step_started.elapsed()));
        set_times.push(ms(change.wall_time));
        frames.push(frame_ms);
    }
    let total = started.elapsed().as_secs_f64();
    player.set_overlap(true);
    Ok(PlaybackRecord {
        levels: player.levels(),
        read_ahead,
        steps: n,
        steps_per_s: n as f64 / total,
        median_step_ms: median(&mut per_step),
        median_set_time_ms: median(&mut set_times),
        median_frame_ms: median(&mut frames),
    })
}

/// The report as text: per step, then playback against the still frame rate.
pub fn table(report: &TimeSeriesReport) -> String {
    let mut out = format!(
        "time series {} ({} steps of {}x{}x{}), iso {}, {} N={}, {}x{}, on {} ({})\n",
        report.series,
        report.step_count,
        report.dims[0],
        report.dims[1],
        report.dims[2],
        report.iso,
        report.method.name(),
        report.bisections,
        report.width,
        report.height,
        report.device,
        report.driver
    );
    out.push_str("levels    step  ahead  wait ms  upload ms  set_time ms  map gpu ms  first gpu  first wall  steady gpu  steady wall\n");
    for s in &report.steps {
        out.push_str(&format!(
            "{:<8}  {:>4}  {:>5}  {:>7.1}  {:>9.1}  {:>11.1}  {:>10}  {:>9.1}  {:>10.1}  {:>10.1}  {:>11.1}\n",
            levels_name(s.levels),
            s.step,
            if s.prefetched { "yes" } else { "no" },
            s.wait_ms,
            s.upload_ms.unwrap_or(0.0),
            s.set_time_ms,
            s.distance_build_ms.map_or("kept".to_string(), |m| format!("{m:.1}")),
            s.first_gpu_ms,
            s.first_wall_ms,
            s.steady_gpu_ms,
            s.steady_wall_ms
        ));
    }
    let still_rate = 1e3 / report.still_frame_ms;
    out.push_str(&format!(
        "still frame (the first, middle and last steps as volumes of their own, steady): {:.1} ms wall ({still_rate:.2} frames/s)\n",
        report.still_frame_ms
    ));
    out.push_str("levels    playback   steps/s  of still rate  step ms  set_time ms  frame ms\n");
    for p in &report.playback {
        out.push_str(&format!(
            "{:<8}  {:<9}  {:>7.2}  {:>13.2}  {:>7.1}  {:>11.1}  {:>8.1}\n",
            levels_name(p.levels),
            if p.read_ahead { "ahead" } else { "no ahead" },
            p.steps_per_s,
            p.steps_per_s / still_rate,
            p.median_step_ms,
            p.median_set_time_ms,
            p.median_frame_ms
        ));
    }
    out
}

fn levels_name(levels: StepLevels) -> &'static str {
    match levels {
        StepLevels::Union => "union",
        StepLevels::PerStep => "per-step",
    }
}
