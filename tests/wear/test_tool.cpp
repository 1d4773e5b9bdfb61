// `millwear wear` logic: CSV and HDF5 inputs, report, output CSV, bad input (1 and 2 ranks).
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener
#include "millwear/core/error.hpp"
#include "millwear/wear/tool.hpp"

#include <catch2/catch.hpp>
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
    a.heights_csv = "tool_nocol_heights.csv";
    CHECK_THROWS_WITH(wear::wear_tool(a, out), Catch::Contains("missing column"));
    a.heights_csv = "does_not_exist.csv";
    CHECK_THROWS_AS(wear::wear_tool(a, out), InputError);
    a.heights_csv = "tool_nocol_heights.csv";
    a.energy_h5 = "x.h5"; // both energy sources
    CHECK_THROWS_WITH(wear::wear_tool(a, out), Catch::Contains("exactly one"));
    a.energy_h5.clear();
    a.rate = 0; // neither rate nor target
    CHECK_THROWS_WITH(wear::wear_tool(a, out), Catch::Contains("target_area_fraction"));
}
