//! Volume files load with the samples that were written: raw files (by name and by
//! flags, either byte order), detached NRRD headers (raw and gzip data files), and
//! NIfTI-1, plain and gzipped, either byte order. Every file is written here, so the
//! tests need no datasets.

mod common;

use std::io::Write;
use std::path::Path;

use isocast::volume::raw::Endian;
use isocast::volume::{load_file, RawOptions};
use isocast::{VoxelData, VoxelType};

const DIMS: [u32; 3] = [5, 4, 3];
const COUNT: usize = 60;

/// Samples whose bytes all differ, so a wrong byte order or offset changes them.
fn u16_samples() -> Vec<u16> {
    (0..COUNT as u32)
        .map(|i| (i * 1031 + 17) as u16 | 0x0100)
        .collect()
}

fn i16_samples() -> Vec<i16> {
    (0..COUNT as i32)
        .map(|i| (i * 997 - 30000) as i16)
        .collect()
}

fn f32_samples() -> Vec<f32> {
    (0..COUNT).map(|i| i as f32 * 0.37 - 7.25).collect()
}

fn u8_samples() -> Vec<u8> {
    (0..COUNT).map(|i| (i * 37 % 251) as u8).collect()
}

fn bytes_of(data: &VoxelData, endian: Endian) -> Vec<u8> {
    let big = endian == Endian::Big;
    // The samples' bytes in the file's order.
    macro_rules! bytes {
        ($v:expr) => {
            $v.iter()
                .flat_map(|x| {
                    if big {
                        x.to_be_bytes()
                    } else {
                        x.to_le_bytes()
                    }
                })
                .collect()
        };
    }
    match data {
        VoxelData::U8(v) => v.clone(),
        VoxelData::U16(v) => bytes!(v),
        VoxelData::I16(v) => bytes!(v),
        VoxelData::F32(v) => bytes!(v),
        other => panic!("no file bytes for {other:?}"),
    }
}

fn all_types() -> [VoxelData; 4] {
    [
        VoxelData::U8(u8_samples()),
        VoxelData::U16(u16_samples()),
        VoxelData::I16(i16_samples()),
        VoxelData::F32(f32_samples()),
    ]
}

fn type_of(data: &VoxelData) -> VoxelType {
    data.voxel_type()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(bytes).unwrap();
    gz.finish().unwrap()
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn raw_files_load_the_samples_written_by_name_and_by_flags() {
    let dir = common::scratch_dir("raw-load");
    for data in all_types() {
        let ty = type_of(&data);
        // Dimensions and type from the name.
        let named = dir.join(format!("vol_5x4x3_{}.raw", ty.name()));
        write(&named, &bytes_of(&data, Endian::Little));
        let v = load_file(&named, &RawOptions::default()).unwrap();
        assert_eq!(v.dims, DIMS, "{ty:?} by name");
        assert_eq!(v.data, data, "{ty:?} by name");
        assert_eq!(v.spacing, [1.0; 3]);
        // Dimensions, type and spacing from the options, the name saying nothing.
        let plain = dir.join(format!("plain-{}.bin", ty.name()));
        write(&plain, &bytes_of(&data, Endian::Little));
        let options = RawOptions {
            dims: Some(DIMS),
            voxel_type: Some(ty),
            spacing: Some([0.5, 2.0, 1.5]),
            ..RawOptions::default()
        };
        let v = load_file(&plain, &options).unwrap();
        assert_eq!(v.data, data, "{ty:?} by flags");
        assert_eq!(v.spacing, [0.5, 2.0, 1.5]);
        assert_eq!(v.extent(), [2.0, 6.0, 3.0]);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn big_endian_raw_files_load_the_samples_written() {
    let dir = common::scratch_dir("raw-big-endian");
    for data in all_types().into_iter().skip(1) {
        let ty = type_of(&data);
        let path = dir.join(format!("big_5x4x3_{}.raw", ty.name()));
        write(&path, &bytes_of(&data, Endian::Big));
        let big = RawOptions {
            endian: Endian::Big,
            ..RawOptions::default()
        };
        assert_eq!(load_file(&path, &big).unwrap().data, data, "{ty:?}");
        // Read as little-endian, the same bytes are other samples.
        assert_ne!(
            load_file(&path, &RawOptions::default()).unwrap().data,
            data,
            "{ty:?}: the byte order made no difference"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn detached_nrrd_headers_read_their_data_files() {
    let dir = common::scratch_dir("nrrd-detached");
    let cases = [
        (VoxelData::I16(i16_samples()), "short", Endian::Big, false),
        (
            VoxelData::U16(u16_samples()),
            "ushort",
            Endian::Little,
            false,
        ),
        (VoxelData::F32(f32_samples()), "float", Endian::Big, true),
        (VoxelData::U8(u8_samples()), "uchar", Endian::Little, true),
    ];
    for (n, (data, ty, endian, gz)) in cases.into_iter().enumerate() {
        let payload = bytes_of(&data, endian);
        let data_name = format!("data{n}.raw{}", if gz { ".gz" } else { "" });
        write(
            &dir.join(&data_name),
            &if gz { gzip(&payload) } else { payload },
        );
        let header = format!(
            "NRRD0004\n# detached\ntype: {ty}\ndimension: 3\nsizes: 5 4 3\nencoding: {}\nendian: {}\nspacings: 0.5 1 2\ndata file: {data_name}\n",
            if gz { "gzip" } else { "raw" },
            if endian == Endian::Big { "big" } else { "little" },
        );
        let nhdr = dir.join(format!("vol{n}.nhdr"));
        write(&nhdr, header.as_bytes());
        let v = load_file(&nhdr, &RawOptions::default()).unwrap();
        assert_eq!(v.dims, DIMS, "{ty}");
        assert_eq!(v.spacing, [0.5, 1.0, 2.0], "{ty}");
        assert_eq!(v.data, data, "{ty} ({data_name})");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A NIfTI-1 single file: the 348-byte header, 4 extension bytes, then the samples.
fn nifti(data: &VoxelData, endian: Endian, spacing: [f32; 3]) -> Vec<u8> {
    let big = endian == Endian::Big;
    let i16b = |v: i16| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let f32b = |v: f32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&if big {
        348i32.to_be_bytes()
    } else {
        348i32.to_le_bytes()
    });
    let dim = [
        3,
        DIMS[0] as i16,
        DIMS[1] as i16,
        DIMS[2] as i16,
        1,
        1,
        1,
        1,
    ];
    for (i, d) in dim.iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&i16b(*d));
    }
    let (datatype, bitpix) = match data.voxel_type() {
        VoxelType::U8 => (2, 8),
        VoxelType::I16 => (4, 16),
        VoxelType::F32 => (16, 32),
        VoxelType::U16 => (512, 16),
    };
    h[70..72].copy_from_slice(&i16b(datatype));
    h[72..74].copy_from_slice(&i16b(bitpix));
    let pixdim = [1.0, spacing[0], spacing[1], spacing[2]];
    for (i, p) in pixdim.iter().enumerate() {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&f32b(*p));
    }
    h[108..112].copy_from_slice(&f32b(352.0));
    h[112..116].copy_from_slice(&f32b(1.0)); // scl_slope: identity
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend(bytes_of(data, endian));
    h
}

#[test]
fn gzipped_nifti_files_load_the_samples_written() {
    let dir = common::scratch_dir("nifti-gz");
    for (n, data) in all_types().into_iter().enumerate() {
        for endian in [Endian::Little, Endian::Big] {
            let file = nifti(&data, endian, [0.75, 1.25, 2.5]);
            let gz = dir.join(format!("vol{n}-{endian:?}.nii.gz"));
            write(&gz, &gzip(&file));
            let plain = dir.join(format!("vol{n}-{endian:?}.nii"));
            write(&plain, &file);
            for path in [&gz, &plain] {
                let v = load_file(path, &RawOptions::default()).unwrap();
                let what = path.file_name().unwrap().to_string_lossy();
                assert_eq!(v.dims, DIMS, "{what}");
                assert_eq!(v.spacing, [0.75, 1.25, 2.5], "{what}");
                assert_eq!(v.data, data, "{what}");
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
