// Reductions of a mill's record on synthetic curves: toe and shoulder of a lifter force curve
// (bins never visited, crossings inside a bin, a shoulder near 360 degrees), the circular mean
// over lifters and the pooled curve of a short record (docs/physics.md §5).
#include "millwear/sim/morrell.hpp"
#include "millwear/sim/results.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <limits>
#include <vector>

using mw::Real;
using mw::sim::circular_stats_deg;
using mw::sim::lifter_angles;
using mw::sim::toe_and_shoulder;

namespace {

constexpr Real NaN = std::numeric_limits<Real>::quiet_NaN();

/// A loaded arc as a function of the angle: 0 outside, rising linearly over [rise0, rise1],
/// 1 on the arc, falling linearly over [fall0, fall1] (angles may run past 360).
struct Arc {
    Real rise0, rise1, fall0, fall1;
    Real operator()(Real a) const {
        // place a in [rise0 - 90, rise0 + 270)
        while (a < rise0 - 90) a += 360;
        while (a >= rise0 + 270) a -= 360;
        if (a <= rise0 || a >= fall1) return 0;
        if (a < rise1) return (a - rise0) / (rise1 - rise0);
        if (a <= fall0) return 1;
        return (fall1 - a) / (fall1 - fall0);
    }
};

/// The bin averages of f over the 1-degree bins (f is piecewise linear with kinks at whole
/// degrees, so the average is the value at the centre).
std::vector<Real> bins(const std::function<Real(Real)>& f) {
    std::vector<Real> v(360);
    for (int d = 0; d < 360; ++d) v[static_cast<std::size_t>(d)] = f(d + 0.5);
    return v;
}

} // namespace

TEST_CASE("toe and shoulder are the threshold crossings, placed inside their bins",
          "[results][toe]") {
    const auto f = bins(Arc{135, 145, 315, 325});
    SECTION("a crossing at a bin edge") {
        const auto [toe, sh] = toe_and_shoulder(f, 0.3);
        CHECK(toe == Approx(138.0).margin(1e-9));
        CHECK(sh == Approx(322.0).margin(1e-9));
    }
    SECTION("a crossing inside a bin") {
        const auto [toe, sh] = toe_and_shoulder(f, 0.33);
        CHECK(toe == Approx(138.3).margin(1e-9));
        CHECK(sh == Approx(321.7).margin(1e-9));
    }
    SECTION("noise gaps of up to 5 degrees do not end the loaded arc") {
        auto g = f;
        for (int d = 200; d < 205; ++d) g[static_cast<std::size_t>(d)] = 0;
        const auto [toe, sh] = toe_and_shoulder(g, 0.3);
        CHECK(toe == Approx(138.0).margin(1e-9));
        CHECK(sh == Approx(322.0).margin(1e-9));
    }
    SECTION("never above the threshold, or never falling back") {
        CHECK(std::isnan(toe_and_shoulder(f, 2.0).first));
        CHECK(std::isnan(toe_and_shoulder(std::vector<Real>(360, 1.0), 0.3).second));
    }
}

TEST_CASE("degrees a lifter never visited are unknown, not below the threshold", "[results][toe]") {
    const auto full = bins(Arc{135, 145, 315, 325});
    auto visited = [&](int from, int to) { // the lifter saw [from, to) only (mod 360)
        std::vector<Real> v(360, NaN);
        for (int d = from; d < to; ++d) v[static_cast<std::size_t>(d % 360)] = full[d % 360];
        return v;
    };
    SECTION("the rise was not seen: no toe, no shoulder") {
        // the old reading took the first visited degree (200) as the toe
        const auto [toe, sh] = toe_and_shoulder(visited(200, 359), 0.3);
        CHECK(std::isnan(toe));
        CHECK(std::isnan(sh));
    }
    SECTION("the fall was not seen: no shoulder, and the lifter gives no pair") {
        const auto [toe, sh] = toe_and_shoulder(visited(100, 300), 0.3);
        CHECK(std::isnan(toe));
        CHECK(std::isnan(sh));
    }
    SECTION("the fall was seen, but not the 5 degrees after it that confirm it") {
        CHECK(std::isnan(toe_and_shoulder(visited(100, 325), 0.3).second));
    }
    SECTION("both crossings seen: the values of the whole curve") {
        const auto [toe, sh] = toe_and_shoulder(visited(120, 340), 0.3);
        CHECK(toe == Approx(138.0).margin(1e-9));
        CHECK(sh == Approx(322.0).margin(1e-9));
    }
}

TEST_CASE("a shoulder near 360 degrees: crossings past 360 and the circular mean over lifters",
          "[results][toe]") {
    SECTION("one curve whose loaded arc runs over 12 o'clock") {
        const auto f = bins(Arc{140, 150, 355, 365});
        const auto [toe, sh] = toe_and_shoulder(f, 0.5);
        CHECK(toe == Approx(145.0).margin(1e-9));
        CHECK(sh == Approx(0.0).margin(1e-9));
        const auto g = bins(Arc{140, 150, 357, 367});
        CHECK(toe_and_shoulder(g, 0.5).second == Approx(2.0).margin(1e-9));
    }
    SECTION("the mean of 358, 359, 1 and 2 degrees is 0, not 180") {
        const std::vector<Real> a{358, 359, 1, 2, NaN};
        const auto st = circular_stats_deg(a);
        CHECK(st.count == 4);
        CHECK(std::min(st.mean, 360 - st.mean) == Approx(0.0).margin(1e-9));
        CHECK(st.earliest == Approx(358.0).margin(1e-9));
        CHECK(st.latest == Approx(2.0).margin(1e-9));
        CHECK(std::isnan(circular_stats_deg(std::vector<Real>{NaN}).mean));
    }
}

namespace {

/// n_lifters lifters spaced evenly, lifter k starting at angle 30 k, each seeing the curve f
/// (normal part; tangential 0) over `revs` revolutions: samples and time averages per degree.
struct Record {
    std::vector<Real> fn, ft;
    std::vector<std::int64_t> samples;
};
Record record(int n_lifters, Real revs, const std::vector<Real>& f, Real spacing = 30) {
    Record r;
    const auto n = static_cast<std::size_t>(n_lifters) * 360;
    r.fn.assign(n, 0.0);
    r.ft.assign(n, 0.0);
    r.samples.assign(n, 0);
    const int steps_per_degree = 4;
    for (int k = 0; k < n_lifters; ++k) {
        const auto total = static_cast<int>(std::lround(revs * 360 * steps_per_degree));
        for (int s = 0; s < total; ++s) {
            const Real a = k * spacing + (s + 0.5) / steps_per_degree;
            const auto d = static_cast<std::size_t>(static_cast<int>(std::floor(a)) % 360);
            const std::size_t q = static_cast<std::size_t>(k) * 360 + d;
            r.samples[q] += 1;
            r.fn[q] += f[d];
        }
    }
    for (std::size_t q = 0; q < n; ++q) {
        r.fn[q] = r.samples[q] > 0 ? r.fn[q] / static_cast<Real>(r.samples[q]) : NaN;
        r.ft[q] = r.samples[q] > 0 ? 0.0 : NaN;
    }
    return r;
}

} // namespace

TEST_CASE("a record of a revolution or more: circular mean over the lifters, with their count",
          "[results][toe]") {
    const auto f = bins(Arc{135, 145, 355, 365}); // shoulder at 2 degrees
    const Record r = record(12, 1.0, f);
    const auto a = lifter_angles(r.fn, r.ft, r.samples, 12, 0.3, 1.0);
    CHECK(a.full_revolution);
    CHECK(a.source == "lifters");
    CHECK(a.toe_lifters.count == 12);
    CHECK(a.toe_mean == Approx(138.0).margin(1e-9));
    CHECK(a.shoulder_mean == Approx(2.0).margin(1e-9)); // the arithmetic mean would be 2 as well,
    // but one lifter whose curve is shifted past 360 must not pull the mean to 180:
    auto fn = r.fn;
    const auto g = bins(Arc{135, 145, 353, 363}); // shoulder at 0 degrees
    for (std::size_t d = 0; d < 360; ++d) fn[d] = g[d];
    const auto b = lifter_angles(fn, r.ft, r.samples, 12, 0.3, 1.0);
    CHECK(std::min(std::abs(b.shoulder_mean - 360), b.shoulder_mean) < 2.0);
    CHECK(b.shoulder_lifters.earliest == Approx(0.0).margin(1e-9));
    CHECK(b.shoulder_lifters.latest == Approx(2.0).margin(1e-9));
    CHECK(b.warnings.empty());
}

TEST_CASE("a record shorter than one revolution per lifter: the pooled curve, and a warning",
          "[results][toe]") {
    const auto f = bins(Arc{135, 145, 315, 325});
    const Record r = record(12, 0.25, f);
    const auto a = lifter_angles(r.fn, r.ft, r.samples, 12, 0.3, 0.25);
    CHECK_FALSE(a.full_revolution);
    CHECK(a.source == "pooled");
    CHECK(a.toe_lifters.count == 0); // no lifter saw both crossings in a quarter revolution
    CHECK(a.toe_mean == Approx(138.0).margin(1e-9));
    CHECK(a.shoulder_mean == Approx(322.0).margin(1e-9));
    REQUIRE(a.warnings.size() == 1);
    CHECK(a.warnings[0].find("shorter than one revolution") != std::string::npos);
    // the pooled curve covers every degree here (12 lifters, 90 degrees each)
    for (Real v : a.pooled_normal) CHECK(std::isfinite(v));

    // 0.75 revolution: most lifters have both, some not; still the pooled answer
    const Record r3 = record(12, 0.75, f);
    const auto c = lifter_angles(r3.fn, r3.ft, r3.samples, 12, 0.3, 0.75);
    CHECK(c.source == "pooled");
    CHECK(c.toe_lifters.count > 0);
    CHECK(c.toe_lifters.count < 12);
    for (std::size_t k = 0; k < 12; ++k)
        if (std::isfinite(c.toe[k])) {
            CHECK(c.toe[k] == Approx(138.0).margin(1e-9));
            CHECK(c.shoulder[k] == Approx(322.0).margin(1e-9));
        }
}

TEST_CASE("Morrell's net power on a case computed by hand", "[results][morrell]") {
    // L = 1 m, r_m = 1 m, N_m = 0.25 rev/s, rho = 4680 kg/m^3 (steel with 40 % voids), J = 0.3,
    // toe 140 deg and shoulder 320 deg here, i.e. 230 deg and 50 deg in Morrell's convention.
    // By hand: loaded arc A = pi; sin 50 - sin 230 = 2 cos 40 = 1.532089; z = 0.7^0.4532 =
    // 0.850743; rbar = (1 + (1 - 0.6)^0.5) / 2 = 0.816228 m; t_f = (2 rbar 1.532089 / 9.81)^0.5 =
    // 0.504926 s; t_c = pi / (2 pi 0.125) = 4 s; beta = 4 / 4.504926 = 0.887917;
    // r_i = (1 - 0.6 beta)^0.5 = 0.683557 m;
    // P = pi 9.81 4680 0.25 / (3 (1 - z r_i)) (2 - 3 z r_i + r_i^3 (3 z - 2)) 1.532089
    //   = 19,000.75 W.
    mw::sim::MorrellInput in;
    in.length = 1;
    in.radius = 1;
    in.rev_per_s = 0.25;
    in.density = 4680;
    in.filling = 0.3;
    in.toe_deg = 140;
    in.shoulder_deg = 320;
    const auto m = mw::sim::morrell_power(in);
    CHECK(m.theta_t == Approx(230 * mw::pi / 180));
    CHECK(m.theta_s == Approx(50 * mw::pi / 180));
    CHECK(m.arc == Approx(mw::pi));
    CHECK(m.z == Approx(0.850743).epsilon(1e-6));
    CHECK(m.t_f == Approx(0.504926).epsilon(1e-6));
    CHECK(m.t_c == Approx(4.0));
    CHECK(m.beta == Approx(0.887917).epsilon(1e-6));
    CHECK(m.r_i == Approx(0.683557).epsilon(1e-6));
    CHECK(m.power == Approx(19000.75).epsilon(1e-6));
    SECTION("linear in length and density") {
        in.length = 2;
        in.density = 2340;
        CHECK(mw::sim::morrell_power(in).power == Approx(19000.75).epsilon(1e-6));
    }
    SECTION("a shoulder past 12 o'clock, and no toe") {
        in.shoulder_deg = 365; // 5 deg past 12 o'clock: the arc is 225 deg
        CHECK(mw::sim::morrell_power(in).arc == Approx(225 * mw::pi / 180));
        in.toe_deg = std::numeric_limits<Real>::quiet_NaN();
        CHECK(std::isnan(mw::sim::morrell_power(in).power));
    }
}
