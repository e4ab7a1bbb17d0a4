//! Writers for the tests: one i16 volume with one index-to-world affine as NRRD, NIfTI-1
//! (sform), MetaImage (.mhd + raw or zlib, .mha) and a DICOM series (dicom-object), each
//! written from its format's documentation, not from isocast's readers.
#![allow(dead_code)] // each test binary uses a different subset

use std::io::Write;
use std::path::{Path, PathBuf};

use dicom_core::{DataElement, PrimitiveValue, VR};
use dicom_dictionary_std::tags;
use dicom_object::{FileMetaTableBuilder, InMemDicomObject};
use glam::{DMat3, DVec3};

/// Samples, x fastest, with their grid and affine (LPS).
pub struct Grid {
    pub dims: [u32; 3],
    pub samples: Vec<i16>,
    /// World position of sample (0, 0, 0), LPS.
    pub origin: DVec3,
    /// Column a: world step along index axis a, LPS.
    pub axes: DMat3,
}

impl Grid {
    fn count(&self) -> usize {
        self.samples.len()
    }

    fn spacing(&self) -> [f64; 3] {
        [self.axes.x_axis, self.axes.y_axis, self.axes.z_axis].map(|c| c.length())
    }

    fn directions(&self) -> [DVec3; 3] {
        let s = self.spacing();
        [
            self.axes.x_axis / s[0],
            self.axes.y_axis / s[1],
            self.axes.z_axis / s[2],
        ]
    }
}

/// LPS to RAS (and back): x and y change sign.
pub fn lps_to_ras(v: DVec3) -> DVec3 {
    DVec3::new(-v.x, -v.y, v.z)
}

fn le_bytes(samples: &[i16]) -> Vec<u8> {
    samples.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// An attached NRRD with `space directions` and `space origin` (LPS), raw little-endian.
pub fn nrrd(dir: &Path, grid: &Grid) -> PathBuf {
    let v = |d: DVec3| format!("({:e},{:e},{:e})", d.x, d.y, d.z);
    let header = format!(
        "NRRD0004\n# written by isocast's tests\ntype: short\ndimension: 3\nspace: left-posterior-superior\nsizes: {} {} {}\nspace directions: {} {} {}\nspace origin: {}\nkinds: domain domain domain\nendian: little\nencoding: raw\n\n",
        grid.dims[0],
        grid.dims[1],
        grid.dims[2],
        v(grid.axes.x_axis),
        v(grid.axes.y_axis),
        v(grid.axes.z_axis),
        v(grid.origin)
    );
    let path = dir.join("grid.nrrd");
    let mut bytes = header.into_bytes();
    bytes.extend(le_bytes(&grid.samples));
    std::fs::write(&path, bytes).unwrap();
    path
}

/// A NIfTI-1 `.nii` with the affine as its sform (RAS, f32: NIfTI's precision), datatype
/// int16, qform_code 0.
pub fn nifti(dir: &Path, grid: &Grid) -> PathBuf {
    let mut h = vec![0u8; 352];
    let put_i16 =
        |h: &mut Vec<u8>, at: usize, v: i16| h[at..at + 2].copy_from_slice(&v.to_le_bytes());
    let put_f32 =
        |h: &mut Vec<u8>, at: usize, v: f32| h[at..at + 4].copy_from_slice(&v.to_le_bytes());
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (i, d) in [
        3i16,
        grid.dims[0] as i16,
        grid.dims[1] as i16,
        grid.dims[2] as i16,
        1,
        1,
        1,
        1,
    ]
    .iter()
    .enumerate()
    {
        put_i16(&mut h, 40 + 2 * i, *d);
    }
    put_i16(&mut h, 70, 4); // datatype int16
    put_i16(&mut h, 72, 16); // bitpix
    let s = grid.spacing();
    for (i, p) in [1.0, s[0], s[1], s[2]].iter().enumerate() {
        put_f32(&mut h, 76 + 4 * i, *p as f32);
    }
    put_f32(&mut h, 108, 352.0); // vox_offset
    put_i16(&mut h, 252, 0); // qform_code
    put_i16(&mut h, 254, 1); // sform_code: scanner anatomical
    let axes = [grid.axes.x_axis, grid.axes.y_axis, grid.axes.z_axis].map(lps_to_ras);
    let origin = lps_to_ras(grid.origin);
    for r in 0..3 {
        let row = [axes[0][r], axes[1][r], axes[2][r], origin[r]];
        for (c, v) in row.iter().enumerate() {
            put_f32(&mut h, 280 + 16 * r + 4 * c, *v as f32);
        }
    }
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend(le_bytes(&grid.samples));
    let path = dir.join("grid.nii");
    std::fs::write(&path, h).unwrap();
    path
}

fn metaimage_header(grid: &Grid, compressed: bool, data_file: &str) -> String {
    let d = grid.directions();
    let s = grid.spacing();
    let matrix: Vec<String> = d
        .iter()
        .flat_map(|c| [c.x, c.y, c.z])
        .map(|v| format!("{v:e}"))
        .collect();
    format!(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = {}\nTransformMatrix = {}\nOffset = {:e} {:e} {:e}\nCenterOfRotation = 0 0 0\nAnatomicalOrientation = RAI\nElementSpacing = {:e} {:e} {:e}\nDimSize = {} {} {}\nElementType = MET_SHORT\nElementDataFile = {data_file}\n",
        if compressed { "True" } else { "False" },
        matrix.join(" "),
        grid.origin.x,
        grid.origin.y,
        grid.origin.z,
        s[0],
        s[1],
        s[2],
        grid.dims[0],
        grid.dims[1],
        grid.dims[2],
    )
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(bytes).unwrap();
    z.finish().unwrap()
}

/// A detached `.mhd` with its `.raw` (or zlib `.zraw`) data file, as ITK writes them.
pub fn mhd(dir: &Path, grid: &Grid, compressed: bool) -> PathBuf {
    let data = le_bytes(&grid.samples);
    let (name, payload) = if compressed {
        ("grid.zraw", zlib(&data))
    } else {
        ("grid.raw", data)
    };
    std::fs::write(dir.join(name), payload).unwrap();
    let path = dir.join(if compressed { "gridz.mhd" } else { "grid.mhd" });
    std::fs::write(&path, metaimage_header(grid, compressed, name)).unwrap();
    path
}

/// An attached `.mha` (`ElementDataFile = LOCAL`).
pub fn mha(dir: &Path, grid: &Grid, compressed: bool) -> PathBuf {
    let data = le_bytes(&grid.samples);
    let mut bytes = metaimage_header(grid, compressed, "LOCAL").into_bytes();
    bytes.extend(if compressed { zlib(&data) } else { data });
    let path = dir.join("grid.mha");
    std::fs::write(&path, bytes).unwrap();
    path
}

/// A DICOM decimal string (at most 16 characters), as precise as fits.
pub fn ds(v: f64) -> String {
    (0..=12)
        .rev()
        .map(|p| format!("{v:.p$}"))
        .map(|s| {
            if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s
            }
        })
        .find(|s| s.len() <= 16)
        .unwrap_or_else(|| format!("{v:.3e}"))
}

fn multi(values: &[f64]) -> String {
    values.iter().map(|&v| ds(v)).collect::<Vec<_>>().join("\\")
}

/// A text element.
fn text(tag: dicom_core::Tag, vr: VR, value: String) -> DataElement<InMemDicomObject> {
    DataElement::new(tag, vr, PrimitiveValue::from(value))
}

/// The image pixel module of unsigned 16-bit monochrome frames of `rows`×`columns`.
fn put_pixel_module(obj: &mut InMemDicomObject, rows: u32, columns: u32) {
    obj.put(text(
        tags::PHOTOMETRIC_INTERPRETATION,
        VR::CS,
        "MONOCHROME2".into(),
    ));
    let us = |tag, v: u16| DataElement::new(tag, VR::US, PrimitiveValue::from(v));
    obj.put(us(tags::SAMPLES_PER_PIXEL, 1));
    obj.put(us(tags::ROWS, rows as u16));
    obj.put(us(tags::COLUMNS, columns as u16));
    obj.put(us(tags::BITS_ALLOCATED, 16));
    obj.put(us(tags::BITS_STORED, 16));
    obj.put(us(tags::HIGH_BIT, 15));
    obj.put(us(tags::PIXEL_REPRESENTATION, 0));
}

/// How to write one DICOM slice file.
#[derive(Clone)]
pub struct Slice {
    pub series_uid: String,
    pub instance: u32,
    pub rows: u32,
    pub columns: u32,
    /// Row direction then column direction (ImageOrientationPatient).
    pub orientation: [DVec3; 2],
    pub position: DVec3,
    /// [between rows, between columns].
    pub pixel_spacing: [f64; 2],
    /// Stored values (unsigned 16-bit), row by row.
    pub stored: Vec<u16>,
    pub slope: f64,
    pub intercept: f64,
}

/// Writes one CT slice file, Explicit VR Little Endian.
pub fn dicom_slice(path: &Path, s: &Slice) {
    let mut obj = InMemDicomObject::new_empty();
    let sop_class = "1.2.840.10008.5.1.4.1.1.2"; // CT Image Storage
    let instance_uid = format!("{}.{}", s.series_uid, s.instance + 1);
    obj.put(text(tags::SOP_CLASS_UID, VR::UI, sop_class.into()));
    obj.put(text(tags::SOP_INSTANCE_UID, VR::UI, instance_uid.clone()));
    obj.put(text(tags::MODALITY, VR::CS, "CT".into()));
    obj.put(text(
        tags::STUDY_INSTANCE_UID,
        VR::UI,
        "1.2.826.0.1.3680043.9.7433.1".into(),
    ));
    obj.put(text(
        tags::SERIES_INSTANCE_UID,
        VR::UI,
        s.series_uid.clone(),
    ));
    obj.put(text(
        tags::INSTANCE_NUMBER,
        VR::IS,
        (s.instance + 1).to_string(),
    ));
    obj.put(text(
        tags::IMAGE_POSITION_PATIENT,
        VR::DS,
        multi(&s.position.to_array()),
    ));
    let [r, c] = s.orientation;
    obj.put(text(
        tags::IMAGE_ORIENTATION_PATIENT,
        VR::DS,
        multi(&[r.x, r.y, r.z, c.x, c.y, c.z]),
    ));
    obj.put(text(tags::PIXEL_SPACING, VR::DS, multi(&s.pixel_spacing)));
    obj.put(text(tags::RESCALE_SLOPE, VR::DS, ds(s.slope)));
    obj.put(text(tags::RESCALE_INTERCEPT, VR::DS, ds(s.intercept)));
    obj.put(text(tags::RESCALE_TYPE, VR::LO, "HU".into()));
    put_pixel_module(&mut obj, s.rows, s.columns);
    obj.put(DataElement::new(
        tags::PIXEL_DATA,
        VR::OW,
        PrimitiveValue::U16(s.stored.clone().into()),
    ));
    let file = obj
        .with_meta(
            FileMetaTableBuilder::new()
                .transfer_syntax("1.2.840.10008.1.2.1")
                .media_storage_sop_class_uid(sop_class)
                .media_storage_sop_instance_uid(&instance_uid),
        )
        .unwrap();
    file.write_to_file(path).unwrap();
}

/// The slices of `grid` as a CT series: stored = HU + 1024 (intercept −1024), written in
/// an order unrelated to their positions, so the reader must sort them.
pub fn dicom_slices(grid: &Grid, series_uid: &str) -> Vec<Slice> {
    let s = grid.spacing();
    let d = grid.directions();
    let per = grid.dims[0] as usize * grid.dims[1] as usize;
    (0..grid.dims[2])
        .map(|k| Slice {
            series_uid: series_uid.into(),
            instance: k,
            rows: grid.dims[1],
            columns: grid.dims[0],
            orientation: [d[0], d[1]],
            position: grid.origin + grid.axes.z_axis * f64::from(k),
            pixel_spacing: [s[1], s[0]],
            stored: grid.samples[k as usize * per..][..per]
                .iter()
                .map(|&v| (i32::from(v) + 1024) as u16)
                .collect(),
            slope: 1.0,
            intercept: -1024.0,
        })
        .collect()
}

/// Writes slices into `dir` as `IM<n>` files whose name order is not the position order
/// (n = k·7919 mod 10007, a permutation), so the reader must sort them.
pub fn write_series(dir: &Path, slices: &[Slice]) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    for (k, slice) in slices.iter().enumerate() {
        dicom_slice(&dir.join(format!("IM{:05}", k * 7919 % 10007)), slice);
    }
    dir.to_path_buf()
}

/// A sequence element of `items`.
fn sequence(tag: dicom_core::Tag, items: Vec<InMemDicomObject>) -> DataElement<InMemDicomObject> {
    DataElement::new(tag, VR::SQ, dicom_core::value::DataSetSequence::from(items))
}

/// One item holding `element`.
fn holding(element: DataElement<InMemDicomObject>) -> InMemDicomObject {
    let mut item = InMemDicomObject::new_empty();
    item.put(element);
    item
}

/// The series' slices as one Enhanced CT multi-frame file: orientation and pixel spacing in
/// the shared functional groups, each frame's position in its own, frames in the given
/// slices' order.
pub fn dicom_multiframe(path: &Path, slices: &[Slice]) {
    let first = &slices[0];
    let sop_class = "1.2.840.10008.5.1.4.1.1.2.1"; // Enhanced CT Image Storage
    let instance_uid = format!("{}.1000", first.series_uid);
    let mut obj = InMemDicomObject::new_empty();
    obj.put(text(tags::SOP_CLASS_UID, VR::UI, sop_class.into()));
    obj.put(text(tags::SOP_INSTANCE_UID, VR::UI, instance_uid.clone()));
    obj.put(text(tags::MODALITY, VR::CS, "CT".into()));
    obj.put(text(
        tags::SERIES_INSTANCE_UID,
        VR::UI,
        first.series_uid.clone(),
    ));
    obj.put(text(
        tags::NUMBER_OF_FRAMES,
        VR::IS,
        slices.len().to_string(),
    ));
    let [r, c] = first.orientation;
    let mut shared = InMemDicomObject::new_empty();
    shared.put(sequence(
        tags::PLANE_ORIENTATION_SEQUENCE,
        vec![holding(text(
            tags::IMAGE_ORIENTATION_PATIENT,
            VR::DS,
            multi(&[r.x, r.y, r.z, c.x, c.y, c.z]),
        ))],
    ));
    shared.put(sequence(
        tags::PIXEL_MEASURES_SEQUENCE,
        vec![holding(text(
            tags::PIXEL_SPACING,
            VR::DS,
            multi(&first.pixel_spacing),
        ))],
    ));
    let mut transform = InMemDicomObject::new_empty();
    transform.put(text(tags::RESCALE_SLOPE, VR::DS, ds(first.slope)));
    transform.put(text(tags::RESCALE_INTERCEPT, VR::DS, ds(first.intercept)));
    transform.put(text(tags::RESCALE_TYPE, VR::LO, "HU".into()));
    shared.put(sequence(
        tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE,
        vec![transform],
    ));
    obj.put(sequence(
        tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE,
        vec![shared],
    ));
    let frames = slices
        .iter()
        .map(|s| {
            holding(sequence(
                tags::PLANE_POSITION_SEQUENCE,
                vec![holding(text(
                    tags::IMAGE_POSITION_PATIENT,
                    VR::DS,
                    multi(&s.position.to_array()),
                ))],
            ))
        })
        .collect();
    obj.put(sequence(tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE, frames));
    put_pixel_module(&mut obj, first.rows, first.columns);
    let stored: Vec<u16> = slices
        .iter()
        .flat_map(|s| s.stored.iter().copied())
        .collect();
    obj.put(DataElement::new(
        tags::PIXEL_DATA,
        VR::OW,
        PrimitiveValue::U16(stored.into()),
    ));
    obj.with_meta(
        FileMetaTableBuilder::new()
            .transfer_syntax("1.2.840.10008.1.2.1")
            .media_storage_sop_class_uid(sop_class)
            .media_storage_sop_instance_uid(&instance_uid),
    )
    .unwrap()
    .write_to_file(path)
    .unwrap();
}
