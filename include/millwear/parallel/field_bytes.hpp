#pragma once
/// \file
/// Byte views of the two kinds of particle field (std::vector<T> and Field3), so that migration
/// and halo exchange treat every field of for_each_field() the same way. Internal to `parallel`
/// and `neighbor`, but header-only so the templates in halo_plan.hpp can use it.
#include "millwear/core/types.hpp"

#include <cstddef>
#include <type_traits>
#include <vector>

namespace mw::parallel::detail {

/// One field as raw bytes: `elem_bytes` bytes per particle, `n` particles.
struct FieldBytes {
    std::byte* data;
    std::size_t elem_bytes;
    std::size_t n;
};

template <class T> FieldBytes field_bytes(std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>, "particle fields must be trivially copyable");
    return {reinterpret_cast<std::byte*>(v.data()), sizeof(T), v.size()};
}
inline FieldBytes field_bytes(Field3& f) {
    return {reinterpret_cast<std::byte*>(f.raw().data()), Field3::components * sizeof(Real),
            f.size()};
}

template <class T> constexpr std::size_t elem_bytes_of(const std::vector<T>&) {
    return sizeof(T);
}
constexpr std::size_t elem_bytes_of(const Field3&) {
    return Field3::components * sizeof(Real);
}

} // namespace mw::parallel::detail
