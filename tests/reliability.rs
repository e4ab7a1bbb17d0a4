//! Reliability under load: no leaks, bounded host memory, threads, determinism,
//! timeouts, and interrupts.

mod common;

use std::sync::Arc;
use std::time::Duration;

use common::Validated;
use isocast::{Builtin, Camera, Error, Method, RenderSettings, Renderer, Volume, VoxelData};

/// Held by the tests that measure this process's resident memory, so that one's
/// allocations do not show up in the other's figures (tests run on two threads).
static MEMORY_MEASURED: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn ramp(n: u32) -> Volume {
    let data = (0..n * n * n)
        .map(|i| ((i % n) as f32 - n as f32 / 2.0).abs() + (i / (n * n)) as f32 * 0.5)
        .collect();
    Volume::new("ramp", [n; 3], [1.0; 3], VoxelData::F32(data)).unwrap()
}

/// 200 create/upload/render/destroy cycles: validation (its object tracker included)
/// reports nothing at teardown, and resident memory stops growing: after the first 20
/// cycles (driver caches warm) it grows by less than 24 MiB over the next 180.
#[test]
fn two_hundred_renderer_cycles_leak_nothing() {
    let _alone = MEMORY_MEASURED.lock().unwrap_or_else(|e| e.into_inner());
    let v = Validated::new();
    let settings = RenderSettings {
        width: 48,
        height: 32,
        iso: 4.0,
        bisections: 2,
        ..Default::default()
    };
    let mut warm = 0;
    for cycle in 0..200u32 {
        let volume = ramp(8 + cycle % 9);
        let mut renderer = Renderer::new(v.ctx()).unwrap();
        renderer.set_volume(&volume).unwrap();
        let frame = renderer
            .render(&Camera::framing(volume.extent()), &settings)
            .unwrap();
        assert!(frame.hit_count() > 0);
        drop(renderer);
        if cycle == 19 {
            warm = rss_kib();
        }
    }
    let grown = rss_kib().saturating_sub(warm);
    eprintln!("RSS grew {grown} KiB over cycles 20..200");
    assert!(grown < 24 * 1024, "RSS grew {grown} KiB");
    v.finish();
}

/// Renderers on three threads share one context and produce the single-thread images.
/// `Context` is `Send + Sync` (an `Arc` of the device; queue and allocator are behind
/// mutexes); a `Renderer` is `Send` and used by one thread at a time (`&mut self`).
#[test]
fn renderers_on_threads_sharing_a_context_match_one_thread() {
    let v = Validated::new();
    let ctx = v.ctx().clone();
    let volume = Arc::new(Builtin::Torus.volume());
    let jobs: Vec<(Method, Camera)> = (0..3)
        .map(|i| {
            (
                [Method::Neubauer, Method::Parker, Method::Midpoint][i],
                Camera::orbit(volume.extent(), 40.0 * i as f32, 30.0, 40.0),
            )
        })
        .collect();
    let settings = RenderSettings {
        width: 96,
        height: 64,
        iso: 0.0,
        ..Default::default()
    };
    let serial: Vec<Vec<u8>> = jobs
        .iter()
        .map(|(m, c)| {
            let mut r = Renderer::new(&ctx).unwrap();
            r.set_volume(&volume).unwrap();
            r.render(
                c,
                &RenderSettings {
                    method: *m,
                    ..settings
                },
            )
            .unwrap()
            .rgba
        })
        .collect();
    let handles: Vec<_> = jobs
        .iter()
        .cloned()
        .map(|(m, c)| {
            let ctx = ctx.clone();
            let volume = volume.clone();
            std::thread::spawn(move || {
                let mut r = Renderer::new(&ctx).unwrap();
                r.set_volume(&volume).unwrap();
                (0..3)
                    .map(|_| {
                        r.render(
                            &c,
                            &RenderSettings {
                                method: m,
                                ..settings
                            },
                        )
                        .unwrap()
                        .rgba
                    })
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    for (handle, expected) in handles.into_iter().zip(&serial) {
        for image in handle.join().unwrap() {
            assert_eq!(&image, expected);
        }
    }
    drop(ctx);
    v.finish();
}

fn _assert_thread_safety() {
    fn send_sync<T: Send + Sync>() {}
    fn send<T: Send>() {}
    send_sync::<isocast::Context>();
    send::<Renderer>();
}

#[test]
fn the_same_inputs_render_the_same_bytes() {
    let v = Validated::new();
    let volume = Builtin::MarschnerLobb.volume();
    let camera = Camera::framing(volume.extent());
    let settings = RenderSettings {
        width: 120,
        height: 90,
        iso: 0.5,
        method: Method::Parker,
        bisections: 10,
        ..Default::default()
    };
    let mut a = Renderer::new(v.ctx()).unwrap();
    a.set_volume(&volume).unwrap();
    let first = a.render(&camera, &settings).unwrap();
    let again = a.render(&camera, &settings).unwrap();
    let mut b = Renderer::new(v.ctx()).unwrap();
    b.set_volume(&volume).unwrap();
    let other = b.render(&camera, &settings).unwrap();
    assert_eq!(first.rgba, again.rgba);
    assert_eq!(first.rgba, other.rgba);
    assert!(first
        .depth
        .iter()
        .zip(&other.depth)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    drop((a, b));
    v.finish();
}

/// A wait past its timeout is `Error::Timeout`; the renderer stays usable, and dropping
/// it with work in flight waits for that work (validation would report destroying
/// objects in use).
#[test]
fn a_timed_out_frame_is_an_error_and_the_renderer_recovers() {
    let v = Validated::new();
    let volume = Builtin::Sphere.volume();
    let camera = Camera::framing(volume.extent());
    let heavy = RenderSettings {
        width: 1200,
        height: 1200,
        iso: 0.0,
        method: Method::Neubauer,
        bisections: 200,
        skipping: false,
        ..Default::default()
    };
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    renderer
        .render(
            &camera,
            &RenderSettings {
                width: 16,
                height: 16,
                ..heavy
            },
        )
        .unwrap();
    renderer.set_timeout(Duration::from_nanos(1));
    match renderer.render(&camera, &heavy) {
        Err(Error::Timeout(d)) => assert_eq!(d, Duration::from_nanos(1)),
        other => panic!("expected a timeout, got {:?}", other.map(|f| f.gpu_time)),
    }
    renderer.set_timeout(Duration::from_secs(120));
    let frame = renderer
        .render(
            &camera,
            &RenderSettings {
                width: 64,
                height: 64,
                ..heavy
            },
        )
        .unwrap();
    assert!(frame.hit_count() > 0);
    // Leave a frame in flight and drop the renderer at once.
    renderer.set_timeout(Duration::from_nanos(1));
    assert!(matches!(
        renderer.render(&camera, &heavy),
        Err(Error::Timeout(_))
    ));
    drop(renderer);
    v.finish();
}

/// SIGINT in the middle of an orbit: the process stops with an error, every file it
/// left is a complete PNG, and no temporary file remains.
#[test]
fn an_interrupted_orbit_leaves_no_partial_files() {
    let dir = common::scratch_dir("sigint");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_isocast"))
        .args([
            "render",
            "--builtin",
            "sphere",
            "--iso",
            "0",
            "--orbit",
            "400",
            "--width",
            "300",
            "--height",
            "300",
            "--out",
        ])
        .arg(dir.join("turn.png"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while !dir.join("turn_0001.png").exists() && started.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    // The shell's built-in kill, so the test needs no procps.
    std::process::Command::new("sh")
        .args(["-c", &format!("kill -INT {}", child.id())])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the interrupted orbit must fail");
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.len() < 400, "the orbit was not interrupted");
    for name in &names {
        assert!(!name.contains("partial"), "temporary file left: {name}");
        let bytes = std::fs::read(dir.join(name)).unwrap();
        assert!(
            image::load_from_memory(&bytes).is_ok(),
            "{name} is not a complete PNG"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn peak_rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// A 128 MiB volume is streamed through the bounded staging buffer: the peak resident
/// memory of the upload is the device objects (on lavapipe device memory is host memory)
/// plus at most one staging buffer, not a second copy of the volume.
#[test]
fn a_large_upload_streams_through_bounded_staging() {
    let _alone = MEMORY_MEASURED.lock().unwrap_or_else(|e| e.into_inner());
    let v = Validated::new();
    let dims = [512u32, 512, 256];
    let samples = dims.iter().map(|&d| d as usize).product::<usize>();
    let data: Vec<u16> = (0..samples).map(|i| (i % 4093) as u16).collect();
    let volume = Volume::new("large", dims, [1.0; 3], VoxelData::U16(data)).unwrap();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    // Reset the peak to the current resident size (Linux: write 5 to clear_refs).
    let resettable = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let before = if resettable {
        peak_rss_kib()
    } else {
        rss_kib()
    };
    let stats = renderer.set_volume(&volume).unwrap();
    let peak = if resettable {
        peak_rss_kib()
    } else {
        rss_kib()
    };
    let device_bytes = stats.image_bytes + stats.cell_range_bytes + stats.macro_bytes;
    let grown = (peak.saturating_sub(before)) * 1024;
    let bound = device_bytes + isocast::vk::STAGING_BYTES + (48 << 20);
    eprintln!(
        "volume {} MiB: peak RSS grew {} MiB; device objects {} MiB + staging {} MiB (bound {} MiB)",
        (samples * 2) >> 20,
        grown >> 20,
        device_bytes >> 20,
        isocast::vk::STAGING_BYTES >> 20,
        bound >> 20
    );
    assert!(grown <= bound, "upload peak {grown} bytes over {bound}");
    // Past maxStorageBufferRange the per-cell level is left out, and rendering still works.
    let frame = renderer
        .render(
            &Camera::framing(volume.extent()),
            &RenderSettings {
                width: 64,
                height: 64,
                iso: 2000.0,
                ..Default::default()
            },
        )
        .unwrap();
    assert!(frame.hit_count() > 0);
    drop(renderer);
    drop(volume);
    v.finish();
}
