//! `isocast bench` and `isocast accuracy`.

use crate::cli::stdout::{say, sayln};
use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use indicatif::{ProgressBar, ProgressStyle};

use super::args::{CameraArgs, ClipArgs, Pair, SurfaceArg, Switch, VolumeArgs};
use super::output::{write_atomically, OutputPolicy};
use crate::bench::{self, iso_sweep, plot, report, SweepConfig};
use crate::reference::{self, accuracy};
use crate::render::{Method, Normals, RenderSettings, Renderer, Surface, Surfaces};
use crate::vk::{Context, ContextOptions};

/// Options of `isocast bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// A short sweep (bisections 1, 6, 20; one frame per camera; skipping on; no accuracy).
    #[arg(long)]
    pub quick: bool,
    /// Datasets: bonsai, teapot, bucky, or built-in names (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub datasets: Option<Vec<String>>,
    /// Methods (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub methods: Option<Vec<Method>>,
    /// Bisection counts (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub bisections: Option<Vec<u32>>,
    /// Normal schemes (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub normals: Option<Vec<Normals>>,
    /// Empty-space skipping settings to measure: on, off or on,off.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub skipping: Option<Vec<Switch>>,
    /// Image size WxH [default: the sweep's, 500x500].
    #[arg(long)]
    pub size: Option<Pair>,
    /// Timed frames per camera.
    #[arg(long)]
    pub repeats: Option<u32>,
    /// Camera positions around each volume (at least 4 for the paper's setup).
    #[arg(long)]
    pub cameras: Option<u32>,
    /// Directory holding the paper's raw files (default: ISOCAST_DATA_DIR, else
    /// ../shared/datasets).
    #[arg(long = "data-dir")]
    pub data_dir: Option<PathBuf>,
    /// Skip the float64 reference comparison.
    #[arg(long = "no-accuracy")]
    pub no_accuracy: bool,
    /// Workgroup shape WxH of the ray-cast kernel.
    #[arg(long, default_value_t = Pair(RenderSettings::default().workgroup))]
    pub workgroup: Pair,
    /// Cells per macrocell edge (default: chosen per volume).
    #[arg(long)]
    pub macrocell: Option<u32>,
    /// Store every volume as bricks of N cells per edge (default: one 3D image where the
    /// device allows).
    #[arg(long = "brick-cells", value_name = "N")]
    pub brick_cells: Option<u32>,
    /// Passes over all configurations, each record's median taken over all of them (robust
    /// to bursts of load on a shared machine).
    #[arg(long, default_value_t = SweepConfig::full().passes)]
    pub passes: u32,
    /// Most MiB per volume for the octant sections of the skipping distance map (0: one
    /// map for all ray directions).
    #[arg(long = "octant-budget-mib", default_value_t = crate::render::OCTANT_MAP_BUDGET >> 20)]
    pub octant_budget_mib: u64,
    /// Also record cells/samples per frame from the kernel's counters mode.
    #[arg(long)]
    pub counters: bool,
    /// Surface counts to sweep (comma-separated): 1 is the dataset's iso value; more add
    /// higher iso values above it.
    #[arg(long = "surfaces", value_delimiter = ',')]
    pub surface_counts: Option<Vec<u32>>,
    /// Opacities to sweep the surfaces at: opaque, transparent (every surface at 0.4) or
    /// both (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub opacity: Option<Vec<Opacity>>,
    /// Cuts to measure every configuration with (comma-separated): none, plane (through
    /// the centre, normal (1,1,1), capped), plane-uncapped, box (the middle half of every
    /// axis, capped).
    #[arg(long = "clip-modes", value_enum, value_delimiter = ',')]
    pub clip_modes: Option<Vec<bench::ClipMode>>,
    /// Measure what a new iso value costs instead: N iso values across each dataset's
    /// data range in a seeded random order, each one's first frame against its steady
    /// frame (one camera; --methods and --bisections take their first value; --plot draws
    /// first and steady frame time per iso value).
    #[arg(long = "iso-sweep", value_name = "N")]
    pub iso_sweep: Option<u32>,
    /// Measure a time series instead (a 4D NIfTI or NRRD, a file sequence such as
    /// 'step_*.nrrd', a multi-phase DICOM series): per step the upload and its levels, the
    /// first and steady frames; then playback, a frame per step, with the next step read
    /// ahead and without, against the still frame rate (--methods and --bisections take
    /// their first value, default neubauer 6; one camera).
    #[arg(long = "time-series", value_name = "FILE")]
    pub time_series: Option<PathBuf>,
    /// The time series' iso value (default: the first step's suggested, from its histogram).
    #[arg(long, allow_hyphen_values = true)]
    pub iso: Option<f32>,
    /// Seed of the iso sweep's order.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the records as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the records as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the results table as Markdown.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Figure 4 as PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Error against time as PNG (needs accuracy).
    #[arg(long = "plot-error")]
    pub plot_error: Option<PathBuf>,
    /// Report (table, plots, files) from an earlier run's JSON instead of measuring.
    #[arg(long = "from-json")]
    pub from_json: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

/// The surfaces' opacity in a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Opacity {
    /// Every surface opaque.
    Opaque,
    /// Every surface at `bench::TRANSPARENT_OPACITY`.
    Transparent,
}

impl BenchArgs {
    /// The sweep to run: the quick or full default, overridden by each flag given.
    pub fn config(&self) -> Result<SweepConfig> {
        let mut c = if self.quick {
            SweepConfig::quick()
        } else {
            SweepConfig::full()
        };
        if let Some(d) = &self.datasets {
            for name in d {
                bench::datasets::find(name)?;
            }
            c.datasets = d.clone();
        }
        if let Some(m) = &self.methods {
            c.methods = m.clone();
        }
        if let Some(b) = &self.bisections {
            c.bisections = b.clone();
        }
        if let Some(n) = &self.normals {
            c.normals = n.clone();
        }
        if let Some(s) = &self.skipping {
            c.skipping = s.iter().map(|&s| s.into()).collect();
        }
        if let Some(counts) = &self.surface_counts {
            if let Some(bad) = counts
                .iter()
                .find(|&&k| k == 0 || k as usize > crate::render::MAX_SURFACES)
            {
                bail!(
                    "--surfaces {bad}: each count must be 1 to {}",
                    crate::render::MAX_SURFACES
                );
            }
            c.surface_counts = counts.clone();
        }
        if let Some(o) = &self.opacity {
            c.opacities = o
                .iter()
                .map(|o| match o {
                    Opacity::Opaque => 1.0,
                    Opacity::Transparent => bench::TRANSPARENT_OPACITY,
                })
                .collect();
        }
        if let Some(modes) = &self.clip_modes {
            c.clips = modes.clone();
        }
        if let Some(Pair([w, h])) = self.size {
            if w == 0 || h == 0 {
                bail!("--size {w}x{h} has a zero side");
            }
            (c.width, c.height) = (w, h);
        }
        if let Some(r) = self.repeats {
            c.repeats = r.max(1);
        }
        if let Some(n) = self.cameras {
            c.cameras = n.max(1);
        }
        if let Some(d) = &self.data_dir {
            c.data_dir = d.clone();
        }
        if self.no_accuracy {
            c.accuracy = false;
        }
        c.counters = self.counters;
        c.macrocell = self.macrocell;
        c.brick_cells = self.brick_cells;
        c.tile_culling = super::tile_culling_from_env();
        c.octant_budget = self.octant_budget_mib.saturating_mul(1 << 20);
        if self.passes == 0 {
            bail!("--passes must be at least 1");
        }
        c.passes = self.passes;
        c.workgroup = self.workgroup.0;
        for &n in &c.bisections {
            RenderSettings {
                bisections: n,
                ..RenderSettings::default()
            }
            .validate()?;
        }
        Ok(c)
    }
}

/// Runs `isocast bench`: measures the sweep (or reads `--from-json`), prints the table
/// and writes the requested files.
pub fn bench(args: BenchArgs) -> Result<()> {
    let outputs: Vec<PathBuf> = [
        &args.json,
        &args.csv,
        &args.markdown,
        &args.plot,
        &args.plot_error,
    ]
    .into_iter()
    .flatten()
    .cloned()
    .collect();
    OutputPolicy { force: args.force }.check(&outputs)?;
    if let Some(count) = args.iso_sweep {
        return iso_sweep(&args, count);
    }
    if let Some(path) = &args.time_series {
        return super::bench_series::run(&super::bench_series::SeriesBench {
            path,
            from_json: args.from_json.as_deref(),
            json: args.json.as_deref(),
            method: args.methods.as_ref().and_then(|m| m.first().copied()),
            bisections: args.bisections.as_ref().and_then(|b| b.first().copied()),
            size: args.size.map(|s| s.0),
            iso: args.iso,
            repeats: args.repeats,
            passes: args.passes,
        });
    }
    let records: Vec<bench::Record> = match &args.from_json {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str(&text)
                .with_context(|| format!("{} is not a benchmark JSON", path.display()))?
        }
        None => {
            let config = args.config()?;
            let ctx = Context::new(&ContextOptions::from_env())?;
            eprintln!("benchmarking on {}", ctx.info().describe());
            let bar = ProgressBar::new(config.total_configs() as u64);
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed_precise} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            let records = bench::run(&ctx, &config, |done, _, label| {
                bar.set_position(done as u64);
                bar.set_message(label.to_string());
            })?;
            bar.finish_and_clear();
            records
        }
    };
    say!("{}", report::table(&records, false))?;
    say!("{}", report::parker_vs_neubauer(&records))?;
    say!("{}", report::surfaces_table(&records))?;
    say!("{}", report::clip_table(&records))?;
    if let Some(path) = &args.json {
        write_atomically(path, |p| {
            Ok(std::fs::write(p, serde_json::to_string_pretty(&records)?)?)
        })?;
    }
    if let Some(path) = &args.csv {
        write_atomically(path, |p| Ok(std::fs::write(p, report::csv(&records))?))?;
    }
    if let Some(path) = &args.markdown {
        let text = format!(
            "{}\n```\n{}```\n",
            report::table(&records, true),
            report::parker_vs_neubauer(&records)
        );
        write_atomically(path, |p| Ok(std::fs::write(p, text)?))?;
    }
    let device = records
        .first()
        .map(|r| r.device.clone())
        .unwrap_or_default();
    if let Some(path) = &args.plot {
        write_atomically(path, |p| {
            Ok(plot::figure4(
                &records,
                p,
                &format!("Frames per second vs bisections, 500x500, {device}"),
            )?)
        })?;
    }
    if let Some(path) = &args.plot_error {
        write_atomically(path, |p| {
            Ok(plot::error_vs_time(
                &records,
                p,
                &format!("Depth error vs GPU time, {device}"),
            )?)
        })?;
    }
    Ok(())
}

/// Runs `isocast bench --iso-sweep N`: measures (or reads `--from-json`), prints the
/// table and writes the JSON, CSV and plot asked for.
fn iso_sweep(args: &BenchArgs, count: u32) -> Result<()> {
    if count == 0 {
        bail!("--iso-sweep needs at least 1 iso value");
    }
    let records: Vec<iso_sweep::IsoRecord> = match &args.from_json {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str(&text)
                .with_context(|| format!("{} is not an iso-sweep JSON", path.display()))?
        }
        None => {
            let sweep = args.config()?;
            let (method, bisections) = sweep.method_points()[0];
            let config = iso_sweep::IsoSweepConfig {
                datasets: sweep.datasets,
                count,
                seed: args.seed,
                method,
                bisections,
                width: sweep.width,
                height: sweep.height,
                steady_frames: sweep.repeats.max(3),
                data_dir: sweep.data_dir,
            };
            let ctx = Context::new(&ContextOptions::from_env())?;
            eprintln!("iso sweep on {}", ctx.info().describe());
            let bar = ProgressBar::new((config.datasets.len() * count as usize) as u64);
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed_precise} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            let records = iso_sweep::run(&ctx, &config, |done, _, label| {
                bar.set_position(done as u64);
                bar.set_message(label.to_string());
            })?;
            bar.finish_and_clear();
            records
        }
    };
    say!("{}", iso_sweep::table(&records))?;
    if let Some(path) = &args.json {
        write_atomically(path, |p| {
            Ok(std::fs::write(p, serde_json::to_string_pretty(&records)?)?)
        })?;
    }
    if let Some(path) = &args.csv {
        write_atomically(path, |p| Ok(std::fs::write(p, iso_sweep::csv(&records))?))?;
    }
    if let Some(path) = &args.plot {
        write_atomically(path, |p| Ok(iso_sweep::plot(&records, p)?))?;
    }
    Ok(())
}

/// Options of `isocast accuracy`.
#[derive(clap::Args, Debug)]
pub struct AccuracyArgs {
    /// Which volume to load.
    #[command(flatten)]
    pub volume: VolumeArgs,
    /// Where the camera is.
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Iso value (data units); default: the volume's suggestion.
    #[arg(long, allow_negative_numbers = true)]
    pub iso: Option<f32>,
    /// Several surfaces, as for `render` (ISO[:R,G,B[:OPACITY]], repeatable): the
    /// composite of each method against the reference composite, per surface.
    #[arg(
        long = "surface",
        value_name = "ISO[:R,G,B[:OPACITY]]",
        allow_hyphen_values = true
    )]
    pub surfaces: Vec<SurfaceArg>,
    /// Clip planes, crop box and caps, as for `render`.
    #[command(flatten)]
    pub clip: ClipArgs,
    /// Image width in pixels.
    #[arg(long, default_value_t = RenderSettings::default().width)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = RenderSettings::default().height)]
    pub height: u32,
    /// Bisection counts (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = accuracy::BISECTION_COUNTS)]
    pub bisections: Vec<u32>,
    /// Write the rows as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

/// Runs `isocast accuracy`: renders every method, bisection count and normal scheme and
/// compares each frame with the float64 reference.
pub fn accuracy(args: AccuracyArgs) -> Result<()> {
    let outputs: Vec<PathBuf> = args.json.iter().cloned().collect();
    OutputPolicy { force: args.force }.check(&outputs)?;
    if !args.surfaces.is_empty() {
        return composite_accuracy(args);
    }
    let (volume, default_iso) = args.volume.load()?;
    let iso = args.iso.unwrap_or_else(|| default_iso.for_volume(&volume));
    let camera = args.camera.camera_for(&volume);
    let base = RenderSettings {
        width: args.width,
        height: args.height,
        iso,
        output_normals: true,
        clip: args.clip.clip()?,
        ..RenderSettings::default()
    };
    base.validate()?;
    let (lo, hi) = volume.value_range();
    super::args::warn_if_iso_outside([lo, hi], iso);
    let exact = reference::render_clipped(
        &volume,
        &camera,
        args.width,
        args.height,
        f64::from(iso),
        &base.clip,
    )?;
    let (ctx, mut renderer) = accuracy_renderer(&volume, &args.volume.volume_options())?;
    let voxel = f64::from(volume.spacing.iter().cloned().fold(f32::INFINITY, f32::min));
    let mut rows = Vec::new();
    for (method, n) in method_points(&args.bisections) {
        RenderSettings {
            bisections: n,
            ..base
        }
        .validate()?;
        for normals in Normals::ALL {
            let frame = renderer.render(
                &camera,
                &RenderSettings {
                    method,
                    bisections: n,
                    normals,
                    ..base
                },
            )?;
            rows.push(accuracy::row(&frame, &exact, voxel, method, n, normals));
        }
    }
    sayln!(
        "{} at iso {iso}, {}x{}, {} reference hits, on {}",
        volume.name,
        args.width,
        args.height,
        exact.hit_count(),
        ctx.info().describe()
    )?;
    say!("{}", accuracy::format_table(&rows))?;
    if let Some(path) = &args.json {
        write_atomically(path, |p| {
            Ok(std::fs::write(p, serde_json::to_string_pretty(&rows)?)?)
        })?;
    }
    Ok(())
}

/// `isocast accuracy --surface …`: each method's composite (gradient normals, so that its
/// colours compare with the reference's exact shading) against the reference composite.
fn composite_accuracy(args: AccuracyArgs) -> Result<()> {
    let (volume, _) = args.volume.load()?;
    let camera = args.camera.camera(volume.extent());
    let list: Vec<Surface> = args
        .surfaces
        .iter()
        .map(|s| Surface {
            iso: s.iso,
            color: s.color.unwrap_or(RenderSettings::default().diffuse),
            opacity: s.opacity,
        })
        .collect();
    let base = RenderSettings {
        width: args.width,
        height: args.height,
        surfaces: Surfaces::new(&list)?,
        normals: Normals::Gradient,
        output_surface_depths: true,
        clip: args.clip.clip()?,
        ..RenderSettings::default()
    };
    base.validate()?;
    let (lo, hi) = volume.value_range();
    for s in &list {
        super::args::warn_if_iso_outside([lo, hi], s.iso);
    }
    let exact = reference::render_composite(&volume, &camera, &base)?;
    let (ctx, mut renderer) = accuracy_renderer(&volume, &args.volume.volume_options())?;
    let voxel = f64::from(volume.spacing.iter().cloned().fold(f32::INFINITY, f32::min));
    let mut rows = Vec::new();
    for (method, n) in method_points(&args.bisections) {
        let settings = RenderSettings {
            method,
            bisections: n,
            ..base
        };
        let frame = renderer.render(&camera, &settings)?;
        rows.push(accuracy::composite_accuracy(
            &frame, &exact, &list, voxel, method, n,
        ));
    }
    sayln!(
        "{}: {} surfaces, {}x{}, gradient normals, on {}",
        volume.name,
        list.len(),
        args.width,
        args.height,
        ctx.info().describe()
    )?;
    say!("{}", accuracy::format_composite_table(&rows))?;
    if let Some(path) = &args.json {
        let record = serde_json::json!({"surfaces": list, "rows": rows});
        write_atomically(path, |p| {
            Ok(std::fs::write(p, serde_json::to_string_pretty(&record)?)?)
        })?;
    }
    Ok(())
}

/// A renderer on the environment's device with `volume` uploaded, for the accuracy runs.
fn accuracy_renderer(
    volume: &crate::volume::Volume,
    options: &crate::render::VolumeOptions,
) -> Result<(Context, Renderer)> {
    let ctx = Context::new(&ContextOptions::from_env())?;
    let mut renderer = Renderer::new(&ctx)?;
    renderer.set_tile_culling(super::tile_culling_from_env());
    renderer.set_volume_with(volume, options)?;
    Ok((ctx, renderer))
}

/// Every method with each of `bisections` (the midpoint once, as 0).
fn method_points(bisections: &[u32]) -> Vec<(Method, u32)> {
    Method::ALL
        .into_iter()
        .flat_map(|m| {
            let counts = if m.uses_bisections() {
                bisections.to_vec()
            } else {
                vec![0]
            };
            counts.into_iter().map(move |n| (m, n))
        })
        .collect()
}
