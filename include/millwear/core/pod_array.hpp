#pragma once
/// \file
/// A growable array of trivially copyable values whose large blocks are private anonymous
/// mappings of their own: it grows with mremap (the pages move, nothing is copied, so growing
/// never holds the old and the new block at once), its room costs address space only until a
/// value is written there, and release_tail() gives the pages past the end back. For the
/// engine's largest per-contact and per-pair arrays, which grow while a charge lands and shrink
/// at rebuilds (docs/performance.md §5). Small blocks use malloc/realloc.
#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <iterator>
#include <new>
#include <sys/mman.h>
#include <type_traits>
#include <unistd.h>
#include <utility>

namespace mw {

namespace detail {
/// Blocks of at least this many bytes are mappings of their own.
inline constexpr std::size_t pod_array_map_bytes = std::size_t{256} << 10;
inline std::size_t page_bytes() noexcept {
    static const std::size_t p = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
    return p;
}
inline std::size_t page_ceil(std::size_t b) noexcept {
    const std::size_t p = page_bytes();
    return (b + p - 1) / p * p;
}
} // namespace detail

template <class T> class PodArray {
    static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>,
                  "PodArray moves its values as bytes");

public:
    using value_type = T;
    using size_type = std::size_t;
    using iterator = T*;
    using const_iterator = const T*;

    PodArray() noexcept = default;
    explicit PodArray(std::size_t n) { resize(n); }
    PodArray(std::initializer_list<T> v) { assign(v.begin(), v.end()); }
    template <std::input_iterator It> PodArray(It first, It last) { assign(first, last); }
    PodArray(const PodArray& o) { assign(o.begin(), o.end()); }
    PodArray(PodArray&& o) noexcept
        : data_(std::exchange(o.data_, nullptr))
        , size_(std::exchange(o.size_, 0))
        , cap_(std::exchange(o.cap_, 0))
        , block_(std::exchange(o.block_, 0))
        , mapped_(std::exchange(o.mapped_, false)) {}
    PodArray& operator=(const PodArray& o) {
        if (this != &o) assign(o.begin(), o.end());
        return *this;
    }
    PodArray& operator=(PodArray&& o) noexcept {
        if (this != &o) {
            free_block();
            data_ = std::exchange(o.data_, nullptr);
            size_ = std::exchange(o.size_, 0);
            cap_ = std::exchange(o.cap_, 0);
            block_ = std::exchange(o.block_, 0);
            mapped_ = std::exchange(o.mapped_, false);
        }
        return *this;
    }
    ~PodArray() { free_block(); }

    template <std::input_iterator It> void assign(It first, It last) {
        const auto n = static_cast<std::size_t>(std::distance(first, last));
        size_ = 0;
        reserve(n);
        for (; first != last; ++first) new (data_ + size_++) T(*first);
    }

    std::size_t size() const noexcept { return size_; }
    std::size_t capacity() const noexcept { return cap_; }
    bool empty() const noexcept { return size_ == 0; }
    T* data() noexcept { return data_; }
    const T* data() const noexcept { return data_; }
    T* begin() noexcept { return data_; }
    T* end() noexcept { return data_ + size_; }
    const T* begin() const noexcept { return data_; }
    const T* end() const noexcept { return data_ + size_; }
    T& operator[](std::size_t i) noexcept { return data_[i]; }
    const T& operator[](std::size_t i) const noexcept { return data_[i]; }
    T& back() noexcept { return data_[size_ - 1]; }
    const T& back() const noexcept { return data_[size_ - 1]; }

    void push_back(const T& v) {
        if (size_ == cap_) {
            const T copy = v; // v may live in this array
            grow_to(std::max<std::size_t>(16, 2 * cap_));
            new (data_ + size_++) T(copy);
            return;
        }
        new (data_ + size_++) T(v);
    }
    void clear() noexcept { size_ = 0; }
    /// Room for n values; a mapped block grows without copying its values.
    void reserve(std::size_t n) {
        if (n > cap_) grow_to(n);
    }
    /// New values are value-initialised.
    void resize(std::size_t n) {
        reserve(n);
        for (std::size_t i = size_; i < n; ++i) new (data_ + i) T{};
        size_ = n;
    }
    void resize(std::size_t n, const T& v) {
        const T copy = v; // v may live in this array
        reserve(n);
        for (std::size_t i = size_; i < n; ++i) new (data_ + i) T(copy);
        size_ = n;
    }
    /// Drops [first, last); the values after it keep their order.
    void erase(T* first, T* last) noexcept {
        if (last == end()) {
            size_ = static_cast<std::size_t>(first - data_);
            return;
        }
        const T* e = end();
        std::memmove(static_cast<void*>(first), last,
                     static_cast<std::size_t>(e - last) * sizeof(T));
        size_ -= static_cast<std::size_t>(last - first);
    }
    /// The whole pages past size() back to the system (a mapped block keeps its capacity: the
    /// pages come back zeroed when values are written there again). Nothing for a small block.
    void release_tail() noexcept {
        if (!mapped_) return;
        const std::size_t used = detail::page_ceil(size_ * sizeof(T));
        if (block_ > used)
            ::madvise(reinterpret_cast<char*>(data_) + used, block_ - used, MADV_DONTNEED);
    }
    /// The bytes it holds: a mapped block's whole pages up to size() (its room is address space
    /// until values are written there, and release_tail() returns the pages of values dropped);
    /// a small block's capacity.
    std::size_t bytes() const noexcept {
        return mapped_ ? detail::page_ceil(size_ * sizeof(T)) : block_;
    }

    /// The values converted in place into a PodArray<U> of the same length, front to back:
    /// value i becomes f(i, value i). For a smaller U: the block is reused, and with
    /// release_tail() the pages the values no longer fill go back.
    template <class U, class F> PodArray<U> narrow_into(F&& f) && {
        static_assert(sizeof(U) <= sizeof(T) && alignof(U) <= alignof(T));
        static_assert(std::is_trivially_copyable_v<U> && std::is_trivially_destructible_v<U>);
        auto* out = reinterpret_cast<std::byte*>(data_);
        for (std::size_t i = 0; i < size_; ++i) {
            const U u = f(i, data_[i]); // read before the write: the two may overlap
            std::memcpy(out + i * sizeof(U), &u, sizeof(U));
        }
        return hand_over<U>(size_);
    }
    /// The values converted in place into a PodArray<U> of the same length, back to front (the
    /// block grows first: a mapped one without a copy): value i becomes f(i, value i).
    template <class U, class F> PodArray<U> widen_into(F&& f) && {
        static_assert(sizeof(U) >= sizeof(T) && alignof(U) >= alignof(T));
        static_assert(std::is_trivially_copyable_v<U> && std::is_trivially_destructible_v<U>);
        grow_bytes(size_ * sizeof(U));
        auto* out = reinterpret_cast<std::byte*>(data_);
        for (std::size_t i = size_; i-- > 0;) {
            T t;
            std::memcpy(&t, out + i * sizeof(T), sizeof(T));
            const U u = f(i, t);
            std::memcpy(out + i * sizeof(U), &u, sizeof(U));
        }
        return hand_over<U>(size_);
    }

    friend bool operator==(const PodArray& x, const PodArray& y) {
        return std::equal(x.begin(), x.end(), y.begin(), y.end());
    }

private:
    template <class> friend class PodArray;
    T* data_ = nullptr;
    std::size_t size_ = 0, cap_ = 0;
    std::size_t block_ = 0; ///< bytes of the block (a mapping's length: whole pages)
    bool mapped_ = false;

    void grow_to(std::size_t n) { grow_bytes(n * sizeof(T)); }
    /// A block of at least `want` bytes holding the first size_ values (and, when mapped, every
    /// byte of the old block).
    void grow_bytes(std::size_t want) {
        if (want <= block_) return;
        if (want >= detail::pod_array_map_bytes) {
            const std::size_t len = detail::page_ceil(want);
            void* p;
            if (mapped_) {
                p = ::mremap(data_, block_, len, MREMAP_MAYMOVE);
            } else {
                p = ::mmap(nullptr, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1,
                           0);
                if (p != MAP_FAILED && block_ > 0) std::memcpy(p, data_, block_);
                if (p != MAP_FAILED) std::free(data_);
            }
            if (p == MAP_FAILED) throw std::bad_alloc();
            data_ = static_cast<T*>(p);
            block_ = len;
            mapped_ = true;
        } else {
            void* p = std::realloc(static_cast<void*>(data_), want);
            if (p == nullptr) throw std::bad_alloc();
            data_ = static_cast<T*>(p);
            block_ = want;
        }
        cap_ = block_ / sizeof(T);
    }
    /// The block, taken over by a PodArray<U> of n values (no bytes move).
    template <class U> PodArray<U> hand_over(std::size_t n) noexcept {
        PodArray<U> u;
        u.data_ = reinterpret_cast<U*>(std::exchange(data_, nullptr));
        u.block_ = std::exchange(block_, 0);
        u.cap_ = u.block_ / sizeof(U);
        u.size_ = n;
        u.mapped_ = std::exchange(mapped_, false);
        size_ = cap_ = 0;
        return u;
    }
    void free_block() noexcept {
        if (mapped_)
            ::munmap(data_, block_);
        else
            std::free(data_);
        data_ = nullptr;
        size_ = cap_ = block_ = 0;
        mapped_ = false;
    }
};

} // namespace mw
