#pragma once
/// \file
/// Umbrella header of the `parallel` module.
#include "millwear/parallel/comm.hpp"
#include "millwear/parallel/halo_plan.hpp"
#include "millwear/parallel/slab_decomposition.hpp"
