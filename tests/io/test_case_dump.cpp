// The resolved case as TOML (io::resolved_case_toml): a valid case that reads back to the same
// case, with every key of the case file and, over the repository's cases, every key the loader
// knows (new keys must be added to the dump, or listed here as alternatives of dumped ones).
#include "millwear/io/case_dump.hpp"

#include <catch2/catch.hpp>
#include <toml++/toml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

/// Dotted key patterns of a TOML table: array indices as "*", any key under wear.objective.tao
/// as "*" (the patterns of io::known_keys()).
void flatten(const toml::table& t, const std::string& prefix, std::set<std::string>& out) {
    for (const auto& [k, v] : t) {
        const std::string key =
            prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
        if (prefix == "wear.objective.tao") {
            out.insert(prefix + ".*");
        } else if (const auto* sub = v.as_table()) {
            flatten(*sub, key, out);
        } else if (const auto* a = v.as_array(); a && a->is_array_of_tables()) {
            for (const auto& e : *a) flatten(*e.as_table(), key + ".*", out);
        } else {
            out.insert(key);
        }
    }
}

std::set<std::string> keys_of(const std::string& toml_text) {
    std::set<std::string> out;
    flatten(toml::parse(toml_text), "", out);
    return out;
}

/// A case file, not another TOML beside the cases (a surrogate model, a wear law): it has a
/// scene, particles, walls or a mill.
bool is_case(const fs::path& p) {
    try {
        const toml::table t = toml::parse_file(p.string());
        return t.contains("scene") || t.contains("particles") || t.contains("walls") ||
               t.contains("mill");
    } catch (const toml::parse_error&) {
        return true; // the loader's own error then names it
    }
}

std::vector<fs::path> case_files() {
    std::vector<fs::path> out;
    for (const auto* dir : {MW_CASES_DIR, MW_IO_DATA_DIR, MW_SIM_DATA_DIR})
        for (const auto& e : fs::recursive_directory_iterator(dir))
            if (e.path().extension() == ".toml" && e.path().filename() != "dt_too_large.toml" &&
                is_case(e.path()))
                out.push_back(e.path());
    std::sort(out.begin(), out.end());
    return out;
}

std::string read(const fs::path& p) {
    std::ifstream in(p);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

} // namespace

TEST_CASE("the resolved case reads back to the same case and holds every key of the file",
          "[io][dump]") {
    const auto files = case_files();
    REQUIRE(files.size() >= 8);
    for (const auto& f : files) {
        INFO(f.string());
        const mw::io::CaseSpec c = mw::io::load_case(f);
        const std::string d = mw::io::resolved_case_toml(c);
        const mw::io::CaseSpec c2 = mw::io::parse_case_string(d, f, {}, f.parent_path());
        CHECK(mw::io::resolved_case_toml(c2) == d);
        const auto dumped = keys_of(d);
        for (const auto& k : keys_of(read(f))) {
            INFO(k);
            // a law file is dumped inline, as the law it holds
            CHECK((dumped.count(k) == 1 || (k == "wear.law" && dumped.count("wear.law.W") == 1)));
        }
    }
}

TEST_CASE("the resolved cases hold every key the loader knows", "[io][dump]") {
    std::set<std::string> dumped;
    for (const auto& f : case_files()) {
        const auto k = keys_of(mw::io::resolved_case_toml(mw::io::load_case(f)));
        dumped.insert(k.begin(), k.end());
    }
    // keys that exclude a dumped one: the case gives one of them and the dump writes that one
    const std::set<std::string> alternatives{
        "scene.dt", "scene.duration", "scene.steps", "mill.speed.rpm", "charge.count",
        "lifters.height_grid",
        // a result file's step: tests/sim/test_lifters_from
        "lifters.from", "lifters.pivot", "lifters.kinds.*.from", "lifters.kinds.*.height_grid",
        "wear.rate", "wear.rate_real", "wear.real_time", "wear.target_volume_fraction",
        "wear.law", // dumped inline as [wear.law]
        "wear.hours_per_step", "wear.life.max_height", "wear.life.min_thickness",
        "wear.life.power_drop", "wear.life.shoulder_drop", "wear.life.volume_fraction",
        "wear.objective.coplanarity_weight", "wear.objective.tao_options", "wear.objective.tao.*",
        "walls.*.file", "walls.*.scale", "walls.*.offset", "materials.*.youngs_modulus",
        "lifters.shape.front_angle_deg", "lifters.shape.back_angle_deg"};
    for (const auto k : mw::io::known_keys()) {
        const std::string key(k);
        INFO(key);
        CHECK((dumped.count(key) == 1 || alternatives.count(key) == 1));
    }
    for (const auto& d : dumped) {
        INFO(d);
        const auto known = mw::io::known_keys();
        CHECK(std::find(known.begin(), known.end(), d) != known.end());
    }
}

TEST_CASE("the resolved case writes overrides and exclusive keys as the case chose them",
          "[io][dump]") {
    const fs::path f = fs::path(MW_CASES_DIR) / "moys2001" / "mill60.toml";
    const std::vector<mw::io::Override> o{{"run.record_revolutions", "0.25"},
                                          {"scene.dt", "1e-6"},
                                          {"output.force_threshold", "0.1"}};
    // scene.dt excludes the file's scene.dt_fraction: drop that with an override of the table
    const std::string text = read(f);
    std::string edited = text;
    const auto at = edited.find("dt_fraction = 0.1");
    REQUIRE(at != std::string::npos);
    edited.erase(at, edited.find('\n', at) - at);
    const auto c = mw::io::parse_case_string(edited, f, o, f.parent_path());
    const std::string d = mw::io::resolved_case_toml(c);
    CHECK(d.find("record_revolutions = 0.25\n") != std::string::npos);
    CHECK(d.find("dt = 1e-06\n") != std::string::npos);
    CHECK(d.find("dt_fraction") == std::string::npos);
    CHECK(d.find("force_threshold = 0.1\n") != std::string::npos);
    CHECK(d.find("settle_revolutions = 2.0\n") != std::string::npos); // "2" in the file: a float
    // defaults the file leaves out
    CHECK(d.find("skin = 0.8\n") != std::string::npos);
    CHECK(d.find("[output.pdp]\nenabled = true\nnx = 100\n") != std::string::npos);
}
