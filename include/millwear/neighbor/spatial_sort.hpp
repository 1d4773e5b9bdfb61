#pragma once
/// \file
/// Cache-friendly reordering of the owned particles.
#include "millwear/core/types.hpp"
#include "millwear/particles/store.hpp"

#include <cstddef>
#include <vector>

namespace mw::neighbor {

/// Permutation of the owned particles into z-major cell order (cells of edge `cell_size` [m],
/// z slowest, then y, then x; ties by id). new[k] = old[perm[k]]. The result depends only on the
/// set of (id, position), not on the current order. cell_size > 0, else std::invalid_argument.
std::vector<std::size_t> spatial_sort(const ParticleStore& s, Real cell_size);

/// Reorders every field (for_each_field) of the owned range so that new[k] = old[perm[k]]; ghosts
/// are untouched (a halo plan built before is invalid afterwards). Throws std::invalid_argument
/// unless perm is a permutation of 0..n_owned-1.
void apply_permutation(ParticleStore& s, const std::vector<std::size_t>& perm);

} // namespace mw::neighbor
