//! Bad input gets a clear one-line error and exit status 1, never a panic.

mod cli_run;
mod common;

use std::io::Write;
use std::process::Command;

use cli_run::isocast;

/// A clear error: exit 1, no panic, `expected` in it, at most two lines.
fn assert_error(args: &[&str], expected: &str) {
    cli_run::assert_error(args, &[expected], 0..=2);
}

fn write(dir: &std::path::Path, name: &str, bytes: &[u8]) -> String {
    let path = dir.join(name);
    std::fs::File::create(&path)
        .unwrap()
        .write_all(bytes)
        .unwrap();
    path.display().to_string()
}

#[test]
fn bad_files_are_refused_with_the_reason() {
    let dir = common::scratch_dir("cli-errors-files");
    let out = dir.join("out.png").display().to_string();
    assert_error(
        &[
            "render",
            "--volume",
            "/nonexistent/volume.raw",
            "--out",
            &out,
        ],
        "/nonexistent/volume.raw",
    );
    assert_error(
        &[
            "render",
            "--volume",
            &dir.display().to_string(),
            "--dims",
            "2,2,2",
            "--out",
            &out,
        ],
        "not a regular file",
    );
    let short = write(&dir, "short.raw", &[0; 7]);
    assert_error(
        &[
            "render", "--volume", &short, "--dims", "2,2,2", "--type", "u8", "--out", &out,
        ],
        "the file has 7",
    );
    assert_error(
        &[
            "render", "--volume", &short, "--dims", "0,2,2", "--out", &out,
        ],
        "zero",
    );
    assert_error(
        &[
            "render", "--volume", &short, "--dims", "2,2,2", "--type", "u64", "--out", &out,
        ],
        "unknown voxel type",
    );
    // An axis over maxImageDimension3D is bricked now (tests/bricks.rs); a brick size
    // that is no power of two is still refused.
    let big = write(&dir, "big_5000x2x2_uint8.raw", &vec![7u8; 20_000]);
    assert_error(
        &[
            "render",
            "--volume",
            &big,
            "--brick-cells",
            "6",
            "--out",
            &out,
        ],
        "power of two",
    );
    let mut gz = b"NRRD0004\ntype: uchar\nsizes: 4 4 4\nencoding: gzip\n\n".to_vec();
    gz.extend_from_slice(&[0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 3, 1, 2]);
    let truncated = write(&dir, "truncated.nrrd", &gz);
    assert_error(&["render", "--volume", &truncated, "--out", &out], "gzip");
    let malformed = write(
        &dir,
        "malformed.nrrd",
        b"NRRD0004\ntype uchar\nsizes: 2 2 2\n\n\0\0\0\0\0\0\0\0",
    );
    assert_error(
        &["render", "--volume", &malformed, "--out", &out],
        "malformed NRRD header line",
    );
    assert_error(&["info", &malformed], "malformed NRRD header line");
    assert!(
        !dir.join("out.png").exists(),
        "no output may be written on error"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_settings_and_cameras_are_refused() {
    let dir = common::scratch_dir("cli-errors-settings");
    let out = dir.join("out.png").display().to_string();
    let r = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["render", "--builtin", "sphere", "--out", &out]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let seven_clips: Vec<&str> = ["--clip", "1,0,0,30"].repeat(7);
    let cases: [(&[&str], &str); 28] = [
        (&["--clip", "1,0,0"], "is not a plane NX,NY,NZ,D"),
        (&["--clip", "0,0,0,1"], "zero normal"),
        (&seven_clips, "at most 6"),
        (&["--crop", "0,0,0,1,1"], "six numbers"),
        (&["--crop", "0,0,0,1,-1,1"], "X0 < X1"),
        (&["--caps", "maybe"], "possible values: on, off"),
        (&["--pick", "10,500"], "outside the 500x500 image"),
        (&["--surface", "abc"], "is not an iso value"),
        (
            &["--surface", "0:1,0,0:0"],
            "opacity \"0\" must be a number in (0, 1]",
        ),
        (&["--surface", "0:1,0:0.5"], "three comma-separated numbers"),
        (&["--surface", "0:1,0,0:0.5:7"], "too many parts"),
        (
            &[
                "--surface",
                "1",
                "--surface",
                "2",
                "--surface",
                "3",
                "--surface",
                "4",
                "--surface",
                "5",
                "--surface",
                "6",
                "--surface",
                "7",
                "--surface",
                "8",
                "--surface",
                "9",
            ],
            "over the maximum of 8",
        ),
        (&["--iso", "NaN"], "not a finite number"),
        (
            &["--eye", "31.5,31.5,120", "--look-at", "31.5,31.5,31.5"],
            "parallel",
        ),
        (&["--eye", "5,5,5", "--look-at", "5,5,5"], "same point"),
        (&["--width", "0"], "zero side"),
        (
            &["--width", "40000", "--height", "1"],
            "over the device limit",
        ),
        (&["--fov", "0"], "field of view"),
        (&["--fov", "180"], "field of view"),
        (&["--bisections", "5000"], "over the maximum of 1000"),
        (
            &["--method", "secant"],
            "possible values: midpoint, neubauer, neubauer-soft, parker",
        ),
        (&["--normals", "sobel"], "possible values: central2"),
        (&["--skipping", "maybe"], "possible values: on, off"),
        (&["--diffuse", "2,0,0"], "components in [0, 1]"),
        (&["--background", "0,0,0"], "four numbers r,g,b,a"),
        (&["--workgroup", "8"], "expected WxH"),
        (&["--eye", "1,2"], "three comma-separated numbers"),
        (&["--no-such-flag"], "unexpected argument '--no-such-flag'"),
    ];
    for (extra, expected) in cases {
        let args = r(extra);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_error(&refs, expected);
    }
    assert_error(
        &["bench", "--quick", "--datasets", "sphere", "--passes", "0"],
        "--passes must be at least 1",
    );
    let bmp = dir.join("x.bmp").display().to_string();
    assert_error(
        &["render", "--builtin", "sphere", "--out", &bmp],
        "not supported",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_iso_value_outside_the_data_warns_and_still_renders() {
    let dir = common::scratch_dir("cli-iso-range");
    let out = dir.join("out.png");
    let o = isocast(&[
        "render",
        "--builtin",
        "bucky",
        "--iso",
        "1000",
        "--width",
        "32",
        "--height",
        "32",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(
        o.stderr.contains("outside the volume's range"),
        "{}",
        o.stderr
    );
    assert!(out.exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn help_shows_the_library_defaults() {
    let out = Command::new(env!("CARGO_BIN_EXE_isocast"))
        .args(["render", "--help"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let d = isocast::RenderSettings::default();
    for expected in [
        format!("[default: {}]", d.method.name()),
        format!("[default: {}]", d.bisections),
        format!("[default: {}]", d.normals.name()),
        "[default: corners]".to_string(),
        "[default: on]".to_string(),
        "[default: headlight]".to_string(),
        format!("[default: {}x{}]", d.workgroup[0], d.workgroup[1]),
        format!(
            "[default: {},{},{}]",
            d.diffuse[0], d.diffuse[1], d.diffuse[2]
        ),
        format!("[default: {}]", d.width),
        "[default: 0,0,1]".to_string(),
        "[default: 40]".to_string(),
        "[default: little]".to_string(),
    ] {
        assert!(text.contains(&expected), "{expected} not in: {text}");
    }
}

#[test]
fn every_subcommand_has_help_with_an_example() {
    for sub in ["render", "accuracy", "bench", "info", "devices"] {
        let out = Command::new(env!("CARGO_BIN_EXE_isocast"))
            .args([sub, "--help"])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && text.contains("Example:"),
            "{sub} --help: {text}"
        );
    }
}
