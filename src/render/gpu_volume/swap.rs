//! New samples for a volume on the GPU without rebuilding what was built from the old ones:
//! a time series whose min/max levels bound every step (the series' union levels,
//! render/series.rs) changes steps by writing the step's texels into a second image and
//! swapping it in, so that frames still in flight keep reading the image they were
//! recorded with.

use std::sync::Arc;
use std::time::Duration;

use crate::error::{invalid, Result};
use crate::render::gpu_volume::host_ranges::Texels;
use crate::render::gpu_volume::{GpuVolume, VolumeImage};
use crate::vk::buffer::Buffer;
use crate::vk::commands::Commands;
use crate::vk::device::Device;
use crate::vk::image::Image3d;

/// The image a volume swapped out, kept for the next swap, and the newest recorded frame
/// that may read it.
pub(crate) struct SpareImage {
    image: Image3d,
    last_frame: u64,
    /// The staging buffer the swaps write through.
    staging: Buffer,
}

impl GpuVolume {
    /// Writes `texels` (this volume's grid and encoding, mirrored as its own) into the
    /// spare image, once `wait_for_frame(v)` returns for the newest frame `v` that read
    /// it, and makes it the volume's image; the replaced image becomes the spare, read by
    /// frames up to `newest_frame`. The caller keeps every level, distance map and
    /// descriptor that depends on the samples valid for the new ones (levels that bound
    /// both) and rewrites the descriptor sets that name the image.
    pub fn replace_samples(
        &mut self,
        device: &Arc<Device>,
        (commands, timeout): (&mut Commands, Duration),
        texels: &Texels,
        newest_frame: u64,
        wait_for_frame: impl FnOnce(u64) -> Result<()>,
    ) -> Result<()> {
        let VolumeImage::Owned(current) = &self.image else {
            return Err(invalid(
                "samples",
                "only a volume in one 3D image of isocast's own takes new samples in place (not bricks or the host's image)",
            ));
        };
        let format = self.layout.encoding.format;
        let texel_bytes = self.layout.encoding.texel_bytes;
        let expected = self
            .layout
            .dims
            .iter()
            .map(|&d| u64::from(d))
            .product::<u64>()
            * texel_bytes;
        if texels.bytes().len() as u64 != expected {
            return Err(invalid(
                "samples",
                format!(
                    "{} bytes of texels for a volume of {expected}",
                    texels.bytes().len()
                ),
            ));
        }
        let (image, mut staging) = match self.spare.take() {
            Some(spare) => {
                wait_for_frame(spare.last_frame)?;
                (spare.image, spare.staging)
            }
            None => {
                let image = Image3d::new(device, "volume (next step)", current.extent, format)?;
                let staging = image.staging(texel_bytes)?;
                (image, staging)
            }
        };
        let bytes = texels.bytes();
        let slice_bytes =
            (self.layout.dims[0] * self.layout.dims[1]) as usize * texel_bytes as usize;
        image.upload_through(
            &mut staging,
            commands,
            texel_bytes,
            timeout,
            |z0, _, out| {
                let from = z0 as usize * slice_bytes;
                out.copy_from_slice(&bytes[from..from + out.len()]);
                Ok(())
            },
        )?;
        if let VolumeImage::Owned(old) =
            std::mem::replace(&mut self.image, VolumeImage::Owned(image))
        {
            self.spare = Some(SpareImage {
                image: old,
                last_frame: newest_frame,
                staging,
            });
        }
        Ok(())
    }
}
