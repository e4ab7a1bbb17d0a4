//! MetaImage (ITK's `.mhd` with a detached data file, `.mha` with the data after the
//! header), read by hand: `key = value` lines up to `ElementDataFile`, raw or zlib
//! (`CompressedData = True`) data, MET_UCHAR/USHORT/SHORT/FLOAT, either byte order,
//! `ElementSpacing`, `Offset` and `TransformMatrix`. World coordinates are ITK's, LPS.
//!
//! Not read: file lists (`ElementDataFile = LIST` or a `%d` pattern), several channels,
//! other element types.

use std::io::Read;
use std::path::Path;

use glam::{DMat3, DVec3};

use super::raw::{decode, Endian};
use super::world::{Space, WorldTransform};
use super::{Volume, VoxelType};
use crate::error::{Error, Result};

fn bad(what: impl Into<String>) -> Error {
    Error::BadVolume(what.into())
}

/// A parsed MetaImage header.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Samples along x, y and z (`DimSize`).
    pub dims: [u32; 3],
    /// Sample type (`ElementType`).
    pub voxel_type: VoxelType,
    /// Byte order (`ElementByteOrderMSB` / `BinaryDataByteOrderMSB`).
    pub endian: Endian,
    /// Whether the data is zlib-compressed (`CompressedData`).
    pub compressed: bool,
    /// The index→world affine from `Offset`, `TransformMatrix` and `ElementSpacing`.
    pub world: WorldTransform,
    /// `None` for `LOCAL` (the data follows the header), else the data file's name.
    pub data_file: Option<String>,
    /// Bytes from the start of the file to the data, for `LOCAL`.
    pub data_offset: usize,
    /// Bytes to skip at the start of the data (`HeaderSize`; -1: the data is the file's end).
    pub header_size: i64,
}

fn numbers(key: &str, value: &str, count: usize) -> Result<Vec<f64>> {
    let parsed: Vec<f64> = value
        .split_whitespace()
        .map(|p| p.parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad(format!("MetaImage {key} '{value}' has a non-number")))?;
    if parsed.len() != count {
        return Err(bad(format!(
            "MetaImage {key} '{value}' needs {count} values (isocast reads 3D images)"
        )));
    }
    Ok(parsed)
}

fn truth(key: &str, value: &str) -> Result<bool> {
    match value.to_ascii_lowercase().as_str() {
        "true" | "1" => Ok(true),
        "false" | "0" => Ok(false),
        _ => Err(bad(format!(
            "MetaImage {key} '{value}' is not True or False"
        ))),
    }
}

/// Parses the header at the start of `bytes`, up to and including `ElementDataFile`.
pub fn parse_header(bytes: &[u8]) -> Result<Header> {
    let mut dims = None;
    let mut voxel_type = None;
    let mut endian = Endian::Little;
    let mut compressed = false;
    let mut spacing = [1.0f64; 3];
    let mut offset = DVec3::ZERO;
    let mut matrix = None;
    let mut data_file = None;
    let mut header_size = 0i64;
    let mut at = 0usize;
    while at < bytes.len() {
        let end = bytes[at..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| at + p);
        let line = std::str::from_utf8(&bytes[at..end])
            .map_err(|_| bad("MetaImage header line is not text (not a MetaImage file?)"))?;
        let line = line.trim();
        at = (end + 1).min(bytes.len());
        if line.is_empty() {
            continue;
        }
        let (key, value) = line.split_once('=').ok_or_else(|| {
            bad(format!(
                "malformed MetaImage header line '{line}' (expected 'Key = value')"
            ))
        })?;
        let (key, value) = (key.trim(), value.trim());
        match key {
            "ObjectType" if !value.eq_ignore_ascii_case("image") => {
                return Err(bad(format!(
                    "MetaImage ObjectType '{value}' is not an Image"
                )))
            }
            "NDims" if value != "3" => {
                return Err(bad(format!(
                    "MetaImage NDims {value}: isocast reads 3D images"
                )))
            }
            "DimSize" => {
                let d = numbers(key, value, 3)?;
                if d.iter().any(|&n| !(n >= 1.0 && n.fract() == 0.0 && n < 2f64.powi(31))) {
                    return Err(bad(format!("MetaImage DimSize '{value}' must be positive whole numbers")));
                }
                dims = Some([d[0] as u32, d[1] as u32, d[2] as u32]);
            }
            "ElementType" => {
                voxel_type = Some(match value {
                    "MET_UCHAR" => VoxelType::U8,
                    "MET_USHORT" => VoxelType::U16,
                    "MET_SHORT" => VoxelType::I16,
                    "MET_FLOAT" => VoxelType::F32,
                    other => {
                        return Err(bad(format!(
                            "MetaImage ElementType {other} is not supported (MET_UCHAR, MET_USHORT, MET_SHORT, MET_FLOAT)"
                        )))
                    }
                })
            }
            "ElementNumberOfChannels" if value != "1" => {
                return Err(bad(format!(
                    "MetaImage ElementNumberOfChannels {value}: isocast reads scalar images"
                )))
            }
            "ElementByteOrderMSB" | "BinaryDataByteOrderMSB" => {
                endian = if truth(key, value)? {
                    Endian::Big
                } else {
                    Endian::Little
                }
            }
            "CompressedData" => compressed = truth(key, value)?,
            "ElementSpacing" => {
                let s = numbers(key, value, 3)?;
                spacing = [s[0], s[1], s[2]];
            }
            "Offset" | "Position" | "Origin" => offset = DVec3::from_slice(&numbers(key, value, 3)?),
            "TransformMatrix" | "Rotation" | "Orientation" => {
                // ITK writes index axis a's direction as values 3a..3a+3.
                let m = numbers(key, value, 9)?;
                matrix = Some(DMat3::from_cols_slice(&m));
            }
            "HeaderSize" => {
                header_size = value
                    .parse()
                    .map_err(|_| bad(format!("MetaImage HeaderSize '{value}'")))?
            }
            "ElementDataFile" => {
                data_file = Some(value.to_string());
                break;
            }
            _ => {}
        }
    }
    let data_file = data_file
        .ok_or_else(|| bad("MetaImage header has no ElementDataFile (not a MetaImage file?)"))?;
    let dims = dims.ok_or_else(|| bad("MetaImage header has no DimSize"))?;
    let voxel_type = voxel_type.ok_or_else(|| bad("MetaImage header has no ElementType"))?;
    if spacing.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
        return Err(bad(format!(
            "MetaImage ElementSpacing {spacing:?} must be positive"
        )));
    }
    let directions = matrix.unwrap_or(DMat3::IDENTITY);
    let axes = directions * DMat3::from_diagonal(DVec3::from(spacing));
    let world = WorldTransform::new(offset, axes, Space::Lps)
        .map_err(|e| bad(format!("MetaImage TransformMatrix: {e}")))?;
    let data_file = if data_file.eq_ignore_ascii_case("LOCAL") {
        None
    } else if data_file.eq_ignore_ascii_case("LIST") || data_file.contains('%') {
        return Err(bad(format!(
            "MetaImage ElementDataFile '{data_file}': file lists are not supported (one data file or LOCAL)"
        )));
    } else {
        Some(data_file)
    };
    Ok(Header {
        dims,
        voxel_type,
        endian,
        compressed,
        world,
        data_file,
        data_offset: at,
        header_size,
    })
}

/// Decodes the data (after `HeaderSize`, zlib-inflated when compressed) and checks its size.
pub fn decode_data(name: &str, header: &Header, data: &[u8]) -> Result<Volume> {
    let expected = header
        .dims
        .iter()
        .try_fold(header.voxel_type.bytes() as u64, |acc, &d| {
            acc.checked_mul(u64::from(d))
        })
        .ok_or_else(|| bad(format!("MetaImage DimSize {:?} overflows", header.dims)))?;
    let data = match header.header_size {
        -1 if !header.compressed => {
            let skip = (data.len() as u64).saturating_sub(expected) as usize;
            &data[skip..]
        }
        n if n > 0 => data.get(n as usize..).unwrap_or(&[]),
        _ => data,
    };
    let bytes: std::borrow::Cow<'_, [u8]> = if header.compressed {
        let mut out = Vec::new();
        flate2::read::ZlibDecoder::new(data)
            .take(expected + 1)
            .read_to_end(&mut out)
            .map_err(|e| bad(format!("{name}: corrupt or truncated zlib data ({e})")))?;
        out.into()
    } else {
        data.into()
    };
    if bytes.len() as u64 != expected {
        return Err(bad(format!(
            "{name}: the MetaImage header says {}x{}x{} {} = {expected} bytes, the data has {}{}",
            header.dims[0],
            header.dims[1],
            header.dims[2],
            header.voxel_type.name(),
            if header.compressed && bytes.len() as u64 > expected {
                "more".to_string()
            } else {
                bytes.len().to_string()
            },
            if header.compressed {
                " after inflating"
            } else {
                ""
            }
        )));
    }
    let spacing = header.world.spacing().map(|s| s as f32);
    let mut volume = decode(
        name,
        &bytes,
        header.dims,
        header.voxel_type,
        header.endian,
        spacing,
    )?;
    volume.set_world(header.world)?;
    Ok(volume)
}

/// Loads a `.mhd` (detached data) or `.mha` (`ElementDataFile = LOCAL`) file.
pub fn load(path: &Path) -> Result<Volume> {
    let file = std::fs::read(path).map_err(|e| Error::Io {
        context: format!("reading {}", path.display()),
        source: e,
    })?;
    // The header is text; the data of a LOCAL file follows it, so parse only as far as
    // ElementDataFile (parse_header stops there).
    let header = parse_header(&file)?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("volume")
        .to_string();
    let payload = super::header_payload(
        path,
        header.data_file.as_deref(),
        &file,
        header.data_offset,
        "MetaImage",
    )?;
    decode_data(&name, &header, &payload)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mha(header: &str, data: &[u8]) -> Vec<u8> {
        let mut v = header.as_bytes().to_vec();
        v.extend_from_slice(data);
        v
    }

    #[test]
    fn reads_local_big_endian_shorts_with_a_transform() {
        let file = mha("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = True\nCompressedData = False\nTransformMatrix = 0 1 0 -1 0 0 0 0 1\nOffset = 1 2 3\nElementSpacing = 0.5 2 1\nDimSize = 2 1 1\nElementType = MET_SHORT\nElementDataFile = LOCAL\n", &[0xff, 0xfe, 0, 7]);
        let h = parse_header(&file).unwrap();
        let v = decode_data("t", &h, &file[h.data_offset..]).unwrap();
        assert_eq!(v.value(0, 0, 0), -2.0);
        assert_eq!(v.value(1, 0, 0), 7.0);
        assert_eq!(v.spacing, [0.5, 2.0, 1.0]);
        assert_eq!(
            v.world.index_to_world(DVec3::new(1.0, 1.0, 1.0)),
            DVec3::new(-1.0, 2.5, 4.0)
        );
    }

    #[test]
    fn reads_zlib_data_and_rejects_bad_input() {
        use std::io::Write;
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        z.write_all(&[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
        let packed = z.finish().unwrap();
        let head = "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nCompressedData = True\nElementDataFile = LOCAL\n";
        let file = mha(head, &packed);
        let h = parse_header(&file).unwrap();
        assert_eq!(
            decode_data("t", &h, &file[h.data_offset..])
                .unwrap()
                .value(1, 1, 1),
            8.0
        );
        let truncated = mha(head, &packed[..packed.len() / 2]);
        let h = parse_header(&truncated).unwrap();
        let e = decode_data("t", &h, &truncated[h.data_offset..])
            .unwrap_err()
            .to_string();
        assert!(e.contains("zlib") || e.contains("the data has"), "{e}");
        for (text, expected) in [
            ("NDims = 3\nDimSize = 2 2 2\nElementType = MET_DOUBLE\nElementDataFile = LOCAL\n", "MET_DOUBLE"),
            ("NDims = 4\nElementDataFile = LOCAL\n", "NDims 4"),
            ("NDims = 3\nDimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n", "needs 3 values"),
            ("NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nTransformMatrix = 1 0 0 1 0 0 0 0 1\nElementDataFile = LOCAL\n", "not invertible"),
            ("NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = LIST\n", "file lists"),
            ("NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n", "no ElementDataFile"),
        ] {
            let e = parse_header(text.as_bytes()).unwrap_err().to_string();
            assert!(e.contains(expected), "{text:?}: {e}");
        }
    }
}
