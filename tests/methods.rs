//! The numerical methods against independent truths: the f64 trilinear, analytic
//! surfaces, and the float64 reference ray caster.

mod common;

use common::Validated;
use glam::{DVec3, Vec3};
use isocast::reference::{self, accuracy};
use isocast::render::probe::{evaluate_parker_cubic, CubicCase};
use isocast::{
    Builtin, Camera, Method, Normals, RangeTest, RenderSettings, Renderer, Volume, VoxelData,
};
use rand::{Rng, SeedableRng};

fn trilinear_f64(c: &[f32; 8], u: DVec3) -> f64 {
    (0..8)
        .map(|n| {
            let w = |a: usize, x: f64| if n >> a & 1 == 1 { x } else { 1.0 - x };
            f64::from(c[n]) * w(0, u.x) * w(1, u.y) * w(2, u.z)
        })
        .sum()
}

#[test]
fn parker_cubic_equals_the_trilinear_interpolant_along_the_ray() {
    let v = Validated::new();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let cases: Vec<CubicCase> = (0..4096)
        .map(|_| {
            let corners = std::array::from_fn(|_| rng.gen_range(-1.0..1.0f32));
            let entry = [rng.gen::<f32>(), rng.gen(), rng.gen()];
            let dir = [
                rng.gen_range(-1.0..1.0f32),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            ];
            CubicCase {
                corners,
                entry,
                dir,
                s: rng.gen_range(0.0..1.0),
            }
        })
        .collect();
    let values = evaluate_parker_cubic(v.ctx(), &cases).unwrap();
    let mut worst: f64 = 0.0;
    for (case, &gpu) in cases.iter().zip(&values) {
        let u = DVec3::from(case.entry.map(f64::from))
            + DVec3::from(case.dir.map(f64::from)) * f64::from(case.s);
        let truth = trilinear_f64(&case.corners, u);
        // Relative to the cell's scale (corners in [-1, 1]), since truth may be near zero.
        let scale = case
            .corners
            .iter()
            .fold(0.0f64, |m, &c| m.max(f64::from(c).abs()))
            .max(1e-3);
        let err = (f64::from(gpu) - truth).abs() / scale;
        worst = worst.max(err);
        assert!(
            err <= 1e-5,
            "cubic {gpu} vs trilinear {truth} (rel {err}) for {case:?}"
        );
    }
    eprintln!("worst relative cubic error {worst:.2e}");
    v.finish();
}

/// A 2³ cell with c000 = c111 = 0 and the other corners 1: along the main diagonal
/// f(s) = 1 − (1−s)³ − s³, which rises to 0.75, so iso 0.5 is crossed twice, at
/// s = (3 − √3)/6 and s = (3 + √3)/6, while entry and exit are both 0.
fn saddle_cell() -> Volume {
    let mut data = vec![1.0f32; 8];
    data[0] = 0.0;
    data[7] = 0.0;
    Volume::new("saddle", [2, 2, 2], [1.0; 3], VoxelData::F32(data)).unwrap()
}

#[test]
fn parker_finds_the_first_of_two_crossings_in_one_cell() {
    let v = Validated::new();
    let volume = saddle_cell();
    let eye = Vec3::splat(-2.0);
    let camera = Camera {
        eye,
        look_at: Vec3::splat(0.5),
        up: Vec3::Z,
        fov_y_deg: 10.0,
    };
    let s_first = (3.0 - 3f64.sqrt()) / 6.0;
    let expected = (s_first + 2.0) * 3f64.sqrt();
    let exact = reference::render(&volume, &camera, 1, 1, 0.5).unwrap();
    assert!(
        (exact.depth[0] - expected).abs() < 1e-9,
        "reference {} vs {expected}",
        exact.depth[0]
    );
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let base = RenderSettings {
        width: 1,
        height: 1,
        iso: 0.5,
        bisections: 30,
        ..Default::default()
    };
    let parker = renderer
        .render(
            &camera,
            &RenderSettings {
                method: Method::Parker,
                ..base
            },
        )
        .unwrap();
    assert!(
        (f64::from(parker.depth[0]) - expected).abs() < 1e-4,
        "Parker {} vs {expected}",
        parker.depth[0]
    );
    // The entry/exit test (the paper's) and the sign-change methods cannot see it.
    let entry_exit = renderer
        .render(
            &camera,
            &RenderSettings {
                method: Method::Parker,
                range_test: RangeTest::EntryExit,
                ..base
            },
        )
        .unwrap();
    assert!(
        entry_exit.depth[0].is_infinite(),
        "entry/exit range test should miss, got {}",
        entry_exit.depth[0]
    );
    let neubauer = renderer
        .render(
            &camera,
            &RenderSettings {
                method: Method::Neubauer,
                ..base
            },
        )
        .unwrap();
    assert!(
        neubauer.depth[0].is_infinite(),
        "Neubauer has no bracket here, got {}",
        neubauer.depth[0]
    );
    drop(renderer);
    v.finish();
}

#[test]
fn every_method_finds_the_plane_of_a_linear_field() {
    let v = Validated::new();
    let n = 17u32;
    // Falling towards the eye, so that the eye's side is outside the object {f ≥ iso}.
    let (a, b, c) = (-0.6f64, 0.3, -0.74);
    let f = |p: DVec3| a * p.x + b * p.y + c * p.z;
    let data: Vec<f32> = (0..n * n * n)
        .map(|i| {
            f(DVec3::new(
                (i % n) as f64,
                (i / n % n) as f64,
                (i / (n * n)) as f64,
            )) as f32
        })
        .collect();
    let volume = Volume::new("linear", [n; 3], [1.0; 3], VoxelData::F32(data)).unwrap();
    let iso = f(DVec3::splat(8.0));
    let camera = Camera {
        eye: Vec3::new(30.0, -20.0, 25.0),
        look_at: Vec3::splat(8.0),
        up: Vec3::Z,
        fov_y_deg: 30.0,
    };
    let (w, h) = (96, 96);
    let basis = camera.basis(w, h).unwrap();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    // Trilinear reproduces a linear field exactly, so along a ray the field is linear:
    // one linear-interpolation step is exact (f32 rounding only), bisection halves the
    // bracket per step, and the midpoint is off by up to half a cell segment (√3/2).
    let tolerance = |m: Method| match m {
        Method::Midpoint => 0.87,
        // Measured 7.0e-6 to 7.2e-6 (f32 rounding of positions ~50 voxels from the eye).
        Method::Neubauer | Method::NeubauerSoft => 1.5e-5,
        Method::Parker => 1.5e-5,
    };
    let normal = DVec3::new(a, b, c);
    for method in Method::ALL {
        let frame = renderer
            .render(
                &camera,
                &RenderSettings {
                    width: w,
                    height: h,
                    iso: iso as f32,
                    method,
                    bisections: 20,
                    ..Default::default()
                },
            )
            .unwrap();
        let mut worst: f64 = 0.0;
        let mut hits = 0;
        for y in 0..h {
            for x in 0..w {
                let d = basis.ray_direction(x, y);
                let t_plane = (iso - f(basis.eye)) / normal.dot(d);
                let p = basis.eye + d * t_plane;
                let inside = (0..3).all(|k| p[k] > 0.05 && p[k] < f64::from(n - 1) - 0.05);
                // A ray entering the box inside the object shows the cap instead.
                let cap = box_entry(basis.eye, d, f64::from(n - 1)).is_none_or(|e| f(e) >= iso);
                let gpu = frame.depth[(y * w + x) as usize];
                if !inside || cap {
                    continue;
                }
                assert!(gpu.is_finite(), "{method:?} missed the plane at ({x},{y})");
                hits += 1;
                worst = worst.max((f64::from(gpu) - t_plane).abs());
            }
        }
        eprintln!("{method:?}: {hits} plane pixels, max depth error {worst:.2e} voxels");
        assert!(
            worst <= tolerance(method),
            "{method:?}: error {worst} > {}",
            tolerance(method)
        );
        assert!(hits > 1000);
    }
    drop(renderer);
    v.finish();
}

/// Where a ray enters the cube [0, hi]³ (the eye, if inside).
fn box_entry(eye: DVec3, dir: DVec3, hi: f64) -> Option<DVec3> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        let (ta, tb) = (-eye[a] / dir[a], (hi - eye[a]) / dir[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    (t0 <= t1).then(|| eye + dir * t0)
}

fn check_against_reference(builtin: Builtin, camera: Camera) {
    let v = Validated::new();
    let volume = builtin.volume();
    let (w, h) = (200, 200);
    let iso = builtin.default_iso();
    let exact = reference::render(&volume, &camera, w, h, f64::from(iso)).unwrap();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let mut mean_angle = |normals| {
        let settings = RenderSettings {
            width: w,
            height: h,
            iso,
            method: Method::Parker,
            bisections: 20,
            normals,
            output_normals: true,
            ..Default::default()
        };
        let frame = renderer.render(&camera, &settings).unwrap();
        let stats = accuracy::depth_stats(&frame, &exact, 1.0);
        eprintln!(
            "{builtin:?} {normals:?}: {} hits, max |dt| {:.2e}, hit/miss {}, wrong {}",
            stats.hits_compared, stats.max, stats.hit_miss_disagree, stats.wrong_crossing
        );
        assert_eq!(stats.wrong_crossing, 0, "{builtin:?}: wrong crossings");
        assert_eq!(
            accuracy::zero_length_normals(&frame),
            0,
            "{builtin:?}: zero normals"
        );
        // The f32 rays are within ~1e-5 voxel of the reference's f64 ones, so a ray that
        // grazes the surface's tangent or the box's edge that closely may fairly meet it
        // elsewhere, or not at all: every pixel off by more than 1e-3 (or hit/miss) must be
        // such a ray, and they must be few.
        let field = isocast::reference::Trilinear::new(&volume);
        let hi = DVec3::from(volume.dims.map(|d| f64::from(d - 1)));
        let mut ill = 0;
        let mut max: f64 = 0.0;
        for (i, &gpu) in frame.depth.iter().enumerate() {
            let (g, e) = (f64::from(gpu), exact.depth[i]);
            let err = if g.is_finite() && e.is_finite() {
                (g - e).abs()
            } else if g.is_finite() != e.is_finite() {
                f64::INFINITY
            } else {
                0.0
            };
            if err <= 1e-3 {
                max = max.max(err);
                continue;
            }
            let t = if g.is_finite() { g } else { e };
            let p = camera.eye.as_dvec3() + exact.direction[i] * t;
            let near_iso = (field.value(p) - f64::from(iso)).abs() < 1e-5;
            let near_faces = (0..3)
                .filter(|&a| p[a].abs() < 1e-3 || (p[a] - hi[a]).abs() < 1e-3)
                .count();
            assert!(
                near_iso || near_faces >= 2,
                "{builtin:?}: pixel {i}: GPU {g} vs reference {e}"
            );
            ill += 1;
        }
        eprintln!("{builtin:?}: {ill} ill-conditioned pixels, max |dt| elsewhere {max:.2e}");
        // Measured: 5 of 40 000 on Marschner–Lobb, none on the sphere.
        assert!(ill <= 8, "{builtin:?}: {ill} ill-conditioned pixels");
        assert!(max <= 3e-4, "{builtin:?}: max depth error {max} voxels");
        assert!(stats.hits_compared > 2000);
        // Against the gradient of the smooth function the volume samples.
        let (mean, _) = accuracy::angle_stats(&frame, &stats.compared, |i| {
            let p = exact.direction[i] * exact.depth[i] + camera.eye.as_dvec3();
            builtin.field_gradient(p)
        });
        mean
    };
    let central2 = mean_angle(Normals::Central2);
    let central4 = mean_angle(Normals::Central4);
    eprintln!("{builtin:?}: mean normal error O(h²) {central2:.4}°, O(h⁴) {central4:.4}°");
    assert!(
        central4 < central2,
        "{builtin:?}: O(h⁴) {central4}° is not below O(h²) {central2}°"
    );
    drop(renderer);
    v.finish();
}

#[test]
fn parker_matches_the_reference_on_marschner_lobb() {
    let extent = Builtin::MarschnerLobb.volume().extent();
    check_against_reference(
        Builtin::MarschnerLobb,
        Camera::orbit(extent, -50.0, 30.0, 40.0),
    );
}

#[test]
fn parker_matches_the_reference_on_the_sphere() {
    let extent = Builtin::Sphere.volume().extent();
    check_against_reference(Builtin::Sphere, Camera::orbit(extent, 20.0, -35.0, 40.0));
}
