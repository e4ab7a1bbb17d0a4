//! The steps of a 4D file (NIfTI-1, NRRD): 3D volumes stored one after another, each
//! read on its own. Raw steps are read at their offset (or left in the file, as
//! `FileSamples`); gzip-compressed ones decompress the stream up to and including the
//! step, discarding the steps before it. It keeps nothing between reads.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::file_samples::{FileSamples, STREAM_THRESHOLD_BYTES};
use super::raw::{decode, Endian};
use super::world::WorldTransform;
use super::{Volume, VoxelData, VoxelType};
use crate::error::{Error, Result};

/// Where and how a 4D file stores its steps.
#[derive(Clone, Debug)]
pub(crate) struct Stacked {
    /// The file holding the samples (a detached NRRD's data file).
    pub path: PathBuf,
    /// Byte where the samples, or the gzip stream holding them, begin in the file.
    pub start: u64,
    /// Bytes of the (gunzipped) stream before step 0.
    pub skip: u64,
    /// Whether the stream is gzip-compressed.
    pub gzip: bool,
    /// Number of steps.
    pub steps: u32,
    /// Samples along x, y and z of each step.
    pub dims: [u32; 3],
    /// Sample type as stored.
    pub voxel_type: VoxelType,
    /// Byte order of the samples.
    pub endian: Endian,
    /// Slope and intercept to apply (NIfTI), making the samples f32.
    pub scale: Option<(f32, f32)>,
}

impl Stacked {
    /// Bytes of one step's samples.
    pub fn step_bytes(&self) -> u64 {
        self.dims.iter().map(|&d| u64::from(d)).product::<u64>() * self.voxel_type.bytes() as u64
    }

    /// Checks that an uncompressed file holds every step (a gzip stream's length is only
    /// known by decompressing it, so it is checked as steps are read).
    pub fn check_size(&self) -> Result<()> {
        if self.gzip {
            return Ok(());
        }
        let len = std::fs::metadata(&self.path)
            .map_err(|e| io(&self.path, e))?
            .len();
        let needed = self.start + self.skip + u64::from(self.steps) * self.step_bytes();
        if len < needed {
            return Err(Error::BadVolume(format!(
                "{}: {} steps of {} bytes need {needed} bytes, the file has {len}",
                self.path.display(),
                self.steps,
                self.step_bytes()
            )));
        }
        Ok(())
    }

    /// Reads step `t` (< `steps`) as a volume named `name` placed by `world` and
    /// `spacing`; left in the file when `stream` or large, as a raw 3D file would be.
    pub fn read(
        &self,
        name: &str,
        t: u32,
        stream: bool,
        world: &WorldTransform,
        spacing: [f32; 3],
    ) -> Result<Volume> {
        let step_bytes = self.step_bytes();
        let at = self.skip + u64::from(t) * step_bytes;
        let in_file =
            !self.gzip && self.scale.is_none() && (stream || step_bytes >= STREAM_THRESHOLD_BYTES);
        let mut volume = if in_file {
            let count = step_bytes / self.voxel_type.bytes() as u64;
            let samples = FileSamples::open(
                &self.path,
                self.start + at,
                count,
                self.voxel_type,
                self.endian,
            )?;
            Volume::new(name, self.dims, spacing, VoxelData::File(samples))?
        } else {
            let bytes = self.read_bytes(t, at, step_bytes)?;
            let volume = decode(
                name,
                &bytes,
                self.dims,
                self.voxel_type,
                self.endian,
                spacing,
            )?;
            self.scaled(volume)?
        };
        // The series' placement, as is: every step sits exactly where the series does.
        volume.world = *world;
        volume.spacing = spacing;
        Ok(volume)
    }

    /// The `len` bytes at `at` of the (gunzipped) stream.
    fn read_bytes(&self, t: u32, at: u64, len: u64) -> Result<Vec<u8>> {
        let mut file = std::fs::File::open(&self.path).map_err(|e| io(&self.path, e))?;
        let mut bytes = vec![0u8; len as usize];
        if !self.gzip {
            file.seek(SeekFrom::Start(self.start + at))
                .and_then(|_| file.read_exact(&mut bytes))
                .map_err(|e| io(&self.path, e))?;
            return Ok(bytes);
        }
        file.seek(SeekFrom::Start(self.start))
            .map_err(|e| io(&self.path, e))?;
        let mut stream = flate2::read::MultiGzDecoder::new(std::io::BufReader::new(file));
        let corrupt = |e: std::io::Error| {
            Error::BadVolume(format!(
                "{}: corrupt or truncated gzip data before the end of step {t} ({e})",
                self.path.display()
            ))
        };
        let skipped =
            std::io::copy(&mut (&mut stream).take(at), &mut std::io::sink()).map_err(corrupt)?;
        if skipped < at {
            return Err(Error::BadVolume(format!(
                "{}: the gzip data ends before step {t} ({skipped} of {at} bytes before it)",
                self.path.display()
            )));
        }
        stream.read_exact(&mut bytes).map_err(corrupt)?;
        Ok(bytes)
    }

    /// Applies the slope and intercept, if any, as the NIfTI reader does.
    fn scaled(&self, volume: Volume) -> Result<Volume> {
        let Some((slope, inter)) = self.scale else {
            return Ok(volume);
        };
        let scaled: Vec<f32> = (0..volume.sample_count())
            .map(|i| (volume.data.get(i) * f64::from(slope) + f64::from(inter)) as f32)
            .collect();
        Volume::new(
            volume.name,
            volume.dims,
            volume.spacing,
            VoxelData::F32(scaled),
        )
    }
}

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::Io {
        context: format!("reading {}", path.display()),
        source: e,
    }
}
