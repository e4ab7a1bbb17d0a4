//! Camera rays from the documented conventions alone (README, "Conventions"), written
//! out here without `Camera::basis`, so that a test against the GPU also tests that the
//! two agree on the conventions.
//!
//! The conventions: a pinhole at `eye` looking at `look_at`; the image's right is
//! forward × up and its top is towards `up`; the vertical field of view spans the image
//! height and the horizontal extent follows from the aspect ratio width / height; pixel
//! row 0 is the top row and each ray passes through its pixel's centre.

use glam::DVec3;

use crate::error::{invalid, Result};
use crate::render::Camera;

/// The rays of one `width`×`height` image, in f64.
#[derive(Clone, Copy, Debug)]
pub struct CameraRays {
    /// Eye position (world units).
    pub eye: DVec3,
    forward: DVec3,
    right: DVec3,
    top: DVec3,
    /// tan(fov_y / 2): half the image plane's height at distance 1.
    half_height: f64,
    width: u32,
    height: u32,
}

impl CameraRays {
    /// The rays of `camera` for a `width`×`height` image; an error for a camera with no
    /// defined view (zero image side, fov outside (0, 180), eye at the look-at point, up
    /// parallel to the view).
    pub fn new(camera: &Camera, width: u32, height: u32) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(invalid(
                "image size",
                format!("{width}x{height} has a zero side"),
            ));
        }
        let fov = f64::from(camera.fov_y_deg);
        if !(fov > 0.0 && fov < 180.0) {
            return Err(invalid(
                "camera",
                format!("field of view {fov}° must be in (0, 180)"),
            ));
        }
        let [eye, look_at, up] = [camera.eye, camera.look_at, camera.up].map(|v| v.as_dvec3());
        if !(eye.is_finite() && look_at.is_finite() && up.is_finite()) {
            return Err(invalid("camera", "eye, look-at and up must be finite"));
        }
        let forward = (look_at - eye)
            .try_normalize()
            .ok_or_else(|| invalid("camera", "eye and look-at are the same point"))?;
        // Gram–Schmidt: the part of `up` perpendicular to the view is the image's top.
        let top = (up - forward * forward.dot(up))
            .try_normalize()
            .filter(|_| up.length() > 0.0 && forward.cross(up).length() > 1e-6 * up.length())
            .ok_or_else(|| {
                invalid(
                    "camera",
                    "the up vector is parallel to the view direction (or zero)",
                )
            })?;
        let right = forward.cross(top);
        Ok(Self {
            eye,
            forward,
            right,
            top,
            half_height: (fov.to_radians() / 2.0).tan(),
            width,
            height,
        })
    }

    /// Unit direction (world) of the ray through the centre of pixel (`x`, `y`), row 0 at
    /// the top.
    pub fn direction(&self, x: u32, y: u32) -> DVec3 {
        let half_width = self.half_height * f64::from(self.width) / f64::from(self.height);
        // The pixel centre on the image plane at distance 1, from its top-left corner.
        let across = (f64::from(x) + 0.5) / f64::from(self.width);
        let down = (f64::from(y) + 0.5) / f64::from(self.height);
        let point = self.forward
            + self.right * (half_width * (2.0 * across - 1.0))
            + self.top * (self.half_height * (1.0 - 2.0 * down));
        point.normalize()
    }
}

/// World rays in a volume's index space, by the full inverse of its affine (f64, with no
/// decomposition into rotation and spacing, so that it checks the GPU path's one).
///
/// A world ray `eye + t·dir` (unit `dir`) is `A⁻¹(eye − origin) + t·A⁻¹dir` in index
/// space: the same `t`, so hits found there are world distances. A gradient found in index
/// space is `A⁻ᵀ` times it in the world.
#[derive(Clone, Copy, Debug)]
pub struct IndexRays {
    origin: DVec3,
    axes: glam::DMat3,
    inverse: glam::DMat3,
}

impl IndexRays {
    /// The mapping of `world`.
    pub fn new(world: &crate::volume::WorldTransform) -> Self {
        Self {
            origin: world.origin,
            axes: world.axes,
            inverse: world.axes.inverse(),
        }
    }

    /// The eye and (not unit) direction, in index units, of the world ray `eye + t·dir`.
    pub fn ray(&self, eye: DVec3, dir: DVec3) -> (DVec3, DVec3) {
        (self.inverse * (eye - self.origin), self.inverse * dir)
    }

    /// The world half-space n·x ≤ d in index space: (Aᵀn)·p ≤ d − n·origin.
    pub fn half_space(&self, normal: DVec3, offset: f64) -> (DVec3, f64) {
        (
            self.axes.transpose() * normal,
            offset - normal.dot(self.origin),
        )
    }

    /// A frame's clip faces in index space.
    pub fn cuts(&self, clip: &crate::render::Clip) -> super::trace::Cuts {
        super::trace::Cuts {
            faces: clip
                .faces()
                .iter()
                .map(|f| {
                    let n = DVec3::from(f.normal.map(f64::from));
                    self.half_space(n, f64::from(f.offset))
                })
                .collect(),
            caps: clip.caps,
        }
    }

    /// An index-space gradient as the world gradient.
    pub fn gradient_to_world(&self, gradient: DVec3) -> DVec3 {
        self.inverse.transpose() * gradient
    }
}
