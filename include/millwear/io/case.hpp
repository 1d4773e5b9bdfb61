#pragma once
/// \file
/// Typed, validated case description (the TOML case file of docs/case-reference.md). The TOML
/// parser is confined to src/io/case.cpp; the rest of the code only sees these plain aggregates, in
/// SI units, one documented member per key. Every key, its unit, default and allowed range is
/// listed in docs/case-reference.md. Every problem in a case throws mw::InputError naming the file,
/// the dotted key, the line (0 when the value came from `--set` or is missing) and what is allowed.
#include "millwear/core/error.hpp"
#include "millwear/core/types.hpp"
#include "millwear/core/vocabulary.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace mw::io {

using Real3 = std::array<Real, 3>; ///< a plain 3-vector as read from the case (x, y, z)

/// A case is a "mill case" iff it has a [mill] table; otherwise it is a generic scene.
enum class CaseKind { scene, mill };
using mw::ContactModel;
using mw::TensileMode;
enum class CriticalDiameter { shell_minus_ball, shell };
using mw::Discretisation;
enum class ShapeType { rectangle, trapezoid };
enum class WallType { plane, mesh };
using mw::Coplanarity;
enum class NegativeWear { bound, penalty };
/// How W is set: a per-window rate (no real time), a real rate with fixed real time per step,
/// calibrated on the run itself (target fractions, the thesis' bookkeeping), or a wear law of
/// the liner material in real operating time (docs/wear.md §6).
enum class WearScaling { rate, real_time, target_area_fraction, target_volume_fraction, law };
/// Where a wear step's cell energies come from: a DEM window, or the semi-empirical model of a
/// surrogate file (no DEM at all; docs/models.md §1).
enum class WearEnergies { dem, surrogate };
/// wear.fixed_nodes: which nodes a cell without energy holds (docs/physics.md §7, docs/wear.md §3).
enum class FixedNodes { thesis, isolated };
enum class FractionBasis { mass, number };
enum class CellSpacing { graded, uniform };

/// [scene]: time stepping and gravity.
/// scene.balance: what the slab rebalance equalises across the ranks.
enum class SlabBalance { count, time };

struct SceneSpec {
    Real3 gravity{0.0, -9.81, 0.0}; ///< gravitational acceleration [m/s^2]
    std::optional<Real> dt;         ///< explicit time step [s]; excludes dt_fraction
    Real dt_fraction = 0.1;         ///< dt = dt_fraction * 2 sqrt(m_min/k_n), in (0, 0.5] [-]
    Real skin = 0.8;                ///< Verlet skin / smallest ball radius, in (0, 4] [-]
    /// What the slabs of a run on several ranks balance (docs/parallel.md §5): the balls
    /// ("count", reproducible) or each rank's measured compute time ("time")
    SlabBalance balance = SlabBalance::count;
    std::optional<Real> duration;      ///< simulated time of a generic scene [s]
    std::optional<std::int64_t> steps; ///< number of steps of a generic scene (excludes duration)
};

/// [contact.linear]: spring-dashpot-slider parameters (docs/physics.md §2, thesis 3.4-3.7).
struct LinearContactSpec {
    Real k_n = 0.0;                       ///< normal stiffness [N/m], > 0
    Real k_t = 0.0;                       ///< tangential stiffness [N/m], >= 0 (default 0.75 k_n)
    Real tangential_damping_ratio = 0.75; ///< C_t / C_n [-], >= 0
};

/// [contact]: which law and how it treats tension.
struct ContactSpec {
    ContactModel model = ContactModel::linear;
    TensileMode tensile = TensileMode::clamp; ///< clamp: F_n >= 0; allow: exact restitution
    std::optional<LinearContactSpec> linear;  ///< present iff [contact.linear] was given
    /// Largest fold between two mesh facets that share an edge (the angle between their normals)
    /// up to which they are one smooth surface, on which a ball has one contact [deg], in [0, 90)
    /// (geometry::default_smooth_fold_deg, docs/geometry.md §2)
    Real smooth_fold_deg = 30.0;
};

/// [[materials]]
struct MaterialSpec {
    std::string name;
    std::optional<Real> density;        ///< [kg/m^3], required for particle materials
    std::optional<Real> youngs_modulus; ///< [Pa], required for every material under "hertz"
    Real poisson_ratio = 0.3;           ///< [-], in (-1, 0.5)
};

/// [[interactions]]: one per unordered pair of materials.
struct InteractionSpec {
    std::array<std::string, 2> pair; ///< material names (order irrelevant)
    Real friction = 0.0;             ///< Coulomb coefficient mu [-], >= 0
    Real restitution = 0.5;          ///< coefficient of restitution e [-], in (0, 1]
};

/// [[particles]]: explicit balls.
struct ParticleSpec {
    Real3 position{};         ///< [m]
    Real3 velocity{};         ///< [m/s]
    Real3 angular_velocity{}; ///< [rad/s]
    Real radius = 0.0;        ///< [m], > 0
    std::string material;
};

/// [[walls]]: static walls fixed in the laboratory frame.
struct WallSpec {
    WallType type = WallType::plane;
    Real3 point{};               ///< plane: a point on the plane [m]
    Real3 normal{0.0, 1.0, 0.0}; ///< plane: unit normal pointing to the particle side
    std::filesystem::path file;  ///< mesh: STL/OFF file, resolved, exists
    Real scale = 1.0;            ///< mesh: factor applied to the file's coordinates [-]
    Real3 offset{};              ///< mesh: translation applied after scaling [m]
    std::string material;
};

/// [output]
struct OutputSpec {
    std::filesystem::path file = "out.h5"; ///< result file, relative to the case file's folder
    std::int64_t trajectory_every = 0;     ///< steps between trajectory frames (0 = none)
    std::int64_t checkpoint_every = 0;     ///< steps between checkpoints (0 = only on signals)
    std::int64_t timeseries_every = 100;   ///< steps between /timeseries samples (0 = none)
    bool xdmf = true;                      ///< write an XDMF companion file
    bool ball_energies = false;     ///< /particles/final impact / abrasion energy of every ball
    Real progress_interval = 10.0;  ///< wall seconds between progress lines [s]
    Real force_threshold = 0.05;    ///< lifter-force noise threshold for toe/shoulder [N]
    bool spectra = true;            ///< [output.spectra] enabled: impact-energy spectra
    std::int64_t spectra_bins = 60; ///< [output.spectra] bins: log bins
    Real spectra_e_min = 1e-9;      ///< [output.spectra] e_min: lowest bin edge [J]
    Real spectra_e_max = 10.0;      ///< [output.spectra] e_max: highest bin edge [J]
    bool pdp = true;                ///< [output.pdp] enabled: position density plot
    std::int64_t pdp_nx = 100;      ///< [output.pdp] nx: cells along x
    std::int64_t pdp_ny = 100;      ///< [output.pdp] ny: cells along y
    std::int64_t pdp_every = 10;    ///< [output.pdp] every: steps between samples
    /// [output.kinematics] sector_from_deg, sector_to_deg: the sector of mill angles of the
    /// tangential-velocity fit (/kinematics, the /wear table) [deg], 0 <= from < to <= 360
    Real kinematics_from_deg = 175.0, kinematics_to_deg = 185.0;
    /// blocks: the recording blocks each wear step's window is split into for the spread of
    /// the /wear table's scalars, in [1, 64]
    std::int64_t blocks = 4;
    std::vector<GlobalId> trace_ids; ///< [output.trace] ids: particles whose paths are kept
    std::int64_t trace_every = 10;   ///< [output.trace] every: steps between samples
};

/// [mill.speed]
struct SpeedSpec {
    std::optional<Real> fraction_critical; ///< N / N_c [-], in (0, 2]; excludes rpm
    std::optional<Real> rpm;               ///< [rev/min], > 0
    CriticalDiameter critical_diameter = CriticalDiameter::shell_minus_ball;
};

/// [mill]
struct MillSpec {
    Real diameter = 0.0;           ///< shell inner diameter D [m]
    Real length = 0.0;             ///< axial length L [m]
    std::string material;          ///< shell material
    std::string end_wall_material; ///< defaults to material
    SpeedSpec speed;
};

/// [lifters.shape]
struct LifterShapeSpec {
    ShapeType type = ShapeType::rectangle;
    Real width = 0.0;            ///< base width along the shell [m]
    Real height = 0.0;           ///< radial height [m]
    Real front_angle_deg = 90.0; ///< leading face angle to the shell [deg], (0, 90]
    Real back_angle_deg = 90.0;  ///< trailing face angle to the shell [deg], (0, 90]
};

/// [[lifters.operators]] type (docs/case-reference.md, docs/geometry.md §4b)
enum class ProfileOpType { shim, raise, reverse };

/// One [[lifters.operators]] entry, applied in order to the profile that was read.
struct ProfileOpSpec {
    ProfileOpType type = ProfileOpType::raise;
    Real height = 0.0;     ///< shim: the bar [m], > 0; raise: the uniform change [m]; reverse: 0
    std::int64_t line = 0; ///< line of its table in the case file (0 from --set)
};

/// lifters.from = "RESULT.h5:STEP": the profile of /wear/step_NNN of an earlier run.
struct LiftersFromSpec {
    std::filesystem::path file;       ///< resolved, exists
    std::optional<std::int64_t> step; ///< NNN; absent: "last", the profile after the last step
    std::string text;                 ///< as written (messages, the result's record)
};

/// One [[lifters.kinds]] entry: a lifter kind of a mill with mixed lifters
/// (docs/case-reference.md `[[lifters.kinds]]`, docs/geometry.md §4c). At most one source; none:
/// the kind starts from the case's lifter (lifters' source after [[lifters.operators]]).
struct LifterKindSpec {
    std::optional<std::filesystem::path> profile;     ///< (s, h) table, resolved, exists
    std::optional<std::filesystem::path> height_grid; ///< h(s, z) grid file, resolved, exists
    std::optional<LiftersFromSpec> from;              ///< a stored wear step
    std::vector<ProfileOpSpec> operators;             ///< its [[lifters.kinds.operators]], in order
    std::int64_t line = 0; ///< line of its table in the case file (0 from --set)
    bool has_source() const noexcept { return profile || height_grid || from; }
};

/// [lifters]
struct LifterSpec {
    std::int64_t count = 0;
    std::optional<std::filesystem::path> profile;     ///< (s, h) table, resolved, exists
    std::optional<LifterShapeSpec> shape;             ///< analytic shape
    std::optional<std::filesystem::path> height_grid; ///< h(s, z) grid file, resolved, exists
    std::optional<LiftersFromSpec> from;              ///< a stored wear step
    std::vector<ProfileOpSpec> operators;             ///< [[lifters.operators]], in order
    /// wear cells around the profile; absent = the profile's own nodes (20 for a shape)
    std::optional<std::int64_t> segments;
    /// how `segments` cells are spaced inside each straight piece of the profile: cosine-graded
    /// (smallest at the corners) or equal; only with segments
    CellSpacing cell_spacing = CellSpacing::graded;
    std::int64_t axial_segments = 1; ///< wear cells along the mill
    Discretisation discretisation = Discretisation::vertical;
    std::optional<std::array<Real, 2>> pivot; ///< (s_o, h_o) [m], radial discretisation only
    std::string material;                     ///< defaults to mill.material
    Real angle_offset_deg = 0.0;              ///< mill angle of lifter 0's leading edge at t=0
    /// [[lifters.kinds]]; empty: one kind, the case's lifter
    std::vector<LifterKindSpec> kinds;
    /// lifter k is of kind pattern[k mod len]; entries in [0, max(1, kinds) - 1]
    std::vector<std::int64_t> pattern{0};
    /// number of lifter kinds (1 without [[lifters.kinds]])
    std::size_t n_kinds() const noexcept { return kinds.empty() ? 1 : kinds.size(); }
};

/// [[charge.sizes]]
struct SizeClassSpec {
    Real diameter = 0.0; ///< [m]
    Real fraction = 0.0; ///< mass or number fraction (ChargeSpec::fraction_by) [-]
};

/// [charge]
struct ChargeSpec {
    std::optional<Real> filling;       ///< J, fraction of mill volume, (0, 0.6]; excludes count
    Real porosity = 0.4;               ///< bed porosity used with filling, (0, 1)
    std::optional<std::int64_t> count; ///< number of balls
    std::string material;
    /// what the size fractions are shares of: the charge mass (a plant's make-up) or the number
    FractionBasis fraction_by = FractionBasis::mass;
    std::vector<SizeClassSpec> sizes; ///< fractions sum to 1 within 0.01 (then scaled to 1)
    std::uint64_t seed = 1;           ///< insertion random seed
    /// J of the free volume pi R^2 L - lifter volume (the ball count follows the lifters)
    /// instead of the shell volume pi R^2 L; only with filling
    bool hold_filling = false;
};

/// [run]
struct RunSpec {
    Real settle_revolutions = 0.0; ///< >= 0, fractional allowed
    Real record_revolutions = 0.0; ///< > 0, fractional allowed
};

/// [wear.objective] (docs/physics.md §7, thesis 4.15-4.20)
struct ObjectiveSpec {
    Real lambda = 10.0; ///< circumferential smoothing weight, >= 0
    Real alpha = 0.0;   ///< circumferential initial-slope weight, >= 0
    Real beta = 1000.0; ///< exponent of the negative-wear penalty [1/cm], >= 0
    Real delta = 10.0;  ///< axial smoothing weight, >= 0
    /// kappa, in [0, 1000]: the axial smoothing relative to the grid, added to delta in 3D as
    /// kappa ds^2 dz^4 (mean cell sides in the optimiser's length unit); it holds the odd-even
    /// mode along z of a coplanar update (docs/wear.md "3D: coplanarity and the axial
    /// smoothing"); no effect with one axial cell
    Real axial_smoothing = 0.1;
    Real gamma = 0.0; ///< axial initial-slope weight, >= 0
    Coplanarity coplanarity = Coplanarity::enforce;
    Real coplanarity_weight = 1e6; ///< penalty weight when coplanarity = "penalty", > 0
    NegativeWear negative_wear = NegativeWear::bound;
    /// sum V' = sum V as a constraint of the update (docs/wear.md §3); false: least squares alone
    bool conserve_volume = true;
    std::string tao_options;                ///< raw PETSc options, e.g. "-tao_type bqnls"
    std::map<std::string, std::string> tao; ///< [wear.objective.tao]: option (no dash) -> value
};

/// A wear law of a liner material (docs/wear.md §6): V = W (a_impact E_impact + a_abrasion
/// E_abrasion) with the energies booked per second of operation times the real operating time,
/// i.e. W in m^3 per J of weighted energy in real time. Read from a law file (`wear.law =
/// "PATH"`) or given inline ([wear.law]); `millwear calibrate` writes one.
struct WearLaw {
    std::string material;       ///< the liner material's name (free text)
    Real W = 0;                 ///< [m^3/J] of weighted energy, real operating time
    Real a_impact = 1.0;        ///< [-]
    Real a_abrasion = 0.1;      ///< [-]
    std::filesystem::path file; ///< the law file (resolved); empty when given inline
    /// where it was calibrated (all optional in a hand-written law)
    std::string cal_case;     ///< the calibrating case file
    std::string cal_measured; ///< area_fraction, volume_fraction or max_height
    Real cal_value = 0;       ///< the measured value (fraction, or m)
    Real cal_life_hours = 0;  ///< the measured life [h]
    std::string cal_date;     ///< UTC date and time of the calibration
    std::string cal_commit;   ///< commit of the millwear that calibrated it
    Real cal_trial_W = 0;     ///< the trial W of the calibrating run [m^3/J]
    Real cal_trial_hours = 0; ///< hours at which the trial run reached the value [h]
};

/// Reads a law file (TOML, docs/case-reference.md "[wear.law]"); InputError naming the file and
/// the key for a missing, unknown or mistyped key or a unit other than m^3/J or mm^3/J.
WearLaw read_wear_law(const std::filesystem::path& file);
/// The law file text of a law (what `millwear calibrate -o` writes).
std::string wear_law_toml(const WearLaw& law);

/// How many hours each wear step stands for: fixed (wear.hours_per_step) or adaptive, the step
/// whose predicted wear removes at most wear.max_depth_per_step at any node.
enum class WearTime { fixed, adaptive };

/// Replacement criteria of [wear.life] (any of them; NaN = not set). The run stops at the first
/// one met; its time is interpolated within the step.
struct LifeSpec {
    Real max_height = std::numeric_limits<Real>::quiet_NaN();      ///< [m] highest node down to it
    Real min_thickness = std::numeric_limits<Real>::quiet_NaN();   ///< [m] above wear.y_min
    Real power_drop = std::numeric_limits<Real>::quiet_NaN();      ///< [-] vs the first window
    Real shoulder_drop = std::numeric_limits<Real>::quiet_NaN();   ///< [deg] vs the first window
    Real area_fraction = std::numeric_limits<Real>::quiet_NaN();   ///< [-] cross-section lost
    Real volume_fraction = std::numeric_limits<Real>::quiet_NaN(); ///< [-] lifter volume lost
    bool any() const noexcept {
        return !std::isnan(max_height) || !std::isnan(min_thickness) || !std::isnan(power_drop) ||
               !std::isnan(shoulder_drop) || !std::isnan(area_fraction) ||
               !std::isnan(volume_fraction);
    }
};

/// [wear]: V(i, j) = W (a_impact E_impact + a_abrasion E_abr) per cell (docs/physics.md §6,
/// thesis 4.6), W from one of the scalings (W_sim = W_real T_real / T_window for real_time, 4.5.1).
struct WearSpec {
    std::int64_t steps = 0; ///< wear steps (DEM run + profile update each)
    Real a_impact = 1.0;    ///< weight of the impact energy [-]
    Real a_abrasion = 0.1;  ///< weight of the abrasion energy [-]
    WearScaling scaling = WearScaling::rate;
    Real rate = 0.0;                    ///< W_sim [m^3/J] (scaling = rate)
    Real rate_real = 0.0;               ///< W_real [m^3/J] (scaling = real_time)
    Real real_time = 0.0;               ///< T_real per wear step [s] (scaling = real_time)
    Real target_fraction = 0.0;         ///< area or volume fraction lost over all steps
    std::optional<WearLaw> law;         ///< scaling = law
    WearTime time = WearTime::adaptive; ///< with a law
    Real hours_per_step = 0;            ///< [h] (time = fixed)
    Real max_depth_per_step = 0.0025;   ///< [m] (time = adaptive; docs/wear.md §6)
    LifeSpec life;
    Real y_min = 0.0; ///< backing height, lowest allowed node height [m]
    /// "thesis": every node of a cell without energy stays put; "isolated" (default): only a node
    /// all of whose cells have none (docs/wear.md §3 says why)
    FixedNodes fixed_nodes = FixedNodes::isolated;
    /// A profile update that did not converge stops the run (exit 1) after the checkpoint and
    /// the result so far are written; false: a warning only.
    bool require_convergence = true;
    ObjectiveSpec objective;
    WearEnergies energies = WearEnergies::dem;
    std::filesystem::path surrogate; ///< model file of `millwear surrogate fit` (energies =
                                     ///< "surrogate"), resolved, exists
};

/// The whole case.
struct CaseSpec {
    CaseKind kind = CaseKind::scene;
    std::filesystem::path source; ///< the case file (name used in messages)
    std::string title;            ///< optional free text
    SceneSpec scene;
    ContactSpec contact;
    std::vector<MaterialSpec> materials;
    std::vector<InteractionSpec> interactions;
    std::vector<ParticleSpec> particles;
    std::vector<WallSpec> walls;
    OutputSpec output;
    std::optional<MillSpec> mill; ///< present iff kind == mill
    std::optional<LifterSpec> lifters;
    std::optional<ChargeSpec> charge;
    std::optional<RunSpec> run; ///< present iff kind == mill
    std::optional<WearSpec> wear;

    bool is_mill() const noexcept { return kind == CaseKind::mill; }
    /// Index of a material by name, or -1.
    int material_index(std::string_view name) const noexcept;
    /// The interaction of two materials (either order), or nullptr.
    const InteractionSpec* interaction(std::string_view a, std::string_view b) const noexcept;
};

/// One `--set KEY=VALUE` override. The value is parsed as a TOML value (number, bool, string
/// with or without quotes, array, inline table); anything that is not valid TOML is a string.
struct Override {
    std::string key;
    std::string value;
};

/// Splits "KEY=VALUE"; throws InputError("--set", ...) when there is no '=' or the key is empty
/// or malformed.
Override parse_override(std::string_view key_equals_value);

/// Parses a case from a TOML buffer, applies the overrides, validates everything. Relative file
/// paths are resolved against `base_dir` (the case file's folder) and must exist.
/// \param name_for_messages  the file name used in error messages
CaseSpec parse_case_string(std::string_view toml, const std::filesystem::path& name_for_messages,
                           std::span<const Override> overrides = {},
                           const std::filesystem::path& base_dir = {});

/// Reads `file` and calls parse_case_string with its folder as base_dir.
CaseSpec load_case(const std::filesystem::path& file, std::span<const Override> overrides = {});

/// Every key pattern the loader knows ("charge.sizes.*.diameter"; "*" = array index, or any
/// option name under wear.objective.tao). Used for unknown-key checks and by the docs test.
std::span<const std::string_view> known_keys() noexcept;

/// The name in `names` a mistyped `word` most likely meant: the nearest by edit distance when it
/// is at most max(2, |word| / 3) edits away, else the only name `word` is a prefix of; empty when
/// none is close (unknown keys of a case, unknown subcommands of `millwear`).
std::string closest_name(std::string_view word, std::span<const std::string> names);

/// Critical time step of the linear law, 2 sqrt(m_min / k_n) [s] (docs/physics.md §2, thesis 3.8),
/// m_min = rho 4/3 pi r^3 the smallest ball mass of the case (explicit particles and charge
/// sizes). Returns 0 when the case has no [contact.linear] or no ball.
Real critical_time_step(const CaseSpec& c) noexcept;

} // namespace mw::io
