//! What the command line writes: the depth and normals files (`.npy`, `.exr`) and the
//! PNG hold the values of the frame the library renders with the same flags; the
//! rendering flags (`--normals gradient`, `--tolerance`, `--secant-finish`) reach the
//! kernel; a raw file renders; `info` reports what was written and an Otsu threshold
//! between a volume's two levels; bench records carry the commit.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::Validated;
use glam::Vec3;
use isocast::{Builtin, Camera, Method, Normals, RenderSettings, Renderer};

fn isocast(args: &[String]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_isocast"))
        .args(args)
        .env_remove("ISOCAST_VALIDATION")
        .output()
        .expect("running isocast");
    assert!(
        out.status.success(),
        "isocast {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// A parsed `.npy`: its dtype descriptor, shape and little-endian f32 values.
struct Npy {
    descr: String,
    fortran: bool,
    shape: Vec<usize>,
    values: Vec<f32>,
}

/// Reads a version 1.0 `.npy` file, checking its framing: magic, header length, the
/// 64-byte alignment of the data and the data's size.
fn read_npy(path: &Path) -> Npy {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x93NUMPY\x01\x00",
        "{}: magic",
        path.display()
    );
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!(
        (10 + len) % 64,
        0,
        "{}: data not 64-byte aligned",
        path.display()
    );
    let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
    assert!(header.ends_with('\n'));
    let field = |key: &str| {
        let start = header.find(&format!("'{key}': ")).unwrap() + key.len() + 4;
        &header[start..]
    };
    let descr = field("descr").split('\'').nth(1).unwrap().to_string();
    let fortran = field("fortran_order").starts_with("True");
    let shape_text = field("shape");
    let shape: Vec<usize> = shape_text[1..shape_text.find(')').unwrap()]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
        .collect();
    let data = &bytes[10 + len..];
    assert_eq!(
        data.len(),
        shape.iter().product::<usize>() * 4,
        "{}: data size",
        path.display()
    );
    let values = data
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    Npy {
        descr,
        fortran,
        shape,
        values,
    }
}

/// The channels of an OpenEXR file's header: name and pixel type (0 uint, 1 half, 2 float).
fn exr_channels(bytes: &[u8]) -> Vec<(String, i32)> {
    assert_eq!(&bytes[..4], &[0x76, 0x2f, 0x31, 0x01], "EXR magic");
    let key = b"channels\0chlist\0";
    let at = bytes
        .windows(key.len())
        .position(|w| w == key)
        .expect("a channels attribute")
        + key.len();
    let size = i32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    let mut list = &bytes[at + 4..at + 4 + size];
    let mut channels = Vec::new();
    while list[0] != 0 {
        let end = list.iter().position(|&b| b == 0).unwrap();
        let name = String::from_utf8_lossy(&list[..end]).into_owned();
        let pixel_type = i32::from_le_bytes(list[end + 1..end + 5].try_into().unwrap());
        channels.push((name, pixel_type));
        list = &list[end + 1 + 16..];
    }
    channels
}

const W: u32 = 64;
const H: u32 = 48;

fn camera() -> Camera {
    Camera {
        eye: Vec3::new(110.0, -40.0, 70.0),
        look_at: Vec3::splat(31.5),
        up: Vec3::Z,
        fov_y_deg: 45.0,
    }
}

fn bits(values: &[f32]) -> Vec<u32> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// For each flag set: `isocast render` writes a PNG, a depth `.npy` and a normals `.npy`
/// (and a depth `.exr`) holding exactly the frame the library renders with those
/// settings; and each flag's frame differs from the default's, so the flag reached the
/// kernel.
#[test]
fn render_outputs_hold_the_frame_of_the_same_settings() {
    let dir = common::scratch_dir("cli-outputs");
    let v = Validated::new();
    let volume = Builtin::Sphere.volume();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&volume).unwrap();
    let camera = camera();
    let base = RenderSettings {
        width: W,
        height: H,
        iso: 0.0,
        method: Method::Parker,
        bisections: 8,
        output_normals: true,
        ..Default::default()
    };
    let cases: [(&str, &[&str], RenderSettings); 4] = [
        ("default", &[], base),
        (
            "gradient",
            &["--normals", "gradient"],
            RenderSettings {
                normals: Normals::Gradient,
                ..base
            },
        ),
        (
            "tolerance",
            &["--tolerance", "0.05"],
            RenderSettings {
                tolerance: 0.05,
                ..base
            },
        ),
        (
            "secant",
            &["--secant-finish"],
            RenderSettings {
                secant_finish: true,
                ..base
            },
        ),
    ];
    let default_frame = renderer.render(&camera, &base).unwrap();
    for (name, flags, settings) in cases {
        let frame = renderer.render(&camera, &settings).unwrap();
        let path = |ext: &str| dir.join(format!("{name}.{ext}"));
        let depth_exr = dir.join(format!("{name}-depth.exr"));
        let mut args = strings(&[
            "render",
            "--builtin",
            "sphere",
            "--eye",
            "110,-40,70",
            "--look-at",
            "31.5,31.5,31.5",
            "--up",
            "0,0,1",
            "--fov",
            "45",
            "--iso",
            "0",
            "--method",
            "parker",
            "--bisections",
            "8",
            "--width",
            "64",
            "--height",
            "48",
        ]);
        args.extend(strings(flags));
        for (flag, p) in [
            ("--out", path("png")),
            ("--depth", path("depth.npy")),
            ("--normals-out", path("normals.npy")),
        ] {
            args.push(flag.into());
            args.push(p.display().to_string());
        }
        isocast(&args);
        // The same again with the depth as EXR (one --depth per run).
        let mut exr_args = args.clone();
        let at = exr_args.iter().position(|a| a == "--depth").unwrap();
        exr_args[at + 1] = depth_exr.display().to_string();
        exr_args.push("--force".into());
        isocast(&exr_args);

        let depth = read_npy(&path("depth.npy"));
        assert_eq!(depth.descr, "<f4", "{name}: depth dtype");
        assert!(!depth.fortran);
        assert_eq!(depth.shape, [H as usize, W as usize], "{name}: depth shape");
        assert_eq!(
            bits(&depth.values),
            bits(&frame.depth),
            "{name}: depth values"
        );
        let normals = read_npy(&path("normals.npy"));
        assert_eq!(normals.descr, "<f4", "{name}: normals dtype");
        assert_eq!(
            normals.shape,
            [H as usize, W as usize, 3],
            "{name}: normals shape"
        );
        let expected: Vec<f32> = frame
            .normals
            .as_ref()
            .unwrap()
            .iter()
            .flatten()
            .copied()
            .collect();
        assert_eq!(
            bits(&normals.values),
            bits(&expected),
            "{name}: normal values"
        );

        let exr_bytes = std::fs::read(&depth_exr).unwrap();
        let channels = exr_channels(&exr_bytes);
        assert!(!channels.is_empty());
        assert!(
            channels.iter().all(|(_, t)| *t == 2),
            "{name}: EXR channels not float32: {channels:?}"
        );
        let exr = image::open(&depth_exr).unwrap().into_rgb32f();
        assert_eq!(exr.dimensions(), (W, H), "{name}: EXR size");
        for (i, px) in exr.pixels().enumerate() {
            let d = frame.depth[i];
            assert!(
                px.0.iter().all(|c| c.to_bits() == d.to_bits()),
                "{name}: EXR pixel {i} is {:?}, the frame's depth {d}",
                px.0
            );
        }
        let png = image::open(path("png")).unwrap().into_rgba8();
        assert_eq!(png.dimensions(), (W, H));
        assert_eq!(png.as_raw(), &frame.rgba, "{name}: PNG pixels");

        if name != "default" {
            let changed =
                frame.depth != default_frame.depth || frame.normals != default_frame.normals;
            assert!(changed, "{name}: {flags:?} changed nothing");
        }
        assert!(
            frame.hit_count() > 200,
            "{name}: {} hits",
            frame.hit_count()
        );
    }
    drop(renderer);
    v.finish();
    std::fs::remove_dir_all(&dir).ok();
}

/// A raw file named NAME_XxYxZ_TYPE.raw renders from the command line: the JSON record
/// names its dims, and the hits and pixels are the library's on the samples written (an
/// off-centre ball in a box of unequal sides, so a wrong order or shape shows).
#[test]
fn a_raw_file_renders_from_the_command_line() {
    let dir = common::scratch_dir("cli-raw");
    let dims = [32u32, 28, 24];
    let samples: Vec<u8> = (0..dims[0] * dims[1] * dims[2])
        .map(|i| {
            let p = glam::Vec3::new(
                (i % dims[0]) as f32,
                (i / dims[0] % dims[1]) as f32,
                (i / (dims[0] * dims[1])) as f32,
            );
            let d = p.distance(glam::Vec3::new(11.0, 15.0, 9.0));
            (255.0 - d * 12.0).clamp(0.0, 255.0) as u8
        })
        .collect();
    let ball = isocast::Volume::new(
        "ball",
        dims,
        [1.0; 3],
        isocast::VoxelData::U8(samples.clone()),
    )
    .unwrap();
    let file = dir.join("ball_32x28x24_uint8.raw");
    std::fs::write(&file, &samples).unwrap();
    let out = dir.join("ball.png");
    let o = isocast(&strings(&[
        "render",
        "--volume",
        &file.display().to_string(),
        "--iso",
        "128",
        "--width",
        "48",
        "--height",
        "48",
        "--json",
        "--out",
        &out.display().to_string(),
    ]));
    let record: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(record["dims"], serde_json::json!([32, 28, 24]));
    assert_eq!(record["volume"], "ball_32x28x24_uint8");
    let v = Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    renderer.set_volume(&ball).unwrap();
    let frame = renderer
        .render(
            &Camera::orbit(ball.extent(), -60.0, 25.0, 40.0),
            &RenderSettings {
                width: 48,
                height: 48,
                iso: 128.0,
                ..Default::default()
            },
        )
        .unwrap();
    assert!(frame.hit_count() > 100, "{} hits", frame.hit_count());
    assert_eq!(
        record["frames"][0]["hits"].as_u64(),
        Some(frame.hit_count() as u64)
    );
    assert_eq!(
        image::open(&out).unwrap().into_rgba8().as_raw(),
        &frame.rgba
    );
    drop(renderer);
    v.finish();
    std::fs::remove_dir_all(&dir).ok();
}

/// `isocast info` on a volume of two noisy levels (30 ± 4 outside, 180 ± 4 in a central
/// block): dims, type, range and histogram are those written, and the suggested iso
/// value (Otsu) lies between the two levels. Big-endian u16 data read with `--endian
/// big` reports the range written.
#[test]
fn info_reports_the_volume_and_an_otsu_threshold_between_two_levels() {
    let dir = common::scratch_dir("cli-info");
    let n = 16u32;
    let mut noise = 12345u32;
    let samples: Vec<u8> = (0..n * n * n)
        .map(|i| {
            let (x, y, z) = (i % n, i / n % n, i / (n * n));
            noise = noise.wrapping_mul(1_103_515_245).wrapping_add(12345);
            let jitter = (noise >> 16) % 9;
            let inside = [x, y, z].iter().all(|&c| (4..12).contains(&c));
            (if inside { 176 } else { 26 } + jitter) as u8
        })
        .collect();
    let (low_max, high_min) = (34.0, 176.0);
    let file = dir.join("levels_16x16x16_uint8.raw");
    std::fs::write(&file, &samples).unwrap();
    let o = isocast(&strings(&["info", &file.display().to_string(), "--json"]));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["dims"], serde_json::json!([16, 16, 16]));
    assert_eq!(info["type"], "u8");
    let (lo, hi) = (
        f64::from(*samples.iter().min().unwrap()),
        f64::from(*samples.iter().max().unwrap()),
    );
    assert_eq!(info["min"].as_f64(), Some(lo));
    assert_eq!(info["max"].as_f64(), Some(hi));
    let total: u64 = info["histogram"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .sum();
    assert_eq!(total, u64::from(n * n * n));
    let iso = info["suggested_iso"].as_f64().unwrap();
    assert!(
        iso > low_max && iso < high_min,
        "suggested iso {iso} is not between the levels ({low_max}, {high_min})"
    );
    let text = isocast(&strings(&["info", &file.display().to_string()]));
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains(&format!("suggested iso {iso:.2}")),
        "text output: {text}"
    );

    let wide: Vec<u16> = samples.iter().map(|&s| u16::from(s) * 300 + 7).collect();
    let big: Vec<u8> = wide.iter().flat_map(|s| s.to_be_bytes()).collect();
    let file = dir.join("wide.raw");
    std::fs::write(&file, big).unwrap();
    let o = isocast(&strings(&[
        "info",
        &file.display().to_string(),
        "--dims",
        "16,16,16",
        "--type",
        "u16",
        "--endian",
        "big",
        "--json",
    ]));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["type"], "u16");
    assert_eq!(
        info["min"].as_f64(),
        Some(f64::from(*wide.iter().min().unwrap()))
    );
    assert_eq!(
        info["max"].as_f64(),
        Some(f64::from(*wide.iter().max().unwrap()))
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Every record of `isocast bench --json` carries the commit it was measured on (a
/// 40-digit hash, or "unknown" outside a git checkout) and whether the tree was dirty;
/// outside a checkout both are unknown.
#[test]
fn bench_records_carry_the_commit() {
    let dir = common::scratch_dir("cli-bench-commit");
    let json = dir.join("bench.json");
    isocast(&strings(&[
        "bench",
        "--datasets",
        "sphere",
        "--methods",
        "midpoint",
        "--skipping",
        "on",
        "--size",
        "16x16",
        "--cameras",
        "1",
        "--repeats",
        "1",
        "--no-accuracy",
        "--json",
        &json.display().to_string(),
    ]));
    let records: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let records = records.as_array().unwrap();
    assert!(!records.is_empty());
    for r in records {
        let commit = r["commit"].as_str().expect("a commit string");
        assert!(
            commit == "unknown"
                || (commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit())),
            "commit '{commit}'"
        );
        let dirty = r.get("dirty").expect("a dirty field");
        assert!(dirty.is_boolean() || (dirty.is_null() && commit == "unknown"));
    }
    let outside = isocast::bench::provenance::of_checkout(&dir);
    assert_eq!(outside.commit, "unknown");
    assert_eq!(outside.dirty, None);
    let here = isocast::bench::provenance::of_checkout(Path::new(env!("CARGO_MANIFEST_DIR")));
    let head = Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"])
        .output();
    if let Some(head) = head.ok().filter(|h| h.status.success()) {
        // Built from a git checkout: the records name a commit, not "unknown".
        assert_eq!(here.commit, String::from_utf8_lossy(&head.stdout).trim());
        assert!(here.dirty.is_some());
        for r in records {
            assert_ne!(r["commit"], "unknown", "a record built in a checkout");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `--surface` renders several surfaces, and the JSON record lists them in order, with
/// the defaults filled in (the --diffuse colour, opacity 1).
#[test]
fn several_surfaces_from_the_command_line() {
    let dir = common::scratch_dir("cli-surfaces");
    let out = dir.join("two.png").display().to_string();
    let o = isocast(&strings(&[
        "render",
        "--builtin",
        "sphere",
        "--surface",
        "-4:0.2,0.4,0.8:0.5",
        "--surface",
        "2",
        "--width",
        "48",
        "--height",
        "40",
        "--out",
        &out,
        "--json",
    ]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let record: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let surfaces = record["surfaces"].as_array().unwrap();
    assert_eq!(surfaces.len(), 2);
    assert_eq!(surfaces[0]["iso"], serde_json::json!(-4.0));
    assert_eq!(surfaces[0]["opacity"], serde_json::json!(0.5));
    assert_eq!(surfaces[1]["opacity"], serde_json::json!(1.0));
    let diffuse = isocast::RenderSettings::default().diffuse;
    let colour: Vec<f32> = surfaces[1]["color"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(colour, diffuse.to_vec());
    assert!(record["frames"][0]["hits"].as_u64().unwrap() > 0);
    std::fs::remove_dir_all(&dir).ok();
}

/// `--clip`, `--crop` and `--pick`: the record lists the cut, and the pick lies on the
/// kept side with the frame's depth.
#[test]
fn clipping_and_picking_from_the_command_line() {
    let dir = common::scratch_dir("cli-clip");
    let out = dir.join("cut.png").display().to_string();
    let depth = dir.join("cut.npy").display().to_string();
    let o = isocast(&strings(&[
        "render",
        "--builtin",
        "sphere",
        "--clip",
        "1,0,0,31.5",
        "--crop",
        "-1,-1,-1,70,70,40",
        "--width",
        "48",
        "--height",
        "40",
        "--out",
        &out,
        "--depth",
        &depth,
        "--pick",
        "24,20",
        "--json",
    ]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let record: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        record["clip_planes"][0]["normal"],
        serde_json::json!([1.0, 0.0, 0.0])
    );
    assert_eq!(record["clip_planes"][0]["offset"], serde_json::json!(31.5));
    assert_eq!(record["crop"]["hi"], serde_json::json!([70.0, 70.0, 40.0]));
    assert_eq!(record["caps"], serde_json::json!(true));
    let pick = &record["frames"][0]["pick"];
    let kind = pick["hit"]["kind"].as_str().unwrap();
    assert!(kind == "surface" || kind == "cap", "{pick}");
    let x = pick["position"][0].as_f64().unwrap();
    assert!(x <= 31.5 + 1e-4, "{pick}");
    let frame_depth = read_npy(Path::new(&depth));
    let d = frame_depth.values[20 * 48 + 24];
    assert_eq!(pick["depth"].as_f64().unwrap() as f32, d, "{pick}");
    // Without --json the pick is the one line on stdout.
    let o = isocast(&strings(&[
        "render",
        "--builtin",
        "sphere",
        "--clip",
        "1,0,0,31.5",
        "--width",
        "48",
        "--height",
        "40",
        "--out",
        &out,
        "--force",
        "--pick",
        "0,0",
    ]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        line.is_null() || line["pixel"] == serde_json::json!([0, 0]),
        "{line}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// What a newcomer types: `info --volume FILE` says what `info FILE` says; a negative
/// iso value is `--iso -0.5`; and `isocast info FILE | head -1` (stdout's reader going
/// away) ends quietly, successfully and without a panic, for the subcommands that print
/// on stdout (info, devices, render --json, accuracy; bench prints through the same
/// writer).
#[test]
fn info_takes_volume_negative_isos_parse_and_a_closed_pipe_ends_quietly() {
    let dir = common::scratch_dir("cli-newcomer");
    let file = dir.join("ramp_8x8x8_uint8.raw");
    std::fs::write(
        &file,
        (0..512u32).map(|i| (i % 200) as u8).collect::<Vec<_>>(),
    )
    .unwrap();
    let path = file.display().to_string();
    let positional = isocast(&strings(&["info", &path, "--json"]));
    let flag = isocast(&strings(&["info", "--volume", &path, "--json"]));
    assert_eq!(positional.stdout, flag.stdout);

    // The torus's field is negative inside: iso -0.5 must parse as a value.
    let png = dir.join("negative.png");
    let negative = strings(&[
        "render",
        "--builtin",
        "torus",
        "--iso",
        "-0.5",
        "--width",
        "32",
        "--height",
        "24",
        "--out",
    ]);
    let mut args = negative.clone();
    args.push(png.display().to_string());
    isocast(&args);
    assert!(png.exists());

    // A reader that has gone away: every write to stdout fails with EPIPE (Rust's
    // runtime ignores SIGPIPE), as `| head` does once it has its lines.
    let json_png = dir.join("piped.png").display().to_string();
    let commands: [Vec<String>; 5] = [
        strings(&["info", &path]),
        strings(&["info", &path, "--json"]),
        strings(&["devices"]),
        strings(&[
            "render",
            "--builtin",
            "sphere",
            "--width",
            "24",
            "--height",
            "16",
            "--json",
            "--out",
            &json_png,
        ]),
        strings(&[
            "accuracy",
            "--builtin",
            "sphere",
            "--width",
            "24",
            "--height",
            "16",
        ]),
    ];
    for args in commands {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_isocast"))
            .args(&args)
            .env_remove("ISOCAST_VALIDATION")
            .stdout(writer)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success() && !stderr.contains("panicked"),
            "isocast {args:?} with its reader gone: {:?}, stderr: {stderr}",
            out.status
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
