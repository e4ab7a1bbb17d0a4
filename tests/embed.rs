//! The embedding path: a host application's own device, queue, images and command
//! buffer, with isocast recorded in between, matches `Renderer::render` exactly.

#[path = "../examples/embed.rs"]
#[allow(dead_code)]
mod embed;

mod common;

use std::sync::Mutex;

use isocast::{
    Builtin, Camera, Method, RenderSettings, Renderer, Surface, Surfaces, VolumeOptions,
};

/// The host counts validation messages in one static list: one host at a time.
static HOST: Mutex<()> = Mutex::new(());

#[test]
fn recording_into_a_host_command_buffer_matches_render() {
    let _host = HOST.lock().unwrap_or_else(|p| p.into_inner());
    let builtin = Builtin::Torus;
    let volume = builtin.volume();
    let camera = Camera::framing(volume.extent());
    // The last: the composite kernel (one transparent surface, crossed in and out).
    let transparent = Surfaces::new(&[Surface {
        iso: builtin.default_iso(),
        color: [0.3, 0.6, 0.9],
        opacity: 0.5,
    }])
    .unwrap();
    // A cut through the torus's middle, capped and not (the composite kernel).
    let centre = glam::Vec3::from(volume.extent()) * 0.5;
    let cut = |caps| {
        let plane =
            isocast::ClipPlane::new([0.3, 1.0, 0.2], glam::Vec3::new(0.3, 1.0, 0.2).dot(centre));
        isocast::Clip::new(&[plane], None, caps).unwrap()
    };
    for (method, surfaces, clip) in [
        (Method::Neubauer, Surfaces::default(), isocast::Clip::none()),
        (Method::Parker, Surfaces::default(), isocast::Clip::none()),
        (Method::Parker, transparent, isocast::Clip::none()),
        (Method::Neubauer, Surfaces::default(), cut(true)),
        (Method::Parker, Surfaces::default(), cut(false)),
    ] {
        let settings = RenderSettings {
            width: 160,
            height: 120,
            iso: builtin.default_iso(),
            method,
            surfaces,
            clip,
            ..Default::default()
        };
        let host = embed::run(builtin, &camera, &settings).unwrap();
        assert!(
            host.validation_messages.is_empty(),
            "validation: {:?}",
            host.validation_messages
        );
        assert!(host.gpu_ms.is_some_and(|ms| ms > 0.0));

        let v = common::Validated::new();
        let mut renderer = Renderer::new(v.ctx()).unwrap();
        renderer.set_volume(&volume).unwrap();
        let frame = renderer.render(&camera, &settings).unwrap();
        drop(renderer);
        v.finish();
        assert_eq!(frame.depth.len(), host.depth.len());
        for (i, (a, b)) in frame.depth.iter().zip(&host.depth).enumerate() {
            assert!(
                a == b || (a.is_infinite() && b.is_infinite()),
                "{method:?}: depth differs at pixel {i}: {a} vs {b}"
            );
        }
        assert_eq!(frame.rgba, host.rgba, "{method:?}: colour differs");
        assert!(frame.hit_count() > 1000);
    }
}

/// Bricked volumes on a host's device (bufferDeviceAddress enabled by the host): the
/// recorded frame equals `render` of the same bricks on isocast's own device.
#[test]
fn recording_a_bricked_volume_matches_render() {
    let _host = HOST.lock().unwrap_or_else(|p| p.into_inner());
    let builtin = Builtin::Torus;
    let volume = builtin.volume();
    let camera = Camera::framing(volume.extent());
    let options = VolumeOptions {
        brick_cells: Some(8),
        ..Default::default()
    };
    let transparent = Surfaces::new(&[Surface {
        iso: builtin.default_iso(),
        color: [0.3, 0.6, 0.9],
        opacity: 0.5,
    }])
    .unwrap();
    for (method, surfaces, skipping) in [
        (Method::Neubauer, Surfaces::default(), true),
        (Method::Parker, Surfaces::default(), false),
        (Method::Parker, transparent, true),
    ] {
        let settings = RenderSettings {
            width: 96,
            height: 72,
            iso: builtin.default_iso(),
            method,
            surfaces,
            skipping,
            ..Default::default()
        };
        let host = embed::run_with(builtin, &options, &camera, &settings).unwrap();
        assert!(
            host.validation_messages.is_empty(),
            "validation: {:?}",
            host.validation_messages
        );

        let v = common::Validated::new();
        let mut renderer = Renderer::new(v.ctx()).unwrap();
        let stats = renderer.set_volume_with(&volume, &options).unwrap();
        assert!(stats.bricks.is_some_and(|b| b.count() > 1));
        let frame = renderer.render(&camera, &settings).unwrap();
        drop(renderer);
        v.finish();
        for (i, (a, b)) in frame.depth.iter().zip(&host.depth).enumerate() {
            assert!(
                a == b || (a.is_infinite() && b.is_infinite()),
                "{method:?} bricked: depth differs at pixel {i}: {a} vs {b}"
            );
        }
        assert_eq!(frame.rgba, host.rgba, "{method:?} bricked: colour differs");
        assert!(frame.hit_count() > 500);
    }
}

#[test]
fn a_host_that_fails_midway_still_destroys_everything_it_made() {
    let _host = HOST.lock().unwrap_or_else(|p| p.into_inner());
    let builtin = Builtin::Sphere;
    let volume = builtin.volume();
    // `record` refuses counters: the error comes after the host made its instance, device,
    // images, readback buffer, command pool and fence, and isocast its renderer.
    let settings = RenderSettings {
        width: 32,
        height: 24,
        iso: builtin.default_iso(),
        counters: true,
        ..Default::default()
    };
    let result = embed::run(builtin, &Camera::framing(volume.extent()), &settings);
    let error = result.err().expect("recording with counters is refused");
    assert!(error.to_string().contains("counters"), "{error:#}");
    // The layer reports every object still alive when its device or instance goes.
    let messages = embed::last_validation_messages();
    assert!(messages.is_empty(), "validation: {messages:?}");
}
