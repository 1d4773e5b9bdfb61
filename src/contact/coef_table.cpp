#include "millwear/contact/coef_table.hpp"

namespace mw::contact {

bool CoefTable::classify(const ParticleStore& p) {
    const std::size_t n = p.size();
    class_of_.resize(n);
    class_table_ = true;
    std::size_t last = 0; // neighbours in store order mostly share a class
    for (std::size_t i = 0; i < n && class_table_; ++i) {
        const Real r = p.radius[i], m = mass_of(p, i);
        const TypeId mat = p.material[i];
        const auto same = [&](const BallClass& c) {
            return c.radius == r && c.mass == m && c.material == mat;
        };
        if (last < classes_.size() && same(classes_[last])) {
            class_of_[i] = static_cast<std::uint8_t>(last);
            continue;
        }
        std::size_t c = 0;
        while (c < classes_.size() && !same(classes_[c])) ++c;
        if (c == classes_.size()) {
            if (c == max_classes) {
                class_table_ = false; // a continuous size distribution: constants per contact
                break;
            }
            classes_.push_back({r, m, mat});
        }
        class_of_[i] = static_cast<std::uint8_t>(c);
        last = c;
    }
    if (!class_table_ || classes_.size() == made_for_) return false;
    const std::size_t nc = classes_.size();
    made_for_ = nc;
    // the size class of each ball class (ball wear per size, Bookkeeping::ball_classes)
    size_class_of_.resize(nc);
    for (std::size_t c = 0; c < nc && !size_diameters_.empty(); ++c)
        size_class_of_[c] =
            static_cast<std::int32_t>(nearest_ball_class(size_diameters_, classes_[c].radius));
    visit([&](const auto& law, const auto& table) {
        using Law = std::decay_t<decltype(law)>;
        auto& t = pair_coef_.template emplace<std::vector<BallPairCoef<Law>>>(nc * nc);
        for (std::size_t ca = 0; ca < nc; ++ca)
            for (std::size_t cb = 0; cb < nc; ++cb) {
                const BallClass &A = classes_[ca], &B = classes_[cb];
                t[ca * nc + cb] = ball_pair_coef(law, table(A.material, B.material), A.radius,
                                                 B.radius, A.mass, B.mass, dt_);
            }
        const std::size_t nm = n_materials_;
        auto& wt = wall_coef_.template emplace<std::vector<typename Law::Coef>>(nc * nm);
        for (std::size_t ca = 0; ca < nc; ++ca)
            for (std::size_t w = 0; w < nm; ++w) {
                const BallClass& A = classes_[ca];
                wt[ca * nm + w] =
                    law.coef(table(A.material, static_cast<TypeId>(w)), A.radius, A.mass, dt_);
            }
    });
    return true;
}

} // namespace mw::contact
