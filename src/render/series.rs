//! Playing a time series on one renderer: one step on the GPU at a time, and the next one
//! read, decoded, encoded and its min/max levels computed on a worker thread while the
//! current one renders, so that a step change is a copy into device memory, not a file
//! read, an encode and the ranges kernels followed by the frame.

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::{invalid, Error, Result};
use crate::render::gpu_volume::host_ranges::PreparedSamples;
use crate::render::gpu_volume::{VolumeOptions, VolumeStats};
use crate::render::renderer::Renderer;
use crate::render::world::VolumeFrame;
use crate::volume::{GpuEncoding, TimeSeries, Volume, VoxelData};

/// What making a step current cost.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StepChange {
    /// The step now current.
    pub step: usize,
    /// Whether its samples were read ahead by the worker (the step after the previous one).
    pub prefetched: bool,
    /// Host time this call waited for the step's samples to be read and decoded: the whole
    /// read without read-ahead, what was left of it with.
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::render::serialize_ms_plain")
    )]
    pub wait_for_samples: Duration,
    /// The upload and the structures built from it (its `upload_wall_time`: the upload,
    /// min/max levels and allocations).
    pub upload: VolumeStats,
    /// Host time of the whole call.
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::render::serialize_ms_plain")
    )]
    pub wall_time: Duration,
}

/// A step being read on the worker thread.
struct ReadAhead {
    step: usize,
    worker: JoinHandle<Result<(Volume, Option<PreparedSamples>)>>,
}

/// A [`TimeSeries`] played on a [`Renderer`]: [`set_time`](Self::set_time) makes a step the
/// renderer's volume and starts reading the one after it (in the direction of the last
/// change, wrapping at the ends) on a worker thread, so playback overlaps reading,
/// decoding and encoding step t + 1, and computing its min/max levels, with rendering step
/// t. Every frame renders its step exactly: the step's levels are its own (the host's
/// words equal the ranges kernels' bit for bit), and its skipping structures are built as
/// for any new volume and iso value (no frame waits for the per-cell map).
///
/// Memory: the current step's samples on the GPU and, on the host, the step read ahead.
pub struct SeriesPlayer {
    series: Arc<TimeSeries>,
    options: VolumeOptions,
    current: Option<usize>,
    /// +1 playing forward, -1 backward (the direction of the last change).
    direction: isize,
    read_ahead: Option<ReadAhead>,
    overlap: bool,
}

impl Drop for SeriesPlayer {
    fn drop(&mut self) {
        // The worker reads a file only; its result is dropped with it.
        if let Some(ahead) = self.read_ahead.take() {
            let _ = ahead.worker.join();
        }
    }
}

impl SeriesPlayer {
    /// A player for `series` whose steps are uploaded with `options`; no step is current
    /// until [`set_time`](Self::set_time).
    pub fn new(series: TimeSeries, options: VolumeOptions) -> Self {
        Self {
            series: Arc::new(series),
            options,
            current: None,
            direction: 1,
            read_ahead: None,
            overlap: true,
        }
    }

    /// The series played.
    pub fn series(&self) -> &TimeSeries {
        &self.series
    }

    /// The step the renderer holds, once one was set.
    pub fn time(&self) -> Option<usize> {
        self.current
    }

    /// Whether the next step is read ahead on a worker thread (default true); off, each
    /// change reads its step first (for A/B measurements).
    pub fn set_overlap(&mut self, overlap: bool) {
        self.overlap = overlap;
        if !overlap {
            self.cancel_read_ahead();
        }
    }

    /// The step after `t` in the direction of play, wrapping.
    fn next_after(&self, t: usize) -> usize {
        let n = self.series.len() as isize;
        (t as isize + self.direction).rem_euclid(n) as usize
    }

    /// Makes step `t` the renderer's volume: its samples (read ahead when `t` is the step
    /// the worker was reading), uploaded with the player's options, its ranges and
    /// skipping structures built; then starts reading the next step. Cameras are in the
    /// series' world, the same for every step.
    pub fn set_time(&mut self, renderer: &mut Renderer, t: usize) -> Result<StepChange> {
        let started = Instant::now();
        if t >= self.series.len() {
            return Err(invalid(
                "time step",
                format!(
                    "step {t} is past the last of {} ({} steps)",
                    self.series.name(),
                    self.series.len()
                ),
            ));
        }
        if let Some(current) = self.current {
            if t != current {
                let n = self.series.len();
                // A step back (or a wrap from the first to the last) plays backward.
                let back = (current + n - t) % n;
                let forward = (t + n - current) % n;
                self.direction = if back < forward { -1 } else { 1 };
            }
        }
        let ahead = self.read_ahead.take();
        let prefetched = ahead.as_ref().is_some_and(|a| a.step == t);
        let waiting = Instant::now();
        let (volume, prepared) = match ahead {
            Some(ahead) if ahead.step == t => ahead
                .worker
                .join()
                .map_err(|_| invalid("time step", "the read-ahead worker panicked"))??,
            other => {
                if let Some(other) = other {
                    // A jump elsewhere: the step read ahead is not needed.
                    let _ = other.worker.join();
                }
                (read_step(&self.series, t)?, None)
            }
        };
        let wait_for_samples = waiting.elapsed();
        let upload = renderer.set_volume_prepared(&volume, &self.options, prepared)?;
        drop(volume);
        self.current = Some(t);
        if self.overlap && self.series.len() > 1 {
            let step = self.next_after(t);
            let series = Arc::clone(&self.series);
            // The levels are prepared on the host for a whole volume only (a part keeps
            // its own cells' ranges: the GPU builds those).
            let shape = match self.options.part {
                None => Some(renderer.range_shape(
                    series.dims(),
                    &GpuEncoding::of(series.voxel_type()),
                    &self.options,
                )?),
                Some(_) => None,
            };
            let worker = std::thread::Builder::new()
                .name(format!("isocast read-ahead {step}"))
                .spawn(move || {
                    let volume = read_step(&series, step)?;
                    let prepared = match shape {
                        Some(shape) => {
                            let mirrored = VolumeFrame::new(&volume)?.mirrored_x();
                            Some(PreparedSamples::new(&volume, shape, mirrored)?)
                        }
                        None => None,
                    };
                    Ok((volume, prepared))
                })
                .map_err(|e| Error::Io {
                    context: "starting the read-ahead thread".into(),
                    source: e,
                })?;
            self.read_ahead = Some(ReadAhead { step, worker });
        }
        Ok(StepChange {
            step: t,
            prefetched,
            wait_for_samples,
            upload,
            wall_time: started.elapsed(),
        })
    }

    fn cancel_read_ahead(&mut self) {
        if let Some(ahead) = self.read_ahead.take() {
            let _ = ahead.worker.join();
        }
    }
}

/// Step `t` with its samples in memory: a step left in its file is read whole here (on the
/// worker), not while uploading.
pub fn read_step(series: &TimeSeries, t: usize) -> Result<Volume> {
    let mut volume = series.step(t)?;
    if let VoxelData::File(samples) = &volume.data {
        volume.data = samples.read(0, samples.len())?;
    }
    Ok(volume)
}
