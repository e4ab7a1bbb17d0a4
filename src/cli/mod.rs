//! Command-line front end, kept in the library so tests and benches share its parsing.

mod args;
mod bench;
mod output;

use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use clap::{Parser, Subcommand};

pub use args::{CameraArgs, ShadingArgs, VolumeArgs};
pub use output::{write_atomically, OutputPolicy};

use crate::render::Renderer;
use crate::vk::{list_devices, Context, ContextOptions};

#[derive(Parser, Debug)]
#[command(name = "isocast", version, about = "Isosurface ray casting of 3D volumes in Vulkan compute shaders")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render an isosurface to a PNG.
    #[command(after_help = "Example:\n  isocast render --builtin marschner-lobb --iso 0.5 --method parker --bisections 20 --out ml.png")]
    Render(RenderArgs),
    /// Compare every method, bisection count and normal scheme with the float64 reference.
    #[command(after_help = "Example:\n  isocast accuracy --builtin marschner-lobb --width 500 --height 500 --json ml.json")]
    Accuracy(bench::AccuracyArgs),
    /// GPU time across datasets, methods and bisection counts (the paper's Table I / Figure 4).
    #[command(after_help = "Example:\n  isocast bench --quick --plot fig4.png --json lavapipe.json")]
    Bench(bench::BenchArgs),
    /// List the Vulkan devices (ISOCAST_DEVICE=<index|name> picks one).
    #[command(after_help = "Example:\n  isocast devices")]
    Devices,
}

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    #[command(flatten)]
    pub camera: CameraArgs,
    #[command(flatten)]
    pub shading: ShadingArgs,
    /// Output PNG.
    #[arg(long, default_value = "isocast.png")]
    pub out: PathBuf,
    /// Also write the per-pixel hit distance as an HxW float32 .npy (+inf = miss).
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
    /// Print the frame's timings and settings as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(args) => render(args),
        Command::Devices => devices(),
        Command::Accuracy(args) => bench::accuracy(args),
        Command::Bench(args) => bench::bench(args),
    }
}

fn devices() -> Result<()> {
    let devices = list_devices()?;
    for d in devices {
        println!(
            "{}: {} — {}, Vulkan {}.{}, timestamps {} bits, subTexelPrecisionBits {}, maxImageDimension3D {}",
            d.index,
            d.name,
            crate::vk::context::type_name(d.device_type),
            ash::vk::api_version_major(d.api_version),
            ash::vk::api_version_minor(d.api_version),
            d.timestamp_valid_bits,
            d.sub_texel_precision_bits,
            d.max_image_dimension_3d
        );
    }
    Ok(())
}

fn render(args: RenderArgs) -> Result<()> {
    let policy = OutputPolicy { force: args.force };
    let mut outputs = vec![args.out.clone()];
    outputs.extend(args.depth.clone());
    policy.check(&outputs)?;
    let (volume, default_iso) = args.volume.load()?;
    let settings = args.shading.settings(default_iso)?;
    let camera = args.camera.camera(volume.extent())?;
    let ctx = Context::new(&ContextOptions::from_env())?;
    let mut renderer = Renderer::new(&ctx)?;
    renderer.set_volume(&volume).with_context(|| format!("uploading {}", volume.name))?;
    args::warn_if_iso_outside(&volume, settings.iso);
    let frame = renderer.render(&camera, &settings)?;
    write_atomically(&args.out, |path| Ok(frame.save_png(path)?))?;
    if let Some(depth) = &args.depth {
        write_atomically(depth, |path| Ok(frame.save_depth_npy(path)?))?;
    }
    let gpu_ms = frame.gpu_time.map(|d| d.as_secs_f64() * 1e3);
    if args.json {
        let record = serde_json::json!({
            "volume": volume.name,
            "dims": volume.dims,
            "iso": settings.iso,
            "method": settings.method,
            "bisections": settings.bisections,
            "normals": settings.normals,
            "skipping": settings.skipping,
            "width": settings.width,
            "height": settings.height,
            "gpu_ms": gpu_ms,
            "wall_ms": frame.wall_time.as_secs_f64() * 1e3,
            "hits": frame.hit_count(),
            "device": ctx.info().name,
            "driver": ctx.info().driver,
            "out": args.out,
        });
        println!("{}", serde_json::to_string_pretty(&record)?);
    } else {
        match gpu_ms {
            Some(ms) => eprintln!(
                "wrote {} ({}x{}, {} hits) — GPU {ms:.2} ms on {}",
                args.out.display(),
                frame.width,
                frame.height,
                frame.hit_count(),
                ctx.info().describe()
            ),
            None => eprintln!("wrote {} — no GPU timestamps on {}", args.out.display(), ctx.info().describe()),
        }
    }
    if frame.hit_count() == 0 && settings.iso.is_finite() {
        log::warn!("no ray hit the surface at iso {}", settings.iso);
    }
    Ok(())
}

/// Parses `"x,y,z"`.
pub fn parse_triple(text: &str) -> Result<[f32; 3]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("'{text}' is not three comma-separated numbers");
    }
    let mut out = [0f32; 3];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p.parse().with_context(|| format!("'{p}' in '{text}' is not a number"))?;
        if !o.is_finite() {
            bail!("'{p}' in '{text}' is not finite");
        }
    }
    Ok(out)
}
