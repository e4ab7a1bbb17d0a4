//! One volume with one oblique, mirrored index-to-world affine, written as NRRD (space
//! directions), NIfTI-1 (sform, RAS), MetaImage (TransformMatrix; .mhd raw and zlib, .mha),
//! a DICOM series (ImageOrientationPatient / ImagePositionPatient, slices stored against
//! the normal, so the reader re-sorts them) and an Enhanced CT multi-frame file (frames
//! scrambled), loads to the same samples at the same world positions, and renders to the
//! same depth image and normals for one world camera: the float64 reference's, which
//! applies the affine's full inverse itself.

mod common;
mod writers;

use common::{scratch_dir, Validated};
use glam::{DMat3, DVec3, Vec3};
use isocast::reference;
use isocast::reference::HitKind;
use isocast::volume::{load_file, RawOptions, Space};
use isocast::{Camera, Method, Normals, RenderSettings, Renderer, Volume};
use writers::{lps_to_ras, Grid};

const DIMS: [u32; 3] = [22, 18, 14];

/// Two blobs of different sizes (so a mirror or a swapped axis shows), in HU-like units
/// from −1000 to about 1000, on an oblique grid whose axes are a rotation times a mirror.
fn grid() -> Grid {
    let turn =
        DMat3::from_rotation_z(25f64.to_radians()) * DMat3::from_rotation_x(35f64.to_radians());
    let mirror = DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0));
    let spacing = DMat3::from_diagonal(DVec3::new(0.9, 1.2, 1.6));
    let axes = turn * mirror * spacing;
    let origin = DVec3::new(-30.5, 12.25, 48.0);
    let n = DVec3::from(DIMS.map(f64::from));
    let mut samples = Vec::new();
    for k in 0..DIMS[2] {
        for j in 0..DIMS[1] {
            for i in 0..DIMS[0] {
                let p = DVec3::new(f64::from(i), f64::from(j), f64::from(k)) / (n - 1.0);
                let a = (p - DVec3::new(0.4, 0.45, 0.5)) / DVec3::new(0.3, 0.32, 0.34);
                let b = (p - DVec3::new(0.75, 0.7, 0.45)) / 0.16;
                let v = (1.0 - a.length_squared()).max(1.0 - b.length_squared());
                samples.push((v * 1000.0).clamp(-1000.0, 1000.0).round() as i16);
            }
        }
    }
    Grid {
        dims: DIMS,
        samples,
        origin,
        axes,
    }
}

/// Every format's file for the grid: (what, path).
fn files(dir: &std::path::Path, grid: &Grid) -> Vec<(&'static str, std::path::PathBuf)> {
    let series = writers::dicom_slices(grid, "1.2.826.0.1.3680043.9.7433.2.1");
    vec![
        ("nrrd", writers::nrrd(dir, grid)),
        ("nifti", writers::nifti(dir, grid)),
        ("mhd", writers::mhd(dir, grid, false)),
        ("mhd-zlib", writers::mhd(dir, grid, true)),
        ("mha", writers::mha(dir, grid, false)),
        ("dicom", writers::write_series(&dir.join("series"), &series)),
        ("dicom-multiframe", {
            // Frames in a scrambled order: the reader sorts them by position.
            let mut frames = series.clone();
            frames.reverse();
            frames.swap(1, 4);
            let path = dir.join("enhanced.dcm");
            writers::dicom_multiframe(&path, &frames);
            path
        }),
    ]
}

fn value(grid: &Grid, index: [u32; 3]) -> i16 {
    let [i, j, k] = index.map(|c| c as usize);
    grid.samples[i + DIMS[0] as usize * (j + DIMS[1] as usize * k)]
}

/// The file's world in LPS (NIfTI's is RAS).
fn lps(volume: &Volume, p: DVec3) -> DVec3 {
    match volume.world.space {
        Space::Ras => lps_to_ras(p),
        _ => p,
    }
}

#[test]
fn every_format_places_the_same_samples_at_the_same_world_positions() {
    let dir = scratch_dir("world-formats");
    let grid = grid();
    for (what, path) in files(&dir, &grid) {
        let v = load_file(&path, &RawOptions::default()).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(v.dims, DIMS, "{what}");
        let expected_space = if what == "nifti" {
            Space::Ras
        } else {
            Space::Lps
        };
        assert_eq!(v.world.space, expected_space, "{what}");
        // NIfTI stores the affine in f32, DICOM in 16-character decimals.
        let tolerance = if what == "nifti" { 1e-5 } else { 1e-8 };
        for k in 0..DIMS[2] {
            for j in (0..DIMS[1]).step_by(5) {
                for i in (0..DIMS[0]).step_by(3) {
                    let world = lps(
                        &v,
                        v.world.index_to_world(DVec3::new(
                            f64::from(i),
                            f64::from(j),
                            f64::from(k),
                        )),
                    );
                    let at = grid.axes.inverse() * (world - grid.origin);
                    let index = at.round();
                    assert!(
                        (at - index).length() < tolerance,
                        "{what}: sample {i},{j},{k} is at grid index {at}"
                    );
                    let g = index.as_uvec3().to_array();
                    assert_eq!(
                        v.value(i, j, k),
                        f64::from(value(&grid, g)),
                        "{what}: sample {i},{j},{k}"
                    );
                }
            }
        }
    }
    // The DICOM series is stored against its slice normal: the reader sorted it, so its
    // third axis points the other way from the file's.
    let dicom = load_file(&dir.join("series"), &RawOptions::default()).unwrap();
    assert!(dicom.world.axes.z_axis.dot(grid.axes.z_axis) < 0.0);
}

/// The camera in the file's frame (the same patient-space camera for a RAS file).
fn in_frame(volume: &Volume, camera: &Camera) -> Camera {
    let map = |v: Vec3| lps(volume, v.as_dvec3()).as_vec3();
    Camera {
        eye: map(camera.eye),
        look_at: map(camera.look_at),
        up: map(camera.up),
        fov_y_deg: camera.fov_y_deg,
    }
}

#[test]
fn every_format_renders_the_reference_depth_image_for_one_world_camera() {
    let dir = scratch_dir("world-render");
    let grid = grid();
    let files = files(&dir, &grid);
    let truth = load_file(&files[0].1, &RawOptions::default()).unwrap();
    let (w, h) = (120, 96);
    let iso = 0.0;
    let cameras = [
        Camera::framing_volume(&truth, 40.0),
        Camera {
            eye: (truth.world.box_center(DIMS) + DVec3::new(-15.0, 30.0, -22.0)).as_vec3(),
            look_at: truth.world.box_center(DIMS).as_vec3(),
            up: Vec3::new(0.3, 0.0, 1.0),
            fov_y_deg: 45.0,
        },
    ];
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    // The most accurate method, so that what is left is the transform's error.
    let settings = RenderSettings {
        width: w,
        height: h,
        iso,
        method: Method::Parker,
        bisections: 20,
        normals: Normals::Gradient,
        output_normals: true,
        ..RenderSettings::default()
    };
    for camera in &cameras {
        let exact = reference::render(&truth, camera, w, h, f64::from(iso)).unwrap();
        let hits = exact.hit_count();
        assert!(
            hits > (w * h / 20) as usize,
            "the surface fills too little of the view: {hits}"
        );
        for (what, path) in &files {
            let volume = load_file(path, &RawOptions::default()).unwrap();
            let view = in_frame(&volume, camera);
            renderer.set_volume(&volume).unwrap();
            let frame = renderer.render(&view, &settings).unwrap();
            let (mut max, mut off, mut disagree) = (0f64, 0, 0);
            let normals = frame.normals.as_ref().expect("normals asked for");
            let mut worst_angle = 0f64;
            for (i, &gpu) in frame.depth.iter().enumerate() {
                let (g, e) = (f64::from(gpu), exact.depth[i]);
                match (g.is_finite(), e.is_finite()) {
                    (true, true) if (g - e).abs() <= 1e-4 => {
                        max = max.max((g - e).abs());
                        if exact.kind[i] == HitKind::Surface {
                            // The interpolant's gradient, turned back into the file's
                            // world, against the reference's (A⁻ᵀ times the index one).
                            let n = lps(&volume, DVec3::from(normals[i].map(f64::from)));
                            let cos = n.normalize().dot(exact.gradient[i].normalize());
                            worst_angle = worst_angle.max(cos.clamp(-1.0, 1.0).acos().to_degrees());
                        }
                    }
                    (true, true) => off += 1,
                    (false, false) => {}
                    _ => disagree += 1,
                }
            }
            eprintln!("{what}: {hits} reference hits, max |dt| {max:.2e} mm, {off} off, {disagree} hit/miss, normals within {worst_angle:.3}°");
            assert!(
                worst_angle < 0.5,
                "{what}: a normal {worst_angle}° off the reference's"
            );
            // f32 rays graze edges and tangents differently from f64 ones on a handful of
            // pixels; a wrong transform moves the whole image.
            assert!(
                off + disagree <= hits / 200 + 2,
                "{what}: {off} pixels off, {disagree} hit/miss of {hits}"
            );
        }
    }
    // A sheared grid is refused, not rendered wrong.
    let mut sheared = truth.clone();
    let mut world = sheared.world;
    world.axes.y_axis += world.axes.x_axis * 0.2;
    sheared.set_world(world).unwrap();
    let e = renderer.set_volume(&sheared).unwrap_err().to_string();
    assert!(e.contains("not perpendicular"), "{e}");
    drop(renderer);
    v.finish();
}

/// Two surfaces, the outer one transparent, lit from a fixed world direction: the GPU's
/// composite of the oblique, mirrored NRRD and of the DICOM series (not mirrored once
/// sorted) equals the reference composite, which shades in the world with the world light.
#[test]
fn several_surfaces_under_a_world_light_match_the_reference_composite() {
    use isocast::reference::accuracy::composite_accuracy;
    use isocast::{Light, Surface, Surfaces};
    let dir = scratch_dir("world-composite");
    let grid = grid();
    let files = files(&dir, &grid);
    let surfaces = [
        Surface {
            iso: -200.0,
            color: [0.9, 0.6, 0.4],
            opacity: 0.45,
        },
        Surface {
            iso: 400.0,
            color: [0.95, 0.95, 0.9],
            opacity: 1.0,
        },
    ];
    let settings = RenderSettings {
        width: 96,
        height: 80,
        method: Method::Parker,
        bisections: 20,
        normals: Normals::Gradient,
        surfaces: Surfaces::new(&surfaces).unwrap(),
        output_surface_depths: true,
        light: Light::Direction([0.3, -0.8, 0.5]),
        ..RenderSettings::default()
    };
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    for (what, path) in files.iter().filter(|(w, _)| matches!(*w, "nrrd" | "dicom")) {
        let volume = load_file(path, &RawOptions::default()).unwrap();
        let camera = Camera::framing_volume(&volume, 30.0);
        let exact = reference::render_composite(&volume, &camera, &settings).unwrap();
        renderer.set_volume(&volume).unwrap();
        let frame = renderer.render(&camera, &settings).unwrap();
        let a = composite_accuracy(&frame, &exact, &surfaces, 1.0, Method::Parker, 20);
        let compared: usize = a.surfaces.iter().map(|s| s.compared).sum();
        let one_only: usize = a
            .surfaces
            .iter()
            .map(|s| s.missed + s.extra + s.wrong_crossing)
            .sum();
        eprintln!(
            "{what}: max rgba diff {:.2}/255 ({} pixels over 2), {compared} first crossings, {one_only} by one only",
            a.max_rgba_diff, a.pixels_over_2
        );
        assert!(compared > 500, "{what}: too little compared");
        assert!(
            a.pixels_over_2 <= 2 && one_only <= 2,
            "{what}: composite differs"
        );
    }
    drop(renderer);
    v.finish();
}

/// A clip plane and a crop box given in world coordinates cut the oblique, mirrored
/// volume where the reference (which applies the file's whole affine) cuts it: every
/// format's clipped depth image, caps included, equals the reference's.
#[test]
fn world_clip_planes_cut_oblique_volumes_where_the_reference_does() {
    use isocast::{Clip, ClipPlane, CropBox};
    let dir = scratch_dir("world-clip");
    let grid = grid();
    let files = files(&dir, &grid);
    let truth = load_file(&files[0].1, &RawOptions::default()).unwrap();
    let (w, h) = (96, 80);
    let centre = truth.world.box_center(DIMS);
    let camera = Camera {
        eye: (centre + DVec3::new(-15.0, 30.0, -22.0)).as_vec3(),
        look_at: centre.as_vec3(),
        up: Vec3::new(0.3, 0.0, 1.0),
        fov_y_deg: 45.0,
    };
    // Through the centre, seen at a slant: the surface on one side, caps on the cut.
    let n = DVec3::new(-15.0, 30.0, -22.0)
        .normalize()
        .cross(DVec3::new(0.3, 0.0, 1.0))
        .normalize()
        + DVec3::new(-15.0, 30.0, -22.0).normalize() * 0.6;
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    for (what, path) in &files {
        let volume = load_file(path, &RawOptions::default()).unwrap();
        // The same world cut in the file's frame (a RAS file flips x and y).
        let n_file = lps(&volume, n);
        let c_file = lps(&volume, centre);
        let plane = ClipPlane::new(n_file.as_vec3().to_array(), n_file.dot(c_file) as f32);
        let [a, b] = [
            c_file - DVec3::new(40.0, 40.0, 3.0),
            c_file + DVec3::splat(40.0),
        ];
        let crop = CropBox {
            lo: a.min(b).as_vec3().to_array(),
            hi: a.max(b).as_vec3().to_array(),
        };
        let clip = Clip::new(&[plane], Some(crop), true).unwrap();
        let view = in_frame(&volume, &camera);
        let exact = reference::render_clipped(&volume, &view, w, h, 0.0, &clip).unwrap();
        let caps = exact.count(HitKind::Cap);
        let surface = exact.count(HitKind::Surface);
        assert!(
            caps > 100 && surface > 100,
            "{what}: {caps} cap and {surface} surface pixels"
        );
        renderer.set_volume(&volume).unwrap();
        let settings = RenderSettings {
            width: w,
            height: h,
            iso: 0.0,
            method: Method::Parker,
            bisections: 20,
            normals: Normals::Gradient,
            clip,
            ..RenderSettings::default()
        };
        let frame = renderer.render(&view, &settings).unwrap();
        let (mut max, mut off) = (0f64, 0);
        for (i, &gpu) in frame.depth.iter().enumerate() {
            let (g, e) = (f64::from(gpu), exact.depth[i]);
            match (g.is_finite(), e.is_finite()) {
                (true, true) if (g - e).abs() <= 1e-4 => max = max.max((g - e).abs()),
                (false, false) => {}
                _ => off += 1,
            }
        }
        eprintln!(
            "{what}: {} hits ({caps} caps), max |dt| {max:.2e} mm, {off} off",
            exact.hit_count()
        );
        assert!(
            off <= exact.hit_count() / 200 + 2,
            "{what}: {off} pixels off"
        );
        assert!(max <= 1e-4, "{what}: depth off by {max}");
    }
    drop(renderer);
    v.finish();
}
