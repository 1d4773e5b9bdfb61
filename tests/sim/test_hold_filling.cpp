// charge.hold_filling: J of the free volume pi R^2 L less the lifters, held when the lifters
// change (raise, shim), to 0.1 % (docs/geometry.md §7).
#include "millwear/io/case.hpp"
#include "millwear/sim/lifters.hpp"
#include "millwear/sim/scene.hpp"

#include <catch2/catch.hpp>

#include "case_text.hpp"
#include <cmath>
#include <string>

using namespace mw;

namespace {

// D = 1 m, a 0.1 m slice, 12 rectangular lifters 50 mm wide and 40 mm high, J = 0.3, 20 mm
// balls (about 3,300: one ball is 0.03 % of the bed).
const std::string mill = std::string(mw::test::kSteelOnLiner) + R"(
[mill]
diameter = 1.0
length = 0.1
material = "liner"
[mill.speed]
fraction_critical = 0.7
[lifters]
count = 12
[lifters.shape]
type = "rectangle"
width = 0.05
height = 0.04
[charge]
filling = 0.3
porosity = 0.4
material = "steel"
[[charge.sizes]]
diameter = 0.02
fraction = 1.0
[run]
record_revolutions = 1
)";

sim::Scene scene(std::vector<std::string> sets) {
    std::vector<io::Override> o;
    for (const auto& s : sets) o.push_back(io::parse_override(s));
    return sim::build_scene(io::parse_case_string(mill, "hold.toml", o));
}

constexpr Real R = 0.5, L = 0.1, N = 12, J = 0.3, porosity = 0.4, d = 0.02;
const Real shell = pi * R * R * L;
/// The bed volume of n balls of 20 mm: n pi d^3 / 6 / (1 - porosity).
Real bed(std::int64_t n) {
    return static_cast<Real>(n) * pi * d * d * d / 6 / (1 - porosity);
}
/// A rectangle w x h on the shell: the polar strip (R^2 - (R - h)^2) / 2 * (w / R).
Real rectangle_area(Real w, Real h) {
    return 0.5 * (R * R - (R - h) * (R - h)) * w / R;
}
/// The area between the shell and a profile, by the shoelace formula of its polygon: the
/// profile cut finely (straight in (s, h) between nodes), then back along the shell.
Real polygon_area(const liner::Profile& p) {
    std::vector<std::pair<Real, Real>> v;
    auto at = [&](Real s, Real h) {
        v.emplace_back((R - h) * std::sin(s / R), (R - h) * std::cos(s / R));
    };
    const int cuts = 400;
    for (std::size_t i = 0; i + 1 < p.s.size(); ++i)
        for (int k = 0; k < cuts; ++k) {
            const Real t = Real(k) / cuts;
            at(p.s[i] + t * (p.s[i + 1] - p.s[i]), p.h[i] + t * (p.h[i + 1] - p.h[i]));
        }
    at(p.s.back(), p.h.back());
    for (int k = 0; k <= 4000; ++k) at(p.s.back() + (p.s.front() - p.s.back()) * k / 4000.0, 0);
    Real a2 = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
        const auto& a = v[i];
        const auto& b = v[(i + 1) % v.size()];
        a2 += a.first * b.second - b.first * a.second;
    }
    return std::abs(a2) / 2;
}

} // namespace

TEST_CASE("charge.hold_filling holds J of the free volume to 0.1 % when the lifters change",
          "[charge][hold]") {
    // without hold_filling, J is of pi R^2 L whatever the lifters
    const sim::Scene plain = scene({});
    const sim::Scene plain_raised =
        scene({"lifters.operators=[{type = \"raise\", height = 0.02}]"});
    CHECK(plain.n_particles == plain_raised.n_particles);
    CHECK(bed(plain.n_particles) / shell == Approx(J).epsilon(1e-3));
    CHECK_FALSE(plain.liner.hold_filling);

    // held: J of pi R^2 L less the lifters, by the hand formula of a rectangle on the shell
    const sim::Scene held = scene({"charge.hold_filling=true"});
    const Real free0 = shell - N * L * rectangle_area(0.05, 0.04);
    CHECK(bed(held.n_particles) / free0 == Approx(J).epsilon(1e-3));
    CHECK(held.liner.lifter_volume == Approx(shell - free0).epsilon(1e-12));
    CHECK(held.liner.balls_of_shell_volume == plain.n_particles);
    CHECK(held.n_particles < plain.n_particles);

    // raised by 20 mm: more lifter, fewer balls, the same J
    const sim::Scene raised = scene(
        {"charge.hold_filling=true", "lifters.operators=[{type = \"raise\", height = 0.02}]"});
    const Real free1 = shell - N * L * rectangle_area(0.05, 0.06);
    CHECK(bed(raised.n_particles) / free1 == Approx(J).epsilon(1e-3));
    CHECK(raised.liner.balls_as_read == held.n_particles);
    CHECK(raised.n_particles < held.n_particles);

    // shimmed by 10 mm: the tilted lifter's area by its polygon, not by the code's formula
    const std::vector<std::string> shim{"charge.hold_filling=true",
                                        "lifters.operators=[{type = \"shim\", height = 0.01}]"};
    const sim::Scene shimmed = scene(shim);
    std::vector<io::Override> o;
    for (const auto& s : shim) o.push_back(io::parse_override(s));
    const sim::LifterSource src = sim::lifter_source(io::parse_case_string(mill, "hold.toml", o));
    const Real free2 = shell - N * L * polygon_area(*src.stages.back().profile);
    CHECK(bed(shimmed.n_particles) / free2 == Approx(J).epsilon(1e-3));
    CHECK(shimmed.n_particles < held.n_particles);
    // the set-up says so
    REQUIRE_FALSE(shimmed.notes.empty());
    CHECK_THAT(shimmed.notes.back(), Catch::Contains("charge held at J = 0.3 of the free volume"));
}
