//! The ash layer and the first renderer on the device, validation on.

mod common;

use common::Validated;
use glam::{DVec3, Vec3};
use isocast::reference::Trilinear;
use isocast::render::probe::{buffer_round_trip, sample_volume, ProbeFormat};
use isocast::{Builtin, Camera, Method, RenderSettings, Renderer, Volume, VoxelData};
use rand::{Rng, SeedableRng};

#[test]
fn buffer_round_trip_is_exact() {
    let v = Validated::new();
    let bytes: Vec<u8> = (0..100_003u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let back = buffer_round_trip(v.ctx(), &bytes).unwrap();
    assert_eq!(back, bytes);
    v.finish();
}

fn random_volume(
    data: impl Fn(&mut rand::rngs::StdRng, usize) -> VoxelData,
    dims: [u32; 3],
    seed: u64,
) -> Volume {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let n = dims.iter().product::<u32>() as usize;
    Volume::new("random", dims, [1.0; 3], data(&mut rng, n)).unwrap()
}

fn random_positions(dims: [u32; 3], count: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..count)
        .map(|_| [0, 1, 2].map(|a| rng.gen_range(0.0..(dims[a] - 1) as f32)))
        .collect()
}

/// Hardware trilinear vs an f64 trilinear, for every voxel type. The spec lets the
/// sampler quantize each weight to `subTexelPrecisionBits`: with b bits a weight is off by
/// at most 2^-(b+1), so a sample is off by at most 3·2^-(b+1) times the cell's value
/// range (one term per axis), plus float rounding of the stored texels.
#[test]
fn hardware_trilinear_matches_f64_within_the_sub_texel_bound() {
    let v = Validated::new();
    let bits = v.ctx().info().sub_texel_precision_bits;
    let weight_error = 3.0 * 0.5f64.powi(bits as i32 + 1);
    let dims = [9, 7, 5];
    let volumes = [
        random_volume(
            |r, n| VoxelData::U8((0..n).map(|_| r.gen()).collect()),
            dims,
            1,
        ),
        random_volume(
            |r, n| VoxelData::U16((0..n).map(|_| r.gen()).collect()),
            dims,
            2,
        ),
        random_volume(
            |r, n| VoxelData::I16((0..n).map(|_| r.gen()).collect()),
            dims,
            3,
        ),
        random_volume(
            |r, n| VoxelData::F32((0..n).map(|_| r.gen_range(-100.0..100.0)).collect()),
            dims,
            4,
        ),
    ];
    let positions = random_positions(dims, 4096, 5);
    for volume in &volumes {
        let samples = sample_volume(v.ctx(), volume, &positions, ProbeFormat::Chosen).unwrap();
        let exact = Trilinear::new(volume);
        let (lo, hi) = volume.value_range();
        let mut worst: f64 = 0.0;
        for (p, s) in positions.iter().zip(&samples) {
            let p = DVec3::from(p.map(f64::from));
            let truth = exact.value(p);
            let cell = p.floor();
            let corners: Vec<f64> = (0..8)
                .map(|n| {
                    exact.value(
                        cell + DVec3::new((n & 1) as f64, (n >> 1 & 1) as f64, (n >> 2 & 1) as f64),
                    )
                })
                .collect();
            let range = corners.iter().cloned().fold(f64::MIN, f64::max)
                - corners.iter().cloned().fold(f64::MAX, f64::min);
            let bound = weight_error * range + 1e-6 * (hi - lo);
            let err = (s.filtered - truth).abs();
            assert!(
                err <= bound,
                "{:?} at {p}: GPU {} vs f64 {truth}, error {err} > bound {bound}",
                volume.voxel_type(),
                s.filtered
            );
            // texelFetch must return the stored sample exactly (up to the format's rounding).
            let fetched_truth = exact.value(cell);
            assert!(
                (s.fetched - fetched_truth).abs() <= 1e-6 * (hi - lo),
                "{:?} fetch at {cell}",
                volume.voxel_type()
            );
            worst = worst.max(err / (hi - lo));
        }
        eprintln!("{:?}: worst trilinear error {worst:.3e} of the value range (bound from {bits} sub-texel bits)", volume.voxel_type());
    }
    v.finish();
}

/// Why 8-bit data is uploaded as R16_UNORM: between texels 100 and 101, R8_UNORM
/// filtering may be quantized to 8 bits (on lavapipe it is a step function); R16_UNORM
/// interpolates the same data smoothly.
#[test]
fn u8_volumes_filter_smoothly_as_r16_not_r8() {
    let v = Validated::new();
    let mut data = vec![100u8; 8];
    for (i, d) in data.iter_mut().enumerate() {
        if i & 1 == 1 {
            *d = 101;
        }
    }
    let volume = Volume::new("ramp", [2, 2, 2], [1.0; 3], VoxelData::U8(data)).unwrap();
    let positions: Vec<[f32; 3]> = (0..=64).map(|i| [i as f32 / 64.0, 0.5, 0.5]).collect();
    let error = |format| -> f64 {
        let samples = sample_volume(v.ctx(), &volume, &positions, format).unwrap();
        positions
            .iter()
            .zip(&samples)
            .map(|(p, s)| (s.filtered - (100.0 + f64::from(p[0]))).abs())
            .fold(0.0, f64::max)
    };
    let r16 = error(ProbeFormat::Chosen);
    let r8 = error(ProbeFormat::R8Unorm);
    eprintln!("max error on a 100→101 ramp: R16_UNORM {r16:.2e}, R8_UNORM {r8:.2e} (data units)");
    let bits = v.ctx().info().sub_texel_precision_bits;
    assert!(
        r16 <= 0.5f64.powi(bits as i32 + 1) + 1e-4,
        "R16 error {r16}"
    );
    assert!(r16 <= r8, "R16 ({r16}) must not be worse than R8 ({r8})");
    v.finish();
}

#[test]
fn dispatch_gpu_time_is_positive_and_within_wall_time() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    let volume = Builtin::Sphere.volume();
    renderer.set_volume(&volume).unwrap();
    let settings = RenderSettings {
        width: 200,
        height: 150,
        iso: 0.0,
        ..Default::default()
    };
    for _ in 0..3 {
        let frame = renderer
            .render(&Camera::framing(volume.extent()), &settings)
            .unwrap();
        let gpu = frame
            .gpu_time
            .expect("lavapipe and real GPUs have timestamps");
        assert!(gpu.as_nanos() > 0, "GPU time {gpu:?}");
        assert!(
            gpu <= frame.wall_time,
            "GPU time {gpu:?} exceeds submit-to-fence {:?}",
            frame.wall_time
        );
    }
    drop(renderer);
    v.finish();
}

/// Analytic ray/sphere distance, or None.
fn sphere_hit(eye: DVec3, dir: DVec3, center: DVec3, radius: f64) -> Option<f64> {
    let oc = eye - center;
    let b = oc.dot(dir);
    let c = oc.length_squared() - radius * radius;
    let disc = b * b - c;
    (disc >= 0.0).then(|| -b - disc.sqrt())
}

#[test]
fn sphere_silhouette_and_depth_match_the_analytic_sphere() {
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    let volume = Builtin::Sphere.volume();
    renderer.set_volume(&volume).unwrap();
    let (w, h) = (160u32, 120u32);
    let camera = Camera {
        eye: Vec3::new(110.0, -40.0, 70.0),
        look_at: Vec3::splat(31.5),
        up: Vec3::Z,
        fov_y_deg: 45.0,
    };
    let center = DVec3::splat(31.5);
    let radius = 24.0;
    let basis = camera.basis(w, h).unwrap();
    for method in [Method::Neubauer, Method::Parker] {
        let settings = RenderSettings {
            width: w,
            height: h,
            iso: 0.0,
            method,
            bisections: 20,
            ..Default::default()
        };
        let frame = renderer.render(&camera, &settings).unwrap();
        let analytic: Vec<Option<f64>> = (0..w * h)
            .map(|i| sphere_hit(basis.eye, basis.ray_direction(i % w, i / w), center, radius))
            .collect();
        let mut max_depth_error: f64 = 0.0;
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let gpu = frame.depth[i];
                let truth = analytic[i];
                if gpu.is_finite() != truth.is_some() {
                    // Allowed only on the silhouette: a neighbour classifies differently.
                    let border = (-1i32..=1)
                        .flat_map(|dy| (-1i32..=1).map(move |dx| (dx, dy)))
                        .any(|(dx, dy)| {
                            let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                            nx >= 0
                                && ny >= 0
                                && (nx as u32) < w
                                && (ny as u32) < h
                                && analytic[(ny as u32 * w + nx as u32) as usize].is_some()
                                    != truth.is_some()
                        });
                    assert!(
                        border,
                        "{method:?}: pixel ({x},{y}) hit={} but analytic hit={}",
                        gpu.is_finite(),
                        truth.is_some()
                    );
                    continue;
                }
                if let Some(t) = truth {
                    // Trilinear interpolation of the sampled distance field is off by at most
                    // h²/8·|f''| per axis, |f''| ≤ 1/R near the surface: 3/(8R) in value, which
                    // a ray at angle θ to the normal turns into 3/(8R)/cos θ in depth. Grazing
                    // rays (cos θ < 0.3) are left to the silhouette check.
                    let p = basis.eye + basis.ray_direction(x, y) * t;
                    let cos = (p - center).normalize().dot(-basis.ray_direction(x, y));
                    if cos > 0.3 {
                        let bound = 3.0 / (8.0 * radius) / cos + 2e-3;
                        let err = (f64::from(gpu) - t).abs();
                        assert!(
                            err <= bound,
                            "{method:?}: pixel ({x},{y}) depth error {err} > {bound}"
                        );
                        max_depth_error = max_depth_error.max(err);
                    }
                }
            }
        }
        eprintln!("{method:?}: max depth error vs the analytic sphere {max_depth_error:.4} voxels");
        assert!(frame.hit_count() > 1000);
    }
    drop(renderer);
    v.finish();
}

#[test]
fn cli_render_with_no_arguments_writes_a_png() {
    let dir = common::scratch_dir("cli-default");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_isocast"))
        .arg("render")
        .current_dir(&dir)
        .env("ISOCAST_VALIDATION", "1")
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let png = dir.join("isocast.png");
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"), "not a PNG");
    let img = image::open(&png).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (500, 500));
    let lit = img.pixels().filter(|p| p[0] > 60).count();
    assert!(lit > 1000, "only {lit} lit pixels");
    assert!(
        !String::from_utf8_lossy(&status.stderr).contains("validation"),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    // A second run must refuse to overwrite it.
    let again = std::process::Command::new(env!("CARGO_BIN_EXE_isocast"))
        .arg("render")
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    std::fs::remove_dir_all(&dir).ok();
}
