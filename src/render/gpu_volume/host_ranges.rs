//! A volume's min/max levels computed on the host, word for word as ranges.comp writes
//! them on the GPU, together with its texels in the GPU encoding: what a worker thread
//! prepares for the next step of a time series while the current one renders, so that the
//! step's upload copies both instead of encoding on the calling thread and running the
//! ranges kernels (on lavapipe those fetch every texel 2.5 times through the sampler:
//! 0.6–1 s for Bonsai, against tens of milliseconds for the host's separable passes).

use std::time::Duration;

use crate::error::{Error, Result};
use crate::render::gpu_volume::options::brick_cells_for;
use crate::render::gpu_volume::{range_entries, VolumeOptions};
use crate::render::skip::BrickCellRanges;
use crate::volume::{GpuEncoding, Volume, VoxelData};

/// The shape of a volume's ranges buffer: which levels it holds, their grids and entry
/// size. The one rule for it, used by the GPU build and the host's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RangeShape {
    pub dims: [u32; 3],
    pub cells: [u32; 3],
    /// 16-bit unorm texels: an entry packs min | max << 16; else two f32 words.
    pub packed16: bool,
    pub entry_bytes: u64,
    pub macro_size: u32,
    pub macro_dims: [u32; 3],
    pub brick_size: u32,
    pub brick_dims: [u32; 3],
    /// The buffer holds the per-cell level (left out beyond `maxStorageBufferRange`).
    pub cell_level: bool,
}

fn count(grid: [u32; 3]) -> u64 {
    grid.iter().map(|&c| u64::from(c)).product()
}

impl RangeShape {
    /// The levels a volume of `dims` samples in `encoding` gets with `options` on a device
    /// whose storage bindings hold `max_range` bytes.
    pub fn new(
        dims: [u32; 3],
        encoding: &GpuEncoding,
        options: &VolumeOptions,
        max_range: u64,
    ) -> Result<Self> {
        let (packed16, entry_bytes) = range_entries(encoding);
        let macro_size = options.macro_size(dims, entry_bytes, max_range);
        let cells = dims.map(|d| d - 1);
        let brick_size = brick_cells_for(macro_size);
        let mut shape = Self {
            dims,
            cells,
            packed16,
            entry_bytes,
            macro_size,
            macro_dims: cells.map(|c| c.div_ceil(macro_size)),
            brick_size,
            brick_dims: cells.map(|c| c.div_ceil(brick_size)),
            cell_level: false,
        };
        shape.cell_level = options.cell_ranges
            && (shape.cell_count() + shape.coarse_count()) * entry_bytes <= max_range;
        if shape.range_bytes() > max_range {
            return Err(Error::OverLimit {
                what: "macrocell min/max buffer in bytes".into(),
                value: shape.range_bytes(),
                limit: max_range,
            });
        }
        Ok(shape)
    }

    pub fn cell_count(&self) -> u64 {
        count(self.cells)
    }

    pub fn macro_count(&self) -> u64 {
        count(self.macro_dims)
    }

    pub fn brick_count(&self) -> u64 {
        count(self.brick_dims)
    }

    /// Entries of the levels the host keeps: macrocells, then bricks.
    pub fn coarse_count(&self) -> u64 {
        self.macro_count() + self.brick_count()
    }

    /// Cells whose entries the buffer stores (0 without the cell level).
    pub fn stored_cells(&self) -> u64 {
        if self.cell_level {
            self.cell_count()
        } else {
            0
        }
    }

    pub fn range_bytes(&self) -> u64 {
        (self.stored_cells() + self.coarse_count()) * self.entry_bytes
    }
}

/// The levels the host keeps, and the GPU time the kernels took (`None`: copied, or no
/// timestamps).
pub(crate) struct KeptLevels {
    pub macro_words: Vec<u32>,
    pub brick_words: Vec<u32>,
    /// The cell level regrouped by bricks, where the bricks' candidate bits need it.
    pub brick_cells: Option<BrickCellRanges>,
    pub gpu_time: Option<Duration>,
}

impl KeptLevels {
    /// The kept levels from the ranges buffer's words: its cell level (`cell_words`, empty
    /// where the host does not keep it) and its macrocell and brick levels.
    pub fn from_words(
        shape: &RangeShape,
        cell_words: &[u32],
        coarse_words: &[u32],
        gpu_time: Option<Duration>,
    ) -> Self {
        let mut macro_words = coarse_words.to_vec();
        let brick_words =
            macro_words.split_off((shape.macro_count() * shape.entry_bytes / 4) as usize);
        // The bricks' candidate bits (bricks of 2 or 4 cells) need the cell level.
        let brick_cells = (keeps_cells(shape) && !cell_words.is_empty()).then(|| {
            BrickCellRanges::new(
                cell_words,
                (shape.cells, shape.packed16),
                (shape.brick_dims, shape.brick_size),
            )
        });
        Self {
            macro_words,
            brick_words,
            brick_cells,
            gpu_time,
        }
    }
}

/// Whether the host keeps the cell level (for the bricks' candidate bits: bricks of 2 or 4).
pub(crate) fn keeps_cells(shape: &RangeShape) -> bool {
    shape.cell_level && matches!(shape.brick_size, 2 | 4)
}

/// A volume's texels as the GPU stores them (x mirrored where its frame says) and the
/// words of its ranges buffer for `shape` (cells if stored, macrocells, bricks), with the
/// levels the host keeps from them.
pub(crate) struct PreparedSamples {
    pub shape: RangeShape,
    pub texels: Texels,
    pub words: Vec<u32>,
    pub kept: KeptLevels,
}

/// Texels in the GPU encoding, as the image stores them (x mirrored where the volume's
/// frame says), typed so that the levels read them without a copy.
#[derive(Clone)]
pub(crate) enum Texels {
    Unorm16 { values: Vec<u16>, mirrored: bool },
    Float { values: Vec<f32>, mirrored: bool },
}

impl Texels {
    /// `volume`'s samples encoded for the GPU (on the calling thread), by one typed pass
    /// (what a worker does per step, so it is kept to a conversion the compiler
    /// vectorises); samples left in their file are read first.
    pub fn encode(volume: &Volume, mirrored: bool) -> Result<Self> {
        Self::encode_reusing(volume, mirrored, None)
    }

    /// [`encode`](Self::encode) into `reuse`'s memory where it is of the same kind (a step
    /// per frame: fresh pages for every step cost more than the conversion).
    pub fn encode_reusing(volume: &Volume, mirrored: bool, reuse: Option<Self>) -> Result<Self> {
        let read;
        let data = match &volume.data {
            VoxelData::File(samples) => {
                read = samples.read(0, samples.len())?;
                &read
            }
            data => data,
        };
        let mut out = match reuse {
            Some(Self::Unorm16 { values, .. }) => values,
            _ => Vec::new(),
        };
        out.clear();
        // As `VoxelData::encode_into`: the GPU encoding of each type.
        let texels = match data {
            VoxelData::U8(v) => {
                out.extend(v.iter().map(|&x| u16::from(x) * 257));
                Self::Unorm16 {
                    values: out,
                    mirrored,
                }
            }
            VoxelData::U16(v) => {
                out.extend_from_slice(v);
                Self::Unorm16 {
                    values: out,
                    mirrored,
                }
            }
            VoxelData::I16(v) => {
                out.extend(v.iter().map(|&x| (i32::from(x) + 32768) as u16));
                Self::Unorm16 {
                    values: out,
                    mirrored,
                }
            }
            VoxelData::F32(v) => Self::Float {
                values: v.clone(),
                mirrored,
            },
            VoxelData::File(_) => unreachable!("read into memory above"),
        };
        Ok(texels.mirrored_along_x(volume.dims[0] as usize))
    }

    /// The texels with each row reversed where they are to be stored mirrored along x.
    fn mirrored_along_x(mut self, nx: usize) -> Self {
        fn reverse_rows<T>(values: &mut [T], nx: usize) {
            values.chunks_exact_mut(nx).for_each(|row| row.reverse());
        }
        match &mut self {
            Self::Unorm16 {
                values,
                mirrored: true,
            } => reverse_rows(values, nx),
            Self::Float {
                values,
                mirrored: true,
            } => reverse_rows(values, nx),
            _ => {}
        }
        self
    }

    /// The bytes the image's upload copies.
    pub fn bytes(&self) -> &[u8] {
        match self {
            Self::Unorm16 { values, .. } => bytemuck::cast_slice(values),
            Self::Float { values, .. } => bytemuck::cast_slice(values),
        }
    }

    pub fn mirrored(&self) -> bool {
        match self {
            Self::Unorm16 { mirrored, .. } | Self::Float { mirrored, .. } => *mirrored,
        }
    }

    /// Lowers `self` to the texel-wise minimum with `other` (`lower`), or raises it to the
    /// maximum: the bounds of several steps' samples. Both are of one grid and encoding.
    pub fn bound_by(&mut self, other: &Self, lower: bool) {
        match (self, other) {
            (Self::Unorm16 { values: a, .. }, Self::Unorm16 { values: b, .. }) => {
                bound(a, b, if lower { u16::lo } else { u16::hi })
            }
            (Self::Float { values: a, .. }, Self::Float { values: b, .. }) => {
                bound(a, b, if lower { f32::lo } else { f32::hi })
            }
            _ => unreachable!("the steps of a series share their encoding"),
        }
    }
}

fn bound<T: Texel>(a: &mut [T], b: &[T], f: impl Fn(T, T) -> T) {
    a.iter_mut().zip(b).for_each(|(x, &y)| *x = f(*x, y));
}

impl PreparedSamples {
    /// Encodes `volume`'s samples and computes its levels (all on the calling thread).
    pub fn new(volume: &Volume, shape: RangeShape, mirrored: bool) -> Result<Self> {
        let texels = Texels::encode(volume, mirrored)?;
        let words = level_words_within((&texels, &texels), volume.dims, &shape);
        Ok(Self::with_words(texels, words, shape))
    }

    /// `texels` to upload with the levels of samples bounded below by `lower` and above by
    /// `upper` texel by texel: levels that hold for every volume within those bounds (all
    /// the steps of a series, when they are the steps' minimum and maximum).
    pub fn bounded(
        texels: Texels,
        (lower, upper): (&Texels, &Texels),
        dims: [u32; 3],
        shape: RangeShape,
        name: &str,
    ) -> Self {
        let started = std::time::Instant::now();
        let words = level_words_within((lower, upper), dims, &shape);
        log::debug!(
            "levels of {name} prepared on the host in {:.1} ms",
            started.elapsed().as_secs_f64() * 1e3
        );
        Self::with_words(texels, words, shape)
    }

    fn with_words(texels: Texels, words: Vec<u32>, shape: RangeShape) -> Self {
        let cells = (shape.stored_cells() * shape.entry_bytes / 4) as usize;
        let kept = KeptLevels::from_words(&shape, &words[..cells], &words[cells..], None);
        Self {
            shape,
            texels,
            words,
            kept,
        }
    }
}

/// The ranges buffer's words for samples between `lower` and `upper`, texel by texel.
fn level_words_within(
    (lower, upper): (&Texels, &Texels),
    dims: [u32; 3],
    shape: &RangeShape,
) -> Vec<u32> {
    match (lower, upper) {
        (Texels::Unorm16 { values: lower, .. }, Texels::Unorm16 { values: upper, .. }) => {
            let (lo, hi) = cell_extremes(lower, upper, dims);
            level_words(&lo, &hi, shape, |w, a, b| {
                w.push(u32::from(a) | (u32::from(b) << 16))
            })
        }
        (Texels::Float { values: lower, .. }, Texels::Float { values: upper, .. }) => {
            let (lo, hi) = cell_extremes(lower, upper, dims);
            level_words(&lo, &hi, shape, |w, a, b| {
                w.extend([a.to_bits(), b.to_bits()])
            })
        }
        _ => unreachable!("bounds of one encoding"),
    }
}

/// A texel value the levels take the min and max of.
trait Texel: Copy + Send + Sync {
    fn lo(self, other: Self) -> Self;
    fn hi(self, other: Self) -> Self;
}

impl Texel for u16 {
    #[inline]
    fn lo(self, other: Self) -> Self {
        self.min(other)
    }
    #[inline]
    fn hi(self, other: Self) -> Self {
        self.max(other)
    }
}

impl Texel for f32 {
    // The samples are finite (checked when the volume was made), so these agree with
    // GLSL's min and max.
    fn lo(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
    fn hi(self, other: Self) -> Self {
        if other > self {
            other
        } else {
            self
        }
    }
}

/// Pairs of neighbours along one axis: `rows` rows of `n` values → rows of `n - 1`, where
/// neighbouring "values" are `stride` apart (1 along x, a row along y, a slice along z).
fn pairwise<T: Texel>(values: &[T], f: impl Fn(T, T) -> T, stride: usize, blocks: usize) -> Vec<T> {
    // The input is `blocks` blocks of `block` values, each block `n` runs of `stride`.
    let block = values.len() / blocks;
    let out_block = block - stride;
    let mut out = Vec::with_capacity(blocks * out_block);
    for b in values.chunks_exact(block) {
        out.extend(
            b[..out_block]
                .iter()
                .zip(&b[stride..])
                .map(|(&a, &c)| f(a, c)),
        );
    }
    out
}

/// Per cell, the min of its 8 corner texels in `lower` and the max of those in `upper` (x
/// fastest), by three separable passes each.
fn cell_extremes<T: Texel>(lower: &[T], upper: &[T], dims: [u32; 3]) -> (Vec<T>, Vec<T>) {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    // Generic over `f` (not a fn pointer) so that each pass inlines and vectorises it.
    fn extremes<T: Texel>(
        texels: &[T],
        [nx, ny, nz]: [usize; 3],
        f: impl Fn(T, T) -> T + Copy,
    ) -> Vec<T> {
        // x: rows of nx → rows of nx - 1 (each row a block; "stride" 1 with the row's end
        // dropped), then y and z on the shrunk grid.
        let mut along_x = Vec::with_capacity((nx - 1) * ny * nz);
        for row in texels.chunks_exact(nx) {
            along_x.extend(row.iter().zip(&row[1..]).map(|(&a, &b)| f(a, b)));
        }
        let along_y = pairwise(&along_x, f, nx - 1, nz);
        pairwise(&along_y, f, (nx - 1) * (ny - 1), 1)
    }
    let n = [nx, ny, nz];
    std::thread::scope(|scope| {
        let hi = scope.spawn(|| extremes(upper, n, T::hi));
        let lo = extremes(lower, n, T::lo);
        (
            lo,
            hi.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
        )
    })
}

/// The cell level's minima `lo` and maxima `hi` reduced over blocks of `size` cells per
/// edge (the last block along an axis holds what is left): the entries of a coarse level.
fn reduce<T: Texel>(
    cells: &[T],
    grid: [u32; 3],
    size: u32,
    f: impl Fn(T, T) -> T + Copy,
) -> Vec<T> {
    let [cx, cy, cz] = grid.map(|c| c as usize);
    let s = size as usize;
    let [gx, gy, gz] = [cx, cy, cz].map(|c| c.div_ceil(s));
    let mut along_x = Vec::with_capacity(gx * cy * cz);
    for row in cells.chunks_exact(cx) {
        along_x.extend(
            row.chunks(s)
                .map(|c| c.iter().copied().reduce(f).expect("a cell")),
        );
    }
    let mut along_y = Vec::with_capacity(gx * gy * cz);
    for slice in along_x.chunks_exact(gx * cy) {
        for rows in slice.chunks(gx * s) {
            let mut acc = rows[..gx].to_vec();
            for row in rows.chunks_exact(gx).skip(1) {
                acc.iter_mut().zip(row).for_each(|(a, &v)| *a = f(*a, v));
            }
            along_y.extend(acc);
        }
    }
    let mut out = Vec::with_capacity(gx * gy * gz);
    for slices in along_y.chunks(gx * gy * s) {
        let mut acc = slices[..gx * gy].to_vec();
        for slice in slices.chunks_exact(gx * gy).skip(1) {
            acc.iter_mut().zip(slice).for_each(|(a, &v)| *a = f(*a, v));
        }
        out.extend(acc);
    }
    out
}

/// The ranges buffer's words: the cell level (if the shape stores it), macrocells, bricks;
/// `entry` appends one (min, max) as its words.
fn level_words<T: Texel>(
    lo: &[T],
    hi: &[T],
    shape: &RangeShape,
    entry: impl Fn(&mut Vec<u32>, T, T),
) -> Vec<u32> {
    let mut words = Vec::with_capacity((shape.range_bytes() / 4) as usize);
    if shape.cell_level {
        for (&a, &b) in lo.iter().zip(hi) {
            entry(&mut words, a, b);
        }
    }
    for size in [shape.macro_size, shape.brick_size] {
        let (lo, hi) = std::thread::scope(|scope| {
            let hi = scope.spawn(|| reduce(hi, shape.cells, size, T::hi));
            let lo = reduce(lo, shape.cells, size, T::lo);
            (
                lo,
                hi.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
            )
        });
        for (&a, &b) in lo.iter().zip(&hi) {
            entry(&mut words, a, b);
        }
    }
    words
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The corner min/max of every cell, by brute force.
    fn brute<T: Texel>(t: &[T], dims: [u32; 3], f: impl Fn(T, T) -> T) -> Vec<T> {
        let [nx, ny, nz] = dims.map(|d| d as usize);
        let mut out = Vec::new();
        for k in 0..nz - 1 {
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let mut v = t[i + nx * (j + ny * k)];
                    for c in 1..8 {
                        let (di, dj, dk) = (c & 1, (c >> 1) & 1, c >> 2);
                        v = f(v, t[i + di + nx * (j + dj + ny * (k + dk))]);
                    }
                    out.push(v);
                }
            }
        }
        out
    }

    #[test]
    fn separable_passes_match_the_corners_and_blocks_cover_the_remainder() {
        let dims = [7u32, 5, 4];
        let n = dims.iter().product::<u32>() as usize;
        let t: Vec<u16> = (0..n as u32).map(|i| ((i * 7919) % 1013) as u16).collect();
        let (lo, hi) = cell_extremes(&t, &t, dims);
        assert_eq!(lo, brute(&t, dims, u16::lo));
        assert_eq!(hi, brute(&t, dims, u16::hi));
        // Blocks of 4 cells over 6x4x3 cells: 2x1x1 entries, the last x block of 2 cells.
        let grid = dims.map(|d| d - 1);
        let coarse = reduce(&hi, grid, 4, u16::hi);
        assert_eq!(coarse.len(), 2);
        let block_max = |x0: usize, x1: usize| {
            (0..3usize)
                .flat_map(|k| (0..4usize).flat_map(move |j| (x0..x1).map(move |i| (i, j, k))))
                .map(|(i, j, k)| hi[i + 6 * (j + 4 * k)])
                .max()
                .unwrap()
        };
        assert_eq!(coarse, vec![block_max(0, 4), block_max(4, 6)]);
    }
}
