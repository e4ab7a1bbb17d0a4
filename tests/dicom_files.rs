//! DICOM files no one here wrote (pydicom's test files, tests/data/pydicom, MIT): one MR
//! image in four encodings, a CT image in Hounsfield units, a five-slice CT series read
//! from its folder and from its DICOMDIR; and bad input — real files with missing slices,
//! mixed orientations, several series, an undecodable transfer syntax, a truncated file,
//! no pixel data; written series with duplicate slices, mixed sizes, unequal spacing —
//! each a one-line error and exit status 1 from `isocast`, never a panic.

mod cli_run;
mod common;
mod writers;

use std::path::{Path, PathBuf};

use glam::DVec3;
use isocast::volume::{load, load_file, RawOptions, Space};
use isocast::VoxelData;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/pydicom")
        .join(name)
}

const CT5: &str = "dicomdirtests/98892001/CT5N";
const CT5_UID: &str = "1.3.6.1.4.1.5962.1.1.0.0.0.1194734704.16302.0.6";

#[test]
fn one_mr_image_in_four_encodings_loads_identically() {
    let base = load_file(&data("MR_small.dcm"), &RawOptions::default()).unwrap();
    assert_eq!(base.dims, [64, 64, 1]);
    assert_eq!(base.world.space, Space::Lps);
    let (lo, hi) = base.value_range();
    assert!(hi > lo, "a constant image would hide a decoding error");
    for other in [
        "MR_small_bigendian.dcm",
        "MR_small_implicit.dcm",
        "MR_small_RLE.dcm",
    ] {
        let v = load_file(&data(other), &RawOptions::default()).unwrap();
        assert_eq!(v.data, base.data, "{other}");
        assert_eq!(v.world, base.world, "{other}");
    }
}

/// The stored 16-bit samples of an Explicit VR Little Endian file, read from the raw
/// Pixel Data bytes, and its Rescale Slope/Intercept.
fn stored_and_rescale(path: &Path) -> (Vec<i16>, f64, f64) {
    use dicom_dictionary_std::tags;
    let obj = dicom_object::open_file(path).unwrap();
    let bytes = obj.element(tags::PIXEL_DATA).unwrap().to_bytes().unwrap();
    let stored = bytes
        .chunks_exact(2)
        .map(|b| i16::from_le_bytes([b[0], b[1]]))
        .collect();
    let number = |tag| obj.element(tag).unwrap().to_float64().unwrap();
    (
        stored,
        number(tags::RESCALE_SLOPE),
        number(tags::RESCALE_INTERCEPT),
    )
}

#[test]
fn ct_samples_are_hounsfield_units() {
    let path = data("CT_small.dcm");
    let v = load_file(&path, &RawOptions::default()).unwrap();
    let (stored, slope, intercept) = stored_and_rescale(&path);
    assert_eq!(v.sample_count(), stored.len());
    assert!(intercept != 0.0, "the file should exercise the rescale");
    for (i, &s) in stored.iter().enumerate() {
        assert_eq!(
            v.data.get(i),
            f64::from(s) * slope + intercept,
            "sample {i}"
        );
    }
    // Signed 16-bit holds CT's HU range exactly: no f32 widening.
    assert!(matches!(v.data, VoxelData::I16(_)));
}

#[test]
fn a_ct_series_loads_from_its_folder_and_from_its_dicomdir() {
    let folder = load_file(&data(CT5), &RawOptions::default()).unwrap();
    assert_eq!(folder.dims, [16, 16, 5]);
    let dicomdir = load(
        &data("dicomdirtests/DICOMDIR"),
        &RawOptions::default(),
        Some(CT5_UID),
    )
    .unwrap();
    assert_eq!(dicomdir.data, folder.data);
    assert_eq!(dicomdir.world, folder.world);
    // Slices sorted along the normal: the third axis points along row × column.
    let w = folder.world;
    let normal = w.axes.x_axis.cross(w.axes.y_axis).normalize();
    assert!(w.axes.z_axis.dot(normal) > 0.0);
    // Each slice's ImagePositionPatient is where the affine puts its first sample.
    use dicom_dictionary_std::tags;
    let mut seen = 0;
    for entry in std::fs::read_dir(data(CT5)).unwrap() {
        let obj = dicom_object::open_file(entry.unwrap().path()).unwrap();
        let p = obj
            .element(tags::IMAGE_POSITION_PATIENT)
            .unwrap()
            .to_multi_float64()
            .unwrap();
        let p = DVec3::new(p[0], p[1], p[2]);
        let k = (p - w.origin).dot(normal) / w.axes.z_axis.dot(normal);
        assert!(
            (k - k.round()).abs() < 1e-6,
            "slice at {p} is between grid planes ({k})"
        );
        assert!((w.index_to_world(DVec3::new(0.0, 0.0, k.round())) - p).length() < 1e-6);
        seen += 1;
    }
    assert_eq!(seen, 5);
}

use cli_run::isocast;

/// A clear error: exit 1, no panic, every `expected` text in it, one line.
fn assert_error(args: &[&str], expected: &[&str]) {
    cli_run::assert_error(args, expected, 1..=1);
}

fn path_str(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn real_files_that_cannot_be_one_volume_are_clear_errors() {
    let s = |name: &str| path_str(&data(name));
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            s("dicomdirtests/DICOMDIR"),
            vec!["holds 13 series", "--series", CT5_UID],
        ),
        (s("dicomdirtests/77654033/CT2"), vec!["missing slice"]),
        (
            s("dicomdirtests/98892001/CT2N"),
            vec!["inconsistent orientation"],
        ),
        (s("dicomdirtests/TINY_ALPHA"), vec!["not an image"]),
        (s("dicomdirtests/TINY_ALPHA/DICOMDIR"), vec!["not an image"]),
        (
            s("MR_small_jp2klossless.dcm"),
            vec!["JPEG 2000", "1.2.840.10008.1.2.4.90", "not supported"],
        ),
        (s("MR_truncated.dcm"), vec!["truncated"]),
    ];
    for (path, expected) in &cases {
        assert_error(&["info", path], expected);
    }
    assert_error(
        &["info", &s("dicomdirtests/DICOMDIR"), "--series", "1.2.3"],
        &["no series 1.2.3", CT5_UID],
    );
}

/// Writes a 4×3-pixel CT series with `positions` (mm along z) and the given sizes.
fn series(dir: &Path, positions: &[f64], sizes: &[(u32, u32)], spacing: &[[f64; 2]]) -> String {
    let slices: Vec<writers::Slice> = positions
        .iter()
        .enumerate()
        .map(|(k, &z)| {
            let (columns, rows) = sizes[k.min(sizes.len() - 1)];
            writers::Slice {
                series_uid: "1.2.826.0.1.3680043.9.7433.3.1".into(),
                instance: k as u32,
                rows,
                columns,
                orientation: [DVec3::X, DVec3::Y],
                position: DVec3::new(-10.0, 5.0, z),
                pixel_spacing: spacing[k.min(spacing.len() - 1)],
                stored: (0..rows * columns)
                    .map(|i| (i * 97 + k as u32) as u16)
                    .collect(),
                slope: 1.0,
                intercept: -1024.0,
            }
        })
        .collect();
    path_str(&writers::write_series(dir, &slices))
}

#[test]
fn written_series_with_bad_geometry_are_clear_errors() {
    let dir = common::scratch_dir("dicom-bad");
    let ps = [[0.5, 0.5]];
    let good = series(&dir.join("good"), &[0.0, 2.0, 4.0, 6.0], &[(4, 3)], &ps);
    let o = isocast(&["info", &good]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(
        o.stdout.contains("LPS") && o.stdout.contains("4 x 3 x 4"),
        "{}",
        o.stdout
    );
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            series(&dir.join("gap"), &[0.0, 2.0, 6.0, 8.0], &[(4, 3)], &ps),
            vec!["1 missing slice"],
        ),
        (
            series(&dir.join("uneven"), &[0.0, 2.0, 4.0, 6.7], &[(4, 3)], &ps),
            vec!["non-uniform slice spacing"],
        ),
        (
            series(&dir.join("twice"), &[0.0, 2.0, 2.0, 4.0], &[(4, 3)], &ps),
            vec!["duplicate slice"],
        ),
        (
            series(
                &dir.join("sizes"),
                &[0.0, 2.0, 4.0],
                &[(4, 3), (4, 3), (5, 3)],
                &ps,
            ),
            vec!["mixed slice sizes"],
        ),
        (
            series(
                &dir.join("pixels"),
                &[0.0, 2.0, 4.0],
                &[(4, 3)],
                &[[0.5, 0.5], [0.5, 0.5], [0.6, 0.5]],
            ),
            vec!["inconsistent pixel spacing"],
        ),
        (path_str(&dir.join("empty")), vec!["holds no DICOM files"]),
    ];
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    for (path, expected) in &cases {
        assert_error(&["info", path], expected);
    }
    // Two series in one folder: listed, and --series picks one.
    let mixed = dir.join("mixed");
    series(&mixed, &[0.0, 2.0, 4.0], &[(4, 3)], &ps);
    let mut other = writers::dicom_slices(
        &writers::Grid {
            dims: [2, 2, 2],
            samples: vec![0; 8],
            origin: DVec3::ZERO,
            axes: glam::DMat3::IDENTITY,
        },
        "1.2.826.0.1.3680043.9.7433.3.2",
    );
    for (k, s) in other.iter_mut().enumerate() {
        s.instance = 100 + k as u32;
        writers::dicom_slice(&mixed.join(format!("OTHER{k}")), s);
    }
    let m = path_str(&mixed);
    assert_error(
        &["info", &m],
        &["holds 2 series", "1.2.826.0.1.3680043.9.7433.3.2 (2 files)"],
    );
    let o = isocast(&["info", &m, "--series", "1.2.826.0.1.3680043.9.7433.3.2"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(o.stdout.contains("2 x 2 x 2"), "{}", o.stdout);
    // --series is for DICOM only.
    let nrrd = writers::nrrd(
        &dir,
        &writers::Grid {
            dims: [2, 2, 2],
            samples: vec![0; 8],
            origin: DVec3::ZERO,
            axes: glam::DMat3::IDENTITY,
        },
    );
    assert_error(
        &["info", &path_str(&nrrd), "--series", "1.2"],
        &["not DICOM"],
    );
}

#[test]
fn bad_world_transforms_are_clear_errors() {
    let dir = common::scratch_dir("world-bad");
    let out = path_str(&dir.join("out.png"));
    let singular = dir.join("singular.nrrd");
    std::fs::write(&singular, b"NRRD0004\ntype: uchar\nsizes: 2 2 2\nspace directions: (1,0,0) (2,0,0) (0,0,1)\nencoding: raw\n\n\0\0\0\0\0\0\0\0").unwrap();
    assert_error(&["info", &path_str(&singular)], &["not invertible"]);
    let sheared = dir.join("sheared.mha");
    let mut bytes = b"NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nTransformMatrix = 1 0 0 0.5 0.8660254 0 0 0 1\nElementDataFile = LOCAL\n".to_vec();
    bytes.extend([0u8, 0, 0, 0, 255, 255, 255, 255]);
    std::fs::write(&sheared, bytes).unwrap();
    // It loads (info shows the affine) but is not rendered wrong: refused.
    assert_eq!(isocast(&["info", &path_str(&sheared)]).code, Some(0));
    assert_error(
        &[
            "render",
            "--volume",
            &path_str(&sheared),
            "--iso",
            "100",
            "--out",
            &out,
        ],
        &["not perpendicular", "sheared"],
    );
    assert!(!dir.join("out.png").exists());
}

#[test]
fn a_dicom_series_renders_in_patient_and_index_space() {
    let dir = common::scratch_dir("dicom-render");
    for world in ["patient", "index"] {
        let out = dir.join(format!("{world}.png"));
        let o = isocast(&[
            "render",
            "--volume",
            &path_str(&data(CT5)),
            // A negative value needs `=`, or clap takes it for a flag.
            "--iso=-300",
            "--width",
            "64",
            "--height",
            "64",
            "--world",
            world,
            "--json",
            "--out",
            &path_str(&out),
        ]);
        assert_eq!(o.code, Some(0), "{world}: {}", o.stderr);
        assert!(out.exists());
        assert!(
            !o.stdout.contains("\"hits\": 0"),
            "{world}: no hits: {}",
            o.stdout
        );
    }
}
