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

int Comm::ranks_on_host() const {
    MPI_Comm node = MPI_COMM_NULL;
    MPI_Comm_split_type(comm_, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
    int n = 1;
    MPI_Comm_size(node, &n);
    MPI_Comm_free(&node);
    return n;
}

std::string Comm::broadcast_string(const std::string& s, int root) const {
    const auto n = broadcast(static_cast<std::int64_t>(s.size()), root);
    std::string out = rank_ == root ? s : std::string(static_cast<std::size_t>(n), '\0');
    if (n > 0) MPI_Bcast(out.data(), static_cast<int>(n), MPI_CHAR, root, comm_);
    return out;
}

std::vector<std::string> Comm::all_gather_strings(const std::string& s) const {
    const std::vector<char> all = all_gatherv(std::span<const char>(s.data(), s.size()));
    const std::vector<int> counts = all_gather(static_cast<int>(s.size()));
    std::vector<std::string> out;
    std::size_t at = 0;
    for (const int c : counts) {
        out.emplace_back(all.data() + at, static_cast<std::size_t>(c));
        at += static_cast<std::size_t>(c);
    }
    return out;
}

std::int64_t global_count(const Comm& comm, std::size_t local) {
    return comm.sum(static_cast<std::int64_t>(local));
}

} // namespace mw::parallel
