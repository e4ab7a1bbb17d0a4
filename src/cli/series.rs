//! The command line's time steps: `--time T|all`, the series it opens, and the numbered
//! names of the images a series writes.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use crate::cli::args::{VolumeArgs, WorldArg};
use crate::volume::TimeSeries;

/// Which steps of a time series to render: `--time 3` or `--time all`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeArg {
    /// One step (from 0).
    Step(usize),
    /// Every step, in order.
    All,
}

impl std::str::FromStr for TimeArg {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s.eq_ignore_ascii_case("all") {
            return Ok(Self::All);
        }
        s.trim()
            .parse::<usize>()
            .map(Self::Step)
            .map_err(|_| format!("time \"{s}\" is not a step number (from 0) or \"all\""))
    }
}

impl TimeArg {
    /// The steps of a series of `len` steps this names.
    pub fn steps(self, len: usize) -> Result<Vec<usize>> {
        match self {
            Self::All => Ok((0..len).collect()),
            Self::Step(t) if t < len => Ok(vec![t]),
            Self::Step(t) => bail!(
                "--time {t} is past the last step ({} steps: 0 to {})",
                len,
                len - 1
            ),
        }
    }
}

impl VolumeArgs {
    /// The time series `--volume` names (a 4D file, a numbered sequence or glob, a
    /// multi-phase DICOM series, or one 3D volume as a series of one).
    pub fn load_series(&self) -> Result<TimeSeries> {
        let Some(path) = &self.volume else {
            bail!("--time needs --volume: a built-in volume has no time steps");
        };
        let mut series = TimeSeries::open(path, &self.raw.raw_options(), self.series.as_deref())?;
        if self.world == WorldArg::Index {
            series.use_index_space();
        }
        Ok(series)
    }
}

/// Whether `path` names several files (a glob pattern in its file name).
pub fn is_pattern(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.contains(['*', '?']))
}

/// Whether `path` is a NIfTI or NRRD file of several time steps (from its header; a
/// multi-phase DICOM series is found by opening it).
pub fn is_4d_file(path: &Path) -> bool {
    let name = path.to_string_lossy().to_ascii_lowercase();
    [".nii", ".nii.gz", ".nrrd", ".nhdr"]
        .iter()
        .any(|ext| name.ends_with(ext))
        && TimeSeries::open(path, &Default::default(), None).is_ok_and(|s| s.len() > 1)
}

/// The volume `isocast info` describes, and the steps' labels when `path` is a time series
/// (a pattern, a 4D file, or what does not load as one volume but opens as a series).
pub fn info_volume(
    path: &Path,
    raw: &crate::volume::RawOptions,
    series_uid: Option<&str>,
) -> Result<(crate::Volume, Option<TimeSeries>)> {
    // A series where it opens as one of several steps; otherwise the volume's own error.
    let as_series = |load_error: Option<crate::Error>| {
        let opened = TimeSeries::open(path, raw, series_uid);
        match (opened, load_error) {
            (Ok(series), e) if series.len() > 1 || e.is_none() => {
                let first = crate::render::series::read_step(&series, 0)?;
                Ok((first, Some(series)))
            }
            (_, Some(e)) | (Err(e), None) => Err(e.into()),
            (Ok(_), None) => unreachable!("matched by the first arm"),
        }
    };
    if is_pattern(path) || is_4d_file(path) {
        return as_series(None);
    }
    match crate::volume::load(path, raw, series_uid) {
        Ok(volume) => Ok((volume, None)),
        Err(e) => as_series(Some(e)),
    }
}

/// `OUT.png` for step `step` of a series rendered whole (`--time all`) and frame `orbit`
/// of an orbit: `OUT_t0003.png`, `OUT_t0003_0001.png`, or `OUT_0001.png` without steps.
pub fn frame_name(path: &Path, step: Option<usize>, orbit: Option<u32>) -> PathBuf {
    if step.is_none() && orbit.is_none() {
        return path.to_path_buf();
    }
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("frame");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("png");
    let step = step.map_or(String::new(), |t| format!("_t{t:04}"));
    let orbit = orbit.map_or(String::new(), |i| format!("_{i:04}"));
    path.with_file_name(format!("{stem}{step}{orbit}.{ext}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_arguments_parse_and_name_their_steps() {
        assert_eq!("all".parse::<TimeArg>(), Ok(TimeArg::All));
        assert_eq!("3".parse::<TimeArg>(), Ok(TimeArg::Step(3)));
        assert!("-1".parse::<TimeArg>().is_err());
        assert!("x".parse::<TimeArg>().is_err());
        assert_eq!(TimeArg::All.steps(3).unwrap(), vec![0, 1, 2]);
        assert_eq!(TimeArg::Step(2).steps(3).unwrap(), vec![2]);
        let past = TimeArg::Step(3).steps(3).unwrap_err().to_string();
        assert!(past.contains("0 to 2"), "{past}");
    }

    #[test]
    fn series_frames_are_numbered_by_step_then_orbit() {
        let out = Path::new("dir/out.png");
        assert_eq!(frame_name(out, None, None), PathBuf::from("dir/out.png"));
        assert_eq!(
            frame_name(out, None, Some(7)),
            PathBuf::from("dir/out_0007.png")
        );
        assert_eq!(
            frame_name(out, Some(3), None),
            PathBuf::from("dir/out_t0003.png")
        );
        assert_eq!(
            frame_name(out, Some(3), Some(1)),
            PathBuf::from("dir/out_t0003_0001.png")
        );
        assert!(is_pattern(Path::new("d/step_*.nrrd")));
        assert!(!is_pattern(Path::new("d*/step.nrrd")));
    }
}
