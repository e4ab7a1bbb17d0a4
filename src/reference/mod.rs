//! The float64 CPU reference ray caster: for every pixel, the exact first root of the
//! trilinear interpolant along the ray and the interpolant's exact gradient there.
//!
//! It shares only the camera model with the GPU kernel. The traversal, the slab test
//! and the root finding are written independently here: each cell's cubic is recovered
//! by interpolating four f64 samples of the trilinear function (not from the corner
//! expansion the kernel uses), its extrema split the segment, and the first bracketing
//! piece is bisected on the trilinear function itself down to f64 resolution.

pub mod accuracy;

use glam::DVec3;
use rayon::prelude::*;

use crate::error::Result;
use crate::render::Camera;
use crate::volume::Volume;

/// Exact hits for one image.
#[derive(Clone, Debug)]
pub struct ReferenceFrame {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Distance from the eye (world units); `+inf` for a miss.
    pub depth: Vec<f64>,
    /// Gradient of the trilinear interpolant at the hit, world units (zero for a miss).
    pub gradient: Vec<DVec3>,
    /// The unit ray direction of each pixel (world).
    pub direction: Vec<DVec3>,
}

impl ReferenceFrame {
    /// The number of pixels whose ray hit the surface.
    pub fn hit_count(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }
}

/// The trilinear interpolant of a volume in f64, in voxel-index coordinates.
pub struct Trilinear<'a> {
    volume: &'a Volume,
}

impl<'a> Trilinear<'a> {
    /// The interpolant of `volume`.
    pub fn new(volume: &'a Volume) -> Self {
        Self { volume }
    }

    fn corners(&self, cell: [u32; 3]) -> [f64; 8] {
        let [i, j, k] = cell;
        std::array::from_fn(|n| {
            self.volume.value(
                i + (n as u32 & 1),
                j + (n as u32 >> 1 & 1),
                k + (n as u32 >> 2 & 1),
            )
        })
    }

    fn cell_of(&self, p: DVec3) -> [u32; 3] {
        let d = self.volume.dims;
        [0, 1, 2].map(|a| (p[a].floor().max(0.0) as u32).min(d[a] - 2))
    }

    /// Value at index position `p` (clamped into the volume).
    pub fn value(&self, p: DVec3) -> f64 {
        let cell = self.cell_of(p);
        let c = self.corners(cell);
        let u = [0, 1, 2].map(|a| (p[a] - f64::from(cell[a])).clamp(0.0, 1.0));
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        let x00 = lerp(c[0], c[1], u[0]);
        let x10 = lerp(c[2], c[3], u[0]);
        let x01 = lerp(c[4], c[5], u[0]);
        let x11 = lerp(c[6], c[7], u[0]);
        lerp(lerp(x00, x10, u[1]), lerp(x01, x11, u[1]), u[2])
    }

    /// Gradient with respect to index coordinates, at `p` inside `cell`.
    pub fn gradient_in(&self, cell: [u32; 3], p: DVec3) -> DVec3 {
        let c = self.corners(cell);
        let u = [0, 1, 2].map(|a| (p[a] - f64::from(cell[a])).clamp(0.0, 1.0));
        // Weight of corner n along axis a, and its derivative.
        let w = |n: usize, a: usize| if n >> a & 1 == 1 { u[a] } else { 1.0 - u[a] };
        let dw = |n: usize, a: usize| if n >> a & 1 == 1 { 1.0 } else { -1.0 };
        let mut g = DVec3::ZERO;
        for (n, &value) in c.iter().enumerate() {
            g.x += value * dw(n, 0) * w(n, 1) * w(n, 2);
            g.y += value * w(n, 0) * dw(n, 1) * w(n, 2);
            g.z += value * w(n, 0) * w(n, 1) * dw(n, 2);
        }
        g
    }
}

/// Renders the exact first hits for `width`×`height` pixels.
pub fn render(
    volume: &Volume,
    camera: &Camera,
    width: u32,
    height: u32,
    iso: f64,
) -> Result<ReferenceFrame> {
    let basis = camera.basis(width, height)?;
    let field = Trilinear::new(volume);
    let spacing = DVec3::from(volume.spacing.map(f64::from));
    let rows: Vec<Vec<(f64, DVec3, DVec3)>> = (0..height)
        .into_par_iter()
        .map(|y| {
            (0..width)
                .map(|x| {
                    let dir = basis.ray_direction(x, y);
                    match first_hit(&field, volume, basis.eye / spacing, dir / spacing, iso) {
                        Some((t, cell, p)) => (t, field.gradient_in(cell, p) / spacing, dir),
                        None => (f64::INFINITY, DVec3::ZERO, dir),
                    }
                })
                .collect()
        })
        .collect();
    let pixels = rows.into_iter().flatten();
    let (mut depth, mut gradient, mut direction) = (Vec::new(), Vec::new(), Vec::new());
    for (t, g, d) in pixels {
        depth.push(t);
        gradient.push(g);
        direction.push(d);
    }
    Ok(ReferenceFrame {
        width,
        height,
        depth,
        gradient,
        direction,
    })
}

/// The first t ≥ 0 where the ray meets the iso surface: (t, cell, index position).
pub fn first_hit(
    field: &Trilinear<'_>,
    volume: &Volume,
    origin: DVec3,
    dir: DVec3,
    iso: f64,
) -> Option<(f64, [u32; 3], DVec3)> {
    let hi = DVec3::from(volume.dims.map(|d| f64::from(d - 1)));
    // Slab test, axis by axis.
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        if dir[a] == 0.0 {
            if origin[a] < 0.0 || origin[a] > hi[a] {
                return None;
            }
            continue;
        }
        let (ta, tb) = ((0.0 - origin[a]) / dir[a], (hi[a] - origin[a]) / dir[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    if t0 > t1 {
        return None;
    }
    // Walk the cells in order: from each point, the distance to the next cell face.
    let mut t = t0;
    let mut cell = field.cell_of(origin + dir * t);
    loop {
        let mut t_exit = t1;
        let mut next = cell;
        for a in 0..3 {
            if dir[a] > 0.0 {
                let te = (f64::from(cell[a] + 1) - origin[a]) / dir[a];
                if te < t_exit {
                    t_exit = te;
                }
            } else if dir[a] < 0.0 {
                let te = (f64::from(cell[a]) - origin[a]) / dir[a];
                if te < t_exit {
                    t_exit = te;
                }
            }
        }
        let t_exit = t_exit.max(t);
        if let Some(root) = first_root_in_cell(field, cell, origin, dir, t, t_exit, iso) {
            return Some((root, cell, origin + dir * root));
        }
        if t_exit >= t1 {
            return None;
        }
        // Step every axis whose face is reached at t_exit (a corner crossing steps several).
        let mut moved = false;
        for a in 0..3 {
            let face = if dir[a] > 0.0 {
                f64::from(cell[a] + 1)
            } else {
                f64::from(cell[a])
            };
            if dir[a] != 0.0
                && ((face - origin[a]) / dir[a] - t_exit).abs() <= 1e-12 * t_exit.abs().max(1.0)
            {
                if dir[a] > 0.0 {
                    if cell[a] + 2 >= volume.dims[a] {
                        return None;
                    }
                    next[a] += 1;
                } else {
                    if cell[a] == 0 {
                        return None;
                    }
                    next[a] -= 1;
                }
                moved = true;
            }
        }
        if !moved {
            return None;
        }
        cell = next;
        t = t_exit;
    }
}

/// First root of trilinear − iso along the ray within [ta, tb] of one cell.
fn first_root_in_cell(
    field: &Trilinear<'_>,
    cell: [u32; 3],
    origin: DVec3,
    dir: DVec3,
    ta: f64,
    tb: f64,
    iso: f64,
) -> Option<f64> {
    let corners = field.corners(cell);
    let lo = corners.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = corners.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if iso < lo || iso > hi {
        return None;
    }
    let base = DVec3::new(f64::from(cell[0]), f64::from(cell[1]), f64::from(cell[2]));
    let c = corners;
    // Exact trilinear at parameter t (no clamping: the point is inside the cell).
    let g = |t: f64| {
        let u = origin + dir * t - base;
        let x00 = c[0] + (c[1] - c[0]) * u.x;
        let x10 = c[2] + (c[3] - c[2]) * u.x;
        let x01 = c[4] + (c[5] - c[4]) * u.x;
        let x11 = c[6] + (c[7] - c[6]) * u.x;
        let y0 = x00 + (x10 - x00) * u.y;
        let y1 = x01 + (x11 - x01) * u.y;
        y0 + (y1 - y0) * u.z - iso
    };
    let len = tb - ta;
    if len <= 0.0 {
        return (g(ta) == 0.0).then_some(ta);
    }
    // The cubic through four samples at u = 0, 1/3, 2/3, 1 (Newton divided differences),
    // converted to power form in u ∈ [0, 1].
    let f = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0].map(|u| g(ta + u * len));
    let h = 1.0 / 3.0;
    let d1 = [(f[1] - f[0]) / h, (f[2] - f[1]) / h, (f[3] - f[2]) / h];
    let d2 = [(d1[1] - d1[0]) / (2.0 * h), (d1[2] - d1[1]) / (2.0 * h)];
    let d3 = (d2[1] - d2[0]) / (3.0 * h);
    // p(u) = f0 + d1 u + d2 u(u-h) + d3 u(u-h)(u-2h)
    let a3 = d3;
    let a2 = d2[0] - d3 * 3.0 * h;
    let a1 = d1[0] - d2[0] * h + d3 * 2.0 * h * h;
    // Extrema of the cubic: roots of 3 a3 u² + 2 a2 u + a1.
    let mut splits = vec![0.0];
    let (qa, qb, qc) = (3.0 * a3, 2.0 * a2, a1);
    let scale = qa.abs().max(qb.abs()).max(qc.abs());
    if scale > 0.0 {
        if qa.abs() > 1e-14 * scale {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc > 0.0 {
                let sq = disc.sqrt();
                let q = -0.5 * (qb + qb.signum() * sq);
                let mut roots = [q / qa, if q != 0.0 { qc / q } else { q / qa }];
                roots.sort_by(f64::total_cmp);
                splits.extend(roots.iter().filter(|&&r| r > 0.0 && r < 1.0));
            }
        } else if qb.abs() > 1e-14 * scale {
            let r = -qc / qb;
            if r > 0.0 && r < 1.0 {
                splits.push(r);
            }
        }
    }
    splits.push(1.0);
    splits.dedup();
    for w in splits.windows(2) {
        let (mut a, mut b) = (ta + w[0] * len, ta + w[1] * len);
        let (mut ga, gb) = (g(a), g(b));
        if ga == 0.0 {
            return Some(a);
        }
        if (ga < 0.0) == (gb < 0.0) && gb != 0.0 {
            continue;
        }
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            let gm = g(m);
            if gm == 0.0 {
                return Some(m);
            }
            if (gm < 0.0) == (ga < 0.0) {
                a = m;
                ga = gm;
            } else {
                b = m;
            }
        }
        return Some(0.5 * (a + b));
    }
    None
}
