//! Sort-last compositing of a split volume's parts' frames (gpu_volume/part.rs): the
//! nearest hit over opaque parts, or the parts' premultiplied colours in view order, on
//! the host. Pure functions of frames; no Vulkan.

use crate::error::{Error, Result};
use crate::render::frame::Frame;

/// The parts' frames of one camera composited front to back in `order`
/// ([`view_order`](crate::render::view_order)), each rendered with `output_premultiplied`: per pixel the parts'
/// premultiplied colours under the over operator, then the background, as the whole
/// volume's kernel blends it; the depth is the nearest. The kernel's stop at opacity
/// [`ALPHA_STOP`](crate::render::surfaces::ALPHA_STOP) cannot be carried across parts,
/// so colours may differ from the whole volume's by the light that stop drops (at most
/// 1 − 0.995 of the pixel) and by rounding.
pub fn composite_in_view_order(
    frames: &[Frame],
    order: &[usize],
    background: [f32; 4],
) -> Result<Frame> {
    let mut out = combined(frames)?;
    if order.len() != frames.len() || (0..frames.len()).any(|k| !order.contains(&k)) {
        return Err(invalid(format!(
            "order {order:?} is not an order of {} frames",
            frames.len()
        )));
    }
    let mut acc = vec![[0.0f32; 4]; out.depth.len()];
    for &k in order {
        let colours = frames[k]
            .premultiplied
            .as_ref()
            .ok_or_else(|| invalid("a frame was rendered without output_premultiplied".into()))?;
        composite_behind(&mut acc, colours);
    }
    out.rgba = over_background(&acc, background);
    for f in &frames[1..] {
        keep_nearest_depth(&mut out.depth, &f.depth);
    }
    Ok(out)
}

/// The first of `frames` (all of one size) as the start of their composite: its colour
/// and depth, no per-pixel extras, the largest part's times.
fn combined(frames: &[Frame]) -> Result<Frame> {
    let first = frames
        .first()
        .ok_or_else(|| invalid("no frames to composite".into()))?;
    if let Some(f) = frames
        .iter()
        .find(|f| (f.width, f.height) != (first.width, first.height))
    {
        return Err(invalid(format!(
            "frames of {}x{} and {}x{} pixels",
            first.width, first.height, f.width, f.height
        )));
    }
    Ok(Frame {
        counters: None,
        normals: None,
        surface_depths: None,
        surface_crossings: None,
        premultiplied: None,
        gpu_time: frames.iter().filter_map(|f| f.gpu_time).max(),
        wall_time: frames.iter().map(|f| f.wall_time).max().unwrap_or_default(),
        ..first.clone()
    })
}

/// Per pixel, composites premultiplied colour `behind` under `front` (the over operator,
/// front to back): `front += (1 - front.alpha) * behind`.
pub fn composite_behind(front: &mut [[f32; 4]], behind: &[[f32; 4]]) {
    for (f, b) in front.iter_mut().zip(behind) {
        let through = 1.0 - f[3];
        for ch in 0..4 {
            f[ch] += through * b[ch];
        }
    }
}

/// Per pixel, the nearer of two depths (the first crossing of transparent frames).
pub fn keep_nearest_depth(near: &mut [f32], depth: &[f32]) {
    for (n, &d) in near.iter_mut().zip(depth) {
        *n = n.min(d);
    }
}

/// Premultiplied colours over `background`, as RGBA8 (the kernel's blend and its unorm
/// rounding).
pub fn over_background(premultiplied: &[[f32; 4]], background: [f32; 4]) -> Vec<u8> {
    let unorm = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    premultiplied
        .iter()
        .flat_map(|c| {
            let through = 1.0 - c[3];
            [0, 1, 2, 3].map(|ch| unorm(c[ch] + through * background[ch]))
        })
        .collect()
}

/// The nearest hit over the parts' frames of one camera: per pixel, the colour and depth
/// of the frame whose depth is smallest (the first such frame on a tie), the background
/// where none hit. Times are the largest part's.
pub fn composite_nearest(frames: &[Frame]) -> Result<Frame> {
    let mut out = combined(frames)?;
    for f in &frames[1..] {
        keep_nearest(&mut out.rgba, &mut out.depth, &f.rgba, &f.depth);
    }
    Ok(out)
}

/// Per pixel, keeps the nearer of two hits: where `depth` is strictly smaller than
/// `near_depth`, its pixel's colour and depth replace `near`'s (a tie keeps `near`'s, so
/// compositing parts in a fixed order gives the same bytes however it is grouped).
/// `rgba` holds 4 bytes per depth value, as [`Frame::rgba`].
pub fn keep_nearest(near_rgba: &mut [u8], near_depth: &mut [f32], rgba: &[u8], depth: &[f32]) {
    for (i, &d) in depth.iter().enumerate() {
        if d < near_depth[i] {
            near_depth[i] = d;
            near_rgba[4 * i..4 * i + 4].copy_from_slice(&rgba[4 * i..4 * i + 4]);
        }
    }
}

fn invalid(why: String) -> Error {
    crate::error::invalid("volume part", why)
}
