// Cell-grid index arithmetic shared by the liquid's neighbour list (neighbour_list.cpp) and the coupling's
// sphere grid (coupling/src/sph_dem_coupling.cpp). Only the arithmetic is shared: the grids differ (the
// liquid's cells are at least 2h + skin wide and tile the domain; the coupling's are sized by the kernel
// support and the largest sphere and cover the spheres' box).
#pragma once
#include <cstdint>

namespace sphdem::cell_grid {

// The flat index of cell (cx, cy, cz) in a grid of cells[0] x cells[1] x cells[2], x fastest.
inline std::int64_t flat_index(long cx, long cy, long cz, const int* cells) {
  return (std::int64_t(cz) * cells[1] + cy) * cells[0] + cx;
}

// A cell coordinate k wrapped onto [0, n) on a periodic axis, negative k too.
inline long wrap(long k, long n) { return ((k % n) + n) % n; }

}  // namespace sphdem::cell_grid
