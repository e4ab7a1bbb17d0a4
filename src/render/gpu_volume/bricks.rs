//! Bricked volumes: a volume larger than one 3D image (`maxImageDimension3D`) or one
//! allocation (`maxMemoryAllocationSize`) is stored as bricks, each a storage buffer of
//! the samples of 2^s cells per axis (the last ones fewer). A brick holds its cells'
//! corners, so neighbours share one plane of samples; the kernels resolve every sample
//! through the brick of its own cell (glsl/bricks.glsl), which is why no wider border is
//! needed for the trilinear interpolant, Parker's cubic or the central differences of the
//! normals: each reads exactly the samples the unbricked image holds. The kernels find the
//! bricks through a table of buffer device addresses.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::{invalid, Error, Result};
use crate::render::gpu_volume::{range_entries, VolumeOptions};
use crate::render::kernels::ids::values;
use crate::vk::barrier::{self, COMPUTE_READ, TRANSFER_WRITE};
use crate::vk::buffer::{record_copy_to, Buffer};
use crate::vk::commands::Commands;
use crate::vk::device::Device;
use crate::vk::DeviceInfo;
use crate::vk::STAGING_BYTES;
use crate::volume::{GpuEncoding, VoxelType};

/// The most bytes one brick takes unless the device's allocation limit is lower: bricks
/// this size keep a volume's split coarse (few table entries, few brick faces) while
/// leaving room for a cache of resident bricks later.
pub const DEFAULT_BRICK_BYTES: u64 = 256 << 20;

/// The smallest brick edge in cells along x: the min/max kernel takes 4 cells per
/// invocation from one brick (glsl/ranges.comp).
const MIN_BRICK_SHIFT: u32 = 2;

/// How a brick stores its samples. The kernels decode each to the value the volume's 3D
/// image would hold (8-bit data as the 16-bit unorm it is widened to there), so bricks of
/// 8-bit data take half the image's memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum BrickSamples {
    /// 8-bit data as it is (decoded as v·257 / 65535).
    U8,
    /// 16-bit unorm, as the image's R16_UNORM texels.
    Unorm16,
    /// 32-bit float.
    F32,
}

impl BrickSamples {
    /// The brick encoding of a volume of `voxel_type`.
    pub fn for_voxel_type(voxel_type: VoxelType) -> Self {
        match voxel_type {
            VoxelType::U8 => Self::U8,
            VoxelType::U16 | VoxelType::I16 => Self::Unorm16,
            VoxelType::F32 => Self::F32,
        }
    }

    /// Bytes per sample.
    pub fn bytes(self) -> u64 {
        match self {
            Self::U8 => 1,
            Self::Unorm16 => 2,
            Self::F32 => 4,
        }
    }

    /// The encoding's code in the kernels' `brick_shifts` word (glsl/bricks.glsl).
    fn code(self) -> u32 {
        match self {
            Self::Unorm16 => values::BRICK_SAMPLES_UNORM16,
            Self::F32 => values::BRICK_SAMPLES_F32,
            Self::U8 => values::BRICK_SAMPLES_U8,
        }
    }
}

/// How a volume's cells are split into bricks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BrickLayout {
    /// Samples of the whole volume along x, y and z.
    pub dims: [u32; 3],
    /// Cells per brick edge along x, y and z (powers of two).
    pub brick_cells: [u32; 3],
    /// Bricks along x, y and z.
    pub grid: [u32; 3],
    /// How each brick stores its samples.
    pub samples: BrickSamples,
}

/// One brick's samples: the voxel index of its first and how many along each axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BrickBox {
    /// Voxel index of the brick's first sample.
    pub origin: [u32; 3],
    /// Samples along x, y and z (its cells plus one).
    pub size: [u32; 3],
}

impl BrickBox {
    /// Samples in the brick.
    pub fn samples(&self) -> u64 {
        self.size.iter().map(|&s| u64::from(s)).product()
    }

    /// Bytes of one z-slice of the brick at `texel` bytes per sample.
    fn slice_bytes(&self, texel: usize) -> usize {
        self.size[0] as usize * self.size[1] as usize * texel
    }

    /// Copies the brick's rows of a volume z-slice (`nx` samples per row) to the start of
    /// `out`, x fastest.
    fn copy_rows(&self, slice: &[u8], nx: usize, texel: usize, out: &mut [u8]) {
        let row = self.size[0] as usize * texel;
        for (y, dst) in out[..self.slice_bytes(texel)]
            .chunks_exact_mut(row)
            .enumerate()
        {
            let src = ((self.origin[1] as usize + y) * nx + self.origin[0] as usize) * texel;
            dst.copy_from_slice(&slice[src..src + row]);
        }
    }
}

/// An error unless `cells` is a usable brick edge: a power of two of at least 4.
pub(crate) fn check_brick_cells(cells: u32) -> Result<()> {
    if cells.is_power_of_two() && (1 << MIN_BRICK_SHIFT..=1 << 30).contains(&cells) {
        return Ok(());
    }
    Err(invalid(
        "brick size",
        format!("{cells} cells must be a power of two of at least 4"),
    ))
}

impl BrickLayout {
    /// Bricks of `brick_cells` cells per edge (powers of two, at least 4) over a volume of
    /// `dims` samples, stored as `samples`.
    pub fn new(dims: [u32; 3], brick_cells: [u32; 3], samples: BrickSamples) -> Result<Self> {
        for &c in &brick_cells {
            check_brick_cells(c)?;
        }
        if dims.iter().any(|&d| d < 2) {
            return Err(invalid(
                "brick layout",
                format!("a volume of {dims:?} samples has no cells"),
            ));
        }
        let grid = [0, 1, 2].map(|a| (dims[a] - 1).div_ceil(brick_cells[a]));
        Ok(Self {
            dims,
            brick_cells,
            grid,
            samples,
        })
    }

    /// The coarsest split whose bricks each fit `max_edge` samples per axis and
    /// `max_bytes` stored as `samples`, every brick edge a multiple of `multiple_of` cells
    /// (the macrocell size, a power of two): halves the brick along its longest axis until
    /// it fits.
    pub fn fitting(
        dims: [u32; 3],
        samples: BrickSamples,
        max_edge: u32,
        max_bytes: u64,
        multiple_of: u32,
    ) -> Result<Self> {
        let cells = dims.map(|d| d.saturating_sub(1).max(1));
        let floor = multiple_of.max(1 << MIN_BRICK_SHIFT).next_power_of_two();
        let texel_bytes = samples.bytes();
        let mut brick = cells.map(|c| c.next_power_of_two().max(floor));
        loop {
            let layout = Self::new(dims, brick, samples)?;
            let largest = layout.brick(0);
            let fits = largest.size.iter().all(|&s| s <= max_edge)
                && brick_bytes(largest.samples(), texel_bytes) <= max_bytes;
            if fits {
                return Ok(layout);
            }
            // Halve the axis whose brick holds the most samples.
            let axis = (0..3)
                .filter(|&a| brick[a] > floor)
                .max_by_key(|&a| largest.size[a])
                .ok_or_else(|| Error::OverLimit {
                    what: format!("brick of {floor}³ cells in bytes (texel {texel_bytes} bytes)"),
                    value: brick_bytes(u64::from(floor + 1).pow(3), texel_bytes),
                    limit: max_bytes,
                })?;
            brick[axis] /= 2;
        }
    }

    /// Bricks in the layout.
    pub fn count(&self) -> usize {
        self.grid.iter().map(|&g| g as usize).product()
    }

    /// Brick `index` (x fastest): its first sample and extent.
    pub fn brick(&self, index: usize) -> BrickBox {
        let [gx, gy, _] = self.grid.map(|g| g as usize);
        let b = [index % gx, (index / gx) % gy, index / (gx * gy)].map(|c| c as u32);
        let origin = [0, 1, 2].map(|a| b[a] * self.brick_cells[a]);
        let size = [0, 1, 2]
            .map(|a| (origin[a] + self.brick_cells[a]).min(self.dims[a] - 1) - origin[a] + 1);
        BrickBox { origin, size }
    }

    /// The kernels' `brick_shifts` word: log2 of the cells per brick edge, 5 bits per axis,
    /// then the samples' encoding from bit 15.
    pub(crate) fn shifts_word(&self) -> u32 {
        let s = self.brick_cells.map(|c| c.trailing_zeros());
        s[0] | s[1] << 5 | s[2] << 10 | self.samples.code() << 15
    }

    /// Bytes of all bricks.
    pub fn bytes(&self) -> u64 {
        (0..self.count())
            .map(|i| brick_bytes(self.brick(i).samples(), self.samples.bytes()))
            .sum()
    }

    /// Bytes of the bricks marked in `present` (one flag per brick).
    pub fn bytes_of(&self, present: &[bool]) -> u64 {
        (0..self.count())
            .filter(|&i| present[i])
            .map(|i| brick_bytes(self.brick(i).samples(), self.samples.bytes()))
            .sum()
    }
}

/// How a volume of `dims` samples of `voxel_type` is stored on a device: one 3D image
/// (`None`) where it fits the device's image and allocation limits and `options` force no
/// bricks, else the bricks [`BrickLayout::fitting`] chooses.
pub fn storage_layout(
    dims: [u32; 3],
    voxel_type: VoxelType,
    options: &VolumeOptions,
    info: &DeviceInfo,
) -> Result<Option<BrickLayout>> {
    let encoding = GpuEncoding::of(voxel_type);
    let samples = BrickSamples::for_voxel_type(voxel_type);
    let (_, entry_bytes) = range_entries(&encoding);
    let max_range = u64::from(info.max_storage_buffer_range);
    // The macrocell size the build will take: a brick edge must hold whole macrocells.
    let macro_size = options.macro_size(dims, entry_bytes, max_range);
    if let Some(part) = &options.part {
        part.validate(dims)?;
    }
    if let Some(cells) = options.part.map(|p| p.brick_cells).or(options.brick_cells) {
        if cells % macro_size != 0 {
            return Err(invalid(
                "brick size",
                format!("{cells} cells must be a multiple of the macrocell size {macro_size}"),
            ));
        }
        return BrickLayout::new(dims, [cells; 3], samples).map(Some);
    }
    let image_bytes = dims.iter().map(|&d| u64::from(d)).product::<u64>() * encoding.texel_bytes;
    let max_allocation = match info.max_memory_allocation_size {
        0 => u64::MAX,
        bytes => bytes,
    };
    let fits =
        dims.iter().all(|&d| d <= info.max_image_dimension_3d) && image_bytes <= max_allocation;
    if fits {
        return Ok(None);
    }
    let max_bytes = options
        .brick_bytes
        .min(max_allocation)
        .min(u64::from(u32::MAX));
    BrickLayout::fitting(
        dims,
        samples,
        info.max_image_dimension_3d,
        max_bytes,
        macro_size,
    )
    .map(Some)
}

/// A brick buffer's size: whole 32-bit words (16-bit samples are read in pairs).
fn brick_bytes(samples: u64, texel_bytes: u64) -> u64 {
    (samples * texel_bytes).div_ceil(4) * 4
}

/// A bricked volume on the GPU: one device-local buffer per brick and the table of their
/// addresses.
pub(crate) struct GpuBricks {
    pub layout: BrickLayout,
    /// Read by the kernels through `table`; kept alive here (`None`: not stored).
    _bricks: Vec<Option<Buffer>>,
    table: Buffer,
    /// Bytes of the stored bricks.
    pub bytes: u64,
}

impl GpuBricks {
    /// Allocates the bricks of `layout` and fills them a layer of bricks (the bricks that
    /// share a z range) at a time through a staging buffer of at most [`STAGING_BYTES`]
    /// (or one z-slice of a layer): `fill(z, y, rows, out)` writes rows `y..y + rows` of
    /// z-slice `z` of the whole volume, x fastest, encoded as `layout.samples`, and each
    /// brick copies its rows from the slice. A file is so read a slice per call, once.
    /// `staged`: through staging copies even where the host can write the device's memory
    /// in place. `present`: only these bricks are stored (a part of a split volume,
    /// parts.rs; the others' table entries are 0 and no kernel reads them), and only the
    /// slices and rows they hold are filled (read from a file).
    pub fn upload(
        device: &Arc<Device>,
        commands: &mut Commands,
        timeout: Duration,
        layout: BrickLayout,
        (staged, present): (bool, Option<&[bool]>),
        mut fill: impl FnMut(u32, u32, u32, &mut [u8]) -> Result<()>,
    ) -> Result<Self> {
        if !device.device_addresses {
            return Err(Error::MissingFeature {
                device: device.info.name.clone(),
                what: "bufferDeviceAddress enabled on isocast's own context (bricked volumes read their bricks through it)".into(),
            });
        }
        let started = std::time::Instant::now();
        let texel = layout.samples.bytes() as usize;
        let nx = layout.dims[0] as usize;
        let boxes: Vec<BrickBox> = (0..layout.count()).map(|i| layout.brick(i)).collect();
        let per_layer = (layout.grid[0] * layout.grid[1]) as usize;
        // Where the host can map device memory the bricks are written in place.
        let in_place = device.info.host_visible_device_memory && !staged;
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS
            | vk::BufferUsageFlags::TRANSFER_DST;
        let location = if in_place {
            MemoryLocation::CpuToGpu
        } else {
            MemoryLocation::GpuOnly
        };
        let mut bricks = Vec::with_capacity(boxes.len());
        let mut bytes = 0;
        for (index, b) in boxes.iter().enumerate() {
            if present.is_some_and(|p| !p[index]) {
                bricks.push(None);
                continue;
            }
            let size = brick_bytes(b.samples(), texel as u64);
            let name = format!("brick {index} at {:?}", b.origin);
            bricks.push(Some(Buffer::new(device, &name, size, usage, location)?));
            bytes += size;
        }
        let mut slice = vec![0u8; nx * layout.dims[1] as usize * texel];
        if in_place {
            for (layer, layer_bricks) in boxes.chunks(per_layer).zip(bricks.chunks_mut(per_layer)) {
                if layer_bricks.iter().all(Option::is_none) {
                    continue;
                }
                let rows = present_rows(layer, layer_bricks);
                for z in 0..layer[0].size[2] {
                    fill_rows(
                        &mut fill,
                        layer[0].origin[2] + z,
                        &rows,
                        nx * texel,
                        &mut slice,
                    )?;
                    for (b, buffer) in layer.iter().zip(layer_bricks.iter_mut()) {
                        if let Some(buffer) = buffer {
                            let at = z as usize * b.slice_bytes(texel);
                            b.copy_rows(&slice, nx, texel, &mut buffer.mapped_mut()[at..]);
                        }
                    }
                }
            }
        } else {
            Self::upload_staged(
                device,
                (commands, timeout),
                &layout,
                &bricks,
                &mut slice,
                &mut fill,
            )?;
        }
        let mut table = Buffer::new(
            device,
            "brick table",
            8 * bricks.len() as u64,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
            MemoryLocation::CpuToGpu,
        )?;
        let addresses: Vec<u64> = bricks
            .iter()
            .map(|b| b.as_ref().map_or(0, Buffer::device_address))
            .collect();
        table.mapped_mut()[..8 * addresses.len()].copy_from_slice(bytemuck::cast_slice(&addresses));
        let seconds = started.elapsed().as_secs_f64();
        log::info!(
            "{} of {} bricks, {bytes} bytes, filled in {seconds:.2} s ({:.0} MB/s)",
            bricks.iter().flatten().count(),
            bricks.len(),
            bytes as f64 / seconds / 1e6
        );
        Ok(Self {
            layout,
            _bricks: bricks,
            table,
            bytes,
        })
    }

    /// Fills `bricks` through a staging buffer of at most [`STAGING_BYTES`] (or one
    /// z-slice of a layer), a layer of bricks at a time: each brick's slices of a chunk,
    /// then one submission of their copies.
    fn upload_staged(
        device: &Arc<Device>,
        (commands, timeout): (&mut Commands, Duration),
        layout: &BrickLayout,
        bricks: &[Option<Buffer>],
        slice: &mut [u8],
        fill: &mut impl FnMut(u32, u32, u32, &mut [u8]) -> Result<()>,
    ) -> Result<()> {
        let texel = layout.samples.bytes() as usize;
        let nx = layout.dims[0] as usize;
        let boxes: Vec<BrickBox> = (0..layout.count()).map(|i| layout.brick(i)).collect();
        let per_layer = (layout.grid[0] * layout.grid[1]) as usize;
        let layer_slice: usize = boxes[..per_layer]
            .iter()
            .map(|b| b.slice_bytes(texel))
            .sum();
        // (Absent bricks keep their place in the staging layout: simpler, and a part's
        // layers are few.)
        let staging_bytes = STAGING_BYTES.max(layer_slice as u64 + 4);
        let mut staging = Buffer::new(
            device,
            "brick staging",
            staging_bytes,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        for (layer, layer_bricks) in boxes.chunks(per_layer).zip(bricks.chunks(per_layer)) {
            if layer_bricks.iter().all(Option::is_none) {
                continue;
            }
            let depth = layer[0].size[2];
            let rows = present_rows(layer, layer_bricks);
            let slices_per_chunk = (staging_bytes as usize / layer_slice).clamp(1, depth as usize);
            let mut z0 = 0;
            while z0 < depth {
                let z1 = (z0 + slices_per_chunk as u32).min(depth);
                let chunk = (z1 - z0) as usize;
                // Staging: each brick's slices z0..z1, brick after brick.
                for z in z0..z1 {
                    fill_rows(fill, layer[0].origin[2] + z, &rows, nx * texel, slice)?;
                    let mut at = 0;
                    for b in layer {
                        let dst = at + (z - z0) as usize * b.slice_bytes(texel);
                        b.copy_rows(slice, nx, texel, &mut staging.mapped_mut()[dst..]);
                        at += b.slice_bytes(texel) * chunk;
                    }
                }
                let cmd = commands.begin()?;
                let mut at = 0;
                for (b, buffer) in layer.iter().zip(layer_bricks) {
                    let brick_slice = b.slice_bytes(texel) as u64;
                    let Some(buffer) = buffer else {
                        at += brick_slice * chunk as u64;
                        continue;
                    };
                    let offset = u64::from(z0) * brick_slice;
                    // Whole words: the last copy pads to the buffer's end.
                    let copy = if z1 == depth {
                        buffer.size() - offset
                    } else {
                        brick_slice * chunk as u64
                    };
                    record_copy_to(device, cmd, &staging, at, buffer, offset, copy);
                    if z1 == depth {
                        barrier::buffer(device, cmd, buffer, TRANSFER_WRITE, COMPUTE_READ);
                    }
                    at += brick_slice * chunk as u64;
                }
                // The staging memory is rewritten next round.
                commands.submit_and_wait(timeout)?;
                z0 = z1;
            }
        }
        Ok(())
    }

    /// The table's device address, as the kernels' `uvec2` (low word first).
    pub fn table_address(&self) -> [u32; 2] {
        let a = self.table.device_address();
        [a as u32, (a >> 32) as u32]
    }
}

/// The rows (y, from the first to one past the last) the stored bricks of a layer read.
/// (Called for layers that store a brick.)
fn present_rows<T>(layer: &[BrickBox], stored: &[Option<T>]) -> std::ops::Range<u32> {
    let present = || layer.iter().zip(stored).filter(|(_, s)| s.is_some());
    let first = present().map(|(b, _)| b.origin[1]).min().unwrap_or(0);
    let end = present()
        .map(|(b, _)| b.origin[1] + b.size[1])
        .max()
        .unwrap_or(0);
    first..end
}

/// Fills `rows` of z-slice `z` into their place in `slice` (rows of `row_bytes`).
fn fill_rows(
    fill: &mut impl FnMut(u32, u32, u32, &mut [u8]) -> Result<()>,
    z: u32,
    rows: &std::ops::Range<u32>,
    row_bytes: usize,
    slice: &mut [u8],
) -> Result<()> {
    let out = &mut slice[rows.start as usize * row_bytes..rows.end as usize * row_bytes];
    fill(z, rows.start, rows.end - rows.start, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bricks_cover_every_cell_once_and_share_one_sample_plane() {
        let layout = BrickLayout::new([37, 16, 5], [16, 8, 4], BrickSamples::F32).unwrap();
        assert_eq!(layout.grid, [3, 2, 1]);
        let mut owners = vec![0u32; 36 * 15 * 4];
        for i in 0..layout.count() {
            let b = layout.brick(i);
            for a in 0..3 {
                assert!(b.origin[a] + b.size[a] <= layout.dims[a]);
            }
            // Its cells: all but the last sample plane along each axis.
            for z in b.origin[2]..b.origin[2] + b.size[2] - 1 {
                for y in b.origin[1]..b.origin[1] + b.size[1] - 1 {
                    for x in b.origin[0]..b.origin[0] + b.size[0] - 1 {
                        owners[(x + 36 * (y + 15 * z)) as usize] += 1;
                    }
                }
            }
        }
        assert!(owners.iter().all(|&n| n == 1));
        assert_eq!(layout.brick(2).size, [5, 9, 5]);
        assert_eq!(layout.shifts_word(), 4 | 3 << 5 | 2 << 10 | 1 << 15);
    }

    #[test]
    fn fitting_halves_the_longest_axis_until_a_brick_fits() {
        // 2048 x 2048 x 1024 u8 as 16-bit texels under a 2 GiB allocation and 4096 texels.
        let layout =
            BrickLayout::fitting([2048, 2048, 1024], BrickSamples::Unorm16, 4096, 1 << 31, 8)
                .unwrap();
        assert_eq!(layout.count(), 8);
        assert!(brick_bytes(layout.brick(0).samples(), 2) <= 1 << 31);
        // The same volume kept as 8-bit bricks: half as many.
        let bytes8 =
            BrickLayout::fitting([2048, 2048, 1024], BrickSamples::U8, 4096, 1 << 31, 8).unwrap();
        assert_eq!(bytes8.count(), 4);
        assert!(bytes8.bytes() < (1 << 32) + (1 << 26));
        // One brick when everything fits.
        let one =
            BrickLayout::fitting([64, 64, 64], BrickSamples::Unorm16, 4096, 1 << 31, 2).unwrap();
        assert_eq!(one.count(), 1);
        // Edges stay whole macrocells.
        let small =
            BrickLayout::fitting([300, 300, 300], BrickSamples::F32, 4096, 1 << 16, 8).unwrap();
        assert!(small.brick_cells.iter().all(|&c| c % 8 == 0));
        assert!(BrickLayout::fitting([300, 300, 300], BrickSamples::F32, 4096, 64, 8).is_err());
        assert!(BrickLayout::new([10, 10, 10], [6, 8, 8], BrickSamples::U8).is_err());
    }
}
