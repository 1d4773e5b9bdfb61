// Parameter tables: precomputed constants, the variant of built laws, and their preconditions
// (user input is validated by the case loader: tests/io/test_case_errors.cpp).
#include <catch2/catch.hpp>

#include "dem_support.hpp"
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

using namespace mw;
using contact::HertzMindlinLaw;
using contact::LawConfig;
using contact::LinearLaw;

namespace {

LawConfig two_materials(ContactModel model) {
    LawConfig c;
    c.model = model;
    c.k_n = 4.0e5;
    c.k_t = 3.0e5;
    c.materials = {{"steel", 7800.0, 2.0e11, 0.3}, {"rubber", 1100.0, 1.0e7, 0.45}};
    c.pairs = {{0.2, 0.5}, {0.6, 0.8}, {0.6, 0.8}, {0.9, 0.3}};
    return c;
}

/// The call throws std::invalid_argument (a LawConfig of bad values is the caller's mistake)
/// naming make_law and the LawConfig field `field`.
void check_throws_field(const std::function<void()>& f, const std::string& field) {
    try {
        f();
        FAIL("no std::invalid_argument for " << field);
    } catch (const std::invalid_argument& e) {
        const std::string what = e.what();
        INFO(what);
        CHECK(what.find("contact::make_law: LawConfig ") == 0);
        CHECK(what.find(field) != std::string::npos);
    }
}

} // namespace

TEST_CASE("linear table: per-pair constants", "[contact][table]") {
    auto any = contact::make_law(two_materials(ContactModel::linear));
    REQUIRE(
        std::holds_alternative<std::pair<LinearLaw, contact::PairTable<LinearLaw::Params>>>(any));
    const auto& [law, t] = std::get<0>(any);
    CHECK(law.tensile == TensileMode::clamp);
    REQUIRE(t.n == 2);
    const auto& p01 = t(0, 1);
    const auto& p10 = t(1, 0);
    CHECK(p01.mu == 0.6);
    CHECK(p10.mu == 0.6);
    CHECK(t(1, 1).mu == 0.9);
    // C_n = -2 ln e sqrt(m k) / sqrt(ln^2 e + pi^2) for e = 0.8, m = 1 kg: hand value
    // -2 ln 0.8 sqrt(4e5) / sqrt(ln^2 0.8 + pi^2) = 89.62 N s/m
    const Real l = std::log(0.8);
    CHECK(p01.damp_n == Approx(-2 * l * std::sqrt(4.0e5) / std::sqrt(l * l + pi * pi)));
    CHECK(p01.damp_n == Approx(89.62).epsilon(1e-4));
    CHECK(p01.damp_t == Approx(0.75 * p01.damp_n));
    CHECK(p01.k_n == 4.0e5);
    CHECK(p01.k_t == 3.0e5);
    CHECK(contact::damping_ratio(1.0) == 0);
}

TEST_CASE("Hertz table: effective moduli", "[contact][table]") {
    auto cfg = two_materials(ContactModel::hertz);
    cfg.tensile = TensileMode::allow;
    auto any = contact::make_law(cfg);
    REQUIRE(std::holds_alternative<
            std::pair<HertzMindlinLaw, contact::PairTable<HertzMindlinLaw::Params>>>(any));
    const auto& [law, t] = std::get<1>(any);
    CHECK(law.tensile == TensileMode::allow);
    // steel-steel: E* = E / (2 (1 - nu^2)), G* = E / (4 (2 - nu)(1 + nu))
    CHECK(t(0, 0).e_star == Approx(2.0e11 / (2 * 0.91)));
    CHECK(t(0, 0).g_star == Approx(2.0e11 / (4 * 1.7 * 1.3)));
    // steel-rubber: dominated by the rubber
    CHECK(t(0, 1).e_star == Approx(1 / (0.91 / 2.0e11 + (1 - 0.45 * 0.45) / 1.0e7)));
    CHECK(t(0, 1).e_star == t(1, 0).e_star);
    CHECK(t(0, 1).t_ratio == Approx(std::sqrt(4 * t(0, 1).g_star / t(0, 1).e_star)));
    const Real beta = std::log(0.3) / std::sqrt(std::log(0.3) * std::log(0.3) + pi * pi);
    CHECK(t(1, 1).damp == Approx(-2 * std::sqrt(5.0 / 6.0) * beta));
    // Hertz elastic energy 8/15 E* sqrt(R*) delta^{5/2} is the integral of 4/3 E* sqrt(R*)
    // delta^{3/2}
    const contact::ContactFrame c{Vec3(0, 0, 1), 2e-5, 0.01, 0.1, Vec3::Zero()};
    const Real u = law.normal_energy(t(0, 0), c);
    CHECK(u == Approx(8.0 / 15 * t(0, 0).e_star * std::sqrt(0.01) * std::pow(2e-5, 2.5)));
    CHECK(law.stored_energy(t(0, 0), c, ContactState{}) == Approx(u));
}

TEST_CASE("a LawConfig out of range breaks make_law's preconditions, naming the field",
          "[contact][table]") {
    using F = std::function<void(LawConfig&)>;
    auto expect = [](ContactModel model, const F& mutate, const std::string& field) {
        LawConfig c = two_materials(model);
        mutate(c);
        check_throws_field([&] { contact::make_law(c); }, field);
    };
    for (Real e : {0.0, -0.5, 1.01}) {
        expect(
            ContactModel::linear, [e](LawConfig& c) { c.pairs[3].restitution = e; },
            "pairs[3] (rubber-rubber).restitution must be in (0, 1]");
        expect(
            ContactModel::hertz, [e](LawConfig& c) { c.pairs[0].restitution = e; },
            "pairs[0] (steel-steel).restitution must be in (0, 1]");
    }
    expect(
        ContactModel::linear, [](LawConfig& c) { c.pairs[0].friction = -0.1; },
        "pairs[0] (steel-steel).friction must be >= 0");
    expect(
        ContactModel::linear, [](LawConfig& c) { c.pairs[0].friction = NAN; }, "friction");
    for (Real k : {0.0, -1.0, std::numeric_limits<Real>::infinity()}) {
        expect(
            ContactModel::linear, [k](LawConfig& c) { c.k_n = k; }, "k_n must be > 0 N/m");
        expect(
            ContactModel::linear, [k](LawConfig& c) { c.k_t = k; }, "k_t must be > 0 N/m");
    }
    expect(
        ContactModel::linear, [](LawConfig& c) { c.tangential_damping_ratio = -0.1; },
        "tangential_damping_ratio must be >= 0");
    for (Real E : {0.0, -2.0e11})
        expect(
            ContactModel::hertz, [E](LawConfig& c) { c.materials[1].youngs_modulus = E; },
            "materials[1] (rubber).youngs_modulus must be > 0 Pa");
    for (Real nu : {-1.0, -1.5, 0.5, 0.7})
        expect(
            ContactModel::hertz, [nu](LawConfig& c) { c.materials[0].poisson_ratio = nu; },
            "materials[0] (steel).poisson_ratio must be in (-1, 0.5)");
    expect(
        ContactModel::linear, [](LawConfig& c) { c.materials[0].density = 0; },
        "materials[0] (steel).density must be > 0");
    expect(
        ContactModel::linear, [](LawConfig& c) { c.pairs.pop_back(); },
        "pairs must hold n x n = 4 entries");
    expect(
        ContactModel::linear, [](LawConfig& c) { c.pairs[1].friction = 0.5; },
        "pairs[1] (steel-rubber).friction and restitution must equal those of pairs[2] "
        "(rubber-steel)");
    expect(
        ContactModel::linear, [](LawConfig& c) { c.materials.clear(); },
        "materials must not be empty");
    expect(
        ContactModel::linear,
        [](LawConfig& c) {
            c.materials.resize(65537, c.materials[0]);
            c.pairs.clear();
        },
        "materials must hold at most 65536 entries");
    // limits that are allowed
    LawConfig ok = two_materials(ContactModel::hertz);
    ok.pairs[0] = {0.0, 1.0};
    ok.materials[0].poisson_ratio = -0.99;
    CHECK_NOTHROW(contact::make_law(ok));
    // the linear model does not need elastic constants
    LawConfig lin = two_materials(ContactModel::linear);
    lin.materials[0].youngs_modulus = 0;
    CHECK_NOTHROW(contact::make_law(lin));
}

TEST_CASE("evaluate: forces, signs, symmetry and history", "[contact][table]") {
    auto cfg = test::one_material(ContactModel::linear, TensileMode::clamp, 0.5, 0.4);
    auto any = contact::make_law(cfg);
    const auto& [law, t] = std::get<0>(any);
    const auto& p = t(0, 0);
    contact::ContactFrame c{.normal = Vec3(1, 0, 0),
                            .overlap = 1e-4,
                            .r_eff = 0.005,
                            .m_eff = 0.5,
                            .v_rel = Vec3(-0.2, 0.1, 0)};
    ContactState s;
    const auto r = law.evaluate(p, c, s, 1e-6);
    // normal: k delta - C_n v_n, pushes i away from j (along -n)
    const Real c_n = p.damp_n * std::sqrt(0.5);
    CHECK(r.f_n == Approx(4.0e5 * 1e-4 + c_n * 0.2));
    CHECK(r.force.x() == Approx(-r.f_n));
    // booked with the end-of-step velocity v_n + F_n dt / (2 m*)
    const Real kick = 1e-6 / (2 * 0.5);
    CHECK(r.d_impact == Approx(c_n * -0.2 * (-0.2 + kick * r.f_n) * 1e-6));
    // tangential: j moves +y relative to i, so friction drags i along +y; sticking here
    CHECK_FALSE(r.sliding);
    CHECK(r.f_t.y() == Approx(3.0e5 * 1e-7 + 0.75 * c_n * 0.1));
    CHECK(s.spring[1] == Approx(1e-7));
    // energies: U_n = k delta^2/2, stored = U_n + k_t |xi|^2/2
    CHECK(law.normal_energy(p, c) == Approx(0.5 * 4.0e5 * 1e-8));
    CHECK(law.stored_energy(p, c, s) == Approx(0.5 * 4.0e5 * 1e-8 + 0.5 * 3.0e5 * 1e-14));
    CHECK(s.impact == r.d_impact);
    // history is rotated onto a turned tangent plane with its length kept
    c.normal = Vec3(std::cos(0.3), std::sin(0.3), 0);
    s.spring[0] = 0;
    s.spring[1] = 2e-6;
    s.spring[2] = 1e-6;
    c.v_rel = c.normal * -0.1;
    const Real len = std::sqrt(5.0) * 1e-6;
    const auto r2 = law.evaluate(p, c, s, 1e-6);
    const Vec3 xi(s.spring[0], s.spring[1], s.spring[2]);
    CHECK(xi.norm() == Approx(len).epsilon(1e-12));
    CHECK(std::abs(xi.dot(c.normal)) < 1e-18);
    CHECK(r2.force.dot(c.normal) == Approx(-r2.f_n));
    // gross sliding: |F_t| = mu F_n and the history is reset consistently
    ContactState s3;
    c.v_rel = Vec3(-0.1, 0, 3.0);
    c.normal = Vec3(1, 0, 0);
    const auto r3 = law.evaluate(p, c, s3, 1e-6);
    CHECK(r3.sliding);
    CHECK(r3.f_t.norm() == Approx(0.4 * r3.f_n));
    CHECK(r3.f_t.z() > 0);
    const Real c_t = 0.75 * c_n;
    CHECK(s3.spring[2] == Approx(-(-r3.f_t.z() + c_t * 3.0) / 3.0e5));
    // friction work with the end-of-step contact velocity v_t + 7/2 F_t,j dt / (2 m*)
    CHECK(r3.d_abrasion ==
          Approx(std::abs((-r3.f_t).dot(Vec3(0, 0, 3.0) - 3.5 * kick * r3.f_t)) * 1e-6));
    CHECK(r3.d_quadrature == Approx(0).margin(1e-15));
    // clamp: a separating pair with a strong dashpot feels no pull
    ContactState s4;
    c.v_rel = Vec3(5.0, 0, 0);
    const auto r4 = law.evaluate(p, c, s4, 1e-6);
    CHECK(r4.f_n == 0);
    CHECK(r4.force.norm() == 0);
    CHECK(r4.d_impact == Approx(4.0e5 * 1e-4 * 5.0 * 1e-6)); // F_el v_n dt
    auto cfg_allow = cfg;
    cfg_allow.tensile = TensileMode::allow;
    auto any_allow = contact::make_law(cfg_allow);
    ContactState s5;
    const auto r5 = std::get<0>(any_allow).first.evaluate(p, c, s5, 1e-6);
    CHECK(r5.f_n == Approx(4.0e5 * 1e-4 - c_n * 5.0));
    CHECK(r5.f_n < 0);
    CHECK(r5.d_impact == Approx(c_n * 5.0 * (5.0 + kick * r5.f_n) * 1e-6));
}
