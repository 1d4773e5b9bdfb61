#pragma once
/// \file
/// The two kinds of failure the program distinguishes (exit codes: README "Using it",
/// docs/robustness.md): InputError -> exit 2 (bad input; names file, dotted key, line and what is
/// allowed), any other std::exception -> exit 1.
#include <cstdint>
#include <stdexcept>
#include <string>

namespace mw {

class InputError : public std::runtime_error {
public:
    /// \param file  the file the bad value came from (case file, profile table, mesh, ...)
    /// \param key   dotted key (`charge.sizes.0.diameter`) or column/record name
    /// \param why   what is wrong and what is allowed, e.g. "must be in (0, 0.6], got 0.8"
    /// \param line  1-based line in `file`, 0 when unknown
    InputError(std::string file, std::string key, std::string why, std::int64_t line = 0)
        : std::runtime_error(compose(file, key, why, line))
        , file_(std::move(file))
        , key_(std::move(key))
        , why_(std::move(why))
        , line_(line) {}

    const std::string& file() const noexcept { return file_; }
    const std::string& key() const noexcept { return key_; }
    const std::string& why() const noexcept { return why_; }
    std::int64_t line() const noexcept { return line_; }

private:
    static std::string compose(const std::string& file, const std::string& key,
                               const std::string& why, std::int64_t line) {
        std::string s;
        s.reserve(file.size() + key.size() + why.size() + 24);
        s.append(file);
        if (line > 0) s.append(":").append(std::to_string(line));
        s.append(": ").append(key).append(": ").append(why);
        return s;
    }
    std::string file_, key_, why_;
    std::int64_t line_ = 0;
};

/// A run that cannot go on (instability, lost balls, invalid worn mesh): exit 1.
class RunFailure : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

} // namespace mw
