//! Reliability under load: threads, determinism, timeouts, and interrupts (leaks and
//! bounded host memory: tests/memory.rs, a binary of their own).

mod common;

use std::sync::Arc;
use std::time::Duration;

use common::Validated;
use isocast::{Builtin, Camera, Error, Method, RenderSettings, Renderer};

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

/// SIGINT in the middle of an orbit: the process stops with an error that says it was
/// interrupted, at least one frame was written before it, every file it left is a
/// complete PNG, and no temporary file remains.
///
/// SIGINT is sent only once the first frame is in place (outputs are renamed into place
/// whole, so existing means complete), with a generous wait for a slow, loaded machine.
#[test]
fn an_interrupted_orbit_leaves_no_partial_files() {
    let dir = common::scratch_dir("sigint");
    let frames = 400;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_isocast"))
        .args(["render", "--builtin", "sphere", "--iso", "0", "--orbit"])
        .arg(frames.to_string())
        .args(["--width", "300", "--height", "300", "--out"])
        .arg(dir.join("turn.png"))
        .env_remove("ISOCAST_VALIDATION")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Drain stderr on a thread so a full pipe never blocks the child.
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut text).ok();
        text
    });
    let first = dir.join("turn_0000.png");
    let started = std::time::Instant::now();
    while !first.exists() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "isocast exited ({status}) before writing a frame: {}",
                reader.join().unwrap()
            );
        }
        if started.elapsed() > Duration::from_secs(600) {
            child.kill().ok();
            panic!("no frame written within 600 s");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // The shell's built-in kill, so the test needs no procps.
    let sent = std::process::Command::new("sh")
        .args(["-c", &format!("kill -INT {}", child.id())])
        .status()
        .unwrap();
    assert!(sent.success(), "kill -INT failed");
    let status = child.wait().unwrap();
    let stderr = reader.join().unwrap();
    assert!(
        !status.success(),
        "the interrupted orbit must fail: {stderr}"
    );
    assert!(
        stderr.contains("interrupted"),
        "no interrupt message in: {stderr}"
    );
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.is_empty(), "no frame was written");
    assert!(names.len() < frames, "the orbit was not interrupted");
    for name in &names {
        assert!(!name.contains("partial"), "temporary file left: {name}");
        assert!(
            name.starts_with("turn_") && name.ends_with(".png"),
            "unexpected file {name}"
        );
        let image = image::open(dir.join(name))
            .unwrap_or_else(|e| panic!("{name} is not a complete PNG: {e}"))
            .to_rgba8();
        assert_eq!(image.dimensions(), (300, 300), "{name}");
    }
    // Frames are written in order: the ones left are turn_0000 .. turn_{n-1}.
    for i in 0..names.len() {
        let name = format!("turn_{i:04}.png");
        assert!(names.contains(&name), "{name} missing among {names:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
