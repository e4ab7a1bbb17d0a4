//! The trilinear interpolant of a volume in f64, in voxel-index coordinates, and its
//! restriction to a straight segment inside one cell as a cubic.

use glam::DVec3;

use crate::volume::Volume;

/// The trilinear interpolant of a volume in f64, in voxel-index coordinates.
pub struct Trilinear<'a> {
    volume: &'a Volume,
}

/// Corner `n` of a cell: bit 0 = +x, bit 1 = +y, bit 2 = +z.
pub type Corners = [f64; 8];

impl<'a> Trilinear<'a> {
    /// The interpolant of `volume`.
    pub fn new(volume: &'a Volume) -> Self {
        Self { volume }
    }

    /// Samples along x, y and z.
    pub fn dims(&self) -> [u32; 3] {
        self.volume.dims
    }

    /// The 8 samples of `cell`.
    pub fn corners(&self, cell: [u32; 3]) -> Corners {
        let [i, j, k] = cell;
        std::array::from_fn(|n| {
            let n = n as u32;
            self.volume
                .value(i + (n & 1), j + (n >> 1 & 1), k + (n >> 2 & 1))
        })
    }

    /// The cell holding index position `p` (clamped into the grid of cells).
    pub fn cell_of(&self, p: DVec3) -> [u32; 3] {
        let d = self.volume.dims;
        [0, 1, 2].map(|a| (p[a].floor().max(0.0) as u32).min(d[a] - 2))
    }

    /// Value at index position `p` (clamped into the volume).
    pub fn value(&self, p: DVec3) -> f64 {
        let cell = self.cell_of(p);
        value_in(&self.corners(cell), local(cell, p))
    }

    /// Gradient with respect to index coordinates, at `p` inside `cell`.
    pub fn gradient_in(&self, cell: [u32; 3], p: DVec3) -> DVec3 {
        gradient_in(&self.corners(cell), local(cell, p))
    }
}

/// Position of `p` relative to `cell`, clamped to [0, 1]³.
pub fn local(cell: [u32; 3], p: DVec3) -> DVec3 {
    let base = DVec3::new(f64::from(cell[0]), f64::from(cell[1]), f64::from(cell[2]));
    (p - base).clamp(DVec3::ZERO, DVec3::ONE)
}

/// The weight of corner `n` along axis `a` at local coordinate `u`.
fn weight(n: usize, a: usize, u: f64) -> f64 {
    if n >> a & 1 == 1 {
        u
    } else {
        1.0 - u
    }
}

/// The smallest and largest corner value: the interpolant's range over the cell.
pub fn corner_range(c: &Corners) -> (f64, f64) {
    c.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        })
}

/// The interpolant at local position `u`, as the weighted sum over corners.
pub fn value_in(c: &Corners, u: DVec3) -> f64 {
    (0..8)
        .map(|n| c[n] * weight(n, 0, u.x) * weight(n, 1, u.y) * weight(n, 2, u.z))
        .sum()
}

/// Gradient (index units) at local position `u`.
pub fn gradient_in(c: &Corners, u: DVec3) -> DVec3 {
    let sign = |n: usize, a: usize| if n >> a & 1 == 1 { 1.0 } else { -1.0 };
    let mut g = DVec3::ZERO;
    for (n, &v) in c.iter().enumerate() {
        g.x += v * sign(n, 0) * weight(n, 1, u.y) * weight(n, 2, u.z);
        g.y += v * weight(n, 0, u.x) * sign(n, 1) * weight(n, 2, u.z);
        g.z += v * weight(n, 0, u.x) * weight(n, 1, u.y) * sign(n, 2);
    }
    g
}

/// The interpolant minus `iso` along q(u) = q0 + e·u, u ∈ [0, 1], as power-form
/// coefficients: the sum over corners of the corner value times the product of its
/// three linear weights, multiplied out (the kernel nests linear interpolations instead).
pub fn segment_cubic(c: &Corners, q0: DVec3, e: DVec3, iso: f64) -> [f64; 4] {
    let mut out = [-iso, 0.0, 0.0, 0.0];
    for (n, &v) in c.iter().enumerate() {
        // Weight along axis a as (constant, slope) in u.
        let w = |a: usize| {
            if n >> a & 1 == 1 {
                (q0[a], e[a])
            } else {
                (1.0 - q0[a], -e[a])
            }
        };
        let ((a0, a1), (b0, b1), (c0, c1)) = (w(0), w(1), w(2));
        // (a0 + a1 u)(b0 + b1 u) = ab0 + ab1 u + ab2 u².
        let (ab0, ab1, ab2) = (a0 * b0, a0 * b1 + a1 * b0, a1 * b1);
        out[0] += v * ab0 * c0;
        out[1] += v * (ab0 * c1 + ab1 * c0);
        out[2] += v * (ab1 * c1 + ab2 * c0);
        out[3] += v * ab2 * c1;
    }
    out
}
