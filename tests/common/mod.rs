//! Shared test setup: a validated context whose teardown must leave the layer silent.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::PathBuf;
use std::sync::Arc;

use isocast::vk::ValidationReport;
use isocast::{Context, ContextOptions};

/// A context with the Khronos validation layer (and synchronization validation) on.
/// `finish` drops it and fails on any validation message, leaked objects included.
pub struct Validated {
    ctx: Option<Context>,
    report: Arc<ValidationReport>,
}

impl Validated {
    pub fn new() -> Self {
        let options = ContextOptions {
            validation: true,
            device: std::env::var("ISOCAST_DEVICE").ok(),
        };
        let ctx = Context::new(&options).expect("a Vulkan device with the validation layer");
        let report = ctx.validation().expect("validation is on");
        Self {
            ctx: Some(ctx),
            report,
        }
    }

    pub fn ctx(&self) -> &Context {
        self.ctx.as_ref().expect("context alive until finish")
    }

    pub fn finish(mut self) {
        drop(self.ctx.take());
        let messages = self.report.messages();
        assert!(
            messages.is_empty(),
            "validation reported {} message(s):\n{}",
            messages.len(),
            messages.join("\n")
        );
    }
}

/// A fresh, empty directory under the target dir for a test's files.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("isocast-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("creating a scratch directory");
    dir
}

/// A float volume of unit spacing sampling `f` at each index position (i, j, k).
pub fn f32_volume(
    name: &str,
    dims: [u32; 3],
    mut f: impl FnMut(glam::DVec3) -> f64,
) -> isocast::Volume {
    let mut data = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = glam::DVec3::new(f64::from(i), f64::from(j), f64::from(k));
                data.push(f(p) as f32);
            }
        }
    }
    isocast::Volume::new(name, dims, [1.0; 3], isocast::VoxelData::F32(data)).unwrap()
}

/// Three views of a volume of `extent`: from outside, from below, and from inside the box
/// looking across it (rays start inside the volume).
pub fn outside_below_inside(extent: [f32; 3]) -> Vec<(&'static str, isocast::Camera)> {
    use glam::Vec3;
    use isocast::Camera;
    let center = Vec3::from(extent) * 0.5;
    vec![
        ("outside", Camera::orbit(extent, -60.0, 25.0, 40.0)),
        ("below", Camera::orbit(extent, 140.0, -50.0, 30.0)),
        (
            "inside",
            Camera {
                eye: center * Vec3::new(0.4, 0.5, 0.6),
                look_at: center * 1.5,
                up: Vec3::Z,
                fov_y_deg: 70.0,
            },
        ),
    ]
}

/// White noise in [0, 1], 16-bit.
pub fn noise(dims: [u32; 3]) -> isocast::Volume {
    let mut state = 0x2545_f491_u32;
    let count = dims.iter().product::<u32>() as usize;
    let data = (0..count)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (state >> 16) as u16
        })
        .collect();
    isocast::Volume::new("noise", dims, [1.0; 3], isocast::VoxelData::U16(data)).unwrap()
}

/// The nucleon CT (../shared/datasets) and its iso value, when present.
pub fn real_dataset() -> Option<(isocast::Volume, f32)> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/datasets/nucleon_41x41x41_uint8.raw");
    let volume = isocast::volume::load_file(&path, &Default::default()).ok()?;
    Some((volume, 140.0))
}

/// Asserts two frames hold the same depth and RGBA bytes; on a difference, says how many
/// pixels differ and shows the first.
pub fn assert_same_bytes(a: &isocast::Frame, b: &isocast::Frame, what: &str) {
    let differs = |i: usize| {
        a.depth[i].to_bits() != b.depth[i].to_bits()
            || a.rgba[4 * i..4 * i + 4] != b.rgba[4 * i..4 * i + 4]
    };
    let pixels: Vec<usize> = (0..a.depth.len()).filter(|&i| differs(i)).collect();
    if let Some(&i) = pixels.first() {
        panic!(
            "{what}: {} of {} pixels differ; first at ({}, {}): depth {} vs {}, RGBA {:?} vs {:?}",
            pixels.len(),
            a.depth.len(),
            i as u32 % a.width,
            i as u32 / a.width,
            a.depth[i],
            b.depth[i],
            &a.rgba[4 * i..4 * i + 4],
            &b.rgba[4 * i..4 * i + 4]
        );
    }
}
