//! Every method against the float64 reference where the surface is degenerate: iso values
//! equal to sample values on the paper's datasets, terraces, a flat cell, an object
//! touching the box, touches at a sample and inside a cell. The definition (README,
//! Conventions): the object is {f ≥ iso}; a ray entering the box inside it hits there.

mod common;
mod volumes;

use std::path::PathBuf;

use common::Validated;
use isocast::reference::{self, accuracy, HitKind, ReferenceFrame};
use isocast::{Camera, Frame, Method, Normals, RenderSettings, Renderer, Volume};

const SIZE: u32 = 64;

fn settings(iso: f32, method: Method, normals: Normals, skipping: bool) -> RenderSettings {
    RenderSettings {
        width: SIZE,
        height: SIZE,
        iso,
        method,
        bisections: 20,
        normals,
        skipping,
        output_normals: true,
        ..Default::default()
    }
}

/// Renders and compares; fails on any wrong crossing, hit/miss disagreement or
/// zero-length normal, or a depth error above `max_error` voxels. Returns the max error.
fn check(
    renderer: &mut Renderer,
    volume: &Volume,
    camera: &Camera,
    exact: &ReferenceFrame,
    s: &RenderSettings,
    max_error: f64,
) -> f64 {
    let frame = renderer.render(camera, s).unwrap();
    let stats = accuracy::depth_stats(&frame, exact, 1.0);
    let zero = accuracy::zero_length_normals(&frame);
    let what = format!(
        "{} iso {} {:?}/{} {:?} skipping {}",
        volume.name, s.iso, s.method, s.bisections, s.normals, s.skipping
    );
    eprintln!(
        "{what}: {} hits, max |dt| {:.2e}, hit/miss {}, wrong {}, zero normals {zero}",
        stats.hits_compared, stats.max, stats.hit_miss_disagree, stats.wrong_crossing
    );
    assert_eq!(stats.hit_miss_disagree, 0, "{what}: hit/miss disagreements");
    assert_eq!(stats.wrong_crossing, 0, "{what}: wrong crossings");
    assert_eq!(zero, 0, "{what}: zero-length normals");
    assert!(
        stats.max <= max_error,
        "{what}: max depth error {} voxels",
        stats.max
    );
    check_caps(&frame, exact, &what);
    stats.max
}

/// The compared pixel of largest depth error, for the failure message.
fn worst_pixel(frame: &Frame, exact: &ReferenceFrame, compared: &[usize]) -> String {
    let Some(&i) = compared.iter().max_by(|&&a, &&b| {
        let e = |i: usize| (f64::from(frame.depth[i]) - exact.depth[i]).abs();
        e(a).total_cmp(&e(b))
    }) else {
        return String::new();
    };
    format!(
        "worst pixel ({}, {}): {:?} at {} (GPU {}), direction {}",
        i as u32 % frame.width,
        i as u32 / frame.width,
        exact.kind[i],
        exact.depth[i],
        frame.depth[i],
        exact.direction[i]
    )
}

/// Cap pixels carry the face's normal exactly.
fn check_caps(frame: &Frame, exact: &ReferenceFrame, what: &str) {
    let normals = frame.normals.as_ref().unwrap();
    for (i, kind) in exact.kind.iter().enumerate() {
        if *kind == HitKind::Cap && frame.depth[i].is_finite() {
            let n = glam::DVec3::from(normals[i].map(f64::from));
            assert!(
                (n - exact.gradient[i].normalize()).length() < 1e-6,
                "{what}: pixel {i} cap normal {n} vs {}",
                exact.gradient[i]
            );
        }
    }
}

#[test]
fn parker_follows_the_definition_on_degenerate_volumes() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    // Measured max |dt|: terraces 3.5e-5 (iso 40) and 1.5e-4 (iso 41, rays grazing a
    // terrace's rim), flat cell 2.6e-6, touching faces 1.1e-5.
    let cases = [
        (volumes::terraces(), 40.0, 1e-4),
        (volumes::terraces(), 41.0, 3e-4),
        (volumes::flat_cell(), 40.0, 1e-5),
        (volumes::touching_faces(), 40.0, 3e-5),
        (volumes::touching_faces(), 80.0, 3e-5),
    ];
    let mut worst: f64 = 0.0;
    for (volume, iso, max_error) in &cases {
        renderer.set_volume(volume).unwrap();
        for camera in volumes::views(volume.extent()) {
            let exact = reference::render(volume, &camera, SIZE, SIZE, f64::from(*iso)).unwrap();
            assert!(
                exact.hit_count() > 50,
                "{}: {} hits",
                volume.name,
                exact.hit_count()
            );
            for skipping in [false, true] {
                for normals in [Normals::Gradient, Normals::Central2] {
                    let s = settings(*iso, Method::Parker, normals, skipping);
                    worst = worst.max(check(
                        &mut renderer,
                        volume,
                        &camera,
                        &exact,
                        &s,
                        *max_error,
                    ));
                }
            }
        }
    }
    eprintln!("degenerate volumes: Parker/20 max |dt| {worst:.2e}");
    drop(renderer);
    v.finish();
}

/// The sampling methods see crossings only at cell exits, but caps, plateaus and values
/// equal to the iso value at an exit are theirs too: on the slab of 80 every method agrees
/// with the reference pixel for pixel, and on the flat cell the software trilinear does.
/// (Hardware samples on the flat cell's faces read up to 3e-7 below 40, from the f32
/// texture coordinates, where the field falls off at 40 per voxel: rays through the
/// cell near its edges then see 40 at neither end.)
#[test]
fn every_method_hits_caps_and_plateaus() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    let cases = [
        (volumes::touching_faces(), 80.0),
        (volumes::flat_cell(), 40.0),
    ];
    for (volume, iso) in &cases {
        renderer.set_volume(volume).unwrap();
        for camera in volumes::views(volume.extent()) {
            let exact = reference::render(volume, &camera, SIZE, SIZE, f64::from(*iso)).unwrap();
            let methods = if volume.name == "flat-cell" {
                vec![Method::NeubauerSoft]
            } else {
                vec![Method::Midpoint, Method::Neubauer, Method::NeubauerSoft]
            };
            for method in methods {
                // The midpoint is off by up to half a cell's segment (√3 / 2).
                let tolerance = if method == Method::Midpoint {
                    0.87
                } else {
                    1e-3
                };
                let s = settings(*iso, method, Normals::Central2, false);
                let frame = renderer.render(&camera, &s).unwrap();
                let stats = accuracy::depth_stats(&frame, &exact, 1.0);
                let what = format!("{} iso {iso} {method:?}", volume.name);
                eprintln!(
                    "{what}: max |dt| {:.2e}, hit/miss {}",
                    stats.max, stats.hit_miss_disagree
                );
                assert_eq!(stats.hit_miss_disagree, 0, "{what}: hit/miss disagreements");
                assert_eq!(
                    accuracy::zero_length_normals(&frame),
                    0,
                    "{what}: zero normals"
                );
                assert!(
                    stats.max <= tolerance,
                    "{what}: max depth error {}; {}",
                    stats.max,
                    worst_pixel(&frame, &exact, &stats.compared)
                );
                check_caps(&frame, &exact, &what);
            }
        }
    }
    drop(renderer);
    v.finish();
}

#[test]
fn parker_finds_touches_at_a_sample_and_inside_a_cell() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    // Only the ray through sample (3, 3, 3) touches the object, at t = 8.
    renderer.set_volume(&volumes::spike()).unwrap();
    for skipping in [false, true] {
        let s = RenderSettings {
            width: 3,
            height: 3,
            ..settings(40.0, Method::Parker, Normals::Gradient, skipping)
        };
        let frame = renderer.render(&volumes::spike_camera(), &s).unwrap();
        for (i, &t) in frame.depth.iter().enumerate() {
            if i == 4 {
                assert!(
                    (t - 8.0).abs() < 1e-5,
                    "skipping {skipping}: touch at {t}, not 8"
                );
            } else {
                assert!(t.is_infinite(), "skipping {skipping}: pixel {i} hit at {t}");
            }
        }
        assert_eq!(accuracy::zero_length_normals(&frame), 0);
    }
    // The diagonal touch: the maximum of the cubic, at the cell's centre (where the
    // gradient vanishes: the normal falls back to the entry face's).
    renderer.set_volume(&volumes::diagonal_touch()).unwrap();
    let expected = 2.5 * 3f64.sqrt();
    for normals in Normals::ALL {
        let s = RenderSettings {
            width: 1,
            height: 1,
            ..settings(3.0, Method::Parker, normals, false)
        };
        let frame = renderer.render(&volumes::diagonal_camera(), &s).unwrap();
        let t = f64::from(frame.depth[0]);
        assert!(
            (t - expected).abs() < 1e-4,
            "{normals:?}: touch at {t}, not {expected}"
        );
        assert_eq!(accuracy::zero_length_normals(&frame), 0, "{normals:?}");
    }
    drop(renderer);
    v.finish();
}

/// The paper's datasets where present (`ISOCAST_DATA_DIR`, else `../shared/datasets`).
fn dataset(file: &str) -> Option<Volume> {
    let dir = std::env::var_os("ISOCAST_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/datasets"));
    let path = dir.join(file);
    if !path.exists() {
        eprintln!("{} absent: skipped", path.display());
        return None;
    }
    Some(isocast::volume::load_file(&path, &Default::default()).unwrap())
}

#[test]
fn parker_matches_the_reference_on_the_papers_datasets_at_integer_iso() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    // Measured max |dt| over the two cameras: Bonsai 40 5.6e-4, 40.5 1.0e-3, Teapot
    // 8.7e-4, Bucky 1.9e-4, each from one grazing ray (the f32 ray's ~2e-5 voxel over
    // cos θ); the margin is for another device's rounding.
    let cases = [
        ("bonsai_256x256x256_uint8.raw", 40.0, 8e-4),
        ("bonsai_256x256x256_uint8.raw", 40.5, 1.5e-3),
        ("teapot_256x256x178_uint8.raw", 40.0, 1.2e-3),
        ("bucky_32x32x32_uint8.raw", 128.0, 3e-4),
    ];
    for (file, iso, max_error) in cases {
        let Some(volume) = dataset(file) else {
            continue;
        };
        renderer.set_volume(&volume).unwrap();
        let extent = volume.extent();
        for camera in [
            Camera::framing(extent),
            Camera::orbit(extent, 150.0, -30.0, 40.0),
        ] {
            let exact = reference::render(&volume, &camera, SIZE, SIZE, f64::from(iso)).unwrap();
            for skipping in [false, true] {
                let s = settings(iso, Method::Parker, Normals::Gradient, skipping);
                check(&mut renderer, &volume, &camera, &exact, &s, max_error);
            }
        }
    }
    drop(renderer);
    v.finish();
}

/// A block one step below the iso value is outside the object {f ≥ iso}: for float data
/// (no sampler rounding, so no slack) and for 16-bit data (a whole texel step below),
/// with skipping on and off alike, every method; at the block's own value it is inside,
/// and the two traversals give the same bytes. (Before one range test, the float block
/// one ulp pair below 1 showed with skipping off and not with skipping on.)
#[test]
fn a_block_one_step_below_the_iso_value_is_outside_with_skipping_on_and_off() {
    let block = |p: glam::DVec3| {
        (6.0..=9.0).contains(&p.x) && (7.0..=10.0).contains(&p.y) && (5.0..=8.0).contains(&p.z)
    };
    let below_one = 1.0_f32 - 1.19e-7;
    let float = common::f32_volume("float block", [20; 3], |p| {
        if block(p) {
            f64::from(below_one)
        } else {
            0.0
        }
    });
    let mut words = Vec::new();
    for k in 0..20u32 {
        for j in 0..20u32 {
            for i in 0..20u32 {
                let p = glam::DVec3::new(f64::from(i), f64::from(j), f64::from(k));
                words.push(if block(p) { 999u16 } else { 0 });
            }
        }
    }
    let sixteen = Volume::new(
        "u16 block",
        [20; 3],
        [1.0; 3],
        isocast::VoxelData::U16(words),
    )
    .unwrap();
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    for (volume, outside_iso, inside_iso) in [(&float, 1.0, below_one), (&sixteen, 1000.0, 999.0)] {
        renderer.set_volume(volume).unwrap();
        let camera = Camera::framing(volume.extent());
        for method in [Method::Midpoint, Method::Neubauer, Method::Parker] {
            for (iso, hits) in [(outside_iso, false), (inside_iso, true)] {
                let frames = [true, false].map(|skipping| {
                    let s = RenderSettings {
                        width: SIZE,
                        height: SIZE,
                        iso,
                        method,
                        skipping,
                        ..Default::default()
                    };
                    renderer.render(&camera, &s).unwrap()
                });
                let what = format!("{} iso {iso} {method:?}", volume.name);
                let count = frames[0].hit_count();
                assert_eq!(count > 0, hits, "{what}: {count} hits with skipping on");
                common::assert_same_bytes(&frames[0], &frames[1], &what);
                let exact = reference::render(volume, &camera, SIZE, SIZE, f64::from(iso)).unwrap();
                let reference_hits = exact.depth.iter().filter(|d| d.is_finite()).count();
                assert_eq!(
                    reference_hits > 0,
                    hits,
                    "{what}: the reference has {reference_hits} hits"
                );
            }
        }
    }
    drop(renderer);
    v.finish();
}
