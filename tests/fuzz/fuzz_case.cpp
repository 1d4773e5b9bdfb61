// libFuzzer target for the TOML case loader (see tests/fuzz/case_input.hpp for what one input
// is and what is checked). Anything but mw::InputError leaving the loader, an accepted case that
// breaks an invariant, a crash or an ASan/UBSan report is a bug. File names in the case resolve
// against tests/io/data.
#include "case_input.hpp"
#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    (void)mw::fuzz::run_case_input(std::string_view(reinterpret_cast<const char*>(data), size),
                                   MW_IO_DATA_DIR);
    return 0;
}
