//! `isocast bench` and `isocast accuracy`.

use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use indicatif::{ProgressBar, ProgressStyle};

use super::args::{CameraArgs, Pair, Switch, VolumeArgs};
use super::output::{write_atomically, OutputPolicy};
use crate::bench::{self, plot, report, SweepConfig};
use crate::reference::{self, accuracy};
use crate::render::{Method, Normals, RenderSettings, Renderer};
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
    print!("{}", report::table(&records, false));
    print!("{}", report::parker_vs_neubauer(&records));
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
    #[arg(long)]
    pub iso: Option<f32>,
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
    let (volume, default_iso) = args.volume.load()?;
    let iso = args.iso.unwrap_or(default_iso);
    let camera = args.camera.camera_for(&volume);
    let base = RenderSettings {
        width: args.width,
        height: args.height,
        iso,
        output_normals: true,
        ..RenderSettings::default()
    };
    base.validate()?;
    super::args::warn_if_iso_outside(&volume, iso);
    let exact = reference::render(&volume, &camera, args.width, args.height, f64::from(iso))?;
    let ctx = Context::new(&ContextOptions::from_env())?;
    let mut renderer = Renderer::new(&ctx)?;
    renderer.set_tile_culling(super::tile_culling_from_env());
    renderer.set_volume(&volume)?;
    let voxel = f64::from(volume.spacing.iter().cloned().fold(f32::INFINITY, f32::min));
    let mut rows = Vec::new();
    for method in Method::ALL {
        let counts: Vec<u32> = if method.uses_bisections() {
            args.bisections.clone()
        } else {
            vec![0]
        };
        for n in counts {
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
    }
    println!(
        "{} at iso {iso}, {}x{}, {} reference hits, on {}",
        volume.name,
        args.width,
        args.height,
        exact.hit_count(),
        ctx.info().describe()
    );
    print!("{}", accuracy::format_table(&rows));
    if let Some(path) = &args.json {
        write_atomically(path, |p| {
            Ok(std::fs::write(p, serde_json::to_string_pretty(&rows)?)?)
        })?;
    }
    Ok(())
}
