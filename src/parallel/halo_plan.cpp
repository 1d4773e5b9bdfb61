#include "millwear/parallel/halo_plan.hpp"

#include <fmt/format.h>

#include <cstring>
#include <utility>

namespace mw::parallel {

namespace {
constexpr int tag_forward = 101;
constexpr int tag_reverse = 102;

/// memcpy of one field entry: the usual sizes (a Vec3, a double, an index) with a constant size,
/// which the compiler turns into a few moves instead of a libc call per particle and field.
inline void copy_entry(std::byte* to, const std::byte* from, std::size_t n) noexcept {
    switch (n) {
    case 24:
        std::memcpy(to, from, 24);
        break;
    case 8:
        std::memcpy(to, from, 8);
        break;
    case 4:
        std::memcpy(to, from, 4);
        break;
    case 1:
        std::memcpy(to, from, 1);
        break;
    default:
        std::memcpy(to, from, n);
    }
}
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
        copy_entry(buf_.data() + k * elem_bytes,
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

void HaloPlan::exchange_packed(const std::vector<std::byte>& out, std::vector<std::byte>& in,
                               std::size_t bytes, bool reverse) const {
    // forward: out holds the send list, in receives the ghost blocks; reverse: the opposite.
    const auto& to = reverse ? recv_peers_ : send_peers_;
    const auto& from = reverse ? send_peers_ : recv_peers_;
    const int tag = reverse ? tag_reverse : tag_forward;
    requests_.resize(send_peers_.size() + recv_peers_.size());
    std::size_t q = 0;
    for (const Peer& r : from)
        MPI_Irecv(in.data() + r.offset * bytes, static_cast<int>(r.count * bytes), MPI_BYTE, r.rank,
                  tag, comm_->get(), &requests_[q++]);
    for (const Peer& t : to)
        MPI_Isend(out.data() + t.offset * bytes, static_cast<int>(t.count * bytes), MPI_BYTE,
                  t.rank, tag, comm_->get(), &requests_[q++]);
    MPI_Waitall(static_cast<int>(q), requests_.data(), MPI_STATUSES_IGNORE);
}

void HaloPlan::forward_where(ParticleStore& s, bool with_ghost_create) const {
    if (s.n_owned != n_owned_)
        throw std::logic_error("HaloPlan::forward: store changed since the plan was built");
    // All selected fields of one particle travel together: one message per peer and call.
    std::vector<detail::FieldBytes> fs;
    std::size_t bytes = 0;
    for_each_field(s, [&](const char*, auto& f, Sync sync) {
        if (sync == Sync::every_step || (with_ghost_create && sync == Sync::on_ghost_create)) {
            check_size(f.size());
            fs.push_back(detail::field_bytes(f));
            bytes += fs.back().elem_bytes;
        }
    });
    buf_.resize(send_index_.size() * bytes);
    std::byte* w = buf_.data();
    for (const LocalIndex i : send_index_)
        for (const auto& f : fs) {
            copy_entry(w, f.data + static_cast<std::size_t>(i) * f.elem_bytes, f.elem_bytes);
            w += f.elem_bytes;
        }
    rbuf_.resize(recv_total_ * bytes);
    exchange_packed(buf_, rbuf_, bytes, false);
    const std::byte* r = rbuf_.data();
    for (std::size_t g = n_owned_; g < n_owned_ + recv_total_; ++g)
        for (const auto& f : fs) {
            copy_entry(f.data + g * f.elem_bytes, r, f.elem_bytes);
            r += f.elem_bytes;
        }
}

void HaloPlan::forward(ParticleStore& s) const {
    forward_where(s, false);
}

void HaloPlan::forward_all(ParticleStore& s) const {
    forward_where(s, true);
}

void HaloPlan::reverse(ParticleStore& s) const {
    if (s.n_owned != n_owned_)
        throw std::logic_error("HaloPlan::reverse: store changed since the plan was built");
    // Pack the ghost entries of all reverse_sum fields, one message per peer.
    std::vector<detail::FieldBytes> fs;
    std::size_t bytes = 0;
    for_each_field(s, [&](const char*, auto& f, Sync sync) {
        if (sync != Sync::reverse_sum) return;
        check_size(f.size());
        fs.push_back(detail::field_bytes(f));
        bytes += fs.back().elem_bytes;
    });
    rbuf_.resize(recv_total_ * bytes);
    std::byte* w = rbuf_.data();
    for (std::size_t g = n_owned_; g < n_owned_ + recv_total_; ++g)
        for (const auto& f : fs) {
            copy_entry(w, f.data + g * f.elem_bytes, f.elem_bytes);
            w += f.elem_bytes;
        }
    buf_.resize(send_index_.size() * bytes);
    exchange_packed(rbuf_, buf_, bytes, true);
    // Add into the owners in send-list (rank) order, field by field with its type; zero ghosts.
    std::size_t off = 0;
    for_each_field(s, [&](const char*, auto& f, Sync sync) {
        if (sync != Sync::reverse_sum) return;
        using F = std::remove_reference_t<decltype(f)>;
        if constexpr (std::is_same_v<F, Field3>) {
            add_packed(f.raw().data(), 3, off, bytes);
        } else {
            static_assert(std::is_arithmetic_v<typename F::value_type>,
                          "reverse_sum fields must be arithmetic");
            add_packed(f.data(), 1, off, bytes);
        }
        const detail::FieldBytes b = detail::field_bytes(f);
        off += b.elem_bytes;
        std::memset(b.data + n_owned_ * b.elem_bytes, 0, recv_total_ * b.elem_bytes);
    });
}

} // namespace mw::parallel
