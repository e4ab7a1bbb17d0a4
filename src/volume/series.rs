//! A time series of 3D volumes of one grid, loaded a step at a time: from a 4D NIfTI-1 or
//! NRRD file, a numbered file sequence (a `*`/`?` pattern), a DICOM series of several
//! temporal positions, a single 3D file (a series of one), or volumes in memory. It
//! holds only what the steps share (grid, type, placement) and where each step is; a
//! step's samples are read by [`TimeSeries::step`] and owned by the caller, so the steps
//! in use are the only ones resident. It does not cache steps or interpolate between them.
//!
//! NRRD steps must run along the last (non-spatial) axis; a 4D NRRD whose non-spatial
//! axis comes first (interleaved steps) is refused with a hint to permute it.

use std::path::{Path, PathBuf};

use super::sequence::{self, StepHeader};
use super::stacked::Stacked;
use super::world::WorldTransform;
use super::{nifti, nrrd, RawOptions, Volume, VoxelType};
use crate::error::{Error, Result};

fn bad(what: impl Into<String>) -> Error {
    Error::BadVolume(what.into())
}

/// A time series of 3D volumes sharing dimensions, voxel type and world placement, read
/// step by step on demand.
#[derive(Clone, Debug)]
pub struct TimeSeries {
    name: String,
    /// What every step's file says (checked against each loaded step).
    header: StepHeader,
    /// Index-space placement after [`use_index_space`](TimeSeries::use_index_space).
    index_world: Option<WorldTransform>,
    raw: RawOptions,
    step_seconds: Option<f64>,
    source: Source,
}

/// Where the steps come from.
#[derive(Clone, Debug)]
enum Source {
    /// The steps of one 4D file.
    Stacked(Stacked),
    /// One file per step; `series` is the DICOM series to pick in a single file.
    Files {
        files: Vec<PathBuf>,
        single: bool,
        series: Option<String>,
    },
    /// Volumes in memory.
    Volumes(Vec<Volume>),
    /// The temporal positions of a DICOM series.
    #[cfg(feature = "dicom")]
    Dicom(super::dicom_phases::Phases),
}

impl TimeSeries {
    /// Opens `path` as a time series: a 4D NIfTI-1 (`.nii`, `.nii.gz`; `dim[4]` steps),
    /// a 4D NRRD whose last axis is the non-spatial one, a DICOM folder, DICOMDIR or file
    /// holding a series of several temporal positions (TemporalPositionIdentifier, else
    /// TriggerTime; `dicom` feature), a file sequence given as a pattern with `*` or `?`
    /// in its file name (sorted naturally; where the names differ in one number it must
    /// not skip a step), or any single 3D volume (a series of one). `raw` and `series`
    /// mean what they mean for [`crate::volume::load`]. Each sequence file's header is
    /// checked against the first's (dims, voxel type, placement).
    pub fn open(path: &Path, raw: &RawOptions, series: Option<&str>) -> Result<TimeSeries> {
        if sequence::is_pattern(path) {
            if series.is_some() {
                return Err(bad(format!(
                    "--series picks a DICOM series; {} is a file pattern",
                    path.display()
                )));
            }
            let (name, files) = sequence::expand(path)?;
            return Self::from_files(name, files, raw, false, None);
        }
        if !path.exists() {
            return Err(Error::Io {
                context: format!("reading {}", path.display()),
                source: std::io::Error::from(std::io::ErrorKind::NotFound),
            });
        }
        let lower = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let dicom = path.is_dir()
            || lower == "dicomdir"
            || lower.ends_with(".dcm")
            || super::is_dicom_file(path);
        #[cfg(feature = "dicom")]
        if dicom {
            let phases = super::dicom_phases::Phases::open(path, series)?;
            let header = phases.header().clone();
            let header = match raw.spacing {
                Some(s) => StepHeader::placed(
                    header.dims,
                    header.voxel_type,
                    Some(header.world),
                    header.spacing,
                    Some(s),
                ),
                None => header,
            };
            return Ok(Self {
                name: phases.name().to_string(),
                header,
                index_world: None,
                raw: *raw,
                step_seconds: None,
                source: Source::Dicom(phases),
            });
        }
        let four_d = if dicom || series.is_some() {
            None
        } else if lower.ends_with(".nii") || lower.ends_with(".nii.gz") {
            Self::nifti(path, raw)?
        } else if lower.ends_with(".nrrd") || lower.ends_with(".nhdr") {
            Self::nrrd(path, raw)?
        } else {
            None
        };
        match four_d {
            Some(series) => Ok(series),
            None => {
                let name = path
                    .file_name()
                    .and_then(|n| n.to_str())
                    .unwrap_or("volume")
                    .to_string();
                let series = series.map(String::from);
                Self::from_files(name, vec![path.to_path_buf()], raw, true, series)
            }
        }
    }

    /// A 4D NIfTI-1 file of more than one step (`None`: a 3D file).
    fn nifti(path: &Path, raw: &RawOptions) -> Result<Option<Self>> {
        let (h, gzip) = nifti::read_header(path)?;
        if h.steps == 1 {
            return Ok(None);
        }
        let stacked = Stacked {
            path: path.to_path_buf(),
            start: 0,
            skip: h.vox_offset,
            gzip,
            steps: h.steps,
            dims: h.dims,
            voxel_type: h.voxel_type,
            endian: h.endian,
            scale: h.scale,
        };
        let header = StepHeader::placed(h.dims, h.loaded_type(), h.world, h.spacing, raw.spacing);
        Self::stacked(
            path,
            nifti::stem(path),
            stacked,
            header,
            raw,
            h.step_seconds,
        )
        .map(Some)
    }

    /// A 4D NRRD file of more than one step (`None`: a 3D file).
    fn nrrd(path: &Path, raw: &RawOptions) -> Result<Option<Self>> {
        use std::io::Read;
        let mut head = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(1 << 20).read_to_end(&mut head))
            .map_err(|e| Error::Io {
                context: format!("reading {}", path.display()),
                source: e,
            })?;
        let (h, steps) = nrrd::parse_series_header(&head)
            .map_err(|e| bad(format!("{}: {}", path.display(), message(e))))?;
        if steps == 1 {
            return Ok(None);
        }
        let (data_path, start) = match h.data_file.as_deref() {
            Some(data) => (path.parent().unwrap_or(Path::new(".")).join(data), 0),
            None => (path.to_path_buf(), h.data_offset as u64),
        };
        let stacked = Stacked {
            path: data_path,
            start,
            skip: 0,
            gzip: h.gzip,
            steps,
            dims: h.dims,
            voxel_type: h.voxel_type,
            endian: h.endian,
            scale: None,
        };
        let header = StepHeader::placed(h.dims, h.voxel_type, h.world, h.spacing, raw.spacing);
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("volume")
            .to_string();
        Self::stacked(path, name, stacked, header, raw, None).map(Some)
    }

    fn stacked(
        path: &Path,
        name: String,
        stacked: Stacked,
        header: StepHeader,
        raw: &RawOptions,
        step_seconds: Option<f64>,
    ) -> Result<Self> {
        if stacked.steps == 0 {
            return Err(bad(format!("{} has 0 time steps", path.display())));
        }
        stacked.check_size()?;
        Ok(Self {
            name,
            header,
            index_world: None,
            raw: *raw,
            step_seconds,
            source: Source::Stacked(stacked),
        })
    }

    /// One file per step, each header checked against the first's.
    fn from_files(
        name: String,
        files: Vec<PathBuf>,
        raw: &RawOptions,
        single: bool,
        series: Option<String>,
    ) -> Result<Self> {
        let header = if single && series.is_some() {
            // Only DICOM takes a series, and DICOM has no cheap header: load it.
            let v = super::load(&files[0], raw, series.as_deref())?;
            StepHeader {
                dims: v.dims,
                voxel_type: v.voxel_type(),
                world: v.world,
                spacing: v.spacing,
            }
        } else {
            sequence::step_header(&files[0], raw)?
        };
        for file in &files[1..] {
            let other = sequence::step_header(file, raw)?;
            if let Some(why) = header.difference(&other) {
                return Err(bad(format!(
                    "{} {why} (the first step is {})",
                    file.display(),
                    files[0].display()
                )));
            }
        }
        let name = if single {
            name.trim_end_matches(".gz")
                .rsplit_once('.')
                .map_or(name.as_str(), |(stem, _)| stem)
                .to_string()
        } else {
            name
        };
        Ok(Self {
            name,
            header,
            index_world: None,
            raw: *raw,
            step_seconds: None,
            source: Source::Files {
                files,
                single,
                series,
            },
        })
    }

    /// A series from volumes in memory; each must share dims, voxel type and world
    /// placement (exactly) with the first. An empty list is an error.
    pub fn from_volumes(name: impl Into<String>, steps: Vec<Volume>) -> Result<TimeSeries> {
        let name = name.into();
        let first = steps
            .first()
            .ok_or_else(|| bad(format!("time series {name} has no steps")))?;
        let header = StepHeader {
            dims: first.dims,
            voxel_type: first.voxel_type(),
            world: first.world,
            spacing: first.spacing,
        };
        for (t, v) in steps.iter().enumerate().skip(1) {
            let other = StepHeader {
                dims: v.dims,
                voxel_type: v.voxel_type(),
                world: v.world,
                spacing: v.spacing,
            };
            if let Some(why) = header.difference(&other) {
                return Err(bad(format!("step {t} ({}) {why}", v.name)));
            }
        }
        Ok(Self {
            name,
            header,
            index_world: None,
            raw: RawOptions::default(),
            step_seconds: None,
            source: Source::Volumes(steps),
        })
    }

    /// Number of steps (at least 1).
    pub fn len(&self) -> usize {
        match &self.source {
            Source::Stacked(s) => s.steps as usize,
            Source::Files { files, .. } => files.len(),
            Source::Volumes(v) => v.len(),
            #[cfg(feature = "dicom")]
            Source::Dicom(p) => p.len(),
        }
    }

    /// Always false: a series has at least one step.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Name used in messages: the file's stem, or the pattern's name without wildcards.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Samples along x, y and z of every step.
    pub fn dims(&self) -> [u32; 3] {
        self.header.dims
    }

    /// The sample type of every step.
    pub fn voxel_type(&self) -> VoxelType {
        self.header.voxel_type
    }

    /// The index→world affine of every step.
    pub fn world(&self) -> &WorldTransform {
        self.index_world.as_ref().unwrap_or(&self.header.world)
    }

    /// Drops the world placement of the series and of every step it loads: index space
    /// scaled by the spacing, origin at zero (as [`Volume::use_index_space`]).
    pub fn use_index_space(&mut self) {
        self.index_world = Some(WorldTransform::axis_aligned(self.header.spacing));
    }

    /// Distance between samples along x, y and z (world units).
    pub fn spacing(&self) -> [f32; 3] {
        self.header.spacing
    }

    /// Seconds between steps, where the file says (NIfTI's `pixdim[4]` and `xyzt_units`).
    pub fn step_seconds(&self) -> Option<f64> {
        self.step_seconds
    }

    /// A label for step `t` in messages: the file name for a file sequence, "t=3" for a
    /// 4D file, with the trigger time for DICOM ("t=3 (120 ms)") when the files give one.
    pub fn step_label(&self, t: usize) -> String {
        match &self.source {
            Source::Files { files, .. } => files
                .get(t)
                .and_then(|f| f.file_name())
                .map_or_else(|| format!("t={t}"), |n| n.to_string_lossy().into_owned()),
            #[cfg(feature = "dicom")]
            Source::Dicom(p) => p.label(t),
            _ => format!("t={t}"),
        }
    }

    /// Loads step `t` (an error unless `t < len()`), named the series' name plus the
    /// step ("heart_t3"; a single file keeps its name). A sequence's step is loaded by
    /// [`crate::volume::load`] and checked against the series' dims, type and placement.
    pub fn step(&self, t: usize) -> Result<Volume> {
        let mut volume = self.placed_step(t)?;
        if self.index_world.is_some() {
            volume.use_index_space();
        }
        Ok(volume)
    }

    /// Step `t` in the placement its file gives.
    fn placed_step(&self, t: usize) -> Result<Volume> {
        if t >= self.len() {
            return Err(bad(format!(
                "{} has {} steps (0 to {}); there is no step {t}",
                self.name,
                self.len(),
                self.len() - 1
            )));
        }
        let name = format!("{}_t{t}", self.name);
        match &self.source {
            Source::Stacked(s) => s.read(
                &name,
                t as u32,
                self.raw.stream,
                &self.header.world,
                self.header.spacing,
            ),
            Source::Files {
                files,
                single,
                series,
            } => {
                let mut volume = super::load(&files[t], &self.raw, series.as_deref())?;
                let got = StepHeader {
                    dims: volume.dims,
                    voxel_type: volume.voxel_type(),
                    world: volume.world,
                    spacing: volume.spacing,
                };
                if let Some(why) = self.header.difference(&got) {
                    return Err(bad(format!(
                        "{} {why} (the first step is {})",
                        files[t].display(),
                        files[0].display()
                    )));
                }
                if !single {
                    volume.name = name;
                }
                Ok(volume)
            }
            Source::Volumes(v) => {
                let mut volume = v[t].clone();
                volume.name = name;
                Ok(volume)
            }
            #[cfg(feature = "dicom")]
            Source::Dicom(p) => {
                let mut volume = p.load(t)?;
                if let Some(s) = self.raw.spacing {
                    volume.set_spacing(s)?;
                }
                volume.name = name;
                Ok(volume)
            }
        }
    }
}

/// A `BadVolume` error's message alone (the variant's prefix dropped), else the error.
fn message(e: Error) -> String {
    match e {
        Error::BadVolume(m) => m,
        other => other.to_string(),
    }
}
