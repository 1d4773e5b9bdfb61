#include "millwear/sim/wear_cycle.hpp"

#include <stdexcept>

namespace mw::sim {

std::vector<Real> WearStepRecord::pack() const {
    std::vector<Real> v;
    for (const auto* a : {&height, &s, &impact, &abrasion, &predicted, &removed}) {
        v.push_back(static_cast<Real>(a->size()));
        v.insert(v.end(), a->begin(), a->end());
    }
    v.insert(v.end(), {power, torque, toe, shoulder, rate, static_cast<Real>(iterations), s2,
                       max_coplanarity_residual, static_cast<Real>(nodes_at_y_min)});
    return v;
}

WearStepRecord WearStepRecord::unpack(std::span<const Real> v, std::size_t& at) {
    WearStepRecord r;
    auto take = [&](std::vector<Real>& a) {
        if (at >= v.size()) throw std::out_of_range("wear step record");
        const auto n = static_cast<std::size_t>(v[at++]);
        if (at + n > v.size()) throw std::out_of_range("wear step record");
        a.assign(v.begin() + static_cast<std::ptrdiff_t>(at),
                 v.begin() + static_cast<std::ptrdiff_t>(at + n));
        at += n;
    };
    for (auto* a : {&r.height, &r.s, &r.impact, &r.abrasion, &r.predicted, &r.removed}) take(*a);
    if (at + 9 > v.size()) throw std::out_of_range("wear step record");
    r.power = v[at++];
    r.torque = v[at++];
    r.toe = v[at++];
    r.shoulder = v[at++];
    r.rate = v[at++];
    r.iterations = static_cast<int>(v[at++]);
    r.s2 = v[at++];
    r.max_coplanarity_residual = v[at++];
    r.nodes_at_y_min = static_cast<std::int64_t>(v[at++]);
    return r;
}

} // namespace mw::sim
