//! The upload policy: whether a volume is stored as one 3D image or as storage bricks
//! (gpu_volume/bricks.rs decides the layout), which bricks a part stores, the check
//! against the device's memory budget before anything is allocated, and the upload itself
//! (streamed through the bounded staging buffer).

use std::sync::Arc;
use std::time::Duration;

use crate::error::{Error, Result};
use crate::render::gpu_volume::bricks::{storage_layout, BrickLayout, BrickSamples, GpuBricks};
use crate::render::gpu_volume::host_ranges::PreparedSamples;
use crate::render::gpu_volume::{VolumeImage, VolumeOptions};
use crate::vk::commands::Commands;
use crate::vk::device::Device;
use crate::vk::image::Image3d;
use crate::vk::DeviceInfo;
use crate::volume::Volume;

/// How a volume will be stored, decided and checked before anything is allocated.
pub(crate) struct Upload {
    /// `None`: one 3D image.
    layout: Option<BrickLayout>,
    /// A part's bricks (its own and their neighbours), `None`: every brick.
    present: Option<Vec<bool>>,
    staged: bool,
}

impl Upload {
    /// The storage for `volume` with `options` on the device `info` describes; fails
    /// (with nothing allocated) when it exceeds the device's memory budget.
    pub fn plan(volume: &Volume, options: &VolumeOptions, info: &DeviceInfo) -> Result<Self> {
        let encoding = volume.encoding();
        let layout = storage_layout(volume.dims, volume.voxel_type(), options, info)?;
        // A part stores its own bricks and their neighbours only.
        let present = layout.and_then(|l| Some(options.part?.present_bricks(&l)));
        let image_bytes = volume.sample_count() as u64 * encoding.texel_bytes;
        let stored_bytes = layout.map_or(image_bytes, |l| match &present {
            Some(p) => l.bytes_of(p),
            None => l.bytes(),
        });
        let budget = info.memory_budget_bytes;
        if budget > 0 && stored_bytes > budget {
            let what = match layout {
                Some(l) => format!("volume in {} bricks, bytes", l.count()),
                None => "volume image size in bytes".into(),
            };
            return Err(Error::OverLimit {
                what: format!("{what} (budget: {})", info.memory_budget_source),
                value: stored_bytes,
                limit: budget,
            });
        }
        Ok(Self {
            layout,
            present,
            staged: options.staged_brick_upload,
        })
    }

    /// Allocates the storage and uploads the samples (x mirrored where the volume's frame
    /// says so). Returns the samples and the bytes allocated for them.
    pub fn run(
        self,
        device: &Arc<Device>,
        commands: &mut Commands,
        timeout: Duration,
        volume: &Volume,
        mirrored: bool,
        prepared: Option<&PreparedSamples>,
    ) -> Result<(VolumeImage, u64)> {
        let encoding = volume.encoding();
        let name = format!(
            "volume {} {}x{}x{}",
            volume.name, volume.dims[0], volume.dims[1], volume.dims[2]
        );
        let Some(layout) = self.layout else {
            let image = Image3d::new(device, &name, volume.dims, encoding.format)?;
            let rows = |z0: u32, z1: u32| (z1 - z0) * volume.dims[1];
            // Texels encoded ahead (on a worker thread) are copied as they are.
            let texels = prepared
                .filter(|p| p.texels.mirrored() == mirrored)
                .map(|p| p.texels.bytes());
            let slice_bytes =
                (volume.dims[0] * volume.dims[1]) as usize * encoding.texel_bytes as usize;
            image.upload(
                commands,
                encoding.texel_bytes,
                timeout,
                |z0, z1, out| match texels {
                    Some(t) => {
                        let from = z0 as usize * slice_bytes;
                        out.copy_from_slice(&t[from..from + out.len()]);
                        Ok(())
                    }
                    None => volume.encode_rows([0, 0, z0], rows(z0, z1), mirrored, false, out),
                },
            )?;
            let bytes = volume.sample_count() as u64 * encoding.texel_bytes;
            return Ok((VolumeImage::Owned(image), bytes));
        };
        let raw_u8 = layout.samples == BrickSamples::U8;
        let bricks = GpuBricks::upload(
            device,
            commands,
            timeout,
            layout,
            (self.staged, self.present.as_deref()),
            |z, y, rows, out| volume.encode_rows([0, y, z], rows, mirrored, raw_u8, out),
        )?;
        // The image bindings take a placeholder: the kernels read the bricks.
        let placeholder = Image3d::new(
            device,
            "bricked volume placeholder",
            [2; 3],
            encoding.format,
        )?;
        placeholder.upload(commands, encoding.texel_bytes, timeout, |_, _, out| {
            out.fill(0);
            Ok(())
        })?;
        let bytes = bricks.bytes;
        Ok((
            VolumeImage::Bricked {
                bricks,
                placeholder,
            },
            bytes,
        ))
    }
}

/// Checks a grid's shape before anything is made for it: at least 2 samples along every
/// axis, positive finite spacing.
pub(crate) fn check_grid(dims: [u32; 3], spacing: [f32; 3]) -> Result<()> {
    if dims.iter().any(|&d| d < 2) {
        return Err(Error::BadVolume(format!(
            "{dims:?} needs at least 2 samples along every axis"
        )));
    }
    if spacing.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
        return Err(Error::BadVolume(format!(
            "spacing {spacing:?} must be positive and finite"
        )));
    }
    Ok(())
}
