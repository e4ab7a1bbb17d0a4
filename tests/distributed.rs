//! `isocast render --distributed` under `mpirun` (feature `mpi`): for 1 to 4 ranks, the
//! composited image and depth equal the single-process render byte for byte (the same
//! bricks, filtered in software), and a rank that fails ends the job with one message.
//! Skipped where `mpirun` is missing, unless ISOCAST_MPI_TEST=required (`make test`).

mod common;
mod writers;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// How long one `mpirun` may take before the test calls it a hang.
const MPIRUN_TIMEOUT_S: &str = "300";

fn mpirun_available() -> bool {
    let found = Command::new("mpirun").arg("--version").output().is_ok();
    if !found && std::env::var("ISOCAST_MPI_TEST").as_deref() == Ok("required") {
        panic!("mpirun is required here (ISOCAST_MPI_TEST=required): install openmpi-bin");
    }
    if !found {
        eprintln!("skipping the MPI tests: mpirun is not installed");
    }
    found
}

fn isocast() -> &'static str {
    env!("CARGO_BIN_EXE_isocast")
}

/// `isocast args` in one process, validation on.
fn single(args: &[String]) -> Output {
    Command::new(isocast())
        .args(args)
        .env("ISOCAST_VALIDATION", "1")
        .output()
        .expect("running isocast")
}

/// `mpirun -np ranks isocast render --distributed args`, validation on in every rank,
/// under a timeout (a hang fails the test instead of stalling it).
fn distributed(ranks: usize, args: &[String]) -> Output {
    let mut command = Command::new("timeout");
    command.args([MPIRUN_TIMEOUT_S, "mpirun"]);
    command.args(mpirun_flags());
    command.args([
        "-np",
        &ranks.to_string(),
        "-x",
        "ISOCAST_VALIDATION=1",
        isocast(),
    ]);
    command.arg("render").arg("--distributed").args(args);
    command.output().expect("running mpirun")
}

/// Root may run Open MPI only when asked; ranks beyond the cores are allowed.
fn mpirun_flags() -> Vec<&'static str> {
    vec![
        "--allow-run-as-root",
        "--oversubscribe",
        "--bind-to",
        "none",
    ]
}

fn assert_ran(out: &Output, what: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{what}: {:?}\n{stderr}", out.status);
    assert!(!stderr.contains("validation"), "{what}: {stderr}");
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// Renders `args` to `dir/NAME-TAG.png` and `.npy` in one process (`ranks` None) or
/// on `ranks` ranks; returns the two files' bytes.
fn render_files(
    dir: &Path,
    name: &str,
    tag: &str,
    ranks: Option<usize>,
    args: &[String],
) -> (Vec<u8>, Vec<u8>) {
    let png = dir.join(format!("{name}-{tag}.png"));
    let npy = dir.join(format!("{name}-{tag}.npy"));
    let mut all = args.to_vec();
    all.extend(strings(&[
        "--out",
        png.to_str().unwrap(),
        "--depth",
        npy.to_str().unwrap(),
    ]));
    let out = match ranks {
        None => single(&[strings(&["render"]), all].concat()),
        Some(n) => distributed(n, &all),
    };
    assert_ran(&out, &format!("{name}: {tag}"));
    (std::fs::read(&png).unwrap(), std::fs::read(&npy).unwrap())
}

/// Renders `args` in one process and on 1..=4 ranks; the PNG and depth files must be
/// the same bytes.
fn check_all_rank_counts(dir: &Path, name: &str, args: &[String]) {
    let (png, npy) = render_files(dir, name, "single", None, args);
    let depth_hits = npy
        .chunks_exact(4)
        .filter(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]).is_finite())
        .count();
    assert!(
        depth_hits > 100,
        "{name}: only {depth_hits} pixels hit; the case tests little"
    );
    for ranks in 1..=4 {
        let (their_png, their_npy) =
            render_files(dir, name, &format!("np{ranks}"), Some(ranks), args);
        assert!(
            their_png == png,
            "{name}: {ranks} ranks: the image differs from one process's"
        );
        assert!(
            their_npy == npy,
            "{name}: {ranks} ranks: the depth differs from one process's"
        );
    }
}

/// Renders transparent surfaces in one process and on 1..=4 ranks: the depth files must
/// be the same bytes, the images within 1/255 per channel (the kernel's stop at opacity
/// 0.995 cannot be carried across ranks, and the ranks' colours are composited in f32).
fn check_transparent_rank_counts(dir: &Path, name: &str, args: &[String]) {
    check_rank_counts_within(dir, name, args, 1);
}

/// Renders `args` in one process and on 1..=4 ranks: the depth files must be the same
/// bytes, the images within `bound`/255 per channel.
fn check_rank_counts_within(dir: &Path, name: &str, args: &[String], bound: u8) {
    let decode = |png: &[u8]| image::load_from_memory(png).unwrap().to_rgba8().into_raw();
    let (png, npy) = render_files(dir, name, "single", None, args);
    let image = decode(&png);
    for ranks in 1..=4 {
        let (their_png, their_npy) =
            render_files(dir, name, &format!("np{ranks}"), Some(ranks), args);
        assert!(
            their_npy == npy,
            "{name}: {ranks} ranks: the depth differs from one process's"
        );
        let worst = image
            .iter()
            .zip(&decode(&their_png))
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap_or(0);
        assert!(
            worst <= bound,
            "{name}: {ranks} ranks: a channel differs by {worst}/255 (bound {bound})"
        );
    }
}

/// The noise volume of the in-process tests as a little-endian u16 raw file.
fn noise_file(dir: &Path, dims: [u32; 3]) -> PathBuf {
    let volume = common::noise(dims);
    let isocast::VoxelData::U16(samples) = &volume.data else {
        unreachable!("noise is u16")
    };
    let bytes: Vec<u8> = samples.iter().flat_map(|v| v.to_le_bytes()).collect();
    let path = dir.join("noise.raw");
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn distributed_renders_equal_one_process_byte_for_byte() {
    if !mpirun_available() {
        return;
    }
    let dir = common::scratch_dir("distributed");
    let size = ["--width", "96", "--height", "80"];
    // Bucky: bricks of 8 split it through cells where the surface crosses.
    let mut bucky = strings(&["--builtin", "bucky", "--brick-cells", "8"]);
    bucky.extend(strings(&size));
    check_all_rank_counts(&dir, "bucky", &bucky);
    // Bucky, camera inside the volume, Parker with gradient normals.
    let mut inside = bucky.clone();
    inside.extend(strings(&[
        "--eye",
        "10,14,16",
        "--look-at",
        "40,30,20",
        "--method",
        "parker",
        "--normals",
        "gradient",
    ]));
    check_all_rank_counts(&dir, "bucky-inside", &inside);
    // The same with each central-difference normal scheme: against the whole volume in
    // bricks (filtered in software, as parts are) the same bytes.
    for normals in ["central2", "central4"] {
        let mut args = inside.clone();
        let at = args.iter().position(|a| a == "gradient").unwrap();
        args[at] = normals.into();
        check_all_rank_counts(&dir, &format!("bucky-inside-{normals}"), &args);
    }
    // Against the whole volume as one hardware-filtered image (what one process renders
    // by default): the depth is the same bytes, central differences' colours within the
    // README's bound of 2/255 (they sample the filtered volume).
    let one_image: Vec<String> = inside
        .iter()
        .filter(|a| *a != "--brick-cells" && *a != "8")
        .cloned()
        .map(|a| {
            if a == "gradient" {
                "central2".into()
            } else {
                a
            }
        })
        .collect();
    check_rank_counts_within(&dir, "bucky-one-image-central2", &one_image, 2);
    // Two opaque surfaces (the compositing kernel), the inner one seen through an uncapped
    // oblique cut.
    let mut nested = bucky.clone();
    nested.extend(strings(&[
        "--surface",
        "60:0.9,0.3,0.2",
        "--surface",
        "140",
        "--clip=-0.6,-0.8,0,-22",
        "--caps",
        "off",
    ]));
    check_all_rank_counts(&dir, "bucky-surfaces-cut", &nested);
    // A transparent outer surface over an opaque inner one: composited in view order.
    let mut transparent = bucky.clone();
    transparent.extend(strings(&[
        "--surface",
        "60:0.3,0.6,0.9:0.4",
        "--surface",
        "140",
    ]));
    check_transparent_rank_counts(&dir, "bucky-transparent", &transparent);
    // An oblique, mirrored world grid (NRRD space directions): parts split the index
    // grid, the camera is in world (patient) coordinates.
    let turn = glam::DMat3::from_rotation_z(0.4) * glam::DMat3::from_rotation_x(0.6);
    let axes = turn
        * glam::DMat3::from_diagonal(glam::DVec3::new(1.0, 1.0, -1.0))
        * glam::DMat3::from_diagonal(glam::DVec3::new(0.9, 1.2, 1.6));
    let dims = [33u32, 29, 25];
    let mut samples = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = glam::DVec3::new(f64::from(i), f64::from(j), f64::from(k));
                let d = (p - glam::DVec3::new(15.0, 13.0, 11.0)).length();
                let ripple = 3.0 * (0.7 * p.x).sin() * (0.5 * p.y).cos();
                samples.push((1000.0 - 90.0 * (d + ripple)) as i16);
            }
        }
    }
    let grid = writers::Grid {
        dims,
        samples,
        origin: glam::DVec3::new(-30.5, 12.25, 48.0),
        axes,
    };
    let oblique = writers::nrrd(&dir, &grid);
    let mut oblique_args = strings(&[
        "--volume",
        oblique.to_str().unwrap(),
        "--iso",
        "0",
        "--brick-cells",
        "8",
    ]);
    oblique_args.extend(strings(&size));
    check_all_rank_counts(&dir, "oblique-world", &oblique_args);
    // White noise (a surface in nearly every cell), from a raw file every rank reads its
    // bricks of; the eye inside, where rays start in the object (caps), across parts.
    let dims = [37, 29, 23];
    let noise = noise_file(&dir, dims);
    let mut noise_args = strings(&[
        "--volume",
        noise.to_str().unwrap(),
        "--dims",
        "37,29,23",
        "--type",
        "u16",
        "--iso",
        "30000",
        "--brick-cells",
        "4",
    ]);
    noise_args.extend(strings(&size));
    check_all_rank_counts(&dir, "noise", &noise_args);
    let mut noise_inside = noise_args.clone();
    noise_inside.extend(strings(&[
        "--eye",
        "18,14,11",
        "--look-at",
        "0,0,0",
        "--fov",
        "80",
    ]));
    check_all_rank_counts(&dir, "noise-inside", &noise_inside);
    // A real CT where present.
    let bonsai = Path::new("../shared/datasets/bonsai_256x256x256_uint8.raw");
    if bonsai.exists() {
        let args = strings(&[
            "--volume",
            bonsai.to_str().unwrap(),
            "--iso",
            "40",
            "--brick-cells",
            "32",
            "--width",
            "128",
            "--height",
            "128",
        ]);
        check_all_rank_counts(&dir, "bonsai", &args);
    }
}

#[test]
fn a_rank_that_fails_ends_the_job_with_one_message_from_rank_0() {
    if !mpirun_available() {
        return;
    }
    let dir = common::scratch_dir("distributed-failure");
    let out = dir.join("never.png");
    // Rank 1 of 3 is given a file that does not exist (an MPMD launch: one command per
    // rank group).
    let common_args = [
        "render",
        "--distributed",
        "--width",
        "32",
        "--height",
        "32",
        "--out",
        out.to_str().unwrap(),
    ];
    let mut command = Command::new("timeout");
    command
        .args([MPIRUN_TIMEOUT_S, "mpirun"])
        .args(mpirun_flags());
    command
        .args(["-np", "1", isocast()])
        .args(common_args)
        .args(["--builtin", "sphere"]);
    command.arg(":");
    command
        .args(["-np", "1", isocast()])
        .args(common_args)
        .args(["--volume", "/nonexistent/part.nrrd"]);
    command.arg(":");
    command
        .args(["-np", "1", isocast()])
        .args(common_args)
        .args(["--builtin", "sphere"]);
    let result = command.output().expect("running mpirun");
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_ne!(result.status.code(), Some(124), "the job hung: {stderr}");
    assert!(!result.status.success(), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let reports: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(reports.len(), 1, "one message, from rank 0: {stderr}");
    assert!(
        reports[0].contains("rank 1:") && reports[0].contains("/nonexistent/part.nrrd"),
        "{stderr}"
    );
    assert!(!out.exists(), "rank 0 wrote an image of a failed job");
    // Ranks given different image sizes stop before exchanging frames.
    let mut command = Command::new("timeout");
    command
        .args([MPIRUN_TIMEOUT_S, "mpirun"])
        .args(mpirun_flags());
    let sized = |width: &'static str| {
        let out = out.to_str().unwrap().to_string();
        [
            "render",
            "--distributed",
            "--builtin",
            "sphere",
            "--height",
            "32",
            "--width",
            width,
        ]
        .map(String::from)
        .into_iter()
        .chain(["--out".to_string(), out])
        .collect::<Vec<String>>()
    };
    command
        .args(["-np", "2", isocast()])
        .args(sized("32"))
        .arg(":");
    command.args(["-np", "1", isocast()]).args(sized("33"));
    let result = command.output().expect("running mpirun");
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_ne!(result.status.code(), Some(124), "the job hung: {stderr}");
    assert!(!result.status.success(), "{stderr}");
    let reports: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(reports.len(), 1, "one message, from rank 0: {stderr}");
    assert!(reports[0].contains("ranks disagree"), "{stderr}");
    assert!(!out.exists(), "rank 0 wrote an image of a failed job");
}

/// Each rank reads only its part of a raw file: the slices and rows its bricks (and their
/// neighbours) hold: for 2 ranks (a z cut) under 3/4 of the file each, for 4 (z and y
/// cuts) under half.
#[test]
fn each_rank_reads_only_its_part_of_the_file() {
    if !mpirun_available() {
        return;
    }
    let dir = common::scratch_dir("distributed-reads");
    let n = 128usize;
    let bytes: Vec<u8> = (0..n * n * n)
        .map(|i| ((i % n) * 7 + (i / n % n) * 13 + (i / (n * n)) * 29) as u8)
        .collect();
    let path = dir.join("ramp_128x128x128_uint8.raw");
    std::fs::write(&path, &bytes).unwrap();
    for (ranks, limit) in [(2, 0.75), (4, 0.5)] {
        let out = dir.join(format!("ramp-{ranks}.png"));
        let args = strings(&[
            "--volume",
            path.to_str().unwrap(),
            "--iso",
            "128",
            "--brick-cells",
            "16",
            "--width",
            "32",
            "--height",
            "32",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ]);
        let run = distributed(ranks, &args);
        assert_ran(&run, &format!("{ranks} ranks, --json"));
        let record: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        let read: Vec<u64> = record["parts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["file_bytes_read"].as_u64().unwrap())
            .collect();
        assert_eq!(read.len(), ranks);
        let most = (bytes.len() as f64 * limit) as u64;
        assert!(
            read.iter().all(|&b| b > 0 && b < most),
            "{ranks} ranks read {read:?} bytes of a {}-byte file (limit {most})",
            bytes.len()
        );
    }
}
