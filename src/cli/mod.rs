//! The `isocast` command line (feature `cli`): its flags, subcommands and error reporting.
//! The binary is `main` around [`parse`] and [`run`]; tests drive it as a process.

mod args;
mod bench;
mod bench_series;
#[cfg(feature = "mpi")]
mod distributed;
mod output;
mod series;
mod stdout;
mod values;
#[cfg(feature = "view")]
pub mod view;

use std::path::PathBuf;
use stdout::sayln;

use anyhow::{bail, Context as _, Result};
use clap::{Parser, Subcommand};

pub use args::{
    CameraArgs, LightArg, Pair, PixelArg, RawFileArgs, Rgba, ShadingArgs, Switch, Triple,
    VolumeArgs,
};
pub use output::{write_atomically, OutputPolicy};
pub use stdout::is_broken_pipe;

use crate::render::{Camera, Renderer};
use crate::vk::{list_devices, Context, ContextOptions};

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

/// Options of `isocast render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Which volume to load.
    #[command(flatten)]
    pub volume: VolumeArgs,
    /// Where the camera is.
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Iso value, method, shading and image size.
    #[command(flatten)]
    pub shading: ShadingArgs,
    /// Output PNG (with --orbit, frames go to OUT_0000.png, OUT_0001.png, …).
    #[arg(long, default_value = "isocast.png")]
    pub out: PathBuf,
    /// Also write the per-pixel hit distance: HxW float32 .npy, or .exr (+inf = miss).
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Also write the unit gradient direction per pixel as an HxWx3 float32 .npy.
    #[arg(long = "normals-out")]
    pub normals_out: Option<PathBuf>,
    /// Render N frames of a turntable around the volume instead of one view.
    #[arg(long)]
    pub orbit: Option<u32>,
    /// The step of a time series to render (from 0), or `all`: an image per step,
    /// OUT_t0000.png, OUT_t0001.png, … (with --orbit, OUT_t0000_0000.png, …). The series
    /// is a 4D NIfTI or NRRD, a file sequence (`--volume 'step_*.nrrd'`, sorted
    /// naturally) or a multi-phase DICOM series; the next step is read while one renders.
    #[arg(long, value_name = "T|all")]
    pub time: Option<series::TimeArg>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
    /// Print the frame's timings and settings as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Print what pixel X,Y (row 0 at the top) hits first as JSON on stdout: world
    /// position, depth, interpolated value, normal, and which surface or cap (with
    /// --json, as each frame's "pick").
    #[arg(long, value_name = "X,Y")]
    pub pick: Option<PixelArg>,
    /// Sort-last rendering over MPI (feature `mpi`; run under `mpirun -np N`): each rank
    /// stores and renders one part of a k-d split of the volume (bricks of --brick-cells,
    /// default the largest of 32, 16, 8, 4 that gives each rank one), and rank 0 writes
    /// the composited image: opaque surfaces by nearest depth, transparent ones front to
    /// back in view order. One frame.
    #[arg(long)]
    pub distributed: bool,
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
        Command::Render(args) => render(args),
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

/// Writes a frame's depth to `path`: OpenEXR for `.exr`, else NumPy.
fn write_depth(frame: &crate::render::Frame, path: &std::path::Path) -> Result<()> {
    let exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    write_atomically(path, |p| {
        if exr {
            frame.save_depth_exr(p)?;
        } else {
            frame.save_depth_npy(p)?;
        }
        Ok(())
    })
}

/// Refuses an output whose extension names no format isocast writes.
fn check_output_extensions(outputs: &[PathBuf]) -> Result<()> {
    for path in outputs.iter().filter_map(|p| p.extension()) {
        let ext = path.to_string_lossy().to_ascii_lowercase();
        if !matches!(ext.as_str(), "png" | "npy" | "exr") {
            bail!("output extension .{ext} is not supported (png for images, npy or exr for depth, npy for normals)");
        }
    }
    Ok(())
}

fn render(args: RenderArgs) -> Result<()> {
    if args.distributed && args.time.is_some() {
        bail!("--distributed renders one still volume: it does not take --time");
    }
    if args.distributed {
        #[cfg(feature = "mpi")]
        return distributed::render(args);
        #[cfg(not(feature = "mpi"))]
        bail!("--distributed needs isocast built with the `mpi` feature (cargo build --release --features mpi; Open MPI and libclang: README, distributed rendering)");
    }
    let policy = OutputPolicy { force: args.force };
    let frames = args.orbit.unwrap_or(1);
    if args.orbit == Some(0) {
        bail!("--orbit needs at least 1 frame");
    }
    // A series opens before the outputs are named: `--time all` numbers them by step.
    let series = match args.time {
        Some(time) => {
            let series = args.volume.load_series()?;
            let steps = time.steps(series.len())?;
            Some((series, steps, time == series::TimeArg::All))
        }
        None => {
            if args
                .volume
                .volume
                .as_deref()
                .is_some_and(series::is_pattern)
            {
                bail!("--volume with * or ? is a file sequence: pick a step with --time T, or --time all");
            }
            None
        }
    };
    let steps: Vec<Option<usize>> = match &series {
        Some((_, steps, _)) => steps.iter().map(|&t| Some(t)).collect(),
        None => vec![None],
    };
    let numbered_steps = series.as_ref().is_some_and(|(_, _, all)| *all);
    let name = |path: &PathBuf, step: Option<usize>, i: u32| {
        series::frame_name(path, step.filter(|_| numbered_steps), args.orbit.map(|_| i))
    };
    let mut outputs = Vec::new();
    for &step in &steps {
        for i in 0..frames {
            outputs.push(name(&args.out, step, i));
            outputs.extend(args.depth.as_ref().map(|p| name(p, step, i)));
            outputs.extend(args.normals_out.as_ref().map(|p| name(p, step, i)));
        }
    }
    check_output_extensions(&outputs)?;
    policy.check(&outputs)?;
    let (volume, default_iso) = match &series {
        // The first step rendered stands for the series: its iso value, camera and name.
        Some((series, steps, _)) => (
            crate::render::series::read_step(series, steps[0])?,
            args::DefaultIso::NONE,
        ),
        None => args.volume.load()?,
    };
    let mut settings = args.shading.settings(|| default_iso.for_volume(&volume))?;
    settings.output_normals = args.normals_out.is_some();
    if let Some(PixelArg([x, y])) = args.pick {
        if x >= settings.width || y >= settings.height {
            bail!(
                "--pick {x},{y} is outside the {}x{} image",
                settings.width,
                settings.height
            );
        }
    }
    let camera = args.camera.camera_for(&volume);
    let ctx = Context::new(&ContextOptions::from_env())?;
    let mut renderer = Renderer::new(&ctx)?;
    renderer.set_tile_culling(tile_culling_from_env());
    let mut player = series.map(|(series, _, _)| {
        crate::render::SeriesPlayer::new(series, args.volume.volume_options())
    });
    let mut stats = match &mut player {
        Some(_) => None,
        None => Some(
            renderer
                .set_volume_with(&volume, &args.volume.volume_options())
                .with_context(|| format!("uploading {}", volume.name))?,
        ),
    };
    let (volume_name, dims, spacing) = (volume.name.clone(), volume.dims, volume.spacing);
    // A series' steps are read by its player; the one read here is not kept.
    drop(volume);
    let interrupted = output::interrupt_flag();
    let total = frames * steps.len() as u32;
    let bar = (total > 1).then(|| indicatif::ProgressBar::new(u64::from(total)));
    let mut records = Vec::new();
    for (n, (step, i)) in steps
        .iter()
        .flat_map(|&step| (0..frames).map(move |i| (step, i)))
        .enumerate()
    {
        if interrupted.load(std::sync::atomic::Ordering::SeqCst) {
            bail!("interrupted after {n} of {total} frames (every file written is complete)");
        }
        let mut step_change = None;
        if let (Some(player), Some(t)) = (&mut player, step) {
            if player.time() != Some(t) {
                let change = player
                    .set_time(&mut renderer, t)
                    .with_context(|| format!("uploading step {t} of {volume_name}"))?;
                if let Some(upload) = change.upload {
                    if stats.is_none() {
                        for surface in settings.surface_list() {
                            args::warn_if_iso_outside(upload.value_range, surface.iso);
                        }
                    }
                    stats = Some(upload);
                }
                step_change = Some(change);
            }
        } else if n == 0 {
            for surface in settings.surface_list() {
                args::warn_if_iso_outside(stats.expect("uploaded").value_range, surface.iso);
            }
        }
        let view = match args.orbit {
            // Turn the eye around the look-at point about the up axis.
            Some(n) => {
                let angle = 2.0 * std::f32::consts::PI * i as f32 / n as f32;
                let axis = camera.up.normalize();
                let rotation = glam::Quat::from_axis_angle(axis, angle);
                Camera {
                    eye: camera.look_at + rotation * (camera.eye - camera.look_at),
                    ..camera
                }
            }
            None => camera,
        };
        let frame = renderer.render(&view, &settings)?;
        let out = name(&args.out, step, i);
        write_atomically(&out, |path| Ok(frame.save_png(path)?))?;
        if let Some(depth) = &args.depth {
            write_depth(&frame, &name(depth, step, i))?;
        }
        if let Some(normals) = &args.normals_out {
            write_atomically(&name(normals, step, i), |p| Ok(frame.save_normals_npy(p)?))?;
        }
        let pick = match args.pick {
            Some(PixelArg(pixel)) => Some(renderer.pick(&view, &settings, pixel)?),
            None => None,
        };
        if let (Some(pick), false) = (&pick, args.json) {
            sayln!("{}", serde_json::to_string(pick)?)?;
        }
        let mut record = serde_json::json!({
            "out": out,
            "gpu_ms": frame.gpu_time.map(|d| d.as_secs_f64() * 1e3),
            "wall_ms": frame.wall_time.as_secs_f64() * 1e3,
            "hits": frame.hit_count(),
            "eye": view.eye.to_array(),
        });
        if let Some(pick) = pick {
            record["pick"] = serde_json::to_value(pick)?;
        }
        if let Some(t) = step {
            record["step"] = t.into();
        }
        if let Some(change) = step_change {
            record["step_change"] = serde_json::to_value(change)?;
        }
        records.push(record);
        if let Some(bar) = &bar {
            bar.inc(1);
        }
        if !args.json {
            match frame.gpu_time {
                Some(d) => eprintln!(
                    "wrote {} ({}x{}, {} hits) — GPU {:.2} ms on {}",
                    out.display(),
                    frame.width,
                    frame.height,
                    frame.hit_count(),
                    d.as_secs_f64() * 1e3,
                    ctx.info().describe()
                ),
                None => eprintln!(
                    "wrote {} — no GPU timestamps on {}",
                    out.display(),
                    ctx.info().describe()
                ),
            }
        }
        if frame.hit_count() == 0 {
            let isos: Vec<f32> = settings.surface_list().iter().map(|s| s.iso).collect();
            eprintln!("warning: no ray hit a surface at iso {isos:?}");
        }
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    if args.json {
        let record = serde_json::json!({
            "volume": volume_name,
            "dims": dims,
            "spacing": spacing,
            "iso": settings.surfaces.is_empty().then_some(settings.iso),
            "surfaces": settings.surface_list(),
            "clip_planes": settings.clip.planes(),
            "crop": settings.clip.crop(),
            "caps": settings.clip.caps,
            "method": settings.method,
            "bisections": settings.bisections,
            "normals": settings.normals,
            // Bricks are always filtered in software.
            "filter": if stats.is_some_and(|s| s.bricks.is_some()) { crate::Filter::Software } else { settings.filter },
            "upload": stats,
            "range_test": settings.range_test,
            "skipping": settings.skipping,
            "width": settings.width,
            "height": settings.height,
            "fov": camera.fov_y_deg,
            "device": ctx.info().name,
            "driver": ctx.info().driver,
            "frames": records,
        });
        sayln!("{}", serde_json::to_string_pretty(&record)?)?;
    }
    Ok(())
}

/// `ISOCAST_NO_TILES=1` dispatches the traced box's whole rectangle instead of the culled
/// pixel blocks (for A/B runs); read once per command.
pub(crate) fn tile_culling_from_env() -> bool {
    std::env::var_os("ISOCAST_NO_TILES").is_none()
}
