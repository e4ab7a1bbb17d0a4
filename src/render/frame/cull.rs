//! Per-block culling: which 4×2 pixel blocks of the image can see any of a set of boxes
//! (the cells or macrocells where the surface may be), from each box's projected
//! silhouette. A skipping frame traces only those blocks; every other pixel is background.
//! Each listed block also carries how far its rays may go before any of them can be in a
//! box that marked it: the nearest such box's distance from the eye, where its rays start
//! walking (traversal.glsl `start_walk_at`).

use glam::{DVec2, DVec3};

use crate::render::camera::{box_corners, CameraBasis};

/// The pixel block one SIMD group of 8 invocations traces in a tiled dispatch (the kernel
/// maps each group of 8 to a 4×2 block): the unit of culling.
pub(crate) const BLOCK: [u32; 2] = [4, 2];

/// How far (pixels) outside a silhouette a pixel centre still counts as seeing the box:
/// covers the kernel's single-precision rays, whose errors are below 1e-3 pixel here.
const MARGIN_PX: f64 = 0.25;

/// How much nearer than the box a block's start is put, relative to the distance: covers
/// the kernel's single-precision rays (about 1e-6 relative) many times over. Starting
/// earlier costs a few steps; it changes no hit, the walk landing on the cell the plain
/// traversal is in.
const START_SLACK: f64 = 1e-4;

/// One flag per block of an image, set for the blocks that can see a marked box, with the
/// distance from the eye of the nearest box that marked each.
pub(crate) struct BlockMask {
    width: u32,
    height: u32,
    blocks_per_row: u32,
    seen: Vec<bool>,
    nearest: Vec<f64>,
}

/// The blocks a culled frame traces: per block its packed `x | y << 16` coordinates and
/// the bits of the f32 distance (world units along the unit ray) its rays start at, the
/// kernel's tile list.
pub(crate) type TileList = Vec<[u32; 2]>;

impl BlockMask {
    /// An empty mask for a `width`×`height` image; `None` when block coordinates would
    /// not fit the 16 bits each the kernel's tile list gives them.
    pub fn new(width: u32, height: u32) -> Option<Self> {
        let (tw, th) = (width.div_ceil(BLOCK[0]), height.div_ceil(BLOCK[1]));
        (tw <= 0xffff && th <= 0xffff).then(|| Self {
            width,
            height,
            blocks_per_row: tw,
            seen: vec![false; tw as usize * th as usize],
            nearest: vec![f64::INFINITY; tw as usize * th as usize],
        })
    }

    /// Marks every block with a pixel whose ray can meet the box [lo, hi] (world units):
    /// pixel centres within `MARGIN_PX` of its silhouette. Returns false, marking nothing,
    /// when a corner is not in front of the eye (the silhouette is then unbounded).
    pub fn mark_box(&mut self, basis: &CameraBasis, lo: DVec3, hi: DVec3) -> bool {
        let mut corners = [DVec2::ZERO; 8];
        for (projected, corner) in corners.iter_mut().zip(box_corners(lo, hi)) {
            match basis.project(corner) {
                Some(p) => *projected = p,
                None => return false,
            }
        }
        let hull = convex_hull(&mut corners);
        let (y_lo, y_hi) = hull
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.y), b.max(p.y))
            });
        let Some((row_first, row_last)) = pixel_span(y_lo, y_hi, self.height) else {
            return true;
        };
        let distance = basis.eye.clamp(lo, hi).distance(basis.eye);
        for y in row_first..=row_last {
            let band = (f64::from(y) - MARGIN_PX, f64::from(y) + MARGIN_PX);
            let Some((x_lo, x_hi)) = band_extent(hull, band) else {
                continue;
            };
            let Some((x_first, x_last)) = pixel_span(x_lo, x_hi, self.width) else {
                continue;
            };
            let row = (y / BLOCK[1] * self.blocks_per_row) as usize;
            let blocks = row + (x_first / BLOCK[0]) as usize..=row + (x_last / BLOCK[0]) as usize;
            self.seen[blocks.clone()].fill(true);
            for nearest in &mut self.nearest[blocks] {
                *nearest = nearest.min(distance);
            }
        }
        true
    }

    /// Adds the marks and nearest distances of `other`, a mask of the same image.
    pub fn merge(&mut self, other: &BlockMask) {
        for (seen, &s) in self.seen.iter_mut().zip(&other.seen) {
            *seen |= s;
        }
        for (nearest, &n) in self.nearest.iter_mut().zip(&other.nearest) {
            *nearest = nearest.min(n);
        }
    }

    /// The marked blocks, row by row, each with where its rays start: the nearest box's
    /// distance less `START_SLACK`, rounded down to f32; `None` when every block is
    /// marked (nothing to cull).
    pub fn into_tiles(self) -> Option<TileList> {
        let tw = self.blocks_per_row;
        let tiles: TileList = (0..self.seen.len() as u32)
            .filter(|&t| self.seen[t as usize])
            .map(|t| {
                let start = self.nearest[t as usize] * (1.0 - START_SLACK);
                [(t % tw) | ((t / tw) << 16), f32_at_most(start).to_bits()]
            })
            .collect();
        (tiles.len() < self.seen.len()).then_some(tiles)
    }
}

/// The largest f32 at most `x` (x ≥ 0).
fn f32_at_most(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) > x {
        f32::from_bits(f.to_bits() - 1)
    } else {
        f
    }
}

/// The pixels (first, last) whose centres lie in [lo − margin, hi + margin], clamped to
/// `0..n`; `None` when none does.
fn pixel_span(lo: f64, hi: f64, n: u32) -> Option<(u32, u32)> {
    let first = (lo - MARGIN_PX).ceil().max(0.0);
    let last = (hi + MARGIN_PX).floor().min(f64::from(n) - 1.0);
    (first <= last).then_some((first as u32, last as u32))
}

/// The convex hull of `points`, counter-clockwise (Andrew's monotone chain); sorts them.
fn convex_hull(points: &mut [DVec2; 8]) -> &[DVec2] {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull = [DVec2::ZERO; 16];
    let mut n = 0;
    for pass in 0..2 {
        let start = n;
        let ordered: [DVec2; 8] = if pass == 0 {
            *points
        } else {
            std::array::from_fn(|i| points[7 - i])
        };
        for &p in &ordered {
            while n >= start + 2 && cross(hull[n - 2], hull[n - 1], p) <= 0.0 {
                n -= 1;
            }
            hull[n] = p;
            n += 1;
        }
        // The chain's last point starts the other chain.
        n -= 1;
    }
    let n = n.max(1);
    points[..n].copy_from_slice(&hull[..n]);
    &points[..n]
}

/// The x extent of the convex polygon `hull` within the horizontal band [y0, y1]; `None`
/// when they do not meet. For a convex polygon the extremes lie on the band's edges or
/// at vertices inside it.
fn band_extent(hull: &[DVec2], (y0, y1): (f64, f64)) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut take = |x: f64| {
        lo = lo.min(x);
        hi = hi.max(x);
    };
    for (i, &a) in hull.iter().enumerate() {
        if (y0..=y1).contains(&a.y) {
            take(a.x);
        }
        let b = hull[(i + 1) % hull.len()];
        for y in [y0, y1] {
            if (a.y.min(b.y)..=a.y.max(b.y)).contains(&y) && a.y != b.y {
                take(a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x));
            }
        }
    }
    (lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Camera;

    /// Where the exact ray through pixel (x, y) enters the box (slab test in f64, world
    /// distance along the unit ray), if it meets it.
    fn ray_entry(basis: &CameraBasis, x: u32, y: u32, lo: DVec3, hi: DVec3) -> Option<f64> {
        let d = basis.ray_direction(x, y);
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        for a in 0..3 {
            let (o, d, l, h) = (basis.eye[a], d[a], lo[a], hi[a]);
            if d == 0.0 {
                if o < l || o > h {
                    return None;
                }
                continue;
            }
            let (ta, tb) = ((l - o) / d, (h - o) / d);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        (t0 <= t1).then_some(t0 / d.length())
    }

    #[test]
    fn marks_every_block_a_ray_meets_and_few_others() {
        let (w, h) = (160u32, 120u32);
        let extent = [32.0f32, 32.0, 32.0];
        let boxes = [
            (DVec3::new(3.0, 4.0, 5.0), DVec3::new(4.0, 5.0, 6.0)),
            (DVec3::new(10.0, 12.0, 0.0), DVec3::new(17.0, 13.0, 1.0)),
            (DVec3::new(0.0, 0.0, 0.0), DVec3::new(32.0, 32.0, 32.0)),
            (DVec3::new(20.0, 2.0, 20.0), DVec3::new(22.0, 30.0, 22.0)),
        ];
        for (azimuth, elevation) in [(0.0, 0.0), (37.0, 21.0), (90.0, -60.0), (211.0, 8.0)] {
            let basis = Camera::orbit(extent, azimuth, elevation, 40.0)
                .basis(w, h)
                .unwrap();
            for &(lo, hi) in &boxes {
                let mut mask = BlockMask::new(w, h).unwrap();
                assert!(mask.mark_box(&basis, lo, hi));
                let mut exact = vec![false; mask.seen.len()];
                for y in 0..h {
                    for x in 0..w {
                        let block = (y / BLOCK[1] * mask.blocks_per_row + x / BLOCK[0]) as usize;
                        if let Some(t) = ray_entry(&basis, x, y, lo, hi) {
                            exact[block] = true;
                            assert!(mask.seen[block], "pixel {x},{y} culled: box {lo}..{hi}");
                            // Its walk starts before the box.
                            assert!(mask.nearest[block] <= t, "pixel {x},{y} starts past {t}");
                        }
                    }
                }
                // Tight: beyond the exact blocks only a rim (the margin, block rounding).
                let marked = mask.seen.iter().filter(|&&s| s).count();
                let needed = exact.iter().filter(|&&s| s).count();
                let rim = 2 * (w / BLOCK[0] + h / BLOCK[1]) as usize;
                assert!(
                    marked >= needed && marked <= needed + rim.min(needed / 2 + 8),
                    "marked {marked} blocks, {needed} needed: box {lo}..{hi}"
                );
            }
        }
    }

    #[test]
    fn refuses_boxes_around_or_behind_the_eye() {
        let basis = Camera::orbit([8.0, 8.0, 8.0], 0.0, 0.0, 40.0)
            .basis(64, 64)
            .unwrap();
        let mut mask = BlockMask::new(64, 64).unwrap();
        let around = (basis.eye - DVec3::ONE, basis.eye + DVec3::ONE);
        assert!(!mask.mark_box(&basis, around.0, around.1));
        assert!(mask.seen.iter().all(|&s| !s));
    }

    #[test]
    fn hull_of_a_cube_seen_corner_on_is_a_hexagon() {
        let mut square_on = [DVec2::ZERO; 8];
        for (i, p) in square_on.iter_mut().enumerate() {
            *p = DVec2::new((i & 1) as f64, ((i >> 1) & 1) as f64);
        }
        assert_eq!(convex_hull(&mut square_on).len(), 4);
        let basis = Camera::orbit([1.0, 1.0, 1.0], 45.0, 35.264, 30.0)
            .basis(100, 100)
            .unwrap();
        let mut corners = box_corners(DVec3::ZERO, DVec3::ONE).map(|c| basis.project(c).unwrap());
        assert_eq!(convex_hull(&mut corners).len(), 6);
    }
}
