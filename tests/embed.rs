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

/// Frames in flight never wait: with three frames pending at once, the iso value and the
/// rays' octants change on every frame (each a new skip level and a new per-cell map
/// section), and every frame still equals `render` of the same frame, with validation
/// (synchronization included) silent.
#[test]
fn three_frames_in_flight_with_the_iso_value_and_octant_changing_every_frame() {
    let _host = HOST.lock().unwrap_or_else(|p| p.into_inner());
    let builtin = Builtin::Torus;
    let volume = builtin.volume();
    let extent = volume.extent();
    let transparent = |iso| {
        Surfaces::new(&[
            Surface {
                iso: iso - 2.0,
                color: [0.3, 0.6, 0.9],
                opacity: 0.4,
            },
            Surface {
                iso,
                color: [0.9, 0.6, 0.3],
                opacity: 1.0,
            },
        ])
        .unwrap()
    };
    // Eyes in turn in every octant about the volume's centre, each frame another iso value.
    let frames: Vec<(Camera, RenderSettings)> = (0..10)
        .map(|i| {
            let azimuth = 45.0 + 90.0 * (i % 4) as f32;
            let elevation = if i % 3 == 1 { -35.0 } else { 35.0 };
            let camera = Camera::orbit(extent, azimuth, elevation, 40.0);
            let iso = -2.0 + 0.55 * i as f32;
            let settings = RenderSettings {
                width: 96,
                height: 72,
                iso,
                method: if i % 2 == 0 {
                    Method::Neubauer
                } else {
                    Method::Parker
                },
                surfaces: if i % 5 == 4 {
                    transparent(iso)
                } else {
                    Surfaces::default()
                },
                ..Default::default()
            };
            (camera, settings)
        })
        .collect();
    let octants: std::collections::HashSet<u8> = frames
        .iter()
        .map(|(c, s)| c.basis(s.width, s.height).unwrap().ray_octants())
        .collect();
    assert!(octants.len() >= 4, "the cameras cover {octants:?}");
    for options in [
        VolumeOptions::default(),
        VolumeOptions {
            brick_cells: Some(8),
            ..Default::default()
        },
    ] {
        let host = embed::run_in_flight(builtin, &options, &frames, 3).unwrap();
        let v = common::Validated::new();
        let mut renderer = Renderer::new(v.ctx()).unwrap();
        renderer.set_volume_with(&volume, &options).unwrap();
        for (i, ((camera, settings), host)) in frames.iter().zip(&host).enumerate() {
            assert!(
                host.validation_messages.is_empty(),
                "validation: {:?}",
                host.validation_messages
            );
            let frame = renderer.render(camera, settings).unwrap();
            for (p, (a, b)) in frame.depth.iter().zip(&host.depth).enumerate() {
                assert!(
                    a == b || (a.is_infinite() && b.is_infinite()),
                    "frame {i} ({options:?}): depth differs at pixel {p}: {a} vs {b}"
                );
            }
            assert_eq!(frame.rgba, host.rgba, "frame {i} ({options:?}): colour");
            assert!(frame.hit_count() > 300, "frame {i} shows the torus");
        }
        drop(renderer);
        v.finish();
    }
}

/// Transparent surfaces over the host's own colour: isocast's premultiplied colour
/// (`HostTarget::premultiplied`) composited over the host's cleared image by
/// `DepthCompositor::record_over_host` gives `render`'s image with the host's colour as
/// the background, within 1/255 (both round once), and `render`'s depth exactly.
#[test]
fn transparent_surfaces_composite_over_the_hosts_colour() {
    let _host = HOST.lock().unwrap_or_else(|p| p.into_inner());
    let builtin = Builtin::Torus;
    let volume = builtin.volume();
    let camera = Camera::framing(volume.extent());
    let surfaces = Surfaces::new(&[
        Surface {
            iso: -1.5,
            color: [0.3, 0.6, 0.9],
            opacity: 0.35,
        },
        Surface {
            iso: 1.0,
            color: [0.9, 0.7, 0.2],
            opacity: 0.6,
        },
    ])
    .unwrap();
    let settings = RenderSettings {
        width: 120,
        height: 90,
        iso: builtin.default_iso(),
        surfaces,
        output_premultiplied: true,
        ..Default::default()
    };
    let frames = [(camera, settings), (camera, settings)];
    let host = embed::run_in_flight(builtin, &VolumeOptions::default(), &frames, 2).unwrap();
    assert!(
        host[0].validation_messages.is_empty(),
        "validation: {:?}",
        host[0].validation_messages
    );
    let v = common::Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    // The host clears its image to magenta (examples/embed.rs).
    let expected = renderer
        .render(
            &camera,
            &RenderSettings {
                background: [1.0, 0.0, 1.0, 1.0],
                output_premultiplied: false,
                ..settings
            },
        )
        .unwrap();
    drop(renderer);
    v.finish();
    let see_through = expected
        .rgba
        .chunks_exact(4)
        .filter(|p| p[0] > 40 && p[2] > 40 && p[1] < 200)
        .count();
    assert!(
        see_through > 500,
        "only {see_through} pixels show the host's colour"
    );
    for frame in &host {
        for (i, (a, b)) in expected.depth.iter().zip(&frame.depth).enumerate() {
            assert!(
                a == b || (a.is_infinite() && b.is_infinite()),
                "depth differs at pixel {i}: {a} vs {b}"
            );
        }
        let worst = expected
            .rgba
            .iter()
            .zip(&frame.rgba)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        assert!(worst <= 1, "a channel differs by {worst}/255");
    }
}
