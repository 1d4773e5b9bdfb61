// Table-driven bad inputs: each edits a known-good case, and must throw mw::InputError naming the
// expected dotted key and line (0 = no line: the problem is not at one place in the file).
#include "millwear/io/case.hpp"

#include <catch2/catch.hpp>

#include <filesystem>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;
using namespace mw::io;
using Catch::Matchers::Contains;

namespace {

const fs::path data = MW_IO_DATA_DIR;

// Line numbers matter: the table below refers to them.
const std::vector<std::string> scene_lines = {
    "title = \"two balls\"",           // 1
    "[scene]",                         // 2
    "gravity = [0.0, -9.81, 0.0]",     // 3
    "duration = 1.0e-3",               // 4
    "dt = 1.0e-6",                     // 5
    "[contact]",                       // 6
    "model = \"linear\"",              // 7
    "tensile = \"clamp\"",             // 8
    "[contact.linear]",                // 9
    "k_n = 4.0e5",                     // 10
    "k_t = 3.0e5",                     // 11
    "tangential_damping_ratio = 0.75", // 12
    "[[materials]]",                   // 13
    "name = \"steel\"",                // 14
    "density = 7800.0",                // 15
    "youngs_modulus = 2.0e11",         // 16
    "poisson_ratio = 0.3",             // 17
    "[[interactions]]",                // 18
    "pair = [\"steel\", \"steel\"]",   // 19
    "friction = 0.2",                  // 20
    "restitution = 0.5",               // 21
    "[[particles]]",                   // 22
    "position = [0.0, 0.0, 0.0]",      // 23
    "radius = 0.01",                   // 24
    "material = \"steel\"",            // 25
    "[[particles]]",                   // 26
    "position = [0.0, 0.05, 0.0]",     // 27
    "velocity = [0.0, -1.0, 0.0]",     // 28
    "radius = 0.01",                   // 29
    "material = \"steel\"",            // 30
    "[[walls]]",                       // 31
    "type = \"plane\"",                // 32
    "point = [0.0, -0.01, 0.0]",       // 33
    "normal = [0.0, 1.0, 0.0]",        // 34
    "material = \"steel\"",            // 35
    "[output]",                        // 36
    "file = \"out.h5\"",               // 37
    "trajectory_every = 10",           // 38
};

const std::vector<std::string> mill_lines = {
    "[scene]",                                  // 1
    "dt_fraction = 0.1",                        // 2
    "[contact]",                                // 3
    "model = \"linear\"",                       // 4
    "[contact.linear]",                         // 5
    "k_n = 4.0e5",                              // 6
    "k_t = 3.0e5",                              // 7
    "[[materials]]",                            // 8
    "name = \"steel\"",                         // 9
    "density = 7800.0",                         // 10
    "[[materials]]",                            // 11
    "name = \"liner\"",                         // 12
    "[[interactions]]",                         // 13
    "pair = [\"steel\", \"steel\"]",            // 14
    "friction = 0.14",                          // 15
    "restitution = 0.66",                       // 16
    "[[interactions]]",                         // 17
    "pair = [\"steel\", \"liner\"]",            // 18
    "friction = 0.39",                          // 19
    "restitution = 0.36",                       // 20
    "[mill]",                                   // 21
    "diameter = 0.55",                          // 22
    "length = 0.023",                           // 23
    "material = \"liner\"",                     // 24
    "[mill.speed]",                             // 25
    "fraction_critical = 0.6",                  // 26
    "critical_diameter = \"shell_minus_ball\"", // 27
    "[lifters]",                                // 28
    "count = 12",                               // 29
    "profile = \"square22.csv\"",               // 30
    "segments = 19",                            // 31
    "axial_segments = 1",                       // 32
    "[charge]",                                 // 33
    "filling = 0.20",                           // 34
    "porosity = 0.4",                           // 35
    "material = \"steel\"",                     // 36
    "[[charge.sizes]]",                         // 37
    "diameter = 0.0067",                        // 38
    "fraction = 1.0",                           // 39
    "[run]",                                    // 40
    "settle_revolutions = 2",                   // 41
    "record_revolutions = 1",                   // 42
    "[wear]",                                   // 43
    "steps = 8",                                // 44
    "a_impact = 1.0",                           // 45
    "a_abrasion = 0.1",                         // 46
    "rate = 1.0e-12",                           // 47
    "[wear.objective]",                         // 48
    "lambda = 10.0",                            // 49
    "coplanarity = \"enforce\"",                // 50
};

enum Base { scene, mill };

struct Edit {
    int line; ///< 1-based line to replace; 0 = append at the end
    const char* text;
};

struct BadCase {
    const char* what;
    Base base;
    std::vector<Edit> edits;
    const char* key; ///< expected InputError::key()
    int line;        ///< expected InputError::line()
    const char* why; ///< expected part of InputError::why()
};

std::string build(Base b, const std::vector<Edit>& edits) {
    std::vector<std::string> lines = b == scene ? scene_lines : mill_lines;
    std::vector<std::string> tail;
    for (const Edit& e : edits) {
        if (e.line == 0)
            tail.emplace_back(e.text);
        else
            lines.at(static_cast<std::size_t>(e.line - 1)) = e.text;
    }
    std::ostringstream s;
    for (const auto& l : lines) s << l << '\n';
    for (const auto& l : tail) s << l << '\n';
    return s.str();
}

// clang-format off
const std::vector<BadCase> bad_cases = {
    // --- malformed TOML, types, ranges
    {"malformed TOML", scene, {{10, "k_n = = 4"}}, "(TOML syntax)", 10, ""},
    {"non-ASCII outside a string", scene, {{10, "k_n = 4.0e5\u00a7"}}, "(TOML syntax)", 10, "non-ASCII"},
    {"non-ASCII key", scene, {{0, "d\u00fcse = 1"}}, "(TOML syntax)", 39, "non-ASCII"},
    {"duplicate TOML key", scene, {{11, "k_n = 3.0e5"}}, "(TOML syntax)", 11, ""},
    {"negative stiffness", scene, {{10, "k_n = -1.0"}}, "contact.linear.k_n", 10, "must be > 0, got -1"},
    {"stiffness as string", scene, {{10, "k_n = \"big\""}}, "contact.linear.k_n", 10, "must be a number"},
    {"nan stiffness", scene, {{10, "k_n = nan"}}, "contact.linear.k_n", 10, "must be > 0"},
    {"unknown contact model", scene, {{7, "model = \"hooke\""}}, "contact.model", 7, "\"linear\", \"hertz\""},
    {"unknown tensile mode", scene, {{8, "tensile = \"yes\""}}, "contact.tensile", 8, "\"clamp\", \"allow\""},
    {"smooth fold of 90 deg", scene, {{8, "smooth_fold_deg = 90.0"}}, "contact.smooth_fold_deg", 8, "in [0, 90)"},
    {"negative smooth fold", scene, {{8, "smooth_fold_deg = -1.0"}}, "contact.smooth_fold_deg", 8, "in [0, 90)"},
    {"gravity with 2 components", scene, {{3, "gravity = [0.0, -9.81]"}}, "scene.gravity", 3, "array of 3 numbers"},
    {"poisson ratio 0.5", scene, {{17, "poisson_ratio = 0.5"}}, "materials.0.poisson_ratio", 17, "(-1, 0.5)"},
    {"restitution 0", scene, {{21, "restitution = 0.0"}}, "interactions.0.restitution", 21, "(0, 1]"},
    {"negative friction", scene, {{20, "friction = -0.1"}}, "interactions.0.friction", 20, ">= 0"},
    {"zero radius", scene, {{24, "radius = 0.0"}}, "particles.0.radius", 24, "> 0"},
    {"zero normal", scene, {{34, "normal = [0.0, 0.0, 0.0]"}}, "walls.0.normal", 34, "non-zero"},
    {"unknown wall type", scene, {{32, "type = \"sphere\""}}, "walls.0.type", 32, "\"plane\", \"mesh\""},
    {"float where integer", scene, {{38, "trajectory_every = 1.5"}}, "output.trajectory_every", 38, "must be an integer"},
    {"negative output interval", scene, {{38, "trajectory_every = -1"}}, "output.trajectory_every", 38, "[0, "},
    {"bad spectrum range", scene, {{0, "[output.spectra]"}, {0, "e_min = 1.0"}, {0, "e_max = 0.5"}}, "output.spectra.e_max", 41, "e_min < e_max"},
    {"zero recording blocks", scene, {{38, "blocks = 0"}}, "output.blocks", 38, "[1, 64]"},
    {"65 recording blocks", scene, {{38, "blocks = 65"}}, "output.blocks", 38, "[1, 64]"},
    {"empty kinematics sector", scene, {{0, "[output.kinematics]"}, {0, "sector_from_deg = 200.0"}, {0, "sector_to_deg = 190.0"}}, "output.kinematics.sector_to_deg", 41, "sector_from_deg < sector_to_deg"},
    {"kinematics sector past 360", scene, {{0, "[output.kinematics]"}, {0, "sector_to_deg = 400.0"}}, "output.kinematics.sector_to_deg", 40, "[0, 360]"},
    {"duplicate trace id", scene, {{0, "[output.trace]"}, {0, "ids = [1, 1]"}}, "output.trace.ids", 40, "twice"},
    // --- unknown keys, key names
    {"misspelt key", scene, {{11, "k_tt = 3.0e5"}}, "contact.linear.k_tt", 11, "did you mean \"contact.linear.k_t\""},
    {"misspelt table", scene, {{0, "[scen]"}, {0, "x = 1"}}, "scen", 39, "did you mean \"scene\""},
    {"unknown key far from all", scene, {{37, "colour = \"red\""}}, "output.colour", 37, "keys allowed in [output]"},
    {"quoted dotted key", scene, {{0, "\"a.b\" = 1"}}, "output.a.b", 39, "letters, digits"},
    {"table where an array of tables is expected", mill, {{0, "[particles]"}, {0, "radius = 1.0"}}, "particles", 51, "array of tables"},
    {"mill key in a scene", scene, {{0, "[lifters]"}, {0, "count = 3"}}, "lifters", 39, "only allowed in a mill case"},
    // --- missing required keys, references
    {"missing k_n", scene, {{10, ""}}, "contact.linear.k_n", 9, "missing (required)"},
    {"missing duration and steps", scene, {{4, ""}}, "scene.duration", 2, "missing (required)"},
    {"unknown particle material", scene, {{25, "material = \"iron\""}}, "particles.0.material", 25, "unknown material \"iron\""},
    {"ball material without density", scene, {{15, ""}}, "particles.0.material", 25, "needs a density"},
    {"duplicate material", scene, {{0, "[[materials]]"}, {0, "name = \"steel\""}}, "materials.1.name", 40, "defined twice"},
    {"unknown material in a pair", scene, {{19, "pair = [\"steel\", \"glass\"]"}}, "interactions.0.pair", 19, "unknown material \"glass\""},
    {"duplicate interaction", scene, {{0, "[[interactions]]"}, {0, "pair = [\"steel\", \"steel\"]"}, {0, "friction = 0.1"}, {0, "restitution = 0.5"}}, "interactions.1.pair", 40, "given twice"},
    {"missing interaction", scene, {{35, "material = \"rubber\"\n[[materials]]\nname = \"rubber\""}}, "interactions", 0, "(\"steel\", \"rubber\")"},
    {"missing mesh file", scene, {{0, "[[walls]]"}, {0, "type = \"mesh\""}, {0, "file = \"nope.stl\""}, {0, "material = \"steel\""}}, "walls.1.file", 41, "does not exist"},
    {"scale on a plane", scene, {{0, "[[walls]]"}, {0, "type = \"plane\""}, {0, "point = [0, 0, 0]"}, {0, "normal = [0, 1, 0]"}, {0, "scale = 2.0"}, {0, "material = \"steel\""}}, "walls.1.scale", 43, "only for type = \"mesh\""},
    {"hertz without Young's modulus", scene, {{7, "model = \"hertz\""}, {16, ""}}, "materials.0.youngs_modulus", 13, "hertz"},
    // --- inconsistent combinations
    {"dt and dt_fraction", scene, {{3, "dt_fraction = 0.1"}}, "scene.dt_fraction", 3, "not both"},
    {"duration and steps", scene, {{3, "steps = 100"}}, "scene.steps", 3, "not both"},
    {"dt above half the critical step", scene, {{5, "dt = 1.0e-3"}}, "scene.dt", 5, "2 sqrt(m_min/k_n)/2"},
    {"dt_fraction too large", mill, {{2, "dt_fraction = 0.6"}}, "scene.dt_fraction", 2, "(0, 0.5]"},
    {"duration in a mill case", mill, {{2, "duration = 1.0"}}, "scene.duration", 2, "run.settle_revolutions"},
    {"filling above 0.6", mill, {{34, "filling = 0.8"}}, "charge.filling", 34, "must be in (0, 0.6], got 0.8"},
    {"filling and count", mill, {{35, "count = 100"}}, "charge.count", 35, "not both"},
    {"fractions do not sum to 1", mill, {{39, "fraction = 0.7"}}, "charge.sizes", 37, "sum to 1"},
    {"fractions off by 0.011", mill, {{39, "fraction = 0.989"}}, "charge.sizes", 37, "sum to 1 within 0.01"},
    {"0.3 + 0.3 by mass", mill, {{39, "fraction = 0.3\n[[charge.sizes]]\ndiameter = 0.005\nfraction = 0.3"}}, "charge.sizes", 37, "mass fractions (charge.fraction_by = \"mass\") must sum to 1 within 0.01, got 0.6"},
    {"0.3 + 0.3 by number", mill, {{36, "material = \"steel\"\nfraction_by = \"number\""}, {39, "fraction = 0.3\n[[charge.sizes]]\ndiameter = 0.005\nfraction = 0.3"}}, "charge.sizes", 38, "number fractions"},
    {"unknown fraction basis", mill, {{36, "material = \"steel\"\nfraction_by = \"volume\""}}, "charge.fraction_by", 37, "\"mass\", \"number\""},
    {"cell spacing without segments", mill, {{31, "cell_spacing = \"uniform\""}}, "lifters.cell_spacing", 31, "only with lifters.segments"},
    {"unknown cell spacing", mill, {{31, "segments = 19\ncell_spacing = \"cosine\""}}, "lifters.cell_spacing", 32, "\"graded\", \"uniform\""},
    {"fraction above 1", mill, {{39, "fraction = 1.5"}}, "charge.sizes.0.fraction", 39, "(0, 1]"},
    {"ball longer than the mill", mill, {{38, "diameter = 0.03"}}, "charge.sizes", 33, "mill length"},
    {"missing profile file", mill, {{30, "profile = \"missing.csv\""}}, "lifters.profile", 30, "does not exist"},
    {"profile and shape", mill, {{0, "[lifters.shape]"}, {0, "type = \"rectangle\""}, {0, "width = 0.022"}, {0, "height = 0.022"}}, "lifters.shape", 51, "only one of"},
    {"trapezoid faces meet", mill, {{30, ""}, {0, "[lifters.shape]"}, {0, "type = \"trapezoid\""}, {0, "width = 0.02"}, {0, "height = 0.02"}, {0, "front_angle_deg = 30.0"}}, "lifters.shape.height", 54, "must be > 0"},
    {"lifters wider than the shell", mill, {{30, ""}, {0, "[lifters.shape]"}, {0, "type = \"rectangle\""}, {0, "width = 0.2"}, {0, "height = 0.02"}}, "lifters.count", 29, "circumference"},
    {"radial without pivot", mill, {{32, "discretisation = \"radial\""}}, "lifters.pivot", 28, "missing (required)"},
    {"zero lifters", mill, {{29, "count = 0"}}, "lifters.count", 29, "[1, 1000]"},
    {"speed twice", mill, {{27, "rpm = 30.0"}}, "mill.speed.rpm", 27, "not both"},
    {"unknown critical diameter", mill, {{27, "critical_diameter = \"inner\""}}, "mill.speed.critical_diameter", 27, "\"shell_minus_ball\", \"shell\""},
    {"missing mill diameter", mill, {{22, ""}}, "mill.diameter", 21, "missing (required)"},
    {"misspelt run table", mill, {{40, "[runs]"}}, "runs", 40, "did you mean \"run\""},
    {"record 0 revolutions", mill, {{42, "record_revolutions = 0"}}, "run.record_revolutions", 42, "(0, 1000000]"},
    {"negative settle", mill, {{41, "settle_revolutions = -1"}}, "run.settle_revolutions", 41, "[0, 1000000]"},
    {"zero wear steps", mill, {{44, "steps = 0"}}, "wear.steps", 44, "[1, 1000]"},
    {"two wear scalings", mill, {{47, "rate = 1.0e-12\ntarget_area_fraction = 0.385"}}, "wear.target_area_fraction", 48, "only one of"},
    {"no wear scaling", mill, {{47, ""}}, "wear.law", 43, "missing (required)"},
    {"unknown fixed-node rule", mill, {{47, "rate = 1.0e-12\nfixed_nodes = \"all\""}}, "wear.fixed_nodes", 48, "\"thesis\", \"isolated\""},
    {"convergence flag not a bool", mill, {{47, "rate = 1.0e-12\nrequire_convergence = 1"}}, "wear.require_convergence", 48, "true or false"},
    {"unknown coplanarity", mill, {{50, "coplanarity = \"strict\""}}, "wear.objective.coplanarity", 50, "\"enforce\", \"penalty\", \"off\""},
    {"coplanarity weight without penalty", mill, {{0, "coplanarity_weight = 5.0"}}, "wear.objective.coplanarity_weight", 51, "only with coplanarity"},
    {"negative lambda", mill, {{49, "lambda = -1.0"}}, "wear.objective.lambda", 49, ">= 0"},
    {"TAO option as array", mill, {{0, "[wear.objective.tao]"}, {0, "tao_type = [1]"}}, "wear.objective.tao.tao_type", 52, "string, number or boolean"},
    {"unknown operator type", mill, {{0, "[[lifters.operators]]"}, {0, "type = \"tilt\""}}, "lifters.operators.0.type", 52, "\"shim\", \"raise\", \"reverse\""},
    {"shim without height", mill, {{0, "[[lifters.operators]]"}, {0, "type = \"shim\""}}, "lifters.operators.0.height", 51, "missing (required)"},
    {"negative shim", mill, {{0, "[[lifters.operators]]"}, {0, "type = \"shim\""}, {0, "height = -0.01"}}, "lifters.operators.0.height", 53, "must be > 0"},
    {"raise by 0", mill, {{0, "[[lifters.operators]]"}, {0, "type = \"raise\""}, {0, "height = 0.0"}}, "lifters.operators.0.height", 53, "must not be 0"},
    {"reverse with a height", mill, {{0, "[[lifters.operators]]"}, {0, "type = \"reverse\""}, {0, "height = 0.01"}}, "lifters.operators.0.height", 53, "no parameter"},
    {"operator without type", mill, {{0, "[[lifters.operators]]"}, {0, "height = 0.01"}}, "lifters.operators.0.type", 51, "missing (required)"},
    {"from and profile", mill, {{31, "from = \"square22.csv:1\""}}, "lifters.from", 31, "only one of"},
    {"from without a step", mill, {{30, "from = \"square22.csv\""}}, "lifters.from", 30, "RESULT.h5:STEP"},
    {"from with a bad step", mill, {{30, "from = \"square22.csv:x1\""}}, "lifters.from", 30, "not a number"},
    {"from a missing file", mill, {{30, "from = \"nope.h5:1\""}}, "lifters.from", 30, "does not exist"},
    {"from with segments", mill, {{30, "from = \"square22.csv:last\""}}, "lifters.segments", 31, "stored wear step"},
    {"pattern beyond the kinds", mill, {{32, "axial_segments = 1\npattern = [0, 1]"}}, "lifters.pattern", 33, "integer in [0, 0]"},
    {"pattern not an array", mill, {{32, "axial_segments = 1\npattern = 1"}}, "lifters.pattern", 33, "non-empty array"},
    {"two kinds without a pattern", mill, {{0, "[[lifters.kinds]]"}, {0, "[[lifters.kinds]]"}, {0, "profile = \"square22.csv\""}}, "lifters.pattern", 28, "missing (required)"},
    {"a kind with two sources", mill, {{32, "axial_segments = 1\npattern = [0]"}, {0, "[[lifters.kinds]]"}, {0, "profile = \"square22.csv\""}, {0, "from = \"square22.csv:1\""}}, "lifters.kinds.0.from", 54, "at most one of"},
    {"an unknown kind key", mill, {{0, "[[lifters.kinds]]"}, {0, "shape = 1"}}, "lifters.kinds.0.shape", 52, "unknown key"},
    {"two kinds with the surrogate", mill, {{32, "axial_segments = 1\npattern = [0, 1]"}, {44, "steps = 8\nenergies = \"surrogate\"\nsurrogate = \"square22.csv\""}, {0, "[[lifters.kinds]]"}, {0, "[[lifters.kinds]]"}, {0, "profile = \"square22.csv\""}}, "lifters.kinds", 54, "wear on DEM energies"},
    {"hold_filling with count", mill, {{34, "count = 100"}, {35, "hold_filling = true"}}, "charge.hold_filling", 35, "give charge.filling"},
    {"hold_filling not a boolean", mill, {{35, "hold_filling = 1"}}, "charge.hold_filling", 35, "true or false"},
    // --- what the engine and the contact laws take as validated (their preconditions)
    {"zero dt", scene, {{5, "dt = 0.0"}}, "scene.dt", 5, "must be > 0, got 0"},
    {"negative dt", scene, {{5, "dt = -1.0e-6"}}, "scene.dt", 5, "must be > 0"},
    {"zero tangential stiffness", scene, {{11, "k_t = 0.0"}}, "contact.linear.k_t", 11, "must be > 0, got 0"},
    {"infinite stiffness", scene, {{10, "k_n = inf"}}, "contact.linear.k_n", 10, "must be > 0"},
    {"negative tangential damping", scene, {{12, "tangential_damping_ratio = -0.1"}}, "contact.linear.tangential_damping_ratio", 12, "must be >= 0, got -0.1"},
    {"restitution above 1", scene, {{21, "restitution = 1.01"}}, "interactions.0.restitution", 21, "in (0, 1], got 1.01"},
    {"nan friction", scene, {{20, "friction = nan"}}, "interactions.0.friction", 20, "must be >= 0"},
    {"zero density", scene, {{15, "density = 0.0"}}, "materials.0.density", 15, "must be > 0"},
    {"zero Young's modulus", scene, {{7, "model = \"hertz\""}, {16, "youngs_modulus = 0.0"}}, "materials.0.youngs_modulus", 16, "must be > 0"},
    {"poisson ratio -1", scene, {{17, "poisson_ratio = -1.0"}}, "materials.0.poisson_ratio", 17, "in (-1, 0.5)"},
    {"no materials", scene, {{13, ""}, {14, ""}, {15, ""}, {16, ""}, {17, ""}}, "materials", 1, "at least one [[materials]]"},
    {"scene without particles", scene, {{22, ""}, {23, ""}, {24, ""}, {25, ""}, {26, ""}, {27, ""}, {28, ""}, {29, ""}, {30, ""}}, "particles", 1, "at least one [[particles]]"},
    {"mill without charge or particles", mill, {{33, ""}, {34, ""}, {35, ""}, {36, ""}, {37, ""}, {38, ""}, {39, ""}}, "charge", 1, "[charge] or explicit [[particles]]"},
    {"zero ball diameter", mill, {{38, "diameter = 0.0"}}, "charge.sizes.0.diameter", 38, "must be > 0"},
    {"more balls than a run holds", mill, {{34, "count = 3000000000"}, {35, ""}}, "charge.count", 34, "[1, 1000000000]"},
    {"particle outside the mill", mill, {{0, "[[particles]]"}, {0, "position = [0.3, 0.0, 0.01]"}, {0, "radius = 0.005"}, {0, "material = \"steel\""}}, "particles.0.position", 52, "inside the mill"},
};
// clang-format on

} // namespace

TEST_CASE("the base cases of the bad-input table are good", "[io][errors]") {
    const CaseSpec s = parse_case_string(build(scene, {}), "case.toml", {}, data);
    CHECK(s.kind == CaseKind::scene);
    const CaseSpec m = parse_case_string(build(mill, {}), "case.toml", {}, data);
    CHECK(m.kind == CaseKind::mill);
}

TEST_CASE("bad inputs throw InputError naming file, key and line", "[io][errors]") {
    REQUIRE(bad_cases.size() >= 25);
    for (const BadCase& b : bad_cases) {
        INFO(b.what);
        const std::string text = build(b.base, b.edits);
        try {
            parse_case_string(text, "case.toml", {}, data);
            FAIL("no InputError for: " << b.what);
        } catch (const mw::InputError& e) {
            INFO(e.what());
            CHECK(e.file() == "case.toml");
            CHECK(e.key() == b.key);
            CHECK(e.line() == b.line);
            CHECK_THAT(e.why(), Contains(b.why));
        }
    }
}

TEST_CASE("more materials than a material index holds is an InputError", "[io][errors]") {
    // the base case's material and 65,536 more: material index 65,536 is not a TypeId
    std::string text = build(scene, {});
    for (int i = 0; i < 65536; ++i)
        text += "[[materials]]\nname = \"m" + std::to_string(i) + "\"\n";
    try {
        parse_case_string(text, "case.toml", {}, data);
        FAIL("no InputError for 65,537 materials");
    } catch (const mw::InputError& e) {
        INFO(e.what());
        CHECK(e.file() == "case.toml");
        CHECK(e.key() == "materials");
        CHECK(e.line() == 39 + 2 * 65535); // the 65,537th [[materials]]
        CHECK_THAT(e.why(), Contains("at most 65536 [[materials]] entries, got 65537"));
    }
}

TEST_CASE("a case file that cannot be opened is an InputError", "[io][errors]") {
    CHECK_THROWS_AS(load_case(data / "no-such-case.toml"), mw::InputError);
}
