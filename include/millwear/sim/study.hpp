#pragma once
/// \file
/// Studies (docs/studies.md): a study file names cases run one after the other (its stages), each
/// with its own overrides, a stage's lifters optionally taken from an earlier stage's result
/// (lifters.from), and a sweep that makes the cartesian product of the stages with lists of
/// values. `millwear study STUDY.toml -o DIR` runs every stage in-process with run_case, writing
/// DIR/NAME.h5, skips a stage whose result is complete and of the same case text and overrides,
/// resumes one with a checkpoint, and writes the tables DIR/study.csv, DIR/steps.csv and
/// DIR/study.md.
#include "millwear/sim/run.hpp"

#include <mpi.h>

#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace mw::sim {

/// One stage of a study after the sweep is expanded.
struct StudyStage {
    std::string name;                ///< unique: the stage's name, then the sweep values
    std::string base;                ///< the name as the study file writes it
    std::string key;                 ///< "study.stage.K" of its [[study.stage]] table
    std::filesystem::path case_file; ///< absolute
    std::vector<std::string> sets;   ///< KEY=VALUE: the stage's, then the sweep's, then --set's
    std::vector<std::string> sweep;  ///< the sweep's KEY=VALUE of this stage (empty: no sweep)
    std::optional<std::size_t> from; ///< index of the stage whose result gives the lifters
    std::string from_step;           ///< "last" or a wear step number
};

struct Study {
    std::filesystem::path file; ///< the study file as given
    std::string title;
    std::vector<std::string> sweep_keys; ///< the [study.sweep] keys, in the file's order
    std::vector<StudyStage> stages;      ///< in run order (stage-major, then sweep values)
};

/// Reads and checks a study file. `extra` are the command line's `--set [STAGE:]KEY=VALUE`:
/// without "STAGE:" for every stage, with it for the stages of that name (before the sweep
/// expands it). Every stage's case is loaded with its overrides (a chained stage without its
/// lifters.from, whose file does not exist yet), so that a bad key stops the study before any
/// stage runs. InputError naming the study file and the key for an unknown key, a missing case,
/// duplicate names, a lifters_from that names no earlier stage, a bad override.
Study load_study(const std::filesystem::path& file, const std::vector<std::string>& extra = {});

/// `millwear study --plan`: the stages as they would run, one a line ("stage K/N NAME: CASE
/// --set KEY=VALUE ... [lifters from STAGE:STEP]"), and what DIR holds of each.
void print_study_plan(const Study& s, const std::filesystem::path& dir, std::ostream& out);

struct StudyOptions {
    std::filesystem::path dir; ///< where the stages' results and the tables go (created)
    bool progress = true;      ///< the stages' progress lines (stderr)
    ProfileSolver solver;      ///< the profile update of stages with a wear cycle
    std::string command_line;  ///< for every stage's /provenance
};

/// What happened to each stage.
enum class StageOutcome { ran, resumed, skipped };

/// Runs the stages in order; collective over `comm` (all ranks run every stage). A stage whose
/// DIR/NAME.h5 is complete (no failed wear step) and was run from the same case text and the
/// same overrides (its /provenance case_text and overrides), from the same result of the stage
/// it chains from (DIR/NAME.stage.txt), is skipped; one with DIR/NAME.ckpt.h5 of the same stage
/// resumed; a stage that fails throws RunFailure naming it, leaving the finished stages in DIR.
/// Prints one line per stage on rank 0 to `log`. Then write_study_tables (rank 0).
std::vector<StageOutcome> run_study(MPI_Comm comm, const Study& s, const StudyOptions& opt,
                                    std::ostream& log);

/// Rank 0: DIR/study.csv (one row per stage: the /summary load numbers with their spreads and
/// the /wear life), DIR/steps.csv (one row per stage and wear step: every numeric attribute of
/// /wear/step_NNN), DIR/study.md (the stage table in markdown). Names the files in `log`.
void write_study_tables(const Study& s, const std::filesystem::path& dir, std::ostream& log);

} // namespace mw::sim
