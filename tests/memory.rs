//! Bounded host memory: no growth over many renderer cycles, and an upload that streams
//! through bounded staging. These measure this process's resident memory, so they live
//! in their own test binary: no other test of the suite allocates beside them, and the
//! two hold one lock so that neither runs beside the other.

mod common;

use common::Validated;
use isocast::{Camera, RenderSettings, Renderer, Volume, VoxelData};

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
