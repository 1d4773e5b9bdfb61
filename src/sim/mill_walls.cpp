#include "millwear/sim/mill_walls.hpp"

#include <cmath>

namespace mw::sim {

void MillWallCandidates::find(bool enabled, const MillWalls* m, const ParticleStore& p,
                              std::span<const Real> ref, Real skin, Real rotation,
                              const std::vector<contact::WallRecord>& records) {
    cand_.clear(); // keeps its capacity: found again every few steps
    runs_.clear();
    const std::size_t n = p.n_owned;
    all_ =
        !enabled || m == nullptr || m->liner.static_walls().n_meshes() > 0 || ref.size() != 3 * n;
    if (all_) return;
    const liner::MillLiner& liner = m->liner;
    revision_ = liner.revision();
    const Real free = liner.wall_free_radius(), len = liner.length(), shell = liner.radius();
    // half a skin (the most a ball moves before the next rebuild) and a margin for rounding
    const Real h = 0.5 * skin * (1 + 1e-6) + 1e-9 * (free + len);
    // the lifters' reach is checked for a window of rotation that they turn through while a
    // ball at the shell moves half a skin (then the candidates are found again)
    rotation_ = rotation;
    window_ = 0.5 * skin / liner.radius();
    // Each ball's runs are made in a scratch array and appended while they fit: the runs' array
    // is never grown by doubling (the steps it frees raised glibc's mmap threshold and left 1-3 MB
    // of holes in the heap of a resumed Lethabo run). When they do not fit, the search goes on
    // counting, the array is made for the total and a quarter more, and the search is made
    // again. Returns 0, or the total that did not fit.
    std::vector<int> scratch;
    const auto search = [&]() -> std::size_t {
        cand_.clear();
        runs_.clear();
        bool fits = true;
        std::size_t total = 0;
        std::size_t cursor = 0; // records are sorted by ball
        for (std::size_t i = 0; i < n; ++i) {
            while (cursor < records.size() && static_cast<std::size_t>(records[cursor].ball) < i)
                ++cursor;
            const bool record =
                cursor < records.size() && static_cast<std::size_t>(records[cursor].ball) == i;
            const Vec3 c(ref[3 * i], ref[3 * i + 1], ref[3 * i + 2]);
            const Real r = p.radius[i];
            const Real rho = std::sqrt(c.x() * c.x() + c.y() * c.y());
            const bool shell_zone = !(rho + h < free - r);
            const bool ends = !(c.z() - h > r && len - c.z() - h > r);
            if (!shell_zone && !record && !ends) continue;
            // the lifter triangles it may touch before the candidates are found again
            scratch.clear();
            if (shell_zone && liner.lifter_reachable(c, r, h, rotation_, window_))
                liner.lifter_candidates(c, r, h, rotation_, window_, scratch);
            total += scratch.size();
            fits = fits && runs_.size() + scratch.size() <= runs_.capacity();
            if (!fits) continue;
            // in the lifters' band but out of their reach and of the shell's (between two
            // lifters, nearer the axis than one radius off the shell): nothing to touch either;
            // a ball with a wall record is visited all the same (its contact's end is an event)
            if (!record && scratch.empty() && !ends && rho + h < shell - r) continue;
            const auto run_begin = static_cast<std::uint32_t>(runs_.size());
            runs_.insert(runs_.end(), scratch.begin(), scratch.end());
            cand_.push_back(
                {static_cast<LocalIndex>(i), run_begin, static_cast<std::uint32_t>(runs_.size())});
        }
        return fits ? 0 : total;
    };
    if (const std::size_t need = search(); need > 0) {
        std::vector<int>().swap(runs_);
        runs_.reserve(need + need / 4);
        search();
    }
}

} // namespace mw::sim
