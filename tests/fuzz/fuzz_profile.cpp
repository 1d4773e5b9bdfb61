// libFuzzer target for the lifter profile loaders (liner/lifter_grid.hpp): the (s, h) profile
// table and the 3D height table, both CSV. One input is the text of one file; it is written to a
// private file under /dev/shm (the loaders take a path, as the case loader hands them one) and
// read by both loaders. A loader may refuse an input only with mw::InputError; a profile it
// accepts must have >= 2 finite rows with s strictly increasing, and a wear grid built from it
// (which checks the profile's shape) may again only refuse it with mw::InputError. Anything
// else leaving the loaders, a crash or an ASan/UBSan report is a bug.
#include "millwear/core/error.hpp"
#include "millwear/liner/lifter_grid.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <unistd.h>

namespace {

void require(bool ok, const char* what) {
    if (!ok) throw std::logic_error(std::string("accepted table breaks an invariant: ") + what);
}

const std::string& scratch_path() {
    static const std::string p = "/dev/shm/mw_fuzz_profile_" + std::to_string(::getpid()) + ".csv";
    return p;
}

void check_profile(const mw::liner::Profile& p) {
    require(p.s.size() >= 2 && p.s.size() == p.h.size(), "at least 2 (s, h) rows");
    for (std::size_t i = 0; i < p.s.size(); ++i) {
        require(std::isfinite(p.s[i]) && std::isfinite(p.h[i]), "finite values");
        if (i > 0) require(p.s[i] > p.s[i - 1], "s strictly increasing");
    }
    mw::liner::GridOptions opt;
    opt.segments = 7;
    try {
        const mw::liner::LifterGrid g = mw::liner::make_grid(p, 0.02, opt);
        require(g.n() >= 1 && g.m() >= 1, "a grid has cells");
        for (double h : g.h) require(std::isfinite(h), "finite grid heights");
    } catch (const mw::InputError&) {
        // a profile the grid builder refuses (e.g. a shape it cannot mesh), with a message
    }
}

void check_table(const mw::liner::HeightTable& t) {
    require(t.s.size() >= 2 && t.z.size() >= 2, "at least 2 s rows and 2 z columns");
    require(t.h.size() == t.s.size() * t.z.size(), "one height per (s, z)");
    for (std::size_t i = 1; i < t.s.size(); ++i) require(t.s[i] > t.s[i - 1], "s increasing");
    for (std::size_t j = 1; j < t.z.size(); ++j) require(t.z[j] > t.z[j - 1], "z increasing");
    for (double h : t.h) require(std::isfinite(h), "finite heights");
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string& path = scratch_path();
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return 0;
    const std::size_t written = size > 0 ? std::fwrite(data, 1, size, f) : 0;
    std::fclose(f);
    if (written != size) return 0;
    try {
        check_profile(mw::liner::read_profile_csv(path));
    } catch (const mw::InputError&) {
    }
    try {
        check_table(mw::liner::read_height_table_csv(path));
    } catch (const mw::InputError&) {
    }
    return 0;
}
