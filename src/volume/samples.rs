//! Sample bytes as files store them: their byte order and their decoding into
//! `VoxelData` (shared by the raw reader, the headers' readers and streamed files).

use super::{VoxelData, VoxelType};

/// Byte order of multi-byte samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Endian {
    /// Least significant byte first (the default).
    #[default]
    Little,
    /// Most significant byte first.
    Big,
}

/// Samples of `ty` in `endian` byte order, decoded.
pub(crate) fn decode_samples(bytes: &[u8], ty: VoxelType, endian: Endian) -> VoxelData {
    match ty {
        VoxelType::U8 => VoxelData::U8(bytes.to_vec()),
        VoxelType::U16 => {
            VoxelData::U16(bytes.chunks_exact(2).map(|b| order16(b, endian)).collect())
        }
        VoxelType::I16 => VoxelData::I16(
            bytes
                .chunks_exact(2)
                .map(|b| order16(b, endian) as i16)
                .collect(),
        ),
        VoxelType::F32 => VoxelData::F32(
            bytes
                .chunks_exact(4)
                .map(|b| {
                    let a = [b[0], b[1], b[2], b[3]];
                    f32::from_bits(if endian == Endian::Little {
                        u32::from_le_bytes(a)
                    } else {
                        u32::from_be_bytes(a)
                    })
                })
                .collect(),
        ),
    }
}

fn order16(b: &[u8], endian: Endian) -> u16 {
    let a = [b[0], b[1]];
    if endian == Endian::Little {
        u16::from_le_bytes(a)
    } else {
        u16::from_be_bytes(a)
    }
}
