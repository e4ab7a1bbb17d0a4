//! A rendered frame: pixels, hit distances, timings, and optional counters.

pub(crate) mod cull;
pub(crate) mod plan;
pub(crate) mod standalone;
pub(crate) mod targets;

use std::io::Write;
use std::path::Path;
use std::time::Duration;

use crate::error::{Error, Result};

/// Totals from the kernel's counters mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FrameCounters {
    /// Rays cast.
    pub rays: u64,
    /// Cells the traversal entered.
    pub cells_visited: u64,
    /// Cells whose range test passed, handed to the intersection method.
    pub cells_tested: u64,
    /// Volume samples or cubic evaluations the method took.
    pub samples: u64,
    /// Traversal steps that leapt over more than one cell (skipping's distance leaps).
    #[cfg_attr(feature = "serde", serde(alias = "macro_steps"))]
    pub leaps: u64,
    /// Rays that hit the surface.
    pub hits: u64,
}

/// A rendered image with its per-pixel depth, timings and optional counters and normals.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// RGBA8, row 0 at the top.
    pub rgba: Vec<u8>,
    /// Distance from the eye to the hit along the unit ray (world units); `+inf` for a miss.
    pub depth: Vec<f32>,
    /// GPU time of the ray-cast dispatch, from timestamps (`None` where the queue has none).
    pub gpu_time: Option<Duration>,
    /// Host time from submit to fence.
    pub wall_time: Duration,
    /// Counter totals, when the frame was rendered with `counters` on.
    pub counters: Option<FrameCounters>,
    /// Unit gradient direction (world) per pixel, zero for a miss, when asked for.
    pub normals: Option<Vec<[f32; 3]>>,
    /// When asked for: per pixel, each surface's first crossing (world distance, `+inf`
    /// where the ray ends first), surfaces in the settings' list order, pixel-major.
    pub surface_depths: Option<Vec<f32>>,
    /// With `surface_depths`: per pixel, how many crossings of each surface the composite
    /// used (in and out; up to where the ray's opacity ran out), same layout.
    pub surface_crossings: Option<Vec<u32>>,
    /// With `output_premultiplied`: per pixel, the colour before the background,
    /// premultiplied by its opacity (r, g, b, alpha; zero for a miss).
    pub premultiplied: Option<Vec<[f32; 4]>>,
}

impl Frame {
    /// The depth at pixel (x, y), row 0 at the top: world units, `+inf` for a miss.
    pub fn depth_at(&self, x: u32, y: u32) -> f32 {
        self.depth[(y * self.width + x) as usize]
    }

    /// The number of pixels whose ray hit the surface.
    pub fn hit_count(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }

    /// Writes the colour image as PNG.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        image::save_buffer(
            path,
            &self.rgba,
            self.width,
            self.height,
            image::ColorType::Rgba8,
        )
        .map_err(|e| Error::Io {
            context: format!("writing {}", path.display()),
            source: std::io::Error::other(e),
        })
    }

    /// Writes the normals as an H×W×3 float32 NumPy array.
    pub fn save_normals_npy(&self, path: &Path) -> Result<()> {
        let normals = self.normals.as_ref().ok_or_else(|| {
            crate::error::invalid(
                "normals output",
                "the frame was rendered without output_normals",
            )
        })?;
        let flat: Vec<f32> = normals.iter().flatten().copied().collect();
        write_npy(path, &flat, &[self.height as usize, self.width as usize, 3])
    }

    /// Writes the depth as a one-channel float32 OpenEXR image (+inf for misses).
    pub fn save_depth_exr(&self, path: &Path) -> Result<()> {
        // EXR through the image crate takes RGB(A) f32; store depth in every channel.
        let rgb: Vec<f32> = self.depth.iter().flat_map(|&d| [d, d, d]).collect();
        let buffer = image::Rgb32FImage::from_raw(self.width, self.height, rgb)
            .ok_or_else(|| crate::error::invalid("depth image", "size mismatch"))?;
        buffer
            .save_with_format(path, image::ImageFormat::OpenExr)
            .map_err(|e| Error::Io {
                context: format!("writing {}", path.display()),
                source: std::io::Error::other(e),
            })
    }

    /// Writes the depth as an H×W float32 NumPy array.
    pub fn save_depth_npy(&self, path: &Path) -> Result<()> {
        write_npy(
            path,
            &self.depth,
            &[self.height as usize, self.width as usize],
        )
    }
}

/// Writes a little-endian float32 `.npy` (format version 1.0).
pub fn write_npy(path: &Path, values: &[f32], shape: &[usize]) -> Result<()> {
    let shape_text = match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_text}, }}");
    // Magic (6) + version (2) + length (2) + header + '\n' is padded to a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut bytes = Vec::with_capacity(10 + header.len() + values.len() * 4);
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for v in values {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    let io = |e| Error::Io {
        context: format!("writing {}", path.display()),
        source: e,
    };
    let mut file = std::fs::File::create(path).map_err(io)?;
    file.write_all(&bytes).map_err(io)
}
