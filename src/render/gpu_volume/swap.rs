//! New samples for a volume on the GPU without rebuilding what was built from the old ones:
//! a time series whose min/max levels bound every step (the series' union levels,
//! render/series.rs) changes steps by writing the step's texels into the staging buffer of
//! a second image and swapping that image in; the copy into it is recorded before the next
//! frame's dispatch, in that frame's own command buffer (no submission or wait of its own),
//! and frames still in flight keep reading the image they were recorded with.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::{invalid, Result};
use crate::render::gpu_volume::host_ranges::Texels;
use crate::render::gpu_volume::{GpuVolume, VolumeImage};
use crate::vk::buffer::Buffer;
use crate::vk::device::Device;
use crate::vk::image::Image3d;

/// The image a volume swapped out, its staging buffer, and the newest recorded frame that
/// may read either.
pub(crate) struct SpareImage {
    image: Image3d,
    staging: Buffer,
    last_frame: u64,
}

/// The current image's staging buffer, whose copy into it the next frame records.
pub(crate) struct PendingFill {
    staging: Buffer,
}

impl GpuVolume {
    /// Writes `texels` (this volume's grid and encoding, mirrored as its own) into the
    /// spare image's staging buffer, once `wait_for_frame(v)` returns for the newest frame
    /// `v` that read them, and makes the spare the volume's image, its copy pending for the
    /// next frame; the replaced image becomes the spare, read by frames up to
    /// `newest_frame`. The caller keeps every level and distance map valid for the new
    /// samples (levels that bound both) and rewrites the descriptor sets that name the
    /// image.
    pub fn replace_samples(
        &mut self,
        device: &Arc<Device>,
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
        let bytes = texels.bytes();
        let expected = self
            .layout
            .dims
            .iter()
            .map(|&d| u64::from(d))
            .product::<u64>()
            * self.layout.encoding.texel_bytes;
        if bytes.len() as u64 != expected {
            return Err(invalid(
                "samples",
                format!("{} bytes of texels for a volume of {expected}", bytes.len()),
            ));
        }
        let new_staging = || {
            Buffer::new(
                device,
                "volume step staging",
                expected,
                vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::CpuToGpu,
            )
        };
        let (image, mut staging) = match self.spare.take() {
            Some(spare) => {
                wait_for_frame(spare.last_frame)?;
                (spare.image, spare.staging)
            }
            None => {
                let format = self.layout.encoding.format;
                let image = Image3d::new(device, "volume (next step)", current.extent, format)?;
                (image, new_staging()?)
            }
        };
        staging.mapped_mut()[..bytes.len()].copy_from_slice(bytes);
        // The current image's staging buffer goes with it to the spare (a pending copy of
        // the current one, never recorded, is dropped: its samples are replaced).
        let old_staging = match (self.pending.take(), self.own_staging.take()) {
            (Some(pending), _) => pending.staging,
            (None, Some(own)) => own,
            (None, None) => new_staging()?,
        };
        if let VolumeImage::Owned(old) =
            std::mem::replace(&mut self.image, VolumeImage::Owned(image))
        {
            self.spare = Some(SpareImage {
                image: old,
                staging: old_staging,
                last_frame: newest_frame,
            });
        }
        self.pending = Some(PendingFill { staging });
        Ok(())
    }

    /// Records the copy of new samples into the current image, if one is pending (before
    /// the frame's dispatch: every path that dispatches calls this first).
    pub(crate) fn record_pending_fill(&mut self, cmd: vk::CommandBuffer) {
        if let (Some(pending), VolumeImage::Owned(image)) = (self.pending.take(), &self.image) {
            image.record_fill(cmd, &pending.staging);
            // The staging buffer stays with the image: the spare's, at the next swap.
            self.own_staging = Some(pending.staging);
        }
    }
}
