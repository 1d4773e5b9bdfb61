// `millwear wear` logic: CSV and HDF5 inputs, report, output CSV, bad input (1 and 2 ranks).
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener
#include "millwear/core/error.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/wear/tool.hpp"

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <hdf5.h>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
#include "../optimise/profiles.hpp"
#include "mpi_world.hpp"
#include <fstream>
#include <sstream>

using namespace mw;

namespace {

using mw::test::world_rank;

/// Rank 0 writes `text` to `file`; everyone waits.
void write_file(const std::string& file, const std::string& text) {
    if (world_rank() == 0) std::ofstream(file) << text;
    MPI_Barrier(MPI_COMM_WORLD);
}

std::vector<std::vector<Real>> read_rows(const std::string& file, std::string& header) {
    std::ifstream in(file);
    std::getline(in, header);
    std::vector<std::vector<Real>> rows;
    std::string line;
    while (std::getline(in, line)) {
        std::vector<Real> r;
        std::stringstream ss(line);
        std::string tok;
        while (std::getline(ss, tok, ',')) r.push_back(std::stod(tok));
        rows.push_back(r);
    }
    return rows;
}

void write_h5(const std::string& file, const std::vector<Real>& s, const std::vector<Real>& z,
              const std::vector<Real>& ei, const std::vector<Real>& ea) {
    if (world_rank() == 0) {
        const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
        const hid_t g = H5Gcreate2(f, "/cells", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        auto put = [&](const char* name, const std::vector<Real>& v, std::vector<hsize_t> dims) {
            const hid_t sp = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
            const hid_t d =
                H5Dcreate2(f, name, H5T_NATIVE_DOUBLE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
            H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
            H5Dclose(d);
            H5Sclose(sp);
        };
        const hsize_t n = s.size() - 1, m = z.size() - 1;
        put("/cells/s_nodes", s, {s.size()});
        put("/cells/z_nodes", z, {z.size()});
        put("/cells/impact_energy", ei, {n, m});
        put("/cells/abrasion_energy", ea, {n, m});
        H5Gclose(g);
        H5Fclose(f);
    }
    MPI_Barrier(MPI_COMM_WORLD);
}

} // namespace

TEST_CASE("wear tool, 2D: thesis cm table and energy CSV in, new heights out", "[wear][tool]") {
    const auto p = test::lethabo_wave(0.05);
    std::string heights = "# Lethabo wave\ns_cm,h_cm\n", energy = "impact,abrasion\n";
    for (std::size_t i = 0; i < p.s.size(); ++i)
        heights += std::to_string(100 * p.s[i]) + "," + std::to_string(100 * p.y[i]) + "\n";
    for (std::size_t i = 0; i + 1 < p.s.size(); ++i)
        energy += std::to_string(50.0 + 5 * static_cast<Real>(i % 3)) + "," +
                  std::to_string(200.0 - 4 * static_cast<Real>(i)) + "\n";
    write_file("tool2d_heights.csv", heights);
    write_file("tool2d_energy.csv", energy);
    wear::WearToolArgs a;
    a.heights_csv = "tool2d_heights.csv";
    a.energy_csv = "tool2d_energy.csv";
    a.output_csv = "tool2d_out.csv";
    a.length_L = 0.05;
    a.rate = 2e-8; // m^3/J: about 3 mm of wear, the regime of the thesis steps
    std::ostringstream report;
    CHECK(wear::wear_tool(a, report) == 0);
    MPI_Barrier(MPI_COMM_WORLD);
    if (world_rank() != 0) return;
    INFO(report.str());
    CHECK(report.str().find("S^2 =") != std::string::npos);
    CHECK(report.str().find("sum V = ") != std::string::npos);
    std::string header;
    const auto rows = read_rows("tool2d_out.csv", header);
    CHECK(header == "s,y_old,y_new");
    REQUIRE(rows.size() == p.s.size());
    // Predicted volume: sum W (E_i + 0.1 E_a); removed: trapezoid area between profiles times L.
    Real sumV = 0, removed = 0;
    for (std::size_t i = 0; i + 1 < p.s.size(); ++i) {
        sumV += 2e-8 *
                ((50.0 + 5 * static_cast<Real>(i % 3)) + 0.1 * (200.0 - 4 * static_cast<Real>(i)));
        removed += 0.5 * ((rows[i][1] - rows[i][2]) + (rows[i + 1][1] - rows[i + 1][2])) *
                   (rows[i + 1][0] - rows[i][0]) * 0.05;
    }
    for (const auto& r : rows) CHECK(r[2] <= r[1] + 1e-12);
    CHECK(removed == Approx(sumV).epsilon(0.01));
}

TEST_CASE("wear tool, 3D: HDF5 energy map, calibrated rate, distributed enforced solve",
          "[wear][tool][mpi]") {
    const auto p = test::coarse_wave(0.05);
    const int m = 5;
    const auto g = test::grid_from(p, m, 0.04);
    const std::size_t n = p.s.size() - 1;
    std::vector<Real> ei(n * m), ea(n * m);
    for (std::size_t i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            ei[i * m + j] = 10.0 * (2.0 - static_cast<Real>(i) / n) * (1 + 0.1 * j);
            ea[i * m + j] = 40.0;
        }
    write_h5("tool3d.h5", g.s_nodes, g.z_nodes, ei, ea);
    std::ostringstream h;
    h.precision(17);
    h << "s,z,y\n";
    for (std::size_t j = 0; j < g.z_nodes.size(); ++j) // any row order is accepted
        for (std::size_t i = 0; i < g.s_nodes.size(); ++i)
            h << g.s_nodes[i] << "," << g.z_nodes[j] << "," << g.y[i * (m + 1) + j] << "\n";
    write_file("tool3d_heights.csv", h.str());
    wear::WearToolArgs a;
    a.heights_csv = "tool3d_heights.csv";
    a.energy_h5 = "tool3d.h5";
    a.output_csv = "tool3d_out.csv";
    a.target_area_fraction = 0.2;
    a.steps = 4;
    std::ostringstream report;
    CHECK(wear::wear_tool(a, report) == 0);
    MPI_Barrier(MPI_COMM_WORLD);
    if (world_rank() != 0) return;
    INFO(report.str());
    CHECK(report.str().find("calibrated rate") != std::string::npos);
    std::string header;
    const auto rows = read_rows("tool3d_out.csv", header);
    CHECK(header == "s,z,y_old,y_new");
    REQUIRE(rows.size() == g.y.size());
    // One step of four removes 5 % of the grid volume.
    Real v_old = 0, v_new = 0;
    const std::size_t m1 = m + 1;
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < static_cast<std::size_t>(m); ++j) {
            const Real area = (g.s_nodes[i + 1] - g.s_nodes[i]) * (g.z_nodes[j + 1] - g.z_nodes[j]);
            for (auto k : {i * m1 + j, (i + 1) * m1 + j, (i + 1) * m1 + j + 1, i * m1 + j + 1}) {
                v_old += 0.25 * area * rows[k][2];
                v_new += 0.25 * area * rows[k][3];
            }
        }
    CHECK(1 - v_new / v_old == Approx(0.05).epsilon(0.03)); // sum V' = sum V to 1.5 % here
}

TEST_CASE("wear tool: bad input names file, column and line", "[wear][tool]") {
    write_file("tool_bad_heights.csv", "s,y\n0,0.01\n0.01,abc\n");
    write_file("tool_ok_energy.csv", "impact,abrasion\n1,2\n");
    write_file("tool_nocol_heights.csv", "s,h\n0,0.01\n0.01,0.02\n");
    wear::WearToolArgs a;
    a.energy_csv = "tool_ok_energy.csv";
    a.output_csv = "tool_bad_out.csv";
    a.length_L = 0.05;
    a.rate = 1e-9;
    std::ostringstream out;
    a.heights_csv = "tool_bad_heights.csv";
    CHECK_THROWS_WITH(wear::wear_tool(a, out),
                      Catch::Contains("tool_bad_heights.csv:3") && Catch::Contains("y"));
    a.heights_csv = "tool_nocol_heights.csv"; // "h" without a unit
    CHECK_THROWS_WITH(wear::wear_tool(a, out),
                      Catch::Contains("tool_nocol_heights.csv:1: h: unknown column") &&
                          Catch::Contains("s_mm,h_mm"));
    a.heights_csv = "does_not_exist.csv";
    CHECK_THROWS_AS(wear::wear_tool(a, out), InputError);
    a.heights_csv = "tool_nocol_heights.csv";
    a.energy_h5 = "x.h5"; // both energy sources
    CHECK_THROWS_WITH(wear::wear_tool(a, out), Catch::Contains("exactly one"));
    a.energy_h5.clear();
    a.rate = 0; // neither rate nor target
    CHECK_THROWS_WITH(wear::wear_tool(a, out), Catch::Contains("target_area_fraction"));
}

TEST_CASE("wear tool output is a case's lifter profile, and a case's profile is its input",
          "[wear][tool][profile]") {
    // A lifters.profile as the cases write them (mm), read by the tool...
    const auto p = test::lethabo_wave(0.05);
    std::string heights = "# a case's profile\nh_mm,s_mm\n", energy = "impact,abrasion\n";
    for (std::size_t i = 0; i < p.s.size(); ++i)
        heights += fmt::format("{},{}\n", 1000 * p.y[i], 1000 * p.s[i]); // either column order
    for (std::size_t i = 0; i + 1 < p.s.size(); ++i) energy += fmt::format("{},{}\n", 60.0, 150.0);
    write_file("roundtrip_profile.csv", heights);
    write_file("roundtrip_energy.csv", energy);
    wear::WearToolArgs a;
    a.heights_csv = "roundtrip_profile.csv";
    a.energy_csv = "roundtrip_energy.csv";
    a.output_csv = "roundtrip_worn.csv";
    a.length_L = 0.05;
    a.rate = 2e-8;
    std::ostringstream report;
    REQUIRE(wear::wear_tool(a, report) == 0);
    MPI_Barrier(MPI_COMM_WORLD);
    // ... and its output, read as lifters.profile: the new heights y_new at the same s.
    std::string header;
    const auto rows = read_rows("roundtrip_worn.csv", header);
    REQUIRE(header == "s,y_old,y_new");
    const liner::Profile worn = liner::read_profile_csv("roundtrip_worn.csv");
    REQUIRE(worn.s.size() == p.s.size());
    Real lost = 0;
    for (std::size_t i = 0; i < p.s.size(); ++i) {
        CHECK(worn.s[i] == Approx(p.s[i]).margin(1e-12));
        CHECK(worn.h[i] == rows[i][2]);
        CHECK(rows[i][1] == Approx(p.y[i]).margin(1e-12)); // the mm profile came in as metres
        lost += rows[i][1] - rows[i][2];
    }
    CHECK(lost > 1e-4); // it did wear
    // The worn profile is the next step's input.
    a.heights_csv = "roundtrip_worn.csv";
    a.output_csv = "roundtrip_worn2.csv";
    REQUIRE(wear::wear_tool(a, report) == 0);
    MPI_Barrier(MPI_COMM_WORLD);
    const liner::Profile worn2 = liner::read_profile_csv("roundtrip_worn2.csv");
    for (std::size_t i = 0; i < p.s.size(); ++i) CHECK(worn2.h[i] <= worn.h[i] + 1e-12);
    MPI_Barrier(MPI_COMM_WORLD);
}

TEST_CASE("wear tool 3D output is a case's lifters.height_grid, and a height grid its input",
          "[wear][tool][profile][mpi]") {
    const auto p = test::coarse_wave(0.05);
    const int m = 4;
    const auto g = test::grid_from(p, m, 0.04);
    const std::size_t n = p.s.size() - 1, m1 = m + 1;
    // the matrix layout of lifters.height_grid, in mm
    std::string heights = "s_mm";
    for (Real z : g.z_nodes) heights += fmt::format(",{}", 1000 * z);
    heights += "\n";
    for (std::size_t i = 0; i <= n; ++i) {
        heights += fmt::format("{}", 1000 * g.s_nodes[i]);
        for (std::size_t j = 0; j < m1; ++j) heights += fmt::format(",{}", 1000 * g.y[i * m1 + j]);
        heights += "\n";
    }
    std::string energy = "impact,abrasion\n";
    for (std::size_t k = 0; k < n * m; ++k) energy += "30,80\n";
    write_file("roundtrip3d_grid.csv", heights);
    write_file("roundtrip3d_energy.csv", energy);
    wear::WearToolArgs a;
    a.heights_csv = "roundtrip3d_grid.csv";
    a.energy_csv = "roundtrip3d_energy.csv";
    a.output_csv = "roundtrip3d_worn.csv";
    a.rate = 1e-8;
    std::ostringstream report;
    REQUIRE(wear::wear_tool(a, report) == 0);
    MPI_Barrier(MPI_COMM_WORLD);
    std::string header;
    const auto rows = read_rows("roundtrip3d_worn.csv", header);
    REQUIRE(header == "s,z,y_old,y_new");
    REQUIRE(liner::is_height_table_csv("roundtrip3d_worn.csv"));
    const liner::HeightTable t = liner::read_height_table_csv("roundtrip3d_worn.csv");
    REQUIRE(t.s.size() == n + 1);
    REQUIRE(t.z.size() == m1);
    for (const auto& r : rows) {
        const auto i = static_cast<std::size_t>(
            std::find_if(t.s.begin(), t.s.end(), [&](Real v) { return v == r[0]; }) - t.s.begin());
        const auto j = static_cast<std::size_t>(
            std::find_if(t.z.begin(), t.z.end(), [&](Real v) { return v == r[1]; }) - t.z.begin());
        REQUIRE(i <= n);
        REQUIRE(j < m1);
        CHECK(t.h[i * m1 + j] == r[3]);
        CHECK(r[2] == Approx(g.y[i * m1 + j]).margin(1e-12));
    }
    // and as the next step's input
    a.heights_csv = "roundtrip3d_worn.csv";
    a.output_csv = "roundtrip3d_worn2.csv";
    REQUIRE(wear::wear_tool(a, report) == 0);
    MPI_Barrier(MPI_COMM_WORLD);
}
