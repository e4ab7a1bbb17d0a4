//! Accuracy of GPU frames against the float64 reference: depth error, hit/miss
//! disagreement, wrong crossings and normal angle error; for several surfaces, each
//! surface's first crossings and the composite's colours.

use glam::DVec3;

use super::{CompositePixel, HitKind, ReferenceFrame};
use crate::render::{Frame, Method, Normals, Surface};

/// The bisection counts of the paper's sweep.
pub const BISECTION_COUNTS: [u32; 8] = [1, 2, 4, 6, 10, 20, 60, 100];

/// A pixel where both hit but the depths differ by more than this (voxels) hit another crossing.
pub const WRONG_CROSSING_VOXELS: f64 = 0.5;

/// One line of the accuracy table.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct AccuracyRow {
    /// Intersection method of the GPU frame.
    pub method: Method,
    /// Bisection count of the GPU frame.
    pub bisections: u32,
    /// Normal scheme of the GPU frame.
    pub normals: Normals,
    /// Pixels where both the GPU and the reference hit, wrong crossings excluded.
    pub hits_compared: usize,
    /// Mean |t − t_exact| over those pixels, in voxels.
    pub mean_depth_error: f64,
    /// Largest |t − t_exact| over those pixels, in voxels.
    pub max_depth_error: f64,
    /// Pixels where exactly one of GPU and reference hit.
    pub hit_miss_disagree: usize,
    /// Pixels where both hit with |Δt| > 0.5 voxel.
    pub wrong_crossing: usize,
    /// Angle between the GPU normal and the reference's exact trilinear gradient.
    pub mean_angle_deg: f64,
    /// 99th percentile of that angle, in degrees.
    pub p99_angle_deg: f64,
    /// Pixels where the GPU hit but wrote a zero-length or non-finite normal.
    pub zero_normals: usize,
}

/// Depth and hit statistics; `voxel` is the world size of one voxel (min spacing).
pub struct DepthStats {
    /// Pixels where both hit, wrong crossings excluded.
    pub hits_compared: usize,
    /// Mean |t − t_exact| over those pixels, in voxels.
    pub mean: f64,
    /// Largest |t − t_exact| over those pixels, in voxels.
    pub max: f64,
    /// Pixels where exactly one of frame and reference hit.
    pub hit_miss_disagree: usize,
    /// Pixels where both hit but the depths differ by more than `WRONG_CROSSING_VOXELS` voxels.
    pub wrong_crossing: usize,
    /// Pixels counted in `hits_compared`.
    pub compared: Vec<usize>,
}

/// Compares the frame's depths with the reference's; `voxel` is the world size of one voxel.
pub fn depth_stats(frame: &Frame, reference: &ReferenceFrame, voxel: f64) -> DepthStats {
    let mut stats = DepthStats {
        hits_compared: 0,
        mean: 0.0,
        max: 0.0,
        hit_miss_disagree: 0,
        wrong_crossing: 0,
        compared: Vec::new(),
    };
    let mut sum = 0.0;
    for (i, (&gpu, &exact)) in frame.depth.iter().zip(&reference.depth).enumerate() {
        match (gpu.is_finite(), exact.is_finite()) {
            (true, true) => {
                let err = (f64::from(gpu) - exact).abs() / voxel;
                if err > WRONG_CROSSING_VOXELS {
                    stats.wrong_crossing += 1;
                } else {
                    stats.hits_compared += 1;
                    sum += err;
                    stats.max = stats.max.max(err);
                    stats.compared.push(i);
                }
            }
            (false, false) => {}
            _ => stats.hit_miss_disagree += 1,
        }
    }
    stats.mean = if stats.hits_compared > 0 {
        sum / stats.hits_compared as f64
    } else {
        0.0
    };
    stats
}

/// Mean and 99th-percentile angle (degrees) between the frame's normals and `truth(pixel)`
/// over `pixels`.
pub fn angle_stats(frame: &Frame, pixels: &[usize], truth: impl Fn(usize) -> DVec3) -> (f64, f64) {
    let Some(normals) = &frame.normals else {
        return (f64::NAN, f64::NAN);
    };
    let mut angles: Vec<f64> = pixels
        .iter()
        .filter_map(|&i| {
            let n = DVec3::from(normals[i].map(f64::from));
            let t = truth(i);
            if n.length() == 0.0 || t.length() == 0.0 {
                return None;
            }
            Some(
                n.normalize()
                    .dot(t.normalize())
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees(),
            )
        })
        .collect();
    if angles.is_empty() {
        return (0.0, 0.0);
    }
    angles.sort_by(f64::total_cmp);
    let mean = angles.iter().sum::<f64>() / angles.len() as f64;
    let p99 = angles[((angles.len() as f64 * 0.99).ceil() as usize).clamp(1, angles.len()) - 1];
    (mean, p99)
}

/// Pixels where the frame hit but its normal is zero-length or not finite (0 without
/// normals output).
pub fn zero_length_normals(frame: &Frame) -> usize {
    let Some(normals) = &frame.normals else {
        return 0;
    };
    frame
        .depth
        .iter()
        .zip(normals)
        .filter(|(d, n)| {
            let len = DVec3::from(n.map(f64::from)).length();
            d.is_finite() && !(len > 0.0 && len.is_finite())
        })
        .count()
}

/// The compared pixels whose reference normal is a true one (the surface's gradient or a
/// cap's face), not a fallback where the gradient vanishes.
pub fn with_true_normals(reference: &ReferenceFrame, pixels: &[usize]) -> Vec<usize> {
    pixels
        .iter()
        .copied()
        .filter(|&i| matches!(reference.kind[i], HitKind::Surface | HitKind::Cap))
        .collect()
}

/// One table row for a GPU frame rendered with `method`, `bisections`, `normals`.
pub fn row(
    frame: &Frame,
    reference: &ReferenceFrame,
    voxel: f64,
    method: Method,
    bisections: u32,
    normals: Normals,
) -> AccuracyRow {
    let depth = depth_stats(frame, reference, voxel);
    let (mean_angle_deg, p99_angle_deg) =
        angle_stats(frame, &with_true_normals(reference, &depth.compared), |i| {
            reference.gradient[i]
        });
    AccuracyRow {
        method,
        bisections,
        normals,
        hits_compared: depth.hits_compared,
        mean_depth_error: depth.mean,
        max_depth_error: depth.max,
        hit_miss_disagree: depth.hit_miss_disagree,
        wrong_crossing: depth.wrong_crossing,
        mean_angle_deg,
        p99_angle_deg,
        zero_normals: zero_length_normals(frame),
    }
}

/// The table as fixed-width text.
pub fn format_table(rows: &[AccuracyRow]) -> String {
    let mut out = format!(
        "{:<14} {:>5} {:<9} {:>8} {:>11} {:>11} {:>9} {:>7} {:>9} {:>9} {:>7}\n",
        "method",
        "N",
        "normals",
        "hits",
        "mean|dt|",
        "max|dt|",
        "hit/miss",
        "wrong",
        "mean°",
        "p99°",
        "zero-n"
    );
    for r in rows {
        out.push_str(&format!(
            "{:<14} {:>5} {:<9} {:>8} {:>11.3e} {:>11.3e} {:>9} {:>7} {:>9.4} {:>9.4} {:>7}\n",
            r.method.name(),
            r.bisections,
            r.normals.name(),
            r.hits_compared,
            r.mean_depth_error,
            r.max_depth_error,
            r.hit_miss_disagree,
            r.wrong_crossing,
            r.mean_angle_deg,
            r.p99_angle_deg,
            r.zero_normals
        ));
    }
    out
}

/// One surface's first crossings in a composite frame against the reference's.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SurfaceAccuracy {
    /// The surface's index in the settings' list.
    pub surface: usize,
    /// Its iso value (data units).
    pub iso: f32,
    /// Pixels where both found a first crossing within `WRONG_CROSSING_VOXELS`.
    pub compared: usize,
    /// Mean |t − t_exact| over those pixels, in voxels.
    pub mean_depth_error: f64,
    /// Largest |t − t_exact| over those pixels, in voxels.
    pub max_depth_error: f64,
    /// Pixels where both found one but more than `WRONG_CROSSING_VOXELS` apart.
    pub wrong_crossing: usize,
    /// Pixels where the reference's ray crosses the surface (before it ends) and the
    /// frame's does not.
    pub missed: usize,
    /// Pixels where the frame's ray crosses it and the reference's does not.
    pub extra: usize,
    /// Crossings of the surface the reference composite used, over all pixels.
    pub crossings: usize,
    /// Of those, how many the frame's composite lacks (per pixel, the reference's count
    /// minus the frame's where it is larger).
    pub crossings_missed: usize,
    /// Crossings the frame's composite used beyond the reference's count.
    pub crossings_extra: usize,
}

/// A composite frame (several surfaces) against the reference composite.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CompositeAccuracy {
    /// Intersection method of the frame.
    pub method: Method,
    /// Bisection count of the frame.
    pub bisections: u32,
    /// Each surface's first crossings.
    pub surfaces: Vec<SurfaceAccuracy>,
    /// The largest difference of any channel of any pixel, in 1/255.
    pub max_rgba_diff: f64,
    /// Pixels with a channel more than 2/255 off.
    pub pixels_over_2: usize,
}

/// Compares a frame rendered with `output_surface_depths` (and, for its colours to be
/// comparable, `Normals::Gradient`) with the reference composite of the same settings.
pub fn composite_accuracy(
    frame: &Frame,
    exact: &[CompositePixel],
    surfaces: &[Surface],
    voxel: f64,
    method: Method,
    bisections: u32,
) -> CompositeAccuracy {
    let depths = frame
        .surface_depths
        .as_ref()
        .expect("a frame rendered with output_surface_depths");
    let n = surfaces.len();
    let mut per_surface: Vec<SurfaceAccuracy> = surfaces
        .iter()
        .enumerate()
        .map(|(surface, s)| SurfaceAccuracy {
            surface,
            iso: s.iso,
            compared: 0,
            mean_depth_error: 0.0,
            max_depth_error: 0.0,
            wrong_crossing: 0,
            missed: 0,
            extra: 0,
            crossings: 0,
            crossings_missed: 0,
            crossings_extra: 0,
        })
        .collect();
    let counts = frame
        .surface_crossings
        .as_ref()
        .expect("a frame rendered with output_surface_depths");
    let (mut max_rgba_diff, mut pixels_over_2) = (0.0f64, 0);
    for (p, pixel) in exact.iter().enumerate() {
        let diff = (0..4)
            .map(|c| (f64::from(frame.rgba[4 * p + c]) - 255.0 * pixel.rgba[c]).abs())
            .fold(0.0, f64::max);
        max_rgba_diff = max_rgba_diff.max(diff);
        pixels_over_2 += usize::from(diff > 2.0);
        for (s, stats) in per_surface.iter_mut().enumerate() {
            let used = pixel.crossings.iter().filter(|c| c.surface == s).count();
            let found = counts[p * n + s] as usize;
            stats.crossings += used;
            stats.crossings_missed += used.saturating_sub(found);
            stats.crossings_extra += found.saturating_sub(used);
            let gpu = f64::from(depths[p * n + s]);
            let truth = pixel.surface_depth(s);
            match (gpu.is_finite(), truth.is_finite()) {
                (true, true) => {
                    let error = (gpu - truth).abs() / voxel;
                    if error > WRONG_CROSSING_VOXELS {
                        stats.wrong_crossing += 1;
                    } else {
                        stats.compared += 1;
                        stats.mean_depth_error += error;
                        stats.max_depth_error = stats.max_depth_error.max(error);
                    }
                }
                (false, true) => stats.missed += 1,
                (true, false) => stats.extra += 1,
                (false, false) => {}
            }
        }
    }
    for stats in &mut per_surface {
        stats.mean_depth_error /= stats.compared.max(1) as f64;
    }
    CompositeAccuracy {
        method,
        bisections,
        surfaces: per_surface,
        max_rgba_diff,
        pixels_over_2,
    }
}

/// The composite rows as fixed-width text: one line per method and surface.
pub fn format_composite_table(rows: &[CompositeAccuracy]) -> String {
    let mut out = format!(
        "{:<14} {:>5} {:>8} {:>8} {:>8} {:>11} {:>11} {:>7} {:>7} {:>7} {:>10} {:>9} {:>9} {:>7}\n",
        "method",
        "N",
        "surface",
        "iso",
        "compared",
        "mean|dt|",
        "max|dt|",
        "wrong",
        "missed",
        "extra",
        "crossings",
        "x-missed",
        "max rgba",
        ">2/255"
    );
    for r in rows {
        for s in &r.surfaces {
            out.push_str(&format!(
                "{:<14} {:>5} {:>8} {:>8} {:>8} {:>11.3e} {:>11.3e} {:>7} {:>7} {:>7} {:>10} {:>9} {:>9.2} {:>7}\n",
                r.method.name(),
                r.bisections,
                s.surface,
                s.iso,
                s.compared,
                s.mean_depth_error,
                s.max_depth_error,
                s.wrong_crossing,
                s.missed,
                s.extra,
                s.crossings,
                s.crossings_missed,
                r.max_rgba_diff,
                r.pixels_over_2
            ));
        }
    }
    out
}
