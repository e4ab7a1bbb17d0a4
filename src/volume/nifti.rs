//! NIfTI-1 (`.nii`, `.nii.gz`), read by hand: the 348-byte header, either endianness,
//! u8/i16/u16/f32 samples, pixdim spacing, and the data at `vox_offset`. Scaling
//! (`scl_slope`, `scl_inter`) is applied by converting to f32 when it is not identity.
//! The world placement (RAS) is the sform when `sform_code` > 0, else the qform when
//! `qform_code` > 0, else the spacing alone (NIfTI's "method 1"). A 4D file is a time
//! series: [`load`] refuses it (unless it holds one volume); `TimeSeries` reads its steps
//! through [`read_header`] and [`decode_step`].

use std::io::Read;
use std::path::Path;

use glam::{DMat3, DQuat, DVec3};

use super::raw::{decode, Endian};
use super::world::{Space, WorldTransform};
use super::{Volume, VoxelData, VoxelType};
use crate::error::{Error, Result};

fn bad(what: impl Into<String>) -> Error {
    Error::BadVolume(what.into())
}

/// What a NIfTI-1 header says: the grid, how the samples are stored and where they sit.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Samples along x, y and z.
    pub dims: [u32; 3],
    /// Volumes along the 4th axis (`dim[4]`; 1 for a 3D file).
    pub steps: u32,
    /// Sample type as stored (before scaling).
    pub voxel_type: VoxelType,
    /// Byte order of the header and samples.
    pub endian: Endian,
    /// pixdim[1..=3], absolute; 1 where not positive and finite.
    pub spacing: [f32; 3],
    /// Bytes before the first sample (`vox_offset`).
    pub vox_offset: u64,
    /// `scl_slope` and `scl_inter` where they are not identity: samples become f32.
    pub scale: Option<(f32, f32)>,
    /// The sform or qform placement, when the header has one.
    pub world: Option<WorldTransform>,
    /// Seconds between volumes along the 4th axis (`pixdim[4]` in `xyzt_units`' time unit).
    pub step_seconds: Option<f64>,
}

impl Header {
    /// Bytes of one 3D volume's samples.
    pub fn step_bytes(&self) -> u64 {
        self.dims.iter().map(|&d| u64::from(d)).product::<u64>() * self.voxel_type.bytes() as u64
    }

    /// The type of the loaded samples: f32 when scaled.
    pub fn loaded_type(&self) -> VoxelType {
        if self.scale.is_some() {
            VoxelType::F32
        } else {
            self.voxel_type
        }
    }
}

/// Parses the 348-byte header at the start of `bytes` (at least 352 bytes, gunzipped).
/// A 4th axis is read as time steps; any axis past it must be 1.
pub fn parse_header(name: &str, bytes: &[u8]) -> Result<Header> {
    if bytes.len() < 352 {
        return Err(bad(format!(
            "{name}: {} bytes is too short for a NIfTI-1 header",
            bytes.len()
        )));
    }
    let endian = if i32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) == 348 {
        Endian::Little
    } else if i32::from_be_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) == 348 {
        Endian::Big
    } else {
        return Err(bad(format!(
            "{name}: not a NIfTI-1 file (sizeof_hdr is not 348)"
        )));
    };
    if &bytes[344..347] != b"n+1" && &bytes[344..347] != b"ni1" {
        return Err(bad(format!("{name}: NIfTI magic is not n+1")));
    }
    let i16_at = |o: usize| {
        let a = [bytes[o], bytes[o + 1]];
        if endian == Endian::Little {
            i16::from_le_bytes(a)
        } else {
            i16::from_be_bytes(a)
        }
    };
    let f32_at = |o: usize| {
        let a = [bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]];
        if endian == Endian::Little {
            f32::from_le_bytes(a)
        } else {
            f32::from_be_bytes(a)
        }
    };
    let rank = i16_at(40);
    if !(3..=7).contains(&rank) {
        return Err(bad(format!(
            "{name}: NIfTI dim[0] = {rank}: isocast reads 3D volumes and 4D time series"
        )));
    }
    for extra in 5..=rank as usize {
        if i16_at(40 + 2 * extra) > 1 {
            return Err(bad(format!(
                "{name}: NIfTI volume has {rank} dimensions; isocast reads 3D volumes and 4D time series"
            )));
        }
    }
    let steps = if rank >= 4 {
        i16_at(48).max(0) as u32
    } else {
        1
    };
    let dims: [u32; 3] = std::array::from_fn(|a| i16_at(42 + 2 * a).max(0) as u32);
    if dims.contains(&0) {
        return Err(bad(format!(
            "{name}: NIfTI dimensions {dims:?} contain a zero"
        )));
    }
    let voxel_type = match i16_at(70) {
        2 => VoxelType::U8,
        4 => VoxelType::I16,
        16 => VoxelType::F32,
        512 => VoxelType::U16,
        other => {
            return Err(bad(format!(
                "{name}: NIfTI datatype {other} is not supported (u8, i16, u16, f32)"
            )))
        }
    };
    let spacing: [f32; 3] = std::array::from_fn(|a| f32_at(80 + 4 * a).abs());
    let spacing = spacing.map(|s| if s.is_finite() && s > 0.0 { s } else { 1.0 });
    let offset = f32_at(108);
    if !(offset >= 352.0 && offset.is_finite()) {
        return Err(bad(format!("{name}: NIfTI vox_offset {offset} is invalid")));
    }
    let (slope, inter) = (f32_at(112), f32_at(116));
    let scale =
        (slope != 0.0 && slope.is_finite() && inter.is_finite() && (slope != 1.0 || inter != 0.0))
            .then_some((slope, inter));
    let f64_at = |o: usize| f64::from(f32_at(o));
    let world = placement(&f64_at, i16_at(252), i16_at(254), spacing)
        .map_err(|e| bad(format!("{name}: NIfTI {e}")))?;
    Ok(Header {
        dims,
        steps,
        voxel_type,
        endian,
        spacing,
        vox_offset: offset as u64,
        scale,
        world,
        step_seconds: step_seconds(f64_at(92), bytes[123]),
    })
}

/// pixdim[4] in seconds by the time bits of `xyzt_units` (none given: seconds).
fn step_seconds(pixdim: f64, units: u8) -> Option<f64> {
    let per_unit = match units & 0x38 {
        0 | 8 => 1.0,
        16 => 1e-3,
        24 => 1e-6,
        // Hz, ppm, rad/s: not a duration.
        _ => return None,
    };
    (pixdim.is_finite() && pixdim > 0.0).then_some(pixdim * per_unit)
}

/// Decodes one 3D volume's `bytes` (exactly [`Header::step_bytes`]) as the header says:
/// scaled to f32 when the header scales, placed by its sform or qform.
pub fn decode_step(name: &str, header: &Header, bytes: &[u8]) -> Result<Volume> {
    let mut volume = decode(
        name,
        bytes,
        header.dims,
        header.voxel_type,
        header.endian,
        header.spacing,
    )?;
    if let Some((slope, inter)) = header.scale {
        let scaled: Vec<f32> = (0..volume.sample_count())
            .map(|i| (volume.data.get(i) * f64::from(slope) + f64::from(inter)) as f32)
            .collect();
        volume = Volume::new(name, header.dims, header.spacing, VoxelData::F32(scaled))?;
    }
    if let Some(world) = header.world {
        volume.set_world(world)?;
    }
    Ok(volume)
}

/// Parses a NIfTI-1 file already in memory (gunzipped). A 4D file of more than one
/// volume is refused: it is a time series ([`crate::volume::series::TimeSeries`]).
pub fn parse(name: &str, bytes: &[u8]) -> Result<Volume> {
    let header = parse_header(name, bytes)?;
    match header.steps {
        1 => {}
        0 => return Err(bad(format!("{name}: NIfTI 4D file has 0 time steps"))),
        n => {
            return Err(bad(format!(
                "{name}: NIfTI file is a time series of {n} steps; open it with --time (isocast::TimeSeries)"
            )))
        }
    }
    let offset = header.vox_offset as usize;
    let expected = header.step_bytes() as usize;
    let payload = bytes.get(offset..).unwrap_or(&[]);
    if payload.len() < expected {
        return Err(bad(format!(
            "{name}: NIfTI header says {expected} bytes of data, the file has {}",
            payload.len()
        )));
    }
    decode_step(name, &header, &payload[..expected])
}

/// The sform (rows at bytes 280, 296, 312) when `sform_code` > 0, else the qform (quatern
/// b, c, d at 256; offsets at 268; qfac = pixdim[0]) when `qform_code` > 0.
fn placement(
    f64_at: &dyn Fn(usize) -> f64,
    qform_code: i16,
    sform_code: i16,
    spacing: [f32; 3],
) -> Result<Option<WorldTransform>> {
    if sform_code > 0 {
        let row = |r: usize| [0, 1, 2, 3].map(|c| f64_at(280 + 16 * r + 4 * c));
        let rows = [row(0), row(1), row(2)];
        let axes = DMat3::from_cols_array_2d(&std::array::from_fn(|c| {
            [rows[0][c], rows[1][c], rows[2][c]]
        }));
        let origin = DVec3::new(rows[0][3], rows[1][3], rows[2][3]);
        return WorldTransform::new(origin, axes, Space::Ras)
            .map(Some)
            .map_err(|e| bad(format!("sform: {e}")));
    }
    if qform_code > 0 {
        let (b, c, d) = (f64_at(256), f64_at(260), f64_at(264));
        // The quaternion is unit length with a = sqrt(1 − b² − c² − d²) ≥ 0.
        let a = (1.0 - (b * b + c * c + d * d)).max(0.0).sqrt();
        let rotation = DMat3::from_quat(DQuat::from_xyzw(b, c, d, a).normalize());
        let qfac = if f64_at(76) < 0.0 { -1.0 } else { 1.0 };
        let s = spacing.map(f64::from);
        let axes = rotation * DMat3::from_diagonal(DVec3::new(s[0], s[1], qfac * s[2]));
        let origin = DVec3::new(f64_at(268), f64_at(272), f64_at(276));
        return WorldTransform::new(origin, axes, Space::Ras)
            .map(Some)
            .map_err(|e| bad(format!("qform: {e}")));
    }
    Ok(None)
}

/// Loads a NIfTI-1 file, gunzipping it first when it is gzip-compressed.
pub fn load(path: &Path) -> Result<Volume> {
    let io = |e| Error::Io {
        context: format!("reading {}", path.display()),
        source: e,
    };
    let raw = std::fs::read(path).map_err(io)?;
    let name = stem(path);
    if raw.starts_with(&[0x1f, 0x8b]) {
        let mut bytes = Vec::new();
        flate2::read::MultiGzDecoder::new(&raw[..])
            .read_to_end(&mut bytes)
            .map_err(|e| {
                bad(format!(
                    "{}: corrupt or truncated gzip data ({e})",
                    path.display()
                ))
            })?;
        return parse(&name, &bytes);
    }
    parse(&name, &raw)
}

/// The file's name without `.nii` / `.nii.gz`.
pub(crate) fn stem(path: &Path) -> String {
    let name = path
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or("volume");
    name.trim_end_matches(".gz")
        .trim_end_matches(".nii")
        .to_string()
}

/// Reads only the header of a `.nii` or `.nii.gz` file (gunzipping its first bytes);
/// also says whether the file is gzip-compressed.
pub fn read_header(path: &Path) -> Result<(Header, bool)> {
    let io = |e| Error::Io {
        context: format!("reading {}", path.display()),
        source: e,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut magic = [0u8; 2];
    let got = file.read(&mut magic).map_err(io)?;
    let gzip = got == 2 && magic == [0x1f, 0x8b];
    let file = std::fs::File::open(path).map_err(io)?;
    let mut head = Vec::with_capacity(352);
    let reader: Box<dyn Read> = if gzip {
        Box::new(flate2::read::MultiGzDecoder::new(std::io::BufReader::new(
            file,
        )))
    } else {
        Box::new(file)
    };
    reader.take(352).read_to_end(&mut head).map_err(|e| {
        bad(format!(
            "{}: corrupt or truncated NIfTI header ({e})",
            path.display()
        ))
    })?;
    Ok((parse_header(&stem(path), &head)?, gzip))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal little-endian NIfTI-1 file of 2×2×2 i16 samples.
    pub(crate) fn tiny(datatype: i16, sample_bytes: usize) -> Vec<u8> {
        let mut h = vec![0u8; 352];
        h[0..4].copy_from_slice(&348i32.to_le_bytes());
        for (i, d) in [3i16, 2, 2, 2, 1, 1, 1, 1].iter().enumerate() {
            h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
        }
        h[70..72].copy_from_slice(&datatype.to_le_bytes());
        for (i, p) in [1f32, 0.5, 0.5, 2.0].iter().enumerate() {
            h[76 + 4 * i..80 + 4 * i].copy_from_slice(&p.to_le_bytes());
        }
        h[108..112].copy_from_slice(&352f32.to_le_bytes());
        h[344..348].copy_from_slice(b"n+1\0");
        h.extend((0..8 * sample_bytes).map(|i| i as u8));
        h
    }

    #[test]
    fn reads_a_little_endian_i16_volume() {
        let v = parse("t", &tiny(4, 2)).unwrap();
        assert_eq!(v.dims, [2, 2, 2]);
        assert_eq!(v.spacing, [0.5, 0.5, 2.0]);
        assert_eq!(v.value(0, 0, 0), f64::from(i16::from_le_bytes([0, 1])));
    }

    #[test]
    fn rejects_truncated_data_and_unknown_types() {
        let mut t = tiny(4, 2);
        t.truncate(360);
        assert!(parse("t", &t)
            .unwrap_err()
            .to_string()
            .contains("the file has 8"));
        assert!(parse("t", &tiny(64, 8))
            .unwrap_err()
            .to_string()
            .contains("datatype 64"));
    }
}
