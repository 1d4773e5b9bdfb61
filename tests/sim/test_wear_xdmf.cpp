// The ParaView series of a wear run (issue 27 item 5): OUT.wear.xdmf, one frame per wear profile
// of /wear/step_NNN, each the worn lifter with its facets' energies per m^2 and height loss. A
// tiny wear run of the Moys mill for 2 steps, as a slice (one axial cell, wear fraction target:
// time = step index) and in 3D (3 axial cells, a wear law with adaptive steps: time = service
// hours). Every DataItem of the XDMF file names a dataset of that shape, the energies are the
// step's cell energies over the cell's area, and the height loss is 0 in frame 0 and the grid's
// loss in frame 1.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (one session per test run)
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/output/xdmf.hpp"
#include "millwear/sim/run.hpp"

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
#include "profile_solver.hpp"
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

using namespace mw;
namespace fs = std::filesystem;

namespace {

io::CaseSpec tiny_case(int axial, bool law) {
    std::vector<io::Override> o{
        io::parse_override("charge.count=400"),
        io::parse_override("run.settle_revolutions=0.03"),
        io::parse_override("run.record_revolutions=0.03"),
        io::parse_override("wear.steps=2"),
        io::parse_override("lifters.axial_segments=" + std::to_string(axial)),
    };
    if (law) {
        for (const char* kv : {"wear.law.material=\"test steel\"", "wear.law.W=1e-12",
                               "wear.law.W_unit=\"m^3/J\"", "wear.max_depth_per_step=0.001"})
            o.push_back(io::parse_override(kv));
    } else {
        for (const char* kv :
             {"wear.target_area_fraction=0.2", "wear.a_impact=1.0", "wear.a_abrasion=0.1"})
            o.push_back(io::parse_override(kv));
    }
    return io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
}

struct Item {
    std::vector<hsize_t> dims;
    std::string file, path;
};

/// Every HDF DataItem of an XDMF text: its Dimensions, file and dataset.
std::vector<Item> hdf_items(const std::string& text) {
    const std::regex re("<DataItem Dimensions=\"([0-9 ]+)\"[^>]*Format=\"HDF\">([^:<]+):([^<]+)<");
    std::vector<Item> out;
    for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator();
         ++it) {
        Item x;
        std::istringstream ss((*it)[1].str());
        hsize_t d = 0;
        while (ss >> d) x.dims.push_back(d);
        x.file = (*it)[2].str();
        x.path = (*it)[3].str();
        out.push_back(x);
    }
    return out;
}

double triangle_area(const std::vector<double>& v, const std::vector<std::int64_t>& t,
                     std::size_t k) {
    double p[3][3];
    for (int c = 0; c < 3; ++c)
        for (int d = 0; d < 3; ++d) p[c][d] = v[3 * static_cast<std::size_t>(t[3 * k + c]) + d];
    const double a[3] = {p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
    const double b[3] = {p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
    const double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2],
                 z = a[0] * b[1] - a[1] * b[0];
    return 0.5 * std::sqrt(x * x + y * y + z * z);
}

void check_series(int axial, bool law) {
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    const std::string what = fmt::format("wear_xdmf_m{}_np{}", axial, size);
    INFO(what);
    sim::RunOptions opt;
    opt.progress = false;
    opt.solver = apps::solve_profile;
    opt.output = fs::current_path() / (what + ".h5");
    sim::run_case(MPI_COMM_WORLD, tiny_case(axial, law), opt);

    const fs::path xdmf = output::wear_xdmf_path(opt.output);
    REQUIRE(xdmf.filename() == what + ".wear.xdmf");
    REQUIRE(fs::exists(xdmf));
    std::ifstream in(xdmf);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CHECK(text.find("CollectionType=\"Temporal\"") != std::string::npos);

    const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    REQUIRE(f.attr_int64("/wear", "steps") == 2);
    // every DataItem resolves to a dataset of that shape in the result file
    const auto items = hdf_items(text);
    CHECK(items.size() == 3 * 5); // 3 frames x (triangles, vertices, 3 facet attributes)
    for (const Item& x : items) {
        INFO(x.path);
        CHECK(x.file == opt.output.filename().string());
        REQUIRE(f.exists(x.path));
        CHECK(f.dims(x.path) == x.dims);
    }
    // the collective reader finds the same frames
    const output::XdmfContent c = output::xdmf_content(f);
    REQUIRE(c.wear_frames.size() == 3);
    CHECK(c.wear_time_is_hours == law);
    CHECK(output::xdmf_wear_text(opt.output.filename().string(), c) == text);
    for (std::size_t k = 0; k < 3; ++k) {
        const std::string t = fmt::format("<Time Value=\"{:.17g}\"/>", c.wear_frames[k].time);
        CHECK(text.find(t) != std::string::npos);
        const double want =
            !law     ? static_cast<double>(k)
            : k == 0 ? 0.0
                     : f.attr_double(fmt::format("/wear/step_{:03}", k - 1), "service_hours");
        CHECK(c.wear_frames[k].time == want);
    }
    if (law) CHECK(c.wear_frames[2].time > c.wear_frames[1].time);

    const auto h0 = f.read_double("/wear/step_000/height");
    const auto h1 = f.read_double("/wear/step_001/height");
    const auto n1 = f.dims("/wear/step_000/height");
    REQUIRE(n1.size() == 2);
    const auto m = static_cast<std::size_t>(n1[1] - 1), n = static_cast<std::size_t>(n1[0] - 1);
    CHECK(m == static_cast<std::size_t>(axial));
    for (std::size_t k = 0; k < 3; ++k) {
        const std::string g = fmt::format("/wear/step_{:03}", k);
        const auto v = f.read_double(g + "/mesh/vertices");
        const auto tri = f.read_int64(g + "/mesh/triangles");
        const auto loss = f.read_double(g + "/facets/height_loss");
        const auto ie = f.read_double(g + "/facets/impact_energy_per_area");
        const auto ae = f.read_double(g + "/facets/abrasion_energy_per_area");
        const std::size_t F = loss.size();
        REQUIRE(F >= 2 * n * m);
        const auto h = f.read_double(g + "/height");
        const auto E = k < 2 ? f.read_double(g + "/impact_energy") : std::vector<double>{};
        const auto A = k < 2 ? f.read_double(g + "/abrasion_energy") : std::vector<double>{};
        double max_loss = 0;
        for (std::size_t t = 0; t < 2 * n * m; ++t) { // the top facets: cell t / 2
            const std::size_t cell = t / 2;
            // top vertex q is grid node q: its height is R - |(x, y)| of the stored profile
            double want = 0;
            for (int cnr = 0; cnr < 3; ++cnr) {
                const auto q = static_cast<std::size_t>(tri[3 * t + cnr]);
                REQUIRE(q < h.size());
                want += h0[q] - h[q];
            }
            want /= 3;
            CHECK(loss[t] == Approx(want).margin(1e-15));
            if (k == 0) CHECK(loss[t] == 0.0);
            if (k == 1) {
                double grid = 0;
                for (int cnr = 0; cnr < 3; ++cnr)
                    grid += h0[static_cast<std::size_t>(tri[3 * t + cnr])] -
                            h1[static_cast<std::size_t>(tri[3 * t + cnr])];
                CHECK(loss[t] == Approx(grid / 3).margin(1e-15));
            }
            max_loss = std::max(max_loss, loss[t]);
            const double area =
                triangle_area(v, tri, 2 * cell) + triangle_area(v, tri, 2 * cell + 1);
            if (k < 2) {
                CHECK(ie[t] == Approx(E[cell] / area).epsilon(1e-9));
                CHECK(ae[t] == Approx(A[cell] / area).epsilon(1e-9));
            } else { // no window ran on the profile after the last step
                CHECK(std::isnan(ie[t]));
                CHECK(std::isnan(ae[t]));
            }
        }
        if (k > 0) CHECK(max_loss > 1e-5); // the lifter wore: the check above is not 0 == 0
        // the top vertices are the profile: height R - rho at every grid node
        double R = 0;
        for (std::size_t q = 0; q < h.size(); ++q)
            R = std::max(R, std::hypot(v[3 * q], v[3 * q + 1]) + h[q]);
        for (std::size_t q = 0; q < h.size(); ++q)
            CHECK(std::hypot(v[3 * q], v[3 * q + 1]) + h[q] == Approx(R).epsilon(1e-12));
    }
}

} // namespace

TEST_CASE("the wear series of a slice: one frame per profile, time = step index", "[wear][xdmf]") {
    check_series(1, false);
}

TEST_CASE("the wear series in 3D: one frame per profile, time = hours of service", "[wear][xdmf]") {
    check_series(3, true);
}
