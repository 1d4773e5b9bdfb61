#pragma once
/// \file
/// The lifters a mill case runs with: the source it names (lifters.profile, [lifters.shape],
/// lifters.height_grid, or lifters.from, a wear step stored by an earlier run), then its
/// [[lifters.operators]] in order, each checked to leave a lifter that fits the mill
/// (docs/case-reference.md `[lifters]`, docs/geometry.md §4b). `millwear profile` writes every
/// stage; the scene builds its lifter grid from the last.
#include "millwear/core/types.hpp"
#include "millwear/io/case.hpp"
#include "millwear/liner/lifter_grid.hpp"

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace mw::sim {

/// The profile of one stored wear step (lifters.from = "FILE:STEP").
struct StoredProfile {
    liner::HeightTable table;         ///< s rows (/wear/step_NNN/s), z columns (/cells/z_nodes), h
    std::int64_t step = 0;            ///< NNN that was read
    std::int64_t steps = 0;           ///< the /wear attribute `steps` of that file (K)
    Real service_hours = 0;           ///< age of that profile [h]
    bool service_hours_given = false; ///< the file said (else the age is 0)
};

/// Reads /wear/step_NNN/height and s [n+1, m+1] and /cells/z_nodes [m+1] of a result file
/// (docs/output.md); `step` absent = K, the profile after the last step. The profile's age is
/// the `service_hours` attribute of the step before (/wear/step_{NNN-1}: service hours are
/// cumulative at the end of a step), for step 0 the file's /summary `start_service_hours`; 0
/// where the file has none. Throws mw::InputError(file, dataset, ...) when the file, the step
/// or a dataset is missing or malformed, or the nodes' s differ along z (radial discretisation
/// with several axial cells: no common s rows). Plain HDF5, no MPI: every rank may read.
StoredProfile read_wear_step(const std::filesystem::path& file, std::optional<std::int64_t> step);

/// One stage of the lifter profile: as read, then after each operator. Exactly one of profile
/// (a 2D cross-section, extruded along the mill) and table (a height table h(s, z)).
struct LifterStage {
    std::string label; ///< "lifters.profile ...", "lifters.operators.0: shim 0.05 m", ...
    std::optional<liner::Profile> profile;
    std::optional<liner::HeightTable> table;
    Real tilt_deg = 0; ///< shim: the tilt of the lifter [deg]
};

struct LifterSource {
    std::vector<LifterStage> stages;     ///< [0] as read, then one per operator
    std::optional<StoredProfile> stored; ///< with lifters.from
};

/// The stages of a mill case's lifters (the case must have [lifters]). The fit check
/// (liner::check_lifter_fits) runs on every stage when the case has operators, naming the
/// source key for stage 0 and `lifters.operators.K` after operator K.
LifterSource lifter_source(const io::CaseSpec& c);

/// The stages of every [[lifters.kinds]] entry K of a mill case (empty without them): a kind
/// with its own source (profile, height_grid, from) starts from it, a kind without from the case's
/// lifter (lifter_source(c)'s last stage, its stages included); then the kind's operators, keys
/// `lifters.kinds.K.operators.J`, each checked to fit as lifter_source does.
std::vector<LifterSource> kind_sources(const io::CaseSpec& c);

/// The wear grid of a stage with the case's grid options (lifters.segments, axial_segments,
/// discretisation, pivot): a height table (lifters.from, lifters.height_grid, or a kind's) keeps
/// its nodes, so the run starts from the stored heights bit for bit.
liner::LifterGrid lifter_grid(const io::CaseSpec& c, const LifterStage& stage);

/// Cross-section area above the shell of a stage [m^2]: the mean over its z columns.
Real stage_area(const LifterStage& stage, Real radius);
/// Largest height of a stage [m].
Real stage_max_height(const LifterStage& stage);

/// `millwear profile`: writes stage K of `src` to dir/stage_K.csv (a profile table s_m,h_m, or
/// a height table s_m,z... for a table; readable as lifters.profile / lifters.height_grid) and
/// prints one line per stage to `out`.
void write_lifter_stages(const io::CaseSpec& c, const LifterSource& src,
                         const std::filesystem::path& dir, std::ostream& out);

} // namespace mw::sim
