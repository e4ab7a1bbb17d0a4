//! `isocast render --distributed` (feature `mpi`): sort-last rendering over MPI. Rank r of
//! N holds part r of a k-d split of the volume (render/parts.rs: its bricks and their
//! neighbours, read from the file and uploaded on their own), ray casts it for the whole
//! camera, and the ranks' colour and depth are composited by nearest depth in a binary
//! tree onto rank 0, which writes the outputs. Opaque surfaces: the parts' nearest hits
//! are the whole volume's, byte for byte. Transparent ones: the ranks' premultiplied
//! colours composite front to back in the split's view order (within 1/255).

use crate::cli::stdout::sayln;
use std::time::Instant;

use anyhow::{anyhow, bail, Result};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

use super::output::{write_atomically, OutputPolicy};
use super::{tile_culling_from_env, RenderArgs};
use crate::render::sort_last::{
    composite_behind, keep_nearest, keep_nearest_depth, over_background,
};
use crate::render::{Frame, Renderer, VolumePart};
use crate::vk::{list_devices, Context, ContextOptions};

const ROOT: i32 = 0;

/// Cells per brick edge of the parts when `--brick-cells` is not given: halved (down to
/// 4) until the volume has a brick per rank.
const DEFAULT_PART_BRICK_CELLS: u32 = 32;

/// One rank's figures, gathered on rank 0 (f64s, so one gather carries them).
#[derive(Clone, Copy, Debug, Default)]
struct RankFigures {
    device_index: f64,
    stored_bytes: f64,
    file_bytes_read: f64,
    render_gpu_ms: f64,
    render_wall_ms: f64,
    composite_ms: f64,
    bytes_sent: f64,
    peak_rss_bytes: f64,
}

const FIGURES: usize = 8;

impl RankFigures {
    fn to_array(self) -> [f64; FIGURES] {
        [
            self.device_index,
            self.stored_bytes,
            self.file_bytes_read,
            self.render_gpu_ms,
            self.render_wall_ms,
            self.composite_ms,
            self.bytes_sent,
            self.peak_rss_bytes,
        ]
    }

    fn from_slice(v: &[f64]) -> Self {
        Self {
            device_index: v[0],
            stored_bytes: v[1],
            file_bytes_read: v[2],
            render_gpu_ms: v[3],
            render_wall_ms: v[4],
            composite_ms: v[5],
            bytes_sent: v[6],
            peak_rss_bytes: v[7],
        }
    }
}

/// Runs one distributed frame. A rank that fails ends the job: every phase closes with
/// all ranks agreeing whether each succeeded, rank 0 reports the failures, and every rank
/// exits 1 (the others without a message of their own).
pub(super) fn render(mut args: RenderArgs) -> Result<()> {
    let universe = mpi::initialize().ok_or_else(|| anyhow!("MPI was initialized already"))?;
    // A panicking rank would finalize MPI on unwinding and leave the others in a
    // collective: it aborts the job instead, after the panic's message.
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        report(info);
        SimpleCommunicator::world().abort(101);
    }));
    let world = universe.world();
    let outcome = run(&world, &mut args);
    if let (Err(e), ROOT) = (&outcome, world.rank()) {
        eprintln!("error: {}", super::error_line(e));
    }
    // No rank exits before rank 0 has reported: mpirun ends the whole job at the first
    // non-zero exit. (Every rank gets here: a failure before this point is agreed on by
    // all ranks, and one after it, writing the outputs, is rank 0's alone.)
    world.barrier();
    if outcome.is_err() {
        drop(universe);
        std::process::exit(1);
    }
    Ok(())
}

fn run(world: &SimpleCommunicator, args: &mut RenderArgs) -> Result<()> {
    let (rank, size) = (world.rank(), world.size());
    let prepared = agree(world, prepare(world, args), "loading the parts")?;
    // The ranks must render the same frame of the same volume (an MPMD launch can give
    // them different flags): checked before any frame is exchanged.
    let shape = [
        prepared.settings.width,
        prepared.settings.height,
        prepared.dims[0],
        prepared.dims[1],
        prepared.dims[2],
    ];
    let mut shapes = vec![[0u32; 5]; size as usize];
    world.all_gather_into(&shape[..], &mut shapes.as_flattened_mut()[..]);
    if let Some(r) = shapes.iter().position(|s| *s != shape) {
        bail!(
            "ranks disagree on the frame or volume: rank {rank} has {}x{} pixels of {:?} samples, rank {r} {}x{} of {:?}",
            shape[0], shape[1], &shape[2..], shapes[r][0], shapes[r][1], &shapes[r][2..]
        );
    }
    let Prepared {
        ctx,
        mut renderer,
        parts,
        camera,
        settings,
        stored_bytes,
        file_bytes_read,
        device_index,
        volume_name,
        dims,
        view_order,
    } = prepared;
    let started = Instant::now();
    let frame = renderer
        .render(&camera, &settings)
        .map_err(anyhow::Error::from);
    let render_wall = started.elapsed();
    let mut frame = agree(world, frame, "rendering")?;
    let started = Instant::now();
    let sent = match &view_order {
        None => composite_onto_root(world, &mut frame),
        Some(order) => composite_in_order_onto_root(world, order, &mut frame, settings.background),
    };
    let composite = started.elapsed();
    let bytes_sent = agree(world, sent, "compositing")?;
    let figures = RankFigures {
        device_index: device_index as f64,
        stored_bytes: stored_bytes as f64,
        file_bytes_read: file_bytes_read as f64,
        render_gpu_ms: frame.gpu_time.map_or(f64::NAN, |d| d.as_secs_f64() * 1e3),
        render_wall_ms: render_wall.as_secs_f64() * 1e3,
        composite_ms: composite.as_secs_f64() * 1e3,
        bytes_sent: bytes_sent as f64,
        peak_rss_bytes: peak_rss_bytes().unwrap_or(f64::NAN),
    };
    let root = world.process_at_rank(ROOT);
    if rank != ROOT {
        root.gather_into(&figures.to_array()[..]);
        return Ok(());
    }
    let mut all = vec![0f64; FIGURES * size as usize];
    root.gather_into_root(&figures.to_array()[..], &mut all[..]);
    let figures: Vec<RankFigures> = all.chunks(FIGURES).map(RankFigures::from_slice).collect();
    write_atomically(&args.out, |path| Ok(frame.save_png(path)?))?;
    if let Some(depth) = &args.depth {
        super::write_depth(&frame, depth)?;
    }
    let composite_ms = figures.iter().map(|f| f.composite_ms).fold(0.0, f64::max);
    if args.json {
        let ranks: Vec<serde_json::Value> = figures
            .iter()
            .zip(&parts)
            .enumerate()
            .map(|(r, (f, part))| {
                serde_json::json!({
                    "rank": r,
                    "cells": [part.lo, part.hi],
                    "device_index": f.device_index as u64,
                    "stored_bytes": f.stored_bytes as u64,
                    "file_bytes_read": f.file_bytes_read as u64,
                    "render_gpu_ms": finite(f.render_gpu_ms),
                    "render_wall_ms": f.render_wall_ms,
                    "composite_ms": f.composite_ms,
                    "bytes_sent": f.bytes_sent as u64,
                    "peak_rss_bytes": finite(f.peak_rss_bytes).map(|b| b as u64),
                })
            })
            .collect();
        let record = serde_json::json!({
            "volume": volume_name,
            "dims": dims,
            "out": args.out,
            "ranks": size,
            "brick_cells": parts[0].brick_cells,
            "surfaces": settings.surface_list(),
            "method": settings.method,
            "bisections": settings.bisections,
            "normals": settings.normals,
            "filter": crate::Filter::Software,
            "width": settings.width,
            "height": settings.height,
            "hits": frame.hit_count(),
            "composite_ms": composite_ms,
            "device": ctx.info().name,
            "parts": ranks,
        });
        sayln!("{}", serde_json::to_string_pretty(&record)?)?;
    } else {
        let slowest = figures.iter().map(|f| f.render_wall_ms).fold(0.0, f64::max);
        eprintln!(
            "wrote {} ({}x{}, {} hits) — {size} ranks, slowest render {slowest:.2} ms, compositing {composite_ms:.2} ms (rank 0: {})",
            args.out.display(),
            frame.width,
            frame.height,
            frame.hit_count(),
            ctx.info().describe()
        );
    }
    Ok(())
}

/// What each rank holds before the frame.
struct Prepared {
    ctx: Context,
    renderer: Renderer,
    parts: Vec<VolumePart>,
    camera: crate::render::Camera,
    settings: crate::render::RenderSettings,
    stored_bytes: u64,
    /// Bytes read from the volume's file (samples left in their file only).
    file_bytes_read: u64,
    device_index: usize,
    volume_name: String,
    dims: [u32; 3],
    /// With transparent surfaces: the ranks front to back from the eye (their colours
    /// composite in this order); `None`: opaque, the nearest hit wins.
    view_order: Option<Vec<usize>>,
}

fn prepare(world: &SimpleCommunicator, args: &mut RenderArgs) -> Result<Prepared> {
    let (rank, size) = (world.rank(), world.size());
    if args.orbit.is_some() || args.pick.is_some() || args.normals_out.is_some() {
        bail!("--distributed renders one frame of colour and depth (not --orbit, --pick or --normals-out)");
    }
    if rank == ROOT {
        let outputs: Vec<_> = std::iter::once(args.out.clone())
            .chain(args.depth.clone())
            .collect();
        super::check_output_extensions(&outputs)?;
        OutputPolicy { force: args.force }.check(&outputs)?;
    }
    // Raw samples stay in their file: each rank reads only the bricks it stores.
    args.volume.raw.stream = true;
    let (volume, default_iso) = args.volume.load()?;
    let mut settings = args.shading.settings(|| default_iso.for_volume(&volume))?;
    let transparent = settings.surface_list().iter().any(|s| !s.is_opaque());
    settings.output_premultiplied = transparent;
    let macro_cells = args
        .volume
        .volume_options()
        .macrocell_cells
        .unwrap_or_else(|| crate::render::macrocell_cells_for(volume.dims));
    let parts = split(
        volume.dims,
        size as usize,
        args.volume.brick_cells,
        macro_cells,
    )?;
    let part = parts[rank as usize];
    let camera = args.camera.camera_for(&volume);
    let mut options = ContextOptions::from_env();
    let device_index = choose_device(&mut options)?;
    let ctx = Context::new(&options)?;
    let mut renderer = Renderer::new(&ctx)?;
    renderer.set_tile_culling(tile_culling_from_env());
    let volume_options = crate::render::VolumeOptions {
        brick_cells: Some(part.brick_cells),
        part: Some(part),
        ..args.volume.volume_options()
    };
    let stats = renderer
        .set_volume_with(&volume, &volume_options)
        .map_err(|e| {
            anyhow!(
                "uploading part {:?}..{:?} of {}: {e}",
                part.lo,
                part.hi,
                volume.name
            )
        })?;
    let device_index = device_index.unwrap_or(ctx.info().index);
    Ok(Prepared {
        ctx,
        renderer,
        parts,
        camera,
        settings,
        stored_bytes: stats.image_bytes,
        file_bytes_read: match &volume.data {
            crate::VoxelData::File(f) => f.bytes_read(),
            _ => 0,
        },
        device_index,
        volume_name: volume.name.clone(),
        dims: volume.dims,
        view_order: match transparent {
            true => Some(crate::render::view_order(
                volume.dims,
                size as usize,
                part.brick_cells,
                crate::render::eye_index(&volume, &camera)?,
            )?),
            false => None,
        },
    })
}

/// The split for `ranks`: bricks of `--brick-cells`, or the largest default that gives
/// every rank at least one brick, down to the macrocell size (bricks hold whole
/// macrocells) or 4.
fn split(
    dims: [u32; 3],
    ranks: usize,
    brick_cells: Option<u32>,
    macro_cells: u32,
) -> Result<Vec<VolumePart>> {
    if let Some(cells) = brick_cells {
        return Ok(VolumePart::split(dims, ranks, cells)?);
    }
    let smallest = macro_cells.next_power_of_two().max(4);
    let mut cells = DEFAULT_PART_BRICK_CELLS.max(smallest);
    loop {
        match VolumePart::split(dims, ranks, cells) {
            Ok(parts) => return Ok(parts),
            Err(e) if cells <= smallest => return Err(e.into()),
            Err(_) => cells /= 2,
        }
    }
}

/// One device per rank on a node: without `ISOCAST_DEVICE`, the node-local rank (Open
/// MPI's `OMPI_COMM_WORLD_LOCAL_RANK`) picks among the node's GPUs in turn (all devices
/// where it has none). Returns the index chosen, `None` where the default pick stands.
fn choose_device(options: &mut ContextOptions) -> Result<Option<usize>> {
    if options.device.is_some() {
        return Ok(None);
    }
    let Some(local_rank) = std::env::var("OMPI_COMM_WORLD_LOCAL_RANK")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    else {
        return Ok(None);
    };
    let devices = list_devices()?;
    let gpus: Vec<usize> = devices
        .iter()
        .filter(|d| d.device_type != ash::vk::PhysicalDeviceType::CPU)
        .map(|d| d.index)
        .collect();
    let pool: Vec<usize> = if gpus.is_empty() {
        devices.iter().map(|d| d.index).collect()
    } else {
        gpus
    };
    let Some(&index) = pool.get(local_rank % pool.len().max(1)) else {
        bail!("no Vulkan device");
    };
    options.device = Some(index.to_string());
    Ok(Some(index))
}

/// Binary-tree depth compositing onto rank 0. In round k, each rank that is an odd
/// multiple of 2^k sends its depth and colour (8 bytes a pixel, two messages straight
/// from the frame) to the rank 2^k below, which keeps the nearer hit per pixel; a tie
/// keeps the receiver's (the lower ranks'), so the result is `composite_nearest` of the
/// frames in rank order. Every rank has the same image size (checked before), so the
/// receive buffers are sized once. Returns the bytes this rank sent.
fn composite_onto_root(world: &SimpleCommunicator, frame: &mut Frame) -> Result<u64> {
    let (rank, size) = (world.rank(), world.size());
    let pixels = frame.depth.len();
    let (mut depth, mut rgba) = (Vec::new(), Vec::new());
    let mut step = 1;
    while step < size {
        if rank % (2 * step) == step {
            let parent = world.process_at_rank(rank - step);
            parent.send(&frame.depth[..]);
            parent.send(&frame.rgba[..]);
            return Ok((4 * frame.depth.len() + frame.rgba.len()) as u64);
        }
        if rank + step < size {
            if depth.is_empty() {
                depth = vec![0f32; pixels];
                rgba = vec![0u8; 4 * pixels];
            }
            let child = world.process_at_rank(rank + step);
            child.receive_into(&mut depth[..]);
            child.receive_into(&mut rgba[..]);
            keep_nearest(&mut frame.rgba, &mut frame.depth, &rgba, &depth);
        }
        step *= 2;
    }
    Ok(0)
}

/// Front-to-back compositing of transparent parts onto rank 0: the same tree as
/// `composite_onto_root`, over positions in the view order instead of ranks, so each
/// receiver holds the parts in front of its sender's; it composites the sender's
/// premultiplied colour behind its own (16 bytes a pixel) and keeps the nearer depth (4
/// more). Position 0 then sends the result to rank 0 where it is another rank, and rank 0
/// blends the background. Returns the bytes this rank sent.
fn composite_in_order_onto_root(
    world: &SimpleCommunicator,
    order: &[usize],
    frame: &mut Frame,
    background: [f32; 4],
) -> Result<u64> {
    let rank = world.rank() as usize;
    let size = order.len();
    let position = order
        .iter()
        .position(|&r| r == rank)
        .ok_or_else(|| anyhow!("rank {rank} is not in the view order {order:?}"))?;
    let pixels = frame.depth.len();
    let mut colour: Vec<[f32; 4]> = frame
        .premultiplied
        .take()
        .ok_or_else(|| anyhow!("the frame has no premultiplied colour"))?;
    // Colours travel as the f32s they are ([f32; 4] is plain data).
    let (mut their_colour, mut their_depth) = (Vec::new(), Vec::new());
    let mut sent = 0;
    let mut step = 1;
    let mut holds_result = true;
    while step < size {
        if position % (2 * step) == step {
            let front = world.process_at_rank(order[position - step] as i32);
            front.send(bytemuck::cast_slice::<_, f32>(&colour));
            front.send(&frame.depth[..]);
            sent += (16 * colour.len() + 4 * pixels) as u64;
            holds_result = false;
            break;
        }
        if position + step < size {
            if their_depth.is_empty() {
                their_colour = vec![[0f32; 4]; pixels];
                their_depth = vec![0f32; pixels];
            }
            let behind = world.process_at_rank(order[position + step] as i32);
            behind.receive_into(bytemuck::cast_slice_mut::<_, f32>(&mut their_colour));
            behind.receive_into(&mut their_depth[..]);
            composite_behind(&mut colour, &their_colour);
            keep_nearest_depth(&mut frame.depth, &their_depth);
        }
        step *= 2;
    }
    // The result is at position 0: to rank 0 if that is another rank.
    if holds_result && order[0] != 0 {
        let root = world.process_at_rank(ROOT);
        root.send(bytemuck::cast_slice::<_, f32>(&colour));
        root.send(&frame.depth[..]);
        sent += (16 * colour.len() + 4 * pixels) as u64;
    }
    if rank == 0 {
        if order[0] != 0 {
            let first = world.process_at_rank(order[0] as i32);
            first.receive_into(bytemuck::cast_slice_mut::<_, f32>(&mut colour));
            first.receive_into(&mut frame.depth[..]);
        }
        frame.rgba = over_background(&colour, background);
    }
    Ok(sent)
}

/// Every rank passes its outcome of a phase; all learn which ranks failed (one
/// all-gather of a flag each). On a failure each failed rank sends its message to rank 0
/// and every rank returns an error, rank 0's naming each failed rank with its message.
fn agree<T>(world: &SimpleCommunicator, outcome: Result<T>, phase: &str) -> Result<T> {
    let failed = u8::from(outcome.is_err());
    let mut flags = vec![0u8; world.size() as usize];
    world.all_gather_into(&failed, &mut flags[..]);
    if flags.iter().all(|&f| f == 0) {
        return outcome;
    }
    let rank = world.rank();
    let message = match &outcome {
        Ok(_) => String::new(),
        Err(e) => super::error_line(e),
    };
    if rank != ROOT {
        if failed == 1 {
            world.process_at_rank(ROOT).send(message.as_bytes());
        }
        bail!("{phase} failed on another rank");
    }
    let reports: Vec<(usize, String)> = flags
        .iter()
        .enumerate()
        .filter(|(_, &f)| f == 1)
        .map(|(r, _)| {
            let text = if r as i32 == ROOT {
                message.clone()
            } else {
                let (bytes, _) = world.process_at_rank(r as i32).receive_vec::<u8>();
                String::from_utf8_lossy(&bytes).into_owned()
            };
            (r, text)
        })
        .collect();
    let size = world.size() as usize;
    // The same message from every rank (a bad flag, a split that cannot be made) once.
    if reports.len() == size && reports.iter().all(|(_, m)| *m == reports[0].1) {
        bail!("{phase} failed on every rank: {}", reports[0].1);
    }
    let lines: Vec<String> = reports
        .iter()
        .map(|(r, text)| format!("rank {r}: {text}"))
        .collect();
    bail!(
        "{phase} failed on {} of {size} ranks — {}",
        reports.len(),
        lines.join("; ")
    )
}

/// The process's peak resident memory (Linux `VmHWM`): on lavapipe it counts the
/// device memory too.
fn peak_rss_bytes() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}
