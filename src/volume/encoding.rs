//! How a volume's samples are stored on the GPU and how data values map to GPU values.

use super::VoxelType;

/// How samples are stored on the GPU: `gpu = scale * value + offset`.
///
/// 8-bit data is widened to R16_UNORM because hardware linear filtering of R8_UNORM
/// returns results quantized to 8 bits on lavapipe (a step function between two
/// texels); R16_UNORM filters with full precision and is no slower.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuEncoding {
    /// Vulkan format of the 3D image.
    pub format: ash::vk::Format,
    /// Bytes per texel.
    pub texel_bytes: u64,
    /// Factor from data units to GPU units.
    pub scale: f64,
    /// Offset added after scaling, in GPU units.
    pub offset: f64,
}

impl GpuEncoding {
    /// How samples of `voxel_type` are stored in a 3D image.
    pub fn of(voxel_type: VoxelType) -> Self {
        use ash::vk::Format;
        match voxel_type {
            VoxelType::U8 => GpuEncoding {
                format: Format::R16_UNORM,
                texel_bytes: 2,
                scale: 1.0 / 255.0,
                offset: 0.0,
            },
            VoxelType::U16 => GpuEncoding {
                format: Format::R16_UNORM,
                texel_bytes: 2,
                scale: 1.0 / 65535.0,
                offset: 0.0,
            },
            VoxelType::I16 => GpuEncoding {
                format: Format::R16_UNORM,
                texel_bytes: 2,
                scale: 1.0 / 65535.0,
                offset: 32768.0 / 65535.0,
            },
            VoxelType::F32 => GpuEncoding {
                format: Format::R32_SFLOAT,
                texel_bytes: 4,
                scale: 1.0,
                offset: 0.0,
            },
        }
    }

    /// A data-unit value (an iso value, say) in the units the kernel sees.
    pub fn to_gpu(&self, value: f64) -> f32 {
        (self.scale * value + self.offset) as f32
    }

    /// A value in GPU units back in data units.
    pub fn to_data(&self, gpu: f32) -> f64 {
        (f64::from(gpu) - self.offset) / self.scale
    }
}
