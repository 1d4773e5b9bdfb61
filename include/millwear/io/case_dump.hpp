#pragma once
/// \file
/// The resolved case as TOML: every key the case uses, with the value the run uses (defaults
/// filled in, `--set` overrides applied, file paths resolved). Written into every result file
/// (/provenance, docs/output.md), and a valid case file itself: parse_case_string() of it gives
/// the same case.
#include "millwear/io/case.hpp"

#include <string>

namespace mw::io {

std::string resolved_case_toml(const CaseSpec& c);

} // namespace mw::io
