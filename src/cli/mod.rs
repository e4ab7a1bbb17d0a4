//! The `isocast` command line (feature `cli`): its flags, subcommands and error reporting.
//! The binary is `main` around [`parse`] and [`run`]; tests drive it as a process.

mod args;
mod bench;
mod bench_series;
#[cfg(feature = "mpi")]
mod distributed;
mod output;
mod render;
mod series;
mod stdout;
mod values;
#[cfg(feature = "view")]
pub mod view;

use std::path::PathBuf;
use stdout::sayln;

use anyhow::{bail, Result};
use clap::{Parser, Subcommand};

pub use args::{
    CameraArgs, LightArg, Pair, PixelArg, RawFileArgs, Rgba, ShadingArgs, Switch, Triple,
    VolumeArgs,
};
pub use output::{write_atomically, OutputPolicy};
use render::tile_culling_from_env;
pub use render::RenderArgs;
#[cfg(feature = "mpi")]
use render::{check_output_extensions, write_depth};
pub use stdout::is_broken_pipe;

use crate::vk::list_devices;

/// The `isocast` command line.
#[derive(Parser, Debug)]
#[command(
    name = "isocast",
    version,
    about = "Isosurface ray casting of 3D volumes in Vulkan compute shaders"
)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The `isocast` subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render an isosurface to a PNG.
    #[command(
        after_help = "Example:\n  isocast render --builtin marschner-lobb --iso 0.5 --method parker --bisections 20 --out ml.png"
    )]
    Render(RenderArgs),
    /// Compare every method, bisection count and normal scheme with the float64 reference.
    #[command(
        after_help = "Example:\n  isocast accuracy --builtin marschner-lobb --width 500 --height 500 --json ml.json"
    )]
    Accuracy(bench::AccuracyArgs),
    /// GPU time across datasets, methods and bisection counts (the paper's Table I / Figure 4).
    #[command(
        after_help = "Example:\n  isocast bench --quick --plot fig4.png --json lavapipe.json"
    )]
    Bench(bench::BenchArgs),
    /// Describe a volume file: dims, type, spacing, value range, histogram, a suggested iso.
    #[command(
        after_help = "Example:\n  isocast info ../shared/datasets/bonsai_256x256x256_uint8.raw"
    )]
    Info(InfoArgs),
    /// List the Vulkan devices (ISOCAST_DEVICE=<index|name> picks one).
    #[command(after_help = "Example:\n  isocast devices")]
    Devices,
    /// Open a window onto a volume: orbit, pan and zoom with the mouse, change the iso value,
    /// method and bisections with keys (README: the viewer).
    #[cfg(feature = "view")]
    #[command(
        after_help = "Example:\n  isocast view --builtin bucky\n  isocast view --builtin sphere --quads --frames 300 --camera-path '-60,25;30,40,0.8' --screenshot view.png"
    )]
    View(view::ViewArgs),
}

/// Parses the process's arguments. `--help` and `--version` print and exit 0, and a bare
/// `isocast` prints the help and exits 2, as clap does; any other bad argument comes back
/// as one line (without "error: ") for the caller to report with exit status 1, like every
/// other error.
pub fn parse() -> std::result::Result<Cli, String> {
    match Cli::try_parse() {
        Ok(cli) => Ok(cli),
        Err(e)
            if !e.use_stderr()
                || e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
        {
            e.exit()
        }
        Err(e) => Err(one_line(&e)),
    }
}

/// A clap error on one line: its message, possible values and tips, without the usage.
fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information")
        })
        .collect();
    lines.join(" ").trim_start_matches("error: ").to_string()
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(args) => render::render(args),
        Command::Devices => devices(),
        Command::Info(args) => info(args),
        Command::Accuracy(args) => bench::accuracy(args),
        Command::Bench(args) => bench::bench(args),
        #[cfg(feature = "view")]
        Command::View(args) => view::run(args),
    }
}

/// Options of `isocast info`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// The volume file (or `--volume FILE`, as the other subcommands take it).
    #[arg(
        value_name = "FILE",
        required_unless_present = "volume",
        conflicts_with = "volume"
    )]
    pub file: Option<PathBuf>,
    /// The volume file.
    #[arg(long, value_name = "FILE")]
    pub volume: Option<PathBuf>,
    /// How to read a raw file.
    #[command(flatten)]
    pub raw: args::RawFileArgs,
    /// The DICOM Series Instance UID to read where the folder holds several series.
    #[arg(long)]
    pub series: Option<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

fn info(args: InfoArgs) -> Result<()> {
    let Some(file) = args.file.as_ref().or(args.volume.as_ref()) else {
        bail!("isocast info needs a volume file: isocast info FILE, or --volume FILE");
    };
    let (volume, steps) =
        series::info_volume(file, &args.raw.raw_options(), args.series.as_deref())?;
    let summary = crate::volume::stats::summarize(&volume, 16);
    let labels: Option<Vec<String>> = steps
        .as_ref()
        .map(|s| (0..s.len()).map(|t| s.step_label(t)).collect());
    let affine = volume.world.rows();
    let storage = gpu_storage(&volume);
    let streamed = matches!(volume.data, crate::volume::VoxelData::File(_));
    if args.json {
        let record = serde_json::json!({
            "file": file, "dims": volume.dims, "type": volume.voxel_type().name(), "spacing": volume.spacing,
            "space": volume.world.space.name(), "index_to_world": affine,
            "min": summary.min, "max": summary.max, "histogram": summary.histogram, "suggested_iso": summary.suggested_iso,
            "steps": labels, "step_seconds": steps.as_ref().and_then(|s| s.step_seconds()),
            "streamed": streamed, "gpu_storage": storage.as_ref().map(|(device, layout, bytes)| serde_json::json!({
                "device": device, "bricks": layout, "bytes": bytes,
            })),
        });
        sayln!("{}", serde_json::to_string_pretty(&record)?)?;
        return Ok(());
    }
    sayln!("{}", file.display())?;
    if let (Some(series), Some(labels)) = (&steps, &labels) {
        let every = series
            .step_seconds()
            .map_or(String::new(), |s| format!(", {:.1} ms apart", s * 1e3));
        sayln!(
            "  steps    {} ({}{every}; the statistics below are step 0's)",
            labels.len(),
            series.name()
        )?;
        for (t, label) in labels.iter().enumerate() {
            sayln!("    {t:>4}  {label}")?;
        }
    }
    sayln!(
        "  dims     {} x {} x {} ({} samples)",
        volume.dims[0],
        volume.dims[1],
        volume.dims[2],
        volume.sample_count()
    )?;
    sayln!(
        "  type     {}{}",
        volume.voxel_type().name(),
        if streamed {
            " (read from the file while uploading)"
        } else {
            ""
        }
    )?;
    sayln!(
        "  spacing  {} {} {}",
        volume.spacing[0],
        volume.spacing[1],
        volume.spacing[2]
    )?;
    sayln!(
        "  world    {} (index to world, rows of [direction x spacing | origin]):",
        volume.world.space.name()
    )?;
    for row in affine {
        sayln!(
            "           [{:>11.6} {:>11.6} {:>11.6} | {:>12.4}]",
            row[0],
            row[1],
            row[2],
            row[3]
        )?;
    }
    sayln!("  range    [{}, {}]", summary.min, summary.max)?;
    let peak = summary.histogram.iter().copied().max().unwrap_or(1).max(1);
    let bin = (summary.max - summary.min) / summary.histogram.len() as f64;
    for (i, &c) in summary.histogram.iter().enumerate() {
        let bar = "#".repeat(((c as f64 / peak as f64) * 40.0).ceil() as usize);
        sayln!("  {:>12.2} {:>10} {bar}", summary.min + bin * i as f64, c)?;
    }
    sayln!(
        "  suggested iso {:.2} (Otsu threshold)",
        summary.suggested_iso
    )?;
    match storage {
        Some((device, None, bytes)) => sayln!("  on GPU   one 3D image, {bytes} bytes ({device})")?,
        Some((device, Some(layout), bytes)) => sayln!(
            "  on GPU   {} bricks ({} x {} x {}) of {} x {} x {} cells, {bytes} bytes ({device})",
            layout.count(),
            layout.grid[0],
            layout.grid[1],
            layout.grid[2],
            layout.brick_cells[0],
            layout.brick_cells[1],
            layout.brick_cells[2]
        )?,
        None => sayln!("  on GPU   (no Vulkan device to ask)")?,
    }
    Ok(())
}

/// How the default device would store `volume` (`render::bricks::storage_layout`): its
/// name, the brick layout (`None`: one image) and the bytes; `None` without a device.
fn gpu_storage(
    volume: &crate::volume::Volume,
) -> Option<(
    String,
    Option<crate::render::gpu_volume::bricks::BrickLayout>,
    u64,
)> {
    let infos = list_devices().ok()?;
    let wanted = std::env::var("ISOCAST_DEVICE").ok();
    let index = crate::vk::adapter::pick(&infos, wanted.as_deref()).ok()?;
    let info = infos.into_iter().find(|d| d.index == index)?;
    let encoding = volume.encoding();
    let options = crate::render::VolumeOptions::default();
    let layout = crate::render::gpu_volume::bricks::storage_layout(
        volume.dims,
        volume.voxel_type(),
        &options,
        &info,
    )
    .ok()?;
    let bytes = match &layout {
        Some(l) => l.bytes(),
        None => volume.sample_count() as u64 * encoding.texel_bytes,
    };
    Some((info.describe(), layout, bytes))
}

fn devices() -> Result<()> {
    let devices = list_devices()?;
    for d in devices {
        sayln!(
            "{}: {} — {}, Vulkan {}.{}, timestamps {} bits, subTexelPrecisionBits {}, maxImageDimension3D {}",
            d.index,
            d.name,
            crate::vk::conv::type_name(d.device_type),
            ash::vk::api_version_major(d.api_version),
            ash::vk::api_version_minor(d.api_version),
            d.timestamp_valid_bits,
            d.sub_texel_precision_bits,
            d.max_image_dimension_3d
        )?;
    }
    Ok(())
}

/// An error and its causes on one line, each cause once: a library error that shows its
/// source in its own message (`Error::Io`) is not followed by the source again.
pub fn error_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !line.ends_with(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
    }
    line
}
