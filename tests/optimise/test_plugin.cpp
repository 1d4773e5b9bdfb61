// PETSc is a plug-in (libmillwear_tao.so) loaded on demand: a program linked with mw::optimise
// does not map PETSc until a session started on_first_solve meets its first solve, which then
// loads the plug-in, starts PETSc and solves; the session finalises PETSc when it ends. One test
// case: PETSc cannot be started again in the same process after PetscFinalize. Run on 1 and 2
// ranks (the first solve starts PETSc collectively).
#include "millwear/core/error.hpp"
#include "millwear/optimise/solve.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "profiles.hpp"
#include <fstream>
#include <string>

using namespace mw;
using namespace mw::optimise;

namespace {

/// Whether a file whose path contains `what` is mapped into this process (/proc/self/maps).
bool mapped(const std::string& what) {
    std::ifstream maps("/proc/self/maps");
    std::string line;
    while (std::getline(maps, line))
        if (line.find(what) != std::string::npos) return true;
    return false;
}

} // namespace

TEST_CASE("PETSc is loaded at the first solve of an on_first_solve session", "[optimise]") {
    REQUIRE_FALSE(mapped("petsc")); // mw::optimise links no PETSc
    REQUIRE_FALSE(PetscSession::plugin_loaded());
    CHECK_FALSE(PetscSession::initialized());
    CHECK(tao_plugin_path().find("millwear_tao") != std::string::npos); // found, not loaded
    const auto p = test::lethabo_wave(0.05);
    const std::vector<Real> V(p.s.size() - 1, 1e-6);
    {
        PetscSession session(MPI_COMM_WORLD, "", PetscSession::Start::on_first_solve);
        CHECK(session.owns());
        CHECK_FALSE(PetscSession::initialized());
        {
            PetscSession nested(MPI_COMM_WORLD, "", PetscSession::Start::on_first_solve);
            CHECK_FALSE(nested.owns());
        }
        // bad input is refused before anything is loaded
        CHECK_THROWS_AS(solve_2d(p, std::vector<Real>(3, 0.0), Weights{}, 0.0), InputError);
        CHECK_FALSE(mapped("petsc"));
        CHECK_FALSE(mapped("millwear_tao"));

        const auto r = solve_2d(p, V, Weights{}, -1.0);
        CHECK(r.converged_reason.find("CONVERGED") != std::string::npos);
        CHECK(r.sum_V_removed > 0);
        CHECK(PetscSession::plugin_loaded());
        CHECK(PetscSession::initialized());
        CHECK(mapped("millwear_tao"));
        CHECK(mapped("libpetsc"));
        {
            PetscSession eager(MPI_COMM_WORLD, "-tao_max_it 5000"); // nested in the running one
            CHECK_FALSE(eager.owns());
        }
        // one solve's PETSc options reach TAO through the plug-in
        const auto one = solve_2d(p, V, Weights{}, -1.0, "-tao_max_it 1");
        CHECK(one.iterations <= 1);
        CHECK(r.iterations > 1);
    }
    CHECK_FALSE(PetscSession::initialized()); // finalised by the owning session
}
