//! Bricked volumes render what the single image renders: small volumes forced into small
//! bricks, every method and normals mode, skipping on and off, cameras outside and inside,
//! rays along brick edges and faces. Bricks are filtered in software, so the bytes must
//! equal one image's with `Filter::Software`; against the sampler's filter they differ by
//! its rounding only, bounded here.

mod common;

use common::Validated;
use glam::Vec3;
use isocast::{
    Builtin, Camera, Filter, Frame, Method, Normals, RenderSettings, Renderer, Volume,
    VolumeOptions, VoxelData,
};

/// Cameras for a volume whose bricks are `brick` cells: outside, inside, and two whose
/// centre pixel's ray runs along a brick edge (x and y on brick planes), the row through it
/// in a brick face, one looking along z and one along x.
fn cameras(extent: [f32; 3], brick: f32) -> Vec<(&'static str, Camera)> {
    let mut cameras = common::outside_below_inside(extent);
    cameras.extend([
        (
            "along a brick edge (z)",
            Camera {
                eye: Vec3::new(brick, brick, extent[2] * 2.5),
                look_at: Vec3::new(brick, brick, 0.0),
                up: Vec3::Y,
                fov_y_deg: 40.0,
            },
        ),
        (
            "along a brick edge (x), from inside",
            Camera {
                eye: Vec3::new(extent[0] * 0.8, brick, brick),
                look_at: Vec3::new(0.0, brick, brick),
                up: Vec3::Z,
                fov_y_deg: 60.0,
            },
        ),
    ]);
    cameras
}

/// Largest |Δ| between two depth images (equal infinities count 0) and how many pixels
/// differ in hit/miss.
fn depth_difference(a: &Frame, b: &Frame) -> (f32, usize) {
    let mut max = 0.0f32;
    let mut disagree = 0;
    for (&x, &y) in a.depth.iter().zip(&b.depth) {
        match (x.is_finite(), y.is_finite()) {
            (true, true) => max = max.max((x - y).abs()),
            (false, false) => {}
            _ => disagree += 1,
        }
    }
    (max, disagree)
}

fn max_channel_difference(a: &Frame, b: &Frame) -> u8 {
    a.rgba
        .iter()
        .zip(&b.rgba)
        .map(|(&x, &y)| x.abs_diff(y))
        .max()
        .unwrap_or(0)
}

#[test]
fn bricked_volumes_render_the_single_image_bytes() {
    let v = Validated::new();
    let mut single = Renderer::new(v.ctx()).unwrap();
    let mut bricked = Renderer::new(v.ctx()).unwrap();
    let mut volumes: Vec<(String, Volume, f32, u32)> = Builtin::ALL
        .iter()
        .map(|b| (b.name().to_string(), b.volume(), b.default_iso(), 8))
        .collect();
    volumes.push(("noise".into(), common::noise([37, 29, 23]), 32768.0, 4));
    // 8-bit data: bricks keep its bytes and decode them as the image's widened texels.
    let noise8 = common::noise([21, 34, 19]);
    let VoxelData::U16(samples) = &noise8.data else {
        unreachable!()
    };
    let bytes = samples.iter().map(|&s| (s >> 8) as u8).collect();
    let noise8 = Volume::new("noise8", noise8.dims, [1.0; 3], VoxelData::U8(bytes)).unwrap();
    volumes.push(("noise8".into(), noise8, 128.0, 4));
    if let Some((volume, iso)) = common::real_dataset() {
        volumes.push(("nucleon".into(), volume, iso, 16));
    }
    let mut identical = 0;
    let mut worst_hw = (0.0f32, 0u8);
    for (name, volume, iso, brick) in &volumes {
        single.set_volume(volume).unwrap();
        let options = VolumeOptions {
            brick_cells: Some(*brick),
            // Both ways of filling bricks: in place (lavapipe's memory is the host's) and
            // through staging copies (a discrete GPU's).
            staged_brick_upload: name.starts_with("noise"),
            ..Default::default()
        };
        let stats = bricked.set_volume_with(volume, &options).unwrap();
        let layout = stats.bricks.expect("a bricked upload reports its layout");
        // The range the GPU's min/max level found: the samples' own.
        let (lo, hi) = volume.value_range();
        let [gpu_lo, gpu_hi] = stats.value_range;
        let slack = 1e-5 * (hi - lo).max(1.0);
        assert!(
            (gpu_lo - lo).abs() <= slack && (gpu_hi - hi).abs() <= slack,
            "{name}: range [{gpu_lo}, {gpu_hi}], samples [{lo}, {hi}]"
        );
        assert!(layout.count() > 1, "{name}: {} bricks", layout.count());
        for (view, camera) in cameras(volume.extent(), *brick as f32) {
            for method in Method::ALL {
                for normals in [Normals::Central2, Normals::Central4, Normals::Gradient] {
                    for skipping in [false, true] {
                        let settings = RenderSettings {
                            width: 63,
                            height: 47,
                            iso: *iso,
                            method,
                            normals,
                            skipping,
                            bisections: 10,
                            ..Default::default()
                        };
                        // Bricks filter in software whatever `filter` says.
                        let b = bricked.render(&camera, &settings).unwrap();
                        let software = RenderSettings {
                            filter: Filter::Software,
                            ..settings
                        };
                        let a = single.render(&camera, &software).unwrap();
                        let what =
                            format!("{name} {view} {method:?} {normals:?} skipping {skipping}");
                        common::assert_same_bytes(&a, &b, &what);
                        identical += 1;
                        if method == Method::Neubauer && normals == Normals::Central2 {
                            // The sampler's filter against the software one: rounding only.
                            let h = single.render(&camera, &settings).unwrap();
                            let (depth, disagree) = depth_difference(&h, &b);
                            let rgba = max_channel_difference(&h, &b);
                            assert!(disagree <= 2 && depth < 2e-3 && rgba <= 3, "{what}, hardware filter: |Δt| {depth}, {disagree} hit/miss, RGBA {rgba}");
                            worst_hw = (worst_hw.0.max(depth), worst_hw.1.max(rgba));
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "{identical} cases identical to one image filtered in software; the sampler's filter within |Δt| {:.2e}, RGBA {}",
        worst_hw.0, worst_hw.1
    );
    drop((single, bricked));
    v.finish();
}

/// Raw and NRRD files read while uploading (streamed): the same bytes as the volume held
/// in memory, bricked or as one image, and with the x axis mirrored by the file's world.
#[test]
fn streamed_files_render_what_memory_renders() {
    use isocast::volume::{raw::Endian, RawOptions};
    let v = Validated::new();
    let dir = common::scratch_dir("bricks-stream");
    // 16-bit big-endian raw.
    let noise16 = common::noise([37, 29, 23]);
    let VoxelData::U16(samples) = &noise16.data else {
        unreachable!()
    };
    let raw_path = dir.join("noise_37x29x23_uint16.raw");
    let bytes: Vec<u8> = samples.iter().flat_map(|s| s.to_be_bytes()).collect();
    std::fs::write(&raw_path, bytes).unwrap();
    // 8-bit NRRD whose world mirrors x (the GPU stores such a volume mirrored).
    let bytes8: Vec<u8> = samples.iter().map(|&s| (s >> 8) as u8).collect();
    let mut nrrd = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 37 29 23\nencoding: raw\nspace: right-anterior-superior\nspace directions: (-1,0,0) (0,1,0) (0,0,1)\nspace origin: (36,0,0)\n\n".to_vec();
    nrrd.extend_from_slice(&bytes8);
    let nrrd_path = dir.join("noise8.nrrd");
    std::fs::write(&nrrd_path, nrrd).unwrap();
    let streaming = RawOptions {
        endian: Endian::Big,
        stream: true,
        ..Default::default()
    };
    let in_memory = RawOptions {
        stream: false,
        ..streaming
    };
    let mut single = Renderer::new(v.ctx()).unwrap();
    let mut bricked = Renderer::new(v.ctx()).unwrap();
    let bricks = VolumeOptions {
        brick_cells: Some(4),
        ..Default::default()
    };
    for (path, iso) in [(&raw_path, 30000.0), (&nrrd_path, 120.0)] {
        let streamed = isocast::volume::load_file(path, &streaming).unwrap();
        let held = isocast::volume::load_file(path, &in_memory).unwrap();
        assert!(
            matches!(streamed.data, VoxelData::File(_)),
            "{path:?} is streamed"
        );
        assert!(!matches!(held.data, VoxelData::File(_)));
        assert_eq!(streamed.value_range(), held.value_range());
        assert_eq!(streamed.world, held.world);
        for (view, camera) in cameras(held.extent(), 4.0).into_iter().take(3) {
            for (method, normals) in [
                (Method::Parker, Normals::Gradient),
                (Method::Neubauer, Normals::Central4),
            ] {
                let settings = RenderSettings {
                    width: 41,
                    height: 37,
                    iso,
                    method,
                    normals,
                    ..Default::default()
                };
                let software = RenderSettings {
                    filter: Filter::Software,
                    ..settings
                };
                let what = format!("{path:?} {view} {method:?} {normals:?}");
                single.set_volume(&held).unwrap();
                let reference = single.render(&camera, &software).unwrap();
                let hardware = single.render(&camera, &settings).unwrap();
                single.set_volume(&streamed).unwrap();
                let one_image = single.render(&camera, &settings).unwrap();
                assert_eq!(one_image.rgba, hardware.rgba, "{what}: streamed image");
                bricked.set_volume_with(&streamed, &bricks).unwrap();
                let from_file = bricked.render(&camera, &settings).unwrap();
                bricked.set_volume_with(&held, &bricks).unwrap();
                let from_memory = bricked.render(&camera, &settings).unwrap();
                common::assert_same_bytes(
                    &from_file,
                    &reference,
                    &format!("{what}, bricked from the file"),
                );
                common::assert_same_bytes(&from_memory, &reference, &format!("{what}, bricked"));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    drop((single, bricked));
    v.finish();
}

/// Several surfaces (one transparent) and a clip plane with caps plus a crop box, camera
/// outside and inside: the composite kernel on bricks gives one image's software-filtered
/// bytes too.
#[test]
fn bricked_surfaces_and_clipping_render_the_single_image_bytes() {
    use isocast::{Clip, ClipPlane, CropBox, Surface, Surfaces};
    let v = Validated::new();
    let volume = common::noise([37, 29, 23]);
    let mut single = Renderer::new(v.ctx()).unwrap();
    let mut bricked = Renderer::new(v.ctx()).unwrap();
    single.set_volume(&volume).unwrap();
    let options = VolumeOptions {
        brick_cells: Some(4),
        ..Default::default()
    };
    bricked.set_volume_with(&volume, &options).unwrap();
    let surfaces = Surfaces::new(&[
        Surface {
            iso: 20000.0,
            color: [0.3, 0.6, 0.9],
            opacity: 0.4,
        },
        Surface::opaque(45000.0, [0.9, 0.5, 0.2]),
    ])
    .unwrap();
    let plane = ClipPlane::new([0.6, 0.0, 0.8], 20.0);
    let crop = CropBox {
        lo: [2.0, 3.0, 1.0],
        hi: [33.0, 25.0, 21.0],
    };
    let mut cases = 0;
    for clip in [Clip::none(), Clip::new(&[plane], Some(crop), true).unwrap()] {
        for (view, camera) in cameras(volume.extent(), 4.0).into_iter().take(3) {
            for method in [Method::Parker, Method::Neubauer] {
                let settings = RenderSettings {
                    width: 45,
                    height: 39,
                    method,
                    normals: Normals::Central2,
                    surfaces,
                    clip,
                    output_surface_depths: true,
                    ..Default::default()
                };
                let software = RenderSettings {
                    filter: Filter::Software,
                    ..settings
                };
                let a = single.render(&camera, &software).unwrap();
                let b = bricked.render(&camera, &settings).unwrap();
                let what = format!("{view} {method:?} clip {}", clip.is_active());
                common::assert_same_bytes(&a, &b, &what);
                assert!(a.hit_count() > 0, "{what}: nothing hit");
                cases += 1;
            }
        }
    }
    eprintln!("{cases} composite and clipped cases identical");
    drop((single, bricked));
    v.finish();
}

/// A volume longer than the device's 3D images on one axis is bricked without being
/// asked, and renders the same bytes whatever the split.
#[test]
fn volumes_over_the_image_limit_are_bricked_and_the_split_does_not_show() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    let limit = v.ctx().info().max_image_dimension_3d;
    let volume = common::noise([limit + 5, 6, 5]);
    let stats = renderer.set_volume(&volume).unwrap();
    let layout = stats
        .bricks
        .expect("an axis over the image limit is bricked");
    assert!(layout.count() > 1);
    // Facing the middle of the long axis, where the automatic split cuts it.
    let middle = volume.extent()[0] * 0.5;
    let camera = Camera {
        eye: Vec3::new(middle, -12.0, 2.0),
        look_at: Vec3::new(middle + 3.0, 2.5, 2.0),
        up: Vec3::Z,
        fov_y_deg: 50.0,
    };
    let settings = RenderSettings {
        width: 80,
        height: 24,
        iso: 32768.0,
        method: Method::Parker,
        ..Default::default()
    };
    let automatic = renderer.render(&camera, &settings).unwrap();
    assert!(automatic.hit_count() > 0);
    let options = VolumeOptions {
        brick_cells: Some(8),
        ..Default::default()
    };
    renderer.set_volume_with(&volume, &options).unwrap();
    let forced = renderer.render(&camera, &settings).unwrap();
    common::assert_same_bytes(&automatic, &forced, "automatic split against 8-cell bricks");
    drop(renderer);
    v.finish();
}
