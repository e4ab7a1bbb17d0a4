//! The pinhole camera, shared by the GPU kernel and the float64 reference: eye, look-at,
//! up and a vertical field of view; pixel row 0 is the top and each ray passes through
//! its pixel's center.

use glam::{DVec3, Vec3};

use crate::error::{invalid, Result};

/// A pinhole camera: eye, look-at point, up vector and vertical field of view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position (world units).
    pub eye: Vec3,
    /// Point the camera looks at (world units).
    pub look_at: Vec3,
    /// Up direction; need not be unit length or perpendicular to the view.
    pub up: Vec3,
    /// Vertical field of view in degrees, in (0, 180).
    pub fov_y_deg: f32,
}

/// The camera's frame for one image size (f64: the reference builds rays from it).
#[derive(Clone, Copy, Debug)]
pub struct CameraBasis {
    /// Eye position (world units).
    pub eye: DVec3,
    /// Unit view direction.
    pub forward: DVec3,
    /// Right vector scaled by tan(fov/2) · aspect.
    pub right: DVec3,
    /// Up vector scaled by tan(fov/2).
    pub up: DVec3,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    /// A camera on a sphere around the box [0, extent], looking at its center, with the
    /// box filling the view. `azimuth_deg` turns around +z, `elevation_deg` lifts.
    pub fn orbit(extent: [f32; 3], azimuth_deg: f32, elevation_deg: f32, fov_y_deg: f32) -> Self {
        Self::orbit_about(extent, 2, azimuth_deg, elevation_deg, fov_y_deg)
    }

    /// Like [`orbit`](Self::orbit), turning around world axis `up_axis` (0 = x, 1 = y, 2 = z),
    /// which is also the camera's up.
    pub fn orbit_about(
        extent: [f32; 3],
        up_axis: usize,
        azimuth_deg: f32,
        elevation_deg: f32,
        fov_y_deg: f32,
    ) -> Self {
        let center = Vec3::from(extent) * 0.5;
        let radius = (Vec3::from(extent) * 0.5).length().max(1e-3);
        let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        let local = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
        // Rotate the axes so that local z becomes `up_axis` (a cyclic permutation keeps handedness).
        let a = up_axis % 3;
        let mut direction = Vec3::ZERO;
        direction[(a + 1) % 3] = local[0];
        direction[(a + 2) % 3] = local[1];
        direction[a] = local[2];
        let mut up = Vec3::ZERO;
        up[a] = 1.0;
        let distance = radius / (fov_y_deg.to_radians() * 0.5).sin() * 1.02;
        Self {
            eye: center + direction * distance,
            look_at: center,
            up,
            fov_y_deg,
        }
    }

    /// The default view of a volume: from the front-right, slightly above, with a 40°
    /// vertical field of view.
    pub fn framing(extent: [f32; 3]) -> Self {
        Self::framing_fov(extent, 40.0)
    }

    /// The view of [`framing`](Self::framing) at another vertical field of view (the eye
    /// moves so that the volume still fills it).
    pub fn framing_fov(extent: [f32; 3], fov_y_deg: f32) -> Self {
        Self::orbit(extent, -60.0, 25.0, fov_y_deg)
    }

    /// The default view of a volume in its world (`volume.world`): the view
    /// [`framing_fov`](Self::framing_fov) gives its box, for the world box (an oriented box
    /// for an oblique volume), turning about world +z (superior in LPS and RAS).
    pub fn framing_volume(volume: &crate::volume::Volume, fov_y_deg: f32) -> Self {
        let world = &volume.world;
        if world.is_axis_aligned_at_origin() {
            return Self::framing_fov(volume.extent(), fov_y_deg);
        }
        let center = world.box_center(volume.dims);
        let radius = world
            .box_corners(volume.dims)
            .iter()
            .map(|c| (*c - center).length())
            .fold(1e-3, f64::max);
        let (az, el) = ((-60f64).to_radians(), 25f64.to_radians());
        let direction = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let distance = radius / (f64::from(fov_y_deg).to_radians() * 0.5).sin() * 1.02;
        Self {
            eye: (center + direction * distance).as_vec3(),
            look_at: center.as_vec3(),
            up: Vec3::Z,
            fov_y_deg,
        }
    }

    /// Checks the camera and builds its frame for a `width`×`height` image.
    pub fn basis(&self, width: u32, height: u32) -> Result<CameraBasis> {
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return Err(invalid(
                "camera",
                format!("field of view {}° must be in (0, 180)", self.fov_y_deg),
            ));
        }
        if width == 0 || height == 0 {
            return Err(invalid(
                "image size",
                format!("{width}x{height} has a zero side"),
            ));
        }
        let [eye, look_at, up] = [self.eye, self.look_at, self.up].map(|v| v.as_dvec3());
        if !(eye.is_finite() && look_at.is_finite() && up.is_finite()) {
            return Err(invalid("camera", "eye, look-at and up must be finite"));
        }
        let view = look_at - eye;
        if view.length() < 1e-9 {
            return Err(invalid("camera", "eye and look-at are the same point"));
        }
        let forward = view.normalize();
        let side = forward.cross(up);
        if side.length() < 1e-6 * up.length().max(1e-30) || up.length() < 1e-12 {
            return Err(invalid(
                "camera",
                "the up vector is parallel to the view direction (or zero)",
            ));
        }
        let right = side.normalize();
        let true_up = right.cross(forward);
        let half = (f64::from(self.fov_y_deg).to_radians() * 0.5).tan();
        let aspect = f64::from(width) / f64::from(height);
        Ok(CameraBasis {
            eye,
            forward,
            right: right * half * aspect,
            up: true_up * half,
            width,
            height,
        })
    }
}

impl CameraBasis {
    /// The pixel rectangle `[x0, y0, x1, y1)` outside which no ray meets the box
    /// `[lo, hi]`: the bounds of its projected corners, grown by one pixel. The whole
    /// image when a corner is not in front of the eye.
    pub fn box_rectangle(&self, lo: DVec3, hi: DVec3) -> [u32; 4] {
        let full = [0, 0, self.width, self.height];
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for corner in box_corners(lo, hi) {
            let Some(p) = self.project(corner) else {
                return full;
            };
            x0 = x0.min(p.x);
            x1 = x1.max(p.x);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
        let clamp = |v: f64, n: u32| v.clamp(0.0, f64::from(n)) as u32;
        let rect = [
            clamp((x0 - 1.0).floor(), self.width),
            clamp((y0 - 1.0).floor(), self.height),
            clamp((x1 + 2.0).ceil(), self.width),
            clamp((y1 + 2.0).ceil(), self.height),
        ];
        if rect[0] >= rect[2] || rect[1] >= rect[3] {
            return [0, 0, 0, 0];
        }
        rect
    }

    /// Where `point` (world units) appears in the image, in pixels with pixel (x, y)'s
    /// centre at (x, y); `None` unless it is in front of the eye.
    pub fn project(&self, point: DVec3) -> Option<glam::DVec2> {
        let v = point - self.eye;
        let z = v.dot(self.forward);
        if z <= 1e-6 * v.length().max(1.0) {
            return None;
        }
        // Inverse of ray_direction: dir ∝ forward + right·ndc_x − up·ndc_y.
        let ndc_x = v.dot(self.right) / self.right.length_squared() / z;
        let ndc_y = -v.dot(self.up) / self.up.length_squared() / z;
        Some(glam::DVec2::new(
            (ndc_x + 1.0) * 0.5 * f64::from(self.width) - 0.5,
            (ndc_y + 1.0) * 0.5 * f64::from(self.height) - 0.5,
        ))
    }

    /// The octants of the image's ray directions (bit k: octant k, whose directions are
    /// negative along axis a where bit a of k is set), counting both signs of an axis where
    /// some ray's component is within rounding of zero. A component is affine in the
    /// pixel position, so its extremes are at the corner pixels.
    pub fn ray_octants(&self) -> u8 {
        let corners = [0, self.width - 1]
            .into_iter()
            .flat_map(|x| [0, self.height - 1].map(|y| self.ray_direction(x, y)));
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for d in corners {
            lo = lo.min(d);
            hi = hi.max(d);
        }
        // Far above single-precision rounding of the kernel's unit directions.
        let tolerance = 1e-4;
        (0..8u8)
            .filter(|&octant| {
                (0..3).all(|a| {
                    if octant & (1 << a) != 0 {
                        lo[a] < tolerance
                    } else {
                        hi[a] > -tolerance
                    }
                })
            })
            .fold(0, |mask, octant| mask | 1 << octant)
    }

    /// The unit direction of the ray through pixel (x, y), row 0 at the top.
    pub fn ray_direction(&self, x: u32, y: u32) -> DVec3 {
        let ndc_x = (f64::from(x) + 0.5) / f64::from(self.width) * 2.0 - 1.0;
        let ndc_y = (f64::from(y) + 0.5) / f64::from(self.height) * 2.0 - 1.0;
        (self.forward + self.right * ndc_x - self.up * ndc_y).normalize()
    }
}

/// The 8 corners of the box [lo, hi]; corner n takes hi on axis a where bit a of n is set.
pub(crate) fn box_corners(lo: DVec3, hi: DVec3) -> [DVec3; 8] {
    std::array::from_fn(|n| {
        DVec3::new(
            if n & 1 == 1 { hi.x } else { lo.x },
            if n & 2 == 2 { hi.y } else { lo.y },
            if n & 4 == 4 { hi.z } else { lo.z },
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pixel's ray, computed in single precision as the kernel does, lies in an
    /// octant the mask names (bit a set: negative along axis a), so its map section is
    /// built before the frame.
    #[test]
    fn ray_octants_cover_every_pixel_ray() {
        let cameras = [
            Camera::orbit([31.0, 31.0, 31.0], 30.0, 20.0, 40.0),
            Camera::orbit([31.0, 31.0, 31.0], 90.0, 0.0, 40.0),
            Camera::orbit([10.0, 20.0, 5.0], 211.0, -35.0, 60.0),
            // Inside the volume, looking along an axis: every octant.
            Camera {
                eye: Vec3::new(5.0, 5.0, 5.0),
                look_at: Vec3::new(5.0, 5.0, 0.0),
                up: Vec3::Y,
                fov_y_deg: 90.0,
            },
        ];
        for camera in cameras {
            let (w, h) = (97, 61);
            let basis = camera.basis(w, h).unwrap();
            let mask = basis.ray_octants();
            let (f, r, u) = (
                basis.forward.as_vec3(),
                basis.right.as_vec3(),
                basis.up.as_vec3(),
            );
            for y in 0..h {
                for x in 0..w {
                    let ndc_x = (x as f32 + 0.5) / w as f32 * 2.0 - 1.0;
                    let ndc_y = (y as f32 + 0.5) / h as f32 * 2.0 - 1.0;
                    let d = (f + r * ndc_x - u * ndc_y).normalize();
                    let octant = (0..3).fold(0u8, |o, a| o | (u8::from(d[a] < 0.0) << a));
                    assert!(
                        mask & (1 << octant) != 0,
                        "{camera:?} pixel {x},{y}: octant {octant} not in {mask:#010b}"
                    );
                }
            }
        }
        let axis = Camera {
            eye: Vec3::new(5.0, 5.0, 5.0),
            look_at: Vec3::new(5.0, 5.0, 0.0),
            up: Vec3::Y,
            fov_y_deg: 90.0,
        };
        // Looking down -z with x and y spanning both signs: the four octants below.
        assert_eq!(axis.basis(8, 8).unwrap().ray_octants(), 0b1111_0000);
    }
}
