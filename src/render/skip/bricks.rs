//! The brick level the skipping traversal leaps by until a new iso value's per-cell map
//! is complete (glsl/traversal.glsl `cell_distance` without the map): each brick's
//! chessboard distance, in bricks, to the nearest brick whose range holds an iso value,
//! with flags for the faces its active neighbours lie across. Written on the host per
//! iso value, so it is exact, cheap and never waits for the GPU.

use super::MAX_DISTANCE;

/// A brick's word holds its distance in the low byte and, from this bit, one flag per
/// face (bit 2a: +a, bit 2a + 1: −a) when a neighbour across that face (the 26 neighbours,
/// diagonal ones by each axis they step along) is active: the traversal's per-cell bound
/// in bricks at distance 1 without the per-cell map (glsl/traversal.glsl).
pub(crate) const FACE_SHIFT: u32 = 8;

/// The brick level's words: each brick's chessboard distance (in bricks) to the nearest
/// `active` one, with its face flags (`FACE_SHIFT`).
pub(crate) fn brick_words(active: &[bool], dims: [u32; 3]) -> Vec<u32> {
    let mut words = raster_chessboard(active, dims);
    let [nx, ny, nz] = dims.map(|d| d as usize);
    // Each brick at distance 1 flags the faces its active neighbours lie across.
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let i = x + nx * (y + ny * z);
                if words[i] != 1 {
                    continue;
                }
                let mut flags = 0u32;
                for dz in z.saturating_sub(1)..=(z + 1).min(nz - 1) {
                    for dy in y.saturating_sub(1)..=(y + 1).min(ny - 1) {
                        for dx in x.saturating_sub(1)..=(x + 1).min(nx - 1) {
                            if !active[dx + nx * (dy + ny * dz)] {
                                continue;
                            }
                            for (a, (c, d)) in [(x, dx), (y, dy), (z, dz)].into_iter().enumerate() {
                                if d != c {
                                    flags |= 1 << (2 * a + usize::from(d < c));
                                }
                            }
                        }
                    }
                }
                words[i] |= flags << FACE_SHIFT;
            }
        }
    }
    words
}

/// Exact chessboard distance from each cell of a `dims` grid to the nearest `active` one,
/// clamped to `MAX_DISTANCE`, in two raster passes over the 26 neighbours (a chessboard
/// path can always be taken monotone along every axis, so the neighbours before a cell
/// in raster order, then those after it, carry every distance): the same result as
/// `chessboard_distances` at a fraction of its cost, for the per-iso brick level.
pub(crate) fn raster_chessboard(active: &[bool], dims: [u32; 3]) -> Vec<u32> {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut d: Vec<u32> = active
        .iter()
        .map(|&a| if a { 0 } else { MAX_DISTANCE })
        .collect();
    let index = |x: usize, y: usize, z: usize| x + nx * (y + ny * z);
    // The 13 neighbours before a cell in raster order (z, then y, then x).
    let before: Vec<[i64; 3]> = (0..27)
        .map(|o: i64| [o % 3 - 1, (o / 3) % 3 - 1, o / 9 - 1])
        .filter(|o| (o[2], o[1], o[0]) < (0, 0, 0))
        .collect();
    let pass = |d: &mut Vec<u32>, offsets: &[[i64; 3]], cells: &mut dyn Iterator<Item = usize>| {
        for i in cells {
            let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
            let mut best = d[i];
            if best == 0 {
                continue;
            }
            for o in offsets {
                let (a, b, c) = (x as i64 + o[0], y as i64 + o[1], z as i64 + o[2]);
                if a >= 0
                    && b >= 0
                    && c >= 0
                    && (a as usize) < nx
                    && (b as usize) < ny
                    && (c as usize) < nz
                {
                    best = best.min(d[index(a as usize, b as usize, c as usize)] + 1);
                }
            }
            d[i] = best.min(MAX_DISTANCE);
        }
    };
    let after: Vec<[i64; 3]> = before.iter().map(|o| o.map(|c| -c)).collect();
    let n = d.len();
    pass(&mut d, &before, &mut (0..n));
    pass(&mut d, &after, &mut (0..n).rev());
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::skip::oracle::chessboard_distances;

    /// glsl/traversal.glsl `cell_distance` without the per-cell map, for a cell of a grid
    /// of bricks of `size` cells with words `words`.
    fn brick_bound(words: &[u32], brick_dims: [u32; 3], size: u32, cell: [u32; 3]) -> u32 {
        let m = [0, 1, 2].map(|a| (cell[a] / size).min(brick_dims[a] - 1));
        let word = words[(m[0] + brick_dims[0] * (m[1] + brick_dims[1] * m[2])) as usize];
        let d = word & 0xff;
        let faces = word >> FACE_SHIFT;
        let face = (0..3)
            .flat_map(|a| {
                let l = cell[a] - m[a] * size;
                let (up, down) = (faces >> (2 * a) & 1 != 0, faces >> (2 * a + 1) & 1 != 0);
                [(up || d != 1, size - l), (down || d != 1, l + 1)]
            })
            .filter(|&(flagged, _)| flagged)
            .map(|(_, distance)| distance)
            .min()
            .unwrap_or(255);
        if d == 0 {
            0
        } else {
            ((d - 1) * size + face).min(255)
        }
    }

    #[test]
    fn raster_chessboard_matches_breadth_first() {
        let mut state = 7u32;
        for (dims, density) in [
            ([9u32, 7, 5], 3u32),
            ([16, 3, 11], 1),
            ([4, 4, 4], 0),
            ([6, 5, 4], 40),
        ] {
            let active: Vec<bool> = (0..dims.iter().product::<u32>())
                .map(|_| {
                    state = state.wrapping_mul(1664525).wrapping_add(1013904223);
                    (state >> 24) % 100 < density
                })
                .collect();
            assert_eq!(
                raster_chessboard(&active, dims),
                chessboard_distances(&active, dims),
                "{dims:?} at {density} %"
            );
        }
        // Past the clamp: one active cell at a corner of a long grid.
        let dims = [300u32, 2, 1];
        let mut active = vec![false; 600];
        active[0] = true;
        assert_eq!(
            raster_chessboard(&active, dims),
            chessboard_distances(&active, dims)
        );
    }

    #[test]
    fn brick_bounds_never_exceed_the_distance_to_an_active_brick() {
        let (size, brick_dims) = (3u32, [5u32, 4, 6]);
        // Cells: the last brick along x is partial.
        let cells = [14u32, 12, 18];
        let mut state = 99u32;
        for density in [1u32, 4, 30] {
            let active: Vec<bool> = (0..brick_dims.iter().product::<u32>())
                .map(|_| {
                    state = state.wrapping_mul(1664525).wrapping_add(1013904223);
                    (state >> 24) % 100 < density
                })
                .collect();
            let words = brick_words(&active, brick_dims);
            let distances = chessboard_distances(&active, brick_dims);
            for (i, (&w, &d)) in words.iter().zip(&distances).enumerate() {
                assert_eq!(w & 0xff, d, "brick {i}: the low byte is the distance");
            }
            let active_cells: Vec<[u32; 3]> = (0..cells[2])
                .flat_map(|z| {
                    (0..cells[1]).flat_map(move |y| (0..cells[0]).map(move |x| [x, y, z]))
                })
                .filter(|c| {
                    let m = c.map(|v| v / size);
                    active[(m[0] + brick_dims[0] * (m[1] + brick_dims[1] * m[2])) as usize]
                })
                .collect();
            let mut tight = 0;
            for z in 0..cells[2] {
                for y in 0..cells[1] {
                    for x in 0..cells[0] {
                        let bound = brick_bound(&words, brick_dims, size, [x, y, z]);
                        let exact = active_cells
                            .iter()
                            .map(|c| (0..3).map(|a| c[a].abs_diff([x, y, z][a])).max().unwrap())
                            .min()
                            .unwrap_or(255)
                            .min(255);
                        assert!(bound <= exact, "cell {x},{y},{z}: bound {bound} > {exact}");
                        tight += u32::from(bound == exact && bound > 1);
                    }
                }
            }
            // The faces make the bound useful, not just safe.
            assert!(tight > 0 || active_cells.is_empty(), "density {density}");
        }
    }
}
