//! `isocast view` under Xvfb: a scripted run of a few hundred frames with resizes in
//! between, the validation layer (synchronization validation included) on, and its last
//! presented image compared with `Renderer::render` for the same camera: the same pixels
//! where no host geometry is drawn, and where the demonstration quads and the analytic
//! sphere overlap, the nearer one (decided in f64 from the geometry, not from the image).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use glam::{DVec2, DVec3, Vec3};
use isocast::view::scene::{demo_quads, guide_lines, Quad};
use isocast::view::OrbitCamera;
use isocast::{Builtin, RenderSettings, Renderer};

/// An Xvfb server this test started, on a display number nobody else uses; killed on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    /// Starts one, or says why it cannot run (no Xvfb binary, no free display). Tests run
    /// in parallel: a number is claimed in this process before its server starts, and a
    /// server that exits (another process took the number) moves on to the next one.
    fn start() -> Result<Self, String> {
        static CLAIMED: std::sync::Mutex<Vec<u32>> = std::sync::Mutex::new(Vec::new());
        for _ in 0..20 {
            let number = {
                let mut claimed = CLAIMED.lock().unwrap_or_else(|e| e.into_inner());
                let number = (90..400)
                    .find(|n| {
                        !claimed.contains(n)
                            && !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
                            && !Path::new(&format!("/tmp/.X{n}-lock")).exists()
                    })
                    .ok_or("no free X display number in 90..400")?;
                claimed.push(number);
                number
            };
            let display = format!(":{number}");
            let child = Command::new("Xvfb")
                .args([&display, "-screen", "0", "1024x768x24", "-nolisten", "tcp"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| format!("cannot start Xvfb ({e}); `make test-deps` installs it"))?;
            let mut server = Self { child, display };
            let socket = PathBuf::from(format!("/tmp/.X11-unix/X{number}"));
            let started = Instant::now();
            let mut exited = false;
            while !socket.exists() {
                if let Ok(Some(_)) = server.child.try_wait() {
                    exited = true;
                    break;
                }
                if started.elapsed() > Duration::from_secs(20) {
                    return Err(format!("Xvfb {} did not open its socket", server.display));
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            // The socket may be another server's: ours must still be running.
            std::thread::sleep(Duration::from_millis(100));
            if !exited && matches!(server.child.try_wait(), Ok(None)) {
                return Ok(server);
            }
        }
        Err("Xvfb exited at once on 20 display numbers".into())
    }
}

impl Xvfb {
    /// A server for a viewer test, or `None` (said on stderr) where it cannot run outside
    /// CI; `make test` (what CI runs, having installed xvfb) sets ISOCAST_VIEW_TEST=required,
    /// and there it must.
    fn start_or_skip() -> Option<Self> {
        match Self::start() {
            Ok(x) => Some(x),
            Err(reason)
                if std::env::var_os("CI").is_none()
                    && std::env::var("ISOCAST_VIEW_TEST").as_deref() != Ok("required") =>
            {
                eprintln!("skipping the viewer test: {reason}");
                None
            }
            Err(reason) => panic!("the viewer test must run here: {reason}"),
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    (a + ab * t - p).length()
}

/// The nearest hit of the analytic sphere (centre `c`, radius `r`) along `o + t·d`, and
/// whether the ray passes within `margin` of its silhouette.
fn sphere_hit(o: DVec3, d: DVec3, c: DVec3, r: f64, margin: f64) -> (Option<f64>, bool) {
    let along = (c - o).dot(d);
    let closest = (o + d * along - c).length();
    let grazing = (closest - r).abs() < margin;
    if closest >= r {
        return (None, grazing);
    }
    (Some(along - (r * r - closest * closest).sqrt()), grazing)
}

fn quad_hit(q: &Quad, o: DVec3, d: DVec3) -> Option<f64> {
    q.intersect(o.as_vec3(), d.as_vec3()).map(f64::from)
}

/// A colour in 0..=1 as the UNORM attachment stores it.
fn unorm(c: [f32; 3]) -> [u8; 3] {
    c.map(|v| (v * 255.0).round() as u8)
}

#[test]
fn the_viewer_composites_by_depth_and_matches_render() {
    let Some(xvfb) = Xvfb::start_or_skip() else {
        return;
    };
    let dir = common::scratch_dir("view");
    let shot = dir.join("view.png");
    let _ = std::fs::remove_file(&shot);
    // The last keyframe is the view compared below.
    let (azimuth, elevation, zoom) = (-45.0, 30.0, 0.9);
    let path = format!("-60,25;40,15,1.2;{azimuth},{elevation},{zoom}");
    let output = Command::new(env!("CARGO_BIN_EXE_isocast"))
        .args(["view", "--builtin", "sphere", "--quads", "--frames", "240"])
        .args(["--width", "200", "--height", "150"])
        .args(["--resize", "40:260x180,90:120x200,140:240x180"])
        .args(["--camera-path", &path])
        .arg("--screenshot")
        .arg(&shot)
        .env("DISPLAY", &xvfb.display)
        .env("ISOCAST_VALIDATION", "1")
        .output()
        .expect("running isocast view");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "isocast view failed: {}\n{stderr}",
        output.status
    );
    assert!(
        !stderr.contains("validation"),
        "validation messages:\n{stderr}"
    );
    drop(xvfb);
    // Every completed frame's GPU time came back through the record slots (all frames but
    // the last ones in flight).
    let stdout = String::from_utf8_lossy(&output.stdout);
    let timed: u32 = stdout
        .split("GPU time over ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no GPU time summary in:\n{stdout}"));
    assert!(timed >= 230, "{timed} timed frames of 240:\n{stdout}");
    assert!(!stdout.contains("mean 0.00 ms"), "{stdout}");

    let actual = image::open(&shot)
        .expect("reading the screenshot")
        .to_rgba8();
    let (width, height) = actual.dimensions();
    assert_eq!((width, height), (240, 180), "the last resize's size");

    let builtin = Builtin::Sphere;
    let volume = builtin.volume();
    let extent = volume.extent();
    let camera = OrbitCamera::new(azimuth, elevation, zoom).camera(extent);
    let settings = RenderSettings {
        width,
        height,
        iso: builtin.default_iso(),
        ..Default::default()
    };
    let v = common::Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let frame = renderer.render(&camera, &settings).unwrap();
    drop(renderer);
    v.finish();

    // The analytic sphere: centre of the grid, radius where the field crosses the iso value.
    let dims = builtin.dims().map(|n| f64::from(n - 1));
    let centre = DVec3::from(dims) * 0.5;
    let radius = builtin.field(centre) - f64::from(builtin.default_iso());
    let basis = camera.basis(width, height).unwrap();
    let eye = camera.eye.as_dvec3();
    let quads = demo_quads(extent);
    let project = |p: Vec3| basis.project(p.as_dvec3()).expect("in front of the eye");
    let mut edges: Vec<(DVec2, DVec2)> = guide_lines(extent)
        .into_iter()
        .map(|(a, b, _)| (project(a), project(b)))
        .collect();
    for q in &quads {
        let c = q.corners();
        for i in 0..4 {
            edges.push((project(c[i]), project(c[(i + 1) % 4])));
        }
    }

    let margin = 1.0; // world units (voxels) between the nearest and the next surface
    let (mut sphere_over_quad, mut quad_over_sphere, mut plain, mut checked) =
        ([0; 2], [0; 2], 0, 0);
    let mut wrong = Vec::new();
    let mut expected_image = actual.clone();
    for y in 0..height {
        for x in 0..width {
            let p = DVec2::new(f64::from(x), f64::from(y));
            if edges.iter().any(|&(a, b)| segment_distance(p, a, b) < 2.5) {
                continue;
            }
            let d = basis.ray_direction(x, y);
            let (sphere, grazing) = sphere_hit(eye, d, centre, radius, 1.0);
            if grazing {
                continue;
            }
            let hits = [quad_hit(&quads[0], eye, d), quad_hit(&quads[1], eye, d)];
            let mut candidates: Vec<(f64, Option<usize>)> = hits
                .iter()
                .enumerate()
                .filter_map(|(i, t)| t.map(|t| (t, Some(i))))
                .collect();
            if let Some(t) = sphere {
                candidates.push((t, None));
            }
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
            if candidates.len() > 1 && candidates[1].0 - candidates[0].0 < margin {
                continue;
            }
            let i = (y * width + x) as usize * 4;
            let rendered = [frame.rgba[i], frame.rgba[i + 1], frame.rgba[i + 2]];
            // isocast's pixels exactly; the quads' colours within the UNORM rounding.
            let mut tolerance = 0;
            let expected = match candidates.first() {
                Some(&(_, Some(q))) => {
                    tolerance = 1;
                    if sphere.is_some() {
                        quad_over_sphere[q] += 1;
                    }
                    unorm(quads[q].color)
                }
                Some(&(_, None)) => {
                    for (q, t) in hits.iter().enumerate() {
                        if t.is_some() {
                            sphere_over_quad[q] += 1;
                        }
                    }
                    rendered
                }
                None => {
                    plain += 1;
                    rendered
                }
            };
            checked += 1;
            let got = actual.get_pixel(x, y).0;
            let close = (0..3).all(|c| got[c].abs_diff(expected[c]) <= tolerance);
            expected_image.put_pixel(
                x,
                y,
                image::Rgba([expected[0], expected[1], expected[2], 255]),
            );
            if !close {
                wrong.push((x, y, got, expected));
            }
        }
    }
    if !wrong.is_empty() {
        expected_image.save(dir.join("view-expected.png")).unwrap();
        eprintln!(
            "expected image: {}",
            dir.join("view-expected.png").display()
        );
    }
    assert!(
        wrong.is_empty(),
        "{} of {checked} checked pixels differ (x, y, got, expected), first: {:?}; screenshot {}",
        wrong.len(),
        &wrong[..wrong.len().min(8)],
        shot.display()
    );
    eprintln!(
        "{checked} pixels checked: {plain} without host geometry, sphere nearer than quad \
         {sphere_over_quad:?}, quad nearer than sphere {quad_over_sphere:?}"
    );
    // The comparison saw every case it is about.
    assert!(plain > 1000, "only {plain} pixels without host geometry");
    for q in 0..2 {
        assert!(
            sphere_over_quad[q] > 100 && quad_over_sphere[q] > 30,
            "quad {q}: sphere nearer at {} pixels, quad nearer at {}",
            sphere_over_quad[q],
            quad_over_sphere[q]
        );
    }
    assert!(frame.hit_count() > 1000);
}

/// Bad `isocast view` arguments are one-line errors before any window opens, and an
/// existing screenshot is not overwritten without --force.
#[test]
fn bad_view_arguments_fail_before_a_window_opens() {
    let dir = common::scratch_dir("view-args");
    let existing = dir.join("exists.png");
    std::fs::write(&existing, b"keep").unwrap();
    let existing = existing.to_string_lossy().into_owned();
    let cases: [(&[&str], &str); 8] = [
        (&["--frames", "2", "--iso-path", "10"], "FROM:TO"),
        (&["--frames", "2", "--iso-path", "1:nan"], "FROM:TO"),
        (&["--frames", "2", "--frame-times", &existing], "--force"),
        (&["--frames", "0"], "at least 1 frame"),
        (&["--frames", "2", "--resize", "1:0x5"], "zero side"),
        (&["--frames", "2", "--camera-path", "1,2,3,4"], "AZ,EL"),
        (
            &["--frames", "2", "--screenshot", "out.txt"],
            "must be a .png",
        ),
        (&["--frames", "2", "--screenshot", &existing], "--force"),
    ];
    for (args, expected) in cases {
        let output = Command::new(env!("CARGO_BIN_EXE_isocast"))
            .args(["view", "--builtin", "sphere"])
            .args(args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .expect("running isocast view");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(1), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
    assert_eq!(std::fs::read(dir.join("exists.png")).unwrap(), b"keep");
}

/// A scripted iso drag: a new iso value on every frame with two frames in flight, no
/// validation message, and every frame's times written out (the frames' GPU times read
/// back through the record slots).
#[test]
fn an_iso_drag_draws_every_frame_and_writes_its_times() {
    let Some(xvfb) = Xvfb::start_or_skip() else {
        return;
    };
    let dir = common::scratch_dir("view-iso-drag");
    let times = dir.join("times.csv");
    let _ = std::fs::remove_file(&times);
    let frames = 48;
    let output = Command::new(env!("CARGO_BIN_EXE_isocast"))
        .args([
            "view",
            "--builtin",
            "bucky",
            "--frames",
            &frames.to_string(),
        ])
        .args(["--width", "160", "--height", "120", "--iso-path", "60:220"])
        .args(["--camera-path", "-60,25;120,-30"])
        .arg("--frame-times")
        .arg(&times)
        .env("DISPLAY", &xvfb.display)
        .env("ISOCAST_VALIDATION", "1")
        .output()
        .expect("running isocast view");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "isocast view failed:\n{stderr}");
    assert!(
        !stderr.contains("validation"),
        "validation messages:\n{stderr}"
    );
    drop(xvfb);
    let csv = std::fs::read_to_string(&times).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("frame,iso,step,draw_ms,interval_ms,gpu_ms")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), frames, "{csv}");
    let isos: Vec<f32> = rows.iter().map(|r| r[1].parse().unwrap()).collect();
    assert_eq!((isos[0], isos[frames - 1]), (60.0, 220.0));
    assert!(
        isos.windows(2).all(|w| w[1] > w[0]),
        "a new iso value every frame"
    );
    let timed = rows.iter().filter(|r| !r[5].is_empty()).count();
    assert!(
        timed >= frames - 2,
        "{timed} frames with a GPU time:\n{csv}"
    );
    assert!(rows.iter().all(|r| r[3].parse::<f64>().unwrap() > 0.0));
}

/// A transparent surface over the host's geometry: where the first quad (drawn before the
/// ray cast, so rays stop at it) lies behind the surface, the quad's colour shows through,
/// `C + (1 − A) · quad`, within 1/255 of that over-composite; `C` and `A` are `render`'s
/// premultiplied colour of the same view cut at the quad's plane (the crossings in front
/// of the quad).
#[test]
fn host_geometry_shows_through_a_transparent_surface() {
    let Some(xvfb) = Xvfb::start_or_skip() else {
        return;
    };
    let dir = common::scratch_dir("view-transparent");
    let shot = dir.join("transparent.png");
    let _ = std::fs::remove_file(&shot);
    let (azimuth, elevation, zoom) = (-45.0, 30.0, 0.9);
    let key = format!("{azimuth},{elevation},{zoom}");
    let (width, height) = (200u32, 150u32);
    let (color, opacity) = ([0.2f32, 0.8, 0.4], 0.5f32);
    let output = Command::new(env!("CARGO_BIN_EXE_isocast"))
        .args(["view", "--builtin", "sphere", "--quads", "--frames", "3"])
        .args([
            "--width",
            &width.to_string(),
            "--height",
            &height.to_string(),
        ])
        .args(["--surface", "0:0.2,0.8,0.4:0.5"])
        .args(["--camera-path", &format!("{key};{key}")])
        .arg("--screenshot")
        .arg(&shot)
        .env("DISPLAY", &xvfb.display)
        .env("ISOCAST_VALIDATION", "1")
        .output()
        .expect("running isocast view");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "isocast view failed:\n{stderr}");
    assert!(
        !stderr.contains("validation"),
        "validation messages:\n{stderr}"
    );
    drop(xvfb);
    let actual = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(actual.dimensions(), (width, height));

    let builtin = Builtin::Sphere;
    let volume = builtin.volume();
    let extent = volume.extent();
    let camera = OrbitCamera::new(azimuth, elevation, zoom).camera(extent);
    let quads = demo_quads(extent);
    let quad = &quads[0];
    // The quad lies in the plane x = its corner's x; keep the eye's side of it.
    let plane_x = quad.corner.x;
    let side = if camera.eye.x > plane_x { -1.0 } else { 1.0 };
    let cut = isocast::Clip::new(
        &[isocast::ClipPlane::new([side, 0.0, 0.0], side * plane_x)],
        None,
        false,
    )
    .unwrap();
    let surfaces = isocast::Surfaces::new(&[isocast::Surface {
        iso: builtin.default_iso(),
        color,
        opacity,
    }])
    .unwrap();
    let settings = RenderSettings {
        width,
        height,
        iso: builtin.default_iso(),
        surfaces,
        output_premultiplied: true,
        ..Default::default()
    };
    let v = common::Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let whole = renderer.render(&camera, &settings).unwrap();
    let in_front = renderer
        .render(
            &camera,
            &RenderSettings {
                clip: cut,
                ..settings
            },
        )
        .unwrap();
    drop(renderer);
    v.finish();

    let dims = builtin.dims().map(|n| f64::from(n - 1));
    let centre = DVec3::from(dims) * 0.5;
    let radius = builtin.field(centre) - f64::from(builtin.default_iso());
    let basis = camera.basis(width, height).unwrap();
    let eye = camera.eye.as_dvec3();
    let project = |p: Vec3| basis.project(p.as_dvec3()).expect("in front of the eye");
    let mut edges: Vec<(DVec2, DVec2)> = guide_lines(extent)
        .into_iter()
        .map(|(a, b, _)| (project(a), project(b)))
        .collect();
    for q in &quads {
        let c = q.corners();
        for i in 0..4 {
            edges.push((project(c[i]), project(c[(i + 1) % 4])));
        }
    }
    let quad_color = unorm(quad.color).map(|c| f64::from(c) / 255.0);
    let (mut through, mut wrong) = (0, Vec::new());
    for y in 0..height {
        for x in 0..width {
            let p = DVec2::new(f64::from(x), f64::from(y));
            if edges.iter().any(|&(a, b)| segment_distance(p, a, b) < 2.5) {
                continue;
            }
            let d = basis.ray_direction(x, y);
            let (sphere, grazing) = sphere_hit(eye, d, centre, radius, 1.0);
            let hits = [quad_hit(&quads[0], eye, d), quad_hit(&quads[1], eye, d)];
            // Only the first quad behind the surface's near crossing, clear of both.
            let (Some(t_sphere), Some(t_quad), None, false) = (sphere, hits[0], hits[1], grazing)
            else {
                continue;
            };
            let far = {
                let along = (centre - eye).dot(d);
                2.0 * along - t_sphere
            };
            if t_quad < t_sphere + 1.0 || (t_quad - far).abs() < 1.0 {
                continue;
            }
            let c = in_front.premultiplied.as_ref().unwrap()[(y * width + x) as usize];
            assert!(
                c[3] > 0.4,
                "pixel ({x}, {y}) crosses the surface in front of the quad"
            );
            let expected: [f64; 3] =
                [0, 1, 2].map(|k| f64::from(c[k]) + (1.0 - f64::from(c[3])) * quad_color[k]);
            let got = actual.get_pixel(x, y).0;
            through += 1;
            if (0..3).any(|k| (f64::from(got[k]) - expected[k] * 255.0).abs() > 1.0) {
                wrong.push((x, y, got, expected.map(|e| e * 255.0)));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {through} pixels differ from the over-composite, first: {:?}; screenshot {}",
        wrong.len(),
        &wrong[..wrong.len().min(6)],
        shot.display()
    );
    assert!(
        through > 200,
        "only {through} pixels with the quad behind the surface"
    );
    // Elsewhere the quad is not drawn over by isocast's background.
    assert!(whole.hit_count() > 1000);
}

/// A sphere of radius 6 samples moving 3 samples along x per step, as a sequence of raw
/// 8-bit NRRD files step_0.nrrd … (f = 128 + 20 (6 − |p − c|), clamped).
fn moving_sphere_sequence(dir: &Path, steps: u32) -> PathBuf {
    let dims = [40u32, 24, 24];
    for t in 0..steps {
        let centre = DVec3::new(10.0 + 3.0 * f64::from(t), 12.0, 12.0);
        let mut bytes = format!(
            "NRRD0004\ntype: uint8\ndimension: 3\nsizes: {} {} {}\nencoding: raw\n\n",
            dims[0], dims[1], dims[2]
        )
        .into_bytes();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let p = DVec3::new(f64::from(i), f64::from(j), f64::from(k));
                    let f = 128.0 + 20.0 * (6.0 - (p - centre).length());
                    bytes.push(f.clamp(0.0, 255.0).round() as u8);
                }
            }
        }
        std::fs::write(dir.join(format!("step_{t}.nrrd")), bytes).unwrap();
    }
    dir.join("step_*.nrrd")
}

/// A time series played in the window: a step per frame with frames in flight (the
/// second image of union levels rewritten only once the frames that read it signalled),
/// the validation layer silent, every frame's step written out, and stepping back with
/// the keys' path (`--time` to start elsewhere, `--paused` to hold).
#[test]
fn a_time_series_plays_a_step_per_frame() {
    let Some(xvfb) = Xvfb::start_or_skip() else {
        return;
    };
    let dir = common::scratch_dir("view-series");
    let pattern = moving_sphere_sequence(&dir, 3);
    let run = |times: &Path, extra: &[&str]| {
        let output = Command::new(env!("CARGO_BIN_EXE_isocast"))
            .args(["view", "--volume"])
            .arg(&pattern)
            .args([
                "--iso", "128", "--width", "160", "--height", "120", "--frames", "8",
            ])
            .args(extra)
            .arg("--frame-times")
            .arg(times)
            .env("DISPLAY", &xvfb.display)
            .env("ISOCAST_VALIDATION", "1")
            .output()
            .expect("running isocast view");
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(output.status.success(), "isocast view failed:\n{stderr}");
        assert!(
            !stderr.contains("validation"),
            "validation messages:\n{stderr}"
        );
        let csv = std::fs::read_to_string(times).unwrap();
        let steps: Vec<String> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(2).unwrap().to_string())
            .collect();
        steps.join(" ")
    };
    assert_eq!(run(&dir.join("play.csv"), &[]), "0 1 2 0 1 2 0 1");
    assert_eq!(
        run(&dir.join("from.csv"), &["--time", "2"]),
        "2 0 1 2 0 1 2 0"
    );
    assert_eq!(
        run(&dir.join("held.csv"), &["--time", "1", "--paused"]),
        "1 1 1 1 1 1 1 1"
    );
}
