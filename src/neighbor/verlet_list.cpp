#include "millwear/neighbor/verlet_list.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace mw::neighbor {

void VerletList::build(const ParticleStore& s, Real skin, PairList& out, bool record_reference,
                       Scratch* scratch) {
    if (!(skin >= 0) || !std::isfinite(skin))
        throw std::invalid_argument(fmt::format("VerletList: skin must be >= 0, got {}", skin));
    out.clear();
    skin_ = skin;
    const std::size_t n = s.size(), n_owned = s.n_owned;
    Real r_max = 0;
    for (std::size_t i = 0; i < n; ++i) r_max = std::max(r_max, s.radius[i]);
    const Real h = 2 * r_max + skin;
    cells_.build(s.position, n, h > 0 ? h : Real(1), scratch);

    // Copies in cell order, so the inner loop reads contiguous memory. The half stencil of a
    // cell reaches its own z layer and the next one only, so the copy holds two layers of cells
    // at a time (entries [base, base + window) in cell order), refilled per layer: a
    // few layers' particles instead of all n (7.3 MB for the 183,684 balls of the full Lethabo
    // mill, the largest temporary of a rebuild; the pairs and their order are the same).
    const Real* x = s.position.raw().data();
    const auto& entries = cells_.entries();
    const auto dims = cells_.dims();
    const auto layer_begin = [&](std::int64_t cz) {
        return cells_.begin(cells_.linear(0, 0, std::min(cz, dims[2])));
    };
    std::size_t window = 0;
    for (std::int64_t cz = 0; cz < dims[2]; ++cz)
        window = std::max(window, layer_begin(cz + 2) - layer_begin(cz));
    Scratch own; // the packed copy's storage without a caller's scratch: freed at the end
    const std::span<Packed> packed_span =
        (scratch != nullptr ? *scratch : own).take<Packed>(window);
    std::size_t base = 0; // cell-order index of packed_[0]
    const auto pack_layers = [&](std::int64_t cz) {
        base = layer_begin(cz);
        const std::size_t end = layer_begin(cz + 2);
        for (std::size_t e = base; e < end; ++e) {
            const auto i = static_cast<std::size_t>(entries[e]);
            packed_span[e - base] = {x[3 * i], x[3 * i + 1], x[3 * i + 2], s.radius[i],
                                     static_cast<LocalIndex>(i)};
        }
    };
    // Half stencil: every unordered pair is tested once, from the cell that comes first in
    // z-major order (same cell with f > e, the +x cell, the +y row, the three +z rows). A hit is
    // listed as (smaller id, larger id) if the smaller-id particle is owned (the pair rule), which
    // also drops ghost-ghost pairs.
    // sweep(hit) calls hit(lo, hi) for every listed pair in list order.
    const StoreId* const id = s.id.data();
    const auto sweep = [&](auto&& hit) {
        // Two passes per chunk of candidates: the distance tests write every candidate to `near`
        // and advance by the outcome (no branch on it: about half the tests hit, a branch would
        // mispredict), then the hits go through the pair rule in the same order.
        constexpr std::size_t chunk = 64;
        std::array<std::uint32_t, chunk> near;
        const Packed* const packed = packed_span.data();
        const auto test_range = [&](const Packed& pi, std::size_t f0, std::size_t f1) {
            for (std::size_t c0 = f0; c0 < f1; c0 += chunk) {
                const std::size_t c1 = std::min(f1, c0 + chunk);
                std::size_t n_near = 0;
                for (std::size_t f = c0 - base; f < c1 - base; ++f) {
                    const Packed& pj = packed[f];
                    const Real dx = pj.x - pi.x, dy = pj.y - pi.y, dz = pj.z - pi.z;
                    const Real cut = pi.r + pj.r + skin;
                    near[n_near] = static_cast<std::uint32_t>(f);
                    n_near += dx * dx + dy * dy + dz * dz < cut * cut ? 1 : 0;
                }
                const auto ii = static_cast<std::size_t>(pi.index);
                const StoreId id_i = id[ii];
                for (std::size_t q = 0; q < n_near; ++q) {
                    const LocalIndex j = packed[near[q]].index;
                    const auto jj = static_cast<std::size_t>(j);
                    const bool i_lo = id_i < id[jj]; // selects, not branches: a coin flip
                    const LocalIndex lo = i_lo ? pi.index : j, hi = i_lo ? j : pi.index;
                    if (static_cast<std::size_t>(lo) < n_owned) hit(lo, hi);
                }
            }
        };
        for (std::int64_t cz = 0; cz < dims[2]; ++cz) {
            pack_layers(cz);
            for (std::int64_t cy = 0; cy < dims[1]; ++cy)
                for (std::int64_t cx = 0; cx < dims[0]; ++cx) {
                    const std::int64_t c = cells_.linear(cx, cy, cz);
                    const std::size_t h0 = cells_.begin(c), h1 = cells_.begin(c + 1);
                    if (h0 == h1) continue;
                    const std::int64_t x0 = std::max<std::int64_t>(cx - 1, 0);
                    const std::int64_t x1 = std::min(cx + 1, dims[0] - 1);
                    // the x-neighbours of one (y, z) row are one contiguous range in cell order
                    const auto row = [&](std::int64_t iy, std::int64_t iz) {
                        return std::pair{cells_.begin(cells_.linear(x0, iy, iz)),
                                         cells_.begin(cells_.linear(x1, iy, iz) + 1)};
                    };
                    std::pair<std::size_t, std::size_t> rows[4];
                    int n_rows = 0;
                    if (cy + 1 < dims[1]) rows[n_rows++] = row(cy + 1, cz);
                    if (cz + 1 < dims[2])
                        for (std::int64_t iy = std::max<std::int64_t>(cy - 1, 0);
                             iy <= std::min(cy + 1, dims[1] - 1); ++iy)
                            rows[n_rows++] = row(iy, cz + 1);
                    const std::size_t own_end = cells_.begin(cells_.linear(x1, cy, cz) + 1);
                    for (std::size_t e = h0; e < h1; ++e) {
                        const Packed& pi = packed[e - base];
                        test_range(pi, e + 1, own_end); // rest of this cell and the +x cell
                        for (int k = 0; k < n_rows; ++k)
                            test_range(pi, rows[k].first, rows[k].second);
                    }
                }
        }
    };
    // The pair arrays are the largest of a run. They are PodArrays: they grow in place without a
    // copy, their room is address space until written (so no count pass before the first build
    // and no growth policy here), and the pages past a shorter list go back to the system.
    sweep([&](LocalIndex lo, LocalIndex hi) {
        out.a.push_back(lo);
        out.b.push_back(hi);
    });
    out.a.release_tail();
    out.b.release_tail();
    if (scratch != nullptr) cells_.release(); // the bins lie in the caller's scratch
    if (!record_reference) {
        n_ref_ = 0;
        std::vector<Real>().swap(ref_);
        return;
    }
    n_ref_ = n_owned;
    // Room for a sixteenth more when it must grow, the old block freed first: a slab that gains
    // balls would otherwise move it at every rebuild, the old and new block both resident
    // (24 B a ball each, docs/performance.md §5).
    if (3 * n_owned > ref_.capacity()) {
        std::vector<Real>().swap(ref_);
        ref_.reserve(3 * (n_owned + n_owned / 16));
    }
    ref_.assign(x, x + 3 * n_owned);
}

bool VerletList::exceeded_half_skin(const ParticleStore& s) const {
    if (s.n_owned != n_ref_) return true;
    const Real* x = s.position.raw().data();
    const Real lim = half_skin_limit2();
    for (std::size_t i = 0; i < n_ref_; ++i) {
        const Real dx = x[3 * i] - ref_[3 * i], dy = x[3 * i + 1] - ref_[3 * i + 1],
                   dz = x[3 * i + 2] - ref_[3 * i + 2];
        if (dx * dx + dy * dy + dz * dz > lim) return true;
    }
    return false;
}

} // namespace mw::neighbor
