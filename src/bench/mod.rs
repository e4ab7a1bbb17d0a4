//! The GPU timing benchmark: per-dispatch GPU time across datasets, methods and
//! bisection counts (the paper's Table I and Figure 4), with accuracy beside each point.
//! `isocast bench` and `cargo bench` both run [`run`].

pub mod datasets;
pub mod iso_sweep;
mod output;
pub mod plot;
pub mod provenance;
pub mod report;
pub mod time_series;

pub use output::write_atomically;

use std::path::PathBuf;

use crate::error::Result;
use crate::reference::{self, accuracy};
use crate::render::{
    Camera, Clip, ClipPlane, CropBox, FrameCounters, Method, Normals, RenderSettings, Renderer,
    Surface, Surfaces,
};
use crate::vk::Context;

/// What to sweep.
#[derive(Clone, Debug)]
pub struct SweepConfig {
    /// Dataset names: the paper's or built-ins.
    pub datasets: Vec<String>,
    /// Intersection methods to measure.
    pub methods: Vec<Method>,
    /// Bisection counts to measure (the midpoint ignores them).
    pub bisections: Vec<u32>,
    /// Normal schemes to measure.
    pub normals: Vec<Normals>,
    /// Empty-space skipping settings to measure.
    pub skipping: Vec<bool>,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Timed frames per camera (after warm-up).
    pub repeats: u32,
    /// Untimed frames per camera before the timed ones.
    pub warmup: u32,
    /// Camera positions around each volume.
    pub cameras: u32,
    /// Directory holding the paper's raw files.
    pub data_dir: PathBuf,
    /// Compare camera 0's frame with the float64 reference.
    pub accuracy: bool,
    /// Also render camera 0 once in counters mode.
    pub counters: bool,
    /// Cells per macrocell edge; `None`: the renderer's choice for each volume.
    pub macrocell: Option<u32>,
    /// Store every volume as bricks of this many cells per edge
    /// (`VolumeOptions::brick_cells`); `None`: bricks only beyond the device's limits.
    pub brick_cells: Option<u32>,
    /// Workgroup shape of the ray-cast kernel.
    pub workgroup: [u32; 2],
    /// Most bytes of octant distance-map sections per volume (`VolumeOptions::octant_map_budget`).
    pub octant_budget: u64,
    /// Passes over all configurations; each record's median is over all of them.
    pub passes: u32,
    /// Cull pixel blocks in skipping frames (`Renderer::set_tile_culling`).
    pub tile_culling: bool,
    /// Surface counts to measure: 1 is the dataset's iso value alone; k > 1 adds k − 1
    /// higher ones (`sweep_surfaces`).
    pub surface_counts: Vec<u32>,
    /// Opacities to measure the surfaces at: 1 (opaque) and/or `TRANSPARENT_OPACITY`.
    pub opacities: Vec<f32>,
    /// Cuts to measure every configuration with.
    pub clips: Vec<ClipMode>,
}

/// A cut the sweep can measure each configuration with, placed from the dataset's box.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ClipMode {
    /// Nothing cut.
    #[default]
    None,
    /// The plane through the box's centre with normal (1, 1, 1)/√3, the far half kept
    /// where the normal points away, capped.
    Plane,
    /// The same plane without caps (the composite kernel).
    PlaneUncapped,
    /// The crop box of the middle half of every axis, capped.
    Box,
}

impl ClipMode {
    /// The cut for a volume of world `extent` (from the origin).
    pub fn clip(self, extent: [f32; 3]) -> Result<Clip> {
        let centre = glam::Vec3::from(extent) * 0.5;
        let diagonal = glam::Vec3::ONE.normalize();
        let plane = || ClipPlane::new(diagonal.to_array(), diagonal.dot(centre));
        let middle = CropBox {
            lo: (glam::Vec3::from(extent) * 0.25).to_array(),
            hi: (glam::Vec3::from(extent) * 0.75).to_array(),
        };
        match self {
            Self::None => Ok(Clip::none()),
            Self::Plane => Clip::new(&[plane()], None, true),
            Self::PlaneUncapped => Clip::new(&[plane()], None, false),
            Self::Box => Clip::new(&[], Some(middle), true),
        }
    }

    /// The mode's name, as the command line and the records spell it.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Plane => "plane",
            Self::PlaneUncapped => "plane-uncapped",
            Self::Box => "box",
        }
    }
}

/// The opacity of every surface in the sweep's transparent configurations.
pub const TRANSPARENT_OPACITY: f32 = 0.4;

/// The sweep's `count` surfaces for a dataset rendered at `iso` with values up to `max`:
/// `iso` and count − 1 more, evenly spaced over the lower half of the values above it,
/// each at `opacity`, in colours from outer blue to inner orange.
pub fn sweep_surfaces(iso: f32, max: f64, count: u32, opacity: f32) -> Vec<Surface> {
    let span = (max - f64::from(iso)).max(0.0) / (2.0 * f64::from(count.max(1)));
    (0..count.max(1))
        .map(|j| {
            let w = if count > 1 {
                j as f32 / (count - 1) as f32
            } else {
                1.0
            };
            Surface {
                iso: (f64::from(iso) + span * f64::from(j)) as f32,
                color: [0.3 + 0.6 * w, 0.6, 0.9 - 0.6 * w],
                opacity,
            }
        })
        .collect()
}

impl SweepConfig {
    /// The paper's full sweep.
    pub fn full() -> Self {
        Self {
            datasets: datasets::PAPER_DATASETS
                .iter()
                .map(|d| d.name.to_string())
                .collect(),
            methods: Method::ALL.to_vec(),
            bisections: accuracy::BISECTION_COUNTS.to_vec(),
            normals: vec![Normals::Central2],
            skipping: vec![false, true],
            width: 500,
            height: 500,
            repeats: 3,
            warmup: 1,
            cameras: 4,
            data_dir: datasets::default_data_dir(),
            accuracy: true,
            counters: false,
            macrocell: None,
            brick_cells: None,
            workgroup: RenderSettings::default().workgroup,
            octant_budget: crate::render::OCTANT_MAP_BUDGET,
            passes: 1,
            tile_culling: true,
            surface_counts: vec![1],
            opacities: vec![1.0],
            clips: vec![ClipMode::None],
        }
    }

    /// A sweep that finishes in under two minutes on two lavapipe threads.
    pub fn quick() -> Self {
        Self {
            bisections: vec![1, 6, 20],
            skipping: vec![true],
            repeats: 1,
            warmup: 1,
            accuracy: false,
            ..Self::full()
        }
    }

    /// The (method, bisections) pairs: the midpoint has no bisection count (recorded as 0).
    pub fn method_points(&self) -> Vec<(Method, u32)> {
        let mut points = Vec::new();
        for &m in &self.methods {
            if m.uses_bisections() {
                points.extend(self.bisections.iter().map(|&n| (m, n)));
            } else {
                points.push((m, 0));
            }
        }
        points
    }

    /// Number of configurations the sweep measures.
    pub fn total_configs(&self) -> usize {
        self.datasets.len()
            * self.method_points().len()
            * self.normals.len()
            * self.skipping.len()
            * self.surface_counts.len()
            * self.opacities.len()
            * self.clips.len()
            * self.passes.max(1) as usize
    }
}

/// One measured configuration.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Record {
    /// Name of the dataset measured (the substitute's, when one stood in).
    pub dataset: String,
    /// The paper dataset this built-in stood in for, when its file was absent.
    pub substitute_for: Option<String>,
    /// Where the volume came from: the file's path or the built-in.
    pub source: String,
    /// Iso value rendered at (data units): the lowest surface's.
    pub iso: f32,
    /// The surfaces rendered (one: the dataset's iso value, opaque).
    #[serde(default)]
    pub surfaces: Vec<SurfaceRecord>,
    /// The cut rendered with.
    #[serde(default)]
    pub clip: ClipMode,
    /// Intersection method.
    pub method: Method,
    /// Bisection count (0 for the midpoint).
    pub bisections: u32,
    /// Normal scheme.
    pub normals: Normals,
    /// Whether empty-space skipping was on.
    pub skipping: bool,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Camera positions around the volume.
    pub cameras: u32,
    /// Timed frames over all cameras.
    pub frames: usize,
    /// Median GPU time of the ray-cast dispatch over the timed frames, in ms.
    pub gpu_ms_median: f64,
    /// Shortest GPU time of those frames, in ms.
    pub gpu_ms_min: f64,
    /// Median host time from submit to fence over the timed frames, in ms.
    pub wall_ms_median: f64,
    /// Name of the device measured on.
    pub device: String,
    /// Driver name and info.
    pub driver: String,
    /// Mean |t − t_exact| (voxels) of camera 0's frame against the f64 reference.
    pub mean_depth_error: Option<f64>,
    /// Largest |t − t_exact| (voxels) of camera 0's frame against the f64 reference.
    pub max_depth_error: Option<f64>,
    /// Pixels of camera 0's frame that hit a different crossing from the reference's.
    pub wrong_crossing: Option<usize>,
    /// Pixels of camera 0's frame where exactly one of it and the reference hit.
    pub hit_miss_disagree: Option<usize>,
    /// GPU time and size of the min/max macrocell build for this volume.
    pub minmax_ms: Option<f64>,
    /// Bytes of the macrocell min/max buffer.
    pub macro_bytes: u64,
    /// Bytes of the per-cell min/max buffer.
    #[serde(default)]
    pub cell_range_bytes: u64,
    /// Cells per macrocell edge.
    #[serde(default)]
    pub macrocell_cells: u32,
    /// GPU time of the skipping distance map's build for this iso value (skipping runs).
    #[serde(default)]
    pub distance_ms: Option<f64>,
    /// Bytes of the skipping distance maps (per-cell sections, scratch, macrocell map).
    #[serde(default)]
    pub distance_bytes: u64,
    /// Sections of the per-cell distance map: 8 octant sections, 1, or 0 (none).
    #[serde(default)]
    pub distance_sections: u32,
    /// The volume's bricks (`None`: one 3D image).
    #[serde(default)]
    pub bricks: Option<crate::render::gpu_volume::bricks::BrickLayout>,
    /// Counter totals of one extra frame from camera 0, when the sweep asked for counters.
    pub counters: Option<FrameCounters>,
    /// `git rev-parse HEAD` of the checkout measured ("unknown" outside a git checkout).
    #[serde(default = "provenance::unknown_commit")]
    pub commit: String,
    /// Whether that checkout had uncommitted changes (`None`: unknown).
    #[serde(default)]
    pub dirty: Option<bool>,
}

/// One surface of a record.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct SurfaceRecord {
    /// Iso value (data units).
    pub iso: f32,
    /// Opacity in (0, 1].
    pub opacity: f32,
}

/// The median of `values`, which it sorts in place; NaN when empty.
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Cameras evenly spaced in azimuth around the volume, 20° above its equator.
pub fn cameras(extent: [f32; 3], up_axis: usize, count: u32) -> Vec<Camera> {
    (0..count)
        .map(|i| {
            Camera::orbit_about(
                extent,
                up_axis,
                360.0 * i as f32 / count as f32 + 30.0,
                20.0,
                40.0,
            )
        })
        .collect()
}

/// One configuration's measurements over all passes.
#[derive(Default)]
struct Measured {
    gpu: Vec<f64>,
    wall: Vec<f64>,
    accuracy: Option<accuracy::DepthStats>,
    counters: Option<FrameCounters>,
    distance_ms: Option<std::time::Duration>,
}

/// Runs the sweep; `progress(done, total, label)` is called after each configuration of
/// each pass.
pub fn run(
    ctx: &Context,
    config: &SweepConfig,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<Vec<Record>> {
    let total = config.total_configs();
    let mut done = 0;
    let mut records = Vec::new();
    let mut renderer = Renderer::new(ctx)?;
    renderer.set_tile_culling(config.tile_culling);
    // Steady frames: each iso value's whole distance map before its first frame.
    renderer.set_deferred_distance_builds(false);
    let options = crate::render::VolumeOptions {
        macrocell_cells: config.macrocell,
        octant_map_budget: config.octant_budget,
        brick_cells: config.brick_cells,
        ..Default::default()
    };
    let info = ctx.info().clone();
    let checkout = provenance::current();
    for name in &config.datasets {
        let dataset = datasets::find(name)?;
        let loaded = datasets::load(&dataset, &config.data_dir)?;
        let stats = renderer.set_volume_with(&loaded.volume, &options)?;
        let views = cameras(loaded.volume.extent(), loaded.up_axis, config.cameras);
        let extent = loaded.volume.extent();
        // The reference of camera 0's frame for each cut.
        let mut exact = Vec::new();
        for &mode in &config.clips {
            if config.accuracy {
                exact.push((
                    mode,
                    reference::render_clipped(
                        &loaded.volume,
                        &views[0],
                        config.width,
                        config.height,
                        f64::from(loaded.iso),
                        &mode.clip(extent)?,
                    )?,
                ));
            }
        }
        let voxel = f64::from(
            loaded
                .volume
                .spacing
                .iter()
                .cloned()
                .fold(f32::INFINITY, f32::min),
        );
        let (_, max_value) = loaded.volume.value_range();
        let mut points = Vec::new();
        for &count in &config.surface_counts {
            for &opacity in &config.opacities {
                // One opaque surface is the plain single-surface frame.
                let surfaces = if count <= 1 && opacity >= 1.0 {
                    Surfaces::default()
                } else {
                    Surfaces::new(&sweep_surfaces(loaded.iso, max_value, count, opacity))?
                };
                for &mode in &config.clips {
                    for &skipping in &config.skipping {
                        for &normals in &config.normals {
                            for (method, bisections) in config.method_points() {
                                let settings = RenderSettings {
                                    width: config.width,
                                    height: config.height,
                                    iso: loaded.iso,
                                    method,
                                    bisections,
                                    normals,
                                    skipping,
                                    workgroup: config.workgroup,
                                    surfaces,
                                    clip: mode.clip(extent)?,
                                    ..RenderSettings::default()
                                };
                                points.push((mode, settings));
                            }
                        }
                    }
                }
            }
        }
        // Every pass measures every configuration once more: a burst of load on a shared
        // machine then spoils a minority of each configuration's frames, not all of them.
        let mut measured: Vec<Measured> = points.iter().map(|_| Measured::default()).collect();
        for pass in 0..config.passes.max(1) {
            for ((mode, settings), m) in points.iter().zip(&mut measured) {
                for (c, camera) in views.iter().enumerate() {
                    for _ in 0..config.warmup {
                        renderer.render(camera, settings)?;
                    }
                    for repeat in 0..config.repeats.max(1) {
                        let frame = renderer.render(camera, settings)?;
                        m.gpu
                            .push(frame.gpu_time.map_or(f64::NAN, |d| d.as_secs_f64() * 1e3));
                        m.wall.push(frame.wall_time.as_secs_f64() * 1e3);
                        if pass == 0 && c == 0 && repeat == 0 {
                            // Depths against the reference (one surface's: the lowest).
                            m.accuracy = exact
                                .iter()
                                .find(|(m, _)| m == mode)
                                .map(|(_, exact)| accuracy::depth_stats(&frame, exact, voxel));
                        }
                    }
                }
                if pass == 0 {
                    if config.counters {
                        m.counters = renderer
                            .render(
                                &views[0],
                                &RenderSettings {
                                    counters: true,
                                    ..*settings
                                },
                            )?
                            .counters;
                    }
                    m.distance_ms = if settings.skipping {
                        renderer.distance_build_time()
                    } else {
                        None
                    };
                }
                done += 1;
                let list = settings.surface_list();
                let label = format!(
                    "{} {} N={} {} {} surface(s){} clip {}",
                    loaded.measured,
                    settings.method.name(),
                    settings.bisections,
                    if settings.skipping { "skip" } else { "plain" },
                    list.len(),
                    if list.iter().all(Surface::is_opaque) {
                        ""
                    } else {
                        " transparent"
                    },
                    mode.name()
                );
                progress(done, total, &label);
            }
        }
        for ((clip, settings), mut m) in points.into_iter().zip(measured) {
            let frames = m.gpu.len();
            let gpu_min = m.gpu.iter().cloned().fold(f64::INFINITY, f64::min);
            let accuracy = m.accuracy;
            records.push(Record {
                dataset: loaded.measured.clone(),
                substitute_for: loaded.substitute_for.clone(),
                source: loaded.source.clone(),
                iso: loaded.iso,
                surfaces: settings
                    .surface_list()
                    .iter()
                    .map(|s| SurfaceRecord {
                        iso: s.iso,
                        opacity: s.opacity,
                    })
                    .collect(),
                clip,
                method: settings.method,
                bisections: settings.bisections,
                normals: settings.normals,
                skipping: settings.skipping,
                width: config.width,
                height: config.height,
                cameras: config.cameras,
                frames,
                gpu_ms_median: median(&mut m.gpu),
                gpu_ms_min: gpu_min,
                wall_ms_median: median(&mut m.wall),
                device: info.name.clone(),
                driver: info.driver.clone(),
                mean_depth_error: accuracy.as_ref().map(|a| a.mean),
                max_depth_error: accuracy.as_ref().map(|a| a.max),
                wrong_crossing: accuracy.as_ref().map(|a| a.wrong_crossing),
                hit_miss_disagree: accuracy.as_ref().map(|a| a.hit_miss_disagree),
                minmax_ms: stats.minmax_gpu_time.map(|d| d.as_secs_f64() * 1e3),
                macro_bytes: stats.macro_bytes,
                cell_range_bytes: stats.cell_range_bytes,
                macrocell_cells: stats.macrocell_cells,
                distance_ms: m.distance_ms.map(|d| d.as_secs_f64() * 1e3),
                distance_bytes: stats.distance_bytes,
                distance_sections: stats.distance_sections,
                bricks: stats.bricks,
                counters: m.counters,
                commit: checkout.commit.clone(),
                dirty: checkout.dirty,
            });
        }
    }
    Ok(records)
}
