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

/// Slack for rounding when comparing with the iso value: far below any value difference
/// that data can hold, far above f64 rounding of a trilinear evaluation.
pub(crate) fn tolerance(c: &Corners, iso: f64) -> f64 {
    1e-12 * magnitude(c, iso)
}

fn magnitude(c: &Corners, iso: f64) -> f64 {
    c.iter().fold(iso.abs(), |m, v| m.max(v.abs()))
}

/// A gradient below this (per voxel) vanishes: a real surface's is orders of magnitude
/// steeper, and at a touch found within 1e-8 of a critical point the gradient is only
/// rounding, its direction meaningless (the kernel uses 1e-6 of the iso value).
pub(crate) fn vanishing(c: &Corners, iso: f64) -> f64 {
    1e-6 * magnitude(c, iso)
}

pub(crate) fn cell_base(cell: [u32; 3]) -> DVec3 {
    DVec3::new(f64::from(cell[0]), f64::from(cell[1]), f64::from(cell[2]))
}

/// Clip faces in the frame the ray is given in: each keeps {x : n·x ≤ d}; `caps`: whether
/// a face through an object is drawn (src/render/clip.rs).
#[derive(Clone, Debug, Default)]
pub struct Cuts {
    /// (n, d) of each face.
    pub faces: Vec<(DVec3, f64)>,
    /// Draw the faces where they pass through an object.
    pub caps: bool,
}

impl Cuts {
    /// Nothing cut.
    pub fn none() -> Self {
        Self::default()
    }
}

/// A ray clipped to the volume's box [0, dims − 1] and the cuts, in index space: o + d·t
/// is the index position at world distance t.
pub(crate) struct BoxRay {
    pub o: DVec3,
    pub d: DVec3,
    /// Where the ray enters the kept region (0 for an eye inside it) and leaves it.
    pub t0: f64,
    pub t_far: f64,
    /// The axis of the entry face (`None`: the eye is inside the box, or a cut face).
    pub entry_axis: Option<usize>,
    /// The axis of the exit face (meaningless when `exit_cut` is set).
    pub exit_axis: usize,
    /// The cut face the ray enters (leaves) the region through.
    pub entry_cut: Option<usize>,
    pub exit_cut: Option<usize>,
    /// The entry point, exactly on its face.
    pub p0: DVec3,
    /// Each cut face's inward normal in the ray's frame (a cap's gradient direction).
    cut_gradients: Vec<DVec3>,
    caps: bool,
}

impl BoxRay {
    /// The ray from `eye` along unit `dir_world` (world units) clipped to the box and the
    /// cuts; `None` when it misses the region (or the volume has no cell).
    pub fn new(
        dims: [u32; 3],
        spacing: DVec3,
        eye: DVec3,
        dir_world: DVec3,
        cuts: &Cuts,
    ) -> Option<Self> {
        if dims.iter().any(|&n| n < 2) {
            return None;
        }
        let (o, d) = (eye / spacing, dir_world / spacing);
        let hi = DVec3::from(dims.map(|n| f64::from(n - 1)));
        let (mut t_near, mut t_far, mut entry_axis) = (f64::NEG_INFINITY, f64::INFINITY, None);
        let mut exit_axis = 0;
        for a in 0..3 {
            if d[a] == 0.0 {
                if o[a] < 0.0 || o[a] > hi[a] {
                    return None;
                }
                continue;
            }
            let (ta, tb) = (-o[a] / d[a], (hi[a] - o[a]) / d[a]);
            if ta.min(tb) > t_near {
                t_near = ta.min(tb);
                entry_axis = Some(a);
            }
            if ta.max(tb) < t_far {
                t_far = ta.max(tb);
                exit_axis = a;
            }
        }
        let (mut entry_cut, mut exit_cut) = (None, None);
        for (k, &(n, offset)) in cuts.faces.iter().enumerate() {
            let across = n.dot(dir_world);
            let inside = offset - n.dot(eye);
            if across == 0.0 {
                if inside < 0.0 {
                    return None;
                }
                continue;
            }
            let t = inside / across;
            if across < 0.0 && t > t_near {
                t_near = t;
                entry_cut = Some(k);
            } else if across > 0.0 && t < t_far {
                t_far = t;
                exit_cut = Some(k);
            }
        }
        // An eye inside the region starts the ray there, with no entry face.
        let (t0, entry_axis, entry_cut) = if t_near > 0.0 {
            (
                t_near,
                entry_axis.filter(|_| entry_cut.is_none()),
                entry_cut,
            )
        } else {
            (0.0, None, None)
        };
        if t0 > t_far {
            return None;
        }
        let mut p0 = o + d * t0;
        if let Some(a) = entry_axis {
            p0[a] = if d[a] > 0.0 { 0.0 } else { hi[a] };
        }
        Some(Self {
            o,
            d,
            t0,
            t_far,
            entry_axis,
            exit_axis,
            entry_cut,
            exit_cut,
            p0: p0.clamp(DVec3::ZERO, hi),
            cut_gradients: cuts.faces.iter().map(|(n, _)| -n.normalize()).collect(),
            caps: cuts.caps,
        })
    }

    /// The gradient direction of a cap where the ray enters: the face's inward normal, or
    /// the view direction for an eye inside the region.
    pub fn entry_gradient(&self, dir_world: DVec3) -> DVec3 {
        match (self.entry_cut, self.entry_axis) {
            (Some(k), _) => self.cut_gradients[k],
            (None, Some(a)) => axis(a) * self.d[a].signum(),
            (None, None) => dir_world,
        }
    }

    /// The gradient direction of a cap where the ray leaves.
    pub fn exit_gradient(&self) -> DVec3 {
        match self.exit_cut {
            Some(k) => self.cut_gradients[k],
            None => -axis(self.exit_axis) * self.d[self.exit_axis].signum(),
        }
    }

    /// Whether a crossing where the ray enters (leaves) the region is drawn: box faces
    /// always, cut faces with caps on.
    pub fn entry_capped(&self) -> bool {
        self.entry_cut.is_none() || self.caps
    }

    pub fn exit_capped(&self) -> bool {
        self.exit_cut.is_none() || self.caps
    }

    /// The pieces of the ray between its crossings of integer planes, in order.
    pub fn pieces<'f>(&self, field: &'f Trilinear<'f>) -> Pieces<'f> {
        let (o, d, t0) = (self.o, self.d, self.t0);
        // The next integer plane ahead along each axis, and where the ray meets it.
        let step = d.signum();
        let mut plane = DVec3::ZERO;
        let mut t_plane = DVec3::splat(f64::INFINITY);
        for a in 0..3 {
            if d[a] == 0.0 {
                continue;
            }
            plane[a] = if d[a] > 0.0 {
                self.p0[a].floor() + 1.0
            } else {
                self.p0[a].ceil() - 1.0
            };
            t_plane[a] = (plane[a] - o[a]) / d[a];
            while t_plane[a] <= t0 {
                plane[a] += step[a];
                t_plane[a] = (plane[a] - o[a]) / d[a];
            }
        }
        Pieces {
            field,
            o,
            d,
            step,
            plane,
            t_plane,
            t: t0,
            t_far: self.t_far,
            entered_by: self.entry_axis,
            finished: false,
        }
    }
}

/// One piece of a ray inside one cell.
pub(crate) struct Piece {
    pub cell: [u32; 3],
    pub corners: Corners,
    pub t_in: f64,
    pub t_out: f64,
    /// The axis of the plane the ray entered the cell through (`None`: it started here).
    pub entered_by: Option<usize>,
}

/// The walk: it does not step cells as Amanatides & Woo do (as the kernel does) but
/// merges the ray's crossings of the integer planes, each computed afresh from its plane
/// index, and takes the cell of each piece between two crossings from the piece's
/// midpoint, so a crossing through an edge or a corner needs no tie rule.
pub(crate) struct Pieces<'f> {
    field: &'f Trilinear<'f>,
    o: DVec3,
    d: DVec3,
    step: DVec3,
    plane: DVec3,
    t_plane: DVec3,
    t: f64,
    t_far: f64,
    entered_by: Option<usize>,
    finished: bool,
}

impl Iterator for Pieces<'_> {
    type Item = Piece;

    fn next(&mut self) -> Option<Piece> {
        while !self.finished {
            let t_next = self.t_plane.min_element().min(self.t_far);
            let piece = (t_next > self.t).then(|| {
                let cell = self
                    .field
                    .cell_of(self.o + self.d * (0.5 * (self.t + t_next)));
                Piece {
                    cell,
                    corners: self.field.corners(cell),
                    t_in: self.t,
                    t_out: t_next,
                    entered_by: self.entered_by,
                }
            });
            if t_next >= self.t_far {
                self.finished = true;
            } else {
                for a in 0..3 {
                    if self.t_plane[a] <= t_next {
                        self.entered_by = Some(a);
                        self.plane[a] += self.step[a];
                        self.t_plane[a] = (self.plane[a] - self.o[a]) / self.d[a];
                    }
                }
                self.t = t_next;
            }
            if piece.is_some() {
                return piece;
            }
        }
        None
    }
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

pub(crate) fn axis(a: usize) -> DVec3 {
    let mut v = DVec3::ZERO;
    v[a] = 1.0;
    v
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
