#include "millwear/sim/wear_cycle.hpp"

#include <stdexcept>

namespace mw::sim {

std::vector<int> WearStepRecord::take(const WearOutcome& o, Real y_min) {
    removed = o.removed;
    iterations = o.iterations;
    s2 = o.s2;
    max_coplanarity_residual = o.max_coplanarity_residual;
    converged = o.converged;
    converged_reason = o.converged_reason;
    multiplier_rounds = o.multiplier_rounds;
    fixed_nodes = o.fixed_nodes;
    for (const auto& [term, value] : o.terms)
        for (std::size_t t = 0; t < kS2Terms.size(); ++t)
            if (term == kS2Terms[t]) terms[t] = value;
    std::vector<int> reached;
    for (int q : o.nodes_at_y_min)
        if (height[static_cast<std::size_t>(q)] > y_min + 1e-9) reached.push_back(q);
    nodes_at_y_min = static_cast<std::int64_t>(reached.size());
    return reached;
}

std::vector<Real> WearStepRecord::pack() const {
    std::vector<Real> v;
    for (const auto* a :
         {&height, &s, &impact, &abrasion, &flank_impact, &flank_abrasion, &predicted, &removed}) {
        v.push_back(static_cast<Real>(a->size()));
        v.insert(v.end(), a->begin(), a->end());
    }
    v.insert(v.end(),
             {power, torque, toe, shoulder, rate, static_cast<Real>(iterations), s2,
              max_coplanarity_residual, static_cast<Real>(nodes_at_y_min), converged ? 1.0 : 0.0,
              static_cast<Real>(multiplier_rounds), static_cast<Real>(fixed_nodes)});
    v.insert(v.end(), terms.begin(), terms.end());
    // the reason, one character per value (bytes are exact in a double)
    v.push_back(static_cast<Real>(converged_reason.size()));
    for (const char ch : converged_reason) v.push_back(static_cast<unsigned char>(ch));
    v.insert(v.end(), {hours, service_hours, charge_angle, volume_lost_fraction, max_height_before,
                       max_height_after, min_thickness_before, min_thickness_after, max_depth,
                       static_cast<Real>(solves)});
    v.insert(v.end(), age.value.begin(), age.value.end());
    v.insert(v.end(), age.sd.begin(), age.sd.end());
    v.push_back(static_cast<Real>(age.blocks));
    for (const auto* a : {&age.per_block, &age.spectra}) {
        v.push_back(static_cast<Real>(a->size()));
        v.insert(v.end(), a->begin(), a->end());
    }
    return v;
}

WearStepRecord WearStepRecord::unpack(std::span<const Real> v, std::size_t& at, bool timed,
                                      bool aged) {
    WearStepRecord r;
    auto take = [&](std::vector<Real>& a) {
        if (at >= v.size()) throw std::out_of_range("wear step record");
        const auto n = static_cast<std::size_t>(v[at++]);
        if (at + n > v.size()) throw std::out_of_range("wear step record");
        a.assign(v.begin() + static_cast<std::ptrdiff_t>(at),
                 v.begin() + static_cast<std::ptrdiff_t>(at + n));
        at += n;
    };
    for (auto* a : {&r.height, &r.s, &r.impact, &r.abrasion, &r.flank_impact, &r.flank_abrasion,
                    &r.predicted, &r.removed})
        take(*a);
    if (at + 12 + r.terms.size() + 1 > v.size()) throw std::out_of_range("wear step record");
    r.power = v[at++];
    r.torque = v[at++];
    r.toe = v[at++];
    r.shoulder = v[at++];
    r.rate = v[at++];
    r.iterations = static_cast<int>(v[at++]);
    r.s2 = v[at++];
    r.max_coplanarity_residual = v[at++];
    r.nodes_at_y_min = static_cast<std::int64_t>(v[at++]);
    r.converged = v[at++] != 0;
    r.multiplier_rounds = static_cast<int>(v[at++]);
    r.fixed_nodes = static_cast<int>(v[at++]);
    for (Real& t : r.terms) t = v[at++];
    const auto len = static_cast<std::size_t>(v[at++]);
    if (at + len > v.size()) throw std::out_of_range("wear step record");
    for (std::size_t k = 0; k < len; ++k)
        r.converged_reason.push_back(static_cast<char>(static_cast<unsigned char>(v[at++])));
    if (!timed) return r;
    if (at + 10 > v.size()) throw std::out_of_range("wear step record");
    for (Real* x : {&r.hours, &r.service_hours, &r.charge_angle, &r.volume_lost_fraction,
                    &r.max_height_before, &r.max_height_after, &r.min_thickness_before,
                    &r.min_thickness_after, &r.max_depth})
        *x = v[at++];
    r.solves = static_cast<int>(v[at++]);
    if (!aged) return r;
    if (at + 2 * kAgeScalars.size() + 1 > v.size()) throw std::out_of_range("wear step record");
    for (Real& x : r.age.value) x = v[at++];
    for (Real& x : r.age.sd) x = v[at++];
    r.age.blocks = static_cast<std::int64_t>(v[at++]);
    for (auto* a : {&r.age.per_block, &r.age.spectra}) take(*a);
    return r;
}

} // namespace mw::sim
