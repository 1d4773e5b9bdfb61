#include "millwear/neighbor/verlet_list.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mw::neighbor {

void VerletList::build(const ParticleStore& s, Real skin, PairList& out) {
    if (!(skin >= 0) || !std::isfinite(skin))
        throw std::invalid_argument(fmt::format("VerletList: skin must be >= 0, got {}", skin));
    out.clear();
    skin_ = skin;
    const std::size_t n = s.size(), n_owned = s.n_owned;
    Real r_max = 0;
    for (std::size_t i = 0; i < n; ++i) r_max = std::max(r_max, s.radius[i]);
    const Real h = 2 * r_max + skin;
    cells_.build(s.position, n, h > 0 ? h : Real(1));

    const Real* x = s.position.raw().data();
    const GlobalId* id = s.id.data();
    const Real* rad = s.radius.data();
    const auto dims = cells_.dims();
    const auto& entries = cells_.entries();
    for (std::size_t i = 0; i < n_owned; ++i) {
        const auto c = cells_.cell_of(x + 3 * i);
        const Real xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
        const GlobalId idi = id[i];
        const Real ri = rad[i] + skin;
        for (std::int64_t iz = std::max<std::int64_t>(c[2] - 1, 0);
             iz <= std::min(c[2] + 1, dims[2] - 1); ++iz)
            for (std::int64_t iy = std::max<std::int64_t>(c[1] - 1, 0);
                 iy <= std::min(c[1] + 1, dims[1] - 1); ++iy) {
                // the x-neighbours of one (iy, iz) row are contiguous in the cell order
                const std::int64_t c0 = cells_.linear(std::max<std::int64_t>(c[0] - 1, 0), iy, iz);
                const std::int64_t c1 = cells_.linear(std::min(c[0] + 1, dims[0] - 1), iy, iz);
                const std::size_t e1 = cells_.begin(c1 + 1);
                for (std::size_t e = cells_.begin(c0); e < e1; ++e) {
                    const auto j = static_cast<std::size_t>(entries[e]);
                    if (id[j] <= idi) continue; // listed from the smaller id (also skips j == i)
                    const Real dx = x[3 * j] - xi, dy = x[3 * j + 1] - yi, dz = x[3 * j + 2] - zi;
                    const Real cut = ri + rad[j];
                    if (dx * dx + dy * dy + dz * dz < cut * cut) {
                        out.a.push_back(static_cast<LocalIndex>(i));
                        out.b.push_back(static_cast<LocalIndex>(j));
                    }
                }
            }
    }
    n_ref_ = n_owned;
    ref_.assign(x, x + 3 * n_owned);
}

bool VerletList::exceeded_half_skin(const ParticleStore& s) const {
    if (s.n_owned != n_ref_) return true;
    const Real* x = s.position.raw().data();
    const Real lim = 0.25 * skin_ * skin_;
    for (std::size_t i = 0; i < n_ref_; ++i) {
        const Real dx = x[3 * i] - ref_[3 * i], dy = x[3 * i + 1] - ref_[3 * i + 1],
                   dz = x[3 * i + 2] - ref_[3 * i + 2];
        if (dx * dx + dy * dy + dz * dz > lim) return true;
    }
    return false;
}

} // namespace mw::neighbor
