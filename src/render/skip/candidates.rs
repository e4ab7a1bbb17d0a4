//! The candidate cells (distance 0) of a small per-cell map read back to the host, merged
//! into boxes the frame's block culling projects (frame/cull.rs).

use std::collections::HashMap;

use super::map_layout::MapLayout;

/// More candidate boxes than this cost the host more per frame than finer culling saves:
/// it then culls by macrocells.
const MAX_CANDIDATE_BOXES: usize = 1 << 14;

/// The cells at distance 0 of a per-cell map (`map`: a section's bytes, map_layout.rs), merged
/// into boxes (voxel-index corners): runs along x, then runs of equal runs along y.
/// `None` when there are more than `MAX_CANDIDATE_BOXES`.
pub(super) fn candidate_boxes(map: &[u8], cell_dims: [u32; 3]) -> Option<Vec<[[u32; 3]; 2]>> {
    let [cx, cy, cz] = cell_dims;
    let layout = MapLayout::new(cell_dims);
    let mut row = vec![0u8; cx as usize];
    let mut boxes: Vec<[[u32; 3]; 2]> = Vec::new();
    // Runs (x0, x1) of the previous row, with the box each extends.
    let mut open: HashMap<(u32, u32), usize> = HashMap::new();
    let mut next_open = HashMap::new();
    for z in 0..cz {
        open.clear();
        for y in 0..cy {
            for (x, byte) in row.iter_mut().enumerate() {
                *byte = map[layout.byte_index([x as u32, y, z])];
            }
            next_open.clear();
            let mut x = 0;
            while x < cx {
                if row[x as usize] != 0 {
                    x += 1;
                    continue;
                }
                let x0 = x;
                while x < cx && row[x as usize] == 0 {
                    x += 1;
                }
                let index = match open.get(&(x0, x)) {
                    Some(&index) => {
                        boxes[index][1][1] = y + 1;
                        index
                    }
                    None => {
                        if boxes.len() == MAX_CANDIDATE_BOXES {
                            return None;
                        }
                        boxes.push([[x0, y, z], [x, y + 1, z + 1]]);
                        boxes.len() - 1
                    }
                };
                next_open.insert((x0, x), index);
            }
            std::mem::swap(&mut open, &mut next_open);
        }
    }
    Some(boxes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidate_boxes_cover_exactly_the_zero_cells() {
        let dims = [7u32, 5, 4];
        let layout = MapLayout::new(dims);
        let mut map = vec![9u8; 4 * layout.section_words() as usize];
        let mut zero = vec![false; 7 * 5 * 4];
        let mut state = 12345u32;
        for z in 0..4 {
            for y in 0..5 {
                for x in 0..7 {
                    state = state.wrapping_mul(1664525).wrapping_add(1013904223);
                    // Rows that repeat along y (mergeable) and random ones.
                    let on = if z < 2 {
                        (2..5).contains(&x)
                    } else {
                        state >> 30 == 0
                    };
                    if on {
                        map[layout.byte_index([x as u32, y as u32, z as u32])] = 0;
                        zero[x + 7 * (y + 5 * z)] = true;
                    }
                }
            }
        }
        // Padding bytes past the row end are never candidates.
        map[layout.byte_index([7, 0, 0])] = 0;
        let boxes = candidate_boxes(&map, dims).unwrap();
        let mut covered = vec![0u32; zero.len()];
        for [lo, hi] in &boxes {
            for z in lo[2]..hi[2] {
                for y in lo[1]..hi[1] {
                    for x in lo[0]..hi[0] {
                        covered[(x + 7 * (y + 5 * z)) as usize] += 1;
                    }
                }
            }
        }
        for (i, (&c, &z)) in covered.iter().zip(&zero).enumerate() {
            assert_eq!(c, u32::from(z), "cell {i}");
        }
        // The two repeated slices merge into one box each.
        assert_eq!(boxes.iter().filter(|b| b[0][2] < 2).count(), 2);
    }
}
