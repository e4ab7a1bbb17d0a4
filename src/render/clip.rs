//! Clipping: up to [`MAX_CLIP_PLANES`] half-spaces and an axis-aligned crop box, in world
//! coordinates, and whether the cut faces are capped.
//!
//! The kept region is the volume's box ∩ the crop box ∩ every half-space {n·x ≤ d}. Rays
//! are cut to it analytically before the traversal (glsl/ray.glsl `volume_entry`), so the
//! skipping traversal and the exact methods stay exact. A cut face that passes through
//! the inside of an object (the interpolated value there at or above the iso value) is a
//! cap when `caps` is on: the face itself is drawn there, shaded with its normal; with
//! caps off the ray goes on inside the object and the surface is seen from within. The
//! volume's own box faces are always capped (the object's definition, README
//! "Conventions").

use glam::DVec3;

use crate::error::{invalid, Result};

pub use crate::render::kernels::ids::{MAX_CLIP_FACES, MAX_CLIP_PLANES};

/// The half-space {x : normal·x ≤ offset} (world units; the normal need not be unit).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ClipPlane {
    /// Outward normal of the kept side (the side where normal·x ≤ offset is kept).
    pub normal: [f32; 3],
    /// The plane's offset d.
    pub offset: f32,
}

impl ClipPlane {
    /// The half-space normal·x ≤ offset.
    pub fn new(normal: [f32; 3], offset: f32) -> Self {
        Self { normal, offset }
    }

    fn validate(&self) -> Result<()> {
        let n = self.normal;
        if !(n.iter().all(|v| v.is_finite()) && self.offset.is_finite()) {
            return Err(invalid("clip plane", format!("{self:?} must be finite")));
        }
        if n.iter().all(|&v| v == 0.0) {
            return Err(invalid("clip plane", "the normal must not be zero"));
        }
        Ok(())
    }
}

/// An axis-aligned box [lo, hi] in world coordinates: what lies outside it is cut away.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CropBox {
    /// The low corner.
    pub lo: [f32; 3],
    /// The high corner.
    pub hi: [f32; 3],
}

impl CropBox {
    /// Its six faces as half-spaces: −x ≤ −lo.x, x ≤ hi.x, then y, then z.
    pub fn faces(&self) -> [ClipPlane; 6] {
        std::array::from_fn(|k| {
            let axis = k / 2;
            let mut normal = [0.0; 3];
            if k % 2 == 0 {
                normal[axis] = -1.0;
                ClipPlane::new(normal, -self.lo[axis])
            } else {
                normal[axis] = 1.0;
                ClipPlane::new(normal, self.hi[axis])
            }
        })
    }
}

/// Which cut face a cap lies on: a clip plane (by its index) or a face of the crop box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ClipFace {
    /// Clip plane `k` of the list.
    Plane(usize),
    /// The crop box's face across `axis` (0, 1, 2), its low side or high side.
    Crop {
        /// The axis the face is perpendicular to.
        axis: usize,
        /// Whether it is the face at `hi` (else at `lo`).
        high: bool,
    },
}

impl ClipFace {
    /// The face of index `k` in [`Clip::faces`]' order.
    pub fn from_index(k: usize, planes: usize) -> Self {
        if k < planes {
            Self::Plane(k)
        } else {
            let j = k - planes;
            Self::Crop {
                axis: j / 2,
                high: j % 2 == 1,
            }
        }
    }
}

/// A frame's clipping: planes, crop box and caps. A fixed-size list, so that settings stay
/// `Copy`; the default cuts nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clip {
    planes: [ClipPlane; MAX_CLIP_FACES],
    plane_count: usize,
    crop: Option<CropBox>,
    /// Draw the cut faces where they pass through an object (default on).
    pub caps: bool,
}

impl Default for Clip {
    fn default() -> Self {
        Self {
            planes: [ClipPlane::default(); MAX_CLIP_FACES],
            plane_count: 0,
            crop: None,
            caps: true,
        }
    }
}

impl Clip {
    /// Nothing cut away.
    pub fn none() -> Self {
        Self::default()
    }

    /// These planes and crop box; an error for more than [`MAX_CLIP_PLANES`] planes or a
    /// bad plane or box.
    pub fn new(planes: &[ClipPlane], crop: Option<CropBox>, caps: bool) -> Result<Self> {
        if planes.len() > MAX_CLIP_PLANES {
            return Err(invalid(
                "clip planes",
                format!("{} given, at most {MAX_CLIP_PLANES}", planes.len()),
            ));
        }
        let mut clip = Self {
            crop,
            caps,
            ..Self::default()
        };
        clip.planes[..planes.len()].copy_from_slice(planes);
        clip.plane_count = planes.len();
        clip.validate()?;
        Ok(clip)
    }

    /// Whether anything is cut away.
    pub fn is_active(&self) -> bool {
        self.plane_count > 0 || self.crop.is_some()
    }

    /// The clip planes.
    pub fn planes(&self) -> &[ClipPlane] {
        &self.planes[..self.plane_count]
    }

    /// The crop box.
    pub fn crop(&self) -> Option<CropBox> {
        self.crop
    }

    /// Every face rays are cut with: the planes, then the crop box's six faces.
    pub fn faces(&self) -> Vec<ClipPlane> {
        let mut faces = self.planes().to_vec();
        if let Some(crop) = self.crop {
            faces.extend(crop.faces());
        }
        faces
    }

    /// Which face the `k`-th of [`faces`](Self::faces) is.
    pub fn face(&self, k: usize) -> ClipFace {
        ClipFace::from_index(k, self.plane_count)
    }

    /// The same cut with every face moved by `map` (normal, offset) → (normal, offset),
    /// the crop box turned into planes (a rigid motion need not keep it axis-aligned).
    /// Face indices are kept.
    pub(crate) fn mapped(&self, map: impl Fn(DVec3, f64) -> (DVec3, f64)) -> Self {
        let faces = self.faces();
        let mut out = Self {
            caps: self.caps,
            plane_count: faces.len(),
            ..Self::default()
        };
        for (slot, face) in out.planes.iter_mut().zip(&faces) {
            let (n, d) = map(
                DVec3::from(face.normal.map(f64::from)),
                f64::from(face.offset),
            );
            *slot = ClipPlane::new(n.as_vec3().to_array(), d as f32);
        }
        out
    }

    /// Checks planes and box.
    pub fn validate(&self) -> Result<()> {
        if self.plane_count > MAX_CLIP_FACES
            || self.plane_count + if self.crop.is_some() { 6 } else { 0 } > MAX_CLIP_FACES
        {
            return Err(invalid(
                "clip planes",
                format!("at most {MAX_CLIP_PLANES} planes and a crop box"),
            ));
        }
        for plane in self.planes() {
            plane.validate()?;
        }
        if let Some(CropBox { lo, hi }) = self.crop {
            if !(lo.iter().chain(&hi).all(|v| v.is_finite()) && (0..3).all(|a| lo[a] < hi[a])) {
                return Err(invalid(
                    "crop box",
                    format!("{lo:?}..{hi:?} must be finite with lo < hi on every axis"),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_faces_keep_the_box() {
        let b = CropBox {
            lo: [1.0, 2.0, 3.0],
            hi: [4.0, 5.0, 6.0],
        };
        let inside = |p: [f32; 3]| {
            b.faces()
                .iter()
                .all(|f| f.normal[0] * p[0] + f.normal[1] * p[1] + f.normal[2] * p[2] <= f.offset)
        };
        assert!(inside([2.0, 3.0, 4.0]));
        assert!(inside([1.0, 5.0, 6.0]));
        assert!(!inside([0.9, 3.0, 4.0]));
        assert!(!inside([2.0, 5.1, 4.0]));
        assert!(!inside([2.0, 3.0, 2.0]));
    }

    #[test]
    fn bad_clips_are_refused() {
        let p = ClipPlane::new([1.0, 0.0, 0.0], 3.0);
        assert!(Clip::new(&[p; 7], None, true).is_err());
        assert!(Clip::new(&[ClipPlane::new([0.0; 3], 1.0)], None, true).is_err());
        assert!(Clip::new(&[ClipPlane::new([f32::NAN, 0.0, 0.0], 1.0)], None, true).is_err());
        let flat = CropBox {
            lo: [0.0; 3],
            hi: [1.0, 0.0, 1.0],
        };
        assert!(Clip::new(&[], Some(flat), true).is_err());
        let clip = Clip::new(
            &[p; 6],
            Some(CropBox {
                lo: [0.0; 3],
                hi: [1.0; 3],
            }),
            false,
        )
        .unwrap();
        assert_eq!(clip.faces().len(), 12);
        assert_eq!(
            clip.face(7),
            ClipFace::Crop {
                axis: 0,
                high: true
            }
        );
        assert_eq!(clip.mapped(|n, d| (n, d)).faces(), clip.faces());
    }
}
