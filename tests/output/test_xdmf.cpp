// XDMF: content found from the file, the XML written atomically next to the HDF5 file.
// tests/output/check_xdmf.py (run after this test by ctest) parses the XML and checks every
// DataItem against the HDF5 datasets it names.
#include "millwear/core/error.hpp"
#include "millwear/output/particles.hpp"
#include "millwear/output/xdmf.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include <filesystem>
#include <fstream>
#include <span>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using mw::GlobalId;
using mw::output::H5File;

TEST_CASE("XDMF for balls and a lifter surface with facet energies", "[output][xdmf]") {
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    const fs::path h5 = "xdmf_case.h5";
    const fs::path xmf = "xdmf_case.xdmf";
    const std::int64_t n = 50;
    std::vector<GlobalId> ids;
    std::vector<double> pos, vel, rad;
    for (GlobalId k = rank; k < n; k += size) {
        ids.push_back(k);
        const double a = 0.1 * static_cast<double>(k);
        pos.insert(pos.end(),
                   {0.2 * std::cos(a), 0.2 * std::sin(a), 0.001 * static_cast<double>(k)});
        vel.insert(vel.end(), {-std::sin(a), std::cos(a), 0.0});
        rad.push_back(0.005 + 0.0001 * static_cast<double>(k));
    }
    // a lifter face: 2 x 3 grid of vertices, 4 triangles
    const std::vector<double> verts{0, 0.27, 0,    0.01, 0.27, 0,    0.02, 0.27, 0,
                                    0, 0.27, 0.02, 0.01, 0.27, 0.02, 0.02, 0.27, 0.02};
    const std::vector<std::int64_t> tris{0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4};
    const std::vector<double> impact{1.0, 2.0, 3.0, 4.0}, abrasion{0.1, 0.2, 0.3, 0.4};
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, h5);
        const std::vector<double> omega(pos.size(), 0.5);
        const mw::output::ParticleRows rows{ids, pos, vel, omega, rad, n};
        mw::output::write_final_state(f, rows, 1.5);
        f.write("/mesh/vertices", verts, {6, 3}, "m");
        f.write("/mesh/triangles", tris, {4, 3});
        f.write("/facets/impact_energy", impact, {4}, "J");
        f.write("/facets/abrasion_energy", std::span(abrasion).first(3), {3}, "J"); // left out
        const auto c = mw::output::xdmf_content(f);
        CHECK(c.n_particles == n);
        CHECK(c.radius);
        CHECK(c.velocity);
        CHECK(c.angular_velocity);
        CHECK(c.id);
        CHECK(c.time == 1.5);
        CHECK(c.n_vertices == 6);
        CHECK(c.n_triangles == 4);
        CHECK(c.impact_energy);
        CHECK_FALSE(c.abrasion_energy);
        f.write("/facets/abrasion_energy", abrasion, {4}, "J"); // replaces the short one
        // per m^2 (each triangle of the 1 cm x 2 cm strips has 1e-4 m^2)
        std::vector<double> ia(4), aa(4);
        for (std::size_t k = 0; k < 4; ++k) {
            ia[k] = impact[k] / 1e-4;
            aa[k] = abrasion[k] / 1e-4;
        }
        f.write("/facets/impact_energy_per_area", ia, {4}, "J/m^2");
        f.write("/facets/abrasion_energy_per_area", aa, {4}, "J/m^2");
        mw::output::TrajectoryWriter traj(f, n);
        for (int t = 0; t < 3; ++t) traj.append(rows, 0.1 * t);
        CHECK(traj.frames() == 3);
        f.commit();
    }
    H5File r = H5File::open_read(MPI_COMM_WORLD, h5);
    const auto c = mw::output::xdmf_content(r);
    if (rank == 0) {
        mw::output::write_xdmf(xmf, h5, c);
        CHECK_FALSE(fs::exists("xdmf_case.xdmf.tmp"));
        std::ifstream in(xmf);
        std::stringstream ss;
        ss << in.rdbuf();
        const std::string text = ss.str();
        CHECK(text.find("TopologyType=\"Polyvertex\" NumberOfElements=\"50\"") !=
              std::string::npos);
        CHECK(text.find("xdmf_case.h5:/particles/final/position") != std::string::npos);
        CHECK(c.id_is_row); // the ids are the Polyvertex connectivity
        CHECK(text.find("NodesPerElement=\"1\">\n        <DataItem Dimensions=\"50\" "
                        "NumberType=\"Int\" Precision=\"8\" "
                        "Format=\"HDF\">xdmf_case.h5:/particles/final/id") != std::string::npos);
        CHECK(text.find("TopologyType=\"Triangle\" NumberOfElements=\"4\"") != std::string::npos);
        CHECK(text.find("Name=\"impact_energy\" AttributeType=\"Scalar\" Center=\"Cell\"") !=
              std::string::npos);
        CHECK(text.find("xdmf_case.h5:/facets/abrasion_energy") != std::string::npos);
        CHECK(c.impact_energy_per_area);
        CHECK(c.abrasion_energy_per_area);
        // the per-m^2 energies come first: ParaView colours the lifters by the first scalar
        const auto per_area = text.find("Name=\"impact_energy_per_area\" AttributeType=\"Scalar\"");
        CHECK(per_area != std::string::npos);
        CHECK(per_area < text.find("Name=\"impact_energy\""));
        CHECK(text.find("Dimensions=\"50 3\" NumberType=\"Float\"") != std::string::npos);
        CHECK(text.find("<Time Value=\"1.5\"/>") != std::string::npos);
        // the trajectory as a temporal collection of hyperslabs
        REQUIRE(c.frame_times.size() == 3);
        CHECK(c.frame_velocity);
        CHECK(c.frame_angular_velocity);
        mw::output::write_xdmf_trajectory("xdmf_case_trajectory.xdmf", h5, c);
        const std::string traj = mw::output::xdmf_trajectory_text("xdmf_case.h5", c);
        CHECK(traj.find("CollectionType=\"Temporal\"") != std::string::npos);
        CHECK(traj.find("<DataItem Dimensions=\"3 3\" Format=\"XML\">2 0 0 1 1 1 1 50 3") !=
              std::string::npos);
        mw::output::XdmfContent no_frames = c;
        no_frames.frame_times.clear();
        CHECK_THROWS_AS(mw::output::write_xdmf_trajectory("x.xdmf", h5, no_frames), mw::RunFailure);
        // without a mesh: no lifter grid
        mw::output::XdmfContent balls_only = c;
        balls_only.n_vertices = 0;
        CHECK(mw::output::xdmf_text("a.h5", balls_only).find("Triangle") == std::string::npos);
    }
    MPI_Barrier(MPI_COMM_WORLD);
}
