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
fn compile(lib: &Path, name: &str, dir: &Path) -> PathBuf {
    let exe = dir.join(name);
    let source = manifest().join("examples/c").join(format!("{name}.c"));
    let out = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", "-o"])
        .arg(&exe)
        .arg(&source)
        .arg(format!("-I{}", manifest().join("include").display()))
        .arg(format!("-L{}", lib.display()))
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .args(["-lisocast", "-lm"])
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
    let volume_path = dir.join("ball_24x20x16_uint8.raw");
    let dims = [24u32, 20, 16];
    let samples: Vec<u8> = (0..dims.iter().product::<u32>())
        .map(|i| {
            let (x, y, z) = (i % 24, i / 24 % 20, i / 480);
            let d =
                ((x as f32 - 11.5).powi(2) + (y as f32 - 9.5).powi(2) + (z as f32 - 7.5).powi(2))
                    .sqrt();
            (255.0 * (1.0 - d / 14.0).clamp(0.0, 1.0)) as u8
        })
        .collect();
    std::fs::write(&volume_path, &samples).unwrap();
    let exe = compile(&lib, "render", &dir);
    let rgba_path = dir.join("frame.rgba");
    let depth_path = dir.join("frame.depth");
    let out = run(
        &exe,
        &[
            volume_path.to_str().unwrap(),
            "120",
            "96",
            rgba_path.to_str().unwrap(),
            depth_path.to_str().unwrap(),
        ],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("validation silent"), "{stdout}");

    let ctx = isocast::Context::new(&ContextOptions {
        validation: false,
        device: std::env::var("ISOCAST_DEVICE").ok(),
    })
    .unwrap();
    let mut renderer = Renderer::new(&ctx).unwrap();
    let volume = isocast::volume::load(&volume_path, &Default::default(), None).unwrap();
    renderer.set_volume(&volume).unwrap();
    // examples/c/render.c: iso 128, Parker/10, central4 normals, framing camera at 35°.
    let settings = RenderSettings {
        width: 120,
        height: 96,
        iso: 128.0,
        method: isocast::Method::Parker,
        bisections: 10,
        normals: isocast::Normals::Central4,
        ..Default::default()
    };
    let frame = renderer
        .render(&Camera::framing_volume(&volume, 35.0), &settings)
        .unwrap();
    let rgba = std::fs::read(&rgba_path).unwrap();
    assert_eq!(rgba.len(), frame.rgba.len());
    assert!(
        rgba == frame.rgba,
        "the C host's RGBA differs from render's"
    );
    let depth: Vec<f32> = std::fs::read(&depth_path)
        .unwrap()
        .chunks_exact(4)
        .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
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
/// device's limit) returns the expected status and a message, and never crashes; 200
/// create/destroy cycles leave the resident set flat (examples/c/bad_input.c checks it
/// and prints its figures).
#[test]
fn bad_input_gets_status_codes_and_no_leak() {
    let Some(lib) = library_dir() else { return };
    let dir = common::scratch_dir("capi-bad");
    let exe = compile(&lib, "bad_input", &dir);
    let out = run(&exe, &[dir.join("missing.nrrd").to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("all checks passed"), "{stdout}");
    std::fs::remove_dir_all(&dir).ok();
}
