//! The kernel's uniform block, laid out as `Params` in glsl/common.glsl (std140: every
//! member a 16-byte vec4/ivec4/uvec4).

use super::camera::CameraBasis;
use super::settings::{Light, RenderSettings};
use crate::volume::GpuEncoding;

pub(crate) const PARAMS_BYTES: u64 = 17 * 16;

#[derive(Default)]
struct Std140(Vec<u8>);

impl Std140 {
    fn vec4(&mut self, v: [f32; 4]) -> &mut Self {
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_ne_bytes()));
        self
    }
    fn ivec4(&mut self, v: [i32; 4]) -> &mut Self {
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_ne_bytes()));
        self
    }
}

/// What the kernel needs to know about the volume.
#[derive(Clone, Copy, Debug)]
pub(crate) struct VolumeLayout {
    /// Samples along x, y and z.
    pub dims: [u32; 3],
    /// Voxel spacing along x, y and z (world units).
    pub spacing: [f32; 3],
    /// How the samples are stored on the GPU.
    pub encoding: GpuEncoding,
    /// Macrocells along x, y and z.
    pub macro_dims: [u32; 3],
    /// Cells per macrocell edge.
    pub macro_size: u32,
    /// Words per octant section of the per-cell distance map, 0 with one section.
    pub distance_section_words: u32,
}

/// `rect` is the dispatched pixel rectangle `[x0, y0, x1, y1)`; `traced` the box the rays
/// are clipped to, in voxel-index units; `tiles` the length of a tiled dispatch's list.
pub(crate) fn encode(
    basis: &CameraBasis,
    s: &RenderSettings,
    v: &VolumeLayout,
    rect: [u32; 4],
    traced: [[u32; 3]; 2],
    tiles: u32,
) -> Vec<u8> {
    let f = |d: glam::DVec3| [d.x as f32, d.y as f32, d.z as f32, 0.0];
    let (light, headlight) = match s.light {
        Light::Headlight => ([0.0; 3], 1.0),
        Light::Direction(d) => (glam::Vec3::from(d).normalize().to_array(), 0.0),
    };
    let i = |x: u32| x as i32;
    let mut w = Std140::default();
    w.vec4(f(basis.eye))
        .vec4(f(basis.right))
        .vec4(f(basis.up))
        .vec4(f(basis.forward))
        .vec4([
            1.0 / v.spacing[0],
            1.0 / v.spacing[1],
            1.0 / v.spacing[2],
            v.encoding.to_gpu(f64::from(s.iso)),
        ])
        .vec4([light[0], light[1], light[2], headlight])
        .vec4([s.diffuse[0], s.diffuse[1], s.diffuse[2], s.ambient])
        .vec4([s.specular[0], s.specular[1], s.specular[2], s.shininess])
        .vec4(s.background)
        .ivec4([i(v.dims[0]), i(v.dims[1]), i(v.dims[2]), i(s.bisections)])
        .ivec4([i(s.width), i(s.height), i(rect[0]), i(rect[1])])
        .vec4([
            (v.encoding.scale * f64::from(s.tolerance)) as f32,
            s.normal_step,
            0.0,
            0.0,
        ])
        .ivec4([
            i(v.macro_dims[0]),
            i(v.macro_dims[1]),
            i(v.macro_dims[2]),
            i(v.macro_size),
        ])
        .ivec4([
            i(rect[2]),
            i(rect[3]),
            i(tiles),
            i(v.distance_section_words),
        ])
        .vec4([
            traced[0][0] as f32,
            traced[0][1] as f32,
            traced[0][2] as f32,
            0.0,
        ])
        .vec4([
            traced[1][0] as f32,
            traced[1][1] as f32,
            traced[1][2] as f32,
            0.0,
        ])
        .vec4([
            1.0 / v.dims[0] as f32,
            1.0 / v.dims[1] as f32,
            1.0 / v.dims[2] as f32,
            iso_16bit(v.encoding.to_gpu(f64::from(s.iso))),
        ]);
    debug_assert_eq!(w.0.len() as u64, PARAMS_BYTES);
    w.0
}

/// The iso value in 16-bit units.
pub(crate) fn iso_16bit(iso_gpu: f32) -> f32 {
    iso_gpu * 65535.0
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
pub(crate) fn iso_16bit_bounds(iso_gpu: f32) -> [f32; 2] {
    let iso16 = f64::from(iso_gpu) * 65535.0;
    let below = (iso16 + RANGE_SLACK_16BIT).floor().clamp(-1.0, 65536.0);
    let above = (iso16 - RANGE_SLACK_16BIT).ceil().clamp(-1.0, 65536.0);
    [below as f32, above as f32]
}

/// The packed range test of glsl/distance.comp `is_candidate`, bit for bit.
pub(crate) fn packed_range_holds(word: u32, bounds: [f32; 2]) -> bool {
    ((word & 0xffff) as f32) <= bounds[0] && bounds[1] <= ((word >> 16) as f32)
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
            .flat_map(|u| [u as f64, u as f64 + 0.25, u as f64 + 0.5]);
        for iso in isos {
            let iso_gpu = (iso / 65535.0) as f32;
            let bounds = iso_16bit_bounds(iso_gpu);
            let near = iso as i64;
            let texels = |u: u32| [u as f32 / 65535.0, u as f32 * (1.0 / 65535.0f32)];
            for u in (near - 3).max(0)..=(near + 3).min(65535) {
                let u = u as u32;
                // Ranges [u, 65535] and [0, u], as the float test sees them.
                for (lo, hi) in [(u, 65535), (0, u)] {
                    for (lo_f, hi_f) in texels(lo).into_iter().zip(texels(hi)) {
                        if lo_f <= iso_gpu && iso_gpu <= hi_f {
                            let word = lo | hi << 16;
                            assert!(packed_range_holds(word, bounds), "[{lo}, {hi}] iso {iso}");
                        }
                    }
                }
            }
        }
    }
}
