#pragma once
/// \file
/// The one definition of how a wear cell is cut into two triangles (docs/physics.md §3, §7; thesis
/// Appendix C). Used by the lifter mesh (MillLiner, src/liner/mill.cpp) and by the removed
/// volume V' of the profile update (optimise::cell_volume_3d), so that V' is the volume between
/// the meshes the DEM sees before and after an update. Header-only, no dependencies.
#include <array>

namespace mw::liner {

/// Corners of cell (i, j): 0 = node (i, j), 1 = (i+1, j), 2 = (i+1, j+1), 3 = (i, j+1).
/// Offsets (di, dj) of corner c from node (i, j).
inline constexpr std::array<std::array<int, 2>, 4> cell_corner_offset{
    {{0, 0}, {1, 0}, {1, 1}, {0, 1}}};

/// The cell's two triangles as corner indices, cut along the diagonal 1-3 (Appendix C):
/// (0, 1, 3) and (1, 2, 3). Seen in the (s, z) plane both run the same way round, which is the
/// orientation the lifter mesh gives its top facets (normals towards the mill axis). Local facet
/// 2 (i m + j) + t of a lifter is triangle t of cell (i, j).
inline constexpr std::array<std::array<int, 3>, 2> cell_triangles{{{0, 1, 3}, {1, 2, 3}}};

} // namespace mw::liner
