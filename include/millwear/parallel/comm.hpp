#pragma once
/// \file
/// RAII communicator and the few typed reductions the rest of the code needs. Everything that
/// talks MPI lives in the `parallel` module; physics only sees these helpers.
#include "millwear/core/types.hpp"

#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

namespace mw::parallel {

namespace detail {
template <class T> inline constexpr bool always_false = false;

/// MPI datatype of the supported reduction scalars (Real, int64, uint64, int).
template <class T> MPI_Datatype mpi_type() {
    if constexpr (std::is_same_v<T, double>) {
        return MPI_DOUBLE;
    } else if constexpr (std::is_same_v<T, std::int64_t>) {
        return MPI_INT64_T;
    } else if constexpr (std::is_same_v<T, std::uint64_t>) {
        return MPI_UINT64_T;
    } else if constexpr (std::is_same_v<T, int>) {
        return MPI_INT;
    } else if constexpr (std::is_same_v<T, char>) { // gathers of text (all_gather_strings)
        return MPI_CHAR;
    } else {
        static_assert(always_false<T>, "unsupported reduction type (Real, int64, uint64, int)");
        return MPI_DATATYPE_NULL;
    }
}
} // namespace detail

/// Owns a duplicate of a communicator (MPI_Comm_dup on construction, MPI_Comm_free on
/// destruction), so the library's messages never match a caller's. Move-only.
class Comm {
public:
    explicit Comm(MPI_Comm parent = MPI_COMM_WORLD);
    ~Comm();
    Comm(const Comm&) = delete;
    Comm& operator=(const Comm&) = delete;
    Comm(Comm&& o) noexcept;
    Comm& operator=(Comm&& o) noexcept;

    MPI_Comm get() const noexcept { return comm_; }
    int rank() const noexcept { return rank_; }
    int size() const noexcept { return size_; }
    void barrier() const;
    /// The ranks of this communicator on this rank's host (MPI_COMM_TYPE_SHARED).
    int ranks_on_host() const;
    /// `s` of rank `root` on every rank, whatever its length.
    std::string broadcast_string(const std::string& s, int root = 0) const;
    /// Every rank's `s`, in rank order, on every rank.
    std::vector<std::string> all_gather_strings(const std::string& s) const;

    /// Global sum / max / min of one scalar (Real, std::int64_t, std::uint64_t or int) over all
    /// ranks.
    template <class T> T sum(T v) const { return reduce(v, MPI_SUM); }
    template <class T> T max(T v) const { return reduce(v, MPI_MAX); }
    template <class T> T min(T v) const { return reduce(v, MPI_MIN); }
    /// Element-wise global sum / max / min in place (every rank passes the same length; an
    /// empty range is no call).
    template <class T> void sum_in_place(std::span<T> v) const { reduce_in_place(v, MPI_SUM); }
    template <class T> void max_in_place(std::span<T> v) const { reduce_in_place(v, MPI_MAX); }
    template <class T> void min_in_place(std::span<T> v) const { reduce_in_place(v, MPI_MIN); }
    template <class T> void sum_in_place(std::vector<T>& v) const {
        reduce_in_place(std::span<T>(v), MPI_SUM);
    }
    template <class T> void max_in_place(std::vector<T>& v) const {
        reduce_in_place(std::span<T>(v), MPI_MAX);
    }
    template <class T> void min_in_place(std::vector<T>& v) const {
        reduce_in_place(std::span<T>(v), MPI_MIN);
    }

    template <class T> void reduce_in_place(std::span<T> v, MPI_Op op) const {
        if (v.empty()) return;
        MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), detail::mpi_type<T>(), op,
                      comm_);
    }

    /// `v` of rank `root` on every rank.
    template <class T> T broadcast(T v, int root = 0) const {
        MPI_Bcast(&v, 1, detail::mpi_type<T>(), root, comm_);
        return v;
    }
    /// Every rank's `v`, in rank order, on every rank.
    template <class T> std::vector<T> all_gather(T v) const {
        std::vector<T> out(static_cast<std::size_t>(size_));
        MPI_Allgather(&v, 1, detail::mpi_type<T>(), out.data(), 1, detail::mpi_type<T>(), comm_);
        return out;
    }
    /// Every rank's `mine` (any length), concatenated in rank order, on every rank.
    template <class T> std::vector<T> all_gatherv(std::span<const T> mine) const {
        const std::vector<int> counts = all_gather(static_cast<int>(mine.size()));
        std::vector<int> displs(counts.size(), 0);
        int total = 0;
        for (std::size_t r = 0; r < counts.size(); ++r) {
            displs[r] = total;
            total += counts[r];
        }
        std::vector<T> out(static_cast<std::size_t>(total));
        MPI_Allgatherv(mine.data(), static_cast<int>(mine.size()), detail::mpi_type<T>(),
                       out.data(), counts.data(), displs.data(), detail::mpi_type<T>(), comm_);
        return out;
    }

private:
    template <class T> T reduce(T v, MPI_Op op) const {
        T out{};
        MPI_Allreduce(&v, &out, 1, detail::mpi_type<T>(), op, comm_);
        return out;
    }

    MPI_Comm comm_ = MPI_COMM_NULL;
    int rank_ = 0;
    int size_ = 1;
};

/// Sum over ranks of a local count (e.g. store.n_owned): the global particle count.
std::int64_t global_count(const Comm& comm, std::size_t local);

} // namespace mw::parallel
