#pragma once
/// \file
/// Where a result came from (docs/output.md "/provenance"): the program, the machine, the command
/// line, the case file's text and the case as resolved, and the checkpoints a resumed run
/// continues.
#include "millwear/output/h5file.hpp"

#include <mpi.h>

#include <filesystem>
#include <string>
#include <vector>

namespace mw::sim {

struct Provenance {
    std::string command_line;           ///< the program's arguments, shell-quoted
    std::vector<std::string> overrides; ///< every `--set KEY=VALUE`, as given
    std::filesystem::path case_file;    ///< as given on the command line
    std::string case_text;              ///< the case file's full text, read at the start
    std::string case_resolved;          ///< io::resolved_case_toml of the case as run
    std::string started_utc;            ///< ISO 8601, when the run started
    /// the checkpoints this run continues, oldest first (one line each: path, step, time, when
    /// written); empty for a run from the start
    std::vector<std::string> resume_chain;
};

/// The program's version ("0.1.0") and the git commit it was built from ("unknown" outside a
/// git checkout, "-dirty" appended when the tree had uncommitted changes).
const char* millwear_version() noexcept;
const char* millwear_commit() noexcept;

/// The current time as ISO 8601 UTC ("2026-12-25T07:18:03Z").
std::string utc_now();
/// argv as one shell-quoted line.
std::string command_line(int argc, const char* const* argv);
/// The case file's text (empty with a note when it cannot be read).
std::string read_text(const std::filesystem::path& file);

/// Collective: writes /provenance (attributes, and the two texts as string datasets
/// case_text and case_resolved) with the rank count and the hosts of all ranks.
void write_provenance(output::H5File& file, const Provenance& p, MPI_Comm comm);

} // namespace mw::sim
