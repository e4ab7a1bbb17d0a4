//! Several isosurfaces in one frame: each an iso value with its own colour and opacity,
//! and the order the kernel composites them in.
//!
//! The surfaces of one field are nested: {f ≥ a} holds {f ≥ b} for a < b, so a ray that
//! starts outside every object meets a lower iso value first. A surface above the lowest
//! opaque one can therefore never be reached (the opaque one ends the ray first, caps at
//! the box face included, where the lower iso value is composited first): the frame drops
//! it, and a frame left with one opaque surface is the single-surface kernel, exactly.

use crate::error::{invalid, Result};
pub use crate::render::kernels::ids::MAX_SURFACES;

/// Accumulated opacity at which a ray stops compositing: what lies behind could change a
/// channel by at most 0.005 (1.3/255).
pub const ALPHA_STOP: f32 = 0.995;

/// One isosurface: iso value (data units), diffuse colour and opacity.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Surface {
    /// Iso value in data units.
    pub iso: f32,
    /// Diffuse colour r, g, b in 0..=1.
    pub color: [f32; 3],
    /// Opacity in (0, 1]; 1 is opaque.
    pub opacity: f32,
}

impl Surface {
    /// An opaque surface.
    pub fn opaque(iso: f32, color: [f32; 3]) -> Self {
        Self {
            iso,
            color,
            opacity: 1.0,
        }
    }

    /// Whether the surface ends the rays that cross it.
    pub fn is_opaque(&self) -> bool {
        self.opacity >= 1.0
    }

    fn validate(&self) -> Result<()> {
        if !self.iso.is_finite() {
            return Err(invalid(
                "surface",
                format!("iso value {} is not a finite number", self.iso),
            ));
        }
        if !(self.opacity > 0.0 && self.opacity <= 1.0) {
            return Err(invalid(
                "surface",
                format!("opacity {} must be in (0, 1]", self.opacity),
            ));
        }
        if !self.color.iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(invalid(
                "surface",
                format!("colour {:?} must be in 0..=1", self.color),
            ));
        }
        Ok(())
    }
}

/// A frame's list of surfaces (up to [`MAX_SURFACES`]); empty means the one opaque
/// surface of `RenderSettings::iso` and `diffuse`. A fixed-size list, so that settings
/// stay `Copy`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Surfaces {
    items: [Option<Surface>; MAX_SURFACES],
}

impl Surfaces {
    /// The list of `surfaces`, in the given order (which names them in per-surface outputs).
    pub fn new(surfaces: &[Surface]) -> Result<Self> {
        if surfaces.len() > MAX_SURFACES {
            return Err(invalid(
                "surfaces",
                format!("{} is over the maximum of {MAX_SURFACES}", surfaces.len()),
            ));
        }
        let mut items = [None; MAX_SURFACES];
        for (slot, surface) in items.iter_mut().zip(surfaces) {
            surface.validate()?;
            *slot = Some(*surface);
        }
        Ok(Self { items })
    }

    /// The surfaces in list order.
    pub fn as_vec(&self) -> Vec<Surface> {
        self.items.iter().flatten().copied().collect()
    }

    /// Whether no surface was given.
    pub fn is_empty(&self) -> bool {
        self.items[0].is_none()
    }

    /// Checks every surface (a list built field by field may hold bad values).
    pub fn validate(&self) -> Result<()> {
        self.items.iter().flatten().try_for_each(Surface::validate)
    }
}

/// The surfaces a frame composites, lowest iso value first, with each one's index in the
/// caller's list; those that no ray can reach (above the lowest opaque iso value) dropped.
/// Equal iso values keep the list's order. `uncapped_cuts`: clip faces without caps, where
/// a ray may start inside every object and meet the inner surfaces first, so none is
/// dropped.
pub(crate) fn composite_order(surfaces: &[Surface], uncapped_cuts: bool) -> Vec<(usize, Surface)> {
    let mut order: Vec<(usize, Surface)> = surfaces.iter().copied().enumerate().collect();
    order.sort_by(|a, b| a.1.iso.total_cmp(&b.1.iso));
    if let Some(first_opaque) = order.iter().position(|(_, s)| s.is_opaque()) {
        if !uncapped_cuts {
            order.truncate(first_opaque + 1);
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    fn surface(iso: f32, opacity: f32) -> Surface {
        Surface {
            iso,
            color: [0.5; 3],
            opacity,
        }
    }

    #[test]
    fn order_sorts_by_iso_and_stops_at_the_first_opaque() {
        let list = [
            surface(3.0, 0.5),
            surface(1.0, 0.4),
            surface(2.0, 1.0),
            surface(2.5, 1.0),
        ];
        let order: Vec<usize> = composite_order(&list, false)
            .iter()
            .map(|(i, _)| *i)
            .collect();
        assert_eq!(order, [1, 2]);
        let transparent = [surface(2.0, 0.3), surface(1.0, 0.3)];
        let order: Vec<usize> = composite_order(&transparent, false)
            .iter()
            .map(|(i, _)| *i)
            .collect();
        assert_eq!(order, [1, 0]);
    }

    #[test]
    fn bad_surfaces_are_refused() {
        assert!(Surfaces::new(&[surface(1.0, 0.0)]).is_err());
        assert!(Surfaces::new(&[surface(f32::NAN, 1.0)]).is_err());
        assert!(Surfaces::new(&[surface(1.0, 1.5)]).is_err());
        assert!(Surfaces::new(&[surface(1.0, 1.0); MAX_SURFACES + 1]).is_err());
        let list = Surfaces::new(&[surface(1.0, 1.0), surface(2.0, 0.5)]).unwrap();
        assert_eq!(list.as_vec().len(), 2);
        assert!(Surfaces::default().is_empty());
    }
}
