//! A numbered file sequence as a time series: a pattern with `*` (any characters) or `?`
//! (one character) in its file name, matched in its folder, sorted naturally (`step_2`
//! before `step_10`), its numbering checked for gaps, and each file's header read to
//! check that every step has the same grid and placement. Wildcards in folder names,
//! character classes and recursion are not supported.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use super::world::WorldTransform;
use super::{metaimage, nifti, nrrd, raw, RawOptions, VoxelType};
use crate::error::{Error, Result};

fn bad(what: impl Into<String>) -> Error {
    Error::BadVolume(what.into())
}

/// Whether `path`'s file name holds a wildcard.
pub(crate) fn is_pattern(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.contains(['*', '?']))
}

/// The files matching `pattern`, sorted naturally, with the series name (the pattern's
/// file name without wildcards and extension); an error when none match or a numbered
/// step is missing.
pub(crate) fn expand(pattern: &Path) -> Result<(String, Vec<PathBuf>)> {
    let file_pattern = pattern
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| {
            bad(format!(
                "{}: the file pattern is not text",
                pattern.display()
            ))
        })?;
    let dir = match pattern.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if dir.to_str().is_some_and(|d| d.contains(['*', '?'])) {
        return Err(bad(format!(
            "{}: wildcards are read in the file name only, not in folders",
            pattern.display()
        )));
    }
    let entries = std::fs::read_dir(dir).map_err(|e| Error::Io {
        context: format!("listing {} for {}", dir.display(), pattern.display()),
        source: e,
    })?;
    let pattern_chars: Vec<char> = file_pattern.chars().collect();
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .filter_map(|e| e.file_name().to_str().map(String::from))
        .filter(|n| matches(&pattern_chars, &n.chars().collect::<Vec<_>>()))
        .collect();
    if names.is_empty() {
        return Err(bad(format!("no files match {}", pattern.display())));
    }
    names.sort_by(|a, b| natural_cmp(a, b));
    check_numbering(&names)?;
    Ok((
        series_name(file_pattern),
        names.iter().map(|n| dir.join(n)).collect(),
    ))
}

/// Glob matching of a whole name: `*` any run of characters, `?` exactly one.
fn matches(pattern: &[char], name: &[char]) -> bool {
    match pattern.split_first() {
        None => name.is_empty(),
        Some(('*', rest)) => (0..=name.len()).any(|skip| matches(rest, &name[skip..])),
        Some(('?', rest)) => !name.is_empty() && matches(rest, &name[1..]),
        Some((c, rest)) => name.first() == Some(c) && matches(rest, &name[1..]),
    }
}

/// A name's runs: text, or a number (its digits).
#[derive(PartialEq)]
enum Run<'a> {
    Text(&'a str),
    Number(&'a str),
}

fn runs(name: &str) -> Vec<Run<'_>> {
    let mut out = Vec::new();
    let mut start = 0;
    let bytes = name.as_bytes();
    for i in 1..=bytes.len() {
        if i == bytes.len() || bytes[i].is_ascii_digit() != bytes[start].is_ascii_digit() {
            let part = &name[start..i];
            out.push(if bytes[start].is_ascii_digit() {
                Run::Number(part)
            } else {
                Run::Text(part)
            });
            start = i;
        }
    }
    out
}

/// Compares digit strings by value (leading zeros ignored, then fewer zeros first).
fn number_cmp(a: &str, b: &str) -> Ordering {
    let (ta, tb) = (a.trim_start_matches('0'), b.trim_start_matches('0'));
    ta.len()
        .cmp(&tb.len())
        .then_with(|| ta.cmp(tb))
        .then_with(|| a.len().cmp(&b.len()))
}

/// Natural order: numbers by value, text by character.
pub(crate) fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (ra, rb) = (runs(a), runs(b));
    for (x, y) in ra.iter().zip(&rb) {
        let order = match (x, y) {
            (Run::Number(x), Run::Number(y)) => number_cmp(x, y),
            (Run::Text(x) | Run::Number(x), Run::Text(y) | Run::Number(y)) => x.cmp(y),
        };
        if order != Ordering::Equal {
            return order;
        }
    }
    ra.len().cmp(&rb.len())
}

/// Where the names differ in exactly one number and nowhere else, its values must run
/// without gaps or repeats; other naming is taken as it sorts.
fn check_numbering(names: &[String]) -> Result<()> {
    if names.len() < 2 {
        return Ok(());
    }
    let split: Vec<Vec<Run<'_>>> = names.iter().map(|n| runs(n)).collect();
    let shape = &split[0];
    let same_shape = split.iter().all(|r| {
        r.len() == shape.len()
            && r.iter().zip(shape).all(|(a, b)| match (a, b) {
                (Run::Text(a), Run::Text(b)) => a == b,
                (Run::Number(_), Run::Number(_)) => true,
                _ => false,
            })
    });
    if !same_shape {
        return Ok(());
    }
    let varying: Vec<usize> = (0..shape.len())
        .filter(|&i| split.iter().any(|r| r[i] != shape[i]))
        .collect();
    let [index] = varying[..] else {
        return Ok(());
    };
    let number = |r: &[Run<'_>]| match r[index] {
        // Names of more digits than u64 holds are not a step count; take them as sorted.
        Run::Number(digits) => digits.parse::<u64>().ok(),
        Run::Text(_) => None,
    };
    let numbers: Option<Vec<u64>> = split.iter().map(|r| number(r)).collect();
    let Some(numbers) = numbers else {
        return Ok(());
    };
    for (k, pair) in numbers.windows(2).enumerate() {
        let (a, b) = (&names[k], &names[k + 1]);
        if pair[1] == pair[0] {
            return Err(bad(format!("{a} and {b} are both step {}", pair[0])));
        }
        if pair[1] > pair[0] + 1 {
            let what = if pair[1] == pair[0] + 2 {
                format!("step {} is missing", pair[0] + 1)
            } else {
                format!("steps {} to {} are missing", pair[0] + 1, pair[1] - 1)
            };
            return Err(bad(format!("{what} ({a} to {b})")));
        }
    }
    Ok(())
}

/// The pattern's name without wildcards, extension and trailing separators:
/// "step_*.nrrd" gives "step".
fn series_name(pattern: &str) -> String {
    let lower = pattern.to_ascii_lowercase();
    let cut = [
        ".nii.gz", ".nrrd", ".nhdr", ".nii", ".mhd", ".mha", ".dcm", ".raw",
    ]
    .iter()
    .find(|e| lower.ends_with(*e))
    .map_or(pattern.len(), |e| pattern.len() - e.len());
    let name: String = pattern[..cut]
        .chars()
        .filter(|c| !matches!(c, '*' | '?'))
        .collect();
    let name = name.trim_matches(['_', '-', '.', ' ']);
    if name.is_empty() {
        "series".to_string()
    } else {
        name.to_string()
    }
}

/// What a step's file says about its grid: enough to check it against the others.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct StepHeader {
    pub dims: [u32; 3],
    pub voxel_type: VoxelType,
    pub world: WorldTransform,
    pub spacing: [f32; 3],
}

impl StepHeader {
    /// Placed as the readers place a volume: by `world` when the file has one (its
    /// spacing from it), else axis-aligned by `spacing`; then by a given spacing.
    pub fn placed(
        dims: [u32; 3],
        voxel_type: VoxelType,
        world: Option<WorldTransform>,
        spacing: [f32; 3],
        given: Option<[f32; 3]>,
    ) -> Self {
        let (world, spacing) = match world {
            Some(w) => (w, w.spacing().map(|s| s as f32)),
            None => (WorldTransform::axis_aligned(spacing), spacing),
        };
        let (world, spacing) = match given {
            Some(s) => (world.with_spacing(s), s),
            None => (world, spacing),
        };
        Self {
            dims,
            voxel_type,
            world,
            spacing,
        }
    }

    /// How `other` differs from this one, in words, or `None`.
    pub fn difference(&self, other: &Self) -> Option<String> {
        let d = |d: [u32; 3]| format!("{}x{}x{}", d[0], d[1], d[2]);
        if self.dims != other.dims {
            Some(format!("is {} instead of {}", d(other.dims), d(self.dims)))
        } else if self.voxel_type != other.voxel_type {
            Some(format!(
                "has {} samples instead of {}",
                other.voxel_type.name(),
                self.voxel_type.name()
            ))
        } else if self.spacing != other.spacing {
            Some(format!(
                "is placed differently: spacing {:?} instead of {:?}",
                other.spacing, self.spacing
            ))
        } else if self.world.origin != other.world.origin {
            Some(format!(
                "is placed differently: origin {:?} instead of {:?}",
                other.world.origin.to_array(),
                self.world.origin.to_array()
            ))
        } else if self.world != other.world {
            Some(format!(
                "is placed differently: other axis directions or patient frame ({} instead of {})",
                other.world.space.name(),
                self.world.space.name()
            ))
        } else {
            None
        }
    }
}

/// The bytes of `path` up to `limit`.
fn head(path: &Path, limit: u64) -> Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(limit).read_to_end(&mut bytes))
        .map_err(|e| Error::Io {
            context: format!("reading {}", path.display()),
            source: e,
        })?;
    Ok(bytes)
}

/// The most header bytes read from a NRRD or MetaImage file.
const HEADER_BYTES: u64 = 1 << 20;

/// Reads the header of a step's file as `crate::volume::load` would place it: only the
/// header for NRRD, NIfTI, MetaImage and raw files; anything else (DICOM) is loaded.
pub(crate) fn step_header(path: &Path, options: &RawOptions) -> Result<StepHeader> {
    let named = |e: Error| match e {
        Error::BadVolume(m) if !m.contains(&path.display().to_string()) => {
            bad(format!("{}: {m}", path.display()))
        }
        other => other,
    };
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let given = options.spacing;
    if name.ends_with(".nrrd") || name.ends_with(".nhdr") {
        let h = nrrd::parse_header(&head(path, HEADER_BYTES)?).map_err(named)?;
        return Ok(StepHeader::placed(
            h.dims,
            h.voxel_type,
            h.world,
            h.spacing,
            given,
        ));
    }
    if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        let (h, _) = nifti::read_header(path).map_err(named)?;
        if h.steps != 1 {
            return Err(bad(format!(
                "{}: a NIfTI file of {} steps in a file sequence",
                path.display(),
                h.steps
            )));
        }
        let ty = h.loaded_type();
        return Ok(StepHeader::placed(h.dims, ty, h.world, h.spacing, given));
    }
    if name.ends_with(".mhd") || name.ends_with(".mha") {
        let h = metaimage::parse_header(&head(path, HEADER_BYTES)?).map_err(named)?;
        return Ok(StepHeader::placed(
            h.dims,
            h.voxel_type,
            Some(h.world),
            [1.0; 3],
            given,
        ));
    }
    let dicom = name.ends_with(".dcm") || name == "dicomdir" || super::is_dicom_file(path);
    if !dicom {
        let from_name = raw::parse_name(path);
        if let Some(dims) = options.dims.or(from_name.map(|(d, _)| d)) {
            let ty = options
                .voxel_type
                .or(from_name.map(|(_, t)| t))
                .unwrap_or(VoxelType::U8);
            let spacing = given.unwrap_or([1.0; 3]);
            return Ok(StepHeader::placed(dims, ty, None, spacing, given));
        }
    }
    // No cheap header (DICOM, or a raw file the load will refuse with its own message).
    let v = super::load(path, options, None)?;
    Ok(StepHeader {
        dims: v.dims,
        voxel_type: v.voxel_type(),
        world: v.world,
        spacing: v.spacing,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorts_naturally_and_matches_wildcards() {
        let mut names = vec!["s_10.nrrd", "s_2.nrrd", "s_1.nrrd", "s_02.nrrd"];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(names, ["s_1.nrrd", "s_2.nrrd", "s_02.nrrd", "s_10.nrrd"]);
        let p: Vec<char> = "s_?.n*".chars().collect();
        assert!(matches(&p, &"s_1.nrrd".chars().collect::<Vec<_>>()));
        assert!(!matches(&p, &"s_10.nrrd".chars().collect::<Vec<_>>()));
        assert_eq!(series_name("heart_*.nii.gz"), "heart");
    }

    #[test]
    fn finds_gaps_and_repeats_in_the_numbering() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(check_numbering(&names(&["a_0", "a_1", "a_2"])).is_ok());
        let e = check_numbering(&names(&["a_0", "a_1", "a_2", "a_4"])).unwrap_err();
        assert!(
            e.to_string().contains("step 3 is missing (a_2 to a_4)"),
            "{e}"
        );
        let e = check_numbering(&names(&["a_1", "a_01"])).unwrap_err();
        assert!(e.to_string().contains("both step 1"), "{e}");
        assert!(check_numbering(&names(&["left_1", "right_5"])).is_ok());
    }
}
