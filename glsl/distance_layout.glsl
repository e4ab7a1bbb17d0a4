// The per-cell distance map's word of cells 4 w.x ... 4 w.x + 3 (along x) in row w.y, slice
// w.z, for a grid of `cells` cells: words in blocks of 4 x 4 along y and z (4^3 cells, one
// 64-byte cache line), blocks x fastest (src/render/skip/map_layout.rs, which the map's
// readback tests go through).
int distance_word_index(ivec3 w, ivec3 cells) {
    int words_x = (cells.x + 3) >> 2;
    int blocks_y = (cells.y + 3) >> 2;
    int block = w.x + words_x * ((w.y >> 2) + blocks_y * (w.z >> 2));
    return (block << 4) | ((w.z & 3) << 2) | (w.y & 3);
}
