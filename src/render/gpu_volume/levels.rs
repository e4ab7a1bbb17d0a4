//! The host's copy of a volume's coarse min/max levels (macrocells and skip blocks, and
//! the cells block by block where kept), read back once at upload: what the host derives
//! per iso value from them (the levels' candidates, the active macrocells that bound a
//! frame's rays, the macrocells that can show a cap), tested as the kernels test ranges.

use ash::vk;

use crate::render::gpu_volume::part::VolumePart;
use crate::render::skip::{BrickCellRanges, GpuIsos};
use crate::volume::GpuEncoding;

/// How the min/max levels store an entry for samples in `encoding`: 16-bit data packs
/// min | max into one word (`true`, 4 bytes); f32 data takes two words.
pub(crate) fn range_entries(encoding: &GpuEncoding) -> (bool, u64) {
    let packed16 = encoding.format == vk::Format::R16_UNORM;
    (packed16, if packed16 { 4 } else { 8 })
}

/// One frame's active macrocells (`GpuVolume::active_macrocells`), as boxes.
#[derive(Default)]
pub(crate) struct ActiveMacrocells {
    /// Every macrocell a ray can meet the surface or a cap in.
    pub active: Vec<[[u32; 3]; 2]>,
    /// The boundary macrocells that can show a cap.
    pub caps: Vec<[[u32; 3]; 2]>,
}

/// The grid the levels cover.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LevelGrid {
    /// Samples along x, y and z.
    pub dims: [u32; 3],
    /// Macrocells along x, y and z.
    pub macro_dims: [u32; 3],
    /// Cells per macrocell edge.
    pub macro_size: u32,
    /// The part of a split volume the levels are of.
    pub part: Option<VolumePart>,
}

/// The levels as the kernel stores them (one word per entry when packed 16-bit, else two).
pub(crate) struct HostLevels {
    pub packed16: bool,
    /// The macrocell level.
    pub macro_words: Vec<u32>,
    /// The skip-block level.
    pub brick_words: Vec<u32>,
    /// The per-cell level block by block, for the blocks' candidate bits at each new iso
    /// value: where the cell level exists and a block's bits fit two words (S ≤ 4).
    pub brick_cells: Option<BrickCellRanges>,
    pub grid: LevelGrid,
}

impl HostLevels {
    /// Whether each macrocell's range holds `iso` (x fastest), tested as the GPU tests
    /// ranges.
    pub fn macrocells_holding(&self, iso: &GpuIsos) -> Vec<bool> {
        self.holding(&self.macro_words, iso)
    }

    /// Whether each skip block's range holds `iso` (x fastest).
    pub fn bricks_holding(&self, iso: &GpuIsos) -> Vec<bool> {
        self.holding(&self.brick_words, iso)
    }

    /// Whether frames without the per-cell map read their cells' near distances (else
    /// cells of active bricks fetch their corners).
    pub fn has_near_cells(&self) -> bool {
        self.brick_cells.is_some()
    }

    /// Whether each range of a level (`words` as the kernel stores them) holds `iso`.
    fn holding(&self, words: &[u32], iso: &GpuIsos) -> Vec<bool> {
        if self.packed16 {
            words.iter().map(|&w| iso.in_packed_range(w)).collect()
        } else {
            words
                .chunks_exact(2)
                .map(|w| iso.in_float_range(f32::from_bits(w[0]), f32::from_bits(w[1])))
                .collect()
        }
    }

    /// The boxes (voxel-index corners) of the macrocells a ray can meet the surface in at
    /// `iso`, and among them those that only show a cap. A macrocell is active when its
    /// range holds the iso value or it is a boundary macrocell that can show a cap (a ray
    /// entering the volume at or above the iso value hits its box face there,
    /// glsl/ray.glsl), so that the clip box and the culling keep caps.
    pub fn active_macrocells(&self, iso: &GpuIsos) -> ActiveMacrocells {
        let holding = self.macrocells_holding(iso);
        let caps = self.cap_macrocells(iso);
        let boxes = |keep: &dyn Fn(usize) -> bool| -> Vec<[[u32; 3]; 2]> {
            (0..holding.len())
                .filter(|&i| keep(i))
                .map(|i| self.macrocell_box(i as u32))
                .collect()
        };
        ActiveMacrocells {
            active: boxes(&|i| holding[i] || caps[i]),
            caps: boxes(&|i| caps[i]),
        }
    }

    /// Macrocell `index`'s box in voxel-index corners.
    fn macrocell_box(&self, index: u32) -> [[u32; 3]; 2] {
        let dims = self.grid.dims;
        let [mx, my, _] = self.grid.macro_dims;
        let size = self.grid.macro_size;
        let m = [index % mx, (index / mx) % my, index / (mx * my)];
        let lo = m.map(|c| c * size);
        [lo, [0, 1, 2].map(|a| (lo[a] + size).min(dims[a] - 1))]
    }

    /// Whether each macrocell is on the volume's boundary with a sample at or above `iso`
    /// (within the kernel's slack): where a ray may enter the object through the box. A
    /// part's own faces count too: the object inside a part is bounded by its surface
    /// there and by those faces, so together they cover every ray that can reach a cap
    /// in the part (a clip plane's cap inside the object).
    fn cap_macrocells(&self, iso: &GpuIsos) -> Vec<bool> {
        let m = self.grid.macro_dims;
        let size = self.grid.macro_size;
        let on_part_face = |c: [u32; 3]| {
            self.grid.part.is_some_and(|p| {
                let owned = (0..3).all(|a| (p.lo[a]..p.hi[a]).contains(&(c[a] * size)));
                owned && (0..3).any(|a| c[a] * size == p.lo[a] || (c[a] + 1) * size >= p.hi[a])
            })
        };
        let count = m.iter().product::<u32>() as usize;
        (0..count)
            .map(|i| {
                let c = [
                    i as u32 % m[0],
                    (i as u32 / m[0]) % m[1],
                    i as u32 / (m[0] * m[1]),
                ];
                let boundary = (0..3).any(|a| c[a] == 0 || c[a] + 1 == m[a]) || on_part_face(c);
                let iso = iso.lowest();
                let max_reaches = if self.packed16 {
                    (self.macro_words[i] >> 16) as f32 >= iso.bounds16[1]
                } else {
                    // A superset of the kernel's cap test (`starts_inside`: a filtered
                    // boundary value at or above the iso value), a few ulps wide for the
                    // sampler's rounding of interpolated values.
                    let hi = f64::from(f32::from_bits(self.macro_words[2 * i + 1]));
                    let iso = f64::from(iso.value);
                    hi >= iso - 2e-7 * iso.abs()
                };
                boundary && max_reaches
            })
            .collect()
    }
}

/// Smallest and largest value of a min/max level's entries, in GPU units (packed16: min |
/// max << 16 in 16-bit unorm; else two f32 words per entry).
pub(crate) fn level_range(words: &[u32], packed16: bool) -> [f32; 2] {
    let mut range = [f32::INFINITY, f32::NEG_INFINITY];
    let mut add = |lo: f32, hi: f32| {
        range = [range[0].min(lo), range[1].max(hi)];
    };
    if packed16 {
        for &w in words {
            add((w & 0xffff) as f32 / 65535.0, (w >> 16) as f32 / 65535.0);
        }
    } else {
        for pair in words.chunks_exact(2) {
            add(f32::from_bits(pair[0]), f32::from_bits(pair[1]));
        }
    }
    range
}
