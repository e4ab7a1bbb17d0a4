//! A ray in index space clipped to the volume's box and the clip faces (`BoxRay`), its
//! walk through the cells (`Pieces`: the ray's crossings of the integer planes, each
//! computed afresh from its plane index, the cell of each piece from its midpoint, so an
//! edge or corner needs no tie rule), and the comparisons with the iso value the
//! reference makes, shared by the first-hit trace and the composite.

use glam::DVec3;

use super::field::{Corners, Trilinear};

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

pub(crate) fn axis(a: usize) -> DVec3 {
    let mut v = DVec3::ZERO;
    v[a] = 1.0;
    v
}
