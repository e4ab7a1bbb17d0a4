//! NRRD (Teem's "nearly raw raster data"), read by hand: attached and detached headers,
//! raw and gzip encodings, u8/u16/i16/f32, either endianness, `spacings`, or `space
//! directions` (oblique included) with `space origin` and `space` (the patient frame).
//! Comments, `key:=value` pairs and unknown fields are ignored, as the format asks.

use std::io::Read;
use std::path::Path;

use glam::{DMat3, DVec3};

use super::file_samples::{FileSamples, STREAM_THRESHOLD_BYTES};
use super::raw::{decode, Endian};
use super::world::{Space, WorldTransform};
use super::{Volume, VoxelData, VoxelType};
use crate::error::{Error, Result};

/// A parsed NRRD header.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Sample type.
    pub voxel_type: VoxelType,
    /// Samples along x, y and z.
    pub dims: [u32; 3],
    /// Whether the data is gzip-encoded (else raw).
    pub gzip: bool,
    /// Byte order of multi-byte samples.
    pub endian: Endian,
    /// Spacing along x, y and z from `spacings` or `space directions` (1 when absent).
    pub spacing: [f32; 3],
    /// Detached data file, relative to the header's folder.
    pub data_file: Option<String>,
    /// Bytes from the start of the file to the data, for attached headers.
    pub data_offset: usize,
    /// The index→world affine from `space directions` and `space origin`, when the header
    /// has directions.
    pub world: Option<WorldTransform>,
}

fn bad(what: impl Into<String>) -> Error {
    Error::BadVolume(what.into())
}

fn nrrd_type(name: &str) -> Result<VoxelType> {
    match name.trim() {
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => Ok(VoxelType::U8),
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
            Ok(VoxelType::U16)
        }
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            Ok(VoxelType::I16)
        }
        "float" => Ok(VoxelType::F32),
        other => Err(bad(format!(
            "NRRD type '{other}' is not supported (u8, u16, i16 or float)"
        ))),
    }
}

fn parse_vector(text: &str) -> Result<[f64; 3]> {
    let inner = text
        .trim()
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or_else(|| bad(format!("NRRD space direction '{text}' is not (x,y,z)")))?;
    let parts: Vec<f64> = inner
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad(format!("NRRD space direction '{text}' has a non-number")))?;
    parts
        .try_into()
        .map_err(|_| bad(format!("NRRD space direction '{text}' needs 3 components")))
}

/// Parses the header at the start of `bytes` (up to the blank line). A 4D header of more
/// than one step is refused: it is a time series ([`parse_series_header`]).
pub fn parse_header(bytes: &[u8]) -> Result<Header> {
    let (header, steps) = parse_series_header(bytes)?;
    if steps != 1 {
        return Err(bad(not_3d(steps)));
    }
    Ok(header)
}

/// Why a 4D header of `steps` (not 1) is not one 3D volume.
fn not_3d(steps: u32) -> String {
    match steps {
        0 => "NRRD 4D file has 0 time steps".to_string(),
        n => format!(
            "NRRD file is a time series of {n} steps; open it with --time (isocast::TimeSeries)"
        ),
    }
}

/// Whether a NRRD `kinds` entry names a spatial axis.
fn is_spatial_kind(kind: &str) -> bool {
    matches!(kind, "domain" | "space" | "???")
}

/// Parses a 3D header, or a 4D one whose last axis is not spatial (time, list, …: told by
/// `kinds` or a `none` space direction; the last axis when neither says): the header of
/// one step, and the number of steps (1 for 3D). Steps along another axis are
/// interleaved in the file and refused.
pub fn parse_series_header(bytes: &[u8]) -> Result<(Header, u32)> {
    let magic = bytes
        .get(..8)
        .ok_or_else(|| bad("not a NRRD file: too short"))?;
    if !magic.starts_with(b"NRRD000") {
        return Err(bad("not a NRRD file: it does not start with NRRD000x"));
    }
    let mut voxel_type = None;
    let mut dims = None;
    let mut dimension = None;
    let mut gzip = false;
    let mut endian = None;
    let mut spacing = None;
    let mut directions = None;
    let mut origin = None;
    let mut space = Space::Unknown;
    let mut data_file = None;
    let mut kinds: Option<Vec<String>> = None;
    let mut direction_tokens: Option<Vec<String>> = None;
    let mut offset = 0usize;
    let mut first = true;
    let mut ended = false;
    while offset < bytes.len() {
        let end = bytes[offset..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| offset + p);
        let line = std::str::from_utf8(&bytes[offset..end])
            .map_err(|_| bad("NRRD header line is not text"))?;
        let line = line.strip_suffix('\r').unwrap_or(line);
        offset = (end + 1).min(bytes.len());
        if first {
            first = false;
            continue;
        }
        if line.is_empty() {
            ended = true;
            break;
        }
        if line.starts_with('#') {
            continue;
        }
        if let Some((_key, _value)) = line.split_once(":=") {
            continue;
        }
        let (key, value) = line.split_once(": ").ok_or_else(|| {
            bad(format!(
                "malformed NRRD header line '{line}' (expected 'field: value')"
            ))
        })?;
        let value = value.trim();
        match key.trim() {
            "type" => voxel_type = Some(nrrd_type(value)?),
            "dimension" => {
                dimension = Some(
                    value
                        .parse::<u32>()
                        .map_err(|_| bad(format!("NRRD dimension '{value}'")))?,
                )
            }
            "sizes" => {
                let sizes: Vec<u32> = value
                    .split_whitespace()
                    .map(|s| s.parse::<u32>())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| bad(format!("NRRD sizes '{value}'")))?;
                if !(3..=4).contains(&sizes.len()) {
                    return Err(bad(format!(
                        "NRRD sizes '{value}': isocast reads 3D volumes and 4D time series"
                    )));
                }
                dims = Some(sizes);
            }
            "encoding" => {
                gzip = match value {
                    "raw" => false,
                    "gzip" | "gz" => true,
                    other => {
                        return Err(bad(format!(
                            "NRRD encoding '{other}' is not supported (raw or gzip)"
                        )))
                    }
                }
            }
            "endian" => {
                endian = Some(match value {
                    "little" => Endian::Little,
                    "big" => Endian::Big,
                    other => return Err(bad(format!("NRRD endian '{other}'"))),
                })
            }
            "spacings" => {
                let s: Vec<f32> = value
                    .split_whitespace()
                    .map(|s| s.parse::<f32>())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| bad(format!("NRRD spacings '{value}'")))?;
                if !(3..=4).contains(&s.len()) {
                    return Err(bad(format!("NRRD spacings '{value}' need 3 values")));
                }
                spacing = Some(s);
            }
            "space directions" => {
                direction_tokens = Some(value.split_whitespace().map(String::from).collect())
            }
            "kinds" => kinds = Some(value.split_whitespace().map(String::from).collect()),
            "space origin" => origin = Some(DVec3::from(parse_vector(value)?)),
            "space" => {
                space = match value.to_ascii_lowercase().as_str() {
                    "left-posterior-superior" | "lps" => Space::Lps,
                    "right-anterior-superior" | "ras" => Space::Ras,
                    _ => Space::Unknown,
                }
            }
            "data file" | "datafile" => data_file = Some(value.to_string()),
            _ => {}
        }
    }
    if !ended && data_file.is_none() {
        return Err(bad("NRRD header has no blank line before the data"));
    }
    let voxel_type = voxel_type.ok_or_else(|| bad("NRRD header has no 'type' field"))?;
    let sizes = dims.ok_or_else(|| bad("NRRD header has no 'sizes' field"))?;
    let rank = dimension.unwrap_or(sizes.len() as u32);
    if !(3..=4).contains(&rank) {
        return Err(bad(format!(
            "NRRD dimension {rank}: isocast reads 3D volumes and 4D time series"
        )));
    }
    if sizes.len() != rank as usize {
        return Err(bad(format!(
            "NRRD dimension {rank} but {} sizes",
            sizes.len()
        )));
    }
    let time_axis = (rank == 4).then(|| {
        let from_directions = direction_tokens
            .as_ref()
            .and_then(|t| t.iter().position(|v| v == "none"));
        let from_kinds = kinds.as_ref().and_then(|k| {
            k.iter()
                .position(|k| !is_spatial_kind(&k.to_ascii_lowercase()))
        });
        from_directions.or(from_kinds).unwrap_or(3)
    });
    if let Some(axis) = time_axis.filter(|&a| a != 3) {
        return Err(bad(format!(
            "NRRD axis {axis} is the non-spatial (time or list) one; isocast reads steps along the last axis (reorder with `unu permute -p 1 2 3 0`)"
        )));
    }
    let spatial = |v: usize| v == 3 || time_axis.is_some();
    let dims = [sizes[0], sizes[1], sizes[2]];
    if dims.contains(&0) {
        return Err(bad(format!("NRRD sizes {sizes:?} contain a zero")));
    }
    let steps = sizes.get(3).copied().unwrap_or(1);
    if let Some(s) = &spacing {
        if !spatial(s.len()) {
            return Err(bad(format!("NRRD spacings {s:?} need {rank} values")));
        }
    }
    let spacing = spacing.map(|s| [s[0], s[1], s[2]]);
    if let Some(tokens) = direction_tokens {
        let vectors: Vec<&String> = tokens.iter().filter(|t| *t != "none").collect();
        if vectors.len() != 3 || !spatial(tokens.len()) {
            return Err(bad(format!(
                "NRRD space directions '{}' need 3 vectors",
                tokens.join(" ")
            )));
        }
        let columns: Vec<DVec3> = vectors
            .iter()
            .map(|v| parse_vector(v).map(DVec3::from))
            .collect::<Result<_>>()?;
        directions = Some(DMat3::from_cols(columns[0], columns[1], columns[2]));
    }
    let endian = match (endian, voxel_type) {
        (Some(e), _) => e,
        (None, VoxelType::U8) => Endian::Little,
        (None, _) => {
            return Err(bad(
                "NRRD header has no 'endian' field for multi-byte samples",
            ))
        }
    };
    let world = match directions {
        Some(axes) => Some(
            WorldTransform::new(origin.unwrap_or(DVec3::ZERO), axes, space)
                .map_err(|e| bad(format!("NRRD space directions: {e}")))?,
        ),
        None => None,
    };
    let from_directions = world.map(|w| w.spacing().map(|s| s as f32));
    let spacing = spacing.or(from_directions).unwrap_or([1.0; 3]);
    if spacing.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(bad(format!("NRRD spacing {spacing:?} must be positive")));
    }
    let header = Header {
        voxel_type,
        dims,
        gzip,
        endian,
        spacing,
        data_file,
        data_offset: offset,
        world,
    };
    Ok((header, steps))
}

fn expected_bytes(h: &Header) -> Result<u64> {
    h.dims
        .iter()
        .try_fold(h.voxel_type.bytes() as u64, |acc, &d| {
            acc.checked_mul(u64::from(d))
        })
        .ok_or_else(|| bad(format!("NRRD sizes {:?} overflow", h.dims)))
}

/// Decodes the payload (raw or gzip) and checks its size against the header before
/// allocating the volume.
pub fn decode_payload(name: &str, header: &Header, payload: &[u8]) -> Result<Volume> {
    let expected = expected_bytes(header)?;
    let bytes: std::borrow::Cow<'_, [u8]> = if header.gzip {
        let mut out = Vec::new();
        // Read at most one byte past the expected size: enough to tell "too long".
        flate2::read::MultiGzDecoder::new(payload)
            .take(expected + 1)
            .read_to_end(&mut out)
            .map_err(|e| bad(format!("{name}: corrupt or truncated gzip data ({e})")))?;
        out.into()
    } else {
        payload.into()
    };
    if bytes.len() as u64 != expected {
        return Err(bad(format!(
            "{name}: the header says {}x{}x{} {} = {expected} bytes, the data has {}{}",
            header.dims[0],
            header.dims[1],
            header.dims[2],
            header.voxel_type.name(),
            if header.gzip && bytes.len() as u64 > expected {
                "more".to_string()
            } else {
                bytes.len().to_string()
            },
            if header.gzip { " after gunzip" } else { "" }
        )));
    }
    let mut volume = decode(
        name,
        &bytes,
        header.dims,
        header.voxel_type,
        header.endian,
        header.spacing,
    )?;
    if let Some(world) = header.world {
        volume.set_world(world)?;
    }
    Ok(volume)
}

/// The most header bytes read before the payload of an attached NRRD is known to start.
const HEADER_READ_BYTES: u64 = 1 << 20;

/// Loads a `.nrrd` (attached) or `.nhdr` (detached) file. Raw data is left in the file
/// ([`FileSamples`]) when `stream` or when it is [`STREAM_THRESHOLD_BYTES`] or more;
/// gzip data must fit in memory, and is refused with a message when it cannot.
pub fn load(path: &Path, stream: bool) -> Result<Volume> {
    let io = |e| Error::Io {
        context: format!("reading {}", path.display()),
        source: e,
    };
    let mut head = Vec::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(HEADER_READ_BYTES)
        .read_to_end(&mut head)
        .map_err(io)?;
    let (header, steps) = parse_series_header(&head)?;
    if steps != 1 {
        return Err(bad(format!("{}: {}", path.display(), not_3d(steps))));
    }
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("volume")
        .to_string();
    let expected = expected_bytes(&header)?;
    if !header.gzip && (stream || expected >= STREAM_THRESHOLD_BYTES) {
        let (data_path, offset) = match header.data_file.as_deref() {
            Some(data) => (path.parent().unwrap_or(Path::new(".")).join(data), 0),
            None => (path.to_path_buf(), header.data_offset as u64),
        };
        let count = expected / header.voxel_type.bytes() as u64;
        let samples =
            FileSamples::open(&data_path, offset, count, header.voxel_type, header.endian)?;
        let mut volume = Volume::new(&name, header.dims, header.spacing, VoxelData::File(samples))?;
        if let Some(world) = header.world {
            volume.set_world(world)?;
        }
        return Ok(volume);
    }
    if header.gzip {
        if let Some(available) = available_memory() {
            if expected > available {
                return Err(bad(format!(
                    "{name}: gzip-encoded data of {expected} bytes does not fit the {available} bytes of memory available; re-encode it raw (e.g. `unu save -e raw`) to stream it"
                )));
            }
        }
    }
    let file = std::fs::read(path).map_err(io)?;
    let payload = super::header_payload(
        path,
        header.data_file.as_deref(),
        &file,
        header.data_offset,
        "NRRD",
    )?;
    decode_payload(&name, &header, &payload)
}

/// `MemAvailable` of /proc/meminfo in bytes, where there is one.
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attached(header: &str, payload: &[u8]) -> Vec<u8> {
        let mut v = header.as_bytes().to_vec();
        v.extend_from_slice(payload);
        v
    }

    #[test]
    fn reads_an_attached_raw_header_with_comments_and_unknown_fields() {
        let file = attached("NRRD0004\n# made by a test\ntype: uint16\ndimension: 3\nsizes: 2 1 1\nencoding: raw\nendian: big\nspacings: 0.5 1 2\nkind:=value\ncontent: test\n\n", &[0, 1, 1, 0]);
        let h = parse_header(&file).unwrap();
        assert_eq!(h.dims, [2, 1, 1]);
        assert_eq!(h.spacing, [0.5, 1.0, 2.0]);
        let v = decode_payload("t", &h, &file[h.data_offset..]).unwrap();
        assert_eq!(v.data, super::super::VoxelData::U16(vec![1, 256]));
    }

    #[test]
    fn reads_gzip_and_space_directions() {
        use std::io::Write;
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        gz.write_all(&[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
        let payload = gz.finish().unwrap();
        let file = attached("NRRD0005\ntype: uchar\nsizes: 2 2 2\nencoding: gzip\nspace directions: (2,0,0) (0,3,0) (0,0,-1)\n\n", &payload);
        let h = parse_header(&file).unwrap();
        assert_eq!(h.spacing, [2.0, 3.0, 1.0]);
        let v = decode_payload("t", &h, &file[h.data_offset..]).unwrap();
        assert_eq!(v.value(1, 1, 1), 8.0);
        assert_eq!(
            v.world.index_to_world(DVec3::ONE),
            DVec3::new(2.0, 3.0, -1.0)
        );
    }

    #[test]
    fn reads_oblique_directions_origin_and_space() {
        let file = attached("NRRD0004\ntype: uchar\nsizes: 2 2 2\nspace: left-posterior-superior\nspace directions: (0.6,0.8,0) (-1.6,1.2,0) (0,0,3)\nspace origin: (10,20,-5)\n\n", &[0; 8]);
        let h = parse_header(&file).unwrap();
        let v = decode_payload("t", &h, &file[h.data_offset..]).unwrap();
        assert_eq!(v.world.space, Space::Lps);
        assert_eq!(v.spacing, [1.0, 2.0, 3.0]);
        let p = v.world.index_to_world(DVec3::new(1.0, 1.0, 1.0));
        assert!((p - DVec3::new(9.0, 22.0, -2.0)).length() < 1e-12, "{p}");
    }

    #[test]
    fn rejects_bad_input_with_a_clear_message() {
        let cases: [(&str, &[u8], &str); 6] = [
            ("NRRD0004\ntype: uchar\nsizes 2 2 2\n\n", &[0; 8], "malformed"),
            ("NRRD0004\ntype: double\nsizes: 2 2 2\n\n", &[0; 64], "not supported"),
            ("NRRD0004\ntype: uchar\nsizes: 2 2 2\n\n", &[0; 7], "the data has 7"),
            ("NRRD0004\ntype: uchar\nsizes: 2 2 2\nencoding: gzip\n\n", b"not gzip", "gzip"),
            ("NRRD0004\ntype: uchar\nsizes: 2 2 2\nspace directions: (1,1,0) (1,1,0) (0,0,1)\n\n", &[0; 8], "not invertible"),
            ("NRRD0004\ntype: short\nsizes: 2 2 2\n\n", &[0; 16], "endian"),
        ];
        for (header, payload, expected) in cases {
            let file = attached(header, payload);
            let err = parse_header(&file)
                .and_then(|h| decode_payload("t", &h, &file[h.data_offset..]))
                .unwrap_err();
            assert!(err.to_string().contains(expected), "{header:?}: {err}");
        }
    }
}
