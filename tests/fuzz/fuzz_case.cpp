// libFuzzer target for the TOML case loader. The input is a case file; leading lines of the form
// "#set KEY=VALUE" are also applied as --set overrides (so the override code is fuzzed too).
// Only mw::InputError may leave the loader: anything else (another exception, a crash, an ASan or
// UBSan report) is a bug. File names in the case resolve against tests/io/data.
#include "millwear/io/case.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    std::vector<mw::io::Override> overrides;
    try {
        std::size_t pos = 0;
        while (text.substr(pos, 5) == "#set ") {
            const std::size_t end = text.find('\n', pos);
            const std::string_view line = text.substr(
                pos + 5, end == std::string_view::npos ? std::string_view::npos : end - pos - 5);
            overrides.push_back(mw::io::parse_override(line));
            if (end == std::string_view::npos) break;
            pos = end + 1;
        }
        (void)mw::io::parse_case_string(text, "fuzz.toml", overrides, MW_IO_DATA_DIR);
    } catch (const mw::InputError&) {
        // the only allowed way to refuse an input
    }
    return 0;
}
