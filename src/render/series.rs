//! Playing a time series on one renderer: one step's samples on the GPU at a time, and the
//! next step read, decoded and encoded on a worker thread while the current one renders.
//!
//! Skipping stays exact for every step either way ([`StepLevels`]): with the series'
//! union levels (the default) the min/max levels bound every step at once, so a step
//! change writes the step's texels into a second image and every skipping structure built
//! so far stays valid; with per-step levels each change uploads the step as a new volume
//! (its levels prepared by the worker) and its skipping structures are rebuilt as for a
//! new iso value.

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::{invalid, Error, Result};
use crate::render::gpu_volume::host_ranges::{PreparedSamples, RangeShape, Texels};
use crate::render::gpu_volume::{VolumeOptions, VolumeStats};
use crate::render::renderer::Renderer;
use crate::render::world::VolumeFrame;
use crate::volume::{GpuEncoding, TimeSeries, Volume, VoxelData};

/// Which min/max levels (and so which skipping structures) a series' frames use; every
/// frame is exact for its step with either.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum StepLevels {
    /// Levels that bound every step (per cell, the least of the steps' minima and the
    /// greatest of their maxima), computed once from all the steps when the first step is
    /// set: a step change then only replaces the samples, and frames are as fast at a new
    /// step as at a still volume, skipping a little less where the steps differ. Needs the
    /// volume in one 3D image (not bricks, not a part).
    #[default]
    Union,
    /// Each step's own levels: a step change uploads it as a new volume and its skipping
    /// structures are built as for a new iso value (the first frames leap by the brick
    /// level until the per-cell map is complete).
    PerStep,
}

/// What making a step current cost.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StepChange {
    /// The step now current.
    pub step: usize,
    /// Whether its samples were read ahead by the worker (the step after the previous one).
    pub prefetched: bool,
    /// Host time this call waited for the step's samples to be read and encoded: the whole
    /// read without read-ahead, what was left of it with.
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::render::serialize_ms_plain")
    )]
    pub wait_for_samples: Duration,
    /// The upload, when the step was uploaded as a new volume (per-step levels, or the
    /// first step with union levels); `None` when only its samples were replaced.
    pub upload: Option<VolumeStats>,
    /// Host time of the whole call.
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::render::serialize_ms_plain")
    )]
    pub wall_time: Duration,
}

/// What the worker hands over for a step.
enum Ready {
    /// The volume and its texels with their own levels (per-step levels).
    Volume(Box<(Volume, Option<PreparedSamples>)>),
    /// The texels only (union levels).
    Texels(Texels),
}

/// A step being read on the worker thread.
struct ReadAhead {
    step: usize,
    worker: JoinHandle<Result<Ready>>,
}

/// The series' union levels: the texel-wise bounds of all its steps.
struct Bounds {
    lower: Texels,
    upper: Texels,
}

/// A [`TimeSeries`] played on a [`Renderer`]: [`set_time`](Self::set_time) makes a step the
/// renderer's volume and starts reading the one after it (in the direction of the last
/// change, wrapping at the ends) on a worker thread, so playback overlaps reading,
/// decoding and encoding step t + 1 with rendering step t. Every frame is exact for its
/// step (see [`StepLevels`]).
///
/// The renderer's volume is the player's between `set_time` calls; after a `set_volume*`
/// elsewhere, the next `set_time` uploads its step again. Memory: on the GPU one step's
/// samples (two images with union levels: the current step and the one before, which
/// frames still in flight may read); on the host the step read ahead, and with union
/// levels the steps' lower and upper bounds (two volumes' texels).
pub struct SeriesPlayer {
    series: Arc<TimeSeries>,
    options: VolumeOptions,
    levels: StepLevels,
    bounds: Option<Bounds>,
    current: Option<usize>,
    /// The renderer volume (its serial) this player uploaded last.
    uploaded: Option<u64>,
    /// +1 playing forward, -1 backward (the direction of the last change).
    direction: isize,
    read_ahead: Option<ReadAhead>,
    overlap: bool,
    /// The last step's texels, once uploaded: the next step is encoded into their memory.
    recycled: Option<Texels>,
}

impl Drop for SeriesPlayer {
    fn drop(&mut self) {
        self.cancel_read_ahead();
    }
}

impl SeriesPlayer {
    /// A player for `series` whose steps are uploaded with `options`, with union levels;
    /// no step is current until [`set_time`](Self::set_time).
    pub fn new(series: TimeSeries, options: VolumeOptions) -> Self {
        Self {
            series: Arc::new(series),
            options,
            levels: StepLevels::default(),
            bounds: None,
            current: None,
            uploaded: None,
            direction: 1,
            read_ahead: None,
            overlap: true,
            recycled: None,
        }
    }

    /// Chooses the levels the steps are rendered with (from the next `set_time`).
    pub fn set_levels(&mut self, levels: StepLevels) {
        if levels != self.levels {
            self.levels = levels;
            self.uploaded = None;
            self.cancel_read_ahead();
        }
    }

    /// The levels the steps are rendered with.
    pub fn levels(&self) -> StepLevels {
        self.levels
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
    /// change reads and encodes its step on the calling thread (for A/B measurements).
    pub fn set_overlap(&mut self, overlap: bool) {
        self.overlap = overlap;
        if !overlap {
            self.cancel_read_ahead();
        }
    }

    /// Makes step `t` the renderer's volume (its samples read ahead when `t` is the step
    /// the worker was reading), then starts reading the next step. Cameras are in the
    /// series' world, the same for every step. The first call with union levels reads
    /// every step once for their bounds.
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
                let (back, forward) = ((current + n - t) % n, (t + n - current) % n);
                self.direction = if back < forward { -1 } else { 1 };
            }
        }
        // Union levels hold only while the renderer's volume is the one they were built
        // with: otherwise the step is uploaded whole.
        let in_place =
            self.levels == StepLevels::Union && self.uploaded == Some(renderer.volume_serial());
        let ahead = self.read_ahead.take();
        // A worker's texels serve only an in-place change; its volume, a per-step upload.
        let usable = in_place || self.levels == StepLevels::PerStep;
        let prefetched = usable && ahead.as_ref().is_some_and(|a| a.step == t);
        let waiting = Instant::now();
        let ready = match ahead {
            Some(ahead) if prefetched => ahead
                .worker
                .join()
                .map_err(|_| invalid("time step", "the read-ahead worker panicked"))??,
            other => {
                if let Some(other) = other {
                    // A jump elsewhere: the step read ahead is not needed.
                    let _ = other.worker.join();
                }
                let volume = read_step(&self.series, t)?;
                if in_place {
                    let mirrored = VolumeFrame::new(&volume)?.mirrored_x();
                    Ready::Texels(Texels::encode_reusing(
                        &volume,
                        mirrored,
                        self.recycled.take(),
                    )?)
                } else {
                    Ready::Volume(Box::new((volume, None)))
                }
            }
        };
        let wait_for_samples = waiting.elapsed();
        let upload = match ready {
            Ready::Texels(texels) => {
                renderer.replace_samples(&texels)?;
                self.recycled = Some(texels);
                None
            }
            Ready::Volume(ready) => {
                let (volume, prepared) = *ready;
                Some(self.upload(renderer, t, volume, prepared)?)
            }
        };
        self.current = Some(t);
        if self.overlap && self.series.len() > 1 {
            self.start_read_ahead(renderer)?;
        }
        Ok(StepChange {
            step: t,
            prefetched,
            wait_for_samples,
            upload,
            wall_time: started.elapsed(),
        })
    }

    /// Uploads step `t` as a new volume: with its own levels (prepared ahead, or computed
    /// by the GPU), or with the union levels (computed first if need be).
    fn upload(
        &mut self,
        renderer: &mut Renderer,
        t: usize,
        volume: Volume,
        prepared: Option<PreparedSamples>,
    ) -> Result<VolumeStats> {
        if self.levels == StepLevels::PerStep || self.options.part.is_some() {
            let stats = renderer.set_volume_prepared(&volume, &self.options, prepared)?;
            self.uploaded = Some(renderer.volume_serial());
            return Ok(stats);
        }
        let shape = self.shape(renderer)?;
        let mut options = self.options;
        // Without the per-cell level the per-cell map's build tests the current image's
        // corners, which do not bound the other steps: leap by the (union) brick level.
        options.distance_cells &= shape.cell_level;
        let mirrored = VolumeFrame::new(&volume)?.mirrored_x();
        let texels = Texels::encode(&volume, mirrored)?;
        if self.bounds.is_none() {
            self.bounds = Some(self.union_bounds(t, &texels, mirrored)?);
        }
        let bounds = self.bounds.as_ref().expect("computed above");
        let prepared = PreparedSamples::bounded(
            texels,
            (&bounds.lower, &bounds.upper),
            volume.dims,
            shape,
            self.series.name(),
        );
        let stats = renderer.set_volume_prepared(&volume, &options, Some(prepared))?;
        if stats.bricks.is_some() {
            // Bricks take new samples by a new upload only: each step its own levels.
            log::info!(
                "{} is stored as bricks: its steps are uploaded with their own levels",
                self.series.name()
            );
            self.levels = StepLevels::PerStep;
            self.bounds = None;
            renderer.set_volume_prepared(&volume, &self.options, None)?;
        }
        self.uploaded = Some(renderer.volume_serial());
        Ok(stats)
    }

    /// The texel-wise bounds of every step (step `t`'s texels given).
    fn union_bounds(&self, t: usize, texels: &Texels, mirrored: bool) -> Result<Bounds> {
        let started = Instant::now();
        let (mut lower, mut upper) = (texels.clone(), texels.clone());
        for s in (0..self.series.len()).filter(|&s| s != t) {
            let step = Texels::encode(&read_step(&self.series, s)?, mirrored)?;
            lower.bound_by(&step, true);
            upper.bound_by(&step, false);
        }
        log::info!(
            "bounds of the {} steps of {} in {:.0} ms",
            self.series.len(),
            self.series.name(),
            started.elapsed().as_secs_f64() * 1e3
        );
        Ok(Bounds { lower, upper })
    }

    fn shape(&self, renderer: &Renderer) -> Result<RangeShape> {
        renderer.range_shape(
            self.series.dims(),
            &GpuEncoding::of(self.series.voxel_type()),
            &self.options,
        )
    }

    /// Starts reading the step after the current one on the worker: its texels (union
    /// levels in place), or the volume with its texels and own levels.
    fn start_read_ahead(&mut self, renderer: &Renderer) -> Result<()> {
        let step = self.next_after(self.current.unwrap_or(0));
        let series = Arc::clone(&self.series);
        let texels_only = self.levels == StepLevels::Union;
        let reuse = self.recycled.take();
        // Levels are prepared on the host for a whole volume only (a part keeps its own
        // cells' ranges: the GPU builds those).
        let shape = match self.options.part {
            None if !texels_only => Some(self.shape(renderer)?),
            _ => None,
        };
        let worker = std::thread::Builder::new()
            .name(format!("isocast read-ahead {step}"))
            .spawn(move || {
                let started = Instant::now();
                let volume = read_step(&series, step)?;
                let read = started.elapsed();
                let mirrored = VolumeFrame::new(&volume)?.mirrored_x();
                if texels_only {
                    let texels = Texels::encode_reusing(&volume, mirrored, reuse)?;
                    log::debug!(
                        "step {step} read in {:.1} ms, encoded in {:.1} ms",
                        read.as_secs_f64() * 1e3,
                        (started.elapsed() - read).as_secs_f64() * 1e3
                    );
                    return Ok(Ready::Texels(texels));
                }
                let prepared = match shape {
                    Some(shape) => Some(PreparedSamples::new(&volume, shape, mirrored)?),
                    None => None,
                };
                Ok(Ready::Volume(Box::new((volume, prepared))))
            })
            .map_err(|e| Error::Io {
                context: "starting the read-ahead thread".into(),
                source: e,
            })?;
        self.read_ahead = Some(ReadAhead { step, worker });
        Ok(())
    }

    /// The step after `t` in the direction of play, wrapping.
    fn next_after(&self, t: usize) -> usize {
        let n = self.series.len() as isize;
        (t as isize + self.direction).rem_euclid(n) as usize
    }

    fn cancel_read_ahead(&mut self) {
        if let Some(ahead) = self.read_ahead.take() {
            // The worker reads a file only; its result is dropped with it.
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
