//! Time series load step by step with the samples that were written: 4D NIfTI-1 (plain
//! and gzipped), 4D NRRD (raw and gzip), a numbered NRRD sequence given as a pattern
//! (sorted naturally) and a multi-phase DICOM series; bad series are refused with a
//! one-line message naming the problem. Every file is written here: an analytic sphere
//! field f = R - |p - c(t)| whose centre moves along x with the step. Rendered, every step
//! is its still volume's bytes (union and per-step levels, read ahead or not) and within
//! 1e-4 voxel of the float64 reference; the command line renders one step or all.

mod common;
#[cfg(feature = "dicom")]
mod writers;

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::DVec3;
use isocast::volume::{load, RawOptions};
use isocast::{TimeSeries, Volume, VoxelData, VoxelType};

const DIMS: [u32; 3] = [24, 20, 16];
const STEPS: u32 = 4;
const SPACING: [f32; 3] = [0.5, 0.75, 1.25];
const RADIUS: f64 = 5.0;

/// The field at index (i, j, k) of step t.
fn field(t: u32, i: u32, j: u32, k: u32) -> f32 {
    let centre = DVec3::new(6.0 + 3.0 * f64::from(t), 10.0, 8.0);
    (RADIUS - (DVec3::new(f64::from(i), f64::from(j), f64::from(k)) - centre).length()) as f32
}

fn step_samples(t: u32, dims: [u32; 3]) -> Vec<f32> {
    let mut v = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                v.push(field(t, i, j, k));
            }
        }
    }
    v
}

fn le(samples: &[f32]) -> Vec<u8> {
    samples.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(bytes).unwrap();
    gz.finish().unwrap()
}

/// A little-endian NIfTI-1 of `steps` f32 volumes (dim[0] = 4), 40 ms apart.
fn nifti_4d(path: &Path, steps: u32, gz: bool) {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    let dim = [
        4i16,
        DIMS[0] as i16,
        DIMS[1] as i16,
        DIMS[2] as i16,
        steps as i16,
        1,
        1,
        1,
    ];
    for (i, d) in dim.iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&16i16.to_le_bytes()); // float32
    h[72..74].copy_from_slice(&32i16.to_le_bytes()); // bitpix
    let pixdim = [1.0f32, SPACING[0], SPACING[1], SPACING[2], 40.0];
    for (i, p) in pixdim.iter().enumerate() {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&p.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[112..116].copy_from_slice(&1f32.to_le_bytes()); // scl_slope: identity
    h[123] = 2 | 16; // xyzt_units: mm, ms
    h[344..348].copy_from_slice(b"n+1\0");
    for t in 0..steps {
        h.extend(le(&step_samples(t, DIMS)));
    }
    std::fs::write(path, if gz { gzip(&h) } else { h }).unwrap();
}

/// An attached NRRD of `sizes` (3 or 4 axes), raw or gzip, placed at (1, 2, 3) LPS.
fn nrrd(path: &Path, sizes: &[u32], spacing: [f32; 3], gz: bool, payload: &[f32]) {
    let four = sizes.len() == 4;
    let header = format!(
        "NRRD0004\ntype: float\ndimension: {}\nsizes: {}\nkinds: domain domain domain{}\nendian: little\nencoding: {}\nspace: left-posterior-superior\nspace directions: ({},0,0) (0,{},0) (0,0,{}){}\nspace origin: (1,2,3)\n\n",
        sizes.len(),
        sizes.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(" "),
        if four { " time" } else { "" },
        if gz { "gzip" } else { "raw" },
        spacing[0],
        spacing[1],
        spacing[2],
        if four { " none" } else { "" },
    );
    let mut bytes = header.into_bytes();
    let data = le(payload);
    bytes.extend(if gz { gzip(&data) } else { data });
    std::fs::write(path, bytes).unwrap();
}

fn nrrd_4d(path: &Path, steps: u32, gz: bool) {
    let payload: Vec<f32> = (0..steps).flat_map(|t| step_samples(t, DIMS)).collect();
    let sizes = [DIMS[0], DIMS[1], DIMS[2], steps];
    nrrd(path, &sizes, SPACING, gz, &payload);
}

/// Asserts that `v` holds step `t` of the field.
fn assert_step(v: &Volume, t: u32) {
    assert_eq!(v.dims, DIMS);
    assert_eq!(v.voxel_type(), VoxelType::F32);
    for k in 0..DIMS[2] {
        for j in 0..DIMS[1] {
            for i in 0..DIMS[0] {
                let want = f64::from(field(t, i, j, k));
                assert_eq!(v.value(i, j, k), want, "{} at ({i}, {j}, {k})", v.name);
            }
        }
    }
}

/// The error of `result`, which must be one line containing each of `expected`.
fn refused<T: std::fmt::Debug>(result: isocast::Result<T>, expected: &[&str]) -> String {
    let message = result.unwrap_err().to_string();
    assert!(!message.contains('\n'), "more than one line: {message}");
    for e in expected {
        assert!(message.contains(e), "'{message}' does not say '{e}'");
    }
    message
}

fn open(path: &Path) -> isocast::Result<TimeSeries> {
    TimeSeries::open(path, &RawOptions::default(), None)
}

#[test]
fn four_d_nifti_steps_hold_the_field_plain_and_gzipped() {
    let dir = common::scratch_dir("series-nifti");
    for (file, gz) in [("moving.nii", false), ("moving.nii.gz", true)] {
        let path = dir.join(file);
        nifti_4d(&path, STEPS, gz);
        let series = open(&path).unwrap();
        assert_eq!(series.len(), STEPS as usize);
        assert_eq!(series.name(), "moving");
        assert_eq!(series.dims(), DIMS);
        assert_eq!(series.spacing(), SPACING);
        assert_eq!(series.voxel_type(), VoxelType::F32);
        assert_eq!(series.step_seconds(), Some(0.04));
        assert_eq!(series.step_label(3), "t=3");
        // Later steps first: a gzip stream is read from its start for each.
        for t in (0..STEPS).rev() {
            let v = series.step(t as usize).unwrap();
            assert_eq!(v.name, format!("moving_t{t}"));
            assert_eq!(&v.world, series.world());
            assert_step(&v, t);
        }
        refused(series.step(4), &["no step 4"]);
        refused(
            load(&path, &RawOptions::default(), None),
            &["time series of 4 steps", "--time"],
        );
    }
    // Streamed: the step's bytes stay in the file, at its offset.
    let streaming = RawOptions {
        stream: true,
        ..Default::default()
    };
    let series = TimeSeries::open(&dir.join("moving.nii"), &streaming, None).unwrap();
    let v = series.step(2).unwrap();
    assert!(matches!(v.data, VoxelData::File(_)));
    assert_step(&v, 2);
}

#[test]
fn four_d_nrrd_steps_hold_the_field_raw_and_gzip() {
    let dir = common::scratch_dir("series-nrrd");
    for (file, gz) in [("beat.nrrd", false), ("beat_gz.nrrd", true)] {
        let path = dir.join(file);
        nrrd_4d(&path, STEPS, gz);
        let series = open(&path).unwrap();
        assert_eq!(series.len(), STEPS as usize);
        assert_eq!(series.spacing(), SPACING);
        assert_eq!(series.world().origin, DVec3::new(1.0, 2.0, 3.0));
        for t in 0..STEPS {
            let v = series.step(t as usize).unwrap();
            assert_eq!(v.world.origin, DVec3::new(1.0, 2.0, 3.0));
            assert_step(&v, t);
        }
        refused(
            load(&path, &RawOptions::default(), None),
            &["time series of 4 steps", "--time"],
        );
    }
}

/// step_1.nrrd … step_10.nrrd, file n holding step n − 1 of the field.
fn sequence(dir: &Path, numbers: impl IntoIterator<Item = u32>) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    for n in numbers {
        let path = dir.join(format!("step_{n}.nrrd"));
        nrrd(&path, &DIMS, SPACING, false, &step_samples(n - 1, DIMS));
    }
    dir.join("step_*.nrrd")
}

#[test]
fn a_numbered_sequence_sorts_naturally() {
    let dir = common::scratch_dir("series-sequence");
    let pattern = sequence(&dir, 1..=10);
    std::fs::write(dir.join("notes.txt"), "not a step").unwrap();
    let series = open(&pattern).unwrap();
    assert_eq!(series.len(), 10);
    assert_eq!(series.name(), "step");
    assert_eq!(series.step_label(1), "step_2.nrrd");
    assert_eq!(series.step_label(9), "step_10.nrrd");
    for t in [0u32, 1, 9] {
        let v = series.step(t as usize).unwrap();
        assert_eq!(v.name, format!("step_t{t}"));
        assert_step(&v, t);
    }
    // `?` is one character: step_1 … step_9 only.
    assert_eq!(open(&dir.join("step_?.nrrd")).unwrap().len(), 9);
    // A single 3D file is a series of one, keeping its name.
    let one = open(&dir.join("step_3.nrrd")).unwrap();
    assert_eq!(one.len(), 1);
    assert_eq!(one.step(0).unwrap().name, "step_3");
}

#[test]
fn bad_series_are_refused_with_one_line() {
    let dir = common::scratch_dir("series-bad");
    // A step of other dimensions.
    let pattern = sequence(&dir.join("dims"), 1..=3);
    let small = [DIMS[0], DIMS[1], DIMS[2] - 1];
    nrrd(
        &dir.join("dims/step_2.nrrd"),
        &small,
        SPACING,
        false,
        &step_samples(1, small),
    );
    refused(open(&pattern), &["step_2.nrrd", "is 24x20x15"]);
    // A step of other spacing.
    let pattern = sequence(&dir.join("spacing"), 1..=3);
    nrrd(
        &dir.join("spacing/step_3.nrrd"),
        &DIMS,
        [0.5, 0.75, 1.0],
        false,
        &step_samples(2, DIMS),
    );
    refused(open(&pattern), &["step_3.nrrd", "placed differently"]);
    // A missing step.
    let gap = sequence(&dir.join("gap"), [1, 2, 3, 5]);
    refused(
        open(&gap),
        &["step 4 is missing (step_3.nrrd to step_5.nrrd)"],
    );
    // 4D files of no steps.
    nifti_4d(&dir.join("empty.nii"), 0, false);
    refused(open(&dir.join("empty.nii")), &["0 time steps"]);
    nrrd_4d(&dir.join("empty.nrrd"), 0, false);
    refused(open(&dir.join("empty.nrrd")), &["0 time steps"]);
    // A 4D file shorter than its steps.
    nifti_4d(&dir.join("short.nii"), 3, false);
    let bytes = std::fs::read(dir.join("short.nii")).unwrap();
    std::fs::write(dir.join("short.nii"), &bytes[..bytes.len() - 4]).unwrap();
    refused(open(&dir.join("short.nii")), &["3 steps", "the file has"]);
    // Claims 4 steps, holds 3.
    let mut claims = bytes.clone();
    claims[48..50].copy_from_slice(&4i16.to_le_bytes());
    std::fs::write(dir.join("claims.nii"), &claims).unwrap();
    refused(open(&dir.join("claims.nii")), &["4 steps", "the file has"]);
    // No match.
    refused(open(&dir.join("nothing_*.nrrd")), &["no files match"]);
    // A 5D NIfTI stays refused.
    let mut five = bytes;
    five[40..42].copy_from_slice(&5i16.to_le_bytes());
    five[50..52].copy_from_slice(&2i16.to_le_bytes());
    std::fs::write(dir.join("five.nii"), &five).unwrap();
    refused(open(&dir.join("five.nii")), &["5 dimensions"]);
}

#[test]
fn volumes_in_memory_must_share_their_grid() {
    let make = |dims: [u32; 3], t: u32| {
        Volume::new("v", dims, SPACING, VoxelData::F32(step_samples(t, dims))).unwrap()
    };
    let series = TimeSeries::from_volumes("mem", vec![make(DIMS, 0), make(DIMS, 1)]).unwrap();
    assert_eq!(series.len(), 2);
    assert_step(&series.step(1).unwrap(), 1);
    assert_eq!(series.step(1).unwrap().name, "mem_t1");
    refused(TimeSeries::from_volumes("none", vec![]), &["no steps"]);
    let other = make([DIMS[0], DIMS[1], 3], 1);
    refused(
        TimeSeries::from_volumes("mixed", vec![make(DIMS, 0), other]),
        &["step 1", "is 24x20x3"],
    );
    let mut moved = make(DIMS, 1);
    let mut world = moved.world;
    world.origin.x += 1.0;
    moved.set_world(world).unwrap();
    refused(
        TimeSeries::from_volumes("moved", vec![make(DIMS, 0), moved]),
        &["placed differently"],
    );
}

#[cfg(feature = "dicom")]
mod dicom {
    use super::*;
    use dicom_core::{DataElement, PrimitiveValue, VR};
    use dicom_dictionary_std::tags;

    /// Adds a temporal position and trigger time to a written slice file.
    fn set_phase(path: &Path, phase: u32, trigger_ms: f64) {
        let mut obj = dicom_object::open_file(path).unwrap();
        obj.put(DataElement::new(
            tags::TEMPORAL_POSITION_IDENTIFIER,
            VR::IS,
            PrimitiveValue::from((phase + 1).to_string()),
        ));
        obj.put(DataElement::new(
            tags::TRIGGER_TIME,
            VR::DS,
            PrimitiveValue::from(trigger_ms.to_string()),
        ));
        obj.write_to_file(path).unwrap();
    }

    fn grid(phase: u32, slices: u32) -> writers::Grid {
        let dims = [6, 5, slices];
        let n = (dims[0] * dims[1] * dims[2]) as i16;
        writers::Grid {
            dims,
            samples: (0..n).map(|i| i + 100 * phase as i16).collect(),
            origin: DVec3::new(-10.0, 5.0, 20.0),
            axes: glam::DMat3::from_diagonal(DVec3::new(0.8, 0.9, 2.0)),
        }
    }

    fn write_phases(dir: &Path, slices: &[u32]) {
        for (phase, &count) in slices.iter().enumerate() {
            let written = writers::dicom_slices(&grid(phase as u32, count), "1.2.3.4");
            for (k, mut s) in written.into_iter().enumerate() {
                // Unique instance numbers across phases, so SOP Instance UIDs differ.
                s.instance += 1000 * phase as u32;
                let path = dir.join(format!("P{phase}_{k:03}.dcm"));
                std::fs::create_dir_all(dir).unwrap();
                writers::dicom_slice(&path, &s);
                set_phase(&path, phase as u32, 100.0 * phase as f64);
            }
        }
    }

    #[test]
    fn a_multi_phase_dicom_series_splits_by_temporal_position() {
        let dir = common::scratch_dir("series-dicom");
        write_phases(&dir.join("heart"), &[4, 4, 4]);
        let series = open(&dir.join("heart")).unwrap();
        assert_eq!(series.len(), 3);
        assert_eq!(series.dims(), [6, 5, 4]);
        assert_eq!(series.step_label(2), "t=2 (200 ms)");
        for t in 0..3u32 {
            let v = series.step(t as usize).unwrap();
            assert_eq!(v.name, format!("heart_t{t}"));
            assert_eq!(&v.world, series.world());
            let g = grid(t, 4);
            for (index, &want) in g.samples.iter().enumerate() {
                assert_eq!(
                    v.data.get(index),
                    f64::from(want),
                    "phase {t} sample {index}"
                );
            }
        }
        write_phases(&dir.join("uneven"), &[4, 3]);
        refused(
            open(&dir.join("uneven")),
            &["phase 1", "3 slices", "4 slices"],
        );
    }
}

// --- Rendering a series: every step exactly as its still volume, and as the reference ---

mod cli_run;

use isocast::reference;
use isocast::{Camera, Method, RenderSettings, Renderer, SeriesPlayer, StepLevels};

fn settings(method: Method, bisections: u32, skipping: bool) -> RenderSettings {
    RenderSettings {
        width: 96,
        height: 80,
        iso: 0.0,
        method,
        bisections,
        skipping,
        ..RenderSettings::default()
    }
}

/// A camera that sees the sphere at every step, in the series' world.
fn camera(series: &TimeSeries) -> Camera {
    Camera::framing_volume(&series.step(0).unwrap(), 35.0)
}

/// With union levels and with per-step levels, read ahead or not, in play order with a
/// step back and a jump: every frame's bytes are those of the step rendered as a volume of
/// its own (its own levels and skipping structures), with skipping on and off.
#[test]
fn every_step_renders_as_its_still_volume() {
    let dir = common::scratch_dir("series-render-still");
    let path = dir.join("moving.nii");
    nifti_4d(&path, STEPS, false);
    let series = open(&path).unwrap();
    let camera = camera(&series);
    let v = common::Validated::new();
    let mut player_renderer = Renderer::new(v.ctx()).unwrap();
    let mut still_renderer = Renderer::new(v.ctx()).unwrap();
    let order = [0usize, 1, 2, 3, 2, 0, 3];
    for levels in [StepLevels::Union, StepLevels::PerStep] {
        for overlap in [true, false] {
            let mut player = SeriesPlayer::new(series.clone(), Default::default());
            player.set_levels(levels);
            player.set_overlap(overlap);
            for &t in &order {
                let change = player.set_time(&mut player_renderer, t).unwrap();
                assert_eq!(change.step, t);
                still_renderer.set_volume(&series.step(t).unwrap()).unwrap();
                for (method, n) in [(Method::Neubauer, 6), (Method::Parker, 20)] {
                    for skipping in [true, false] {
                        let s = settings(method, n, skipping);
                        let played = player_renderer.render(&camera, &s).unwrap();
                        let still = still_renderer.render(&camera, &s).unwrap();
                        let what = format!(
                            "{levels:?} overlap {overlap} step {t} {method:?} skipping {skipping}"
                        );
                        assert!(played.hit_count() > 200, "{what}: too few hits");
                        common::assert_same_bytes(&played, &still, &what);
                    }
                }
            }
            // Union levels replace samples in place after the first step; per-step
            // levels upload every step.
            // The jump 0 → 3 plays backward: step 2 is the one read ahead.
            let last = player.set_time(&mut player_renderer, 2).unwrap();
            assert_eq!(
                last.upload.is_none(),
                levels == StepLevels::Union,
                "{levels:?}"
            );
            assert_eq!(last.prefetched, overlap, "{levels:?}");
        }
    }
    // A bricked volume takes new samples by a new upload: union levels fall back to each
    // step's own, and the frames are still the still volume's.
    let bricked = isocast::VolumeOptions {
        brick_cells: Some(8),
        ..Default::default()
    };
    let mut player = SeriesPlayer::new(series.clone(), bricked);
    for t in [0usize, 2, 1] {
        let change = player.set_time(&mut player_renderer, t).unwrap();
        assert!(
            change.upload.is_some_and(|u| u.bricks.is_some()),
            "step {t}"
        );
        still_renderer
            .set_volume_with(&series.step(t).unwrap(), &bricked)
            .unwrap();
        let s = settings(Method::Neubauer, 6, true);
        let played = player_renderer.render(&camera, &s).unwrap();
        let still = still_renderer.render(&camera, &s).unwrap();
        common::assert_same_bytes(&played, &still, &format!("bricked step {t}"));
    }
    assert_eq!(player.levels(), StepLevels::PerStep);
    drop(player);
    drop((player_renderer, still_renderer));
    v.finish();
}

/// Parker/20 at every step of the 4D NIfTI against the float64 reference of that step:
/// depths within 1e-4 voxel (of the smallest spacing), hit/miss alike but for a few
/// grazing pixels.
#[test]
fn each_step_is_within_a_ten_thousandth_of_a_voxel_of_the_reference() {
    let dir = common::scratch_dir("series-render-reference");
    let path = dir.join("moving.nii.gz");
    nifti_4d(&path, STEPS, true);
    let series = open(&path).unwrap();
    let camera = camera(&series);
    let voxel = f64::from(SPACING.iter().copied().fold(f32::INFINITY, f32::min));
    let v = common::Validated::new();
    let mut renderer = Renderer::new(v.ctx()).unwrap();
    let mut player = SeriesPlayer::new(series.clone(), Default::default());
    let s = RenderSettings {
        width: 192,
        height: 160,
        ..settings(Method::Parker, 20, true)
    };
    for t in 0..series.len() {
        player.set_time(&mut renderer, t).unwrap();
        let frame = renderer.render(&camera, &s).unwrap();
        let exact =
            reference::render(&series.step(t).unwrap(), &camera, s.width, s.height, 0.0).unwrap();
        let hits = exact.hit_count();
        assert!(hits > 500, "step {t}: {hits} reference hits");
        let (mut worst, mut disagree) = (0f64, 0);
        for (i, &gpu) in frame.depth.iter().enumerate() {
            let (g, e) = (f64::from(gpu), exact.depth[i]);
            match (g.is_finite(), e.is_finite()) {
                (true, true) => worst = worst.max((g - e).abs() / voxel),
                (false, false) => {}
                _ => disagree += 1,
            }
        }
        eprintln!("step {t}: {hits} hits, max |dt| {worst:.2e} voxel, {disagree} hit/miss");
        assert!(
            worst <= 1e-4,
            "step {t}: {worst:e} voxel from the reference"
        );
        assert!(
            disagree <= hits / 200 + 2,
            "step {t}: {disagree} hit/miss of {hits}"
        );
    }
    drop((player, renderer));
    v.finish();
}

/// `isocast render --time`: one step, every step (numbered, never overwriting without
/// --force) equal to rendering each file as a still volume, and bad steps refused.
#[test]
fn the_command_line_renders_a_step_or_every_step() {
    let dir = common::scratch_dir("series-render-cli");
    let pattern = sequence(&dir.join("steps"), 1..=3);
    let pattern = pattern.to_str().unwrap();
    let out = dir.join("frame.png");
    let out_arg = out.to_str().unwrap();
    let size = ["--width", "64", "--height", "48", "--iso", "0"];
    let run = |extra: &[&str]| {
        let mut args = vec!["render", "--volume", pattern];
        args.extend_from_slice(&size);
        args.extend_from_slice(extra);
        cli_run::isocast(&args)
    };
    let all = run(&["--time", "all", "--out", out_arg]);
    assert_eq!(all.code, Some(0), "{}", all.stderr);
    for t in 0..3u32 {
        let still = dir.join(format!("still_{t}.png"));
        let file = dir.join(format!("steps/step_{}.nrrd", t + 1));
        let o = cli_run::isocast(
            &[
                &["render", "--volume", file.to_str().unwrap()][..],
                &size,
                &["--out", still.to_str().unwrap()],
            ]
            .concat(),
        );
        assert_eq!(o.code, Some(0), "{}", o.stderr);
        let played = std::fs::read(dir.join(format!("frame_t000{t}.png"))).unwrap();
        assert_eq!(played, std::fs::read(&still).unwrap(), "step {t}");
    }
    // One step: the file named as given; it exists now, so again without --force fails.
    let one = run(&["--time", "2", "--out", out_arg]);
    assert_eq!(one.code, Some(0), "{}", one.stderr);
    assert_eq!(
        std::fs::read(&out).unwrap(),
        std::fs::read(dir.join("frame_t0002.png")).unwrap()
    );
    let written = std::fs::metadata(dir.join("frame_t0001.png"))
        .unwrap()
        .modified()
        .unwrap();
    cli_run::assert_error(
        &[
            &["render", "--volume", pattern][..],
            &size,
            &["--time", "all", "--out", out_arg],
        ]
        .concat(),
        &["exists", "--force"],
        1..=1,
    );
    assert_eq!(
        std::fs::metadata(dir.join("frame_t0001.png"))
            .unwrap()
            .modified()
            .unwrap(),
        written
    );
    cli_run::assert_error(
        &[
            &["render", "--volume", pattern][..],
            &size,
            &["--time", "3", "--out", out_arg],
        ]
        .concat(),
        &["--time 3", "0 to 2"],
        1..=1,
    );
    cli_run::assert_error(
        &[
            &["render", "--volume", pattern][..],
            &size,
            &["--out", out_arg],
        ]
        .concat(),
        &["file sequence", "--time"],
        1..=1,
    );
}
