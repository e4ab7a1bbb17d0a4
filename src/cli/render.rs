//! `isocast render`: its flags, and one view, an orbit, or the steps of a time series
//! rendered to images (depth and normals beside them on request).

use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};

use super::args::{self, CameraArgs, PixelArg, ShadingArgs, VolumeArgs};
use super::output::{self, write_atomically, OutputPolicy};
use super::series;
use super::stdout::sayln;
use crate::render::{Camera, Renderer};
use crate::vk::{Context, ContextOptions};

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

/// Writes a frame's depth to `path`: OpenEXR for `.exr`, else NumPy.
pub(crate) fn write_depth(frame: &crate::render::Frame, path: &std::path::Path) -> Result<()> {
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
pub(crate) fn check_output_extensions(outputs: &[PathBuf]) -> Result<()> {
    for path in outputs.iter().filter_map(|p| p.extension()) {
        let ext = path.to_string_lossy().to_ascii_lowercase();
        if !matches!(ext.as_str(), "png" | "npy" | "exr") {
            bail!("output extension .{ext} is not supported (png for images, npy or exr for depth, npy for normals)");
        }
    }
    Ok(())
}

pub fn render(args: RenderArgs) -> Result<()> {
    if args.distributed && args.time.is_some() {
        bail!("--distributed renders one still volume: it does not take --time");
    }
    if args.distributed {
        #[cfg(feature = "mpi")]
        return super::distributed::render(args);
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
        let called = std::time::Instant::now();
        let frame = renderer.render(&view, &settings)?;
        // What a host waits for a frame: planning (culling, a new iso value's levels),
        // the submission and the readback.
        let frame_ms = called.elapsed().as_secs_f64() * 1e3;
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
            "frame_ms": frame_ms,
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
