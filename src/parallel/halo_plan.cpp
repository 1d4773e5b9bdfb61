#include "millwear/parallel/halo_plan.hpp"

#include <fmt/format.h>

#include <utility>

namespace mw::parallel {

namespace {
constexpr int tag_forward = 101;
constexpr int tag_reverse = 102;
} // namespace

HaloPlan::HaloPlan(std::shared_ptr<const Comm> comm,
                   const std::vector<std::vector<LocalIndex>>& send_to, std::size_t n_owned,
                   std::size_t bytes_per_particle_forward)
    : comm_(std::move(comm))
    , n_owned_(n_owned)
    , bytes_fwd_(bytes_per_particle_forward) {
    const int p = comm_->size();
    if (send_to.size() != static_cast<std::size_t>(p))
        throw std::logic_error("HaloPlan: send_to needs one list per rank");
    if (!send_to[static_cast<std::size_t>(comm_->rank())].empty())
        throw std::logic_error("HaloPlan: a rank cannot send ghosts to itself");
    std::vector<std::int64_t> send_count(static_cast<std::size_t>(p)),
        recv_count(static_cast<std::size_t>(p));
    for (int r = 0; r < p; ++r) {
        const auto& list = send_to[static_cast<std::size_t>(r)];
        for (LocalIndex i : list)
            if (i < 0 || static_cast<std::size_t>(i) >= n_owned)
                throw std::logic_error(fmt::format("HaloPlan: send index {} not owned", i));
        send_count[static_cast<std::size_t>(r)] = static_cast<std::int64_t>(list.size());
        if (!list.empty()) send_peers_.push_back({r, send_index_.size(), list.size()});
        send_index_.insert(send_index_.end(), list.begin(), list.end());
    }
    MPI_Alltoall(send_count.data(), 1, MPI_INT64_T, recv_count.data(), 1, MPI_INT64_T,
                 comm_->get());
    for (int r = 0; r < p; ++r) {
        const auto c = static_cast<std::size_t>(recv_count[static_cast<std::size_t>(r)]);
        if (c > 0) recv_peers_.push_back({r, recv_total_, c});
        recv_total_ += c;
    }
}

void HaloPlan::check_size(std::size_t n) const {
    if (n != n_owned_ + recv_total_)
        throw std::logic_error(fmt::format(
            "HaloPlan: field has {} entries, the plan needs n_owned + n_ghost = {} + {}", n,
            n_owned_, recv_total_));
}

void HaloPlan::forward_bytes(std::byte* data, std::size_t elem_bytes) const {
    buf_.resize(send_index_.size() * elem_bytes);
    for (std::size_t k = 0; k < send_index_.size(); ++k)
        std::memcpy(buf_.data() + k * elem_bytes,
                    data + static_cast<std::size_t>(send_index_[k]) * elem_bytes, elem_bytes);
    requests_.resize(send_peers_.size() + recv_peers_.size());
    std::size_t q = 0;
    std::byte* ghosts = data + n_owned_ * elem_bytes;
    for (const Peer& r : recv_peers_)
        MPI_Irecv(ghosts + r.offset * elem_bytes, static_cast<int>(r.count * elem_bytes), MPI_BYTE,
                  r.rank, tag_forward, comm_->get(), &requests_[q++]);
    for (const Peer& s : send_peers_)
        MPI_Isend(buf_.data() + s.offset * elem_bytes, static_cast<int>(s.count * elem_bytes),
                  MPI_BYTE, s.rank, tag_forward, comm_->get(), &requests_[q++]);
    MPI_Waitall(static_cast<int>(q), requests_.data(), MPI_STATUSES_IGNORE);
}

const std::vector<std::byte>& HaloPlan::reverse_bytes(const std::byte* data,
                                                      std::size_t elem_bytes) const {
    buf_.resize(send_index_.size() * elem_bytes);
    requests_.resize(send_peers_.size() + recv_peers_.size());
    std::size_t q = 0;
    const std::byte* ghosts = data + n_owned_ * elem_bytes;
    // The roles swap: contributions come back from the ranks we sent ghosts to.
    for (const Peer& s : send_peers_)
        MPI_Irecv(buf_.data() + s.offset * elem_bytes, static_cast<int>(s.count * elem_bytes),
                  MPI_BYTE, s.rank, tag_reverse, comm_->get(), &requests_[q++]);
    for (const Peer& r : recv_peers_)
        MPI_Isend(ghosts + r.offset * elem_bytes, static_cast<int>(r.count * elem_bytes), MPI_BYTE,
                  r.rank, tag_reverse, comm_->get(), &requests_[q++]);
    MPI_Waitall(static_cast<int>(q), requests_.data(), MPI_STATUSES_IGNORE);
    return buf_;
}

void HaloPlan::forward(ParticleStore& s) const {
    if (s.n_owned != n_owned_)
        throw std::logic_error("HaloPlan::forward: store changed since the plan was built");
    for_each_field(s, [this](const char*, auto& f, Sync sync) {
        if (sync == Sync::every_step) forward(f);
    });
}

void HaloPlan::forward_all(ParticleStore& s) const {
    if (s.n_owned != n_owned_)
        throw std::logic_error("HaloPlan::forward_all: store changed since the plan was built");
    for_each_field(s, [this](const char*, auto& f, Sync sync) {
        if (sync == Sync::every_step || sync == Sync::on_ghost_create) forward(f);
    });
}

void HaloPlan::reverse(ParticleStore& s) const {
    if (s.n_owned != n_owned_)
        throw std::logic_error("HaloPlan::reverse: store changed since the plan was built");
    for_each_field(s, [this](const char*, auto& f, Sync sync) {
        if (sync != Sync::reverse_sum) return;
        reverse_add(f);
        const detail::FieldBytes b = detail::field_bytes(f);
        std::memset(b.data + n_owned_ * b.elem_bytes, 0, recv_total_ * b.elem_bytes);
    });
}

} // namespace mw::parallel
