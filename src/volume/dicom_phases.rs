//! A DICOM series of several temporal positions (feature `dicom`) as time steps: its
//! files split into phases by TemporalPositionIdentifier (0020,0100), or TriggerTime
//! (0018,1060) where no file has the former, each phase assembled as a single series is.
//! Every phase must have the same slices (count, size, positions); the voxel type is
//! the first phase's, and a later phase whose values it cannot hold is refused.
//!
//! Not split: the frames of one multi-frame file (each file belongs to one phase).

use std::path::{Path, PathBuf};

use super::dicom::{assemble, geometry, series_slices};
use super::dicom_header::SliceHeader;
use super::sequence::StepHeader;
use super::{Volume, VoxelData, VoxelType};
use crate::error::{Error, Result};

fn bad(what: impl Into<String>) -> Error {
    Error::BadVolume(what.into())
}

/// The phases of one DICOM series.
#[derive(Clone, Debug)]
pub(crate) struct Phases {
    path: PathBuf,
    uid: String,
    name: String,
    phases: Vec<Vec<SliceHeader>>,
    header: StepHeader,
}

/// The phase key of a slice: its temporal position, or its trigger time.
fn key(s: &SliceHeader, by_position: bool) -> Option<f64> {
    if by_position {
        s.temporal_position.map(|p| p as f64)
    } else {
        s.trigger_time
    }
}

fn distinct(values: impl Iterator<Item = Option<f64>>) -> usize {
    let mut v: Vec<f64> = values.flatten().collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v.len()
}

impl Phases {
    /// Reads the headers of the series at `path` (`series` picks one) and splits them
    /// into phases; decodes the first phase to learn the voxel type.
    pub fn open(path: &Path, series: Option<&str>) -> Result<Self> {
        let (uid, slices) = series_slices(path, series)?;
        let by_position = distinct(slices.iter().map(|s| key(s, true))) >= 2;
        let split = by_position || distinct(slices.iter().map(|s| key(s, false))) >= 2;
        let mut phases: Vec<(f64, Vec<SliceHeader>)> = Vec::new();
        if split {
            let what = if by_position {
                "TemporalPositionIdentifier"
            } else {
                "TriggerTime"
            };
            for s in slices {
                let k = key(&s, by_position).ok_or_else(|| {
                    bad(format!(
                        "{}: no {what} while other files of series {uid} have one",
                        s.path.display()
                    ))
                })?;
                match phases.iter_mut().find(|(p, _)| *p == k) {
                    Some((_, list)) => list.push(s),
                    None => phases.push((k, vec![s])),
                }
            }
            phases.sort_by(|a, b| a.0.total_cmp(&b.0));
        } else {
            phases.push((0.0, slices));
        }
        let phases: Vec<Vec<SliceHeader>> = phases.into_iter().map(|(_, s)| s).collect();
        let first = geometry(&uid, &phases[0])?;
        for (t, phase) in phases.iter().enumerate().skip(1) {
            let g = geometry(&uid, phase)?;
            let close = (g.world.origin - first.world.origin).length()
                + (g.world.axes - first.world.axes)
                    .abs()
                    .to_cols_array()
                    .iter()
                    .sum::<f64>()
                <= 1e-6
                    * first
                        .world
                        .spacing()
                        .iter()
                        .fold(1.0, |a: f64, &b| a.max(b));
            if g.dims != first.dims || !close {
                return Err(bad(format!(
                    "phase {t} of series {uid} has {} slices of {}x{} at different positions than phase 0 ({} slices of {}x{}); each phase needs the same slices",
                    g.dims[2], g.dims[0], g.dims[1], first.dims[2], first.dims[0], first.dims[1]
                )));
            }
        }
        let volume = assemble(path, &uid, &phases[0])?;
        let header = StepHeader {
            dims: volume.dims,
            voxel_type: volume.voxel_type(),
            world: volume.world,
            spacing: volume.spacing,
        };
        Ok(Self {
            path: path.to_path_buf(),
            uid,
            name: volume.name,
            phases,
            header,
        })
    }

    /// Number of phases.
    pub fn len(&self) -> usize {
        self.phases.len()
    }

    /// The series' name (the folder's, or the file's stem).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// What every phase shares.
    pub fn header(&self) -> &StepHeader {
        &self.header
    }

    /// "t=3", with the phase's trigger time when its files give one.
    pub fn label(&self, t: usize) -> String {
        match self.phases.get(t).and_then(|p| p[0].trigger_time) {
            Some(ms) => format!("t={t} ({ms} ms)"),
            None => format!("t={t}"),
        }
    }

    /// Phase `t` (< `len`) assembled, in the first phase's type and placement.
    pub fn load(&self, t: usize) -> Result<Volume> {
        let mut volume = assemble(&self.path, &self.uid, &self.phases[t])?;
        let target = self.header.voxel_type;
        if volume.voxel_type() != target {
            volume.data = convert(&volume.data, target).ok_or_else(|| {
                bad(format!(
                    "phase {t} of series {} has values that {} (phase 0's type) cannot hold",
                    self.uid,
                    target.name()
                ))
            })?;
        }
        // Within 1e-6 of phase 0 (checked at open): exactly the series' placement.
        volume.world = self.header.world;
        volume.spacing = self.header.spacing;
        Ok(volume)
    }
}

/// The samples as `target`, if it holds them all exactly.
fn convert(data: &VoxelData, target: VoxelType) -> Option<VoxelData> {
    let mut values = Vec::with_capacity(data.len());
    data.for_each(|v| values.push(v));
    let fits = |lo: f64, hi: f64| values.iter().all(|&v| v >= lo && v <= hi);
    match target {
        VoxelType::I16 if fits(f64::from(i16::MIN), f64::from(i16::MAX)) => {
            Some(VoxelData::I16(values.iter().map(|&v| v as i16).collect()))
        }
        VoxelType::U16 if fits(0.0, f64::from(u16::MAX)) => {
            Some(VoxelData::U16(values.iter().map(|&v| v as u16).collect()))
        }
        VoxelType::F32 => Some(VoxelData::F32(values.iter().map(|&v| v as f32).collect())),
        _ => None,
    }
}
