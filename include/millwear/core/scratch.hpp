#pragma once
/// \file
/// Temporary arrays placed in borrowed storage: memory that is resident already and whose
/// contents are dead while the arrays live (the engine lends its force and torque arrays to a
/// rebuild, which recomputes them afterwards). Arrays that do not fit get storage of their own.
/// A temporary of the heap leaves a free block behind that stays resident, and the next
/// rebuild's blocks seldom fit the same places: free blocks of about 3 MB a rank at a landing
/// Lethabo charge's rebuild, on each of 2 ranks (docs/performance.md §5).
#include <cstddef>
#include <cstring>
#include <memory>
#include <new>
#include <span>
#include <type_traits>
#include <vector>

namespace mw {

class Scratch {
public:
    /// Nothing borrowed: every array gets its own storage.
    Scratch() = default;
    /// Arrays are placed in `borrowed`, one after the other, while they fit. The caller must not
    /// use that storage's values while this scratch or an array it gave out lives, and must
    /// write it before reading it again.
    explicit Scratch(std::span<std::byte> borrowed) noexcept
        : rest_(borrowed) {}
    Scratch(const Scratch&) = delete;
    Scratch& operator=(const Scratch&) = delete;

    /// n values of T (indeterminate; fill them before reading), valid while this scratch lives:
    /// in the borrowed storage when the rest of it holds them, else in storage of their own.
    template <class T> std::span<T> take(std::size_t n) {
        static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T> &&
                          alignof(T) <= __STDCPP_DEFAULT_NEW_ALIGNMENT__,
                      "scratch arrays hold plain values");
        void* p = rest_.data();
        std::size_t space = rest_.size();
        if (n <= space / sizeof(T) && std::align(alignof(T), n * sizeof(T), p, space) != nullptr) {
            // memmove starts the lifetime of the T objects there (an implicit-lifetime type):
            // the storage's former values are dead, not reinterpreted
            T* t = std::launder(static_cast<T*>(std::memmove(p, p, n * sizeof(T))));
            const std::size_t used =
                static_cast<std::size_t>(static_cast<std::byte*>(p) - rest_.data()) + n * sizeof(T);
            rest_ = rest_.subspan(used);
            ++placed_;
            return {t, n};
        }
        own_.push_back(std::make_unique_for_overwrite<std::byte[]>(n * sizeof(T)));
        T* t = std::launder(
            static_cast<T*>(std::memmove(own_.back().get(), own_.back().get(), n * sizeof(T))));
        return {t, n};
    }

    /// Arrays placed in the borrowed storage so far (the others have storage of their own).
    int placed() const noexcept { return placed_; }

private:
    std::span<std::byte> rest_;
    std::vector<std::unique_ptr<std::byte[]>> own_;
    int placed_ = 0;
};

/// The bytes of an array of trivially copyable values, to lend to a Scratch.
template <class T> std::span<std::byte> scratch_bytes(std::span<T> v) noexcept {
    static_assert(std::is_trivially_copyable_v<T>);
    return {reinterpret_cast<std::byte*>(v.data()), v.size_bytes()};
}

} // namespace mw
