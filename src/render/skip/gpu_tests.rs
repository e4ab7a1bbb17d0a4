//! The GPU's distance maps against the host's exact transforms (skip/oracle.rs), read
//! back under the validation layer.

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::map_layout::MapLayout;
use super::oracle::{chessboard_distances, octant_distances};
use super::range::{GpuIso, GpuIsos};
use super::{CELL_CAP, OCTANTS};
use crate::render::gpu_volume::{GpuVolume, VolumeOptions};
use crate::render::Renderer;
use crate::vk::barrier::{self, COMPUTE_WRITE, HOST_READ, TRANSFER_READ, TRANSFER_WRITE};
use crate::vk::buffer::{record_copy, Buffer};
use crate::{Builtin, Context, ContextOptions, Volume};

/// Runs `body` with a renderer on a context with the validation layer, and fails on any
/// validation message once both are gone.
pub(crate) fn validated(body: impl FnOnce(&mut Renderer)) {
    let options = ContextOptions {
        validation: true,
        device: std::env::var("ISOCAST_DEVICE").ok(),
    };
    let ctx = Context::new(&options).expect("a Vulkan device with the validation layer");
    let report = ctx.validation().expect("validation is on");
    let mut renderer = Renderer::new(&ctx).unwrap();
    body(&mut renderer);
    drop(renderer);
    drop(ctx);
    let messages = report.messages();
    assert!(messages.is_empty(), "validation: {}", messages.join("\n"));
}

/// The contents of one of the renderer's volume's buffers (`which`), read back once its
/// compute and transfer writes are done.
pub(crate) fn read_back(
    renderer: &mut Renderer,
    which: impl FnOnce(&GpuVolume) -> &Buffer,
) -> Vec<u8> {
    let (ctx, submitter, _, volume) = renderer.parts();
    let source = which(volume.expect("a volume"));
    let device = &ctx.device;
    let readback = Buffer::new(
        device,
        "test readback",
        source.size(),
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )
    .unwrap();
    let cmd = submitter.begin().unwrap();
    // The builds' last barriers cover compute reads only.
    barrier::buffer(
        device,
        cmd,
        source,
        COMPUTE_WRITE.and(TRANSFER_WRITE),
        TRANSFER_READ,
    );
    record_copy(device, cmd, source, &readback, source.size());
    barrier::buffer(device, cmd, &readback, TRANSFER_WRITE, HOST_READ);
    submitter.submit_and_wait().unwrap();
    readback.mapped()[..source.size() as usize].to_vec()
}

/// The per-cell distance map as the GPU built it: per section, one byte per cell, x
/// fastest.
fn cell_distances(renderer: &mut Renderer) -> Vec<Vec<u8>> {
    let bytes = read_back(renderer, |volume| volume.distance.cell_buffer());
    let (_, _, _, volume) = renderer.parts();
    let volume = volume.expect("a volume");
    let cell_dims = volume.layout.dims.map(|d| d - 1);
    let layout = MapLayout::new(cell_dims);
    let [cx, cy, cz] = cell_dims;
    bytes
        .chunks_exact(4 * layout.section_words() as usize)
        .map(|bytes| {
            let mut cells = Vec::with_capacity((cx * cy * cz) as usize);
            for z in 0..cz {
                for y in 0..cy {
                    cells.extend((0..cx).map(|x| bytes[layout.byte_index([x, y, z])]));
                }
            }
            cells
        })
        .collect()
}

/// Builds the distance sections a frame with rays in `octants` needs.
fn ensure_distance(renderer: &mut Renderer, iso: f32, octants: u8) {
    let (ctx, submitter, kernels, volume) = renderer.parts();
    let volume = volume.expect("a volume");
    let iso = GpuIsos::new(&volume.layout.encoding, [iso]);
    volume
        .ensure_distance(ctx, submitter, kernels, &iso, octants)
        .unwrap();
}

/// Upload options for one of the map configurations the tests cover: the macrocell size
/// (`None`: chosen), octant sections or one map, and who computes the per-cell map.
fn map_options(
    macrocell_cells: Option<u32>,
    octants: bool,
    host_distance_maps: bool,
) -> VolumeOptions {
    VolumeOptions {
        macrocell_cells,
        octant_map_budget: if octants { u64::MAX } else { 0 },
        host_distance_maps,
        ..Default::default()
    }
}

/// The candidates exactly as the kernels test them: the corners' range holds the iso
/// value (16-bit data in 16-bit units with the kernels' slack, float data exactly).
fn candidates(volume: &Volume, iso: f32) -> Vec<bool> {
    let encoding = volume.encoding();
    let n = volume.sample_count();
    let mut bytes = vec![0u8; n * encoding.texel_bytes as usize];
    volume.encode_into(0, &mut bytes).unwrap();
    let iso = GpuIso::new(&encoding, iso);
    let packed16 = encoding.format == vk::Format::R16_UNORM;
    let texel: Vec<f32> = if packed16 {
        bytemuck::pod_collect_to_vec::<u8, u16>(&bytes)
            .into_iter()
            .map(f32::from)
            .collect()
    } else {
        bytemuck::pod_collect_to_vec(&bytes)
    };
    let [below, above] = if packed16 { iso.bounds16 } else { iso.bounds };
    let [nx, ny, nz] = volume.dims.map(|d| d as usize);
    let mut out = Vec::with_capacity((nx - 1) * (ny - 1) * (nz - 1));
    for z in 0..nz - 1 {
        for y in 0..ny - 1 {
            for x in 0..nx - 1 {
                let corners = (0..8).map(|k| {
                    let (i, j, l) = (x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1));
                    texel[i + nx * (j + ny * l)]
                });
                let (lo, hi) = corners.fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
                out.push(lo <= below && above <= hi);
            }
        }
    }
    out
}

/// The GPU's per-cell map against the exact chessboard distance to the candidates (in
/// an octant map's sections, to those in the section's octant): zero exactly at
/// candidates, never above the truth (a leap never skips one), and exact up to the cap
/// (no leap shorter than it needs to be).
#[test]
fn gpu_cell_distances_are_exact_up_to_the_cap_and_never_over() {
    validated(|renderer| {
        for builtin in Builtin::ALL {
            let volume = builtin.volume();
            let iso = builtin.default_iso();
            let expected = candidates(&volume, iso);
            let cells = volume.dims.map(|d| d - 1);
            let everywhere = chessboard_distances(&expected, cells);
            let per_octant: Vec<Vec<u32>> = (0..OCTANTS)
                .map(|octant| octant_distances(&expected, cells, octant))
                .collect();
            for (macrocell_cells, octants) in [(None, true), (Some(8), true), (None, false)] {
                let options = map_options(macrocell_cells, octants, false);
                renderer.set_volume_with(&volume, &options).unwrap();
                // Two octants first, the rest on demand, as frames would ask for them.
                ensure_distance(renderer, iso, 0b1000_0001);
                ensure_distance(renderer, iso, u8::MAX);
                let size = renderer.volume_stats().unwrap().macrocell_cells;
                let cap = CELL_CAP.max(size);
                let gpu = cell_distances(renderer);
                assert_eq!(gpu.len(), if octants { OCTANTS as usize } else { 1 });
                for (section, gpu) in gpu.iter().enumerate() {
                    let truth = if octants {
                        &per_octant[section]
                    } else {
                        &everywhere
                    };
                    let what = format!("{builtin:?} {macrocell_cells:?} section {section}");
                    for (i, (&g, &t)) in gpu.iter().zip(truth).enumerate() {
                        let g = u32::from(g);
                        assert_eq!(g == 0, expected[i], "{what} cell {i}: {g}");
                        assert!(g <= t, "{what} cell {i}: {g} over the true {t}");
                        assert!(
                            g >= t.min(cap),
                            "{what} cell {i}: {g} under min({t}, {cap})"
                        );
                    }
                }
            }
        }
    });
}

/// The per-cell map the host computes at a new iso value (host_map.rs) is the GPU
/// build's, byte for byte, in every section: one map and octant sections, chosen and
/// fixed macrocell sizes, every built-in volume.
#[test]
fn host_cell_distances_are_the_gpu_builds_byte_for_byte() {
    validated(|renderer| {
        for builtin in Builtin::ALL {
            let volume = builtin.volume();
            let iso = builtin.default_iso();
            for (macrocell_cells, octants) in [(None, true), (Some(8), true), (None, false)] {
                let mut maps = Vec::new();
                for host_distance_maps in [false, true] {
                    let options = map_options(macrocell_cells, octants, host_distance_maps);
                    renderer.set_volume_with(&volume, &options).unwrap();
                    ensure_distance(renderer, iso, u8::MAX);
                    maps.push(cell_distances(renderer));
                }
                assert_eq!(maps[0].len(), maps[1].len());
                for (section, (gpu, host)) in maps[0].iter().zip(&maps[1]).enumerate() {
                    let differing = gpu.iter().zip(host).filter(|(g, h)| g != h).count();
                    assert_eq!(
                        differing, 0,
                        "{builtin:?} {macrocell_cells:?} section {section}: {differing} cells differ"
                    );
                }
            }
        }
    });
}

/// The packed 16-bit range test as distance.comp runs it, against the plain traversal's
/// float test on the texels as the sampler returns them: for 16-bit data with values at
/// and around integer and fractional iso values, every cell the float test accepts is a
/// candidate of the GPU's map (the packed test never rejects one), and every candidate's
/// corners come within one 16-bit unit of the iso value (it accepts little more).
#[test]
fn the_packed_range_test_on_the_gpu_accepts_what_the_float_test_accepts() {
    validated(|renderer| {
        let n = 12u32;
        for (k, base) in [3u32, 1000, 32767, 32768, 65530].into_iter().enumerate() {
            for iso in [base as f32, base as f32 + 0.25, base as f32 + 0.5] {
                // Values base-2 ..= base+3, pseudo-random, so cells end exactly at, just
                // below and just above the iso value.
                let mut state = 0x9e37_79b9u32.wrapping_mul(k as u32 + 1);
                let data: Vec<u16> = (0..n * n * n)
                    .map(|_| {
                        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                        (base + (state >> 29) % 6).saturating_sub(2).min(65535) as u16
                    })
                    .collect();
                let volume = Volume::new(
                    "packed ranges",
                    [n; 3],
                    [1.0; 3],
                    crate::VoxelData::U16(data.clone()),
                )
                .unwrap();
                let options = VolumeOptions {
                    octant_map_budget: 0,
                    host_distance_maps: false,
                    ..Default::default()
                };
                renderer.set_volume_with(&volume, &options).unwrap();
                ensure_distance(renderer, iso, 1);
                let gpu = &cell_distances(renderer)[0];
                let iso_gpu = GpuIso::new(&volume.encoding(), iso).value;
                let m = n as usize - 1;
                for (i, &d) in gpu.iter().enumerate() {
                    let (x, y, z) = (i % m, (i / m) % m, i / (m * m));
                    let corners: Vec<u16> = (0..8)
                        .map(|c| {
                            let (a, b, e) = (x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
                            data[a + n as usize * (b + n as usize * e)]
                        })
                        .collect();
                    let lo = *corners.iter().min().unwrap();
                    let hi = *corners.iter().max().unwrap();
                    let float = |u: u16| f32::from(u) / 65535.0;
                    let float_accepts = float(lo) <= iso_gpu && iso_gpu <= float(hi);
                    let what = format!("iso {iso}, cell {i}: [{lo}, {hi}], distance {d}");
                    if float_accepts {
                        assert_eq!(d, 0, "{what}: the float test accepts it");
                    }
                    if d == 0 {
                        assert!(
                            f64::from(lo) <= f64::from(iso) + 1.0
                                && f64::from(hi) >= f64::from(iso) - 1.0,
                            "{what}: a candidate far from the iso value"
                        );
                    }
                }
            }
        }
    });
}
