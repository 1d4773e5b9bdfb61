#include "millwear/parallel/comm.hpp"

#include <utility>

namespace mw::parallel {

Comm::Comm(MPI_Comm parent) {
    MPI_Comm_dup(parent, &comm_);
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
}

Comm::~Comm() {
    if (comm_ != MPI_COMM_NULL) {
        int finalized = 0;
        MPI_Finalized(&finalized);
        if (!finalized) MPI_Comm_free(&comm_);
    }
}

Comm::Comm(Comm&& o) noexcept
    : comm_(std::exchange(o.comm_, MPI_COMM_NULL))
    , rank_(o.rank_)
    , size_(o.size_) {}

Comm& Comm::operator=(Comm&& o) noexcept {
    if (this != &o) {
        if (comm_ != MPI_COMM_NULL) MPI_Comm_free(&comm_);
        comm_ = std::exchange(o.comm_, MPI_COMM_NULL);
        rank_ = o.rank_;
        size_ = o.size_;
    }
    return *this;
}

void Comm::barrier() const {
    MPI_Barrier(comm_);
}

std::int64_t global_count(const Comm& comm, std::size_t local) {
    return comm.sum(static_cast<std::int64_t>(local));
}

} // namespace mw::parallel
