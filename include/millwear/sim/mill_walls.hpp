#pragma once
/// \file
/// The walls of a scene as the wall driver sees them (contact::WallSource): every owned ball
/// against static walls, or, in a mill, the wall candidates: the owned balls that can touch a
/// wall before the next rebuild, with the lifter triangles each can reach.
#include "millwear/contact/contact_store.hpp"
#include "millwear/contact/wall_driver.hpp"
#include "millwear/sim/walls.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace mw::sim {

/// The owned balls that can touch a mill's walls before the next rebuild (ascending), in a mill
/// without static meshes: those whose position at the last rebuild is within half a skin of an
/// end wall, of the shell, or of the lifter zone (rho >= wall_free_radius - r) where a lifter can
/// be in reach, plus those with a wall record. A ball moves less than half a skin between
/// rebuilds, so the others touch nothing and the wall loop skips them (the same contacts, in the
/// same order). Each candidate's lifter triangles are those it can reach (MillLiner::
/// lifter_reachable within half a skin and window() of the rotation rotation()). The candidates
/// are found again when the rotation leaves that window or the liner's revision changes
/// (stale()).
class MillWallCandidates {
public:
    struct Candidate {
        LocalIndex ball;
        std::uint32_t run_begin, run_end; ///< its lifter triangles: runs_[begin, end)
    };

    /// Finds the candidates among the n_owned owned balls of `p` from their positions at the
    /// last rebuild `ref` (interleaved; another size: every ball), the mill's rotation now [rad],
    /// the Verlet skin [m] and the wall records (sorted by ball). Every owned ball is a candidate
    /// when `enabled` is false, without a mill (`mill` null) or with static meshes.
    void find(bool enabled, const MillWalls* mill, const ParticleStore& p,
              std::span<const Real> ref, Real skin, Real rotation,
              const std::vector<contact::WallRecord>& records);
    /// The liner changed (a wear step) or the rotation left the window since find().
    bool stale(const MillWalls& m, Real rotation) const noexcept {
        return m.liner.revision() != revision_ || !(std::abs(rotation - rotation_) <= window_);
    }

    bool all() const noexcept { return all_; } ///< every owned ball (and every lifter)
    std::size_t size() const noexcept { return cand_.size(); }
    std::size_t ball(std::size_t u) const noexcept {
        return static_cast<std::size_t>(cand_[u].ball);
    }
    std::span<const int> runs(std::size_t u) const noexcept {
        return {runs_.data() + cand_[u].run_begin, cand_[u].run_end - cand_[u].run_begin};
    }

private:
    std::vector<Candidate> cand_;
    std::vector<int> runs_; ///< MillLiner::lifter_candidates' runs of all candidates
    bool all_ = true;
    std::uint64_t revision_ = 0;     ///< the liner's, when the candidates were found
    Real rotation_ = 0, window_ = 0; ///< [rad]
};

/// A mill's walls at one rotation [rad] for the wall driver: the candidates' contacts.
class MillWallSource {
public:
    MillWallSource(const MillWalls& walls, const MillWallCandidates& cand, Real rotation,
                   std::size_t n_owned) noexcept
        : walls_(walls)
        , cand_(cand)
        , rotation_(rotation)
        , n_(cand.all() ? n_owned : cand.size()) {}
    std::size_t size() const noexcept { return n_; }
    std::size_t ball(std::size_t u) const noexcept { return cand_.all() ? u : cand_.ball(u); }
    bool sparse() const noexcept { return !cand_.all(); }
    template <class F> void for_each_contact(std::size_t u, const Vec3& x, Real r, F&& f) const {
        const liner::LifterLookup lookup =
            cand_.all() ? liner::LifterLookup::all() : liner::LifterLookup::listed(cand_.runs(u));
        walls_.liner.for_each_contact(x, r, rotation_, walls_.omega, f, lookup);
    }
    Real rotation() const noexcept { return rotation_; }
    const MillWalls& walls() const noexcept { return walls_; }

private:
    const MillWalls& walls_;
    const MillWallCandidates& cand_;
    Real rotation_;
    std::size_t n_;
};

/// Static walls (planes, meshes) for the wall driver: every owned ball.
class StaticWallSource {
public:
    StaticWallSource(const geometry::StaticWalls& walls, std::size_t n_owned) noexcept
        : walls_(walls)
        , n_(n_owned) {}
    std::size_t size() const noexcept { return n_; }
    std::size_t ball(std::size_t u) const noexcept { return u; }
    bool sparse() const noexcept { return false; }
    template <class F> void for_each_contact(std::size_t, const Vec3& x, Real r, F&& f) const {
        walls_.for_each_contact(x, r, f);
    }

private:
    const geometry::StaticWalls& walls_;
    std::size_t n_;
};

static_assert(contact::WallSource<MillWallSource>);
static_assert(contact::WallSource<StaticWallSource>);

} // namespace mw::sim
