//! The viewer's camera: an orbit around the volume's centre (azimuth about +z, elevation,
//! a zoom factor on the framing distance, a pan of the look-at point), turned into an
//! isocast [`Camera`]; and the scripted camera paths of `--camera-path`.

use anyhow::{bail, Context as _, Result};
use glam::Vec3;

use crate::render::Camera;

/// Vertical field of view of the viewer, as `Camera::framing`'s.
pub const FOV_Y_DEG: f32 = 40.0;

/// An orbit around the centre of the box `[0, extent]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Degrees about +z (as `Camera::orbit`).
    pub azimuth_deg: f32,
    /// Degrees above the xy plane, within ±89.
    pub elevation_deg: f32,
    /// Distance as a multiple of the distance at which the box fills the view.
    pub zoom: f32,
    /// The look-at point's offset from the centre, in units of the box's half diagonal,
    /// along the view's right and up.
    pub pan: [f32; 2],
}

impl Default for OrbitCamera {
    /// `Camera::framing`'s view.
    fn default() -> Self {
        Self::new(-60.0, 25.0, 1.0)
    }
}

impl OrbitCamera {
    /// An orbit with no pan.
    pub fn new(azimuth_deg: f32, elevation_deg: f32, zoom: f32) -> Self {
        Self {
            azimuth_deg,
            elevation_deg: elevation_deg.clamp(-89.0, 89.0),
            zoom,
            pan: [0.0; 2],
        }
    }

    /// The isocast camera of this orbit for a volume of `extent` (world units).
    pub fn camera(&self, extent: [f32; 3]) -> Camera {
        let base = Camera::orbit(extent, self.azimuth_deg, self.elevation_deg, FOV_Y_DEG);
        let radius = (Vec3::from(extent) * 0.5).length().max(1e-3);
        let forward = (base.look_at - base.eye).normalize();
        let right = forward.cross(base.up).normalize();
        let up = right.cross(forward);
        let look_at = base.look_at + (right * self.pan[0] + up * self.pan[1]) * radius;
        Camera {
            eye: look_at + (base.eye - base.look_at) * self.zoom,
            look_at,
            ..base
        }
    }

    /// The camera turned by a mouse drag of `dx`, `dy` pixels.
    pub fn orbit_by(&mut self, dx: f32, dy: f32) {
        self.azimuth_deg -= dx * 0.4;
        self.elevation_deg = (self.elevation_deg + dy * 0.4).clamp(-89.0, 89.0);
    }

    /// The look-at point moved by a drag of `dx`, `dy` pixels in a window `height` high.
    pub fn pan_by(&mut self, dx: f32, dy: f32, height: f32) {
        let scale = 2.0 * self.zoom / height.max(1.0);
        self.pan[0] -= dx * scale;
        self.pan[1] += dy * scale;
    }

    /// Closer (`steps` > 0) or farther by 10 % a step.
    pub fn zoom_by(&mut self, steps: f32) {
        self.zoom = (self.zoom * 0.9f32.powf(steps)).clamp(0.05, 20.0);
    }
}

/// Keyframes `AZ,EL[,ZOOM]` separated by `;`, for `--camera-path`.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraPath(
    /// The keyframes, at least one.
    pub Vec<OrbitCamera>,
);

impl std::str::FromStr for CameraPath {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        parse_path(s).map_err(|e| format!("{e:#}"))
    }
}

fn parse_path(s: &str) -> Result<CameraPath> {
    let mut keys = Vec::new();
    for key in s.split(';').map(str::trim).filter(|k| !k.is_empty()) {
        let numbers = key
            .split(',')
            .map(|n| n.trim().parse::<f32>().ok().filter(|v| v.is_finite()))
            .collect::<Option<Vec<f32>>>()
            .with_context(|| format!("camera keyframe \"{key}\" is not AZ,EL[,ZOOM] numbers"))?;
        let camera = match numbers[..] {
            [az, el] => OrbitCamera::new(az, el, 1.0),
            [az, el, zoom] if zoom > 0.0 => OrbitCamera::new(az, el, zoom),
            [_, _, _] => bail!("camera keyframe \"{key}\": the zoom must be positive"),
            _ => bail!("camera keyframe \"{key}\" is not AZ,EL[,ZOOM]"),
        };
        keys.push(camera);
    }
    if keys.is_empty() {
        bail!("the camera path has no keyframe");
    }
    Ok(CameraPath(keys))
}

impl CameraPath {
    /// The camera of frame `frame` of `frames`: keyframes evenly spaced, linear in between,
    /// the first frame at the first keyframe and the last at the last.
    pub fn at(&self, frame: u32, frames: u32) -> OrbitCamera {
        let keys = &self.0;
        if keys.len() == 1 || frames <= 1 {
            return keys[keys.len() - 1];
        }
        let s = frame.min(frames - 1) as f32 / (frames - 1) as f32 * (keys.len() - 1) as f32;
        let i = (s.floor() as usize).min(keys.len() - 2);
        let f = s - i as f32;
        let (a, b) = (keys[i], keys[i + 1]);
        if frame + 1 >= frames {
            return b;
        }
        let lerp = |x: f32, y: f32| x + (y - x) * f;
        OrbitCamera::new(
            lerp(a.azimuth_deg, b.azimuth_deg),
            lerp(a.elevation_deg, b.elevation_deg),
            lerp(a.zoom, b.zoom),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_and_end_at_their_last_keyframe() {
        let path: CameraPath = "0,10; 90,30,0.5".parse().unwrap();
        assert_eq!(path.at(0, 5), OrbitCamera::new(0.0, 10.0, 1.0));
        assert_eq!(path.at(4, 5), OrbitCamera::new(90.0, 30.0, 0.5));
        assert_eq!(path.at(2, 5).azimuth_deg, 45.0);
        assert!("1,2,3,4".parse::<CameraPath>().is_err());
        assert!("a,b".parse::<CameraPath>().is_err());
        assert!("1,2,-1".parse::<CameraPath>().is_err());
        assert!("".parse::<CameraPath>().is_err());
    }

    #[test]
    fn the_default_orbit_is_the_framing_view() {
        let extent = [10.0, 20.0, 30.0];
        let a = OrbitCamera::default().camera(extent);
        let b = Camera::framing(extent);
        assert!((a.eye - b.eye).length() < 1e-4 && (a.look_at - b.look_at).length() < 1e-4);
    }
}
