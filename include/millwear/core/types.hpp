#pragma once
/// \file
/// Basic scalar and vector types used everywhere. SI units throughout.
#include <Eigen/Core>
#include <Eigen/Geometry> // cross()

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace mw {

using Real = double;
using Vec3 = Eigen::Matrix<Real, 3, 1>; ///< for arithmetic on the stack, never for stored arrays
using GlobalId = std::int64_t;          ///< particle id, unique across ranks and restarts
using StoreId =
    std::int32_t; ///< a particle id as the store holds it: ids are dense 0..N-1 and a run holds
                  ///< fewer than 2^31 balls (the engine checks it when it is built)
using LocalIndex = std::int32_t; ///< index into one rank's owned + ghost arrays
using TypeId = std::uint16_t;    ///< material index

inline constexpr Real pi = 3.14159265358979323846;

/// One 3-vector per particle, stored interleaved (x0 y0 z0 x1 y1 z1 ...). The storage is plain
/// doubles: trivially copyable for MPI and 1:1 with an (N, 3) HDF5 dataset. Arithmetic goes
/// through Eigen views. (Eigen fixed-size matrices must never be memcpy'd into MPI/HDF5 buffers.)
class Field3 {
public:
    using Scalar = Real;
    static constexpr int components = 3;

    void resize(std::size_t n) { data_.resize(components * n, Real(0)); }
    void clear() noexcept { data_.clear(); }
    std::size_t size() const noexcept { return data_.size() / components; }

    Eigen::Map<Vec3> operator[](std::size_t i) { return Eigen::Map<Vec3>(data_.data() + 3 * i); }
    Eigen::Map<const Vec3> operator[](std::size_t i) const {
        return Eigen::Map<const Vec3>(data_.data() + 3 * i);
    }
    /// Whole field as a 3 x N matrix, e.g. `p.force.matrix().setZero()`.
    Eigen::Map<Eigen::Matrix<Real, 3, Eigen::Dynamic>> matrix() {
        return {data_.data(), 3, static_cast<Eigen::Index>(size())};
    }
    Eigen::Map<const Eigen::Matrix<Real, 3, Eigen::Dynamic>> matrix() const {
        return {data_.data(), 3, static_cast<Eigen::Index>(size())};
    }
    std::span<Real> raw() noexcept { return data_; }
    std::span<const Real> raw() const noexcept { return data_; }
    std::vector<Real>& storage() noexcept { return data_; }
    const std::vector<Real>& storage() const noexcept { return data_; }

private:
    std::vector<Real> data_;
};

} // namespace mw
