//! The C API: the committed `include/isocast.h` is the header build.rs generates from
//! src/capi/ (a change to the API shows in the diff), and, with `ISOCAST_CAPI_LIB` set to
//! the folder holding the built `libisocast.so` (`make capi`; `make test` sets it), the C
//! example programs compile against the header as C11 and C++17, run, and give the
//! frames the library renders, bad input gets status codes and messages, and 200
//! create/destroy cycles leave the resident memory flat.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use isocast::{Camera, ContextOptions, RenderSettings, Renderer};

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_committed_header_is_the_generated_one() {
    let committed = manifest().join("include/isocast.h");
    let text = std::fs::read_to_string(&committed).unwrap_or_default();
    if text != isocast::capi::GENERATED_HEADER {
        let fresh = std::env::temp_dir().join("isocast-generated.h");
        std::fs::write(&fresh, isocast::capi::GENERATED_HEADER).unwrap();
        panic!(
            "include/isocast.h differs from the header build.rs generates (written to {}): copy it over and commit it",
            fresh.display()
        );
    }
}

/// The folder holding the built C library, when the C programs are to be tested.
fn library_dir() -> Option<PathBuf> {
    match std::env::var("ISOCAST_CAPI_LIB") {
        Ok(dir) => Some(PathBuf::from(dir)),
        Err(_) => {
            eprintln!("skipped: ISOCAST_CAPI_LIB is not set (make capi builds the library)");
            None
        }
    }
}

/// Compiles `examples/c/NAME.c` (C11, warnings as errors) against the header and the
/// shared library into the scratch folder.
fn compile(lib: &Path, name: &str, dir: &Path, libs: &[&str]) -> PathBuf {
    let exe = dir.join(name);
    let source = manifest().join("examples/c").join(format!("{name}.c"));
    let out = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", "-o"])
        .arg(&exe)
        .arg(&source)
        .arg(format!("-I{}", manifest().join("include").display()))
        .arg(format!("-L{}", lib.display()))
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-lisocast")
        .args(libs)
        .arg("-lm")
        .output()
        .expect("running cc");
    assert!(
        out.status.success(),
        "cc {}: {}",
        source.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

fn run(exe: &Path, args: &[&str]) -> std::process::Output {
    let out = Command::new(exe)
        .args(args)
        .env("ISOCAST_VALIDATION", "1")
        .output()
        .expect("running the C program");
    assert!(
        out.status.success(),
        "{} {args:?} failed: {}{}",
        exe.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A 24×20×16 u8 ball (255 at the centre falling to 0 at 14 cells) as a raw file named
/// with its dims and type.
fn write_ball(dir: &Path) -> PathBuf {
    let path = dir.join("ball_24x20x16_uint8.raw");
    let samples: Vec<u8> = (0..24u32 * 20 * 16)
        .map(|i| {
            let (x, y, z) = (i % 24, i / 24 % 20, i / 480);
            let d =
                ((x as f32 - 11.5).powi(2) + (y as f32 - 9.5).powi(2) + (z as f32 - 7.5).powi(2))
                    .sqrt();
            (255.0 * (1.0 - d / 14.0).clamp(0.0, 1.0)) as u8
        })
        .collect();
    std::fs::write(&path, samples).unwrap();
    path
}

/// The Rust library's frame of what the C hosts render: 120×96, iso 128, Parker/10,
/// central4 normals, the framing camera at 35°.
fn expected_frame(volume_path: &Path) -> isocast::Frame {
    let ctx = isocast::Context::new(&ContextOptions {
        validation: false,
        device: std::env::var("ISOCAST_DEVICE").ok(),
    })
    .unwrap();
    let mut renderer = Renderer::new(&ctx).unwrap();
    let volume = isocast::volume::load(volume_path, &Default::default(), None).unwrap();
    renderer.set_volume(&volume).unwrap();
    let settings = RenderSettings {
        width: 120,
        height: 96,
        iso: 128.0,
        method: isocast::Method::Parker,
        bisections: 10,
        normals: isocast::Normals::Central4,
        ..Default::default()
    };
    renderer
        .render(&Camera::framing_volume(&volume, 35.0), &settings)
        .unwrap()
}

/// Runs a C host on the ball at the frame `expected_frame` renders (120×96), writing
/// `outputs`, and checks that the validation layer stayed silent.
fn run_host(exe: &Path, volume: &Path, outputs: &[&Path]) {
    let mut args = vec![volume.to_str().unwrap(), "120", "96"];
    args.extend(outputs.iter().map(|p| p.to_str().unwrap()));
    let out = run(exe, &args);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("validation silent"), "{stdout}");
}

fn floats(path: &Path) -> Vec<f32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// The C host that owns its Vulkan objects (examples/c/embed.c) draws a triangle with a
/// depth buffer, records isocast through `isocast_record` with the compositor's ray
/// limit, and composites by depth: where no triangle covers a pixel its image and depth
/// are `render`'s bytes; where the triangle covers it, `render`'s colour where the
/// surface is nearer than the triangle and the triangle's colour where the triangle is
/// nearer. Under the host's own validation messenger (synchronization validation on),
/// nothing is reported.
#[test]
fn the_c_vulkan_host_composites_isocast_by_depth_with_its_triangle() {
    let Some(lib) = library_dir() else { return };
    let dir = common::scratch_dir("capi-embed");
    let volume_path = write_ball(&dir);
    let exe = compile(&lib, "embed", &dir, &["-lvulkan"]);
    let (rgba_path, depth_path, limit_path) = (
        dir.join("out.rgba"),
        dir.join("out.depth"),
        dir.join("out.limit"),
    );
    run_host(&exe, &volume_path, &[&rgba_path, &depth_path, &limit_path]);
    let frame = expected_frame(&volume_path);
    let rgba = std::fs::read(&rgba_path).unwrap();
    let (depth, limit) = (floats(&depth_path), floats(&limit_path));
    // The triangle's colour (0.1, 0.8, 0.3) in UNORM, within the conversion's rounding.
    let triangle = [0.1f32, 0.8, 0.3, 1.0].map(|c| c * 255.0);
    let (mut open, mut surface_in_front, mut triangle_in_front) = (0, 0, 0);
    let mut near_limit_rounding = 0;
    for i in 0..frame.depth.len() {
        let (got, want) = (&rgba[4 * i..4 * i + 4], &frame.rgba[4 * i..4 * i + 4]);
        if !limit[i].is_finite() {
            open += 1;
            assert_eq!(got, want, "pixel {i}: no triangle, but not render's colour");
            assert_eq!(
                depth[i].to_bits(),
                frame.depth[i].to_bits(),
                "pixel {i}: depth"
            );
        } else if frame.depth[i] < limit[i] * (1.0 - 1e-4) {
            surface_in_front += 1;
            // Exact where the limit lies beyond the hit's cell (the ray's last cell is
            // the same); within it the cut segment's cubic rounds differently: 1/255.
            let exact = limit[i] - frame.depth[i] > 2.0;
            let off = got
                .iter()
                .zip(want)
                .map(|(a, b)| a.abs_diff(*b))
                .max()
                .unwrap();
            assert!(
                off == 0 || (!exact && off <= 1),
                "pixel {i}: the surface is nearer (by {}), but {got:?} where render has {want:?}",
                limit[i] - frame.depth[i]
            );
            if off > 0 {
                near_limit_rounding += 1;
            }
        } else if frame.depth[i] > limit[i] * (1.0 + 1e-4) {
            triangle_in_front += 1;
            let off = got
                .iter()
                .zip(triangle)
                .map(|(&g, t)| (f32::from(g) - t).abs())
                .fold(0.0, f32::max);
            assert!(off <= 1.0, "pixel {i}: the triangle is nearer, but {got:?}");
        }
    }
    assert!(
        open > 0 && surface_in_front > 0 && triangle_in_front > 0,
        "the frame must show all three cases: {open} open, {surface_in_front} surface in front, {triangle_in_front} triangle in front"
    );
    eprintln!(
        "{open} pixels open, {surface_in_front} with the surface in front ({near_limit_rounding} of them 1/255 off, the limit in the hit's cell), {triangle_in_front} with the triangle in front"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_header_compiles_as_cpp17() {
    let Some(_) = library_dir() else { return };
    let dir = common::scratch_dir("capi-cpp");
    let source = dir.join("header.cpp");
    std::fs::write(
        &source,
        "#include \"isocast.h\"\n#include <cstdio>\nint main() { IsocastSettings s; \
         isocast_settings_init(&s); std::printf(\"%u\\n\", s.width); return 0; }\n",
    )
    .unwrap();
    let out = Command::new("c++")
        .args(["-std=c++17", "-Wall", "-Wextra", "-Werror", "-fsyntax-only"])
        .arg(format!("-I{}", manifest().join("include").display()))
        .arg(&source)
        .output()
        .expect("running c++");
    assert!(
        out.status.success(),
        "c++ -std=c++17: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The headless C host renders a file through the C API; its RGBA and depth are the
/// bytes the Rust library renders for the same volume, camera and settings.
#[test]
fn the_c_host_renders_what_the_library_renders() {
    let Some(lib) = library_dir() else { return };
    let dir = common::scratch_dir("capi-render");
    let volume_path = write_ball(&dir);
    let exe = compile(&lib, "render", &dir, &[]);
    let rgba_path = dir.join("frame.rgba");
    let depth_path = dir.join("frame.depth");
    run_host(&exe, &volume_path, &[&rgba_path, &depth_path]);

    let frame = expected_frame(&volume_path);
    let rgba = std::fs::read(&rgba_path).unwrap();
    assert_eq!(rgba.len(), frame.rgba.len());
    assert!(
        rgba == frame.rgba,
        "the C host's RGBA differs from render's"
    );
    let depth = floats(&depth_path);
    let same = depth
        .iter()
        .zip(&frame.depth)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    assert!(same, "the C host's depth differs from render's");
    assert!(frame.depth.iter().any(|d| d.is_finite()), "nothing was hit");
    std::fs::remove_dir_all(&dir).ok();
}

/// Every entry point fed bad input (NULL pointers, wrong struct sizes, out-of-range
/// values, a missing file, a volume whose bytes do not match its dims, a volume over the
/// device's memory budget) returns the expected status and a message, and never crashes; 200
/// create/destroy cycles leave the resident set flat (examples/c/bad_input.c checks it
/// and prints its figures).
#[test]
fn bad_input_gets_status_codes_and_no_leak() {
    let Some(lib) = library_dir() else { return };
    let dir = common::scratch_dir("capi-bad");
    let exe = compile(&lib, "bad_input", &dir, &[]);
    let out = run(
        &exe,
        &[
            dir.join("missing.nrrd").to_str().unwrap(),
            dir.to_str().unwrap(),
        ],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("all checks passed"), "{stdout}");
    std::fs::remove_dir_all(&dir).ok();
}
