//! The host's min/max levels (host_ranges.rs) against the ranges kernels', word for word,
//! read back from the GPU under the validation layer: every encoding, a mirrored volume,
//! odd sizes, bricks.

use glam::{DMat3, DVec3};

use crate::render::gpu_volume::host_ranges::PreparedSamples;
use crate::render::gpu_volume::VolumeOptions;
use crate::render::skip::gpu_tests::{read_back, validated};
use crate::render::world::VolumeFrame;
use crate::render::Renderer;
use crate::volume::{Space, WorldTransform};
use crate::{Volume, VoxelData};

/// The GPU's ranges buffer for the renderer's volume, as words.
fn gpu_words(renderer: &mut Renderer) -> Vec<u32> {
    // A byte vector need not be aligned for u32: copied, not cast.
    bytemuck::pod_collect_to_vec(&read_back(renderer, |volume| volume.ranges_buffer()))
}

/// Samples that vary in every direction and repeat rarely, scaled to `0..span`.
fn pattern(n: usize, span: u32) -> Vec<u32> {
    (0..n as u64)
        .map(|i| ((i * 2_654_435_761) % 1_000_003 % u64::from(span)) as u32)
        .collect()
}

fn volumes() -> Vec<(Volume, VolumeOptions)> {
    let dims = [23u32, 18, 13];
    let n = dims.iter().product::<u32>() as usize;
    let make = |data| Volume::new("pattern", dims, [1.0, 0.8, 1.3], data).unwrap();
    let u8s = make(VoxelData::U8(
        pattern(n, 256).iter().map(|&v| v as u8).collect(),
    ));
    let u16s = make(VoxelData::U16(
        pattern(n, 65536).iter().map(|&v| v as u16).collect(),
    ));
    let i16s = make(VoxelData::I16(
        pattern(n, 65536)
            .iter()
            .map(|&v| (v as i32 - 32768) as i16)
            .collect(),
    ));
    // Finite, both signs, no negative zero (GLSL's min may return either zero).
    let f32s = make(VoxelData::F32(
        pattern(n, 20001)
            .iter()
            .map(|&v| (v as f32 - 10000.5) * 0.37)
            .collect(),
    ));
    let mut mirrored = u8s.clone();
    let axes = DMat3::from_cols(DVec3::new(-1.0, 0.0, 0.0), DVec3::Y * 0.8, DVec3::Z * 1.3);
    mirrored
        .set_world(WorldTransform::new(DVec3::new(5.0, 1.0, 2.0), axes, Space::Lps).unwrap())
        .unwrap();
    let plain = VolumeOptions::default();
    let small_macrocells = VolumeOptions {
        macrocell_cells: Some(4),
        ..Default::default()
    };
    let bricked = VolumeOptions {
        brick_cells: Some(8),
        ..Default::default()
    };
    vec![
        (u8s.clone(), plain),
        (u16s, small_macrocells),
        (i16s, plain),
        (f32s, small_macrocells),
        (mirrored, plain),
        (u8s, bricked),
    ]
}

#[test]
fn host_levels_equal_the_ranges_kernels_word_for_word() {
    validated(|renderer| {
        for (volume, options) in volumes() {
            renderer.set_volume_with(&volume, &options).unwrap();
            let gpu = gpu_words(renderer);
            let shape = renderer
                .range_shape(volume.dims, &volume.encoding(), &options)
                .unwrap();
            let mirrored = VolumeFrame::new(&volume).unwrap().mirrored_x();
            let host = PreparedSamples::new(&volume, shape, mirrored).unwrap();
            let what = format!("{:?} {options:?} mirrored {mirrored}", volume.voxel_type());
            assert_eq!(host.words.len(), gpu.len(), "{what}");
            let first_difference = host.words.iter().zip(&gpu).position(|(h, g)| h != g);
            assert_eq!(first_difference, None, "{what}");
            // The prepared upload gives the same levels to the host and the GPU.
            renderer
                .set_volume_prepared(&volume, &options, Some(host))
                .unwrap();
            assert_eq!(gpu_words(renderer), gpu, "{what}, prepared");
        }
    });
}
