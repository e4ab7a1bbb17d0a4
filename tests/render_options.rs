//! Render settings that change what the kernel computes, each checked against something
//! the kernel does not compute itself: gradient normals against the analytic sphere and
//! an f64 trilinear gradient, the tolerance against the f64 interpolant at each hit, the
//! secant finish against a converged root, and the counters against the image.

mod common;

use common::Validated;
use glam::{DVec3, Vec3};
use isocast::{Builtin, Camera, Frame, Method, Normals, RenderSettings, Renderer, Volume};

const W: u32 = 160;
const H: u32 = 120;

fn camera() -> Camera {
    Camera {
        eye: Vec3::new(110.0, -40.0, 70.0),
        look_at: Vec3::splat(31.5),
        up: Vec3::Z,
        fov_y_deg: 45.0,
    }
}

fn sphere_settings(method: Method, bisections: u32) -> RenderSettings {
    RenderSettings {
        width: W,
        height: H,
        iso: 0.0,
        method,
        bisections,
        ..Default::default()
    }
}

/// The cell holding index position `p` and the f64 corner values of it.
fn cell_corners(volume: &Volume, p: DVec3) -> ([u32; 3], [f64; 8]) {
    let cell = [0, 1, 2].map(|a| (p[a].floor().max(0.0) as u32).min(volume.dims[a] - 2));
    let corners = std::array::from_fn(|n| {
        volume.value(
            cell[0] + (n as u32 & 1),
            cell[1] + (n as u32 >> 1 & 1),
            cell[2] + (n as u32 >> 2 & 1),
        )
    });
    (cell, corners)
}

/// The trilinear interpolant at index position `p`, in f64.
fn trilinear(volume: &Volume, p: DVec3) -> f64 {
    let (cell, c) = cell_corners(volume, p);
    let u = DVec3::from_array([0, 1, 2].map(|a| p[a] - f64::from(cell[a])));
    (0..8)
        .map(|n| {
            let w = |a: usize| if n >> a & 1 == 1 { u[a] } else { 1.0 - u[a] };
            c[n] * w(0) * w(1) * w(2)
        })
        .sum()
}

/// The gradient of the trilinear interpolant at `p` (index units), in f64.
fn trilinear_gradient(volume: &Volume, p: DVec3) -> DVec3 {
    let (cell, c) = cell_corners(volume, p);
    let u = [0, 1, 2].map(|a| p[a] - f64::from(cell[a]));
    let mut g = DVec3::ZERO;
    for (n, &value) in c.iter().enumerate() {
        let w = |a: usize| if n >> a & 1 == 1 { u[a] } else { 1.0 - u[a] };
        let dw = |a: usize| if n >> a & 1 == 1 { 1.0 } else { -1.0 };
        g += value
            * DVec3::new(
                dw(0) * w(1) * w(2),
                w(0) * dw(1) * w(2),
                w(0) * w(1) * dw(2),
            );
    }
    g
}

/// The world hit point of each hit pixel (spacing 1, so also its index position).
fn hit_points(frame: &Frame, camera: &Camera) -> Vec<(usize, DVec3)> {
    let basis = camera.basis(frame.width, frame.height).unwrap();
    (0..frame.depth.len())
        .filter(|&i| frame.depth[i].is_finite())
        .map(|i| {
            let (x, y) = (i as u32 % frame.width, i as u32 / frame.width);
            let t = f64::from(frame.depth[i]);
            (i, basis.eye + basis.ray_direction(x, y) * t)
        })
        .collect()
}

fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    a.normalize()
        .dot(b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// `--normals gradient`: the unit gradient of the cell's trilinear interpolant at the
/// hit. It equals an f64 evaluation of that gradient (to f32 round-off, away from cell
/// faces, where the gradient jumps), it stays near the analytic sphere's normal, and it
/// is not what the central differences give.
#[test]
fn gradient_normals_are_the_trilinear_gradient_and_near_the_sphere_normal() {
    let v = Validated::new();
    let volume = Builtin::Sphere.volume();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let camera = camera();
    let render = |renderer: &mut Renderer, normals| {
        renderer
            .render(
                &camera,
                &RenderSettings {
                    normals,
                    output_normals: true,
                    ..sphere_settings(Method::Parker, 20)
                },
            )
            .unwrap()
    };
    let frame = render(&mut renderer, Normals::Gradient);
    let central = render(&mut renderer, Normals::Central2);
    assert_eq!(frame.depth, central.depth, "normals changed the hits");
    let normals = frame.normals.as_ref().unwrap();
    let central_normals = central.normals.as_ref().unwrap();
    let (mut sum, mut max, mut max_trilinear, mut max_central) = (0.0, 0.0f64, 0.0f64, 0.0f64);
    let mut interior = 0;
    let points = hit_points(&frame, &camera);
    assert!(points.len() > 2000, "{} hits", points.len());
    for &(i, p) in &points {
        let n = DVec3::from(normals[i].map(f64::from));
        assert!(
            (n.length() - 1.0).abs() < 1e-5,
            "pixel {i}: |n| = {}",
            n.length()
        );
        let analytic = angle_deg(n, Builtin::Sphere.field_gradient(p));
        sum += analytic;
        max = max.max(analytic);
        let off_face = [0, 1, 2].iter().all(|&a| {
            let f = p[a] - p[a].floor();
            f > 1e-3 && f < 1.0 - 1e-3
        });
        if off_face {
            interior += 1;
            max_trilinear = max_trilinear.max(angle_deg(n, trilinear_gradient(&volume, p)));
        }
        let c = DVec3::from(central_normals[i].map(f64::from));
        max_central = max_central.max(angle_deg(n, c));
    }
    let mean = sum / points.len() as f64;
    eprintln!(
        "gradient normals: vs sphere mean {mean:.4}° max {max:.4}°; vs f64 trilinear gradient max {max_trilinear:.2e}° over {interior} pixels; vs central2 max {max_central:.4}°"
    );
    assert!(interior > points.len() / 2);
    assert!(
        max_trilinear < 1e-3,
        "{max_trilinear}° from the trilinear gradient"
    );
    assert!(
        mean < 0.9 && max < 2.0,
        "mean {mean}°, max {max}° from the sphere"
    );
    assert!(max_central > 0.05, "gradient normals equal central2's");
    drop(renderer);
    v.finish();
}

/// A tolerance stops refining once |f − iso| is at most it: every hit then holds
/// |f − iso| ≤ tolerance on the f64 interpolant (plus the f32 and sampling error of the
/// method's own evaluations), refinement takes far fewer samples, and hits stay hits.
#[test]
fn a_tolerance_stops_refinement_within_it() {
    let v = Validated::new();
    let volume = Builtin::Sphere.volume();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let camera = camera();
    let tolerance = 0.05;
    // Slack: f32 evaluation for Parker and the software trilinear; lavapipe's 8-bit
    // filtering weights for Neubauer's hardware samples.
    for (method, slack) in [
        (Method::Parker, 1e-4),
        (Method::NeubauerSoft, 1e-4),
        (Method::Neubauer, 1e-2),
    ] {
        let base = RenderSettings {
            counters: true,
            ..sphere_settings(method, 30)
        };
        let exact = renderer.render(&camera, &base).unwrap();
        let early = renderer
            .render(&camera, &RenderSettings { tolerance, ..base })
            .unwrap();
        for (i, (a, b)) in exact.depth.iter().zip(&early.depth).enumerate() {
            assert_eq!(
                a.is_finite(),
                b.is_finite(),
                "{method:?}: pixel {i} hit/miss"
            );
        }
        let mut worst = 0.0f64;
        for (i, p) in hit_points(&early, &camera) {
            let f = trilinear(&volume, p).abs();
            worst = worst.max(f);
            assert!(
                f <= f64::from(tolerance) + slack,
                "{method:?}: pixel {i} |f - iso| = {f} over the tolerance {tolerance}"
            );
        }
        let (s0, s1) = (
            exact.counters.unwrap().samples,
            early.counters.unwrap().samples,
        );
        let differ = exact
            .depth
            .iter()
            .zip(&early.depth)
            .filter(|(a, b)| a != b)
            .count();
        eprintln!("{method:?}: worst |f| {worst:.3e}; samples {s0} without a tolerance, {s1} with; {differ} depths changed");
        assert!(
            s1 * 2 < s0,
            "{method:?}: {s1} samples with a tolerance, {s0} without"
        );
        assert!(
            differ > early.hit_count() / 4,
            "{method:?}: only {differ} depths changed"
        );
    }
    drop(renderer);
    v.finish();
}

/// Parker's secant finish: after a few bisections, one secant step between the ends of
/// the bracket lands much closer to the cubic's root than the midpoint does (the root
/// taken from 60 bisections). Other methods ignore it.
#[test]
fn the_secant_finish_lands_closer_to_the_root_than_the_midpoint() {
    let v = Validated::new();
    let volume = Builtin::Sphere.volume();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let camera = camera();
    let root = renderer
        .render(&camera, &sphere_settings(Method::Parker, 60))
        .unwrap();
    let errors = |frame: &Frame| {
        let mut e: Vec<f64> = frame
            .depth
            .iter()
            .zip(&root.depth)
            .filter(|(a, _)| a.is_finite())
            .map(|(a, b)| (f64::from(*a) - f64::from(*b)).abs())
            .collect();
        e.sort_by(f64::total_cmp);
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        (mean, e[e.len() - 1])
    };
    for bisections in [2, 4] {
        let midpoint = renderer
            .render(&camera, &sphere_settings(Method::Parker, bisections))
            .unwrap();
        let secant = renderer
            .render(
                &camera,
                &RenderSettings {
                    secant_finish: true,
                    ..sphere_settings(Method::Parker, bisections)
                },
            )
            .unwrap();
        for (i, ((a, b), c)) in midpoint
            .depth
            .iter()
            .zip(&secant.depth)
            .zip(&root.depth)
            .enumerate()
        {
            assert!(
                a.is_finite() == c.is_finite() && b.is_finite() == c.is_finite(),
                "N={bisections}: pixel {i} hit/miss"
            );
        }
        let (mid_mean, mid_max) = errors(&midpoint);
        let (sec_mean, sec_max) = errors(&secant);
        eprintln!("N={bisections}: midpoint mean {mid_mean:.2e} max {mid_max:.2e}; secant mean {sec_mean:.2e} max {sec_max:.2e}");
        assert!(
            sec_mean * 10.0 < mid_mean,
            "N={bisections}: secant mean {sec_mean} vs midpoint {mid_mean}"
        );
        assert!(
            sec_max < mid_max,
            "N={bisections}: secant max {sec_max} vs midpoint {mid_max}"
        );
    }
    let neubauer = sphere_settings(Method::Neubauer, 4);
    let plain = renderer.render(&camera, &neubauer).unwrap();
    let with = renderer
        .render(
            &camera,
            &RenderSettings {
                secant_finish: true,
                ..neubauer
            },
        )
        .unwrap();
    assert_eq!(
        plain.depth, with.depth,
        "the secant finish changed Neubauer"
    );
    drop(renderer);
    v.finish();
}

/// Counters mode: the totals agree with the image. Hits are the frame's hit pixels; rays
/// are the pixels dispatched (without skipping, the volume box's pixel rectangle; with
/// it, at most that); each hit took a tested cell and N cubic evaluations; only
/// skipping leaps. The image is the one rendered without counters.
#[test]
fn counters_agree_with_the_image() {
    let v = Validated::new();
    let volume = Builtin::Sphere.volume();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let camera = camera();
    let bisections = 5;
    let extent = DVec3::from(volume.extent().map(f64::from));
    let rect = camera
        .basis(W, H)
        .unwrap()
        .box_rectangle(DVec3::ZERO, extent);
    let rect_pixels = u64::from((rect[2] - rect[0]) * (rect[3] - rect[1]));
    assert!(rect_pixels < u64::from(W * H), "the box fills the image");
    for skipping in [false, true] {
        let settings = RenderSettings {
            skipping,
            ..sphere_settings(Method::Parker, bisections)
        };
        let plain = renderer.render(&camera, &settings).unwrap();
        assert!(plain.counters.is_none(), "counters without counters mode");
        let counted = renderer
            .render(
                &camera,
                &RenderSettings {
                    counters: true,
                    ..settings
                },
            )
            .unwrap();
        assert_eq!(plain.rgba, counted.rgba, "counters changed the image");
        assert_eq!(plain.depth, counted.depth, "counters changed the depth");
        let c = counted.counters.expect("counters mode returns counters");
        eprintln!(
            "skipping {skipping}: {c:?}, {} hit pixels, box rectangle {rect_pixels} pixels",
            counted.hit_count()
        );
        assert_eq!(
            c.hits,
            counted.hit_count() as u64,
            "skipping {skipping}: hits"
        );
        if skipping {
            assert!(c.rays <= rect_pixels, "skipping: {} rays", c.rays);
            assert!(c.leaps > 0, "skipping leapt nowhere");
        } else {
            assert_eq!(c.rays, rect_pixels, "rays dispatched");
            assert_eq!(c.leaps, 0, "leaps without skipping");
        }
        assert!(c.rays >= c.hits && c.rays <= u64::from(W * H));
        assert!(
            c.cells_visited >= c.cells_tested && c.cells_tested >= c.hits,
            "{c:?}"
        );
        assert!(c.samples >= c.hits * u64::from(bisections), "{c:?}");
    }
    drop(renderer);
    v.finish();
}
