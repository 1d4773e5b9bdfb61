#pragma once
/// \file
/// The case templates of `millwear init --template NAME`: commented cases to start from, each
/// with the values of a mill this project validates against (docs/case-reference.md, "Starting a
/// case"). "lab": a two-dimensional laboratory mill (Moys 2001); "slice": one ball slice of an
/// industrial mill with lifter wear (Lethabo); "mill": the whole industrial mill in 3D.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace mw::io {

/// The template names, in the order `millwear init --help` lists them.
std::vector<std::string> template_names();

/// The text of template `name` as the case file `file`: its placeholders filled with the file's
/// name, the result file (<stem>.h5) and the lifter profile next to it (<stem>_lifter.csv).
/// Throws InputError ("--template") for an unknown name, listing the names.
std::string template_text(std::string_view name, const std::filesystem::path& file);

/// The files template `name` needs besides the case: (path, text), e.g. the lifter profile.
std::vector<std::pair<std::filesystem::path, std::string>>
template_companions(std::string_view name, const std::filesystem::path& file);

/// Writes template `name` as `file` and its companion files. Refuses (InputError naming the file)
/// to replace an existing file unless `overwrite`, before writing any; returns the files written.
std::vector<std::filesystem::path>
write_template(std::string_view name, const std::filesystem::path& file, bool overwrite);

} // namespace mw::io
