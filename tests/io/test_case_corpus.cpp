// The fuzz seed corpus (tests/fuzz/corpus, including the inputs that once crashed the loader)
// run through the same harness as the libFuzzer target, in the normal build: every input is
// either refused with mw::InputError or accepted with all invariants holding.
#include <catch2/catch.hpp>

#include "case_input.hpp"
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

TEST_CASE("fuzz corpus: only InputError, accepted cases keep their invariants", "[io][fuzz]") {
    const fs::path corpus = fs::path(MW_SOURCE_DIR) / "tests" / "fuzz" / "corpus";
    int files = 0, accepted = 0;
    for (const auto& entry : fs::directory_iterator(corpus)) {
        if (!entry.is_regular_file()) continue;
        std::ifstream in(entry.path(), std::ios::binary);
        std::ostringstream s;
        s << in.rdbuf();
        INFO(entry.path().filename().string());
        bool ok = false;
        CHECK_NOTHROW(ok = mw::fuzz::run_case_input(s.str(), MW_IO_DATA_DIR));
        accepted += ok ? 1 : 0;
        ++files;
    }
    CHECK(files >= 4);
    CHECK(accepted >= 3); // the seed cases load (two_balls, moys_60, overrides)
}
