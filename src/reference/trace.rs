//! One ray against the surface, by the definition in the README's conventions: the
//! object is {f ≥ iso}; a ray that enters the volume's box inside it hits the box there
//! (a cap); otherwise it hits at the first point where f ≥ iso.
//!
//! The walk does not step cells as Amanatides & Woo do (as the kernel does): it merges
//! the ray's crossings of the integer planes, each computed afresh from its plane index,
//! and takes the cell of each piece between two crossings from the piece's midpoint, so
//! a crossing through an edge or a corner needs no tie rule.

use glam::DVec3;

use super::composite::cell_crossings;
use super::cubic;
use super::field::{corner_range, gradient_in, local, segment_cubic, value_in, Corners, Trilinear};
pub use super::walk::Cuts;
use super::walk::{axis, cell_base, tolerance, vanishing, BoxRay};

/// What a ray's hit is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum HitKind {
    /// No hit.
    Miss,
    /// The surface, where the interpolant's gradient is its normal.
    Surface,
    /// The box face where the ray enters the volume inside the object (or the eye, when
    /// it is inside the object): the normal is the face's (the view direction's).
    Cap,
    /// The surface where the gradient vanishes (a plateau f ≡ iso, a critical point): the
    /// normal is the documented fallback.
    Flat,
}

/// A ray's hit: distance, kind, and the normal's gradient direction in world units
/// (pointing into the object; shading uses its negative).
#[derive(Clone, Copy, Debug)]
pub struct RayHit {
    /// Distance from the eye along the unit ray (world units).
    pub t: f64,
    /// What was hit.
    pub kind: HitKind,
    /// World gradient at the hit (the exact trilinear gradient for `Surface`).
    pub gradient: DVec3,
}

/// The first hit of the ray from `eye` along unit `dir_world` (world units, t ≥ 0).
pub fn trace(
    field: &Trilinear<'_>,
    spacing: DVec3,
    eye: DVec3,
    dir_world: DVec3,
    iso: f64,
) -> Option<RayHit> {
    trace_cut(field, spacing, eye, dir_world, iso, &Cuts::none())
}

/// The first hit of the ray within the region `cuts` keep.
pub fn trace_cut(
    field: &Trilinear<'_>,
    spacing: DVec3,
    eye: DVec3,
    dir_world: DVec3,
    iso: f64,
    cuts: &Cuts,
) -> Option<RayHit> {
    let ray = BoxRay::new(field.dims(), spacing, eye, dir_world, cuts)?;
    let (o, d) = (ray.o, ray.d);
    let cell0 = field.cell_of(ray.p0);
    let c0 = field.corners(cell0);
    let inside = value_in(&c0, local(cell0, ray.p0)) - iso >= -tolerance(&c0, iso);
    if inside && ray.entry_capped() {
        return Some(RayHit {
            t: ray.t0,
            kind: HitKind::Cap,
            gradient: ray.entry_gradient(dir_world),
        });
    }
    let mut previous: Option<([u32; 3], Corners)> = None;
    for piece in ray.pieces(field) {
        let (cell, c) = (piece.cell, piece.corners);
        let tol = tolerance(&c, iso);
        let (c_lo, c_hi) = corner_range(&c);
        if c_lo <= iso + tol && iso - tol <= c_hi {
            // From inside an uncapped cut: the first point where the ray leaves the object.
            let root = if inside {
                cell_crossings(&c, cell, o, d, piece.t_in, piece.t_out, iso, true)
                    .first()
                    .map(|&(t, _)| t)
            } else {
                first_root(&c, cell, o, d, piece.t_in, piece.t_out, iso)
            };
            if let Some(th) = root {
                let p = o + d * th;
                let g = gradient_in(&c, local(cell, p));
                if g.length() > vanishing(&c, iso) {
                    return Some(RayHit {
                        t: th,
                        kind: HitKind::Surface,
                        gradient: g / spacing,
                    });
                }
                let floor = vanishing(&c, iso);
                let gradient = fallback_gradient(
                    field,
                    previous,
                    p,
                    spacing,
                    floor,
                    piece.entered_by,
                    dir_world,
                );
                return Some(RayHit {
                    t: th,
                    kind: HitKind::Flat,
                    gradient,
                });
            }
        }
        previous = Some((cell, c));
    }
    None
}

/// The normal where the hit cell's gradient vanishes, first of: the gradient of the cell
/// the ray came from (a plateau's rim, seen from outside); central differences one voxel
/// wide; the face the ray entered the cell through; the view direction.
fn fallback_gradient(
    field: &Trilinear<'_>,
    previous: Option<([u32; 3], Corners)>,
    p: DVec3,
    spacing: DVec3,
    floor: f64,
    entered_by: Option<usize>,
    dir_world: DVec3,
) -> DVec3 {
    if let Some((cell, c)) = previous {
        let g = gradient_in(&c, local(cell, p));
        if g.length() > floor {
            return g / spacing;
        }
    }
    let central = DVec3::from(std::array::from_fn::<f64, 3, _>(|a| {
        (field.value(p + axis(a)) - field.value(p - axis(a))) / 2.0
    }));
    if central.length() > floor {
        return central / spacing;
    }
    match entered_by {
        Some(a) => axis(a) * dir_world[a].signum(),
        None => dir_world,
    }
}

/// The first t in [ta, tb] where the interpolant of `cell` reaches `iso` along the ray.
fn first_root(
    c: &Corners,
    cell: [u32; 3],
    o: DVec3,
    d: DVec3,
    ta: f64,
    tb: f64,
    iso: f64,
) -> Option<f64> {
    let tol = tolerance(c, iso);
    let g = |t: f64| value_in(c, local(cell, o + d * t)) - iso;
    if g(ta) >= -tol {
        return Some(ta);
    }
    let len = tb - ta;
    let coefficients = segment_cubic(c, o + d * ta - cell_base(cell), d * len, iso);
    cubic::candidates(&coefficients)
        .into_iter()
        .map(|u| ta + u * len)
        .find(|&t| g(t) >= -tol)
}
