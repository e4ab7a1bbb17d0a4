//! Picking: what a pixel's ray hits first, as the kernel finds it (the same traversal,
//! method and cut as the frame), with the world position, depth, interpolated value,
//! normal and which surface or cap it is.
//!
//! `Renderer::pick` dispatches the frame's kernel for that one pixel with the `PICK`
//! specialization, which writes the hit to a small record (`PickRecord`, glsl
//! raycast_interface.glsl); this module turns the record into a [`Pick`].

use glam::DVec3;

use crate::render::camera::CameraBasis;
use crate::render::clip::{Clip, ClipFace};
use crate::render::kernels::ids::values;
use crate::render::kernels::layout::PickRecord;
use crate::render::world::VolumeFrame;
use crate::volume::GpuEncoding;

/// Which face a cap lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum CapFace {
    /// A face of the volume's box, or the eye itself when it is inside the object.
    Volume,
    /// A clip plane or a face of the crop box.
    Clip(ClipFace),
}

/// What a picked ray hit first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(tag = "kind", rename_all = "kebab-case"))]
pub enum PickHit {
    /// Surface `surface` of the settings' list (`RenderSettings::surface_list`).
    Surface {
        /// Index in the settings' surface list.
        surface: usize,
    },
    /// The cap of surface `surface`'s object on a face.
    Cap {
        /// Index in the settings' surface list.
        surface: usize,
        /// The face the cap lies on.
        face: CapFace,
    },
}

/// A pixel's first hit.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Pick {
    /// The pixel (x, y), row 0 at the top.
    pub pixel: [u32; 2],
    /// World position of the hit.
    pub position: [f64; 3],
    /// World distance from the eye along the pixel's unit ray (the frame's depth).
    pub depth: f32,
    /// The trilinearly interpolated value there, in data units.
    pub value: f64,
    /// Unit outward normal (world): against the normal's gradient direction on a surface,
    /// out of the cut object on a cap.
    pub normal: [f32; 3],
    /// What was hit.
    pub hit: PickHit,
}

/// What a record means, given how the frame was planned.
pub(crate) struct PickContext<'a> {
    pub pixel: [u32; 2],
    /// The camera basis in the kernel frame, for the pixel's ray.
    pub basis: &'a CameraBasis,
    pub size: [u32; 2],
    pub frame: &'a VolumeFrame,
    pub encoding: &'a GpuEncoding,
    /// The settings' surface index of each kernel surface.
    pub surface_order: &'a [usize],
    /// The caller's (world) clip, which names the faces.
    pub clip: &'a Clip,
}

impl PickContext<'_> {
    /// The pick the kernel's record describes; `None` for a miss.
    pub fn decode(&self, record: &PickRecord) -> Option<Pick> {
        if record.kind == values::PICK_MISS as i32 || !record.t.is_finite() {
            return None;
        }
        let surface = self
            .surface_order
            .get(record.surface.max(0) as usize)
            .copied()
            .unwrap_or(0);
        let hit = if record.kind == values::PICK_SURFACE as i32 {
            PickHit::Surface { surface }
        } else {
            let face = match usize::try_from(record.face) {
                Ok(k) => CapFace::Clip(self.clip.face(k)),
                Err(_) => CapFace::Volume,
            };
            PickHit::Cap { surface, face }
        };
        // The pixel's ray as the kernel builds it (plan.rs), in f64.
        let b = self.basis;
        let [w, h] = self.size.map(f64::from);
        let corner = b.forward - b.right + b.up;
        let dir = (corner
            + b.right * (2.0 / w) * (f64::from(self.pixel[0]) + 0.5)
            + b.up * (-2.0 / h) * (f64::from(self.pixel[1]) + 0.5))
            .normalize();
        let in_frame = b.eye + dir * f64::from(record.t);
        let g = DVec3::from(record.gradient.map(f64::from));
        let normal = self
            .frame
            .direction_to_world(-g.normalize_or_zero())
            .as_vec3()
            .to_array();
        Some(Pick {
            pixel: self.pixel,
            position: self.frame.point_to_world(in_frame).to_array(),
            depth: record.t,
            value: self.encoding.to_data(record.value),
            normal,
            hit,
        })
    }
}
