//! Several surfaces against the reference: every crossing of every surface along each
//! ray in f64, shaded and composited front to back as the README's conventions define it
//! (a crossing is where the ray enters or leaves {f ≥ iso} within the box, box faces
//! included; opacity accumulates until `ALPHA_STOP` or an opaque crossing).
//!
//! Crossings come from the closed-form roots of each cell's cubic (`cubic::candidates`),
//! kept where the side of the surface differs before and after them, judged on the
//! trilinear function itself at the midpoints between candidates, so a tangent touch is
//! no crossing and a plateau at the iso value is inside. Nothing is pruned: surfaces an
//! opaque one hides are traced too.

use glam::DVec3;

use super::cubic;
use super::field::{corner_range, gradient_in, local, segment_cubic, value_in, Corners, Trilinear};
use super::walk::{axis, cell_base, tolerance, vanishing, BoxRay, Cuts};
use crate::render::{Light, RenderSettings, Surface, ALPHA_STOP};

/// One crossing of one surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Distance from the eye (world units).
    pub t: f64,
    /// The surface's index in the settings' list.
    pub surface: usize,
    /// Whether the ray enters the surface's object here (else it leaves it).
    pub entering: bool,
    /// Gradient direction of the normal (world units; the face's on a cap).
    pub gradient: DVec3,
}

/// A pixel of the reference composite.
#[derive(Clone, Debug)]
pub struct CompositePixel {
    /// Colour and opacity in 0..=1, composited over the background.
    pub rgba: [f64; 4],
    /// The crossings the composite used, in ray order.
    pub crossings: Vec<Crossing>,
}

impl CompositePixel {
    /// The first crossing's distance, `+inf` for none.
    pub fn depth(&self) -> f64 {
        self.crossings.first().map_or(f64::INFINITY, |c| c.t)
    }

    /// Surface `index`'s first crossing, `+inf` when the ray ends before one.
    pub fn surface_depth(&self, index: usize) -> f64 {
        self.crossings
            .iter()
            .find(|c| c.surface == index)
            .map_or(f64::INFINITY, |c| c.t)
    }
}

/// Every crossing of the ray with every surface, in ray order. Ties (caps, a cell corner
/// on two surfaces) go lower iso value first on the way in, higher first on the way out.
pub fn crossings(
    field: &Trilinear<'_>,
    spacing: DVec3,
    eye: DVec3,
    dir_world: DVec3,
    surfaces: &[Surface],
    cuts: &Cuts,
) -> Vec<Crossing> {
    let Some(ray) = BoxRay::new(field.dims(), spacing, eye, dir_world, cuts) else {
        return Vec::new();
    };
    let isos: Vec<f64> = surfaces.iter().map(|s| f64::from(s.iso)).collect();
    let (o, d) = (ray.o, ray.d);
    let mut out = Vec::new();
    let cell0 = field.cell_of(ray.p0);
    let c0 = field.corners(cell0);
    let f0 = value_in(&c0, local(cell0, ray.p0));
    let entry_gradient = ray.entry_gradient(dir_world);
    let mut inside: Vec<bool> = isos
        .iter()
        .map(|&iso| f0 - iso >= -tolerance(&c0, iso))
        .collect();
    for (i, _) in inside
        .iter()
        .enumerate()
        .filter(|(_, &inside)| inside && ray.entry_capped())
    {
        out.push(Crossing {
            t: ray.t0,
            surface: i,
            entering: true,
            gradient: entry_gradient,
        });
    }
    for piece in ray.pieces(field) {
        let c = &piece.corners;
        let mut found = Vec::new();
        for (i, &iso) in isos.iter().enumerate() {
            for (t, entering) in
                cell_crossings(c, piece.cell, o, d, piece.t_in, piece.t_out, iso, inside[i])
            {
                inside[i] = entering;
                let p = o + d * t;
                let g = gradient_in(c, local(piece.cell, p));
                let gradient = if g.length() > vanishing(c, iso) {
                    g / spacing
                } else {
                    match piece.entered_by {
                        Some(a) => axis(a) * dir_world[a].signum(),
                        None => dir_world,
                    }
                };
                found.push(Crossing {
                    t,
                    surface: i,
                    entering,
                    gradient,
                });
            }
        }
        found.sort_by(|a, b| a.t.total_cmp(&b.t).then(tie_order(a, b, &isos)));
        out.extend(found);
    }
    let exit_gradient = ray.exit_gradient();
    let mut leaving: Vec<usize> = (0..isos.len())
        .filter(|&i| inside[i] && ray.exit_capped())
        .collect();
    leaving.sort_by(|&a, &b| isos[b].total_cmp(&isos[a]));
    out.extend(leaving.into_iter().map(|i| Crossing {
        t: ray.t_far,
        surface: i,
        entering: false,
        gradient: exit_gradient,
    }));
    out
}

fn tie_order(a: &Crossing, b: &Crossing, isos: &[f64]) -> std::cmp::Ordering {
    let by_iso = isos[a.surface].total_cmp(&isos[b.surface]);
    if a.entering {
        by_iso
    } else {
        by_iso.reverse()
    }
}

/// The crossings of one surface in the piece [ta, tb] of `cell`, as (t, entering), given
/// whether the ray is inside the object at ta.
#[allow(clippy::too_many_arguments)]
pub(crate) fn cell_crossings(
    c: &Corners,
    cell: [u32; 3],
    o: DVec3,
    d: DVec3,
    ta: f64,
    tb: f64,
    iso: f64,
    mut inside: bool,
) -> Vec<(f64, bool)> {
    let tol = tolerance(c, iso);
    let (lo, hi) = corner_range(c);
    let g = |t: f64| value_in(c, local(cell, o + d * t)) - iso;
    let mut out = Vec::new();
    if !(lo <= iso + tol && iso - tol <= hi) {
        // No part of the surface here: the side is the cell's.
        let now = lo >= iso - tol;
        if now != inside {
            out.push((ta, now));
        }
        return out;
    }
    let len = tb - ta;
    let coefficients = segment_cubic(c, o + d * ta - cell_base(cell), d * len, iso);
    let mut ends: Vec<f64> = cubic::candidates(&coefficients)
        .into_iter()
        .map(|u| ta + u * len)
        .filter(|&t| t > ta && t < tb)
        .collect();
    ends.insert(0, ta);
    ends.push(tb);
    // The side on each sub-interval between candidate roots, from its midpoint: a change
    // from the side so far is a crossing at the sub-interval's start (the entry point
    // itself for the first: a root there, or rounding at the last cell's exit).
    for w in ends.windows(2) {
        let now = g(0.5 * (w[0] + w[1])) >= -tol;
        if now != inside {
            inside = now;
            out.push((w[0], now));
        }
    }
    out
}

/// Phong as the kernel shades (glsl/shading.glsl), in f64: two-sided, the normal against
/// the gradient.
pub fn phong(
    settings: &RenderSettings,
    gradient: DVec3,
    dir_world: DVec3,
    base: [f32; 3],
) -> DVec3 {
    let v = -dir_world;
    let len = gradient.length();
    let mut n = if len > 0.0 { -gradient / len } else { v };
    if n.dot(v) < 0.0 {
        n = -n;
    }
    let l = match settings.light {
        Light::Headlight => v,
        Light::Direction(d) => DVec3::from(d.map(f64::from)).normalize(),
    };
    let diffuse = n.dot(l).max(0.0);
    let reflected = n * (2.0 * n.dot(l)) - l;
    let spec = if diffuse > 0.0 {
        reflected
            .dot(v)
            .max(0.0)
            .powf(f64::from(settings.shininess))
    } else {
        0.0
    };
    let ambient = f64::from(settings.ambient);
    DVec3::from(base.map(f64::from)) * (ambient + (1.0 - ambient) * diffuse)
        + DVec3::from(settings.specular.map(f64::from)) * spec
}

/// The composite of one ray's crossings: front to back until `ALPHA_STOP` or an opaque
/// surface, over the background.
pub fn composite(
    settings: &RenderSettings,
    surfaces: &[Surface],
    dir_world: DVec3,
    all: Vec<Crossing>,
) -> CompositePixel {
    let (mut rgb, mut alpha) = (DVec3::ZERO, 0.0f64);
    let mut used = Vec::new();
    for crossing in all {
        if alpha >= f64::from(ALPHA_STOP) {
            break;
        }
        let surface = &surfaces[crossing.surface];
        let opacity = f64::from(surface.opacity);
        let shade = phong(settings, crossing.gradient, dir_world, surface.color);
        let w = (1.0 - alpha) * opacity;
        rgb += shade * w;
        alpha = if surface.is_opaque() { 1.0 } else { alpha + w };
        used.push(crossing);
    }
    let bg = settings.background.map(f64::from);
    let rest = 1.0 - alpha;
    let rgba = [
        rgb.x + rest * bg[0],
        rgb.y + rest * bg[1],
        rgb.z + rest * bg[2],
        alpha + rest * bg[3],
    ]
    .map(|v| v.clamp(0.0, 1.0));
    CompositePixel {
        rgba,
        crossings: used,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_double_crossing_in_one_cell_is_two_crossings() {
        // f = y + z − 2yz: along y = z = t it is 2t(1 − t), rising to ½ and falling back.
        let c: Corners = [0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0];
        let o = DVec3::new(0.5, 0.0, 0.0);
        let d = DVec3::new(0.0, 1.0, 1.0);
        let found = cell_crossings(&c, [0, 0, 0], o, d, 0.0, 1.0, 0.4, false);
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(found[0].1 && !found[1].1);
        assert!(found[0].0 < found[1].0);
        // f(t) = 2t(1 - t) = 0.4 at t = (1 ∓ √0.2) / 2.
        let r = 0.2f64.sqrt();
        assert!((found[0].0 - (1.0 - r) / 2.0).abs() < 1e-12);
        assert!((found[1].0 - (1.0 + r) / 2.0).abs() < 1e-12);
    }
}
