//! What an upload builds besides the image (`VolumeOptions`), and the grid sizes of the
//! skipping levels chosen from a volume's size.

use crate::error::{invalid, Result};
use crate::render::gpu_volume::bricks::{check_brick_cells, DEFAULT_BRICK_BYTES};
use crate::render::gpu_volume::part::VolumePart;

/// Cells per macrocell edge of the empty-space-skipping grid for large volumes.
pub const MACROCELL_CELLS: u32 = 8;

/// Default for the most device memory the octant sections of a per-cell distance map may
/// take (8 bytes per cell: up to about 128³ cells). Larger maps cost more to build per iso
/// value than they save per frame on lavapipe (README: Bonsai's 133 MB took 2.3 s for the
/// bench's octants against 0.48 s for one map, for 10 % shorter frames).
pub const OCTANT_MAP_BUDGET: u64 = 16 << 20;

/// The macrocell edge (in cells) used for a volume of `dims` samples: 2 for small volumes
/// (at most 64 samples per axis), whose frames are mostly per-ray cost, so that the
/// per-tile culling that projects macrocells is finer.
pub fn macrocell_cells_for(dims: [u32; 3]) -> u32 {
    if dims.iter().all(|&d| d <= 64) {
        MACROCELL_CELLS / 4
    } else {
        MACROCELL_CELLS
    }
}

/// The brick edge (in cells) of the level the traversal leaps by until an iso value's
/// per-cell distance map is built: half a macrocell's, at least 2. Its min/max is built at
/// upload with the macrocells'; per iso value the host computes each brick's distance
/// from it (Bonsai: 64³ bricks).
pub fn brick_cells_for(macro_cells: u32) -> u32 {
    (macro_cells / 2).max(2)
}

/// What an upload builds besides the image; taken by `Renderer::set_volume_with`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VolumeOptions {
    /// Store the per-cell levels, min/max and skipping distance (default true; each is
    /// left out anyway when it would exceed `maxStorageBufferRange`). Without the min/max
    /// level the distance build tests each cell's 8 corners; without the distance level
    /// skipping takes each cell's macrocell bound and tests cells of active macrocells by
    /// their corners.
    pub cell_ranges: bool,
    /// Build the per-cell distance map at each iso value (default true). Without it every
    /// frame leaps by the brick level, as frames do until the map is built: cells of
    /// active bricks are tested by the bricks' candidate bits where the per-cell ranges
    /// are stored (else by their corners). Saves the map's memory (a byte per cell) and
    /// its build, at the cost of slower frames.
    pub distance_cells: bool,
    /// Compute each new iso value's per-cell map on the host, from the candidate bits it
    /// computes for the brick level anyway (default true; skip/host_map.rs), so the first
    /// frame at the iso value reads it; false: the GPU builds it over frames (as without
    /// the per-cell ranges, which the host then lacks).
    pub host_distance_maps: bool,
    /// The most device memory the per-cell distance map's octant sections may take
    /// (default [`OCTANT_MAP_BUDGET`]; 0: never). With them the map has one section per
    /// octant of ray directions, counting only the candidate cells a ray of that octant
    /// can reach, so rays leap further; a section is built the first time a frame has
    /// rays in its octant. Beyond the budget, or past `maxStorageBufferRange`, the map has
    /// one section for all directions.
    pub octant_map_budget: u64,
    /// Cells per macrocell edge, 2..=64; `None` chooses from the volume's size
    /// ([`macrocell_cells_for`]).
    pub macrocell_cells: Option<u32>,
    /// Store the volume as bricks of this many cells per edge (a power of two, at least 4
    /// and a multiple of the macrocell size) even where it fits one 3D image; `None`:
    /// bricks only where it does not (bricks.rs).
    pub brick_cells: Option<u32>,
    /// The most bytes one brick may take when the split is chosen (default
    /// [`DEFAULT_BRICK_BYTES`], capped by `maxMemoryAllocationSize`).
    pub brick_bytes: u64,
    /// Fill bricks through a staging buffer and copies even where the host can write the
    /// device's memory in place (the path of a discrete GPU; tests take it on lavapipe).
    pub staged_brick_upload: bool,
    /// Store and render only this part of the volume (sort-last rendering, parts.rs): its
    /// bricks of `part.brick_cells` and their neighbours; rays walk only its cells.
    pub part: Option<VolumePart>,
}

impl Default for VolumeOptions {
    fn default() -> Self {
        Self {
            cell_ranges: true,
            distance_cells: true,
            host_distance_maps: true,
            octant_map_budget: OCTANT_MAP_BUDGET,
            macrocell_cells: None,
            brick_cells: None,
            brick_bytes: DEFAULT_BRICK_BYTES,
            staged_brick_upload: false,
            part: None,
        }
    }
}

impl VolumeOptions {
    /// Checks the options before anything is built.
    pub fn validate(&self) -> Result<()> {
        if let Some(cells) = self.macrocell_cells {
            if !(2..=64).contains(&cells) {
                return Err(invalid(
                    "macrocell size",
                    format!("{cells} must be in 2..=64"),
                ));
            }
        }
        // Multiples of the macrocell size: checked where that size is known (bricks.rs).
        self.brick_cells.map_or(Ok(()), check_brick_cells)
    }

    /// The macrocell edge (cells) for a volume of `dims` samples: the option, or
    /// [`macrocell_cells_for`] doubled until the macrocell and brick levels fit one
    /// storage binding of `max_range` bytes at `entry_bytes` per entry.
    pub fn macro_size(&self, dims: [u32; 3], entry_bytes: u64, max_range: u64) -> u32 {
        if let Some(cells) = self.macrocell_cells {
            return cells;
        }
        let mut size = macrocell_cells_for(dims);
        let entries = |cells_per_entry: u32| -> u64 {
            dims.iter()
                .map(|&d| u64::from((d - 1).div_ceil(cells_per_entry)))
                .product()
        };
        while size < 64
            && (entries(size) + entries(brick_cells_for(size))) * entry_bytes > max_range
        {
            size *= 2;
        }
        size
    }
}
