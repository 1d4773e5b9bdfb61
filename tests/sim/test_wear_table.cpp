// The table against lifter age (issue 26): every wear step's load behaviour with its spread over
// the recording blocks, in /wear/step_NNN and in OUT.wear.csv, the same after a resume inside a
// block.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (one session per test run)
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/results.hpp"
#include "millwear/sim/run.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
#include "profile_solver.hpp"
#include "resume.hpp"
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace mw;
namespace fs = std::filesystem;

namespace {

constexpr int n_blocks = 4;

/// `wear_steps` wear steps (0: no [wear], one DEM window) of the small Moys mill, four blocks
/// per window, the sector through the charge.
io::CaseSpec moys_case(int wear_steps) {
    std::vector<io::Override> o;
    for (const std::string set :
         {"charge.count=400", "run.settle_revolutions=0.03", "run.record_revolutions=0.06",
          "output.pdp.every=1", "output.kinematics.sector_from_deg=180.0",
          "output.kinematics.sector_to_deg=270.0"})
        o.push_back(io::parse_override(set));
    if (wear_steps > 0)
        for (const std::string& set :
             {"wear.steps=" + std::to_string(wear_steps),
              std::string("wear.target_area_fraction=0.2"), std::string("wear.a_impact=1.0"),
              std::string("wear.a_abrasion=0.1")})
            o.push_back(io::parse_override(set));
    o.push_back(io::parse_override("output.blocks=" + std::to_string(n_blocks)));
    return io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
}

io::CaseSpec two_step_case() {
    return moys_case(2);
}

std::string fmt_name(const char* what, int size) {
    return std::string(what) + "_np" + std::to_string(size) + ".h5";
}

/// The options of a quiet run with the profile solver, its result WHAT_npSIZE.h5 here.
sim::RunOptions wear_run(const char* what) {
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    sim::RunOptions o;
    o.progress = false;
    o.solver = apps::solve_profile;
    o.output = fs::current_path() / fmt_name(what, size);
    return o;
}

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> v;
    std::stringstream in(line.substr(0, line.find('\r'))); // CRLF line ends
    for (std::string cell; std::getline(in, cell, ',');) v.push_back(cell);
    return v;
}

struct Csv {
    std::vector<std::string> header;
    std::vector<std::map<std::string, std::string>> rows;
    std::string text;
};

Csv read_csv(const fs::path& p) {
    Csv c;
    std::ifstream in(p);
    std::stringstream all;
    all << in.rdbuf();
    c.text = all.str();
    std::stringstream lines(c.text);
    std::string line;
    std::getline(lines, line);
    c.header = split(line);
    while (std::getline(lines, line)) {
        const auto cells = split(line);
        std::map<std::string, std::string> row;
        for (std::size_t q = 0; q < c.header.size() && q < cells.size(); ++q)
            row[c.header[q]] = cells[q];
        c.rows.push_back(row);
    }
    return c;
}

double sample_sd(const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x;
    m /= static_cast<double>(v.size());
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size() - 1));
}

} // namespace

TEST_CASE("every wear step has its row of the table against lifter age, with block spreads, "
          "in /wear and OUT.wear.csv, the same after a resume inside a block",
          "[wear][table][checkpoint]") {
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    const io::CaseSpec c = two_step_case();
    const sim::RunOptions opt = wear_run("wear_table_whole");
    sim::run_case(MPI_COMM_WORLD, c, opt);

    const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    REQUIRE(f.attr_int64("/wear", "steps") == 2);
    CHECK(f.attr_int64("/wear", "blocks") == n_blocks);

    // the CSV: one row per step, the columns of /wear table_columns, the table's names
    const fs::path csv = sim::wear_table_path(opt.output);
    CHECK(csv.filename().string() == fs::path(opt.output).stem().string() + ".wear.csv");
    REQUIRE(fs::exists(csv));
    const Csv t = read_csv(csv);
    REQUIRE(t.rows.size() == 2);
    CHECK(split(f.attr_string("/wear", "table_columns")) == t.header);
    for (const char* col : {"step",
                            "hours",
                            "power_W",
                            "power_W_sd",
                            "power_rel",
                            "power_rel_sd",
                            "toe_deg",
                            "toe_deg_sd",
                            "shoulder_deg",
                            "shoulder_deg_sd",
                            "charge_angle_deg",
                            "charge_angle_deg_sd",
                            "fit_intercept_m_s",
                            "fit_slope_per_s",
                            "fit_slope_per_s_sd",
                            "k",
                            "k_sd",
                            "ball_ball_impact_J",
                            "ball_ball_impact_J_sd",
                            "ball_ball_impact_rel",
                            "ball_ball_abrasion_rel",
                            "ball_lifter_impact_rel",
                            "ball_lifter_abrasion_rel",
                            "ball_lifter_abrasion_rel_sd",
                            "blocks",
                            "predicted_volume_m3",
                            "removed_volume_m3"}) {
        INFO(col);
        CHECK(std::find(t.header.begin(), t.header.end(), col) != t.header.end());
    }
    // the first step is the reference: its relative values are exactly 1
    for (const char* col : {"power_rel", "k", "ball_ball_impact_rel", "ball_ball_abrasion_rel",
                            "ball_lifter_impact_rel", "ball_lifter_abrasion_rel"}) {
        INFO(col);
        CHECK(t.rows[0].at(col) == "1.0");
        const double second = std::stod(t.rows[1].at(col));
        CHECK(std::isfinite(second));
        CHECK(second > 0);
    }

    const std::vector<std::string> scalars = split(f.attr_string("/wear", "block_columns"));
    REQUIRE(scalars.size() == sim::kAgeScalars.size());
    for (int k = 0; k < 2; ++k) {
        const std::string g = "/wear/step_00" + std::to_string(k);
        INFO(g);
        CHECK(f.attr_int64(g, "blocks") == n_blocks);
        REQUIRE(f.dims(g + "/blocks") == std::vector<hsize_t>{n_blocks, sim::kAgeScalars.size()});
        const auto b = f.read_double(g + "/blocks");
        for (std::size_t s = 0; s < scalars.size(); ++s) {
            INFO(scalars[s]);
            std::vector<double> col;
            const bool energy = s >= sim::kAgeFirstEnergy;
            for (int q = 0; q < n_blocks; ++q)
                col.push_back(b[static_cast<std::size_t>(q) * scalars.size() + s] *
                              (energy ? n_blocks : 1));
            const double value = f.attr_double(g, scalars[s]);
            const double sd = f.attr_double(g, scalars[s] + "_sd");
            if (energy) { // the window's total is the sum of its blocks
                double sum = 0;
                for (double x : col) sum += x / n_blocks;
                CHECK(value > 0);
                CHECK(std::abs(sum - value) <= 1e-12 * value);
            }
            if (std::all_of(col.begin(), col.end(), [](double x) { return std::isfinite(x); }) &&
                std::adjacent_find(col.begin(), col.end(), std::not_equal_to<>()) != col.end()) {
                CHECK(std::isfinite(sd));
                CHECK(sd > 0);
                CHECK(std::abs(sd - sample_sd(col)) <= 1e-9 * sample_sd(col));
            }
        }
        // the block powers are finite and the window's lies among them
        std::vector<double> pw;
        for (int q = 0; q < n_blocks; ++q)
            pw.push_back(b[static_cast<std::size_t>(q) * scalars.size()]);
        const double p = f.attr_double(g, "power_W");
        CHECK(p > 0);
        CHECK(p >= *std::min_element(pw.begin(), pw.end()));
        CHECK(p <= *std::max_element(pw.begin(), pw.end()));
        CHECK(std::isfinite(f.attr_double(g, "fit_slope_per_s")));
        CHECK(f.exists(g + "/spectra/ball_ball"));
        CHECK(f.exists(g + "/spectra/ball_wall_cumulative"));
    }
    // the last window is the one /energy and /spectra hold
    const std::string last = "/wear/step_001";
    for (const auto& [kind, name] :
         {std::pair{"ball_ball", "ball_ball"}, std::pair{"ball_lifter", "ball_lifter"}}) {
        for (const char* what : {"impact", "abrasion"}) {
            const double e = f.attr_double(std::string("/energy/") + kind,
                                           std::string("recorded_") + what + "_J");
            const double v = f.attr_double(last, std::string(name) + "_" + what + "_J");
            INFO(kind << " " << what);
            CHECK(std::abs(v - e) <= 1e-12 * e);
        }
    }
    CHECK(f.read_int64(last + "/spectra/ball_ball") == f.read_int64("/spectra/ball_ball"));
    CHECK(f.attr_double(last, "power_W") == f.attr_double("/summary", "power_W"));

    // `millwear export --what wear` writes the same text from the result file (rank 0; the
    // project's Python, as tests/output/test_result_tools.py)
    int same = 1;
    if (rank == 0) {
        const fs::path exported = fs::path(opt.output).replace_extension(".export.csv");
        const std::string cmd =
            "/usr/bin/python3 " + (fs::path(MW_SOURCE_DIR) / "tools/millwear_export.py").string() +
            " " + opt.output.string() + " --what wear -o " + exported.string() + " > /dev/null";
        same = std::system(cmd.c_str()) == 0 && read_csv(exported).text == t.text ? 1 : 0;
    }
    MPI_Bcast(&same, 1, MPI_INT, 0, MPI_COMM_WORLD);
    CHECK(same == 1);

    // stopped inside a block of the second window, resumed: the same table, to the character
    sim::RunOptions a = wear_run("wear_table_parts");
    const std::int64_t per = f.attr_int64("/summary", "n_steps") / 2;
    a.stop_after = per + per / 2 + per / 7;
    sim::run_case(MPI_COMM_WORLD, c, a);
    CHECK(read_csv(sim::wear_table_path(a.output)).rows.size() == 1); // the first step's row
    mw::test::resume_to_end(c, a);
    const Csv u = read_csv(sim::wear_table_path(a.output));
    CHECK(u.text == t.text);
}

TEST_CASE("a run without [wear] writes its window's row of the table in /window, the row a "
          "one-step wear run records for the same window",
          "[wear][table][window]") {
    const sim::RunOptions opt = wear_run("window_row");
    sim::run_case(MPI_COMM_WORLD, moys_case(0), opt);
    const sim::RunOptions one = wear_run("window_row_one_step");
    sim::run_case(MPI_COMM_WORLD, moys_case(1), one);

    const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    const auto g = output::H5File::open_read(MPI_COMM_WORLD, one.output);
    REQUIRE_FALSE(f.exists("/wear"));
    REQUIRE(f.exists("/window"));
    REQUIRE(g.attr_int64("/wear", "steps") == 1);
    CHECK(f.attr_int64("/window", "blocks") == n_blocks);
    const std::vector<std::string> scalars = split(f.attr_string("/window", "block_columns"));
    REQUIRE(scalars.size() == sim::kAgeScalars.size());
    REQUIRE(f.dims("/window/blocks") == std::vector<hsize_t>{n_blocks, sim::kAgeScalars.size()});
    const auto b = f.read_double("/window/blocks");

    // the energies: the blocks sum to the window's totals of /energy
    for (const auto& [kind, name] :
         {std::pair{"ball_ball", "ball_ball"}, std::pair{"ball_lifter", "ball_lifter"}}) {
        for (const char* what : {"impact", "abrasion"}) {
            const std::string col = std::string(name) + "_" + what + "_J";
            const auto s = static_cast<std::size_t>(std::find(scalars.begin(), scalars.end(), col) -
                                                    scalars.begin());
            REQUIRE(s < scalars.size());
            double sum = 0;
            for (int q = 0; q < n_blocks; ++q)
                sum += b[static_cast<std::size_t>(q) * scalars.size() + s];
            const double e = f.attr_double(std::string("/energy/") + kind,
                                           std::string("recorded_") + what + "_J");
            INFO(col);
            CHECK(e > 0);
            CHECK(std::abs(sum - e) <= 1e-12 * e);
            CHECK(std::abs(f.attr_double("/window", col) - e) <= 1e-12 * e);
        }
    }
    CHECK(f.attr_double("/window", "power_W") == f.attr_double("/summary", "power_W"));
    // the spreads: finite where every block has a value, the blocks' sample sd
    for (std::size_t s = 0; s < scalars.size(); ++s) {
        INFO(scalars[s]);
        std::vector<double> col;
        for (int q = 0; q < n_blocks; ++q)
            col.push_back(b[static_cast<std::size_t>(q) * scalars.size() + s] *
                          (s >= sim::kAgeFirstEnergy ? n_blocks : 1));
        const double sd = f.attr_double("/window", scalars[s] + "_sd");
        if (std::all_of(col.begin(), col.end(), [](double x) { return std::isfinite(x); })) {
            CHECK(std::isfinite(sd));
            CHECK(std::abs(sd - sample_sd(col)) <= 1e-9 * sample_sd(col));
        }
    }
    for (const char* name :
         {"power_W", "charge_angle_deg", "fit_slope_per_s", "ball_lifter_impact_J"}) {
        INFO(name);
        CHECK(std::isfinite(f.attr_double("/window", std::string(name) + "_sd")));
    }

    // the same window in a one-step wear run (the update follows the record): the same row
    const auto gb = g.read_double("/wear/step_000/blocks");
    REQUIRE(gb.size() == b.size());
    for (std::size_t q = 0; q < b.size(); ++q) {
        INFO("block value " << q);
        CHECK((std::isnan(b[q]) ? std::isnan(gb[q])
                                : std::abs(gb[q] - b[q]) <= 1e-12 * std::abs(b[q])));
    }
    for (const std::string& name : scalars)
        for (const std::string& col : {name, name + "_sd"}) {
            INFO(col);
            const double x = f.attr_double("/window", col);
            const double y = g.attr_double("/wear/step_000", col);
            CHECK((std::isnan(x) ? std::isnan(y) : std::abs(y - x) <= 1e-12 * std::abs(x)));
        }
    CHECK(f.attr_int64("/window", "blocks") == g.attr_int64("/wear/step_000", "blocks"));

    // stopped inside the record's third block (at 0.8 of the run), resumed: the same row, bit
    // for bit
    sim::RunOptions a = wear_run("window_row_parts");
    const std::int64_t n = f.attr_int64("/summary", "n_steps");
    a.stop_after = n - n / 5;
    sim::run_case(MPI_COMM_WORLD, moys_case(0), a);
    mw::test::resume_to_end(moys_case(0), a);
    const auto h = output::H5File::open_read(MPI_COMM_WORLD, a.output);
    const auto hb = h.read_double("/window/blocks");
    REQUIRE(hb.size() == b.size());
    for (std::size_t q = 0; q < b.size(); ++q) {
        INFO("resumed block value " << q);
        CHECK((std::isnan(b[q]) ? std::isnan(hb[q]) : hb[q] == b[q]));
    }
    for (const std::string& name : scalars)
        for (const std::string& col : {name, name + "_sd"}) {
            INFO("resumed " << col);
            const double x = f.attr_double("/window", col);
            const double y = h.attr_double("/window", col);
            CHECK((std::isnan(x) ? std::isnan(y) : y == x));
        }
}
