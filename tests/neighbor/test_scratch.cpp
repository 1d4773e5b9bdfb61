// Scratch (include/millwear/core/scratch.hpp): the arrays a rebuild places in the engine's dead
// force and torque storage. They lie inside the lent bytes, aligned and apart, while they fit;
// past that, and with nothing lent, each gets storage of its own; none overlaps another.
#include "millwear/core/scratch.hpp"

#include <catch2/catch.hpp>

#include <cstdint>
#include <vector>

using namespace mw;

TEST_CASE("scratch places arrays in the borrowed storage while they fit", "[scratch]") {
    std::vector<double> lent(100, 1.5); // 800 bytes
    Scratch sc(scratch_bytes(std::span<double>(lent)));
    const auto* lo = reinterpret_cast<const std::byte*>(lent.data());
    const auto* hi = lo + lent.size() * sizeof(double);
    const auto inside = [&](const void* p, std::size_t bytes) {
        const auto* b = static_cast<const std::byte*>(p);
        return b >= lo && b + bytes <= hi;
    };

    const auto a = sc.take<std::int32_t>(50); // 200 B
    REQUIRE(a.size() == 50);
    CHECK(inside(a.data(), a.size_bytes()));
    const auto c = sc.take<char>(3); // 3 B: the next array is aligned after it
    CHECK(inside(c.data(), c.size_bytes()));
    CHECK(reinterpret_cast<const std::byte*>(c.data()) >=
          reinterpret_cast<const std::byte*>(a.data() + a.size()));
    const auto d = sc.take<std::uint64_t>(70); // 560 B: 203 B used, 8-aligned, fits
    CHECK(inside(d.data(), d.size_bytes()));
    CHECK(reinterpret_cast<std::uintptr_t>(d.data()) % alignof(std::uint64_t) == 0);
    CHECK(reinterpret_cast<const std::byte*>(d.data()) >=
          reinterpret_cast<const std::byte*>(c.data() + c.size()));
    CHECK(sc.placed() == 3);

    // no room left for 10 more: own storage, outside the lent array
    const auto e = sc.take<std::uint64_t>(10);
    REQUIRE(e.size() == 10);
    CHECK_FALSE(inside(e.data(), e.size_bytes()));
    CHECK(sc.placed() == 3);

    // the arrays do not overlap: each keeps its values
    for (std::size_t i = 0; i < a.size(); ++i) a[i] = static_cast<std::int32_t>(i);
    for (std::size_t i = 0; i < c.size(); ++i) c[i] = static_cast<char>('x' + i);
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = 1000 + i;
    for (std::size_t i = 0; i < e.size(); ++i) e[i] = 7 * i;
    bool ok = true;
    for (std::size_t i = 0; i < a.size(); ++i) ok = ok && a[i] == static_cast<std::int32_t>(i);
    for (std::size_t i = 0; i < c.size(); ++i) ok = ok && c[i] == static_cast<char>('x' + i);
    for (std::size_t i = 0; i < d.size(); ++i) ok = ok && d[i] == 1000 + i;
    for (std::size_t i = 0; i < e.size(); ++i) ok = ok && e[i] == 7 * i;
    CHECK(ok);
    CHECK(sc.take<int>(0).empty());
}

TEST_CASE("a scratch with nothing borrowed gives every array its own storage", "[scratch]") {
    struct Key {
        std::uint64_t first;
        std::int32_t second;
    };
    Scratch none;
    const auto a = none.take<Key>(1000);
    const auto b = none.take<std::int32_t>(1000);
    REQUIRE(a.size() == 1000);
    REQUIRE(b.size() == 1000);
    for (std::size_t i = 0; i < 1000; ++i) {
        a[i] = {i, static_cast<std::int32_t>(i)};
        b[i] = -static_cast<std::int32_t>(i);
    }
    CHECK(a[999].first == 999);
    CHECK(b[999] == -999);
    CHECK(none.placed() == 0);
}
