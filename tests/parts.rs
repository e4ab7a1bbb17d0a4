//! Sort-last rendering in one process: a volume split into 1 to 4 parts (k-d, whole
//! bricks), each uploaded on its own (its bricks and their neighbours only) and ray cast
//! for the whole camera, composited by nearest depth, gives the bytes of the whole volume
//! rendered at once (one image filtered in software, as bricks are): every method and
//! normals mode, skipping on and off, cameras outside and inside, a capped cut; and
//! transparent surfaces composited in view order, within 1/255.

mod common;

use common::Validated;
use glam::Vec3;
use isocast::render::sort_last::{composite_in_view_order, composite_nearest};
use isocast::render::{eye_index, view_order};
use isocast::{
    Builtin, Camera, Clip, ClipPlane, Filter, Method, Normals, RenderSettings, Renderer, Surface,
    Surfaces, Volume, VolumeOptions, VolumePart,
};

/// The parts' renderers, one per part (a part's upload is its own), and a whole one.
struct Split {
    whole: Renderer,
    parts: Vec<Renderer>,
}

impl Split {
    fn new(v: &Validated) -> Self {
        Self {
            whole: Renderer::new(v.ctx()).unwrap(),
            parts: (0..4).map(|_| Renderer::new(v.ctx()).unwrap()).collect(),
        }
    }

    /// Uploads `volume` whole and as `parts`; returns the bytes each part stores.
    fn upload(&mut self, volume: &Volume, parts: &[VolumePart]) -> Vec<u64> {
        self.whole.set_volume(volume).unwrap();
        parts
            .iter()
            .zip(&mut self.parts)
            .map(|(part, renderer)| {
                let options = VolumeOptions {
                    part: Some(*part),
                    ..Default::default()
                };
                let stats = renderer.set_volume_with(volume, &options).unwrap();
                stats.image_bytes
            })
            .collect()
    }

    /// Renders the view whole and composited from `count` parts; asserts equal bytes.
    fn check(&mut self, count: usize, camera: &Camera, settings: &RenderSettings, what: &str) {
        let software = RenderSettings {
            filter: Filter::Software,
            ..*settings
        };
        let whole = self.whole.render(camera, &software).unwrap();
        assert!(
            whole.depth.iter().any(|d| d.is_finite()),
            "{what}: no ray hits; the case tests nothing"
        );
        let frames: Vec<_> = self.parts[..count]
            .iter_mut()
            .map(|r| r.render(camera, settings).unwrap())
            .collect();
        let composite = composite_nearest(&frames).unwrap();
        common::assert_same_bytes(&whole, &composite, what);
    }
}

fn cameras(volume: &Volume, parts: &[VolumePart]) -> Vec<(&'static str, Camera)> {
    let extent = volume.extent();
    let mut cameras = common::outside_below_inside(extent);
    let center = Vec3::from(extent) * 0.5;
    cameras.push((
        "inside, looking along z",
        Camera {
            eye: center * Vec3::new(1.0, 1.0, 0.3),
            look_at: center * Vec3::new(1.0, 1.0, 1.7),
            up: Vec3::Y,
            fov_y_deg: 75.0,
        },
    ));
    // In the first split's plane: the middle row of rays lies in the face two parts share.
    let first_cut = parts
        .get(1)
        .and_then(|p| (0..3).find(|&a| p.lo[a] != 0).map(|a| (a, p.lo[a])));
    if let Some((axis, cell)) = first_cut {
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut eye = center;
        eye[axis] = cell as f32 * volume.spacing[axis];
        let mut look_at = eye;
        eye[u] = extent[u] * 0.1;
        look_at[u] = extent[u] * 0.9;
        look_at[w] = extent[w] * 0.6;
        let mut up = Vec3::ZERO;
        up[axis] = 1.0;
        cameras.push((
            "in a split plane",
            Camera {
                eye,
                look_at,
                up,
                fov_y_deg: 60.0,
            },
        ));
    }
    cameras
}

#[test]
fn parts_composited_by_depth_render_the_whole_volume_bytes() {
    let v = Validated::new();
    let mut split = Split::new(&v);
    let mut volumes: Vec<(String, Volume, f32, u32)> = Builtin::ALL
        .iter()
        .map(|b| (b.name().to_string(), b.volume(), b.default_iso(), 8))
        .collect();
    volumes.push(("noise".into(), common::noise([37, 29, 23]), 32768.0, 4));
    if let Some((volume, iso)) = common::real_dataset() {
        volumes.push(("nucleon".into(), volume, iso, 8));
    }
    let mut cases = 0;
    for (name, volume, iso, brick) in &volumes {
        let mut all_bricks = None;
        for count in 1..=4 {
            let parts = VolumePart::split(volume.dims, count, *brick).unwrap();
            let stored = split.upload(volume, &parts);
            // One part stores every brick; more store fewer each.
            let all = *all_bricks.get_or_insert(stored[0]);
            assert!(
                count == 1 || stored.iter().all(|&b| b < all),
                "{name}: {count} parts store {stored:?} bytes, the whole volume {all}"
            );
            for (view, camera) in cameras(volume, &parts) {
                // Every method and normals mode for 3 parts; the others one pair each.
                let methods: &[Method] = if count == 3 {
                    &Method::ALL
                } else {
                    &[Method::Parker]
                };
                for &method in methods {
                    let normals: &[Normals] = if count == 3 {
                        &[Normals::Central2, Normals::Central4, Normals::Gradient]
                    } else {
                        &[Normals::Central4]
                    };
                    for &normals in normals {
                        for skipping in [false, true] {
                            let settings = RenderSettings {
                                width: 57,
                                height: 43,
                                iso: *iso,
                                method,
                                normals,
                                skipping,
                                bisections: 10,
                                ..Default::default()
                            };
                            let what = format!(
                                "{name} in {count} parts, {view}, {method:?} {normals:?} skipping {skipping}"
                            );
                            split.check(count, &camera, &settings, &what);
                            cases += 1;
                        }
                    }
                }
            }
        }
    }
    eprintln!("{cases} composited frames identical to the whole volume's");
    drop(split);
    v.finish();
}

/// A capped cut through the parts' shared faces, the camera outside and inside: each cap
/// pixel is drawn by the part holding its point, once.
#[test]
fn capped_cuts_across_parts_render_the_whole_volume_bytes() {
    let v = Validated::new();
    let mut split = Split::new(&v);
    let volume = Builtin::Sphere.volume();
    let extent = volume.extent();
    let center = Vec3::from(extent) * 0.5;
    // An oblique plane through the middle (where the split faces are).
    let normal = Vec3::new(1.0, 0.4, 0.2).normalize();
    let plane = ClipPlane::new(normal.into(), normal.dot(center));
    let clip = Clip::new(&[plane], None, true).unwrap();
    for count in [2, 3, 4] {
        let parts = VolumePart::split(volume.dims, count, 8).unwrap();
        split.upload(&volume, &parts);
        for (view, camera) in cameras(&volume, &parts) {
            for skipping in [false, true] {
                let settings = RenderSettings {
                    width: 61,
                    height: 45,
                    iso: Builtin::Sphere.default_iso(),
                    method: Method::Parker,
                    normals: Normals::Central2,
                    skipping,
                    clip,
                    ..Default::default()
                };
                let what = format!("sphere cut, {count} parts, {view}, skipping {skipping}");
                split.check(count, &camera, &settings, &what);
            }
        }
    }
    drop(split);
    v.finish();
}

/// Several opaque surfaces (the compositing kernel) and uncapped cuts, across parts: the
/// nearest crossing of any surface over the parts is the whole volume's; a part refuses a
/// transparent surface unless asked for premultiplied colour.
#[test]
fn several_opaque_surfaces_and_uncapped_cuts_across_parts_render_the_whole_volume_bytes() {
    let v = Validated::new();
    let mut split = Split::new(&v);
    let noise = common::noise([37, 29, 23]);
    let noise_surfaces = Surfaces::new(&[
        Surface::opaque(20000.0, [0.9, 0.3, 0.2]),
        Surface::opaque(32768.0, [0.2, 0.8, 0.3]),
        Surface::opaque(45000.0, [0.3, 0.4, 0.9]),
    ])
    .unwrap();
    let ml = Builtin::MarschnerLobb.volume();
    let ml_surfaces = Surfaces::new(&[
        Surface::opaque(0.3, [0.9, 0.3, 0.2]),
        Surface::opaque(0.6, [0.2, 0.8, 0.3]),
    ])
    .unwrap();
    let cut = |extent: [f32; 3]| {
        let center = Vec3::from(extent) * 0.5;
        let normal = Vec3::new(-0.3, 1.0, 0.5).normalize();
        Clip::new(
            &[ClipPlane::new(normal.into(), normal.dot(center))],
            None,
            false,
        )
        .unwrap()
    };
    let mut cases = 0;
    for (name, volume, surfaces, brick) in [
        ("noise", &noise, noise_surfaces, 4),
        ("marschner-lobb", &ml, ml_surfaces, 8),
    ] {
        for count in [2, 3, 4] {
            let parts = VolumePart::split(volume.dims, count, brick).unwrap();
            split.upload(volume, &parts);
            for (view, camera) in cameras(volume, &parts) {
                for method in [Method::Parker, Method::Midpoint] {
                    for clip in [Clip::default(), cut(volume.extent())] {
                        for skipping in [false, true] {
                            let settings = RenderSettings {
                                width: 53,
                                height: 41,
                                surfaces,
                                method,
                                normals: Normals::Central2,
                                skipping,
                                clip,
                                ..Default::default()
                            };
                            let what = format!("{name} in {count} parts, {view}, {method:?}, caps {} clip {}, skipping {skipping}", clip.caps, clip.faces().len());
                            split.check(count, &camera, &settings, &what);
                            cases += 1;
                        }
                    }
                }
            }
        }
    }
    eprintln!("{cases} composited frames identical to the whole volume's");
    // A transparent surface is refused with a message, not rendered wrong.
    let transparent = RenderSettings {
        surfaces: Surfaces::new(&[Surface {
            opacity: 0.5,
            ..Surface::opaque(0.3, [1.0; 3])
        }])
        .unwrap(),
        ..Default::default()
    };
    let error = split.parts[0]
        .render(&Camera::framing(ml.extent()), &transparent)
        .unwrap_err();
    assert!(
        error.to_string().contains("output_premultiplied"),
        "{error}"
    );
    drop(split);
    v.finish();
}

/// Transparent surfaces across parts: each part composites its own crossings
/// (premultiplied, no background), and the parts' colours composite front to back in the
/// split's view order. The depth (the first crossing) is the whole volume's exactly; the
/// colour within 1/255 (what the whole kernel's stop at opacity 0.995 drops, and rounding).
#[test]
fn transparent_surfaces_across_parts_composite_in_view_order_within_1_255() {
    let v = Validated::new();
    let mut split = Split::new(&v);
    let centre = glam::DVec3::splat(20.0);
    let spheres = common::f32_volume("nested spheres", [41, 41, 41], |p| {
        16.0 - (p - centre).length()
    });
    let transparent = |iso: f32, color: [f32; 3], opacity: f32| Surface {
        opacity,
        ..Surface::opaque(iso, color)
    };
    let nested = Surfaces::new(&[
        transparent(0.0, [0.3, 0.6, 0.9], 0.4),
        Surface::opaque(8.0, [0.9, 0.5, 0.2]),
    ])
    .unwrap();
    let noise = common::noise([37, 29, 23]);
    let shells = Surfaces::new(&[
        transparent(20000.0, [0.9, 0.3, 0.2], 0.3),
        transparent(32768.0, [0.2, 0.8, 0.3], 0.5),
        transparent(45000.0, [0.3, 0.4, 0.9], 0.35),
    ])
    .unwrap();
    let (mut cases, mut worst, mut off_pixels) = (0, 0u8, 0usize);
    for (name, volume, surfaces, brick) in [
        ("nested spheres", &spheres, nested, 8),
        ("noise", &noise, shells, 4),
    ] {
        for count in [2, 3, 4] {
            let parts = VolumePart::split(volume.dims, count, brick).unwrap();
            split.upload(volume, &parts);
            for (view, camera) in cameras(volume, &parts) {
                let order = view_order(
                    volume.dims,
                    count,
                    brick,
                    eye_index(volume, &camera).unwrap(),
                )
                .unwrap();
                for method in [Method::Parker, Method::Midpoint] {
                    for skipping in [false, true] {
                        let settings = RenderSettings {
                            width: 53,
                            height: 41,
                            surfaces,
                            method,
                            normals: Normals::Central2,
                            skipping,
                            filter: Filter::Software,
                            ..Default::default()
                        };
                        let what = format!(
                            "{name} in {count} parts, {view}, {method:?}, skipping {skipping}"
                        );
                        let whole = split.whole.render(&camera, &settings).unwrap();
                        let premultiplied = RenderSettings {
                            output_premultiplied: true,
                            ..settings
                        };
                        let frames: Vec<_> = split.parts[..count]
                            .iter_mut()
                            .map(|r| r.render(&camera, &premultiplied).unwrap())
                            .collect();
                        let composite =
                            composite_in_view_order(&frames, &order, settings.background).unwrap();
                        assert!(
                            whole.depth.iter().any(|d| d.is_finite()),
                            "{what}: no ray hits"
                        );
                        for (i, (a, b)) in whole.depth.iter().zip(&composite.depth).enumerate() {
                            assert_eq!(
                                a.to_bits(),
                                b.to_bits(),
                                "{what}: depth differs at pixel {i}: {a} vs {b}"
                            );
                        }
                        for (i, (a, b)) in whole.rgba.iter().zip(&composite.rgba).enumerate() {
                            let d = a.abs_diff(*b);
                            if d > 1 {
                                let px = i / 4;
                                for (k, f) in frames.iter().enumerate() {
                                    eprintln!(
                                        "part {k} {:?}..{:?}: depth {} premult {:?} rgba {:?}",
                                        parts[k].lo,
                                        parts[k].hi,
                                        f.depth[px],
                                        f.premultiplied.as_ref().unwrap()[px],
                                        &f.rgba[4 * px..4 * px + 4]
                                    );
                                }
                                eprintln!("order {order:?} whole {:?} depth {} composite {:?}; camera {camera:?}", &whole.rgba[4*px..4*px+4], whole.depth[px], &composite.rgba[4*px..4*px+4]);
                            }
                            assert!(
                                d <= 1,
                                "{what}: pixel {} channel {} differs by {d}/255",
                                i / 4,
                                i % 4
                            );
                            worst = worst.max(d);
                            off_pixels += usize::from(d > 0);
                        }
                        cases += 1;
                    }
                }
            }
        }
    }
    eprintln!("{cases} transparent composites: largest RGBA difference {worst}/255, {off_pixels} channels off by one");
    drop(split);
    v.finish();
}

/// Colour bound of central-difference normals between the whole volume as one
/// hardware-filtered image and its parts (bricks, filtered in software), per channel /255.
const CENTRAL_RGBA_BOUND: u8 = 2;
/// Depth bound of Neubauer on hardware samples against its parts' software samples, in
/// world units (voxels here).
const SAMPLED_DEPTH_BOUND: f32 = 5e-4;

/// The whole volume as renderers take it by default (one image, hardware-filtered samples)
/// against its parts (bricks, always filtered in software), under the bounds the README
/// states: depth from the cell's corners (Parker, midpoint, neubauer-soft) and the
/// interpolant's own gradient are exact, so those give the same bytes; central differences
/// sample the filtered volume, so their colour may differ by the sampler's rounding
/// (`CENTRAL_RGBA_BOUND`, depth still exact); Neubauer samples it for the crossing too, so
/// its depth may differ by `SAMPLED_DEPTH_BOUND`.
#[test]
fn parts_match_the_whole_volume_under_its_default_filter_within_the_stated_bounds() {
    let v = Validated::new();
    let mut split = Split::new(&v);
    let volumes: Vec<(String, Volume, f32, u32)> = vec![
        (
            "marschner-lobb".into(),
            Builtin::MarschnerLobb.volume(),
            Builtin::MarschnerLobb.default_iso(),
            8,
        ),
        (
            "torus".into(),
            Builtin::Torus.volume(),
            Builtin::Torus.default_iso(),
            8,
        ),
        ("noise".into(), common::noise([37, 29, 23]), 32768.0, 4),
    ];
    let mut worst_rgba = [0u8; 2];
    for (name, volume, iso, brick) in &volumes {
        let parts = VolumePart::split(volume.dims, 3, *brick).unwrap();
        split.upload(volume, &parts);
        for (view, camera) in cameras(volume, &parts) {
            for method in [Method::Neubauer, Method::Parker] {
                for normals in [Normals::Central2, Normals::Central4, Normals::Gradient] {
                    let settings = RenderSettings {
                        width: 57,
                        height: 43,
                        iso: *iso,
                        method,
                        normals,
                        bisections: 10,
                        ..Default::default()
                    };
                    let what = format!("{name}, {view}, {method:?} {normals:?}");
                    let whole = split.whole.render(&camera, &settings).unwrap();
                    let frames: Vec<_> = split.parts[..3]
                        .iter_mut()
                        .map(|r| r.render(&camera, &settings).unwrap())
                        .collect();
                    let parts = composite_nearest(&frames).unwrap();
                    let sampled = method == Method::Neubauer;
                    if !sampled && normals == Normals::Gradient {
                        common::assert_same_bytes(&whole, &parts, &what);
                        continue;
                    }
                    for (p, (a, b)) in whole.depth.iter().zip(&parts.depth).enumerate() {
                        assert_eq!(
                            a.is_finite(),
                            b.is_finite(),
                            "{what}: hit/miss at pixel {p}"
                        );
                        let bound = if sampled { SAMPLED_DEPTH_BOUND } else { 0.0 };
                        assert!(
                            !a.is_finite() || (a - b).abs() <= bound,
                            "{what}: depth {a} vs {b} at pixel {p}"
                        );
                    }
                    let rgba = whole
                        .rgba
                        .iter()
                        .zip(&parts.rgba)
                        .map(|(a, b)| a.abs_diff(*b))
                        .max()
                        .unwrap_or(0);
                    assert!(
                        rgba <= CENTRAL_RGBA_BOUND,
                        "{what}: colour differs by {rgba}/255"
                    );
                    let k = usize::from(normals == Normals::Gradient);
                    worst_rgba[k] = worst_rgba[k].max(rgba);
                }
            }
        }
    }
    eprintln!("whole image vs parts: central differences' colour within {}/255, gradient (Neubauer) within {}/255", worst_rgba[0], worst_rgba[1]);
    drop(split);
    v.finish();
}
