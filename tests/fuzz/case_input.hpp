#pragma once
/// \file
/// One fuzz input for the case loader, shared by the libFuzzer target (tests/fuzz/fuzz_case.cpp)
/// and the corpus regression test (tests/io/test_case_corpus.cpp). The input is a case file whose
/// leading lines "#set KEY=VALUE" are also applied as --set overrides. The loader may refuse an
/// input only with mw::InputError (caught here); a case it accepts must satisfy the invariants the
/// loader promises, else std::logic_error is thrown.
#include "millwear/io/case.hpp"

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace mw::fuzz {

namespace detail {
inline void require(bool ok, const char* what) {
    if (!ok) throw std::logic_error(std::string("accepted case breaks an invariant: ") + what);
}
inline bool finite3(const io::Real3& v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}
} // namespace detail

/// Checks what a loaded case guarantees to the rest of the program.
inline void check_invariants(const io::CaseSpec& c) {
    using detail::finite3;
    using detail::require;
    require(c.is_mill() == c.mill.has_value(), "kind == mill iff [mill]");
    require(c.is_mill() == c.run.has_value(), "[run] iff mill case");
    require(!c.materials.empty(), "at least one material");
    require(c.is_mill() ? (c.charge || !c.particles.empty()) : !c.particles.empty(), "some balls");
    require(!c.scene.dt || (*c.scene.dt > 0.0 && std::isfinite(*c.scene.dt)), "dt > 0");
    require(c.scene.dt_fraction > 0.0 && c.scene.dt_fraction <= 0.5, "dt_fraction in (0, 0.5]");
    if (!c.is_mill())
        require(c.scene.duration.has_value() != c.scene.steps.has_value(), "duration xor steps");
    if (c.scene.dt && c.contact.linear)
        require(*c.scene.dt <= 0.5 * io::critical_time_step(c) || io::critical_time_step(c) == 0.0,
                "dt <= half the critical step");
    require(c.contact.model != io::ContactModel::linear || c.contact.linear.has_value(),
            "linear model has parameters");
    std::vector<std::string> balls;
    for (const auto& p : c.particles) {
        require(p.radius > 0.0 && std::isfinite(p.radius), "radius > 0");
        require(finite3(p.position) && finite3(p.velocity) && finite3(p.angular_velocity),
                "finite particle state");
        require(c.material_index(p.material) >= 0, "particle material defined");
        balls.push_back(p.material);
    }
    for (const auto& w : c.walls) {
        require(c.material_index(w.material) >= 0, "wall material defined");
        if (w.type == io::WallType::plane) {
            const double n = std::sqrt(w.normal[0] * w.normal[0] + w.normal[1] * w.normal[1] +
                                       w.normal[2] * w.normal[2]);
            require(std::abs(n - 1.0) < 1e-12, "unit plane normal");
        }
    }
    for (const auto& s : c.interactions) {
        require(s.restitution > 0.0 && s.restitution <= 1.0, "restitution in (0, 1]");
        require(s.friction >= 0.0 && std::isfinite(s.friction), "friction >= 0");
    }
    for (const auto& a : balls)
        for (const auto& b : balls) require(c.interaction(a, b) != nullptr, "ball pairs");
    if (c.charge) {
        double sum = 0.0;
        for (const auto& s : c.charge->sizes) {
            require(s.diameter > 0.0 && s.diameter <= c.mill->length, "ball fits the length");
            sum += s.fraction;
        }
        require(!c.charge->sizes.empty() && std::abs(sum - 1.0) <= 0.01 + 1e-12,
                "fractions sum to 1 within 0.01");
        require(c.charge->filling.has_value() != c.charge->count.has_value(), "filling xor count");
        require(c.interaction(c.charge->material, c.mill->material) != nullptr, "ball-shell pair");
        const auto& m = c.materials[static_cast<std::size_t>(c.material_index(c.charge->material))];
        require(m.density && *m.density > 0.0, "charge density");
    }
    if (c.mill) {
        require(c.mill->diameter > 0.0 && c.mill->length > 0.0, "mill size");
        require(c.mill->speed.fraction_critical.has_value() != c.mill->speed.rpm.has_value(),
                "one speed");
        require(c.run->record_revolutions > 0.0 && c.run->settle_revolutions >= 0.0, "revolutions");
    }
    if (c.lifters)
        require(int(c.lifters->profile.has_value()) + int(c.lifters->shape.has_value()) +
                        int(c.lifters->height_grid.has_value()) ==
                    1,
                "one lifter source");
    if (c.wear) require(c.lifters.has_value() && c.wear->steps >= 1, "wear needs lifters");
}

/// Runs one input; returns true when the case was accepted.
inline bool run_case_input(std::string_view text, const std::filesystem::path& base_dir) {
    std::vector<io::Override> overrides;
    try {
        std::size_t pos = 0;
        while (text.substr(pos, 5) == "#set ") {
            const std::size_t end = text.find('\n', pos);
            const std::string_view line = text.substr(
                pos + 5, end == std::string_view::npos ? std::string_view::npos : end - pos - 5);
            overrides.push_back(io::parse_override(line));
            if (end == std::string_view::npos) break;
            pos = end + 1;
        }
        const io::CaseSpec c = io::parse_case_string(text, "fuzz.toml", overrides, base_dir);
        check_invariants(c);
        return true;
    } catch (const InputError&) {
        return false; // the only allowed way to refuse an input
    }
}

} // namespace mw::fuzz
