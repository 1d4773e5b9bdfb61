/// \file
/// `millwear init`: the case templates (texts generated from src/io/templates/ at build time).
#include "millwear/io/templates.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <fstream>
#include <system_error>
#include <utility>

namespace mw::io {
namespace detail {
extern const std::pair<std::string_view, std::string_view> case_templates[];
extern const std::size_t n_case_templates;
extern const std::string_view lethabo_lifter_csv;
} // namespace detail

namespace {

std::string_view raw_template(std::string_view name) {
    for (std::size_t k = 0; k < detail::n_case_templates; ++k)
        if (detail::case_templates[k].first == name) return detail::case_templates[k].second;
    std::string names;
    for (const auto& n : template_names()) names += (names.empty() ? "" : ", ") + n;
    throw InputError("--template", std::string(name),
                     fmt::format("unknown template; the templates are: {}", names));
}

std::filesystem::path lifter_file(const std::filesystem::path& file) {
    return file.parent_path() / (file.stem().string() + "_lifter.csv");
}

void replace_all(std::string& s, std::string_view from, const std::string& to) {
    for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
        s.replace(at, from.size(), to);
}

} // namespace

std::vector<std::string> template_names() {
    std::vector<std::string> out;
    for (std::size_t k = 0; k < detail::n_case_templates; ++k)
        out.emplace_back(detail::case_templates[k].first);
    return out;
}

std::string template_text(std::string_view name, const std::filesystem::path& file) {
    std::string s(raw_template(name));
    replace_all(s, "{{file}}", file.filename().string());
    replace_all(s, "{{stem}}", file.stem().string());
    replace_all(s, "{{lifter}}", lifter_file(file).filename().string());
    return s;
}

std::vector<std::pair<std::filesystem::path, std::string>>
template_companions(std::string_view name, const std::filesystem::path& file) {
    const std::string text(raw_template(name));
    std::vector<std::pair<std::filesystem::path, std::string>> out;
    if (text.find("{{lifter}}") != std::string::npos)
        out.emplace_back(lifter_file(file), std::string(detail::lethabo_lifter_csv));
    return out;
}

std::vector<std::filesystem::path>
write_template(std::string_view name, const std::filesystem::path& file, bool overwrite) {
    std::vector<std::pair<std::filesystem::path, std::string>> files;
    files.emplace_back(file, template_text(name, file));
    for (auto& f : template_companions(name, file)) files.push_back(std::move(f));
    for (const auto& [path, text] : files) {
        std::error_code ec;
        if (!overwrite && std::filesystem::exists(path, ec))
            throw InputError(path.string(), "(file)",
                             "exists; millwear init does not replace a file (give another -o, "
                             "or --force to replace it)");
        if (std::filesystem::is_directory(path, ec))
            throw InputError(path.string(), "(file)", "is a folder");
    }
    std::vector<std::filesystem::path> written;
    for (const auto& [path, text] : files) {
        std::ofstream o(path, std::ios::binary | std::ios::trunc);
        if (!o || !(o << text) || !o.flush())
            throw InputError(path.string(), "(file)", "cannot be written");
        written.push_back(path);
    }
    return written;
}

} // namespace mw::io
