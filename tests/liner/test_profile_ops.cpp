// Profile operators (shim, raise, reverse), the fit check and the lifter's cross-section area
// (docs/geometry.md §4b).
#include "millwear/core/error.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/liner/profile_ops.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

using mw::Real;
using namespace mw::liner;

namespace {

const std::string mesh_dir = std::string(MW_SOURCE_DIR) + "/mesh/";
const OpSite site{"case.toml", "lifters.operators.0", 7};

template <class F> mw::InputError expect_input_error(F&& f, const std::string& key) {
    try {
        f();
    } catch (const mw::InputError& e) {
        INFO(e.what());
        CHECK(e.file() == "case.toml");
        CHECK(e.key() == key);
        CHECK(e.line() == 7);
        return e;
    }
    FAIL("no InputError");
    return {"", "", ""};
}

/// The point of profile node (s, h) in the frame with the axis at the origin and the leading
/// edge s = 0 at (0, R).
std::pair<Real, Real> xy(Real s, Real h, Real R) {
    return {(R - h) * std::sin(s / R), (R - h) * std::cos(s / R)};
}
Real dist(std::pair<Real, Real> a, std::pair<Real, Real> b) {
    return std::hypot(a.first - b.first, a.second - b.second);
}

} // namespace

TEST_CASE("the shim tilts a lifter about its leading foot as a hand calculation says",
          "[liner][operators][shim]") {
    // Hand calculation, Kendal shell R = 2.346 m, a 200 mm x 100 mm rectangle, a 50 mm bar.
    // Leading foot F = (0, R), back foot B = (R sin(W/R), R cos(W/R)); the chord
    // c = |FB| = 2R sin(W/2R) = 0.199970 m; B turns about F until |OB'| = R - t = 2.296 m:
    //   cos(angle OFB)  = c / 2R                          = 0.042620 -> 87.5573 deg
    //   cos(angle OFB') = (R^2 + c^2 - (R - t)^2) / (2Rc) = 0.289983 -> 73.1402 deg
    //   alpha = 14.4171 deg (a flat base would give asin(t/W) = 14.4775 deg).
    // The turned corners, solved separately by root-finding the rigid turn (scipy brentq on
    // |OB'| = R - t, then s' = R atan2(x', y'), h' = R - |p'|):
    //   front top (0, 0.1)   -> (-0.025968959215, 0.096713086693): the face leans forward
    //   back top  (0.2, 0.1) -> ( 0.168993572017, 0.146662587503)
    //   back foot (0.2, 0)   -> ( 0.195739908584, 0.050000000000): on the 50 mm bar
    const Real R = 2.346;
    CHECK(shim_tilt(0.2, 0.05, R, site) * 180 / mw::pi == Approx(14.417096300098).epsilon(1e-11));
    const Profile out = shim_profile(rectangle_profile(0.2, 0.1), 0.05, R, site);
    REQUIRE(out.s.size() == 3); // the leading foot is hidden under the tilted face
    const Real s_ref[] = {-0.025968959215, 0.168993572017, 0.195739908584};
    const Real h_ref[] = {0.096713086693, 0.146662587503, 0.050000000000};
    for (std::size_t i = 0; i < 3; ++i) {
        CHECK(out.s[i] == Approx(s_ref[i]).margin(1e-11));
        CHECK(out.h[i] == Approx(h_ref[i]).margin(1e-11));
    }
}

TEST_CASE("the shim is a rigid turn: the Lethabo lifter keeps its shape and stands on the bar",
          "[liner][operators][shim]") {
    const Profile p = read_profile_csv(mesh_dir + "lethabo/unworn.csv");
    const Real R = 4.267 / 2, bar = 0.03;
    const Profile out = shim_profile(p, bar, R, site);
    // the 43 nodes turned, then the back foot on the bar (its face is the trailing flank)
    REQUIRE(out.s.size() == p.s.size() + 1);
    CHECK(out.h.back() == Approx(bar).margin(1e-12));
    for (std::size_t i = 1; i < out.s.size(); ++i) CHECK(out.s[i] > out.s[i - 1]);
    const auto F = xy(0, 0, R);
    for (std::size_t i = 0; i < p.s.size(); ++i) {
        const auto a = xy(p.s[i], p.h[i], R), a2 = xy(out.s[i], out.h[i], R);
        CHECK(dist(F, a2) == Approx(dist(F, a)).margin(1e-12)); // about the leading foot
        for (std::size_t j = i + 1; j < p.s.size(); j += 7) {
            const auto b = xy(p.s[j], p.h[j], R), b2 = xy(out.s[j], out.h[j], R);
            CHECK(dist(a2, b2) == Approx(dist(a, b)).margin(1e-12));
        }
    }
    CHECK(dist(F, xy(out.s.back(), out.h.back(), R)) ==
          Approx(dist(F, xy(p.s.back(), 0, R))).margin(1e-12));
    // the back rises by about the bar, the front by nearly nothing
    CHECK(out.h[p.s.size() - 1] - p.h.back() == Approx(bar).epsilon(0.02));
    CHECK(std::abs(out.h[0] - p.h.front()) < 1e-3);
}

TEST_CASE("the shim of a sloped leading face keeps its foot; an overhang is filled or refused",
          "[liner][operators][shim]") {
    const Real R = 2.346;
    // 60 deg faces: the foot is node 0 and stays exactly where it was
    const Profile t60 = trapezoid_profile(0.3, 0.1, 60, 60);
    const Profile a = shim_profile(t60, 0.05, R, site);
    REQUIRE(a.s.size() == t60.s.size());
    CHECK(a.s.front() == 0.0);
    CHECK(a.h.front() == 0.0);
    CHECK(a.h.back() == Approx(0.05).margin(1e-12));
    // an 85 deg leading face tilted by about 10 deg leans past the radial: its foot is hidden,
    // the profile starts at the turned top of the face (a radial flank fills the overhang)
    const Profile t85 = trapezoid_profile(0.3, 0.1, 85, 60);
    const Profile b = shim_profile(t85, 0.05, R, site);
    REQUIRE(b.s.size() == t85.s.size() - 1);
    CHECK(b.s.front() < 0);
    CHECK(b.h.front() > 0.099);
    CHECK(b.h.front() < std::hypot(t85.s[1], 0.1));
    // a steep face in the middle of a profile cannot overhang: refused, naming the operator
    const Profile step{{0, 0.1, 0.101, 0.2}, {0.05, 0.05, 0.1, 0.1}, "step.csv"};
    const auto e =
        expect_input_error([&] { (void)shim_profile(step, 0.05, R, site); }, "lifters.operators.0");
    CHECK_THAT(std::string(e.what()), Catch::Contains("nodes 1 and 2"));
    // the bar cannot be higher than the lifter is wide
    expect_input_error([&] { (void)shim_profile(t60, 0.31, R, site); },
                       "lifters.operators.0.height");
    expect_input_error([&] { (void)shim_profile(t60, 0.0, R, site); },
                       "lifters.operators.0.height");
}

TEST_CASE("raise and reverse", "[liner][operators]") {
    const Profile p = trapezoid_profile(0.3, 0.1, 60, 30); // asymmetric
    const Profile up = raise_profile(p, 0.02);
    for (std::size_t i = 0; i < p.s.size(); ++i) {
        CHECK(up.s[i] == p.s[i]);
        CHECK(up.h[i] == p.h[i] + 0.02);
    }
    const Profile r = reverse_profile(p);
    REQUIRE(r.s.size() == p.s.size());
    CHECK(r.s.front() == p.s.front());
    CHECK(r.s.back() == Approx(p.s.back()).margin(1e-15));
    const std::size_t n = p.s.size();
    for (std::size_t i = 0; i < n; ++i) {
        CHECK(r.h[i] == p.h[n - 1 - i]);
        CHECK(r.s[i] == Approx(0.3 - p.s[n - 1 - i]).margin(1e-15));
    }
    // the 30 deg back face is now the leading face
    CHECK(r.s[1] - r.s[0] == Approx(0.1 / std::tan(30 * mw::pi / 180)));
    const Profile rr = reverse_profile(r);
    for (std::size_t i = 0; i < n; ++i) CHECK(rr.s[i] == Approx(p.s[i]).margin(1e-15));
}

TEST_CASE("height tables: column by column, exact when the columns agree", "[liner][operators]") {
    const Real R = 2.346;
    const Profile p = read_profile_csv(mesh_dir + "lethabo/unworn.csv");
    HeightTable t{p.s, {0.0, 0.025, 0.05}, {}, "t.csv"};
    for (Real h : p.h) t.h.insert(t.h.end(), {h, h, h});
    const Profile ps = shim_profile(p, 0.05, R, site);
    const HeightTable ts = shim_table(t, 0.05, R, site);
    REQUIRE(ts.s == ps.s);
    for (std::size_t i = 0; i < ps.s.size(); ++i)
        for (std::size_t j = 0; j < 3; ++j) CHECK(ts.h[i * 3 + j] == ps.h[i]);
    // columns that differ: each is its own shimmed profile, sampled at the common s rows
    HeightTable w = t;
    for (std::size_t i = 0; i < p.s.size(); ++i) w.h[i * 3 + 2] -= 0.01 * p.s[i] / p.s.back();
    const HeightTable ws = shim_table(w, 0.05, R, site);
    Profile col2{w.s, {}, "c"};
    for (std::size_t i = 0; i < p.s.size(); ++i) col2.h.push_back(w.h[i * 3 + 2]);
    const Profile c2 = shim_profile(col2, 0.05, R, site);
    for (std::size_t i = 1; i + 1 < ws.s.size(); ++i) {
        const auto it = std::upper_bound(c2.s.begin(), c2.s.end(), ws.s[i]);
        const std::size_t k = static_cast<std::size_t>(it - c2.s.begin());
        REQUIRE(k > 0);
        REQUIRE(k < c2.s.size());
        const Real lo = std::min(c2.h[k - 1], c2.h[k]), hi = std::max(c2.h[k - 1], c2.h[k]);
        CHECK(ws.h[i * 3 + 2] >= lo - 1e-15);
        CHECK(ws.h[i * 3 + 2] <= hi + 1e-15);
    }
    const HeightTable r = reverse_table(w);
    const HeightTable u = raise_table(w, 0.01);
    const std::size_t n = w.s.size();
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < 3; ++j) {
            CHECK(r.h[i * 3 + j] == w.h[(n - 1 - i) * 3 + j]);
            CHECK(u.h[i * 3 + j] == w.h[i * 3 + j] + 0.01);
        }
}

TEST_CASE("a lifter must fit between its neighbours and below the axis",
          "[liner][operators][fit]") {
    const LifterFit fit{2.346, 30, 0.05}; // pitch 2 pi R / 30 = 0.491 m
    check_lifter_fits(read_profile_csv(mesh_dir + "lethabo/unworn.csv"), fit, site);
    auto msg = [&](const Profile& p) {
        return std::string(
            expect_input_error([&] { check_lifter_fits(p, fit, site); }, "lifters.operators.0")
                .what());
    };
    CHECK_THAT(msg(rectangle_profile(0.5, 0.1)), Catch::Contains("pitch"));
    CHECK_THAT(msg(raise_profile(rectangle_profile(0.2, 0.1), -0.11)),
               Catch::Contains("below the shell"));
    CHECK_THAT(msg(rectangle_profile(0.2, 2.3)), Catch::Contains("R - d_max"));
    CHECK_THAT(msg(Profile{{0, 0.1, 0.1}, {0, 0.1, 0}, ""}), Catch::Contains("increase"));
    // interior nodes may lie below the shell (heights from a reference line, as Lethabo's)
    check_lifter_fits(Profile{{0, 0.1, 0.2}, {0.01, -0.01, 0.01}, ""}, fit, site);
}

TEST_CASE("the cross-section area above the shell", "[liner][operators][area]") {
    const Real R = 2.346;
    // a rectangle: the polar strip (R^2 - (R - h)^2) / 2 * (w / R) = w h (1 - h / 2R)
    CHECK(cross_section_area(rectangle_profile(0.2, 0.1), R) ==
          Approx(0.2 * 0.1 * (1 - 0.1 / (2 * R))).epsilon(1e-14));
    // a profile that dips below the shell counts only the parts above it: two triangles of
    // base 0.05 and height 0.01 on a flat shell, less the curvature term
    const Profile v{{0, 0.1}, {0.01, -0.01}, ""};
    const Profile v2{{0, 0.05, 0.1}, {0.01, 0.0, -0.01}, ""};
    CHECK(cross_section_area(v, R) == Approx(cross_section_area(v2, R)).epsilon(1e-14));
    CHECK(cross_section_area(v, R) == Approx(0.05 * 0.01 / 2).epsilon(2e-3));
    // the Lethabo profile against a polygon of the turned profile, finely cut (shoelace)
    const Profile p = read_profile_csv(mesh_dir + "lethabo/unworn.csv");
    const Real Rl = 4.267 / 2;
    std::vector<std::pair<Real, Real>> poly;
    const int cuts = 200;
    for (std::size_t i = 0; i + 1 < p.s.size(); ++i)
        for (int k = 0; k < cuts; ++k) {
            const Real t = Real(k) / cuts;
            poly.push_back(
                xy(p.s[i] + t * (p.s[i + 1] - p.s[i]), p.h[i] + t * (p.h[i + 1] - p.h[i]), Rl));
        }
    poly.push_back(xy(p.s.back(), p.h.back(), Rl));
    for (int k = 0; k <= 20 * cuts; ++k) // back along the shell
        poly.push_back(xy(p.s.back() * (1 - Real(k) / (20 * cuts)), 0, Rl));
    Real a2 = 0;
    for (std::size_t i = 0; i < poly.size(); ++i) {
        const auto& a = poly[i];
        const auto& b = poly[(i + 1) % poly.size()];
        a2 += a.first * b.second - b.first * a.second;
    }
    CHECK(cross_section_area(p, Rl) == Approx(std::abs(a2) / 2).epsilon(1e-6));
    // one lifter of an extruded grid: area x length
    GridOptions opt;
    opt.resample = Resample::keep;
    opt.axial_segments = 4;
    CHECK(lifter_volume(make_grid(p, 0.05, opt), Rl) ==
          Approx(cross_section_area(p, Rl) * 0.05).epsilon(1e-14));
}
