//! Volume data on the host: samples, dimensions, spacing, where they sit in the world
//! ([`world`]), and how each voxel type is encoded on the GPU. Loaders for files live in
//! submodules; procedural volumes in [`builtin`].

pub mod builtin;
#[cfg(feature = "dicom")]
pub mod dicom;
#[cfg(feature = "dicom")]
mod dicom_header;
#[cfg(feature = "dicom")]
mod dicom_phases;
mod encoding;
pub mod file_samples;
pub mod metaimage;
pub mod nifti;
pub mod nrrd;
pub mod raw;
mod samples;
mod sequence;
pub mod series;
mod stacked;
pub mod stats;
pub mod world;

pub use encoding::GpuEncoding;
use std::path::Path;

use crate::error::{invalid, Error, Result};
pub use file_samples::{FileSamples, STREAM_THRESHOLD_BYTES};
pub use series::TimeSeries;
pub use world::{Space, WorldTransform};

/// How to read a headerless raw file (ignored for formats with a header).
#[derive(Clone, Copy, Debug, Default)]
pub struct RawOptions {
    /// Samples along x, y and z; `None` takes them from the file name.
    pub dims: Option<[u32; 3]>,
    /// Sample type; `None` takes it from the file name, else u8.
    pub voxel_type: Option<VoxelType>,
    /// Byte order of multi-byte samples.
    pub endian: raw::Endian,
    /// Voxel spacing (world units); `None` keeps the file's, or 1 for raw files.
    pub spacing: Option<[f32; 3]>,
    /// Leave the samples of a raw file or raw-encoded NRRD in the file and read them
    /// while uploading ([`FileSamples`]); data of [`STREAM_THRESHOLD_BYTES`] or more
    /// always is.
    pub stream: bool,
}

/// Loads a volume file by its extension: `.nrrd`/`.nhdr` (NRRD), `.nii`/`.nii.gz`
/// (NIfTI-1), `.mhd`/`.mha` (MetaImage), `.dcm`, a folder or a `DICOMDIR` (DICOM, with
/// the `dicom` feature), anything else as raw. A given spacing overrides the file's.
pub fn load_file(path: &Path, raw_options: &RawOptions) -> Result<Volume> {
    load(path, raw_options, None)
}

/// Like [`load_file`]; `series` picks one DICOM Series Instance UID where a folder holds
/// several.
pub fn load(path: &Path, raw_options: &RawOptions, series: Option<&str>) -> Result<Volume> {
    if !path.exists() {
        return Err(Error::Io {
            context: format!("reading {}", path.display()),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        });
    }
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let dicom =
        path.is_dir() || name == "dicomdir" || name.ends_with(".dcm") || is_dicom_file(path);
    if dicom {
        return with_spacing(load_dicom(path, series)?, raw_options.spacing);
    }
    if series.is_some() {
        return Err(Error::BadVolume(format!(
            "--series picks a DICOM series; {} is not DICOM",
            path.display()
        )));
    }
    if !path.is_file() {
        return Err(Error::BadVolume(format!(
            "{} is not a regular file",
            path.display()
        )));
    }
    let volume = if name.ends_with(".nrrd") || name.ends_with(".nhdr") {
        nrrd::load(path, raw_options.stream)?
    } else if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        nifti::load(path)?
    } else if name.ends_with(".mhd") || name.ends_with(".mha") {
        metaimage::load(path)?
    } else {
        raw::load(
            path,
            raw_options.dims,
            raw_options.voxel_type,
            raw_options.endian,
            raw_options.spacing.unwrap_or([1.0; 3]),
            raw_options.stream,
        )?
    };
    with_spacing(volume, raw_options.spacing)
}

/// A spacing given by the user replaces the file's, keeping its directions and origin.
fn with_spacing(mut volume: Volume, spacing: Option<[f32; 3]>) -> Result<Volume> {
    if let Some(spacing) = spacing {
        volume.set_spacing(spacing)?;
    }
    Ok(volume)
}

/// Whether `path` is a file with the DICOM preamble ("DICM" at byte 128).
fn is_dicom_file(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 132];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok()
        && &head[128..] == b"DICM"
}

#[cfg(feature = "dicom")]
fn load_dicom(path: &Path, series: Option<&str>) -> Result<Volume> {
    dicom::load(path, series)
}

#[cfg(not(feature = "dicom"))]
fn load_dicom(path: &Path, _series: Option<&str>) -> Result<Volume> {
    Err(Error::BadVolume(format!(
        "{} is DICOM (or a folder): this isocast was built without the `dicom` feature",
        path.display()
    )))
}

/// The samples of a volume, x fastest, then y, then z.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum VoxelData {
    /// Unsigned 8-bit samples.
    U8(Vec<u8>),
    /// Unsigned 16-bit samples.
    U16(Vec<u16>),
    /// Signed 16-bit samples.
    I16(Vec<i16>),
    /// 32-bit float samples.
    F32(Vec<f32>),
    /// Samples left in their file, read when uploaded ([`FileSamples`]).
    File(FileSamples),
}

/// A voxel type, as named on the command line and in raw file names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VoxelType {
    /// Unsigned 8-bit.
    U8,
    /// Unsigned 16-bit.
    U16,
    /// Signed 16-bit.
    I16,
    /// 32-bit float.
    F32,
}

impl VoxelType {
    /// Parses a type name such as `u8`, `uint16`, `short` or `float` (case-insensitive).
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "u8" | "uint8" | "uchar" | "unsigned char" => Ok(Self::U8),
            "u16" | "uint16" | "ushort" | "unsigned short" => Ok(Self::U16),
            "i16" | "int16" | "short" => Ok(Self::I16),
            "f32" | "float32" | "float" => Ok(Self::F32),
            other => Err(Error::BadVolume(format!(
                "unknown voxel type '{other}' (expected u8, u16, i16 or f32)"
            ))),
        }
    }

    /// Bytes per sample.
    pub fn bytes(self) -> usize {
        match self {
            Self::U8 => 1,
            Self::U16 | Self::I16 => 2,
            Self::F32 => 4,
        }
    }

    /// The short name: u8, u16, i16 or f32.
    pub fn name(self) -> &'static str {
        match self {
            Self::U8 => "u8",
            Self::U16 => "u16",
            Self::I16 => "i16",
            Self::F32 => "f32",
        }
    }
}

/// A scalar volume: sample (i, j, k) sits at world position `world.index_to_world(i, j,
/// k)`; for a volume made by [`Volume::new`], (i·sx, j·sy, k·sz).
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    /// Name used in messages and reports, e.g. the file stem.
    pub name: String,
    /// Samples along x, y and z.
    pub dims: [u32; 3],
    /// Distance between samples along x, y and z (world units): the lengths of `world`'s
    /// axes (change both with [`set_spacing`](Self::set_spacing)).
    pub spacing: [f32; 3],
    /// The samples, x fastest.
    pub data: VoxelData,
    /// The index→world affine (set with [`set_world`](Self::set_world)).
    pub world: WorldTransform,
}

impl Volume {
    /// Checks that the sample count matches the dimensions and the spacing is positive.
    pub fn new(
        name: impl Into<String>,
        dims: [u32; 3],
        spacing: [f32; 3],
        data: VoxelData,
    ) -> Result<Self> {
        let count = dims.iter().map(|&d| d as u64).product::<u64>();
        if dims.contains(&0) {
            return Err(Error::BadVolume(format!(
                "dimensions {}x{}x{} contain a zero",
                dims[0], dims[1], dims[2]
            )));
        }
        if count != data.len() as u64 {
            return Err(Error::BadVolume(format!(
                "{}x{}x{} needs {count} samples, the data has {}",
                dims[0],
                dims[1],
                dims[2],
                data.len()
            )));
        }
        if spacing.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
            return Err(Error::BadVolume(format!(
                "spacing {spacing:?} must be positive and finite"
            )));
        }
        if let VoxelData::F32(v) = &data {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(Error::BadVolume(
                    "the data contains NaN or infinite samples".into(),
                ));
            }
        }
        Ok(Self {
            name: name.into(),
            dims,
            spacing,
            data,
            world: WorldTransform::axis_aligned(spacing),
        })
    }

    /// Places the volume in the world by `world` (checked: finite and invertible); the
    /// spacing becomes its axes' lengths.
    pub fn set_world(&mut self, world: WorldTransform) -> Result<()> {
        world.validate()?;
        let spacing = world.spacing().map(|s| s as f32);
        if spacing.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
            return Err(Error::BadVolume(format!(
                "spacing {spacing:?} from the direction matrix must be positive and finite in f32"
            )));
        }
        self.world = world;
        self.spacing = spacing;
        Ok(())
    }

    /// Changes the spacing, keeping the world directions and origin.
    pub fn set_spacing(&mut self, spacing: [f32; 3]) -> Result<()> {
        if spacing.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
            return Err(Error::BadVolume(format!(
                "spacing {spacing:?} must be positive and finite"
            )));
        }
        self.world = self.world.with_spacing(spacing);
        self.spacing = spacing;
        Ok(())
    }

    /// Drops the world placement: index space scaled by the spacing, origin at zero (what
    /// `--world index` renders).
    pub fn use_index_space(&mut self) {
        self.world = WorldTransform::axis_aligned(self.spacing);
    }

    /// The type of the samples.
    pub fn voxel_type(&self) -> VoxelType {
        self.data.voxel_type()
    }

    /// Number of samples.
    pub fn sample_count(&self) -> usize {
        self.data.len()
    }

    /// Sample (i, j, k) in data units.
    pub fn value(&self, i: u32, j: u32, k: u32) -> f64 {
        let index =
            i as usize + self.dims[0] as usize * (j as usize + self.dims[1] as usize * k as usize);
        self.data.get(index)
    }

    /// Smallest and largest sample.
    pub fn value_range(&self) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        self.data.for_each(|v| {
            lo = lo.min(v);
            hi = hi.max(v);
        });
        (lo, hi)
    }

    /// The world-space box the surface lives in: [0, (n-1)·s] per axis.
    pub fn extent(&self) -> [f32; 3] {
        [0, 1, 2].map(|a| (self.dims[a].saturating_sub(1)) as f32 * self.spacing[a])
    }

    /// How this volume's samples are stored on the GPU.
    pub fn encoding(&self) -> GpuEncoding {
        GpuEncoding::of(self.voxel_type())
    }

    /// Writes the samples `x0..x0 + n` of `rows` rows from (y, z) on, `n` from `out`'s
    /// length, in the GPU encoding or (`raw_u8`, 8-bit data only) as the bytes they are;
    /// `mirrored`: of the volume mirrored along x (x counted from the row's end), as the
    /// GPU stores a mirrored volume. A file's rows are read in one call where they are
    /// most of what they span (whole rows: a slice), else row by row.
    pub(crate) fn encode_rows(
        &self,
        [x0, y, z]: [u32; 3],
        rows: u32,
        mirrored: bool,
        raw_u8: bool,
        out: &mut [u8],
    ) -> Result<()> {
        let [nx, ny, _] = self.dims.map(|d| d as usize);
        let texel = if raw_u8 {
            1
        } else {
            self.encoding().texel_bytes as usize
        };
        let rows = rows.max(1) as usize;
        let n = out.len() / texel / rows;
        let row = (z as usize * ny + y as usize) * nx;
        let first = if mirrored {
            row + nx - x0 as usize - n
        } else {
            row + x0 as usize
        };
        if let (VoxelData::File(f), true, true) = (&self.data, raw_u8, n == nx) {
            // Whole rows of 8-bit samples: the file's bytes are the output's.
            f.read_raw_into(first as u64, out)?;
            if mirrored {
                out.chunks_exact_mut(nx).for_each(|row| row.reverse());
            }
            return Ok(());
        }
        // The samples the rows span, read at once; in memory, the volume itself.
        let span;
        let (source, offset) = match &self.data {
            VoxelData::File(f) if rows > 1 && 2 * n >= nx => {
                span = f.read(first as u64, (rows - 1) * nx + n)?;
                (&span, 0)
            }
            data => (data, first),
        };
        for (r, dst) in out.chunks_exact_mut(n * texel).enumerate() {
            let at = offset + r * nx;
            if raw_u8 {
                source.copy_u8_into(at, dst)?;
            } else {
                source.encode_into(at, dst)?;
            }
            if mirrored {
                reverse_texels(dst, texel);
            }
        }
        Ok(())
    }

    /// Writes samples `first..first + out.len() / texel_bytes` in the GPU encoding.
    pub(crate) fn encode_into(&self, first: usize, out: &mut [u8]) -> Result<()> {
        self.data.encode_into(first, out)
    }
}

/// Reverses the order of the `texel`-byte texels of `row` in place.
fn reverse_texels(row: &mut [u8], texel: usize) {
    let n = row.len() / texel;
    for i in 0..n / 2 {
        let (head, tail) = row.split_at_mut((n - 1 - i) * texel);
        head[i * texel..(i + 1) * texel].swap_with_slice(&mut tail[..texel]);
    }
}

impl VoxelData {
    /// The type of the samples.
    pub fn voxel_type(&self) -> VoxelType {
        match self {
            VoxelData::U8(_) => VoxelType::U8,
            VoxelData::U16(_) => VoxelType::U16,
            VoxelData::I16(_) => VoxelType::I16,
            VoxelData::F32(_) => VoxelType::F32,
            VoxelData::File(f) => f.voxel_type(),
        }
    }

    /// Writes samples `first..first + out.len() / texel_bytes` in the GPU encoding
    /// ([`Volume::encoding`]); a file's are read first.
    pub(crate) fn encode_into(&self, first: usize, out: &mut [u8]) -> Result<()> {
        match self {
            VoxelData::U8(v) => {
                for (dst, &x) in out.chunks_exact_mut(2).zip(&v[first..]) {
                    // x * 257 maps 0..255 onto 0..65535 exactly, so texel / 65535 == x / 255.
                    dst.copy_from_slice(&(u16::from(x) * 257).to_ne_bytes());
                }
            }
            VoxelData::U16(v) => {
                for (dst, &x) in out.chunks_exact_mut(2).zip(&v[first..]) {
                    dst.copy_from_slice(&x.to_ne_bytes());
                }
            }
            VoxelData::I16(v) => {
                for (dst, &x) in out.chunks_exact_mut(2).zip(&v[first..]) {
                    dst.copy_from_slice(&((i32::from(x) + 32768) as u16).to_ne_bytes());
                }
            }
            VoxelData::F32(v) => {
                for (dst, &x) in out.chunks_exact_mut(4).zip(&v[first..]) {
                    dst.copy_from_slice(&x.to_ne_bytes());
                }
            }
            VoxelData::File(f) => {
                let texel = if f.voxel_type() == VoxelType::F32 {
                    4
                } else {
                    2
                };
                f.read(first as u64, out.len() / texel)?
                    .encode_into(0, out)?;
            }
        }
        Ok(())
    }

    /// Copies 8-bit samples `first..first + out.len()` as they are.
    pub(crate) fn copy_u8_into(&self, first: usize, out: &mut [u8]) -> Result<()> {
        match self {
            VoxelData::U8(v) => out.copy_from_slice(&v[first..first + out.len()]),
            VoxelData::File(f) if f.voxel_type() == VoxelType::U8 => {
                f.read_raw_into(first as u64, out)?;
            }
            other => {
                return Err(invalid(
                    "sample copy",
                    format!("{} samples are not 8-bit", other.voxel_type().name()),
                ))
            }
        }
        Ok(())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        match self {
            Self::U8(v) => v.len(),
            Self::U16(v) => v.len(),
            Self::I16(v) => v.len(),
            Self::F32(v) => v.len(),
            Self::File(f) => f.len(),
        }
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample `index` as f64, in data units. A sample of a file that can no longer be
    /// read is NaN (the error is logged); whole passes take [`for_each`](Self::for_each).
    pub fn get(&self, index: usize) -> f64 {
        match self {
            Self::U8(v) => f64::from(v[index]),
            Self::U16(v) => f64::from(v[index]),
            Self::I16(v) => f64::from(v[index]),
            Self::F32(v) => f64::from(v[index]),
            Self::File(f) => match f.read(index as u64, 1) {
                Ok(chunk) => chunk.get(0),
                Err(e) => {
                    log::error!("{e}");
                    f64::NAN
                }
            },
        }
    }

    /// Calls `f` with every sample in order (a file's in chunks; a read error is logged
    /// and ends the pass).
    pub fn for_each(&self, mut f: impl FnMut(f64)) {
        match self {
            Self::File(samples) => {
                if let Err(e) = samples.for_each(f) {
                    log::error!("{e}");
                }
            }
            _ => self.for_each_in_memory(&mut f),
        }
    }

    /// [`for_each`](Self::for_each) over samples held in memory (a file's: none).
    pub(crate) fn for_each_in_memory(&self, f: &mut impl FnMut(f64)) {
        match self {
            Self::U8(v) => v.iter().for_each(|&x| f(f64::from(x))),
            Self::U16(v) => v.iter().for_each(|&x| f(f64::from(x))),
            Self::I16(v) => v.iter().for_each(|&x| f(f64::from(x))),
            Self::F32(v) => v.iter().for_each(|&x| f(f64::from(x))),
            Self::File(_) => {}
        }
    }
}

/// A header format's payload: its detached data file (relative to the header's folder),
/// or the header file's own bytes from `offset` (`format` names it in errors).
pub(crate) fn header_payload<'a>(
    path: &Path,
    data_file: Option<&str>,
    file: &'a [u8],
    offset: usize,
    format: &str,
) -> Result<std::borrow::Cow<'a, [u8]>> {
    match data_file {
        Some(data) => {
            let data_path = path.parent().unwrap_or(Path::new(".")).join(data);
            let payload = std::fs::read(&data_path).map_err(|e| Error::Io {
                context: format!("reading {format} data file {}", data_path.display()),
                source: e,
            })?;
            Ok(std::borrow::Cow::Owned(payload))
        }
        None => Ok(std::borrow::Cow::Borrowed(&file[offset..])),
    }
}
