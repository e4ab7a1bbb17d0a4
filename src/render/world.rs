//! The one place where world (patient) coordinates meet the kernel's frame.
//!
//! The kernel traces in an axis-aligned frame where sample (i, j, k) sits at (i·sx, j·sy,
//! k·sz). A volume whose affine is `world = origin + R · diag(s) · index` with R
//! orthonormal is that frame turned by R and moved by `origin`, so a world camera is
//! mapped into it by `Rᵀ (p − origin)` (points) and `Rᵀ v` (directions): a rigid motion,
//! which keeps distances, so depths stay world distances. Normals come back by R.
//!
//! A mirror (det R = −1, as in many NIfTI and DICOM files) is not a rotation: the camera's
//! right = forward × up would flip and the image with it. The volume is then uploaded
//! mirrored along index x (`i' = nx − 1 − i`), which makes R's first column change sign and
//! the origin move to the other end of the x axis, leaving a rotation.
//!
//! Not handled here: sheared grids (axes not perpendicular), refused with an error rather
//! than resampled; the float64 reference does not use this module (it applies the full
//! inverse affine itself).

use glam::{DMat3, DVec3, Vec3};

use crate::error::Result;
use crate::render::camera::Camera;
use crate::render::settings::{Light, RenderSettings};
use crate::volume::Volume;

/// How world coordinates map to the kernel's frame for one volume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeFrame {
    /// Column a: the world direction of the kernel frame's axis a (a rotation).
    rotation: DMat3,
    /// World position of the kernel frame's origin (sample (0, 0, 0) as uploaded).
    origin: DVec3,
    /// Whether the samples are uploaded mirrored along x.
    mirrored_x: bool,
}

impl Default for VolumeFrame {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl VolumeFrame {
    /// World = kernel frame (a volume without a placement, or a host's own image).
    pub const IDENTITY: Self = Self {
        rotation: DMat3::IDENTITY,
        origin: DVec3::ZERO,
        mirrored_x: false,
    };

    /// The frame of `volume`'s affine; an error for a sheared one.
    pub fn new(volume: &Volume) -> Result<Self> {
        let world = &volume.world;
        let mut rotation = world.orthonormal_directions()?;
        let mut origin = world.origin;
        let mirrored_x = rotation.determinant() < 0.0;
        if mirrored_x {
            origin += world.axes.x_axis * f64::from(volume.dims[0].saturating_sub(1));
            rotation.x_axis = -rotation.x_axis;
        }
        Ok(Self {
            rotation,
            origin,
            mirrored_x,
        })
    }

    /// Whether the samples must be uploaded mirrored along x.
    pub fn mirrored_x(&self) -> bool {
        self.mirrored_x
    }

    /// Whether world and kernel frame coincide (no mapping to do).
    pub fn is_identity(&self) -> bool {
        *self == Self::IDENTITY
    }

    /// A world point in the kernel frame.
    pub fn point_to_frame(&self, p: DVec3) -> DVec3 {
        self.rotation.transpose() * (p - self.origin)
    }

    /// A kernel-frame point in the world.
    pub fn point_to_world(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.origin
    }

    /// A world direction in the kernel frame.
    pub fn direction_to_frame(&self, v: DVec3) -> DVec3 {
        self.rotation.transpose() * v
    }

    /// A kernel-frame direction (a normal, say) in the world.
    pub fn direction_to_world(&self, v: DVec3) -> DVec3 {
        self.rotation * v
    }

    /// A world camera as the same camera in the kernel frame (rounded to f32, as every
    /// camera is).
    pub fn camera(&self, camera: &Camera) -> Camera {
        if self.is_identity() {
            return *camera;
        }
        let point = |v: Vec3| self.point_to_frame(v.as_dvec3()).as_vec3();
        Camera {
            eye: point(camera.eye),
            look_at: point(camera.look_at),
            up: self.direction_to_frame(camera.up.as_dvec3()).as_vec3(),
            fov_y_deg: camera.fov_y_deg,
        }
    }

    /// The settings with a world light direction and the clip faces turned into the
    /// kernel frame.
    pub fn settings(&self, settings: &RenderSettings) -> RenderSettings {
        let mut s = *settings;
        if !self.is_identity() && settings.clip.is_active() {
            // n·x ≤ d with x = R x' + origin: (Rᵀn)·x' ≤ d − n·origin.
            s.clip = settings
                .clip
                .mapped(|n, d| (self.direction_to_frame(n), d - n.dot(self.origin)));
        }
        if let Light::Direction(d) = settings.light {
            let d = self.direction_to_frame(Vec3::from(d).as_dvec3()).as_vec3();
            s.light = Light::Direction(d.to_array());
        }
        s
    }

    /// Kernel-frame normals turned back into the world.
    pub fn normals_to_world(&self, normals: &mut [[f32; 3]]) {
        if self.is_identity() {
            return;
        }
        for n in normals {
            *n = self
                .direction_to_world(Vec3::from(*n).as_dvec3())
                .as_vec3()
                .to_array();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{Space, VoxelData, WorldTransform};

    fn volume(axes: DMat3, origin: DVec3) -> Volume {
        let mut v = Volume::new("t", [4, 3, 2], [1.0; 3], VoxelData::U8(vec![0; 24])).unwrap();
        v.set_world(WorldTransform::new(origin, axes, Space::Lps).unwrap())
            .unwrap();
        v
    }

    /// Sample (i, j, k) as the kernel sees it (mirrored when the frame says so) lands, by
    /// the frame's mapping back, where the affine puts it.
    #[test]
    fn kernel_positions_map_to_the_affine_positions() {
        let turn = DMat3::from_rotation_z(0.3) * DMat3::from_rotation_x(-1.1);
        let spacing = DMat3::from_diagonal(DVec3::new(0.5, 2.0, 1.5));
        for mirror in [
            DMat3::IDENTITY,
            DMat3::from_diagonal(DVec3::new(1.0, -1.0, 1.0)),
        ] {
            let axes = turn * mirror * spacing;
            let v = volume(axes, DVec3::new(5.0, -7.0, 30.0));
            let frame = VolumeFrame::new(&v).unwrap();
            assert_eq!(frame.mirrored_x(), mirror.determinant() < 0.0);
            for index in [
                DVec3::ZERO,
                DVec3::new(3.0, 2.0, 1.0),
                DVec3::new(1.0, 0.0, 1.0),
            ] {
                let uploaded = if frame.mirrored_x() {
                    DVec3::new(3.0 - index.x, index.y, index.z)
                } else {
                    index
                };
                let in_frame = uploaded * DVec3::new(0.5, 2.0, 1.5);
                let world = frame.origin + frame.rotation * in_frame;
                let expected = v.world.index_to_world(index);
                assert!((world - expected).length() < 1e-12, "{world} vs {expected}");
                assert!((frame.point_to_frame(expected) - in_frame).length() < 1e-12);
            }
            assert!((frame.rotation.determinant() - 1.0).abs() < 1e-12);
        }
    }
}
