//! DICOM (feature `dicom`, through dicom-rs): a series from a folder (searched
//! recursively) or a DICOMDIR, or one multi-frame file. One Series Instance UID is read;
//! slices are sorted by ImagePositionPatient · normal (normal = row × column direction of
//! ImageOrientationPatient) and must be equally spaced; Rescale Slope/Intercept are applied
//! (CT in Hounsfield units); the world is LPS, as DICOM's patient frame is.
//!
//! Refused, each with a one-line error: several series without a choice, missing or
//! duplicate slices, slices of different sizes, orientations or pixel spacings, unequal
//! slice spacing (isocast does not resample), colour images, a transfer syntax dicom-rs
//! cannot decode here, files it cannot parse (truncated, say).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_encoding::transfer_syntax::TransferSyntaxIndex;
use dicom_object::{DefaultDicomObject, OpenFileOptions};
use dicom_pixeldata::PixelDecoder;
use dicom_transfer_syntax_registry::TransferSyntaxRegistry;
use glam::{DMat3, DVec3};

use super::dicom_header::{int, text, SliceHeader};
use super::world::{Space, WorldTransform};
use super::{Volume, VoxelData};
use crate::error::{Error, Result};

fn bad(what: impl Into<String>) -> Error {
    Error::BadVolume(what.into())
}

/// Media Storage Directory Storage: the SOP class of a DICOMDIR.
const DICOMDIR_CLASS: &str = "1.2.840.10008.1.3.10";

/// A relative tolerance for positions and spacings: DICOM writes decimal strings of up to
/// 16 characters, so equal spacings agree to far better than this; a missing slice or a
/// real difference is far larger.
const RELATIVE_TOLERANCE: f64 = 1e-3;

/// An error's message with its causes, on one line (dicom-rs nests the useful part).
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let next = s.to_string();
        if !text.contains(&next) {
            text.push_str(": ");
            text.push_str(&next);
        }
        source = s.source();
    }
    text.replace('\n', " ")
}

fn open(path: &Path, headers_only: bool) -> Result<DefaultDicomObject> {
    let options = OpenFileOptions::new();
    let options = if headers_only {
        options.read_until(tags::PIXEL_DATA)
    } else {
        options
    };
    options.open_file(path).map_err(|e| {
        bad(format!(
            "{}: cannot read as DICOM (truncated or corrupt?): {}",
            path.display(),
            chain(&e)
        ))
    })
}

/// Every regular file under `dir`, sorted, recursively.
fn files_under(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::Io {
        context: format!("listing {}", dir.display()),
        source: e,
    })?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            files_under(&p, out)?;
        } else if p.is_file() {
            out.push(p);
        }
    }
    Ok(())
}

/// The image files a DICOMDIR names (its IMAGE records' Referenced File IDs), relative to
/// its folder.
fn dicomdir_images(path: &Path, dir: &DefaultDicomObject) -> Result<Vec<PathBuf>> {
    let base = path.parent().unwrap_or(Path::new("."));
    let records = dir
        .element_opt(tags::DIRECTORY_RECORD_SEQUENCE)
        .ok()
        .flatten()
        .and_then(|e| e.items())
        .ok_or_else(|| {
            bad(format!(
                "{}: DICOMDIR has no directory records",
                path.display()
            ))
        })?;
    let mut files = Vec::new();
    for record in records {
        let Some(id) = record
            .element_opt(tags::REFERENCED_FILE_ID)
            .ok()
            .flatten()
            .and_then(|e| e.to_multi_str().ok())
        else {
            continue;
        };
        let kind = text(record, tags::DIRECTORY_RECORD_TYPE).unwrap_or_default();
        if kind != "IMAGE" {
            continue;
        }
        let mut file = base.to_path_buf();
        for part in id.iter() {
            file.push(part.trim());
        }
        files.push(file);
    }
    if files.is_empty() {
        return Err(bad(format!(
            "{}: DICOMDIR names no image files",
            path.display()
        )));
    }
    Ok(files)
}

fn is_dicomdir(obj: &DefaultDicomObject) -> bool {
    obj.meta()
        .media_storage_sop_class_uid()
        .trim_end_matches('\0')
        == DICOMDIR_CLASS
}

fn has_preamble(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 132];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok()
        && &head[128..] == b"DICM"
}

/// Loads one series from a folder, a DICOMDIR or a file; `series` picks a Series Instance
/// UID where there are several.
pub fn load(path: &Path, series: Option<&str>) -> Result<Volume> {
    let (uid, slices) = series_slices(path, series)?;
    assemble(path, &uid, &slices)
}

/// The headers of one series' files (its UID and slices) from a folder, a DICOMDIR or a
/// file; `series` picks a Series Instance UID where there are several.
pub(crate) fn series_slices(
    path: &Path,
    series: Option<&str>,
) -> Result<(String, Vec<SliceHeader>)> {
    let mut headers = Vec::new();
    if path.is_dir() {
        let mut files = Vec::new();
        files_under(path, &mut files)?;
        for file in files.iter().filter(|f| has_preamble(f)) {
            let obj = open(file, true)?;
            if is_dicomdir(&obj) {
                continue;
            }
            headers.push(SliceHeader::read(file, &obj)?);
        }
        if headers.is_empty() {
            return Err(bad(format!(
                "{} is not a regular file, and holds no DICOM files to read as a series",
                path.display()
            )));
        }
    } else {
        let obj = open(path, true)?;
        if is_dicomdir(&obj) {
            for file in dicomdir_images(path, &obj)? {
                let image = open(&file, true)?;
                headers.push(SliceHeader::read(&file, &image)?);
            }
        } else {
            headers.push(SliceHeader::read(path, &obj)?);
        }
    }
    let mut by_series: BTreeMap<String, Vec<SliceHeader>> = BTreeMap::new();
    for h in headers {
        by_series.entry(h.series.clone()).or_default().push(h);
    }
    let list = |m: &BTreeMap<String, Vec<SliceHeader>>| {
        m.iter()
            .map(|(uid, files)| format!("{uid} ({} files)", files.len()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (uid, slices) = match series {
        Some(want) => {
            let listed = list(&by_series);
            by_series.remove_entry(want).ok_or_else(|| {
                bad(format!(
                    "{}: no series {want}; the series are: {listed}",
                    path.display()
                ))
            })?
        }
        None if by_series.len() > 1 => {
            return Err(bad(format!(
                "{} holds {} series; pick one with --series UID: {}",
                path.display(),
                by_series.len(),
                list(&by_series)
            )))
        }
        None => by_series.pop_first().expect("at least one header"),
    };
    Ok((uid, slices))
}

/// One frame to stack: its file, frame number and position along the normal.
struct Plane {
    file: usize,
    frame: u32,
    position: DVec3,
    depth: f64,
}

/// Where a series' frames go: the planes in order along the normal, and the grid.
pub(crate) struct Geometry {
    planes: Vec<Plane>,
    /// Samples along x (columns), y (rows) and z (planes).
    pub dims: [u32; 3],
    /// The index→world affine, LPS.
    pub world: WorldTransform,
}

/// Assembles one series' slices into a volume (decoding every file).
pub(crate) fn assemble(path: &Path, uid: &str, slices: &[SliceHeader]) -> Result<Volume> {
    let geometry = geometry(uid, slices)?;
    fill(path, slices, geometry)
}

/// Sorts and checks the slices' planes (sizes, orientation, spacing, gaps), reading no
/// pixel data.
pub(crate) fn geometry(uid: &str, slices: &[SliceHeader]) -> Result<Geometry> {
    let first = &slices[0];
    let name = first.path.display().to_string();
    let (rows, columns) = (first.rows, first.columns);
    let orientation = first.orientation.ok_or_else(|| {
        bad(format!(
            "{name}: no ImageOrientationPatient (series {uid}); isocast needs the slice orientation"
        ))
    })?;
    let pixel_spacing = first
        .pixel_spacing
        .ok_or_else(|| bad(format!("{name}: no PixelSpacing (series {uid})")))?;
    let [row_dir, column_dir] = orientation.map(|d| d.normalize_or_zero());
    let normal = row_dir.cross(column_dir);
    if normal.length() < 0.5 {
        return Err(bad(format!(
            "{name}: ImageOrientationPatient {orientation:?} has parallel or zero directions"
        )));
    }
    let normal = normal.normalize();
    let mut planes = Vec::new();
    for (index, s) in slices.iter().enumerate() {
        let other = s.path.display();
        if (s.rows, s.columns) != (rows, columns) {
            return Err(bad(format!(
                "mixed slice sizes in series {uid}: {name} is {columns}x{rows}, {other} is {}x{}",
                s.columns, s.rows
            )));
        }
        let o = s.orientation.ok_or_else(|| {
            bad(format!(
                "{other}: no ImageOrientationPatient (series {uid})"
            ))
        })?;
        let apart = (o[0].normalize_or_zero() - row_dir)
            .length()
            .max((o[1].normalize_or_zero() - column_dir).length());
        if apart > RELATIVE_TOLERANCE {
            return Err(bad(format!(
                "inconsistent orientation in series {uid}: {name} and {other} differ in ImageOrientationPatient"
            )));
        }
        let ps = s.pixel_spacing.unwrap_or([f64::NAN; 2]);
        let close =
            |a: usize| (ps[a] - pixel_spacing[a]).abs() <= RELATIVE_TOLERANCE * pixel_spacing[a];
        if !(close(0) && close(1)) {
            return Err(bad(format!(
                "inconsistent pixel spacing in series {uid}: {name} has {pixel_spacing:?}, {other} has {ps:?}"
            )));
        }
        for (frame, p) in s.positions.iter().enumerate() {
            let position =
                p.ok_or_else(|| bad(format!("{other}: no ImagePositionPatient (series {uid})")))?;
            planes.push(Plane {
                file: index,
                frame: frame as u32,
                position,
                depth: position.dot(normal),
            });
        }
    }
    planes.sort_by(|a, b| a.depth.total_cmp(&b.depth));
    let in_plane = pixel_spacing[0].min(pixel_spacing[1]);
    let where_ = |p: &Plane| {
        let s = &slices[p.file];
        if s.frames > 1 {
            format!("{} frame {}", s.path.display(), p.frame)
        } else {
            s.path.display().to_string()
        }
    };
    for pair in planes.windows(2) {
        if (pair[1].depth - pair[0].depth).abs() <= RELATIVE_TOLERANCE * in_plane {
            return Err(bad(format!(
                "duplicate slice in series {uid}: {} and {} are both at {:.3} mm along the normal",
                where_(&pair[0]),
                where_(&pair[1]),
                pair[0].depth
            )));
        }
    }
    let slice_step = if planes.len() > 1 {
        let gaps: Vec<f64> = planes.windows(2).map(|p| p[1].depth - p[0].depth).collect();
        let smallest = gaps.iter().copied().fold(f64::INFINITY, f64::min);
        for (k, &gap) in gaps.iter().enumerate() {
            if (gap - smallest).abs() > RELATIVE_TOLERANCE * smallest.max(in_plane) {
                let ratio = gap / smallest;
                let what = if (ratio - ratio.round()).abs() < 0.05 {
                    format!("{} missing slice(s)", ratio.round() as i64 - 1)
                } else {
                    "non-uniform slice spacing (isocast does not resample)".to_string()
                };
                return Err(bad(format!(
                    "{what} in series {uid}: {:.4} mm between {} and {}, {smallest:.4} mm elsewhere",
                    gap,
                    where_(&planes[k]),
                    where_(&planes[k + 1])
                )));
            }
        }
        // The grid's third axis as the positions give it (equal to the normal unless the
        // slices are sheared, which the renderer then refuses).
        let n = planes.len() - 1;
        let step = (planes[n].position - planes[0].position) / n as f64;
        for (k, p) in planes.iter().enumerate() {
            let expected = planes[0].position + step * k as f64;
            if (p.position - expected).length() > RELATIVE_TOLERANCE * in_plane.max(smallest) * 10.0
            {
                return Err(bad(format!(
                    "inconsistent slice positions in series {uid}: {} is {:.3} mm off the line through the others",
                    where_(p),
                    (p.position - expected).length()
                )));
            }
        }
        step
    } else {
        normal * first.slice_thickness.filter(|t| *t > 0.0).unwrap_or(1.0)
    };
    // Index x runs along a row (between columns), y down the columns (between rows).
    let axes = DMat3::from_cols(
        row_dir * pixel_spacing[1],
        column_dir * pixel_spacing[0],
        slice_step,
    );
    let world = WorldTransform::new(planes[0].position, axes, Space::Lps)
        .map_err(|e| bad(format!("series {uid}: {e}")))?;
    let dims = [columns, rows, planes.len() as u32];
    Ok(Geometry {
        planes,
        dims,
        world,
    })
}

/// Decodes the slices' files into the planes of `geometry`.
fn fill(path: &Path, slices: &[SliceHeader], geometry: Geometry) -> Result<Volume> {
    let Geometry {
        planes,
        dims,
        world,
    } = geometry;
    let [columns, rows, _] = dims;
    let per_slice = rows as usize * columns as usize;
    let mut samples = vec![0f32; per_slice * planes.len()];
    // Decode each file once, then place its frames.
    for (index, s) in slices.iter().enumerate() {
        let frames = decode_frames(&s.path, per_slice, s.frames)?;
        for (z, plane) in planes.iter().enumerate().filter(|(_, p)| p.file == index) {
            let frame = &frames[plane.frame as usize * per_slice..][..per_slice];
            samples[z * per_slice..][..per_slice].copy_from_slice(frame);
        }
    }
    let data = narrowest(samples);
    let stem = if path.is_dir() {
        path.file_name()
    } else {
        path.file_stem()
    };
    let name = stem.and_then(|s| s.to_str()).unwrap_or("dicom").to_string();
    let spacing = world.spacing().map(|s| s as f32);
    let mut volume = Volume::new(name, dims, spacing, data)?;
    volume.set_world(world)?;
    Ok(volume)
}

/// All frames of one file in modality units (Rescale Slope/Intercept applied), f32.
fn decode_frames(path: &Path, per_slice: usize, frames: u32) -> Result<Vec<f32>> {
    let name = path.display();
    let obj = open(path, false)?;
    let uid = obj.meta().transfer_syntax().to_string();
    let syntax = TransferSyntaxRegistry
        .get(&uid)
        .ok_or_else(|| bad(format!("{name}: unknown transfer syntax {uid}")))?;
    if syntax.is_unsupported_pixel_encapsulation() || !syntax.can_decode_all() {
        return Err(bad(format!(
            "{name}: transfer syntax {} ({uid}) is not supported (this build decodes uncompressed, RLE and JPEG baseline/extended/lossless)",
            syntax.name()
        )));
    }
    let samples = int(&obj, tags::SAMPLES_PER_PIXEL).unwrap_or(1);
    if samples != 1 {
        return Err(bad(format!(
            "{name}: {samples} samples per pixel (colour); isocast reads greyscale images"
        )));
    }
    if obj.element_opt(tags::PIXEL_DATA).ok().flatten().is_none() {
        return Err(bad(format!("{name}: no pixel data")));
    }
    let decoded = obj.decode_pixel_data().map_err(|e| {
        bad(format!(
            "{name}: decoding pixel data ({}, truncated?): {}",
            syntax.name(),
            chain(&e)
        ))
    })?;
    let values: Vec<f32> = decoded
        .to_vec::<f32>()
        .map_err(|e| bad(format!("{name}: converting pixel data: {}", chain(&e))))?;
    let expected = per_slice * frames as usize;
    if values.len() != expected {
        return Err(bad(format!(
            "{name}: pixel data holds {} samples, the header says {expected} (truncated?)",
            values.len()
        )));
    }
    Ok(values)
}

/// The samples in the smallest type that holds them exactly: i16 (Hounsfield units fit),
/// u16, else f32.
pub(crate) fn narrowest(samples: Vec<f32>) -> VoxelData {
    let whole = samples.iter().all(|v| v.fract() == 0.0);
    let (lo, hi) = samples
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    if whole && lo >= f32::from(i16::MIN) && hi <= f32::from(i16::MAX) {
        VoxelData::I16(samples.iter().map(|&v| v as i16).collect())
    } else if whole && lo >= 0.0 && hi <= f32::from(u16::MAX) {
        VoxelData::U16(samples.iter().map(|&v| v as u16).collect())
    } else {
        VoxelData::F32(samples)
    }
}
