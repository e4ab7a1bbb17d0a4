//! Empty-space skipping changes no pixel: the depth with the min/max structure equals
//! the plain traversal's, including cameras inside the volume.

mod common;

use common::Validated;
use glam::Vec3;
use isocast::{Builtin, Camera, Method, RenderSettings, Renderer, VolumeOptions};

fn cameras(extent: [f32; 3]) -> Vec<(&'static str, Camera)> {
    let center = Vec3::from(extent) * 0.5;
    let mut cameras = common::outside_below_inside(extent);
    // Axis-aligned view: rays parallel to two grid planes at the image center.
    cameras.push((
        "axis",
        Camera {
            eye: center + Vec3::new(0.0, 0.0, extent[2] * 2.0),
            look_at: center,
            up: Vec3::Y,
            fov_y_deg: 40.0,
        },
    ));
    cameras
}

#[test]
fn skipping_on_and_off_give_the_same_depth() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    // With and without the per-cell levels (left out for volumes past
    // maxStorageBufferRange), with 8-cell macrocells (the large-volume size: the
    // distance build takes its shortcut for cells far from active macrocells), and with
    // one distance map for all ray directions instead of one per octant.
    let configs = [
        (true, None, true),
        (false, None, true),
        (true, Some(8), true),
        (true, None, false),
    ];
    for (builtin, (cell_level, macrocell, octants)) in
        Builtin::ALL.iter().flat_map(|&b| configs.map(|c| (b, c)))
    {
        let volume = builtin.volume();
        let options = VolumeOptions {
            cell_ranges: cell_level,
            macrocell_cells: macrocell,
            octant_map_budget: if octants { u64::MAX } else { 0 },
            ..Default::default()
        };
        renderer.set_volume_with(&volume, &options).unwrap();
        for (name, camera) in cameras(volume.extent()) {
            for method in [
                Method::Midpoint,
                Method::Neubauer,
                Method::NeubauerSoft,
                Method::Parker,
            ] {
                let base = RenderSettings {
                    width: 128,
                    height: 96,
                    iso: builtin.default_iso(),
                    method,
                    bisections: 8,
                    ..Default::default()
                };
                let plain = renderer
                    .render(
                        &camera,
                        &RenderSettings {
                            skipping: false,
                            ..base
                        },
                    )
                    .unwrap();
                let skip = renderer
                    .render(
                        &camera,
                        &RenderSettings {
                            skipping: true,
                            ..base
                        },
                    )
                    .unwrap();
                let what = format!(
                    "{builtin:?} (cell levels {cell_level}, macrocell {macrocell:?}, octant maps {octants}) {name} {method:?}"
                );
                let mut hits = 0;
                for (i, (&a, &b)) in plain.depth.iter().zip(&skip.depth).enumerate() {
                    assert_eq!(
                        a.is_finite(),
                        b.is_finite(),
                        "{what}: pixel {i} hit/miss changed ({a} vs {b})"
                    );
                    if a.is_finite() {
                        hits += 1;
                        let rel = (a - b).abs() / a.abs().max(1e-6);
                        assert!(rel <= 1e-5, "{what}: pixel {i} depth {a} vs {b}");
                    }
                }
                assert!(hits > 0 || name == "inside", "{what}: nothing hit");
            }
        }
    }
    drop(renderer);
    v.finish();
}

#[test]
fn an_iso_value_outside_the_data_renders_background_only() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    let volume = Builtin::Torus.volume();
    renderer.set_volume(&volume).unwrap();
    for skipping in [false, true] {
        let settings = RenderSettings {
            width: 64,
            height: 64,
            iso: 1000.0,
            skipping,
            ..Default::default()
        };
        let frame = renderer
            .render(&Camera::framing(volume.extent()), &settings)
            .unwrap();
        assert_eq!(frame.hit_count(), 0);
        let bg = settings.background.map(|c| (c * 255.0).round() as u8);
        assert!(
            frame.rgba.chunks_exact(4).all(|p| p == bg),
            "background colour expected everywhere"
        );
    }
    drop(renderer);
    v.finish();
}
