#pragma once
/// \file
/// The constants the contact drivers read: the built law with its per-material-pair parameters,
/// the ball classes of the local particles (distinct radius, mass and material) and, per pair of
/// classes and per (class, wall material), the law's Coef at the run's time step. A charge has a
/// few classes (its size classes), so the constants are made once per class pair instead of per
/// contact and step; above max_classes classes the drivers compute them per contact.
#include "millwear/contact/batch.hpp"
#include "millwear/contact/table.hpp"
#include "millwear/particles/store.hpp"

#include <cmath>
#include <cstdint>
#include <span>
#include <variant>
#include <vector>

namespace mw::contact {

/// How a driver finds a pair's constants: one ball class (one set for every pair), a table per
/// pair of classes, or computed per contact (more than CoefTable::max_classes classes).
enum class PairConstants { one_class, class_table, per_contact };

/// The size class of a ball of radius r [m]: the index of the diameter nearest 2 r (the first
/// of equally near ones). `diameters` is not empty.
inline std::size_t nearest_ball_class(std::span<const Real> diameters, Real r) noexcept {
    std::size_t best = 0;
    for (std::size_t k = 1; k < diameters.size(); ++k)
        if (std::abs(diameters[k] - 2 * r) < std::abs(diameters[best] - 2 * r)) best = k;
    return best;
}

/// One ball class: the balls with this radius [m], mass [kg] and material.
struct BallClass {
    Real radius, mass;
    TypeId material;
};

class CoefTable {
public:
    static constexpr std::size_t max_classes = 64;

    /// `law` (make_law()) for `n_materials` materials at time step dt [s]; `size_diameters`: the
    /// ball size classes [m] of the records (Bookkeeping::ball_classes; empty: none).
    CoefTable(AnyLaw law, std::size_t n_materials, Real dt, std::vector<Real> size_diameters)
        : law_(std::move(law))
        , n_materials_(n_materials)
        , dt_(dt)
        , size_diameters_(std::move(size_diameters)) {}

    /// f(law, params) with the concrete law and its per-material-pair table.
    template <class F> decltype(auto) visit(F&& f) const {
        return std::visit([&](const auto& lt) -> decltype(auto) { return f(lt.first, lt.second); },
                          law_);
    }
    template <class Law> const PairTable<typename Law::Params>& params() const {
        return std::get<std::pair<Law, PairTable<typename Law::Params>>>(law_).second;
    }

    /// Classify the local particles of `p` (owned and ghosts, after a rebuild) and make the
    /// constants of classes that are new. Returns true when classes were added (the caller's
    /// per-class data is then stale).
    bool classify(const ParticleStore& p);

    PairConstants mode() const noexcept {
        if (!class_table_) return PairConstants::per_contact;
        return classes_.size() == 1 ? PairConstants::one_class : PairConstants::class_table;
    }
    /// Every local particle has a class (class_of() holds it).
    bool has_classes() const noexcept { return class_table_; }
    const std::vector<BallClass>& classes() const noexcept { return classes_; }
    const std::uint8_t* class_of() const noexcept { return class_of_.data(); }
    std::size_t n_materials() const noexcept { return n_materials_; }
    Real dt() const noexcept { return dt_; }
    std::size_t memory_bytes() const noexcept { return class_of_.capacity(); }

    /// Per pair of classes (row-major, classes().size() squared).
    template <class Law> const BallPairCoef<Law>* pair_coefs() const {
        return std::get<std::vector<BallPairCoef<Law>>>(pair_coef_).data();
    }
    /// Per (class, wall material) (row-major): the law's Coef of a ball against a wall (R* = r,
    /// m* = m); null without classes.
    template <class Law> const typename Law::Coef* wall_coefs() const {
        return class_table_ ? std::get<std::vector<typename Law::Coef>>(wall_coef_).data()
                            : nullptr;
    }

    /// The ball size classes of the records [m] (empty: none).
    const std::vector<Real>& size_diameters() const noexcept { return size_diameters_; }
    /// Size class of class c (with classes).
    std::size_t size_class_of_class(std::uint8_t c) const noexcept {
        return static_cast<std::size_t>(size_class_of_[c]);
    }
    /// Size class of local particle i of `p` (the store classify() saw).
    std::size_t size_class(const ParticleStore& p, std::size_t i) const noexcept {
        return class_table_ ? size_class_of_class(class_of_[i])
                            : nearest_ball_class(size_diameters_, p.radius[i]);
    }

private:
    AnyLaw law_;
    std::size_t n_materials_;
    Real dt_;
    std::vector<Real> size_diameters_;
    std::vector<BallClass> classes_;
    std::vector<std::uint8_t> class_of_;      ///< per local particle (owned and ghosts), at rebuild
    bool class_table_ = false;                ///< every local particle has a class
    std::size_t made_for_ = 0;                ///< classes the constants below were made for
    std::vector<std::int32_t> size_class_of_; ///< per class: its size class
    std::variant<std::vector<BallPairCoef<LinearLaw>>, std::vector<BallPairCoef<HertzMindlinLaw>>>
        pair_coef_;
    std::variant<std::vector<LinearLaw::Coef>, std::vector<HertzMindlinLaw::Coef>> wall_coef_;
};

} // namespace mw::contact
