//! Volumes: from the caller's memory (copied) or from a file in any format the CLI reads.

use std::ffi::{c_char, CStr};
use std::path::Path;

use super::status::{check_size, deref, deref_mut, guard, Failure};
use super::types::{
    affine, voxel_type, voxel_type_code, IsocastRawOptions, IsocastVolumeDesc, IsocastVolumeInfo,
};
use crate::volume::{RawOptions, Volume, VoxelData, VoxelType, WorldTransform};

/// A volume on the host: samples, grid and placement in the world.
pub struct IsocastVolume(pub(crate) Volume);

/// Copies a volume from memory. The samples are `desc.dims` x-fastest values of
/// `desc.voxel_type` in native byte order; placed by `index_to_world` when
/// `has_index_to_world` is 1, else axis-aligned at the origin with `spacing`.
/// Thread-safe.
///
/// # Safety
/// `desc` is NULL or valid, with `data` NULL or readable for `data_bytes` bytes; `out`
/// is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_volume_from_memory(
    desc: *const IsocastVolumeDesc,
    out: *mut *mut IsocastVolume,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let out = unsafe { deref_mut(out, "out") }?;
        *out = std::ptr::null_mut();
        // SAFETY: the caller's contract.
        let d = unsafe { deref(desc, "desc") }?;
        check_size(
            "IsocastVolumeDesc",
            d.struct_size,
            std::mem::size_of::<IsocastVolumeDesc>(),
        )?;
        let kind = voxel_type(d.voxel_type)?;
        let expected = d.dims.iter().try_fold(kind.bytes() as u64, |bytes, &n| {
            bytes.checked_mul(u64::from(n))
        });
        if expected != Some(d.data_bytes) {
            return Err(Failure::new(
                super::ISOCAST_ERROR_BAD_VOLUME,
                format!(
                    "data_bytes is {}, dims {:?} of {} need {}",
                    d.data_bytes,
                    d.dims,
                    kind.name(),
                    expected.map_or("more than 2^64".into(), |b| b.to_string())
                ),
            ));
        }
        if d.data.is_null() {
            return Err(Failure::null("desc.data"));
        }
        let bytes = usize::try_from(d.data_bytes)
            .map_err(|_| Failure::invalid("data_bytes does not fit this machine's memory"))?;
        // SAFETY: readable for data_bytes bytes (the caller's contract).
        let raw = unsafe { std::slice::from_raw_parts(d.data.cast::<u8>(), bytes) };
        let data = decode(kind, raw);
        let mut volume = Volume::new("memory", d.dims, d.spacing, data)?;
        match d.has_index_to_world {
            0 => {}
            1 => {
                let (origin, axes) = affine(&d.index_to_world);
                volume.set_world(WorldTransform::new(origin, axes, Default::default())?)?;
            }
            v => {
                return Err(Failure::invalid(format!(
                    "has_index_to_world is {v}, must be 0 or 1"
                )))
            }
        }
        *out = Box::into_raw(Box::new(IsocastVolume(volume)));
        Ok(())
    })
}

/// Native-endian samples of `kind` from `raw` (its length a multiple of the sample size).
fn decode(kind: VoxelType, raw: &[u8]) -> VoxelData {
    match kind {
        VoxelType::U8 => VoxelData::U8(raw.to_vec()),
        VoxelType::U16 => VoxelData::U16(
            raw.chunks_exact(2)
                .map(|b| u16::from_ne_bytes([b[0], b[1]]))
                .collect(),
        ),
        VoxelType::I16 => VoxelData::I16(
            raw.chunks_exact(2)
                .map(|b| i16::from_ne_bytes([b[0], b[1]]))
                .collect(),
        ),
        VoxelType::F32 => VoxelData::F32(
            raw.chunks_exact(4)
                .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
        ),
    }
}

/// Reads a volume file: NRRD, NIfTI, MetaImage, a DICOM file or series folder, or a raw
/// file whose name gives its dims and type (`name_256x256x128_uint8.raw`), as
/// `isocast render --volume` does. Thread-safe.
///
/// # Safety
/// `path` is NULL or a NUL-terminated string; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_volume_from_file(
    path: *const c_char,
    out: *mut *mut IsocastVolume,
) -> i32 {
    // SAFETY: the caller's contract.
    unsafe { load_file(path, std::ptr::null(), out) }
}

/// `isocast_volume_from_file` for a headerless raw file described by `raw` (dims, type,
/// byte order, spacing, as the CLI's flags give them; NULL: from the file name). Other
/// formats ignore `raw`. Thread-safe.
///
/// # Safety
/// `path` is NULL or a NUL-terminated string; `raw` is NULL or valid; `out` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_volume_from_file_with(
    path: *const c_char,
    raw: *const IsocastRawOptions,
    out: *mut *mut IsocastVolume,
) -> i32 {
    // SAFETY: the caller's contract.
    unsafe { load_file(path, raw, out) }
}

/// Both file entry points.
///
/// # Safety
/// As for `isocast_volume_from_file_with`.
unsafe fn load_file(
    path: *const c_char,
    raw: *const IsocastRawOptions,
    out: *mut *mut IsocastVolume,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let out = unsafe { deref_mut(out, "out") }?;
        *out = std::ptr::null_mut();
        if path.is_null() {
            return Err(Failure::null("path"));
        }
        // SAFETY: a NUL-terminated string (the caller's contract).
        let path = unsafe { CStr::from_ptr(path) }
            .to_str()
            .map_err(|_| Failure::invalid("path is not UTF-8"))?;
        let raw = match raw.is_null() {
            true => RawOptions::default(),
            // SAFETY: the caller's contract.
            false => unsafe { deref(raw, "raw") }?.to_rust()?,
        };
        let volume = crate::volume::load(Path::new(path), &raw, None)?;
        *out = Box::into_raw(Box::new(IsocastVolume(volume)));
        Ok(())
    })
}

/// What a volume is: grid, type, spacing, value range, placement.
///
/// # Safety
/// `volume` is NULL or live; `info` is NULL or writable with `struct_size` set.
#[no_mangle]
pub unsafe extern "C" fn isocast_volume_info(
    volume: *const IsocastVolume,
    info: *mut IsocastVolumeInfo,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let volume = &unsafe { deref(volume, "volume") }?.0;
        // SAFETY: the caller's contract.
        let info = unsafe { deref_mut(info, "info") }?;
        check_size(
            "IsocastVolumeInfo",
            info.struct_size,
            std::mem::size_of::<IsocastVolumeInfo>(),
        )?;
        let (min, max) = volume.value_range();
        let rows = volume.world.rows();
        *info = IsocastVolumeInfo {
            struct_size: info.struct_size,
            dims: volume.dims,
            voxel_type: voxel_type_code(volume.voxel_type()),
            spacing: volume.spacing,
            min,
            max,
            index_to_world: std::array::from_fn(|i| rows[i / 4][i % 4]),
        };
        Ok(())
    })
}

/// Destroys a volume (NULL: nothing). Renderers it was set on keep their GPU copy.
///
/// # Safety
/// `volume` is NULL or a volume from this library, not used again.
#[no_mangle]
pub unsafe extern "C" fn isocast_volume_destroy(volume: *mut IsocastVolume) {
    if !volume.is_null() {
        let _ = guard(|| {
            // SAFETY: made by Box::into_raw here, destroyed once (the caller's contract).
            drop(unsafe { Box::from_raw(volume) });
            Ok(())
        });
    }
}
