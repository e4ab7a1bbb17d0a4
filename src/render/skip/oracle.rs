//! The host's exact distance transforms: the macrocell level of every frame's map
//! (`chessboard_distances`), and the truths the GPU's per-cell maps are tested against.

use std::collections::VecDeque;

use super::MAX_DISTANCE;
#[cfg(test)]
use super::OCTANTS;

/// Exact chessboard distance from each cell of a `dims` grid to the nearest `active` one
/// (breadth-first over the 26 neighbours: each step changes the distance by at most one,
/// and a diagonal path reaches any cell at exactly its distance), clamped to
/// `MAX_DISTANCE`; all `MAX_DISTANCE` when nothing is active.
pub(crate) fn chessboard_distances(active: &[bool], dims: [u32; 3]) -> Vec<u32> {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut distance = vec![MAX_DISTANCE; active.len()];
    let mut queue = VecDeque::new();
    for (i, _) in active.iter().enumerate().filter(|(_, &a)| a) {
        distance[i] = 0;
        queue.push_back(i);
    }
    while let Some(i) = queue.pop_front() {
        let next = distance[i] + 1;
        if next >= MAX_DISTANCE {
            continue;
        }
        let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
        for dz in z.saturating_sub(1)..=(z + 1).min(nz - 1) {
            for dy in y.saturating_sub(1)..=(y + 1).min(ny - 1) {
                for dx in x.saturating_sub(1)..=(x + 1).min(nx - 1) {
                    let j = dx + nx * (dy + ny * dz);
                    if distance[j] > next {
                        distance[j] = next;
                        queue.push_back(j);
                    }
                }
            }
        }
    }
    distance
}

/// Exact chessboard distance from each cell of a `dims` grid to the nearest `active` cell
/// in octant `octant` from it (bit a set: at lower or equal coordinate along axis a, else
/// higher or equal), clamped to `MAX_DISTANCE`: the truth the octant sections are tested
/// against. A step towards such a cell along every axis where it differs brings it one
/// closer, so an inactive cell is one more than the nearest of its 7 forward neighbours.
#[cfg(test)]
pub(crate) fn octant_distances(active: &[bool], dims: [u32; 3], octant: u32) -> Vec<u32> {
    let [nx, ny, nz] = dims.map(|d| d as i64);
    let step = [0, 1, 2].map(|a| if octant & (1 << a) != 0 { -1i64 } else { 1 });
    // Visit cells so that forward neighbours come first.
    let order = |n: i64, s: i64| -> Vec<i64> {
        if s > 0 {
            (0..n).rev().collect()
        } else {
            (0..n).collect()
        }
    };
    let index = |x: i64, y: i64, z: i64| (x + nx * (y + ny * z)) as usize;
    let mut distance = vec![MAX_DISTANCE; active.len()];
    for z in order(nz, step[2]) {
        for y in order(ny, step[1]) {
            for x in order(nx, step[0]) {
                let i = index(x, y, z);
                if active[i] {
                    distance[i] = 0;
                    continue;
                }
                let mut best = MAX_DISTANCE;
                for k in 1..8 {
                    let (a, b, c) = (
                        x + step[0] * (k & 1),
                        y + step[1] * ((k >> 1) & 1),
                        z + step[2] * ((k >> 2) & 1),
                    );
                    if (0..nx).contains(&a) && (0..ny).contains(&b) && (0..nz).contains(&c) {
                        best = best.min(distance[index(a, b, c)]);
                    }
                }
                distance[i] = (best + 1).min(MAX_DISTANCE);
            }
        }
    }
    distance
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the smallest max-norm offset to an active cell.
    fn brute(active: &[bool], dims: [u32; 3]) -> Vec<u32> {
        let [nx, ny, nz] = dims.map(|d| d as i64);
        let cells: Vec<[i64; 3]> = (0..nx * ny * nz)
            .map(|i| [i % nx, (i / nx) % ny, i / (nx * ny)])
            .collect();
        cells
            .iter()
            .map(|c| {
                cells
                    .iter()
                    .zip(active)
                    .filter(|(_, &a)| a)
                    .map(|(a, _)| (0..3).map(|k| (a[k] - c[k]).abs()).max().unwrap() as u32)
                    .min()
                    .unwrap_or(MAX_DISTANCE)
                    .min(MAX_DISTANCE)
            })
            .collect()
    }

    #[test]
    fn breadth_first_matches_brute_force() {
        let dims = [7, 5, 6];
        let n = 7 * 5 * 6;
        // A few scattered active cells, deterministic.
        for seed in 0..5u64 {
            let mut state = seed * 2654435761 + 1;
            let active: Vec<bool> = (0..n)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (state >> 33) % 23 == 0
                })
                .collect();
            assert_eq!(chessboard_distances(&active, dims), brute(&active, dims));
        }
        assert!(chessboard_distances(&vec![false; n], dims)
            .iter()
            .all(|&d| d == MAX_DISTANCE));
    }

    #[test]
    fn octant_distances_match_brute_force() {
        let dims = [7, 5, 6];
        let n = 7 * 5 * 6;
        let active: Vec<bool> = (0..n).map(|i| (i * 37 + 11) % 53 == 0).collect();
        let cell = |i: usize| [i % 7, (i / 7) % 5, i / 35].map(|c| c as i64);
        for octant in 0..OCTANTS {
            let sign = [0, 1, 2].map(|a| if octant & (1 << a) != 0 { -1 } else { 1 });
            let fast = octant_distances(&active, dims, octant);
            for (i, &d) in fast.iter().enumerate() {
                let p = cell(i);
                let brute = (0..n)
                    .filter(|&j| active[j])
                    .map(cell)
                    .filter(|c| (0..3).all(|a| (c[a] - p[a]) * sign[a] >= 0))
                    .map(|c| (0..3).map(|a| (c[a] - p[a]).abs()).max().unwrap() as u32)
                    .min()
                    .unwrap_or(MAX_DISTANCE);
                assert_eq!(d, brute, "octant {octant} cell {i}");
            }
        }
        // An octant distance is never below the plain one.
        let plain = chessboard_distances(&active, dims);
        for octant in 0..OCTANTS {
            let fast = octant_distances(&active, dims, octant);
            assert!(fast.iter().zip(&plain).all(|(o, p)| o >= p));
        }
    }
}
