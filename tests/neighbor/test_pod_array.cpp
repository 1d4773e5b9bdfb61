// PodArray (include/millwear/core/pod_array.hpp): the array of the pair lists and the contact
// history. Values survive every growth (small, across the mapping threshold, mapped); growing a
// mapped array by push_back never holds two copies (the peak RSS of the growth stays near the
// array's size, where a vector's reallocation holds old and new); release_tail() returns the
// pages past the end. And configure_heap() (include/millwear/core/free_heap.hpp): a freed large
// block goes back to the system even after a larger one was freed.
#include "millwear/core/free_heap.hpp"
#include "millwear/core/pod_array.hpp"
#include "millwear/particles/store.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

using namespace mw;

namespace {

/// VmRSS and VmHWM of this process [kB].
struct Rss {
    long rss = -1, hwm = -1;
};
Rss rss_now() {
    std::ifstream f("/proc/self/status");
    Rss r;
    for (std::string line; std::getline(f, line);) {
        if (line.rfind("VmRSS:", 0) == 0) r.rss = std::stol(line.substr(6));
        if (line.rfind("VmHWM:", 0) == 0) r.hwm = std::stol(line.substr(6));
    }
    return r;
}
/// Resets VmHWM to the current RSS (Linux >= 4.0); false where the file cannot be written.
bool reset_peak() {
    std::ofstream f("/proc/self/clear_refs");
    f << "5";
    f.flush();
    return static_cast<bool>(f);
}

} // namespace

TEST_CASE("PodArray keeps its values through every growth", "[pod_array]") {
    PodArray<std::int64_t> a;
    std::vector<std::int64_t> ref;
    // 16 -> ... -> past the 256 KiB mapping threshold -> mapped growth by mremap
    for (std::int64_t i = 0; i < 400'000; ++i) {
        a.push_back(3 * i - 7);
        ref.push_back(3 * i - 7);
        if (i == 10 || i == 40'000 || i == 399'999)
            REQUIRE(std::equal(a.begin(), a.end(), ref.begin(), ref.end()));
    }
    CHECK(a.size() == ref.size());
    CHECK(a.capacity() >= a.size());
    // push_back of a value that lives in the array itself, at a growth
    PodArray<std::int64_t> self;
    self.push_back(42);
    while (self.size() < self.capacity()) self.push_back(self.back() + 1);
    self.push_back(self[0]);
    CHECK(self.back() == 42);

    // copies are deep, moves steal
    PodArray<std::int64_t> c = a;
    c[5] = -1;
    CHECK(a[5] == 8);
    CHECK(!(c == a));
    c[5] = a[5];
    CHECK(c == a);
    PodArray<std::int64_t> m = std::move(c);
    CHECK(m == a);
    CHECK(c.empty());

    // resize value-initialises, erase removes a range and keeps the order
    PodArray<HistoryEntry> h;
    h.resize(3);
    CHECK(h[2].state.impact == 0);
    CHECK(h[2].owner == 0);
    for (std::size_t k = 0; k < h.size(); ++k) h[k].owner = static_cast<HistoryId>(k);
    h.resize(5, HistoryEntry{9, 9, {}});
    h.erase(h.begin() + 1, h.begin() + 3);
    REQUIRE(h.size() == 3);
    CHECK(h[0].owner == 0);
    CHECK(h[1].owner == 9);
    CHECK(h[2].owner == 9);
    h.erase(h.begin() + 1, h.end());
    CHECK(h.size() == 1);

    // an array made from a range, or of n values
    const std::vector<int> v{4, 5, 6};
    const PodArray<int> r(v.begin(), v.end());
    CHECK(r == PodArray<int>({4, 5, 6}));
    CHECK(PodArray<int>(7).size() == 7);
}

TEST_CASE("PodArray converts its values in place, wider and narrower", "[pod_array]") {
    // the engine's contacts: 32-byte states widened into 40-byte history entries at a rebuild
    // and narrowed back (small and mapped blocks)
    for (const std::size_t n : {std::size_t{5}, std::size_t{100'000}}) {
        PodArray<ContactState> st;
        for (std::size_t i = 0; i < n; ++i) {
            ContactState c;
            c.spring[0] = static_cast<Real>(i);
            c.spring[2] = -static_cast<Real>(i);
            c.impact = 0.5 * static_cast<Real>(i);
            c.spring[1] = static_cast<Real>(i) + 1;
            st.push_back(c);
        }
        HistoryList h =
            std::move(st).widen_into<HistoryEntry>([](std::size_t i, const ContactState& c) {
                return HistoryEntry{static_cast<HistoryId>(i), static_cast<HistoryId>(2 * i), c};
            });
        CHECK(st.empty());
        REQUIRE(h.size() == n);
        bool same = true;
        for (std::size_t i = 0; i < n; ++i)
            same = same && h[i].owner == static_cast<HistoryId>(i) &&
                   h[i].partner == static_cast<HistoryId>(2 * i) &&
                   h[i].state.spring[0] == static_cast<Real>(i) &&
                   h[i].state.spring[2] == -static_cast<Real>(i) &&
                   h[i].state.impact == 0.5 * static_cast<Real>(i) &&
                   h[i].state.spring[1] == static_cast<Real>(i) + 1;
        CHECK(same);
        // reorder, then narrow back: the states follow
        std::reverse(h.begin(), h.end());
        PodArray<ContactState> back = std::move(h).narrow_into<ContactState>(
            [](std::size_t, const HistoryEntry& e) { return e.state; });
        REQUIRE(back.size() == n);
        CHECK(back.capacity() >= n);
        for (std::size_t i = 0; i < n; ++i)
            same = same && back[i].spring[1] == static_cast<Real>(n - i) &&
                   back[i].spring[2] == -static_cast<Real>(n - 1 - i);
        CHECK(same);
        back.release_tail();
        back.push_back(ContactState{});
        CHECK(back.size() == n + 1);
    }
}

TEST_CASE("a mapped PodArray grows without a second copy and gives its tail back", "[pod_array]") {
    REQUIRE(reset_peak());
    constexpr std::size_t n = std::size_t{48} << 20; // 48 MiB of bytes, grown by push_back
    const Rss before = rss_now();
    {
        PodArray<std::uint8_t> a;
        for (std::size_t i = 0; i < n; ++i) a.push_back(static_cast<std::uint8_t>(i * 7));
        const Rss full = rss_now();
        const long mib = static_cast<long>(n >> 10); // [kB]
        // the array's pages, and not the old block beside the new one at the last doublings
        // (a std::vector's last doubling holds its old 32 MiB beside the new block)
        CHECK(full.rss - before.rss > mib * 9 / 10);
        CHECK(full.hwm - before.rss < mib * 11 / 10);
        bool same = true;
        for (std::size_t i = 0; i < n; i += 4093)
            same = same && a[i] == static_cast<std::uint8_t>(i * 7);
        CHECK(same);
        CHECK(a.bytes() >= n);

        // the pages past a shorter end go back; the room can be written again (zeroed)
        a.resize(n / 8);
        a.release_tail();
        const Rss cut = rss_now();
        CHECK(full.rss - cut.rss > mib * 3 / 4);
        CHECK(a.bytes() < n / 4);
        CHECK(a[n / 8 - 1] == static_cast<std::uint8_t>((n / 8 - 1) * 7));
        a.resize(n / 4);
        CHECK(a[n / 4 - 1] == 0);
    }
    // freed: the mapping is gone
    CHECK(rss_now().rss - before.rss < 4096);
}

TEST_CASE("with configure_heap, a freed large block goes back even after a larger one",
          "[pod_array][heap]") {
    // Left dynamic, glibc raises its mmap threshold to a freed block's size and its trim
    // threshold to twice that: the 16 MiB block below would then come from the heap, and its
    // pages would stay resident after free() (the rebuild temporaries of docs/performance.md §5).
    configure_heap();
    // (the first block under 32 MiB, the most glibc raises the threshold to)
    constexpr std::size_t big = std::size_t{24} << 20, block = std::size_t{16} << 20;
    const auto touch = [](volatile char* p, std::size_t n) {
        for (std::size_t i = 0; i < n; i += 4096) p[i] = 1;
    };
    char* first = static_cast<char*>(std::malloc(big));
    REQUIRE(first != nullptr);
    touch(first, big);
    std::free(first);
    const Rss before = rss_now();
    char* p = static_cast<char*>(std::malloc(block));
    REQUIRE(p != nullptr);
    touch(p, block);
    const Rss held = rss_now();
    std::free(p);
    const Rss after = rss_now();
    const long mib16 = static_cast<long>(block >> 10); // [kB]
    CHECK(held.rss - before.rss > mib16 * 9 / 10);
    CHECK(held.rss - after.rss > mib16 * 9 / 10);
}

TEST_CASE("renew makes a store's arrays anew for n particles and 1/16 more", "[store]") {
    ParticleStore s;
    reserve(s, 5000);
    resize(s, 4000);
    s.n_owned = 4000;
    renew(s, 160);
    CHECK(s.size() == 160);
    // every field holds 160 values in an array of 170, not the old array of 5000
    for_each_field(s, [](const char* name, auto& v, Sync) {
        INFO(name);
        if constexpr (requires { v.storage(); }) {
            CHECK(v.storage().size() == 3 * 160);
            CHECK(v.storage().capacity() == 3 * 170);
        } else {
            CHECK(v.size() == 160);
            CHECK(v.capacity() == 170);
        }
    });
}
