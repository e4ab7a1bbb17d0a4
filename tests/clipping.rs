//! Clip planes, crop box and caps against the float64 reference (src/render/clip.rs):
//! rays are cut analytically, caps lie exactly on their face with its normal, skipping
//! stays exact, and the composite kernel carries objects a ray starts inside uncapped.

mod common;

use common::{f32_volume, Validated};
use glam::{DVec3, Vec3};
use isocast::reference::{self, accuracy, HitKind};
use isocast::{
    Camera, Clip, ClipPlane, CropBox, Frame, Method, Normals, RenderSettings, Renderer, Surface,
    Surfaces, Volume,
};
use rand::{Rng, SeedableRng};

const SIZE: u32 = 64;

const CENTRE: f64 = 19.5;
const RADIUS: f64 = 12.0;

/// Minus the distance to the centre: iso −r is the sphere of radius r.
fn sphere() -> Volume {
    let c = DVec3::splat(CENTRE);
    f32_volume("sphere", [40; 3], |p| -(p - c).length())
}

fn white_noise() -> Volume {
    let mut rng = rand::rngs::StdRng::seed_from_u64(15);
    f32_volume("white-noise", [16; 3], |_| rng.gen_range(0.0..1.0))
}

/// An oblique plane 3 voxels past the sphere's centre (keeps n·x <= n·c + 3).
fn oblique_plane() -> ClipPlane {
    let n = DVec3::new(1.0, 0.6, -0.3).normalize();
    let d = n.dot(DVec3::splat(CENTRE)) + 3.0;
    ClipPlane::new(n.as_vec3().to_array(), d as f32)
}

fn settings(iso: f32, method: Method, skipping: bool, clip: Clip) -> RenderSettings {
    RenderSettings {
        width: SIZE,
        height: SIZE,
        iso,
        method,
        bisections: 20,
        normals: Normals::Gradient,
        skipping,
        output_normals: true,
        clip,
        ..Default::default()
    }
}

fn depth_bits(f: &Frame) -> Vec<u32> {
    f.depth.iter().map(|d| d.to_bits()).collect()
}

/// Skipping on and off give identical bytes for every method.
fn skipping_is_exact(renderer: &mut Renderer, camera: &Camera, s: &RenderSettings, what: &str) {
    for method in [Method::Midpoint, Method::Neubauer, Method::Parker] {
        let on = renderer
            .render(
                camera,
                &RenderSettings {
                    method,
                    skipping: true,
                    ..*s
                },
            )
            .unwrap();
        let off = renderer
            .render(
                camera,
                &RenderSettings {
                    method,
                    skipping: false,
                    ..*s
                },
            )
            .unwrap();
        assert_eq!(
            on.rgba, off.rgba,
            "{what} {method:?}: skipping changed colours"
        );
        assert_eq!(
            depth_bits(&on),
            depth_bits(&off),
            "{what} {method:?}: skipping changed depths"
        );
    }
}

fn cameras() -> Vec<(&'static str, Camera)> {
    let extent = [39.0f32; 3];
    vec![
        // From the cut-away side, facing the cap.
        ("facing the cut", Camera::orbit(extent, 20.0, 15.0, 40.0)),
        ("from behind", Camera::orbit(extent, 200.0, -30.0, 40.0)),
        // Inside the volume, in the cut-away part, looking at the cut.
        (
            "inside, cut away",
            Camera {
                eye: Vec3::new(36.0, 30.0, 16.0),
                look_at: Vec3::splat(19.5),
                up: Vec3::Z,
                fov_y_deg: 70.0,
            },
        ),
        // Inside the kept region and inside the sphere: a cap at the eye.
        (
            "inside the object",
            Camera {
                eye: Vec3::new(15.0, 18.0, 21.0),
                look_at: Vec3::new(30.0, 25.0, 20.0),
                up: Vec3::Z,
                fov_y_deg: 60.0,
            },
        ),
    ]
}

#[test]
fn a_plane_through_the_sphere_caps_it_exactly() {
    let validated = Validated::new();
    let mut renderer = Renderer::new(validated.ctx()).unwrap();
    let volume = sphere();
    renderer.set_volume(&volume).unwrap();
    let plane = oblique_plane();
    let n = DVec3::from(plane.normal.map(f64::from));
    let iso = -RADIUS as f32;
    let mut caps_seen = 0;
    for caps in [true, false] {
        let clip = Clip::new(&[plane], None, caps).unwrap();
        for (name, camera) in cameras() {
            let what = format!("{name}, caps {caps}");
            let s = settings(iso, Method::Parker, true, clip);
            skipping_is_exact(&mut renderer, &camera, &s, &what);
            let frame = renderer.render(&camera, &s).unwrap();
            let exact =
                reference::render_clipped(&volume, &camera, SIZE, SIZE, f64::from(iso), &clip)
                    .unwrap();
            let stats = accuracy::depth_stats(&frame, &exact, 1.0);
            eprintln!(
                "{what}: {} hits, max depth error {:.2e} voxel, {} hit/miss disagree, {} caps",
                stats.hits_compared,
                stats.max,
                stats.hit_miss_disagree,
                exact.count(HitKind::Cap)
            );
            assert!(stats.hits_compared > 100, "{what}: nothing to compare");
            assert_eq!(stats.hit_miss_disagree, 0, "{what}");
            assert!(stats.max <= 1e-4, "{what}: depth off by {:.2e}", stats.max);
            let normals = frame.normals.as_ref().unwrap();
            let rays = reference::CameraRays::new(&camera, SIZE, SIZE).unwrap();
            for (i, normal) in normals.iter().enumerate() {
                let dir = rays.direction(i as u32 % SIZE, i as u32 / SIZE);
                let p = rays.eye + dir * exact.depth[i];
                let on_plane = (n.dot(p) - f64::from(plane.offset)).abs() < 1e-6;
                match exact.kind[i] {
                    HitKind::Cap if on_plane => {
                        caps_seen += 1;
                        assert!(caps, "{what}: a cap with caps off");
                        // On the plane, inside the sphere, the plane's normal (the
                        // gradient direction points into the object: −n).
                        assert!((p - DVec3::splat(CENTRE)).length() <= RADIUS + 1e-6);
                        let t = (f64::from(plane.offset) - n.dot(rays.eye)) / n.dot(dir);
                        assert!(
                            (f64::from(frame.depth[i]) - t).abs() <= 1e-4,
                            "{what}: pixel {i}"
                        );
                        let g = DVec3::from(normal.map(f64::from));
                        assert!(
                            (g + n).length() < 1e-5,
                            "{what}: cap normal {g} at pixel {i}"
                        );
                    }
                    HitKind::Surface => {
                        // Every surface hit is on the kept side.
                        assert!(
                            n.dot(p) <= f64::from(plane.offset) + 1e-6,
                            "{what}: pixel {i}"
                        );
                    }
                    _ => {}
                }
            }
        }
    }
    assert!(caps_seen > 500, "the views show {caps_seen} cap pixels");
    drop(renderer);
    validated.finish();
}

#[test]
fn a_crop_box_on_white_noise_matches_the_reference() {
    let validated = Validated::new();
    let mut renderer = Renderer::new(validated.ctx()).unwrap();
    let volume = white_noise();
    renderer.set_volume(&volume).unwrap();
    let crop = CropBox {
        lo: [2.5, 3.0, 1.75],
        hi: [12.25, 11.0, 13.5],
    };
    let extent = [15.0f32; 3];
    let views = [
        Camera::orbit(extent, -60.0, 25.0, 40.0),
        Camera::orbit(extent, 130.0, -40.0, 40.0),
        Camera {
            eye: Vec3::new(7.0, 6.0, 8.0),
            look_at: Vec3::new(14.0, 12.0, 9.0),
            up: Vec3::Z,
            fov_y_deg: 70.0,
        },
    ];
    for caps in [true, false] {
        let clip = Clip::new(&[], Some(crop), caps).unwrap();
        for camera in &views {
            let what = format!("crop from {:?}, caps {caps}", camera.eye);
            let s = settings(0.6, Method::Parker, true, clip);
            skipping_is_exact(&mut renderer, camera, &s, &what);
            let frame = renderer.render(camera, &s).unwrap();
            let exact = reference::render_clipped(&volume, camera, SIZE, SIZE, 0.6, &clip).unwrap();
            let stats = accuracy::depth_stats(&frame, &exact, 1.0);
            eprintln!(
                "{what}: {} hits, max depth error {:.2e}, {} disagree",
                stats.hits_compared, stats.max, stats.hit_miss_disagree
            );
            assert!(stats.hits_compared > 100, "{what}");
            assert_eq!(stats.hit_miss_disagree, 0, "{what}");
            assert!(stats.max <= 1e-4, "{what}: depth off by {:.2e}", stats.max);
            // Every hit lies in the box.
            let rays = reference::CameraRays::new(camera, SIZE, SIZE).unwrap();
            for (i, &t) in exact
                .depth
                .iter()
                .enumerate()
                .filter(|(_, t)| t.is_finite())
            {
                let p = rays.eye + rays.direction(i as u32 % SIZE, i as u32 / SIZE) * t;
                assert!((0..3).all(|a| p[a] >= f64::from(crop.lo[a]) - 1e-6
                    && p[a] <= f64::from(crop.hi[a]) + 1e-6));
            }
        }
    }
    drop(renderer);
    validated.finish();
}

/// Two surfaces, the outer transparent, cut by a plane: with caps each object's cut face
/// is composited; without, the inner surfaces are seen from inside.
#[test]
fn several_surfaces_are_cut_and_capped_in_ray_order() {
    let validated = Validated::new();
    let mut renderer = Renderer::new(validated.ctx()).unwrap();
    let volume = sphere();
    renderer.set_volume(&volume).unwrap();
    let surfaces = [
        Surface {
            iso: -15.0,
            color: [0.3, 0.6, 0.9],
            opacity: 0.4,
        },
        Surface {
            iso: -8.0,
            color: [0.9, 0.5, 0.3],
            opacity: 1.0,
        },
    ];
    for caps in [true, false] {
        let clip = Clip::new(&[oblique_plane()], None, caps).unwrap();
        for (name, camera) in cameras() {
            let what = format!("{name}, caps {caps}");
            let s = RenderSettings {
                surfaces: Surfaces::new(&surfaces).unwrap(),
                output_surface_depths: true,
                ..settings(0.0, Method::Parker, true, clip)
            };
            skipping_is_exact(&mut renderer, &camera, &s, &what);
            let frame = renderer.render(&camera, &s).unwrap();
            let exact = reference::render_composite(&volume, &camera, &s).unwrap();
            let a =
                accuracy::composite_accuracy(&frame, &exact, &surfaces, 1.0, Method::Parker, 20);
            let depth = a
                .surfaces
                .iter()
                .map(|s| s.max_depth_error)
                .fold(0.0, f64::max);
            let disagree: usize = a
                .surfaces
                .iter()
                .map(|s| {
                    s.missed + s.extra + s.wrong_crossing + s.crossings_missed + s.crossings_extra
                })
                .sum();
            eprintln!(
                "{what}: rgba {:.2}/255, depth {depth:.2e}, {disagree} disagree",
                a.max_rgba_diff
            );
            assert!(
                a.max_rgba_diff <= 2.0,
                "{what}: colour off by {:.2}/255",
                a.max_rgba_diff
            );
            assert!(depth <= 1e-4, "{what}: depth off by {depth:.2e}");
            assert_eq!(disagree, 0, "{what}");
        }
    }
    drop(renderer);
    validated.finish();
}

/// `Renderer::pick` against the reference: the same point (within 1e-4 voxel), kind,
/// surface and face, the interpolated value there and the normal; misses agree.
#[test]
fn picks_are_the_reference_points() {
    let validated = Validated::new();
    let mut renderer = Renderer::new(validated.ctx()).unwrap();
    let volume = sphere();
    renderer.set_volume(&volume).unwrap();
    let field = reference::Trilinear::new(&volume);
    let plane = oblique_plane();
    let crop = CropBox {
        lo: [0.0, 0.0, 0.0],
        hi: [39.0, 39.0, 26.0],
    };
    let surfaces = [
        Surface {
            iso: -15.0,
            color: [0.3, 0.6, 0.9],
            opacity: 0.4,
        },
        Surface {
            iso: -8.0,
            color: [0.9, 0.5, 0.3],
            opacity: 1.0,
        },
    ];
    let (mut caps, mut hits, mut misses) = (0, 0, 0);
    let mut views = cameras();
    // Close to the uncut side: mostly surface.
    views.push((
        "close to the surface",
        Camera {
            eye: Vec3::new(-4.0, 12.0, 16.0),
            look_at: Vec3::splat(19.5),
            up: Vec3::Z,
            fov_y_deg: 50.0,
        },
    ));
    for (name, camera) in views {
        let clip = Clip::new(&[plane], Some(crop), true).unwrap();
        let single = settings(-12.0, Method::Parker, true, clip);
        let several = RenderSettings {
            surfaces: Surfaces::new(&surfaces).unwrap(),
            ..single
        };
        let exact = reference::render_clipped(&volume, &camera, SIZE, SIZE, -12.0, &clip).unwrap();
        let composite = reference::render_composite(&volume, &camera, &several).unwrap();
        let rays = reference::CameraRays::new(&camera, SIZE, SIZE).unwrap();
        let frame = renderer.render(&camera, &single).unwrap();
        for y in (1..SIZE).step_by(7) {
            for x in (3..SIZE).step_by(7) {
                let i = (y * SIZE + x) as usize;
                let what = format!("{name}: pixel {x},{y}");
                let dir = rays.direction(x, y);
                let pick = renderer.pick(&camera, &single, [x, y]).unwrap();
                let Some(pick) = pick else {
                    assert!(exact.depth[i].is_infinite(), "{what}: the reference hits");
                    misses += 1;
                    continue;
                };
                assert_eq!(
                    pick.depth.to_bits(),
                    frame.depth[i].to_bits(),
                    "{what}: not the frame's depth"
                );
                let truth = rays.eye + dir * exact.depth[i];
                let p = DVec3::from(pick.position);
                assert!((p - truth).length() <= 1e-4, "{what}: {p} vs {truth}");
                let value = field.value(truth);
                assert!(
                    (pick.value - value).abs() <= 1e-3,
                    "{what}: value {} vs {value}",
                    pick.value
                );
                let normal = -exact.gradient[i].normalize();
                let n = DVec3::from(pick.normal.map(f64::from));
                match (exact.kind[i], pick.hit) {
                    (HitKind::Surface, isocast::PickHit::Surface { surface: 0 }) => {
                        hits += 1;
                        assert!(n.dot(normal) > 0.9999, "{what}: normal {n} vs {normal}");
                    }
                    (HitKind::Cap, isocast::PickHit::Cap { surface: 0, face }) => {
                        caps += 1;
                        assert!(
                            n.dot(normal) > 0.999_999,
                            "{what}: cap normal {n} vs {normal}"
                        );
                        // Which face: the one the point lies on.
                        let on_plane = (DVec3::from(plane.normal.map(f64::from)).dot(truth)
                            - f64::from(plane.offset))
                        .abs()
                            < 1e-5;
                        let on_crop = (truth.z - 26.0).abs() < 1e-5;
                        use isocast::{CapFace, ClipFace};
                        match face {
                            CapFace::Clip(ClipFace::Plane(0)) => assert!(on_plane, "{what}"),
                            CapFace::Clip(ClipFace::Crop {
                                axis: 2,
                                high: true,
                            }) => assert!(on_crop, "{what}"),
                            CapFace::Volume => assert!(!on_plane && !on_crop, "{what}"),
                            other => panic!("{what}: {other:?}"),
                        }
                    }
                    (kind, hit) => panic!("{what}: reference {kind:?}, pick {hit:?}"),
                }
                // Several surfaces: the first crossing's surface, in the caller's list.
                let pick = renderer.pick(&camera, &several, [x, y]).unwrap().unwrap();
                let first = composite[i].crossings[0];
                let surface = match pick.hit {
                    isocast::PickHit::Surface { surface }
                    | isocast::PickHit::Cap { surface, .. } => surface,
                };
                assert_eq!(surface, first.surface, "{what}");
                let p = DVec3::from(pick.position);
                assert!(
                    (p - (rays.eye + dir * first.t)).length() <= 1e-4,
                    "{what}: composite pick"
                );
            }
        }
    }
    eprintln!("picked {hits} surface points, {caps} caps, {misses} misses");
    assert!(
        hits > 20 && caps > 20 && misses > 20,
        "{hits} hits, {caps} caps, {misses} misses"
    );
    drop(renderer);
    validated.finish();
}
