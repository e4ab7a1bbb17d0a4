//! One frame's plan: the inputs checked, the iso value converted to GPU units (the only
//! place it is), the box the rays are clipped to, the dispatched rectangle or the culled
//! list of pixel blocks, the kernel variant and the uniform block.

use glam::DVec3;

use crate::error::{Error, Result};
use crate::render::camera::{Camera, CameraBasis};
use crate::render::frame::cull::{BlockMask, TileList, BLOCK};
use crate::render::gpu_volume::part::VolumePart;
use crate::render::gpu_volume::{ActiveMacrocells, GpuVolume};
use crate::render::kernels::ids::{MAX_CLIP_FACES, MAX_SURFACES};
use crate::render::kernels::layout::RaycastParams;
use crate::render::kernels::{Kernels, Variant};
use crate::render::settings::{Light, RangeTest, RenderSettings};
use crate::render::skip::distance::BuildWork;
use crate::render::skip::range::iso_slack_rel;
use crate::render::skip::GpuIsos;
use crate::render::submit::Submitter;
use crate::render::surfaces::{composite_order, Surface, ALPHA_STOP};
use crate::vk::Context;

/// Workgroups per row of a tiled dispatch (under every device's maxComputeWorkGroupCount.x).
const TILES_PER_ROW: u32 = 4096;

/// One frame's dispatch.
pub(crate) struct Plan {
    pub params: RaycastParams,
    pub variant: Variant,
    pub groups: [u32; 3],
    /// Only the box's rectangle (or the listed blocks) is dispatched: the rest of the
    /// image is cleared to the background first.
    pub clipped: bool,
    /// Blocks to dispatch, one SIMD group each, when culling per block pays.
    pub tiles: Option<TileList>,
    /// The index in the settings' surface list of each composited surface, in the
    /// kernel's order (lowest iso value first): per-surface outputs are by this order.
    pub surface_order: Vec<usize>,
    /// The per-cell distance build work to record before the dispatch.
    pub build: BuildWork,
}

impl Plan {
    /// The plan restricted to one pixel's pick.
    pub fn for_pick(mut self, pixel: [u32; 2]) -> Self {
        self.params.rect_lo = pixel;
        self.params.rect_hi = [pixel[0] + 1, pixel[1] + 1];
        self.params.tile_count = 0;
        self.tiles = None;
        self.groups = [1, 1, 1];
        self.clipped = true;
        self.variant = self.variant.for_pick();
        self
    }
}

/// What planning a frame may use besides the camera and settings.
pub(crate) struct Planner<'a> {
    pub ctx: &'a Context,
    pub submitter: &'a mut Submitter,
    pub kernels: &'a mut Kernels,
    pub volume: &'a mut GpuVolume,
    /// Cull pixel blocks by the candidates they can see (`Renderer::set_tile_culling`).
    pub tile_culling: bool,
    /// Spread per-cell distance builds over frames (`Renderer::set_deferred_distance_builds`).
    pub deferred: bool,
}

impl Planner<'_> {
    /// Checks the inputs and works out one frame's dispatch, with the skipping distance
    /// maps' work for it: the macrocell level at a new iso value, and the per-cell build,
    /// all of it first in its own submission, or deferred a share of it for the caller to
    /// record before the dispatch (`Plan::build`); the frame reads the per-cell map only
    /// where that is then complete for it. `clip` allows dispatching only the box's
    /// rectangle (the caller then clears the rest): the standalone path.
    pub fn plan(&mut self, camera: &Camera, settings: &RenderSettings, clip: bool) -> Result<Plan> {
        settings.validate()?;
        let basis = camera.basis(settings.width, settings.height)?;
        // The surfaces rays can reach, lowest iso value first; one opaque surface is the
        // single-surface kernel.
        let uncapped = settings.has_uncapped_cuts();
        let order = composite_order(&settings.surface_list(), uncapped);
        let composite = uncapped || !(order.len() == 1 && order[0].1.is_opaque());
        let encoding = &self.volume.layout.encoding;
        let iso = GpuIsos::new(encoding, order.iter().map(|(_, s)| s.iso));
        let skipping = settings.skipping;
        let octants = basis.ray_octants();
        // Before the culling, which may use the map's candidate cells.
        let build = match (skipping, self.deferred) {
            (false, _) => BuildWork::default(),
            (true, true) => self.volume.schedule_distance(&iso, octants, true, clip)?,
            (true, false) => {
                self.volume.ensure_distance(
                    self.ctx,
                    self.submitter,
                    self.kernels,
                    &iso,
                    octants,
                )?;
                BuildWork::default()
            }
        };
        let volume = &*self.volume;
        let layout = volume.layout;
        if let Some(part) = layout.part {
            check_part_frame(&part, settings)?;
        }
        // The boxes of the active macrocells, found once for the clip box and the culling.
        let culls = skipping && settings.range_test != RangeTest::EntryExit;
        let macrocells = if culls {
            volume.levels.active_macrocells(&iso)
        } else {
            ActiveMacrocells::default()
        };
        let active = &macrocells.active;
        // The box the rays are clipped to (voxel-index units): the whole volume, or with
        // skipping the bounds of the macrocells whose range holds the iso value (`None`
        // when none does: no ray can hit). Rays meet the surface only inside such
        // macrocells, so the clip changes no hit, and its planes are cell planes, so no
        // segment changes.
        let traced = if culls {
            active.iter().copied().reduce(|[alo, ahi], [lo, hi]| {
                [
                    [0, 1, 2].map(|a| alo[a].min(lo[a])),
                    [0, 1, 2].map(|a| ahi[a].max(hi[a])),
                ]
            })
        } else {
            Some([[0; 3], layout.dims.map(|d| d - 1)])
        };
        // A part's rays walk its own cells only (the active macrocells are its own).
        let traced = match layout.part {
            Some(part) => traced.and_then(|[lo, hi]| {
                let lo = [0, 1, 2].map(|a| lo[a].max(part.lo[a]));
                let hi = [0, 1, 2].map(|a| hi[a].min(part.hi[a]));
                (0..3).all(|a| lo[a] <= hi[a]).then_some([lo, hi])
            }),
            None => traced,
        };
        let spacing = DVec3::from(layout.spacing.map(f64::from));
        let world = |c: [u32; 3]| DVec3::from(c.map(f64::from)) * spacing;
        let full = [0, 0, settings.width, settings.height];
        let rect = match (clip, traced) {
            (false, _) => full,
            (true, Some([lo, hi])) => basis.box_rectangle(world(lo), world(hi)),
            (true, None) => [0, 0, 0, 0],
        };
        // An empty box (no macrocell holds the iso value) is traced as a degenerate one.
        let traced = traced.unwrap_or([[0; 3]; 2]);
        // Per-block culling only where there is a rectangle to cull within.
        let tiles = if clip && culls && self.tile_culling && rect[2] > rect[0] {
            // The candidate cells themselves where the map kept them (small volumes),
            // else the active macrocells.
            // Candidate boxes come with the boundary macrocells that can show a cap (the
            // active macrocells include them).
            let boxes = match volume.distance.candidate_boxes(&iso) {
                Some(candidates) => {
                    let mut boxes = candidates.to_vec();
                    boxes.extend_from_slice(&macrocells.caps);
                    boxes
                }
                None => runs_along_x(active, RUN_MACROCELLS),
            };
            let boxes: Vec<(DVec3, DVec3)> = boxes
                .iter()
                .map(|&[lo, hi]| (world(lo), world(hi)))
                .collect();
            culled_blocks(&basis, settings, &boxes)
        } else {
            None
        };
        let mut groups = [
            (rect[2] - rect[0]).div_ceil(settings.workgroup[0]),
            (rect[3] - rect[1]).div_ceil(settings.workgroup[1]),
            1,
        ];
        if let Some(tiles) = &tiles {
            // Each workgroup traces as many listed blocks as it has SIMD groups of 8.
            let per_group = settings.workgroup[0] * settings.workgroup[1] / 8;
            let n = (tiles.len() as u32).div_ceil(per_group);
            groups = [n.min(TILES_PER_ROW), n.div_ceil(TILES_PER_ROW), 1];
        }
        let max_groups = self.ctx.info().max_compute_work_group_count;
        if groups[0] > max_groups[0] || groups[1] > max_groups[1] {
            return Err(Error::OverLimit {
                what: "workgroups per dispatch".into(),
                value: groups[0].max(groups[1]).into(),
                limit: max_groups[0].min(max_groups[1]).into(),
            });
        }
        let variant = Variant::new(
            settings,
            volume.distance.cells_ready(octants, &build),
            tiles.is_some(),
            composite,
        )
        .with_bricks(volume.layout.bricked.is_some())
        .with_part(volume.layout.part.is_some())
        .with_near_cells(volume.levels.has_near_cells());
        self.kernels.ensure_raycast(variant)?;
        let tile_count = tiles.as_ref().map_or(0, |t| t.len() as u32);
        let surfaces: Vec<Surface> = order.iter().map(|(_, s)| *s).collect();
        let params = FrameParams {
            basis: &basis,
            settings,
            volume,
            surfaces: &surfaces,
            rect,
            traced,
            tile_count,
        }
        .encode();
        Ok(Plan {
            params,
            variant,
            groups,
            clipped: rect != full || tiles.is_some(),
            tiles,
            surface_order: order.iter().map(|(i, _)| *i).collect(),
            build,
        })
    }
}

/// The 4×2 pixel blocks of the image that can see one of `boxes` (world corners), with
/// where their rays start (cull.rs `TileList`); `None` when culling would not pay (a box is
/// beside or behind the eye, nothing is culled, or the workgroup is not a whole number of
/// SIMD groups of 8 that the kernel maps to blocks).
fn culled_blocks(
    basis: &CameraBasis,
    settings: &RenderSettings,
    boxes: &[(DVec3, DVec3)],
) -> Option<TileList> {
    let [wx, wy] = settings.workgroup;
    if (wx * wy) % 8 != 0 || wx % BLOCK[0] != 0 || wy % BLOCK[1] != 0 {
        return None;
    }
    // The boxes split between the cores (thousands of macrocells take milliseconds of a
    // frame's host time), each part's marks merged.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let parts = cores.min(boxes.len().div_ceil(MIN_BOXES_PER_THREAD)).max(1);
    let mark = |part: &[(DVec3, DVec3)]| {
        let mut mask = BlockMask::new(settings.width, settings.height)?;
        part.iter()
            .all(|&(lo, hi)| mask.mark_box(basis, lo, hi))
            .then_some(mask)
    };
    if parts == 1 {
        return mark(boxes)?.into_tiles();
    }
    let masks: Vec<Option<BlockMask>> = std::thread::scope(|scope| {
        let threads: Vec<_> = boxes
            .chunks(boxes.len().div_ceil(parts))
            .map(|part| scope.spawn(move || mark(part)))
            .collect();
        threads
            .into_iter()
            .map(|t| t.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut masks = masks.into_iter();
    let mut mask = masks.next()??;
    for other in masks {
        mask.merge(&other?);
    }
    mask.into_tiles()
}

/// The most active macrocells merged into one culling box along x: their union is a box
/// whose silhouette is the union of theirs (the same blocks), in a quarter of the
/// projections, at the cost of starting some blocks' rays up to that many macrocells
/// earlier (the run's nearest distance).
const RUN_MACROCELLS: u32 = 4;

/// `boxes` (voxel-index corners, in index order, x fastest) with runs of up to `most`
/// neighbours along x merged.
fn runs_along_x(boxes: &[[[u32; 3]; 2]], most: u32) -> Vec<[[u32; 3]; 2]> {
    let mut runs: Vec<([[u32; 3]; 2], u32)> = Vec::with_capacity(boxes.len());
    for &[lo, hi] in boxes {
        match runs.last_mut() {
            Some(([rlo, rhi], n))
                if *n < most && rhi[0] == lo[0] && rlo[1..] == lo[1..] && rhi[1..] == hi[1..] =>
            {
                rhi[0] = hi[0];
                *n += 1;
            }
            _ => runs.push(([lo, hi], 1)),
        }
    }
    runs.into_iter().map(|(b, _)| b).collect()
}

/// Fewer boxes than this per thread are marked on one: a thread costs tens of µs.
const MIN_BOXES_PER_THREAD: usize = 512;

/// The inputs of a frame's uniform block.
struct FrameParams<'a> {
    basis: &'a CameraBasis,
    settings: &'a RenderSettings,
    volume: &'a GpuVolume,
    /// The composited surfaces, lowest iso value first (the first is the single-surface
    /// kernel's).
    surfaces: &'a [Surface],
    /// The dispatched pixel rectangle `[x0, y0, x1, y1)`.
    rect: [u32; 4],
    /// The box the rays are clipped to, in voxel-index units.
    traced: [[u32; 3]; 2],
    tile_count: u32,
}

impl FrameParams<'_> {
    fn encode(&self) -> RaycastParams {
        let (s, v, b) = (self.settings, &self.volume.layout, self.basis);
        // Double-floats: hi = f32(v), lo = f32(v - hi), ~48 bits of v together.
        let hi = |d: DVec3| [d.x as f32, d.y as f32, d.z as f32];
        let lo = |d: DVec3| {
            let h = hi(d);
            [0, 1, 2].map(|a| (d[a] - f64::from(h[a])) as f32)
        };
        let spacing = DVec3::from(v.spacing.map(f64::from));
        let inv_spacing = DVec3::ONE / spacing;
        let origin = b.eye / spacing;
        // The cells rays walk (first, last): a part's, else all.
        let owned = VolumePart::owned_cells(v.part, v.dims);
        let (w, h) = (f64::from(s.width), f64::from(s.height));
        let corner = b.forward - b.right + b.up;
        let step_x = b.right * (2.0 / w);
        let step_y = b.up * (-2.0 / h);
        let (light_dir, headlight) = match s.light {
            Light::Headlight => ([0.0; 3], 1),
            Light::Direction(d) => (glam::Vec3::from(d).normalize().to_array(), 0),
        };
        let signed = |v: [u32; 3]| v.map(|c| c as i32);
        let float = |v: [u32; 3]| v.map(|c| c as f32);
        let mut surface_rgba = [[0.0; 4]; MAX_SURFACES];
        let mut surface_iso = [[0.0; 4]; MAX_SURFACES / 4];
        for (i, surface) in self.surfaces.iter().enumerate() {
            let [r, g, b] = surface.color;
            surface_rgba[i] = [r, g, b, surface.opacity];
            surface_iso[i / 4][i % 4] = v.encoding.to_gpu(f64::from(surface.iso));
        }
        let first = self.surfaces[0];
        // Each clip face as a unit normal and the eye's distance inside it (the kernel's
        // world frame), so that the kernel's t along the unit ray is one division.
        let faces = s.clip.faces();
        let mut clip = [[0.0; 4]; MAX_CLIP_FACES];
        for (slot, face) in clip.iter_mut().zip(&faces) {
            let n = DVec3::from(face.normal.map(f64::from));
            let len = n.length();
            let inside = (f64::from(face.offset) - n.dot(b.eye)) / len;
            let [x, y, z] = (n / len).as_vec3().to_array();
            *slot = [x, y, z, inside as f32];
        }
        RaycastParams {
            origin: hi(origin),
            iso: surface_iso[0][0],
            cam_corner: hi(corner),
            tolerance: (v.encoding.scale * f64::from(s.tolerance)) as f32,
            cam_step_x: hi(step_x),
            normal_step: s.normal_step,
            cam_step_y: hi(step_y),
            bisections: s.bisections as i32,
            inv_spacing: hi(inv_spacing),
            headlight,
            light_dir,
            ambient: s.ambient,
            diffuse: first.color,
            shininess: s.shininess,
            specular: s.specular,
            // The level the traversal leaps by without the per-cell map: bricks.
            macro_cells: v.brick_size as i32,
            background: s.background,
            dims: signed(v.dims),
            tile_count: self.tile_count,
            macro_dims: signed(v.brick_dims),
            distance_section_words: self.volume.distance.section_words(),
            box_lo: float(self.traced[0]),
            box_hi: float(self.traced[1]),
            inv_dims: v.dims.map(|d| 1.0 / d as f32),
            image_size: [s.width, s.height],
            rect_lo: [self.rect[0], self.rect[1]],
            rect_hi: [self.rect[2], self.rect[3]],
            origin_lo: lo(origin),
            cam_corner_lo: lo(corner),
            cam_step_x_lo: lo(step_x),
            cam_step_y_lo: lo(step_y),
            inv_spacing_lo: lo(inv_spacing),
            surface_rgba,
            surface_iso,
            surface_count: self.surfaces.len() as u32,
            alpha_stop: ALPHA_STOP,
            clip,
            clip_count: faces.len() as u32,
            clip_caps: u32::from(s.clip.caps),
            brick_table: v.bricked.map_or([0; 2], |b| b.table),
            brick_shifts: v.bricked.map_or(0, |b| b.shifts),
            part_cell_lo: signed(owned[0]),
            part_cell_hi: signed(owned[1]),
            iso_slack_rel: iso_slack_rel(&v.encoding),
            ..Default::default()
        }
    }
}

/// What a part of a split volume can render: opaque surfaces (the nearest hit over the
/// parts is the whole volume's), transparent ones only as premultiplied colour (composited
/// in view order by the caller), with normals that reach no further than its neighbour
/// bricks.
fn check_part_frame(part: &VolumePart, settings: &RenderSettings) -> Result<()> {
    if !settings.output_premultiplied && settings.surface_list().iter().any(|s| !s.is_opaque()) {
        return Err(crate::error::invalid(
            "volume part",
            "a part renders transparent surfaces only with output_premultiplied (their frames are composited in view order: sort_last::composite_in_view_order)",
        ));
    }
    // Central differences reach 2 steps from a hit in the part's cells, plus a cell.
    let reach = 2.0 * settings.normal_step + 1.0;
    if reach > part.brick_cells as f32 {
        return Err(crate::error::invalid(
            "volume part",
            format!(
                "normal step {} reaches past the neighbour bricks ({} cells)",
                settings.normal_step, part.brick_cells
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_merge_neighbours_along_x_only_up_to_the_limit() {
        let cell = |x: u32, y: u32| [[x, y, 0], [x + 8, y + 8, 8]];
        let boxes = [
            cell(0, 0),
            cell(8, 0),
            cell(16, 0),
            cell(24, 0),
            cell(32, 0),
            cell(48, 0),
            cell(56, 8),
        ];
        let runs = runs_along_x(&boxes, 4);
        assert_eq!(
            runs,
            vec![
                [[0, 0, 0], [32, 8, 8]],
                cell(32, 0),
                cell(48, 0),
                cell(56, 8),
            ]
        );
    }
}
