//! A new iso value in one frame: its first frame (the macrocell level only, unless the
//! per-cell distance map fits the frame's share of the build), the frames while the map
//! is built slice by slice, and the steady frame once it is complete give the same bytes
//! as each other and as the plain traversal, through iso values changed in sequence,
//! mid-build and back; and frames that leap by the brick level alone (its candidate bits,
//! no per-cell map) give the plain traversal's bytes. (tests/skipping.rs checks the
//! macrocell-only traversal alone.)

mod common;

use common::Validated;
use isocast::{
    Builtin, Camera, Frame, Method, RenderSettings, Renderer, Surface, Surfaces, Volume,
    VolumeOptions, VoxelData,
};
use rand::{Rng, SeedableRng};

/// 8-bit white noise: every cell a candidate somewhere, many in every macrocell.
fn white_noise(n: u32) -> Volume {
    let mut rng = rand::rngs::StdRng::seed_from_u64(15);
    let data = (0..n * n * n).map(|_| rng.gen::<u8>()).collect();
    Volume::new("white-noise", [n; 3], [1.0; 3], VoxelData::U8(data)).unwrap()
}

/// Depth bits and colour bytes of a frame.
fn bytes(frame: &Frame) -> (Vec<u32>, Vec<u8>) {
    (
        frame.depth.iter().map(|d| d.to_bits()).collect(),
        frame.rgba.clone(),
    )
}

fn assert_same(what: &str, a: &Frame, b: &Frame) {
    let (da, ca) = bytes(a);
    let (db, cb) = bytes(b);
    let depth = da.iter().zip(&db).position(|(x, y)| x != y);
    assert!(depth.is_none(), "{what}: depth differs at pixel {depth:?}");
    assert!(ca == cb, "{what}: colour differs");
}

#[test]
fn a_new_iso_values_first_frame_matches_its_steady_frame_and_the_plain_traversal() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    let mut volumes: Vec<(Volume, [f32; 3])> = Builtin::ALL
        .iter()
        .map(|b| {
            let iso = b.default_iso();
            let volume = b.volume();
            let (lo, hi) = volume.value_range();
            let (lo, hi) = (lo as f32, hi as f32);
            // The default and two more across the data range.
            (volume, [iso, lo + 0.3 * (hi - lo), lo + 0.7 * (hi - lo)])
        })
        .collect();
    volumes.push((white_noise(40), [60.0, 128.0, 200.0]));
    for (volume, isos) in &volumes {
        renderer.set_volume(volume).unwrap();
        let camera = Camera::orbit(volume.extent(), -60.0, 25.0, 40.0);
        for method in [Method::Midpoint, Method::Neubauer, Method::Parker] {
            let at = |iso: f32, skipping: bool| RenderSettings {
                width: 96,
                height: 72,
                iso,
                method,
                bisections: 6,
                skipping,
                ..Default::default()
            };
            let what =
                |iso: f32, frame: &str| format!("{} {method:?} iso {iso}: {frame}", volume.name);
            // The steady frame and the plain traversal at each iso value.
            let mut steady = Vec::new();
            for &iso in isos {
                let first = renderer.render(&camera, &at(iso, true)).unwrap();
                let second = renderer.render(&camera, &at(iso, true)).unwrap();
                renderer.finish_distance_builds().unwrap();
                let built = renderer.distance_build_time();
                let last = renderer.render(&camera, &at(iso, true)).unwrap();
                assert_eq!(
                    renderer.distance_build_time(),
                    built,
                    "{}",
                    what(iso, "a steady frame builds nothing more")
                );
                let plain = renderer.render(&camera, &at(iso, false)).unwrap();
                assert!(plain.hit_count() > 0, "{}", what(iso, "nothing hit"));
                assert_same(&what(iso, "first vs steady"), &first, &last);
                assert_same(&what(iso, "second vs steady"), &second, &last);
                assert_same(&what(iso, "steady vs plain"), &last, &plain);
                steady.push(last);
            }
            // Changed mid-build (one frame into each build) and back to the first.
            for (k, &iso) in [1, 0, 2, 0, 1, 2].iter().map(|&k| (k, &isos[k])) {
                for frame in ["first", "mid-build"] {
                    let f = renderer.render(&camera, &at(iso, true)).unwrap();
                    assert_same(&what(iso, frame), &f, &steady[k]);
                }
            }
        }
    }
    drop(renderer);
    v.finish();
}

#[test]
fn deferred_and_eager_builds_give_the_same_frames_while_the_view_turns() {
    let v = Validated::new();
    let mut deferred = Renderer::new(v.ctx()).unwrap();
    let mut eager = Renderer::new(v.ctx()).unwrap();
    eager.set_deferred_distance_builds(false);
    // Bucky has one map section per octant of ray directions: turning the camera needs
    // new sections mid-build.
    let builtin = Builtin::Bucky;
    let volume = builtin.volume();
    deferred.set_volume(&volume).unwrap();
    eager.set_volume(&volume).unwrap();
    let settings = RenderSettings {
        width: 96,
        height: 72,
        iso: builtin.default_iso(),
        method: Method::Neubauer,
        ..Default::default()
    };
    for (i, azimuth) in [0.0f32, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0]
        .into_iter()
        .enumerate()
    {
        // A new iso value every third view.
        let iso = settings.iso + 10.0 * (i / 3) as f32;
        let s = RenderSettings { iso, ..settings };
        let camera = Camera::orbit(volume.extent(), azimuth, 25.0 - 12.0 * i as f32, 40.0);
        let a = deferred.render(&camera, &s).unwrap();
        let b = eager.render(&camera, &s).unwrap();
        assert!(b.hit_count() > 0);
        assert_same(&format!("view {i} at iso {iso}"), &a, &b);
        assert!(eager.distance_build_time().is_some());
    }
    drop(deferred);
    drop(eager);
    v.finish();
}

/// What every frame reads until a new iso value's per-cell map is built, on its own: the
/// brick level with its candidate bits (bricks of 2 cells for small volumes, 4 for 8-cell
/// macrocells), against the plain traversal, byte for byte: built-ins, white noise, one
/// and three surfaces, cameras outside, below and inside.
#[test]
fn leaping_by_the_brick_level_alone_gives_the_plain_traversals_bytes() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    let mut volumes: Vec<(Volume, [f32; 3])> = [Builtin::Bucky, Builtin::MarschnerLobb]
        .iter()
        .map(|b| {
            let volume = b.volume();
            let (lo, hi) = volume.value_range();
            let (lo, hi) = (lo as f32, hi as f32);
            (
                volume,
                [b.default_iso(), lo + 0.3 * (hi - lo), lo + 0.7 * (hi - lo)],
            )
        })
        .collect();
    volumes.push((white_noise(40), [60.0, 128.0, 200.0]));
    for (volume, isos) in &volumes {
        for macrocell in [None, Some(8)] {
            let options = VolumeOptions {
                distance_cells: false,
                macrocell_cells: macrocell,
                ..Default::default()
            };
            renderer.set_volume_with(volume, &options).unwrap();
            for (camera_name, camera) in common::outside_below_inside(volume.extent()) {
                for method in [Method::Midpoint, Method::Neubauer, Method::Parker] {
                    let base = RenderSettings {
                        width: 96,
                        height: 72,
                        method,
                        bisections: 6,
                        ..Default::default()
                    };
                    let mut frames: Vec<(String, RenderSettings)> = isos
                        .iter()
                        .map(|&iso| (format!("iso {iso}"), RenderSettings { iso, ..base }))
                        .collect();
                    // Three opaque surfaces at once (the composite kernel's traversal).
                    let colors = [[0.9, 0.3, 0.2], [0.2, 0.8, 0.3], [0.3, 0.4, 0.9]];
                    let three: Vec<Surface> = isos
                        .iter()
                        .zip(colors)
                        .map(|(&iso, color)| Surface {
                            iso,
                            color,
                            opacity: 1.0,
                        })
                        .collect();
                    frames.push((
                        "three surfaces".into(),
                        RenderSettings {
                            surfaces: Surfaces::new(&three).unwrap(),
                            ..base
                        },
                    ));
                    for (name, settings) in frames {
                        let what = format!(
                            "{} macrocell {macrocell:?} {camera_name} {method:?} {name}",
                            volume.name
                        );
                        let skipping = renderer.render(&camera, &settings).unwrap();
                        let plain = renderer
                            .render(
                                &camera,
                                &RenderSettings {
                                    skipping: false,
                                    ..settings
                                },
                            )
                            .unwrap();
                        assert!(
                            plain.hit_count() > 0 || camera_name == "inside",
                            "{what}: nothing hit"
                        );
                        assert_same(&what, &skipping, &plain);
                    }
                }
            }
        }
    }
    drop(renderer);
    v.finish();
}
