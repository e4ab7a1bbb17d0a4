//! The iso value as the kernels test ranges against it: converted to GPU units once per
//! frame, with its slack and the bounds of the one range test (glsl/iso.glsl), for float
//! ranges and for the integer bounds of the packed 16-bit range words.

use ash::vk;

use crate::render::kernels::ids::{ISO_SLACK_UNORM, MAX_SURFACES};
use crate::volume::GpuEncoding;

/// The iso values' slack per unit of magnitude for a volume in `encoding` (the kernel's
/// `P.iso_slack_rel`): none for float texels, which the kernels read exactly, and
/// `ISO_SLACK_UNORM` for unorm texels, which the sampler converts with rounding.
pub(crate) fn iso_slack_rel(encoding: &GpuEncoding) -> f32 {
    match encoding.format {
        vk::Format::R32_SFLOAT | vk::Format::R16_SFLOAT => 0.0,
        _ => ISO_SLACK_UNORM,
    }
}

/// The iso value in the units the kernels compare with: the volume's GPU encoding, its
/// slack, and the bounds of the range test for float and packed 16-bit ranges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GpuIso {
    /// The iso value in GPU units (`scale · iso + offset`).
    pub value: f32,
    /// A float range `[lo, hi]` holds the iso value when
    /// `lo <= bounds[0] && bounds[1] <= hi`: (value + slack, value − slack), each one f32
    /// operation as glsl/iso.glsl `range_holds_iso` computes it.
    pub bounds: [f32; 2],
    /// A packed range `[min, max]` holds the iso value when
    /// `min <= bounds16[0] && bounds16[1] <= max`.
    pub bounds16: [f32; 2],
}

impl GpuIso {
    /// The one conversion of a data-unit iso value to what the kernels use.
    pub fn new(encoding: &GpuEncoding, iso: f32) -> Self {
        let value = encoding.to_gpu(f64::from(iso));
        let slack = iso_slack_rel(encoding) * value.abs();
        Self {
            value,
            bounds: [value + slack, value - slack],
            bounds16: iso_16bit_bounds(value),
        }
    }

    /// Whether a float range `[lo, hi]` holds the iso value, as the kernels test it.
    pub fn in_float_range(&self, lo: f32, hi: f32) -> bool {
        lo <= self.bounds[0] && self.bounds[1] <= hi
    }

    /// Whether a packed 16-bit range word `min | max << 16` holds the iso value: the
    /// test of glsl/distance.comp `is_candidate`, bit for bit.
    pub fn in_packed_range(&self, word: u32) -> bool {
        ((word & 0xffff) as f32) <= self.bounds16[0] && self.bounds16[1] <= ((word >> 16) as f32)
    }
}

/// The iso values of a frame's surfaces as the range tests see them: sorted by GPU value,
/// equal ones once. A range holds the set when it holds any of them, which is what the
/// skipping structures (candidate cells, active macrocells, distance maps) are keyed by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GpuIsos {
    isos: [GpuIso; MAX_SURFACES],
    len: usize,
}

impl GpuIsos {
    /// The set of `isos` (data units, at least one, at most `MAX_SURFACES`).
    pub fn new(encoding: &GpuEncoding, isos: impl IntoIterator<Item = f32>) -> Self {
        let mut set = Self {
            isos: [GpuIso {
                value: 0.0,
                bounds: [0.0; 2],
                bounds16: [0.0; 2],
            }; MAX_SURFACES],
            len: 0,
        };
        for iso in isos {
            let gpu = GpuIso::new(encoding, iso);
            if set.values().all(|v| v.value != gpu.value) {
                assert!(
                    set.len < MAX_SURFACES,
                    "more than {MAX_SURFACES} iso values"
                );
                set.isos[set.len] = gpu;
                set.len += 1;
            }
        }
        assert!(set.len > 0, "an empty iso set");
        set.isos[..set.len].sort_by(|a, b| a.value.total_cmp(&b.value));
        set
    }

    /// The members, lowest first.
    pub fn values(&self) -> impl Iterator<Item = &GpuIso> + '_ {
        self.isos[..self.len].iter()
    }

    /// The lowest iso value: a boundary sample at or above it can show a cap.
    pub fn lowest(&self) -> GpuIso {
        self.isos[0]
    }

    /// Whether a float range `[lo, hi]` holds any member.
    pub fn in_float_range(&self, lo: f32, hi: f32) -> bool {
        self.values().any(|iso| iso.in_float_range(lo, hi))
    }

    /// Whether a packed 16-bit range word holds any member.
    pub fn in_packed_range(&self, word: u32) -> bool {
        self.values().any(|iso| iso.in_packed_range(word))
    }

    /// The distance kernel's iso words (glsl/distance.comp `iso_words`): each member's
    /// two bounds, 16-bit ones for packed ranges, else the float ones.
    pub fn push_words(&self, packed16: bool) -> (i32, [f32; 2 * MAX_SURFACES]) {
        let mut words = [0.0; 2 * MAX_SURFACES];
        for (i, iso) in self.values().enumerate() {
            let bounds = if packed16 { iso.bounds16 } else { iso.bounds };
            words[2 * i..2 * i + 2].copy_from_slice(&bounds);
        }
        (self.len as i32, words)
    }
}

/// Slack of the packed 16-bit range test, in 16-bit units: wider than the rounding of the
/// float comparison the plain traversal makes (a texel's float value and the iso value
/// are each within 2⁻²⁴ relative, up to 0.004 units at the top of the range), so the
/// packed test never rejects a range that test would accept.
const RANGE_SLACK_16BIT: f64 = 0.01;

/// The integer bounds a packed range [min, max] is tested against: it holds the iso value
/// when `min <= bounds[0] && bounds[1] <= max`, i.e. when some value within the slack of
/// the iso value lies in it. Computed in f64 so that no rounding of the iso value's f32
/// form narrows the test.
fn iso_16bit_bounds(iso_gpu: f32) -> [f32; 2] {
    let iso16 = f64::from(iso_gpu) * 65535.0;
    let below = (iso16 + RANGE_SLACK_16BIT).floor().clamp(-1.0, 65536.0);
    let above = (iso16 - RANGE_SLACK_16BIT).ceil().clamp(-1.0, 65536.0);
    [below as f32, above as f32]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The packed test accepts every range the plain traversal's float test accepts: for
    /// iso values at and between data values over the whole 16-bit range, and texel
    /// values around them, converted to float as a sampler may (correctly rounded, or
    /// times the rounded reciprocal).
    #[test]
    fn packed_range_test_is_a_superset_of_the_float_test() {
        let isos = (0..=65535u32)
            .step_by(7)
            .chain([32767, 32768, 32896, 65534, 65535])
            .flat_map(|u| [0.0, 0.25, 0.5, 0.005, 0.015, -0.005, -0.015].map(|f| u as f64 + f))
            .filter(|iso| (0.0..=65535.0).contains(iso));
        let unorm16 = GpuEncoding::of(crate::volume::VoxelType::U16);
        for iso in isos {
            // The iso value as a frame converts it, with the unorm slack.
            let gpu = GpuIso::new(&unorm16, iso as f32);
            let near = iso as i64;
            let texels = |u: u32| [u as f32 / 65535.0, u as f32 * (1.0 / 65535.0f32)];
            for u in (near - 3).max(0)..=(near + 3).min(65535) {
                let u = u as u32;
                // Ranges [u, 65535] and [0, u], as the float test sees them.
                for (lo, hi) in [(u, 65535), (0, u)] {
                    for (lo_f, hi_f) in texels(lo).into_iter().zip(texels(hi)) {
                        if gpu.in_float_range(lo_f, hi_f) {
                            let word = lo | hi << 16;
                            assert!(gpu.in_packed_range(word), "[{lo}, {hi}] iso {iso}");
                        }
                    }
                }
            }
        }
    }
}
