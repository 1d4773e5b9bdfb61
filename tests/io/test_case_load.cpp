// Good cases load with the expected values and defaults; --set overrides; doc examples load.
#include "millwear/io/case.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace mw::io;
using Catch::Matchers::Contains;

namespace {

const fs::path data = MW_IO_DATA_DIR;

std::string slurp(const fs::path& p) {
    std::ifstream in(p);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

CaseSpec load_with(const fs::path& file, std::vector<std::string> sets) {
    std::vector<Override> o;
    for (const auto& s : sets) o.push_back(parse_override(s));
    return load_case(file, o);
}

} // namespace

TEST_CASE("generic scene loads with its values and defaults", "[io]") {
    const CaseSpec c = load_case(data / "two_balls.toml");
    CHECK(c.kind == CaseKind::scene);
    CHECK_FALSE(c.is_mill());
    CHECK(c.title == "two balls");
    CHECK(c.scene.gravity[1] == Approx(-9.81));
    REQUIRE(c.scene.dt);
    CHECK(*c.scene.dt == 1.0e-6);
    CHECK(*c.scene.duration == 1.0e-3);
    CHECK_FALSE(c.scene.steps);
    CHECK(c.contact.model == ContactModel::linear);
    CHECK(c.contact.tensile == TensileMode::clamp);
    CHECK(c.contact.smooth_fold_deg == 30.0); // default
    REQUIRE(c.contact.linear);
    CHECK(c.contact.linear->k_n == 4.0e5);
    CHECK(c.contact.linear->k_t == 3.0e5);
    CHECK(c.contact.linear->tangential_damping_ratio == 0.75);
    REQUIRE(c.materials.size() == 1);
    CHECK(*c.materials[0].density == 7800.0);
    CHECK(c.materials[0].poisson_ratio == 0.3);
    REQUIRE(c.interaction("steel", "steel"));
    CHECK(c.interaction("steel", "steel")->restitution == 0.5);
    CHECK(c.interaction("steel", "rubber") == nullptr);
    REQUIRE(c.particles.size() == 2);
    CHECK(c.particles[0].velocity == Real3{0.0, 0.0, 0.0}); // default
    CHECK(c.particles[1].velocity == Real3{0.0, -1.0, 0.0});
    CHECK(c.particles[1].radius == 0.01);
    REQUIRE(c.walls.size() == 2);
    CHECK(c.walls[0].type == WallType::plane);
    CHECK(c.walls[0].normal == Real3{0.0, 1.0, 0.0}); // normalised from [0, 2, 0]
    CHECK(c.walls[1].type == WallType::mesh);
    CHECK(c.walls[1].file == data / "plate.stl");
    CHECK(c.walls[1].scale == 0.1);
    CHECK(c.output.file == data / "two_balls.h5");
    CHECK(c.output.trajectory_every == 10);
    // defaults
    CHECK(c.output.checkpoint_every == 0);
    CHECK(c.output.timeseries_every == 100);
    CHECK(c.output.spectra);
    CHECK(c.output.spectra_bins == 60);
    CHECK(c.output.pdp_nx == 100);
    CHECK(c.output.force_threshold == 0.05);
    CHECK_FALSE(c.mill);
    CHECK_FALSE(c.charge);
    CHECK_FALSE(c.run);
    // 2 sqrt(m/k_n) with m = 7800 * 4/3 pi 0.01^3
    const double m = 7800.0 * 4.0 / 3.0 * mw::pi * 1e-6;
    CHECK(critical_time_step(c) == Approx(2.0 * std::sqrt(m / 4.0e5)).epsilon(1e-12));
}

TEST_CASE("non-ASCII text in comments and strings is accepted", "[io]") {
    std::string text = slurp(data / "two_balls.toml");
    text.replace(text.find("title = \"two balls\""), 19,
                 "title = \"M\u00fchle \u00a7 3\" # density in kg/m\u00b3, angle in \u00b0");
    const CaseSpec c = parse_case_string(text, "case.toml", {}, data);
    CHECK(c.title == "M\u00fchle \u00a7 3");
    const CaseSpec d = parse_case_string(
        text, "case.toml", std::vector<Override>{parse_override("title=\u00a7")}, data);
    CHECK(d.title == "\u00a7"); // not valid TOML: taken as a bare string
    // characters toml++ 3.3 mishandles (see shield() in src/io/case.cpp) survive unchanged
    const std::string odd = "\u00e9\u00a7\u2e80\ufb13\u00a0x";
    const CaseSpec e =
        parse_case_string(text, "case.toml",
                          std::vector<Override>{parse_override("title=\"" + odd + "\""),
                                                parse_override("output.file=" + odd)},
                          data);
    CHECK(e.title == odd);
    CHECK(e.output.file.filename() == odd);
    // fuzz finding: a malformed inline table whose scan runs past a quote onto U+00A7
    CHECK_NOTHROW(parse_case_string(
        text, "case.toml",
        std::vector<Override>{parse_override("title={ rpm =200(a.md\"\u00a71; b")}, data));
    try {
        parse_case_string("a = 200(x\"\u00a7\"\n", "case.toml");
        FAIL("no InputError");
    } catch (const mw::InputError& err) {
        CHECK(err.key() == "(TOML syntax)");
        CHECK(err.line() == 1);
    }
}

TEST_CASE("mill case loads with its values and defaults", "[io]") {
    const CaseSpec c = load_case(data / "moys_60.toml");
    CHECK(c.kind == CaseKind::mill);
    REQUIRE(c.mill);
    CHECK(c.mill->diameter == 0.55);
    CHECK(c.mill->length == 0.023);
    CHECK(c.mill->material == "liner");
    CHECK(c.mill->end_wall_material == "liner"); // default = mill.material
    CHECK(*c.mill->speed.fraction_critical == 0.6);
    CHECK_FALSE(c.mill->speed.rpm);
    CHECK(c.mill->speed.critical_diameter == CriticalDiameter::shell_minus_ball);
    CHECK(c.scene.dt_fraction == 0.1);
    CHECK_FALSE(c.scene.dt);
    CHECK(c.contact.linear->tangential_damping_ratio == 0.75); // default
    CHECK_FALSE(c.materials[1].density);
    REQUIRE(c.lifters);
    CHECK(c.lifters->count == 12);
    REQUIRE(c.lifters->profile);
    CHECK(*c.lifters->profile == data / "square22.csv");
    CHECK(*c.lifters->segments == 19);
    CHECK(c.lifters->cell_spacing == CellSpacing::graded); // default
    CHECK(c.lifters->axial_segments == 1);
    CHECK(c.lifters->discretisation == Discretisation::vertical);
    CHECK(c.lifters->material == "liner");
    CHECK(c.lifters->angle_offset_deg == 0.0);
    REQUIRE(c.charge);
    CHECK(*c.charge->filling == 0.20);
    CHECK(c.charge->porosity == 0.4);
    CHECK(c.charge->seed == 1);
    CHECK(c.charge->fraction_by == FractionBasis::mass); // default: a plant's make-up
    REQUIRE(c.charge->sizes.size() == 1);
    CHECK(c.charge->sizes[0].diameter == 0.0067);
    REQUIRE(c.run);
    CHECK(c.run->settle_revolutions == 2.0);
    CHECK(c.run->record_revolutions == 1.0);
    REQUIRE(c.wear);
    CHECK(c.wear->steps == 8);
    CHECK(c.wear->scaling == WearScaling::target_area_fraction);
    CHECK(c.wear->target_fraction == 0.385);
    CHECK(c.wear->y_min == 0.0);
    CHECK(c.wear->objective.lambda == 10.0);
    CHECK(c.wear->objective.alpha == 0.0);
    CHECK(c.wear->objective.coplanarity == Coplanarity::penalty);
    CHECK(c.wear->objective.coplanarity_weight == 1.0e4);
    CHECK(c.wear->objective.negative_wear == NegativeWear::bound);
    CHECK(c.wear->fixed_nodes == FixedNodes::isolated); // defaults
    CHECK(c.wear->require_convergence);
    CHECK(c.wear->objective.conserve_volume);
    CHECK(c.wear->objective.tao.at("tao_type") == "bqnls");
    CHECK(c.wear->objective.tao.at("tao_max_it") == "200");
    CHECK(c.output.timeseries_every == 50);
    CHECK(c.output.spectra_bins == 40);
    CHECK(c.output.trace_ids == std::vector<mw::GlobalId>{0, 7});
    CHECK(c.output.file == data / "out.h5"); // default name, next to the case
    const double m = 7800.0 * 4.0 / 3.0 * mw::pi * std::pow(0.00335, 3);
    CHECK(critical_time_step(c) == Approx(2.0 * std::sqrt(m / 4.0e5)).epsilon(1e-12));
}

TEST_CASE("wear.fixed_nodes, wear.require_convergence, conserve_volume are read", "[io]") {
    const CaseSpec c =
        load_case(data / "moys_60.toml",
                  std::vector<Override>{parse_override("wear.fixed_nodes=thesis"),
                                        parse_override("wear.require_convergence=false"),
                                        parse_override("wear.objective.conserve_volume=false")});
    REQUIRE(c.wear);
    CHECK(c.wear->fixed_nodes == FixedNodes::thesis);
    CHECK_FALSE(c.wear->require_convergence);
    CHECK_FALSE(c.wear->objective.conserve_volume);
}

TEST_CASE("--set parses KEY=VALUE", "[io][override]") {
    const Override o = parse_override("charge.sizes.0.diameter=0.0222");
    CHECK(o.key == "charge.sizes.0.diameter");
    CHECK(o.value == "0.0222");
    CHECK(parse_override("title=a=b").value == "a=b");
    CHECK(parse_override(" run.record_revolutions =2").key == "run.record_revolutions");
    for (const char* bad : {"nokey", "=3", "a..b=1", "a.b=", ".a=1", "a b=1"}) {
        INFO(bad);
        CHECK_THROWS_AS(parse_override(bad), mw::InputError);
        try {
            parse_override(bad);
        } catch (const mw::InputError& e) {
            CHECK(e.file() == "--set");
        }
    }
}

TEST_CASE("--set overrides scalars, nested keys, array elements, strings, optional keys",
          "[io][override]") {
    const fs::path f = data / "moys_60.toml";
    SECTION("scalar") {
        const auto c = load_with(f, {"mill.speed.fraction_critical=0.5"});
        CHECK(*c.mill->speed.fraction_critical == 0.5);
    }
    SECTION("integer and fractional revolutions") {
        const auto c = load_with(f, {"run.record_revolutions=2", "run.settle_revolutions=0.5"});
        CHECK(c.run->record_revolutions == 2.0);
        CHECK(c.run->settle_revolutions == 0.5);
    }
    SECTION("array element") {
        const auto c = load_with(f, {"charge.sizes.0.diameter=0.0222"});
        CHECK(c.charge->sizes[0].diameter == 0.0222);
    }
    SECTION("appending an array-of-tables element") {
        const auto c = load_with(f, {"charge.sizes.0.fraction=0.25", "charge.sizes.1.diameter=0.01",
                                     "charge.sizes.1.fraction=0.75"});
        REQUIRE(c.charge->sizes.size() == 2);
        CHECK(c.charge->sizes[1].diameter == 0.01);
        CHECK(c.charge->sizes[1].fraction == 0.75);
    }
    SECTION("size fractions by number, rounded percentages, uniform wear cells") {
        const auto c =
            load_with(f, {"charge.fraction_by=number", "charge.sizes.0.fraction=0.33",
                          "charge.sizes.1.diameter=0.01", "charge.sizes.1.fraction=0.33",
                          "charge.sizes.2.diameter=0.005", "charge.sizes.2.fraction=0.33",
                          "lifters.cell_spacing=uniform"});
        CHECK(c.charge->fraction_by == FractionBasis::number);
        CHECK(c.charge->sizes.size() == 3); // 0.99: within 0.01
        CHECK(c.lifters->cell_spacing == CellSpacing::uniform);
        const auto h = load_with(f, {"charge.sizes.0.fraction=0.5", "charge.sizes.1.diameter=0.01",
                                     "charge.sizes.1.fraction=0.5"});
        CHECK(h.charge->fraction_by == FractionBasis::mass);
    }
    SECTION("string without and with quotes") {
        const auto c = load_with(f, {"mill.speed.critical_diameter=shell", "title=\"sweep 1\"",
                                     "lifters.discretisation='vertical'"});
        CHECK(c.mill->speed.critical_diameter == CriticalDiameter::shell);
        CHECK(c.title == "sweep 1");
    }
    SECTION("array value and bool") {
        const auto c = load_with(f, {"scene.gravity=[0, 0, -9.81]", "output.xdmf=false"});
        CHECK(c.scene.gravity == Real3{0.0, 0.0, -9.81});
        CHECK_FALSE(c.output.xdmf);
    }
    SECTION("creating known optional keys and tables") {
        const auto c = load_with(
            f, {"lifters.angle_offset_deg=15", "output.pdp.nx=40", "mill.end_wall_material=steel"});
        CHECK(c.lifters->angle_offset_deg == 15.0);
        CHECK(c.output.pdp_nx == 40);
        CHECK(c.mill->end_wall_material == "steel");
    }
    SECTION("replacing a whole table by an inline table") {
        const auto c = load_with(f, {"mill.speed={ rpm = 34.4 }"});
        CHECK(*c.mill->speed.rpm == 34.4);
        CHECK_FALSE(c.mill->speed.fraction_critical);
    }
}

TEST_CASE("--set errors name the key and say (from --set)", "[io][override]") {
    const fs::path f = data / "moys_60.toml";
    struct Bad {
        const char* set;
        const char* file;
        const char* key;
        const char* why;
    };
    const Bad bad[] = {
        {"charge.filing=0.3", "moys_60.toml", "charge.filing", "did you mean \"charge.filling\""},
        {"charge.filling=0.8", "moys_60.toml", "charge.filling", "(0, 0.6]"},
        {"charge.filling=high", "moys_60.toml", "charge.filling", "must be a number"},
        {"charge.sizes.5.diameter=0.01", "--set", "charge.sizes.5.diameter", "out of range"},
        {"charge.filling.x=1", "--set", "charge.filling.x", "not a table"},
        {"charge.sizes.x=1", "--set", "charge.sizes.x", "element index"},
        {"lifters.profile=nothere.csv", "moys_60.toml", "lifters.profile", "does not exist"},
        {"charge.sizes.1.diameter=0.01", "moys_60.toml", "charge.sizes.1.fraction", "missing"},
    };
    for (const Bad& b : bad) {
        INFO(b.set);
        try {
            load_with(f, {b.set});
            FAIL("no InputError");
        } catch (const mw::InputError& e) {
            CHECK(fs::path(e.file()).filename() == b.file);
            CHECK(e.key() == b.key);
            CHECK_THAT(e.why(), Contains(b.why));
            CHECK(e.line() == 0);
            if (std::string(b.file) != "--set") CHECK_THAT(e.why(), Contains("(from --set)"));
        }
    }
}

TEST_CASE("messages read file:line: key: why", "[io]") {
    std::string text = slurp(data / "moys_60.toml");
    const auto pos = text.find("filling = 0.20");
    REQUIRE(pos != std::string::npos);
    text.replace(pos, 14, "filling = 0.8");
    const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + pos, '\n'));
    try {
        parse_case_string(text, "case.toml", {}, data);
        FAIL("no InputError");
    } catch (const mw::InputError& e) {
        CHECK(std::string(e.what()) == "case.toml:" + std::to_string(line) +
                                           ": charge.filling: must be in (0, 0.6], got 0.8");
    }
}

namespace {

/// The ```toml blocks of docs/case-reference.md whose first line is "# example: ...".
std::vector<std::pair<std::string, std::string>> doc_examples(const std::string& doc) {
    std::vector<std::pair<std::string, std::string>> out;
    std::size_t pos = 0;
    while ((pos = doc.find("```toml\n", pos)) != std::string::npos) {
        const std::size_t start = pos + 8;
        const std::size_t end = doc.find("```", start);
        if (end == std::string::npos) break;
        const std::string block = doc.substr(start, end - start);
        if (block.rfind("# example:", 0) == 0)
            out.emplace_back(block.substr(0, block.find('\n')), block);
        pos = end + 3;
    }
    return out;
}

} // namespace

TEST_CASE("docs/case-reference.md: examples load and every key is documented", "[io][docs]") {
    const std::string doc = slurp(fs::path(MW_SOURCE_DIR) / "docs" / "case-reference.md");
    REQUIRE_FALSE(doc.empty());
    const auto examples = doc_examples(doc);
    REQUIRE(examples.size() >= 2);
    int mills = 0, scenes = 0;
    for (const auto& [name, block] : examples) {
        INFO(name);
        // The examples reference the files in tests/io/data (square22.csv, plate.stl).
        const CaseSpec c = parse_case_string(block, "case-reference.md", {}, data);
        (c.is_mill() ? mills : scenes) += 1;
    }
    CHECK(mills >= 1);
    CHECK(scenes >= 1);
    for (std::string_view k : known_keys()) {
        // "charge.sizes.*.diameter" is written `charge.sizes[].diameter`, the TAO option names
        // `wear.objective.tao.<option>`.
        std::string d(k);
        for (std::size_t p; (p = d.find(".*.")) != std::string::npos;) d.replace(p, 3, "[].");
        if (d.size() > 2 && d.substr(d.size() - 2) == ".*") d.replace(d.size() - 2, 2, ".<option>");
        INFO(d);
        CHECK(doc.find("`" + d + "`") != std::string::npos);
    }
}

TEST_CASE("--set of one of two exclusive keys replaces the other", "[io][override]") {
    const fs::path f = data / "moys_60.toml";
    const CaseSpec a = load_with(f, {"mill.speed.rpm=30"});
    CHECK(a.mill->speed.rpm == Approx(30.0));
    CHECK_FALSE(a.mill->speed.fraction_critical);
    const CaseSpec b = load_with(f, {"charge.count=300"});
    CHECK(*b.charge->count == 300);
    CHECK_FALSE(b.charge->filling);
    // both given on the command line: the last one wins
    const CaseSpec c = load_with(f, {"charge.count=300", "charge.filling=0.25"});
    CHECK(*c.charge->filling == Approx(0.25));
    CHECK_FALSE(c.charge->count);
}

TEST_CASE("every known key is read and checked by the loader", "[io][docs]") {
    // Setting a key to a TOML date (a type no key accepts) must give an error that names that
    // key: a schema entry that no reader looks at, or a reader key missing from the schema,
    // fails here.
    const std::string doc = slurp(fs::path(MW_SOURCE_DIR) / "docs" / "case-reference.md");
    std::string scene_text, mill_text;
    for (const auto& [name, block] : doc_examples(doc))
        (name.find("mill") != std::string::npos ? mill_text : scene_text) = block;
    REQUIRE_FALSE(scene_text.empty());
    REQUIRE_FALSE(mill_text.empty());
    for (std::string_view k : known_keys()) {
        std::string key(k);
        for (std::size_t p; (p = key.find('*')) != std::string::npos;)
            key.replace(p, 1, key.substr(0, p) == "wear.objective.tao." ? "some_option" : "0");
        const bool mill_key = key.rfind("mill.", 0) == 0 || key.rfind("lifters.", 0) == 0 ||
                              key.rfind("charge.", 0) == 0 || key.rfind("run.", 0) == 0 ||
                              key.rfind("wear.", 0) == 0;
        INFO(key);
        try {
            parse_case_string(mill_key ? mill_text : scene_text, "case.toml",
                              std::vector<Override>{parse_override(key + "=1979-05-27")}, data);
            FAIL("accepted a date");
        } catch (const mw::InputError& e) {
            INFO(e.what());
            CHECK_THAT(e.why(), !Contains("unknown key"));
            CHECK_THAT(e.why(), Contains("(from --set)"));
            CHECK(e.key() == key);
        }
    }
}

TEST_CASE("every key in the reference tables is a known key", "[io][docs]") {
    const std::string doc = slurp(fs::path(MW_SOURCE_DIR) / "docs" / "case-reference.md");
    std::istringstream in(doc);
    int rows = 0;
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("| `", 0) != 0) continue;
        const auto end = line.find('`', 3);
        std::string key = line.substr(3, end - 3);
        for (std::size_t p; (p = key.find("[].")) != std::string::npos;) key.replace(p, 3, ".*.");
        if (const auto p = key.find(".<option>"); p != std::string::npos) key.replace(p, 9, ".*");
        INFO(key);
        const auto keys = known_keys();
        CHECK(std::find(keys.begin(), keys.end(), key) != keys.end());
        ++rows;
    }
    CHECK(rows == static_cast<int>(known_keys().size()));
}

TEST_CASE("lifter operators, lifters.from and hold_filling are read in order, also from --set",
          "[io][lifters]") {
    const fs::path f = data / "moys_60.toml";
    const CaseSpec a =
        load_with(f, {"lifters.operators.0.type=shim", "lifters.operators.0.height=0.005",
                      "lifters.operators.1.type=reverse", "lifters.operators.2.type=raise",
                      "lifters.operators.2.height=-0.001", "charge.hold_filling=true"});
    REQUIRE(a.lifters->operators.size() == 3);
    CHECK(a.lifters->operators[0].type == ProfileOpType::shim);
    CHECK(a.lifters->operators[0].height == 0.005);
    CHECK(a.lifters->operators[1].type == ProfileOpType::reverse);
    CHECK(a.lifters->operators[2].type == ProfileOpType::raise);
    CHECK(a.lifters->operators[2].height == -0.001);
    CHECK(a.charge->hold_filling);
    const CaseSpec b = load_with(f, {"lifters.operators=[{type = \"reverse\"}]"});
    REQUIRE(b.lifters->operators.size() == 1);
    CHECK(b.lifters->operators[0].type == ProfileOpType::reverse);
    CHECK_FALSE(b.charge->hold_filling);
    // --set lifters.from replaces the file's profile and its segments (the step defines them)
    const CaseSpec c = load_with(f, {"lifters.from=square22.csv:3"});
    REQUIRE(c.lifters->from);
    CHECK(*c.lifters->from->step == 3);
    CHECK(c.lifters->from->file == data / "square22.csv");
    CHECK(c.lifters->from->text == "square22.csv:3");
    CHECK_FALSE(c.lifters->profile);
    CHECK_FALSE(c.lifters->segments);
    const CaseSpec d = load_with(f, {"lifters.from=square22.csv:last"});
    CHECK_FALSE(d.lifters->from->step);
}
