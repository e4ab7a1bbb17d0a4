//! Samples left in their file (a raw file, or a raw-encoded NRRD payload) and read in
//! chunks when needed, so that a volume larger than host memory uploads brick by brick
//! with host memory bounded by the staging buffer and one chunk.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use super::samples::{decode_samples, Endian};
use super::{VoxelData, VoxelType};
use crate::error::{Error, Result};

/// Raw data at or above this many bytes is read from its file while uploading instead of
/// into memory first (`RawOptions::stream` forces it for any size).
pub const STREAM_THRESHOLD_BYTES: u64 = 1 << 30;

/// Samples per chunk of a whole-volume pass (`for_each`): 16 Mi samples.
const CHUNK_SAMPLES: u64 = 16 << 20;

/// The samples of a volume, read from a file on demand.
#[derive(Clone, Debug)]
pub struct FileSamples {
    path: PathBuf,
    file: Arc<File>,
    /// Byte offset of the first sample.
    offset: u64,
    count: u64,
    voxel_type: VoxelType,
    endian: Endian,
    /// Bytes read from the file so far, by this value and its clones (what a part of a
    /// split volume reads, parts.rs).
    bytes_read: Arc<AtomicU64>,
}

impl PartialEq for FileSamples {
    fn eq(&self, other: &Self) -> bool {
        (
            &self.path,
            self.offset,
            self.count,
            self.voxel_type,
            self.endian,
        ) == (
            &other.path,
            other.offset,
            other.count,
            other.voxel_type,
            other.endian,
        )
    }
}

impl FileSamples {
    /// `count` samples of `voxel_type` from byte `offset` of `path`; fails unless the file
    /// holds them all.
    pub fn open(
        path: &Path,
        offset: u64,
        count: u64,
        voxel_type: VoxelType,
        endian: Endian,
    ) -> Result<Self> {
        let io = |e| Error::Io {
            context: format!("opening {}", path.display()),
            source: e,
        };
        let file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        let needed = count * voxel_type.bytes() as u64;
        if len < offset + needed {
            return Err(Error::BadVolume(format!(
                "{}: {count} {} samples need {needed} bytes from byte {offset}, the file has {len}",
                path.display(),
                voxel_type.name()
            )));
        }
        Ok(Self {
            path: path.to_path_buf(),
            file: Arc::new(file),
            offset,
            count,
            voxel_type,
            endian,
            bytes_read: Arc::default(),
        })
    }

    /// Bytes read from the file so far (by this value and its clones).
    pub fn bytes_read(&self) -> u64 {
        self.bytes_read.load(Ordering::Relaxed)
    }

    fn read_at(&self, out: &mut [u8], offset: u64) -> std::io::Result<()> {
        read_exact_at(&self.file, out, offset)?;
        self.bytes_read
            .fetch_add(out.len() as u64, Ordering::Relaxed);
        Ok(())
    }

    /// The sample type.
    pub fn voxel_type(&self) -> VoxelType {
        self.voxel_type
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.count as usize
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Samples `first..first + n` decoded into memory.
    pub fn read(&self, first: u64, n: usize) -> Result<VoxelData> {
        let bytes = self.voxel_type.bytes();
        let mut raw = vec![0u8; n * bytes];
        self.read_at(&mut raw, self.offset + first * bytes as u64)
            .map_err(|e| Error::Io {
                context: format!(
                    "reading samples {first}..{} of {}",
                    first + n as u64,
                    self.path.display()
                ),
                source: e,
            })?;
        Ok(decode_samples(&raw, self.voxel_type, self.endian))
    }

    /// Reads the bytes of samples `first..first + out.len() / bytes` as the file holds
    /// them (8-bit samples: their values; no decoding, no copy).
    pub(crate) fn read_raw_into(&self, first: u64, out: &mut [u8]) -> Result<()> {
        let bytes = self.voxel_type.bytes() as u64;
        self.read_at(out, self.offset + first * bytes)
            .map_err(|e| Error::Io {
                context: format!(
                    "reading samples {first}..{} of {}",
                    first + out.len() as u64 / bytes,
                    self.path.display()
                ),
                source: e,
            })
    }

    /// Calls `f` with every sample in order, reading the file in chunks.
    pub fn for_each(&self, mut f: impl FnMut(f64)) -> Result<()> {
        let mut first = 0;
        while first < self.count {
            let n = CHUNK_SAMPLES.min(self.count - first) as usize;
            self.read(first, n)?.for_each_in_memory(&mut f);
            first += n as u64;
        }
        Ok(())
    }
}

#[cfg(unix)]
fn read_exact_at(file: &File, out: &mut [u8], offset: u64) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(file, out, offset)
}

#[cfg(not(unix))]
fn read_exact_at(file: &File, out: &mut [u8], offset: u64) -> std::io::Result<()> {
    use std::io::{Read, Seek, SeekFrom};
    // A shared handle: seeking needs its own file position.
    let mut file = file.try_clone()?;
    file.seek(SeekFrom::Start(offset))?;
    file.read_exact(out)
}
