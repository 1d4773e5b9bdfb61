#pragma once
// The wear cycle's profile update on PETSc/TAO (see profile_solver.cpp).
#include "millwear/sim/wear_cycle.hpp"

#include <string>

namespace mw::apps {

/// PETSc options of a case's [wear.objective]: tao_options, then every [wear.objective.tao] key
/// as "-key value".
std::string tao_options_of(const io::ObjectiveSpec& o);

/// 2D (one axial cell) or 3D S^2 minimisation of docs/physics.md §7. Needs a live PetscSession.
sim::WearOutcome solve_profile(const sim::WearProblem& p);

} // namespace mw::apps
