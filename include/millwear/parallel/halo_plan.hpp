#pragma once
/// \file
/// Ghost exchange as a reusable plan: built by SlabDecomposition::build_halo() when neighbour
/// lists are rebuilt, then applied every step to fields according to their Sync policy.
/// Ghosts received from rank r occupy one contiguous block after n_owned, blocks in rank order;
/// within a block they follow the sender's owned order. Exchanges are point-to-point with the
/// ranks that actually share ghosts (no all-to-all per step). A plan reuses internal buffers:
/// apply it from one thread at a time.
#include "millwear/core/types.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/parallel/field_bytes.hpp"
#include "millwear/particles/store.hpp"

#include <mpi.h>

#include <cstddef>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <type_traits>
#include <vector>

namespace mw::parallel {

class HaloPlan {
public:
    /// An empty plan (no ghosts, no communication).
    HaloPlan() = default;
    /// \param comm     communicator shared with the decomposition that built the plan
    /// \param send_to  for every rank r (size() entries), the owned local indices whose copies r
    ///                 keeps as ghosts, ascending; send_to[own rank] must be empty
    /// \param n_owned  number of owned particles on this rank when the plan is built
    /// \param bytes_per_particle_forward  bytes of all every_step fields of one particle
    /// Collective over comm (exchanges the counts once).
    HaloPlan(std::shared_ptr<const Comm> comm, const std::vector<std::vector<LocalIndex>>& send_to,
             std::size_t n_owned, std::size_t bytes_per_particle_forward);

    /// Number of ghosts this rank receives (appended after n_owned).
    std::size_t n_ghost() const noexcept { return recv_total_; }
    /// Number of owned particles copied to other ranks (with multiplicity).
    std::size_t n_sent() const noexcept { return send_index_.size(); }
    std::size_t n_owned() const noexcept { return n_owned_; }
    /// Bytes this rank sends in one forward(ParticleStore&) (every_step fields): the halo volume.
    std::size_t bytes_per_forward() const noexcept { return send_index_.size() * bytes_fwd_; }

    /// Owner -> ghost copy of every every_step field (positions, velocities, spins), all fields of
    /// a particle in one message per peer.
    void forward(ParticleStore& s) const;
    /// Ghost -> owner sum of every reverse_sum field (forces, torques, energies): owner entries
    /// gain the ghost contributions, then the ghost entries are set to zero.
    void reverse(ParticleStore& s) const;
    /// Owner -> ghost copy of the ghost entries of the fields sent at ghost creation
    /// (on_ghost_create and every_step); used by build_halo().
    void forward_all(ParticleStore& s) const;

    /// Owner -> ghost copy of any per-particle field with n_owned() + n_ghost() entries.
    template <class T> void forward(std::vector<T>& field) const {
        static_assert(std::is_trivially_copyable_v<T>, "halo fields must be trivially copyable");
        check_size(field.size());
        forward_bytes(reinterpret_cast<std::byte*>(field.data()), sizeof(T));
    }
    void forward(Field3& field) const {
        check_size(field.size());
        forward_bytes(reinterpret_cast<std::byte*>(field.raw().data()), 3 * sizeof(Real));
    }

    /// Ghost -> owner sum: owner entries gain the ghost entries (ghost entries are left as they
    /// are). Contributions are added in rank order, so the result does not depend on arrival order.
    template <class T> void reverse_add(std::vector<T>& field) const {
        static_assert(std::is_arithmetic_v<T>, "reverse_add needs an arithmetic field");
        check_size(field.size());
        add_received(field.data(), 1,
                     reverse_bytes(reinterpret_cast<const std::byte*>(field.data()), sizeof(T)));
    }
    void reverse_add(Field3& field) const {
        check_size(field.size());
        add_received(field.raw().data(), 3,
                     reverse_bytes(reinterpret_cast<const std::byte*>(field.raw().data()),
                                   3 * sizeof(Real)));
    }

private:
    struct Peer {
        int rank;
        std::size_t offset; ///< first element in the send list / ghost block
        std::size_t count;  ///< number of particles
    };

    void check_size(std::size_t n) const;
    /// Packs the send list of `data` and receives straight into the ghost range.
    void forward_bytes(std::byte* data, std::size_t elem_bytes) const;
    /// Sends the ghost range of `data`, returns the contributions in send-list order.
    const std::vector<std::byte>& reverse_bytes(const std::byte* data,
                                                std::size_t elem_bytes) const;
    void exchange_packed(const std::vector<std::byte>& out, std::vector<std::byte>& in,
                         std::size_t bytes, bool reverse) const;
    void forward_where(ParticleStore& s, bool with_ghost_create) const;
    /// Adds the packed contributions in buf_ (`bytes` per particle, this field at byte `off`).
    template <class T>
    void add_packed(T* data, std::size_t comps, std::size_t off, std::size_t bytes) const {
        T v{};
        for (std::size_t k = 0; k < send_index_.size(); ++k) {
            const std::size_t i = static_cast<std::size_t>(send_index_[k]);
            for (std::size_t c = 0; c < comps; ++c) {
                std::memcpy(&v, buf_.data() + k * bytes + off + c * sizeof(T), sizeof(T));
                data[i * comps + c] += v;
            }
        }
    }
    template <class T>
    void add_received(T* data, std::size_t comps, const std::vector<std::byte>& buf) const {
        T v{};
        for (std::size_t k = 0; k < send_index_.size(); ++k) {
            const std::size_t i = static_cast<std::size_t>(send_index_[k]);
            for (std::size_t c = 0; c < comps; ++c) {
                std::memcpy(&v, buf.data() + (k * comps + c) * sizeof(T), sizeof(T));
                data[i * comps + c] += v;
            }
        }
    }

    std::shared_ptr<const Comm> comm_;
    std::vector<LocalIndex> send_index_; ///< flattened send lists, rank order
    std::vector<Peer> send_peers_, recv_peers_;
    std::size_t n_owned_ = 0, recv_total_ = 0, bytes_fwd_ = 0;
    mutable std::vector<std::byte> buf_, rbuf_; ///< reused pack / unpack buffers
    mutable std::vector<MPI_Request> requests_; ///< reused request array
};

} // namespace mw::parallel
