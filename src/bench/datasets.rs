//! The paper's datasets, where to find them, and the iso value that shows each one.

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::volume::builtin::Builtin;
use crate::volume::raw::{self, Endian};
use crate::volume::{Volume, VoxelType};

/// A benchmark dataset: one of the paper's three, or a built-in volume.
#[derive(Clone, Copy, Debug)]
pub struct Dataset {
    /// Dataset name, e.g. `bonsai`.
    pub name: &'static str,
    /// File under the data directory; `None` for built-ins.
    pub file: Option<&'static str>,
    /// Samples along x, y and z.
    pub dims: [u32; 3],
    /// Iso value (data units) chosen to show the object's surface.
    pub iso: f32,
    /// World axis the cameras orbit around (and use as up).
    pub up_axis: usize,
    /// The paper's Table I figure for Neubauer with 6 bisections (ms per 500×500 frame), the
    /// only value of the paper's table quoted in this project's brief.
    pub paper_neubauer6_ms: Option<f64>,
    /// The built-in measured instead when the file is absent.
    pub substitute: Option<Builtin>,
}

/// The paper's three datasets: bonsai, teapot and bucky.
pub const PAPER_DATASETS: [Dataset; 3] = [
    Dataset {
        name: "bonsai",
        file: Some("bonsai_256x256x256_uint8.raw"),
        dims: [256, 256, 256],
        iso: 40.0, // leaves, branches and trunk; the pot shows too
        up_axis: 1,
        paper_neubauer6_ms: Some(83.0),
        substitute: Some(Builtin::MarschnerLobb),
    },
    Dataset {
        name: "teapot",
        file: Some("teapot_256x256x178_uint8.raw"),
        dims: [256, 256, 178],
        iso: 40.0, // the teapot's shell (the lobster inside is denser)
        up_axis: 2,
        paper_neubauer6_ms: Some(57.0),
        substitute: Some(Builtin::Torus),
    },
    Dataset {
        name: "bucky",
        file: Some("bucky_32x32x32_uint8.raw"),
        dims: [32, 32, 32],
        iso: 128.0, // the ball's shell of bonds
        up_axis: 2,
        paper_neubauer6_ms: Some(14.0),
        substitute: Some(Builtin::Bucky),
    },
];

/// Dataset by name: the paper's three or a built-in.
pub fn find(name: &str) -> Result<Dataset> {
    if let Some(d) = PAPER_DATASETS.iter().find(|d| d.name == name) {
        return Ok(*d);
    }
    let builtin = Builtin::parse(name)?;
    Ok(Dataset {
        name: builtin.name(),
        file: None,
        dims: builtin.dims(),
        iso: builtin.default_iso(),
        up_axis: 2,
        paper_neubauer6_ms: None,
        substitute: None,
    })
}

/// The default data directory, found at run time: `ISOCAST_DATA_DIR`, else
/// `../shared/datasets` from the working directory, else beside the crate's source.
pub fn default_data_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("ISOCAST_DATA_DIR") {
        return PathBuf::from(dir);
    }
    let candidates = [
        PathBuf::from("../shared/datasets"),
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/datasets"),
    ];
    candidates
        .iter()
        .find(|d| d.is_dir())
        .cloned()
        .unwrap_or_else(|| candidates[1].clone())
}

/// What was actually loaded for a dataset.
pub struct Loaded {
    /// The volume loaded (or built) for the dataset.
    pub volume: Volume,
    /// The dataset name a record carries (the substitute's, when one stood in).
    pub measured: String,
    /// `Some(original)` when a built-in stood in for a missing file.
    pub substitute_for: Option<String>,
    /// Where the volume came from: the file's path or the built-in.
    pub source: String,
    /// Iso value to render at (data units).
    pub iso: f32,
    /// World axis the cameras orbit around (and use as up).
    pub up_axis: usize,
}

/// Loads a dataset's raw file from `data_dir` (8-bit, little-endian, spacing 1), or its
/// built-in substitute when the file is absent.
pub fn load(dataset: &Dataset, data_dir: &Path) -> Result<Loaded> {
    if let Some(file) = dataset.file {
        let path = data_dir.join(file);
        if path.exists() {
            let volume = raw::load(
                &path,
                Some(dataset.dims),
                Some(VoxelType::U8),
                Endian::Little,
                [1.0; 3],
                false,
            )?;
            return Ok(Loaded {
                volume,
                measured: dataset.name.into(),
                substitute_for: None,
                source: path.display().to_string(),
                iso: dataset.iso,
                up_axis: dataset.up_axis,
            });
        }
        let builtin = dataset.substitute.unwrap_or(Builtin::MarschnerLobb);
        log::warn!(
            "{} not found: measuring the built-in {} instead",
            path.display(),
            builtin.name()
        );
        return Ok(Loaded {
            volume: builtin.volume(),
            measured: builtin.name().into(),
            substitute_for: Some(dataset.name.into()),
            source: format!("built-in {} ({} absent)", builtin.name(), path.display()),
            iso: builtin.default_iso(),
            up_axis: 2,
        });
    }
    let builtin = Builtin::parse(dataset.name)?;
    Ok(Loaded {
        volume: builtin.volume(),
        measured: dataset.name.into(),
        substitute_for: None,
        source: format!("built-in {}", builtin.name()),
        iso: dataset.iso,
        up_axis: 2,
    })
}
