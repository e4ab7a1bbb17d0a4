//! Headerless raw volumes: dimensions and type given, or parsed from a name such as
//! `bonsai_256x256x256_uint8.raw`.

use std::path::Path;

use super::file_samples::{FileSamples, STREAM_THRESHOLD_BYTES};
use super::samples::decode_samples;
pub use super::samples::Endian;
use super::{Volume, VoxelData, VoxelType};
use crate::error::{Error, Result};

/// Dimensions and type from a file name of the form `NAME_XxYxZ_TYPE.raw`.
///
/// ```
/// use isocast::volume::{raw::parse_name, VoxelType};
/// let parsed = parse_name(std::path::Path::new("bonsai_256x256x256_uint8.raw"));
/// assert_eq!(parsed, Some(([256, 256, 256], VoxelType::U8)));
/// assert_eq!(parse_name(std::path::Path::new("notes.txt")), None);
/// ```
pub fn parse_name(path: &Path) -> Option<([u32; 3], VoxelType)> {
    let stem = path.file_stem()?.to_str()?;
    let mut parts = stem.rsplit('_');
    let ty = VoxelType::parse(parts.next()?).ok()?;
    let dims_part = parts.next()?;
    let dims: Vec<u32> = dims_part
        .split('x')
        .map(|d| d.parse().ok())
        .collect::<Option<_>>()?;
    let dims: [u32; 3] = dims.try_into().ok()?;
    Some((dims, ty))
}

/// Decodes `bytes` as `dims` samples of `ty`.
pub fn decode(
    name: &str,
    bytes: &[u8],
    dims: [u32; 3],
    ty: VoxelType,
    endian: Endian,
    spacing: [f32; 3],
) -> Result<Volume> {
    let count = dims
        .iter()
        .try_fold(1u64, |acc, &d| acc.checked_mul(u64::from(d)))
        .ok_or_else(|| Error::BadVolume(format!("dimensions {dims:?} overflow")))?;
    let expected = count
        .checked_mul(ty.bytes() as u64)
        .ok_or_else(|| Error::BadVolume(format!("dimensions {dims:?} overflow")))?;
    if bytes.len() as u64 != expected {
        return Err(Error::BadVolume(format!(
            "{name}: {}x{}x{} {} needs {expected} bytes, the file has {}",
            dims[0],
            dims[1],
            dims[2],
            ty.name(),
            bytes.len()
        )));
    }
    Volume::new(name, dims, spacing, decode_samples(bytes, ty, endian))
}

/// Loads a raw file; `dims`/`ty` default to what the file name says.
pub fn load(
    path: &Path,
    dims: Option<[u32; 3]>,
    ty: Option<VoxelType>,
    endian: Endian,
    spacing: [f32; 3],
    stream: bool,
) -> Result<Volume> {
    let from_name = parse_name(path);
    let dims = dims.or(from_name.map(|(d, _)| d)).ok_or_else(|| {
        Error::BadVolume(format!(
            "{}: give --dims X,Y,Z (the name does not follow NAME_XxYxZ_TYPE.raw)",
            path.display()
        ))
    })?;
    let ty = ty.or(from_name.map(|(_, t)| t)).unwrap_or(VoxelType::U8);
    let meta = std::fs::metadata(path).map_err(|e| Error::Io {
        context: format!("reading {}", path.display()),
        source: e,
    })?;
    let expected = dims.iter().map(|&d| u64::from(d)).product::<u64>() * ty.bytes() as u64;
    if meta.len() != expected {
        return Err(Error::BadVolume(format!(
            "{}: {}x{}x{} {} needs {expected} bytes, the file has {}",
            path.display(),
            dims[0],
            dims[1],
            dims[2],
            ty.name(),
            meta.len()
        )));
    }
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("volume")
        .to_string();
    if stream || expected >= STREAM_THRESHOLD_BYTES {
        let count = expected / ty.bytes() as u64;
        let samples = FileSamples::open(path, 0, count, ty, endian)?;
        return Volume::new(&name, dims, spacing, VoxelData::File(samples));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::Io {
        context: format!("reading {}", path.display()),
        source: e,
    })?;
    decode(&name, &bytes, dims, ty, endian, spacing)
}
