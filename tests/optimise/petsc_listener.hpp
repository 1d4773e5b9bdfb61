#pragma once
// One PetscSession for a whole test run (include in exactly one .cpp of a test executable).
// PETSc 3.18 cannot re-register its TAO types after PetscFinalize, so PETSc is initialised once
// per process: when the Catch run starts (MPI is up) and finalised when it ends (before
// MPI_Finalize in tests/support/mpi_main.cpp).
#ifndef CATCH_CONFIG_EXTERNAL_INTERFACES
#error "define CATCH_CONFIG_EXTERNAL_INTERFACES before the first #include of the test file"
#endif
#include "millwear/optimise/solve.hpp"

#include <catch2/catch.hpp>

#include <memory>

namespace mw::test {

struct PetscListener : Catch::TestEventListenerBase {
    using TestEventListenerBase::TestEventListenerBase;
    void testRunStarting(Catch::TestRunInfo const&) override {
        session = std::make_unique<optimise::PetscSession>(MPI_COMM_WORLD);
    }
    void testRunEnded(Catch::TestRunStats const&) override { session.reset(); }
    std::unique_ptr<optimise::PetscSession> session;
};

} // namespace mw::test

using mw::test::PetscListener;
CATCH_REGISTER_LISTENER(PetscListener)
