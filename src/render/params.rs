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
        .ivec4([i(rect[2]), i(rect[3]), i(tiles), 0])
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

/// The iso value in 16-bit units, as the packed range test compares it (f32, like the kernel).
pub(crate) fn iso_16bit(iso_gpu: f32) -> f32 {
    iso_gpu * 65535.0
}

/// Slack of the packed 16-bit range test: a little wider than exact, so it never rejects a
/// range that the float comparison of the plain traversal would accept.
pub(crate) const RANGE_SLACK_16BIT: f32 = 1e-3;

/// The kernel's packed range test (glsl/traversal.glsl `stored_range_holds`), bit for bit.
pub(crate) fn packed_range_holds(word: u32, iso16: f32) -> bool {
    ((word & 0xffff) as f32) <= iso16 + RANGE_SLACK_16BIT
        && iso16 - RANGE_SLACK_16BIT <= ((word >> 16) as f32)
}
