//! The float64 reference against truths of its own: dense sampling along rays (the
//! definition checked point by point, degenerate volumes included), analytic surfaces,
//! and the written camera conventions.

mod volumes;

use glam::{DVec3, Vec3};
use isocast::reference::{self, trace, CameraRays, HitKind, Trilinear};
use isocast::{Builtin, Camera, Volume, VoxelData};
use rand::{Rng, SeedableRng};

/// The first sample at or above `iso` of `n` evenly spaced samples of the ray's part
/// inside the box, by brute force; `None` when there is none.
fn dense_first_hit(volume: &Volume, eye: DVec3, dir: DVec3, iso: f64, n: usize) -> Option<f64> {
    let field = Trilinear::new(volume);
    let hi = DVec3::from(volume.dims.map(|d| f64::from(d - 1)));
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        if dir[a] == 0.0 {
            if eye[a] < 0.0 || eye[a] > hi[a] {
                return None;
            }
            continue;
        }
        let (ta, tb) = (-eye[a] / dir[a], (hi[a] - eye[a]) / dir[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    if t0 > t1 {
        return None;
    }
    (0..=n)
        .map(|i| t0 + (t1 - t0) * i as f64 / n as f64)
        .find(|&t| field.value((eye + dir * t).clamp(DVec3::ZERO, hi)) >= iso)
}

/// Every ray of `camera` agrees with dense sampling: the reference's hit is at or above
/// the iso value and no sample before it is; a dense hit is at most one sample step
/// behind it, or else the reference's is the first point at a finer step (a sliver or a
/// touch the samples stepped over). Returns the hits and those thin ones.
fn check_dense(volume: &Volume, camera: &Camera, iso: f64, size: u32) -> (usize, usize) {
    let rays = CameraRays::new(camera, size, size).unwrap();
    let field = Trilinear::new(volume);
    let hi = DVec3::from(volume.dims.map(|d| f64::from(d - 1)));
    let n = 4000;
    // Longer than the sample step along any ray through the box.
    let step = volume.dims.iter().map(|&d| f64::from(d)).sum::<f64>() / n as f64;
    let (mut hits, mut thin) = (0, 0);
    for y in 0..size {
        for x in 0..size {
            let dir = rays.direction(x, y);
            let exact = trace(&field, DVec3::ONE, rays.eye, dir, iso);
            let dense = dense_first_hit(volume, rays.eye, dir, iso, n);
            match (exact, dense) {
                (None, None) => {}
                (None, Some(t)) => panic!("{}: ({x},{y}) missed, dense hit at {t}", volume.name),
                (Some(h), dense) => {
                    hits += 1;
                    let f = |t: f64| field.value((rays.eye + dir * t).clamp(DVec3::ZERO, hi));
                    let what = format!("{}: ({x},{y}) {:?} at {}", volume.name, h.kind, h.t);
                    assert!(f(h.t) >= iso - 1e-9, "{what}: f = {} < {iso}", f(h.t));
                    assert!(
                        dense.is_none_or(|t| t >= h.t - 1e-9),
                        "{what}: dense hit at {dense:?}"
                    );
                    if dense.is_none_or(|t| t - h.t > step) {
                        // A sliver or a touch the samples stepped over: it is the first
                        // point at a 1000 times finer step just before it.
                        thin += 1;
                        let fine = (1..1000).map(|i| h.t - step * f64::from(i) / 1000.0);
                        assert!(
                            fine.filter(|&t| t >= 0.0).all(|t| f(t) < iso),
                            "{what}: not the first"
                        );
                    }
                    assert!(h.gradient.is_finite() && h.gradient.length() > 0.0);
                }
            }
        }
    }
    (hits, thin)
}

#[test]
fn agrees_with_dense_sampling_on_degenerate_volumes() {
    let cases = [
        (volumes::terraces(), 40.0),
        (volumes::terraces(), 41.0),
        (volumes::flat_cell(), 40.0),
        (volumes::touching_faces(), 40.0),
        (volumes::touching_faces(), 80.0),
    ];
    for (volume, iso) in &cases {
        for camera in volumes::views(volume.extent()) {
            let (hits, thin) = check_dense(volume, &camera, *iso, 32);
            eprintln!("{} iso {iso}: {hits} hits, {thin} thin", volume.name);
            assert!(hits > 10, "{}: {hits} hits", volume.name);
        }
    }
}

#[test]
fn agrees_with_dense_sampling_on_random_and_builtin_fields() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(19);
    let data: Vec<u8> = (0..12 * 12 * 12)
        .map(|_| rng.gen_range(0..4u8) * 20)
        .collect();
    let random = Volume::new("random", [12; 3], [1.0; 3], VoxelData::U8(data)).unwrap();
    for camera in volumes::views(random.extent()) {
        check_dense(&random, &camera, 40.0, 24);
    }
    let ml = Builtin::MarschnerLobb.volume();
    check_dense(&ml, &Camera::framing(ml.extent()), 0.5, 24);
}

#[test]
fn caps_plateaus_and_touches_follow_the_definition() {
    // The spike: only the ray through the sample itself hits, exactly there.
    let spike = reference::render(&volumes::spike(), &volumes::spike_camera(), 3, 3, 40.0).unwrap();
    for (i, &t) in spike.depth.iter().enumerate() {
        if i == 4 {
            assert_eq!(t, 8.0, "the touch at the sample");
        } else {
            assert!(t.is_infinite(), "pixel {i} hit at {t}");
        }
    }
    // The diagonal touch inside one cell: at its centre, where the gradient vanishes.
    let touch = reference::render(
        &volumes::diagonal_touch(),
        &volumes::diagonal_camera(),
        1,
        1,
        3.0,
    )
    .unwrap();
    let expected = (2.0 + 0.5) * 3f64.sqrt();
    assert!(
        (touch.depth[0] - expected).abs() < 1e-6,
        "{} vs {expected}",
        touch.depth[0]
    );
    assert_eq!(touch.kind[0], HitKind::Flat);
    // The flat cell, seen along +x: the first point at 40 is its face x = 2.
    let flat = volumes::flat_cell();
    let camera = Camera {
        eye: Vec3::new(-4.0, 2.5, 2.5),
        look_at: Vec3::new(2.5, 2.5, 2.5),
        up: Vec3::Z,
        fov_y_deg: 1.0,
    };
    let hit = reference::render(&flat, &camera, 1, 1, 40.0).unwrap();
    assert!(
        (hit.depth[0] - 6.0).abs() < 1e-9,
        "flat cell at {}",
        hit.depth[0]
    );
    // A ray entering the slab of 80 through a side face: a cap, the face's normal.
    let faces = volumes::touching_faces();
    let camera = Camera {
        eye: Vec3::new(30.0, 9.3, 1.2),
        look_at: Vec3::new(0.0, 9.3, 1.2),
        up: Vec3::Z,
        fov_y_deg: 1.0,
    };
    let cap = reference::render(&faces, &camera, 1, 1, 40.0).unwrap();
    assert_eq!(cap.kind[0], HitKind::Cap);
    assert_eq!(cap.depth[0], 11.0);
    assert_eq!(cap.gradient[0], DVec3::new(-1.0, 0.0, 0.0));
    // An eye inside the object: the hit is the eye.
    let inside = Camera {
        eye: Vec3::new(10.0, 10.0, 1.0),
        look_at: Vec3::new(10.0, 10.0, 10.0),
        up: Vec3::X,
        fov_y_deg: 30.0,
    };
    let frame = reference::render(&faces, &inside, 4, 4, 40.0).unwrap();
    assert!(frame.depth.iter().all(|&t| t == 0.0));
}

/// Where the ray enters the cube [0, hi]³ (the eye's position if inside).
fn entry(eye: DVec3, dir: DVec3, hi: f64) -> Option<DVec3> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        let (ta, tb) = (-eye[a] / dir[a], (hi - eye[a]) / dir[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    (t0 <= t1).then(|| eye + dir * t0)
}

#[test]
fn finds_the_plane_of_a_linear_field_exactly() {
    // Trilinear interpolation reproduces a linear field: the surface is the plane itself.
    let n = 17u32;
    // Falling towards the eye, so that the eye's side is outside the object.
    let normal = DVec3::new(-0.6, 0.3, -0.74);
    let f = |p: DVec3| normal.dot(p);
    let data: Vec<f32> = (0..n * n * n)
        .map(|i| {
            f(DVec3::new(
                (i % n) as f64,
                (i / n % n) as f64,
                (i / (n * n)) as f64,
            )) as f32
        })
        .collect();
    // f32 samples: the iso value through a sample keeps the plane exact in f64.
    let volume = Volume::new("linear", [n; 3], [1.0; 3], VoxelData::F32(data.clone())).unwrap();
    let exact = |i: usize| f64::from(data[i]);
    let iso = exact((8 + n * (8 + n * 8)) as usize);
    let camera = Camera {
        eye: Vec3::new(30.0, -20.0, 25.0),
        look_at: Vec3::splat(8.0),
        up: Vec3::Z,
        fov_y_deg: 30.0,
    };
    let frame = reference::render(&volume, &camera, 48, 48, iso).unwrap();
    let rays = CameraRays::new(&camera, 48, 48).unwrap();
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for (i, &t) in frame.depth.iter().enumerate() {
        let dir = rays.direction(i as u32 % 48, i as u32 / 48);
        let t_plane = (iso - f(rays.eye)) / normal.dot(dir);
        let p = rays.eye + dir * t_plane;
        let outside = entry(rays.eye, dir, f64::from(n - 1)).is_some_and(|e| f(e) < iso);
        if (0..3).all(|a| p[a] > 0.05 && p[a] < f64::from(n - 1) - 0.05) && outside {
            // f32 samples are off the plane by up to 2⁻²⁴ relative: a few 1e-7 in depth.
            worst = worst.max((t - t_plane).abs());
            compared += 1;
        }
    }
    eprintln!("plane: {compared} pixels, max error {worst:.2e}");
    assert!(compared > 800);
    assert!(worst < 2e-6, "plane depth error {worst}");
}

#[test]
fn finds_the_analytic_sphere() {
    let volume = Builtin::Sphere.volume();
    let camera = Camera::orbit(volume.extent(), 20.0, -35.0, 40.0);
    let (w, h) = (64, 64);
    let frame = reference::render(&volume, &camera, w, h, 0.0).unwrap();
    let rays = CameraRays::new(&camera, w, h).unwrap();
    let (center, radius) = (DVec3::splat(31.5), 24.0);
    let mut worst: f64 = 0.0;
    for (i, &t) in frame.depth.iter().enumerate() {
        let dir = rays.direction(i as u32 % w, i as u32 / w);
        let oc = rays.eye - center;
        let b = oc.dot(dir);
        let disc = b * b - (oc.length_squared() - radius * radius);
        let t_sphere = (disc > 0.0).then(|| -b - disc.sqrt());
        if let Some(ts) = t_sphere {
            let cos = ((rays.eye + dir * ts - center) / radius).dot(-dir);
            if cos > 0.3 {
                // Trilinear interpolation of the distance: 3/(8R) in value (see foundation).
                let bound = 3.0 / (8.0 * radius) / cos + 1e-6;
                assert!((t - ts).abs() <= bound, "pixel {i}: {t} vs sphere {ts}");
                worst = worst.max((t - ts).abs());
                assert_eq!(frame.kind[i], HitKind::Surface);
                let n = frame.gradient[i].normalize();
                let truth = -(rays.eye + dir * ts - center).normalize();
                assert!(n.dot(truth) > 0.999, "pixel {i}: normal {n} vs {truth}");
            }
        } else if disc < -4.0 {
            assert!(t.is_infinite(), "pixel {i} hit at {t} away from the sphere");
        }
    }
    eprintln!("sphere: max depth error {worst:.2e}");
}

#[test]
fn rays_follow_the_written_conventions() {
    let camera = Camera {
        eye: Vec3::new(1.0, 2.0, 3.0),
        look_at: Vec3::new(1.0, 12.0, 3.0),
        up: Vec3::Z,
        fov_y_deg: 60.0,
    };
    let (w, h) = (40, 20);
    let rays = CameraRays::new(&camera, w, h).unwrap();
    // Looking along +y with +z up: the image's right is +x, row 0 the top.
    let top_left = rays.direction(0, 0);
    assert!(top_left.x < 0.0 && top_left.z > 0.0, "{top_left}");
    let bottom_right = rays.direction(w - 1, h - 1);
    assert!(
        bottom_right.x > 0.0 && bottom_right.z < 0.0,
        "{bottom_right}"
    );
    // Pixel centres: the vertical angle between the top and bottom rows' centres is the
    // fov less one pixel, and the horizontal extent follows the aspect ratio.
    let half = (30f64).to_radians().tan();
    let top = rays.direction(w / 2, 0);
    let slope = top.z / top.y;
    assert!(
        (slope - half * (1.0 - 1.0 / f64::from(h))).abs() < 1e-12,
        "{slope}"
    );
    let left = rays.direction(0, h / 2);
    let slope = -left.x / left.y;
    assert!((slope - half * 2.0 * (1.0 - 1.0 / f64::from(w))).abs() < 1e-12);
    // The library's camera agrees with the written conventions.
    let basis = camera.basis(w, h).unwrap();
    for (x, y) in [(0, 0), (7, 13), (w - 1, h - 1)] {
        let d = basis.ray_direction(x, y);
        assert!((d - rays.direction(x, y)).length() < 1e-12, "({x},{y})");
    }
    // Cameras without a defined view are errors.
    let parallel = Camera {
        up: Vec3::Y,
        ..camera
    };
    assert!(CameraRays::new(&parallel, w, h).is_err());
    assert!(CameraRays::new(&camera, 0, h).is_err());
}
