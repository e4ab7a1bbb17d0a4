//! Where a volume's samples sit in the world: the index→world affine that every loader
//! fills, `world = origin + axes · (i, j, k)`, in f64, and the patient frame it is given in.
//!
//! It does not decide how the renderer uses the affine (see `render::world`); it only
//! checks that the affine can be used at all (finite, invertible) and answers questions
//! about it: its inverse, its spacing, its rotation when it has one.

use glam::{DMat3, DVec3};

use crate::error::{Error, Result};

/// The patient (or scanner) frame world coordinates are given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Space {
    /// x towards the patient's left, y posterior, z superior (DICOM, ITK/MetaImage, most
    /// NRRD from Slicer).
    Lps,
    /// x towards the patient's right, y anterior, z superior (NIfTI).
    Ras,
    /// No patient frame named: index space scaled by the spacing, or a frame the file does
    /// not say.
    #[default]
    Unknown,
}

impl Space {
    /// `LPS`, `RAS` or `unknown`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lps => "LPS",
            Self::Ras => "RAS",
            Self::Unknown => "unknown",
        }
    }
}

/// Largest |cos| between two unit axis directions that still counts as perpendicular: DICOM
/// orientations are written with about 6 decimals, so real files are orthogonal to ~1e-6;
/// 1e-4 rad is a 0.01 mm error at 100 mm if the rendering took such axes as perpendicular.
pub const ORTHOGONALITY_TOLERANCE: f64 = 1e-4;

/// The index→world affine of a volume: sample (i, j, k) is at `origin + axes · (i, j, k)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldTransform {
    /// World position of sample (0, 0, 0).
    pub origin: DVec3,
    /// Column a is the world step from one sample to the next along index axis a: its
    /// direction times its spacing.
    pub axes: DMat3,
    /// The frame the world coordinates are in.
    pub space: Space,
}

impl WorldTransform {
    /// Index space scaled by `spacing`, origin at zero: what a volume without an
    /// orientation gets (and `--world index` renders in).
    pub fn axis_aligned(spacing: [f32; 3]) -> Self {
        let s = spacing.map(f64::from);
        Self {
            origin: DVec3::ZERO,
            axes: DMat3::from_diagonal(DVec3::from(s)),
            space: Space::Unknown,
        }
    }

    /// An affine from its origin and axis steps; an error unless they are finite and the
    /// axes span 3D (the matrix is invertible).
    pub fn new(origin: DVec3, axes: DMat3, space: Space) -> Result<Self> {
        let world = Self {
            origin,
            axes,
            space,
        };
        world.validate()?;
        Ok(world)
    }

    /// Checks that the affine is finite and invertible.
    pub fn validate(&self) -> Result<()> {
        if !(self.origin.is_finite() && self.axes.is_finite()) {
            return Err(Error::BadVolume(format!(
                "the index-to-world transform is not finite ({})",
                self.describe_inline()
            )));
        }
        let lengths = self.spacing();
        if lengths.iter().any(|&l| l.is_nan() || l <= 0.0) {
            return Err(Error::BadVolume(format!(
                "the direction matrix is not invertible: an axis has zero length ({})",
                self.describe_inline()
            )));
        }
        // The determinant of the unit-length columns: 0 when they are coplanar, ±1 when
        // orthonormal, independent of the spacing.
        let unit = DMat3::from_cols(
            self.axes.x_axis / lengths[0],
            self.axes.y_axis / lengths[1],
            self.axes.z_axis / lengths[2],
        );
        if unit.determinant().abs() < 1e-6 {
            return Err(Error::BadVolume(format!(
                "the direction matrix is not invertible: its axes are coplanar ({})",
                self.describe_inline()
            )));
        }
        Ok(())
    }

    /// The distance between samples along each index axis (the column lengths).
    pub fn spacing(&self) -> [f64; 3] {
        [self.axes.x_axis, self.axes.y_axis, self.axes.z_axis].map(|c| c.length())
    }

    /// The same directions and origin with other spacings.
    pub fn with_spacing(&self, spacing: [f32; 3]) -> Self {
        let old = self.spacing();
        let scale = |c: DVec3, a: usize| c * (f64::from(spacing[a]) / old[a]);
        Self {
            axes: DMat3::from_cols(
                scale(self.axes.x_axis, 0),
                scale(self.axes.y_axis, 1),
                scale(self.axes.z_axis, 2),
            ),
            ..*self
        }
    }

    /// The unit world direction of each index axis, as the columns of a matrix.
    pub fn directions(&self) -> DMat3 {
        let s = self.spacing();
        DMat3::from_cols(
            self.axes.x_axis / s[0],
            self.axes.y_axis / s[1],
            self.axes.z_axis / s[2],
        )
    }

    /// The directions as an orthonormal matrix (a rotation, or a rotation and a mirror
    /// when the determinant is −1); an error naming the angle when two axes are not
    /// perpendicular within [`ORTHOGONALITY_TOLERANCE`] (a sheared grid).
    pub fn orthonormal_directions(&self) -> Result<DMat3> {
        let d = self.directions();
        let cols = [d.x_axis, d.y_axis, d.z_axis];
        for (a, b) in [(0, 1), (0, 2), (1, 2)] {
            let cos = cols[a].dot(cols[b]);
            if cos.abs() > ORTHOGONALITY_TOLERANCE {
                return Err(Error::BadVolume(format!(
                    "index axes {a} and {b} are {:.4}° apart, not perpendicular: isocast does not render sheared grids ({})",
                    cos.clamp(-1.0, 1.0).acos().to_degrees(),
                    self.describe_inline()
                )));
            }
        }
        // Gram–Schmidt: within the tolerance, the nearest exactly orthonormal frame.
        let x = cols[0];
        let y = (cols[1] - x * x.dot(cols[1])).normalize();
        let z = (cols[2] - x * x.dot(cols[2]) - y * y.dot(cols[2])).normalize();
        Ok(DMat3::from_cols(x, y, z))
    }

    /// Whether this is [`axis_aligned`](Self::axis_aligned) with some spacing.
    pub fn is_axis_aligned_at_origin(&self) -> bool {
        let m = self.axes;
        self.origin == DVec3::ZERO
            && m.x_axis.y == 0.0
            && m.x_axis.z == 0.0
            && m.y_axis.x == 0.0
            && m.y_axis.z == 0.0
            && m.z_axis.x == 0.0
            && m.z_axis.y == 0.0
            && m.x_axis.x > 0.0
            && m.y_axis.y > 0.0
            && m.z_axis.z > 0.0
    }

    /// World position of the (fractional) index position `index`.
    pub fn index_to_world(&self, index: DVec3) -> DVec3 {
        self.origin + self.axes * index
    }

    /// The inverse of `axes` (world vectors to index vectors).
    pub fn inverse_axes(&self) -> DMat3 {
        self.axes.inverse()
    }

    /// The (fractional) index position of world point `point`.
    pub fn world_to_index(&self, point: DVec3) -> DVec3 {
        self.inverse_axes() * (point - self.origin)
    }

    /// The 8 world corners of the sample box of a `dims` volume.
    pub fn box_corners(&self, dims: [u32; 3]) -> [DVec3; 8] {
        let hi = dims.map(|n| f64::from(n.saturating_sub(1)));
        std::array::from_fn(|c| {
            let index = DVec3::new(
                if c & 1 == 1 { hi[0] } else { 0.0 },
                if c & 2 == 2 { hi[1] } else { 0.0 },
                if c & 4 == 4 { hi[2] } else { 0.0 },
            );
            self.index_to_world(index)
        })
    }

    /// The world center of the sample box of a `dims` volume.
    pub fn box_center(&self, dims: [u32; 3]) -> DVec3 {
        self.index_to_world(DVec3::from(
            dims.map(|n| f64::from(n.saturating_sub(1)) * 0.5),
        ))
    }

    /// The affine as a 4×4 row-major matrix's three rows, `[m00 m01 m02 t0; …]`.
    pub fn rows(&self) -> [[f64; 4]; 3] {
        let m = self.axes;
        std::array::from_fn(|r| [m.x_axis[r], m.y_axis[r], m.z_axis[r], self.origin[r]])
    }

    fn describe_inline(&self) -> String {
        let r = self.rows();
        format!(
            "rows [{} {} {} | {}] [{} {} {} | {}] [{} {} {} | {}]",
            r[0][0],
            r[0][1],
            r[0][2],
            r[0][3],
            r[1][0],
            r[1][1],
            r[1][2],
            r[1][3],
            r[2][0],
            r[2][1],
            r[2][2],
            r[2][3]
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_maps_back_and_spacing_is_column_length() {
        let axes = DMat3::from_cols(
            DVec3::new(0.0, 2.0, 0.0),
            DVec3::new(-3.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 0.5),
        );
        let w = WorldTransform::new(DVec3::new(10.0, -4.0, 7.0), axes, Space::Lps).unwrap();
        assert_eq!(w.spacing(), [2.0, 3.0, 0.5]);
        let p = DVec3::new(1.5, 2.0, -3.0);
        assert!((w.world_to_index(w.index_to_world(p)) - p).length() < 1e-12);
        assert_eq!(w.index_to_world(DVec3::X), DVec3::new(10.0, -2.0, 7.0));
        assert!(w.orthonormal_directions().is_ok());
    }

    #[test]
    fn refuses_singular_sheared_and_non_finite_axes() {
        let shear = DMat3::from_cols(DVec3::X, DVec3::new(0.1, 1.0, 0.0), DVec3::Z);
        let w = WorldTransform::new(DVec3::ZERO, shear, Space::Ras).unwrap();
        let e = w.orthonormal_directions().unwrap_err().to_string();
        assert!(e.contains("not perpendicular"), "{e}");
        let flat = DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0));
        let e = WorldTransform::new(DVec3::ZERO, flat, Space::Ras)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not invertible"), "{e}");
        let zero = DMat3::from_cols(DVec3::X, DVec3::ZERO, DVec3::Z);
        assert!(WorldTransform::new(DVec3::ZERO, zero, Space::Ras).is_err());
        let nan = DVec3::new(f64::NAN, 0.0, 0.0);
        assert!(WorldTransform::new(nan, DMat3::IDENTITY, Space::Ras).is_err());
    }
}
