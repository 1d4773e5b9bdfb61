#pragma once
// Element-wise sums over the ranks of the result and window reductions (collective).
#include "millwear/core/types.hpp"

#include <mpi.h>

#include <cstdint>
#include <vector>

namespace mw::sim {

inline void sum_all(MPI_Comm comm, std::vector<Real>& v) {
    if (!v.empty())
        MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_DOUBLE, MPI_SUM,
                      comm);
}
inline void sum_all(MPI_Comm comm, std::vector<std::int64_t>& v) {
    if (!v.empty())
        MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_INT64_T, MPI_SUM,
                      comm);
}

} // namespace mw::sim
