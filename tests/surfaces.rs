//! Several surfaces in one frame, opaque and transparent, against the float64 reference:
//! every crossing of every surface in ray order, composited front to back (README,
//! Conventions, "Several surfaces").

mod common;

use common::{f32_volume, Validated};
use glam::{DVec3, Vec3};
use isocast::reference::{self, accuracy, CompositePixel};
use isocast::{
    Camera, Frame, Method, Normals, RenderSettings, Renderer, Surface, Surfaces, Volume,
};
use rand::{Rng, SeedableRng};

const SIZE: u32 = 64;

/// Minus the distance to the centre: values rise inwards, so iso −r is the sphere of
/// radius r and lower iso values are outer spheres.
fn nested_spheres() -> Volume {
    let c = DVec3::splat(19.5);
    f32_volume("nested-spheres", [40; 3], |p| -(p - c).length())
}

fn white_noise() -> Volume {
    let mut rng = rand::rngs::StdRng::seed_from_u64(14);
    f32_volume("white-noise", [16; 3], |_| rng.gen_range(0.0..1.0))
}

/// f = g(y) + g(z) − 2 g(y) g(z) with g = 0, 0, 1, 1: in the cell y, z ∈ [1, 2] it is
/// s + u − 2su, which along its diagonal is 2s(1 − s), up to ½ and back down: a ray
/// along the diagonal crosses every iso value below ½ twice inside that one cell.
fn saddle_cell() -> Volume {
    let g = |v: f64| if v >= 2.0 { 1.0 } else { 0.0 };
    f32_volume("saddle-cell", [4; 3], |p| {
        g(p.y) + g(p.z) - 2.0 * g(p.y) * g(p.z)
    })
}

fn surface(iso: f32, color: [f32; 3], opacity: f32) -> Surface {
    Surface {
        iso,
        color,
        opacity,
    }
}

fn settings(surfaces: &[Surface], method: Method, skipping: bool) -> RenderSettings {
    RenderSettings {
        width: SIZE,
        height: SIZE,
        method,
        bisections: 20,
        normals: Normals::Gradient,
        skipping,
        surfaces: Surfaces::new(surfaces).unwrap(),
        output_surface_depths: true,
        ..Default::default()
    }
}

/// The frame against the reference: the largest channel difference (1/255), the largest
/// first-crossing depth error (voxels), and the first crossings found by one only plus
/// the crossings one composite used and the other did not.
struct Agreement {
    rgba: f64,
    depth: f64,
    first_crossing_disagree: usize,
    compared: usize,
}

fn agreement(frame: &Frame, exact: &[CompositePixel], surfaces: &[Surface]) -> Agreement {
    let a = accuracy::composite_accuracy(frame, exact, surfaces, 1.0, Method::Parker, 20);
    Agreement {
        rgba: a.max_rgba_diff,
        depth: a
            .surfaces
            .iter()
            .map(|s| s.max_depth_error)
            .fold(0.0, f64::max),
        first_crossing_disagree: a
            .surfaces
            .iter()
            .map(|s| s.missed + s.extra + s.wrong_crossing + s.crossings_missed + s.crossings_extra)
            .sum(),
        compared: a.surfaces.iter().map(|s| s.compared).sum(),
    }
}

/// Renders with skipping on and off (identical bytes required) and checks the frame
/// against the reference composite: every channel within 2/255, every surface's first
/// crossing within 1e-4 voxel and found by both or neither.
fn check(renderer: &mut Renderer, volume: &Volume, camera: &Camera, surfaces: &[Surface]) {
    let what = format!("{} from {:?}", volume.name, camera.eye);
    let bits = |f: &Frame| -> Vec<u32> {
        f.depth
            .iter()
            .chain(f.surface_depths.as_ref().unwrap())
            .map(|d| d.to_bits())
            .collect()
    };
    for method in [Method::Midpoint, Method::Neubauer, Method::Parker] {
        let on = renderer
            .render(camera, &settings(surfaces, method, true))
            .unwrap();
        let off = renderer
            .render(camera, &settings(surfaces, method, false))
            .unwrap();
        assert_eq!(
            on.rgba, off.rgba,
            "{what} {method:?}: skipping changed colours"
        );
        assert_eq!(
            bits(&on),
            bits(&off),
            "{what} {method:?}: skipping changed depths"
        );
    }
    let on = renderer
        .render(camera, &settings(surfaces, Method::Parker, true))
        .unwrap();
    let exact =
        reference::render_composite(volume, camera, &settings(surfaces, Method::Parker, true))
            .unwrap();
    let a = agreement(&on, &exact, surfaces);
    eprintln!(
        "{what}: max rgba diff {:.2}/255, max depth error {:.2e} over {} first crossings, {} found by one only",
        a.rgba, a.depth, a.compared, a.first_crossing_disagree
    );
    assert!(a.compared > 0, "{what}: nothing compared");
    assert!(a.rgba <= 2.0, "{what}: colour off by {:.2}/255", a.rgba);
    assert!(a.depth <= 1e-4, "{what}: depth off by {:.2e}", a.depth);
    assert_eq!(a.first_crossing_disagree, 0, "{what}");
}

fn cameras(volume: &Volume) -> Vec<Camera> {
    let extent = volume.dims.map(|d| (d - 1) as f32);
    let centre = Vec3::from(extent) * 0.5;
    vec![
        Camera::orbit(extent, -60.0, 25.0, 40.0),
        Camera::orbit(extent, 130.0, -40.0, 40.0),
        // Inside the volume, looking across it.
        Camera {
            eye: centre * Vec3::new(0.3, 0.4, 0.5),
            look_at: centre * 1.2,
            up: Vec3::Z,
            fov_y_deg: 70.0,
        },
    ]
}

#[test]
fn nested_spheres_transparent_over_opaque() {
    let validated = Validated::new();
    let mut renderer = Renderer::new(validated.ctx()).unwrap();
    let volume = nested_spheres();
    renderer.set_volume(&volume).unwrap();
    let surfaces = [
        surface(-15.0, [0.3, 0.6, 0.9], 0.4),
        surface(-8.0, [0.9, 0.5, 0.3], 1.0),
    ];
    for camera in cameras(&volume) {
        check(&mut renderer, &volume, &camera, &surfaces);
    }
    // The eye between the two spheres: inside the outer object, a cap at the eye.
    let between = Camera {
        eye: Vec3::new(19.5, 19.5, 31.0),
        look_at: Vec3::splat(19.5),
        up: Vec3::Y,
        fov_y_deg: 60.0,
    };
    check(&mut renderer, &volume, &between, &surfaces);
    drop(renderer);
    validated.finish();
}

#[test]
fn white_noise_three_surfaces() {
    let validated = Validated::new();
    let mut renderer = Renderer::new(validated.ctx()).unwrap();
    let volume = white_noise();
    renderer.set_volume(&volume).unwrap();
    let surfaces = [
        surface(0.3, [0.2, 0.5, 0.9], 0.3),
        surface(0.5, [0.9, 0.9, 0.3], 0.3),
        surface(0.75, [0.9, 0.3, 0.2], 0.6),
    ];
    for camera in cameras(&volume) {
        check(&mut renderer, &volume, &camera, &surfaces);
    }
    drop(renderer);
    validated.finish();
}

/// Looking down the saddle cell's diagonal: the reference sees two surfaces entered and
/// left inside that one cell, and one surface crossed twice; the kernel's composite
/// (where the order of differently coloured half-transparent layers shows) agrees.
#[test]
fn crossings_inside_one_cell_come_in_ray_order() {
    let validated = Validated::new();
    let mut renderer = Renderer::new(validated.ctx()).unwrap();
    let volume = saddle_cell();
    renderer.set_volume(&volume).unwrap();
    let camera = Camera {
        eye: Vec3::new(1.5, -1.0, -1.0),
        look_at: Vec3::new(1.5, 1.5, 1.5),
        up: Vec3::X,
        fov_y_deg: 30.0,
    };
    let two = [
        surface(0.3, [1.0, 0.1, 0.1], 0.5),
        surface(0.45, [0.1, 0.1, 1.0], 0.5),
    ];
    let one = [surface(0.4, [0.2, 0.9, 0.2], 0.5)];
    for (surfaces, in_one_cell) in [(&two[..], 4), (&one[..], 2)] {
        let s = settings(surfaces, Method::Parker, true);
        let exact = reference::render_composite(&volume, &camera, &s).unwrap();
        // Pixels whose ray crosses `in_one_cell` times strictly inside the saddle cell.
        let rays = reference::CameraRays::new(&camera, SIZE, SIZE).unwrap();
        let inside_cell = (0..SIZE * SIZE)
            .filter(|&i| {
                let dir = rays.direction(i % SIZE, i / SIZE);
                let in_cell = |t: f64| {
                    let q = rays.eye + dir * t;
                    [q.y, q.z].iter().all(|&v| v > 1.0 && v < 2.0)
                };
                let pixel = &exact[i as usize];
                pixel.crossings.iter().filter(|c| in_cell(c.t)).count() >= in_one_cell
            })
            .count();
        assert!(inside_cell > 0, "the view shows no such ray");
        let frame = renderer.render(&camera, &s).unwrap();
        let a = agreement(&frame, &exact, surfaces);
        eprintln!(
            "{} surface(s): {inside_cell} pixels with {in_one_cell}+ crossings, max rgba diff {:.2}/255, depth {:.2e}",
            surfaces.len(),
            a.rgba,
            a.depth
        );
        assert!(a.rgba <= 2.0, "colour off by {:.2}/255", a.rgba);
        assert!(a.depth <= 1e-4, "depth off by {:.2e}", a.depth);
        assert_eq!(a.first_crossing_disagree, 0);
    }
    drop(renderer);
    validated.finish();
}
