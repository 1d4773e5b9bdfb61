// parallel::Comm's text collectives and host count: strings of any length from any root, each
// rank's string in rank order, and the ranks sharing this host (all of them on one machine).
#include "millwear/parallel/comm.hpp"

#include <catch2/catch.hpp>

#include <string>
#include <vector>

using mw::parallel::Comm;

namespace {
/// A string whose length and text depend on the rank (rank 0: empty).
std::string text_of(int rank) {
    return std::string(static_cast<std::size_t>(rank * 300), static_cast<char>('a' + rank % 26));
}
} // namespace

TEST_CASE("Comm: broadcast_string and all_gather_strings carry text of any length",
          "[parallel][comm]") {
    const Comm c;
    for (int root = 0; root < c.size(); ++root) {
        const std::string got = c.broadcast_string(text_of(c.rank() + 1) + "x", root);
        CHECK(got == text_of(root + 1) + "x");
    }
    const std::vector<std::string> all = c.all_gather_strings(text_of(c.rank()));
    REQUIRE(static_cast<int>(all.size()) == c.size());
    for (int r = 0; r < c.size(); ++r) CHECK(all[static_cast<std::size_t>(r)] == text_of(r));
}

TEST_CASE("Comm: every rank of a one-host run is on this host", "[parallel][comm]") {
    const Comm c;
    CHECK(c.ranks_on_host() == c.size());
}
