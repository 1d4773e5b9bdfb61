#pragma once
/// \file
/// Cache-friendly reordering of the owned particles.
#include "millwear/core/scratch.hpp"
#include "millwear/core/types.hpp"
#include "millwear/particles/store.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace mw::neighbor {

/// Permutation of the owned particles into z-major cell order (cells of edge `cell_size` [m],
/// z slowest, then y, then x; ties by id). new[k] = old[perm[k]]. The result depends only on the
/// set of (id, position), not on the current order. cell_size > 0, else std::invalid_argument.
std::vector<std::size_t> spatial_sort(const ParticleStore& s, Real cell_size);
/// The same permutation, written into `perm` (n_owned entries, else std::invalid_argument), its
/// sort keys (8 B a particle) placed in `scratch`: a rebuild lends it storage that is dead then.
void spatial_sort(const ParticleStore& s, Real cell_size, std::span<std::uint32_t> perm,
                  Scratch& scratch);

/// Reorders every field (for_each_field) of the owned range so that new[k] = old[perm[k]]; ghosts
/// are untouched (a halo plan built before is invalid afterwards). Throws std::invalid_argument
/// unless perm is a permutation of 0..n_owned-1.
void apply_permutation(ParticleStore& s, const std::vector<std::size_t>& perm);
/// The same with a 32-bit permutation, its check's marks (1 B a particle) placed in `scratch`;
/// with `skip_forces` the force and torque fields are left as they are (a rebuild recomputes
/// them: their storage may hold `perm` and the scratch).
void apply_permutation(ParticleStore& s, std::span<const std::uint32_t> perm, Scratch& scratch,
                       bool skip_forces);

} // namespace mw::neighbor
