//! What one DICOM file says about its place in a series (feature `dicom`): size, frames,
//! orientation, pixel spacing, positions (per frame for enhanced multi-frame and RT Dose)
//! and its temporal position; read from the header, without the pixel data.

use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_object::{DefaultDicomObject, InMemDicomObject};
use glam::DVec3;

use crate::error::{Error, Result};

fn bad(what: impl Into<String>) -> Error {
    Error::BadVolume(what.into())
}

pub(crate) fn text(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<String> {
    let element = obj.element_opt(tag).ok().flatten()?;
    let value = element.to_str().ok()?;
    let value = value.trim_end_matches(['\0', ' ']).trim();
    (!value.is_empty()).then(|| value.to_string())
}

fn floats(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<Vec<f64>> {
    obj.element_opt(tag).ok().flatten()?.to_multi_float64().ok()
}

pub(crate) fn int(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<i64> {
    obj.element_opt(tag).ok().flatten()?.to_int::<i64>().ok()
}

/// The first item of sequence `tag` in `obj`.
pub(crate) fn item(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<&InMemDicomObject> {
    obj.element_opt(tag).ok().flatten()?.items()?.first()
}

/// What one file says about its place in a series.
#[derive(Clone, Debug)]
pub(crate) struct SliceHeader {
    pub(crate) path: PathBuf,
    pub(crate) series: String,
    pub(crate) rows: u32,
    pub(crate) columns: u32,
    pub(crate) frames: u32,
    /// Unit row direction (increasing column index) and column direction (increasing row).
    pub(crate) orientation: Option<[DVec3; 2]>,
    /// [between rows, between columns], mm.
    pub(crate) pixel_spacing: Option<[f64; 2]>,
    /// ImagePositionPatient of each frame (one for a single-frame file).
    pub(crate) positions: Vec<Option<DVec3>>,
    pub(crate) slice_thickness: Option<f64>,
    /// TemporalPositionIdentifier (0020,0100): the phase of a multi-phase series.
    pub(crate) temporal_position: Option<i64>,
    /// TriggerTime (0018,1060), ms after the R wave.
    pub(crate) trigger_time: Option<f64>,
}

fn orientation_of(values: Option<Vec<f64>>) -> Option<[DVec3; 2]> {
    let v = values?;
    (v.len() == 6).then(|| [DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5])])
}

fn position_of(values: Option<Vec<f64>>) -> Option<DVec3> {
    let v = values?;
    (v.len() == 3).then(|| DVec3::new(v[0], v[1], v[2]))
}

fn spacing_of(values: Option<Vec<f64>>) -> Option<[f64; 2]> {
    let v = values?;
    (v.len() == 2).then(|| [v[0], v[1]])
}

impl SliceHeader {
    pub(crate) fn read(path: &Path, obj: &DefaultDicomObject) -> Result<Self> {
        let name = path.display();
        let rows = int(obj, tags::ROWS)
            .ok_or_else(|| bad(format!("{name}: no Rows: not an image (no pixel data?)")))?;
        let columns = int(obj, tags::COLUMNS)
            .ok_or_else(|| bad(format!("{name}: no Columns: not an image (no pixel data?)")))?;
        let frames = int(obj, tags::NUMBER_OF_FRAMES).unwrap_or(1).max(1);
        let mut orientation = orientation_of(floats(obj, tags::IMAGE_ORIENTATION_PATIENT));
        let mut pixel_spacing = spacing_of(floats(obj, tags::PIXEL_SPACING));
        let mut slice_thickness =
            floats(obj, tags::SLICE_THICKNESS).and_then(|v| v.first().copied());
        let top = position_of(floats(obj, tags::IMAGE_POSITION_PATIENT));
        let mut positions = vec![top];
        if frames > 1 {
            // Enhanced multi-frame: orientation and spacing shared, a position per frame.
            if let Some(shared) = item(obj, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE) {
                if let Some(o) = item(shared, tags::PLANE_ORIENTATION_SEQUENCE) {
                    orientation =
                        orientation_of(floats(o, tags::IMAGE_ORIENTATION_PATIENT)).or(orientation);
                }
                if let Some(m) = item(shared, tags::PIXEL_MEASURES_SEQUENCE) {
                    pixel_spacing = spacing_of(floats(m, tags::PIXEL_SPACING)).or(pixel_spacing);
                    slice_thickness = floats(m, tags::SLICE_THICKNESS)
                        .and_then(|v| v.first().copied())
                        .or(slice_thickness);
                }
            }
            let per_frame = obj
                .element_opt(tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE)
                .ok()
                .flatten()
                .and_then(|e| e.items());
            positions = if let Some(items) = per_frame {
                if let Some(o) = items
                    .first()
                    .and_then(|f| item(f, tags::PLANE_ORIENTATION_SEQUENCE))
                {
                    orientation =
                        orientation.or(orientation_of(floats(o, tags::IMAGE_ORIENTATION_PATIENT)));
                }
                items
                    .iter()
                    .map(|f| {
                        item(f, tags::PLANE_POSITION_SEQUENCE)
                            .and_then(|p| position_of(floats(p, tags::IMAGE_POSITION_PATIENT)))
                    })
                    .collect()
            } else if let (Some(offsets), Some(first), Some([row, column])) = (
                floats(obj, tags::GRID_FRAME_OFFSET_VECTOR),
                top,
                orientation,
            ) {
                // RT Dose: frame offsets along the normal from the first frame's position.
                let normal = row.cross(column);
                offsets.iter().map(|&o| Some(first + normal * o)).collect()
            } else {
                return Err(bad(format!(
                    "{name}: {frames} frames without per-frame positions (no Per-frame Functional Groups or Grid Frame Offset Vector)"
                )));
            };
            if positions.len() != frames as usize {
                return Err(bad(format!(
                    "{name}: {frames} frames but {} frame positions",
                    positions.len()
                )));
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            series: text(obj, tags::SERIES_INSTANCE_UID).unwrap_or_else(|| "(none)".into()),
            rows: u32::try_from(rows).unwrap_or(0),
            columns: u32::try_from(columns).unwrap_or(0),
            frames: frames as u32,
            orientation,
            pixel_spacing,
            positions,
            slice_thickness,
            temporal_position: int(obj, tags::TEMPORAL_POSITION_IDENTIFIER),
            trigger_time: floats(obj, tags::TRIGGER_TIME).and_then(|v| v.first().copied()),
        })
    }
}
