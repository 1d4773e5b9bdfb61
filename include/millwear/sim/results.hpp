#pragma once
/// \file
/// Samplers of a run (time series, trajectory frames, position density, trace paths) and the
/// reduction of everything booked into the result file (docs/output.md).
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/output/xdmf.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/provenance.hpp"
#include "millwear/sim/scene.hpp"
#include "millwear/sim/wear_cycle.hpp"

#include <array>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace mw::sim {

struct RunTotals {
    EnergyState e0, e1;           ///< energies at the start and at the end
    std::int64_t steps = 0;       ///< steps of the whole run
    std::int64_t timed_steps = 0; ///< steps this invocation ran (less after --resume)
    double step_seconds = 0;      ///< wall time inside Engine::step of those (max over ranks) [s]
    double setup_seconds = 0;     ///< [s]
    std::int64_t n_particles = 0;
};

/// Residual of the energy balance of docs/physics.md §4 between e0 and e1 [J]:
/// Δ(kinetic + potential + stored) + Δimpact + Δabrasion + Δquadrature − Δdrive work
/// (EnergyState::total() of e1 less that of e0). The contacts' quadrature remainder is a term of
/// its own; what is left is the part of the integrator's error that no contact books: the
/// kick of the other forces on a contact's bodies, and the normal springs' quadrature
/// (docs/contact.md §7).
Real energy_balance_residual(const EnergyState& e0, const EnergyState& e1);

/// Relative closure error of the energy balance: energy_balance_residual() / scale, where scale
/// is the largest of the drive work, the dissipation (impact + abrasion) and the initial energy
/// of motion (kinetic + stored).
Real energy_balance_error(const EnergyState& e0, const EnergyState& e1);

/// Toe and shoulder of one lifter from its force per 1-degree bin (docs/physics.md §5; the driver
/// passes the magnitude of the time-averaged normal and tangential force; NaN: the lifter was
/// never in that bin). The toe is where the force rises above `threshold` for the first time after
/// 90 degrees (and stays above for 3 degrees), the shoulder where it falls back to or below it
/// for more than 5 degrees (shorter noisy gaps do not end the loaded arc). Both crossings are
/// placed linearly between the centres of the bins either side of them, so a crossing inside a
/// bin is not rounded to a bin centre. A rise counts only where the bin before it was seen below
/// the threshold. {NaN, NaN} when the curve never rises above the threshold, never falls back, or
/// when a crossing was not seen: no seen rise, or a NaN bin inside the loaded arc or in the 5
/// degrees after it (a lifter that did not pass both toe and shoulder in the record).
std::pair<Real, Real> toe_and_shoulder(std::span<const Real> force_by_degree, Real threshold);

/// Circular statistics of angles in degrees (NaN values skipped): the mean direction in
/// [0, 360), and the earliest and latest angle measured from it (so 358 and 2 give mean 0,
/// earliest 358, latest 2). All NaN when no value is finite.
struct CircularStats {
    Real mean = std::numeric_limits<Real>::quiet_NaN();
    Real earliest = std::numeric_limits<Real>::quiet_NaN();
    Real latest = std::numeric_limits<Real>::quiet_NaN();
    int count = 0; ///< finite values
};
CircularStats circular_stats_deg(std::span<const Real> deg);

/// Toe and shoulder of a mill's lifters from their force curves (docs/physics.md §5).
struct LifterAngles {
    std::vector<Real> toe, shoulder; ///< per lifter [deg], NaN: not both crossings recorded
    CircularStats toe_lifters, shoulder_lifters; ///< over the lifters that have a value
    /// the sample-weighted mean over all lifters per degree (every lifter's visits pooled) [N]
    std::vector<Real> pooled_normal, pooled_tangential;       ///< [360], NaN: no lifter in the bin
    Real toe_pooled = std::numeric_limits<Real>::quiet_NaN(); ///< from |pooled| [deg]
    Real shoulder_pooled = std::numeric_limits<Real>::quiet_NaN(); ///< from |pooled| [deg]
    /// every lifter recorded in every degree (a window of at least one revolution)
    bool full_revolution = false;
    /// The reported toe and shoulder: the circular mean over lifters when full_revolution, else
    /// the pooled curve's (no lifter's own curve covers the circle) [deg]
    Real toe_mean = std::numeric_limits<Real>::quiet_NaN();
    Real shoulder_mean = std::numeric_limits<Real>::quiet_NaN();
    std::string source = "lifters";    ///< where toe_mean comes from: "lifters" or "pooled"
    std::vector<std::string> warnings; ///< for the screen summary and /summary `warnings`
};
/// From the time-averaged normal and tangential force [n_lifters * 360] (NaN: no sample) and the
/// samples per bin [n_lifters * 360]; toe and shoulder of each lifter from the magnitude of its
/// averages, the pooled curve from the sample-weighted averages. `revolutions` (the record's
/// length) is only quoted in the warning of a short record.
LifterAngles lifter_angles(std::span<const Real> force_normal,
                           std::span<const Real> force_tangential,
                           std::span<const std::int64_t> samples, int n_lifters, Real threshold,
                           Real revolutions);

/// Collective: the short summary of a committed result file printed at the end of a run (power
/// in kW beside Morrell's, toe and shoulder with how they were found, energy balance, the wear
/// life if any, the warnings), read back from the file; with `warnings_only`, just the warnings,
/// one "[millwear] warning: ..." line each.
std::string result_summary(MPI_Comm comm, const std::filesystem::path& result,
                           bool warnings_only = false);

/// The reduced records of the current recording window of a mill (collective).
struct WindowSummary {
    Real torque = 0;            ///< time-averaged drive torque [N m]
    Real power = 0;             ///< omega * torque [W]
    Real power_dissipation = 0; ///< dissipated energy / window length [W]
    Real window = 0;            ///< window length [s]
    int n_lifters = 0;
    std::vector<Real> force_normal, force_tangential; ///< [n_lifters * 360], NaN: no sample
    std::vector<Real> force_magnitude; ///< |(normal, tangential)| of the averages [N]
    /// mean force per ball contact in each bin, the thesis' (5.5) [N]
    std::vector<Real> force_normal_per_contact, force_tangential_per_contact;
    LifterAngles angles; ///< toe and shoulder per lifter, pooled, and the reported pair
    Real toe_mean = 0, shoulder_mean = 0;           ///< angles.toe_mean, angles.shoulder_mean [deg]
    int n = 0, m = 0;                               ///< wear cells
    std::vector<Real> facet_impact, facet_abrasion; ///< [n_facets] [J]
    std::vector<Real> cell_impact_by_lifter, cell_abrasion_by_lifter; ///< [n_lifters * n * m]
    std::vector<Real> cell_impact, cell_abrasion; ///< mean over lifters [n * m] [J]
    std::vector<Real> cell_area;                  ///< [n * m] [m^2]
    Real flank_impact = 0, flank_abrasion = 0;    ///< flanks, mean over lifters [J]
    /// the same per axial cell [2 m]: leading flank j = 0..m-1, then trailing flank [J]
    std::vector<Real> flank_impact_by_cell, flank_abrasion_by_cell;
};
WindowSummary summarise_window(Engine& eng, Real force_threshold);
/// Clears the records of the recording window (a new wear step starts a new window).
void reset_window(Ledger& L);
/// Mean of the finite values (NaN if none); the sample standard deviation in *sd.
Real mean_finite(std::span<const Real> v, Real* sd = nullptr);

/// Collective: the collision-event spectra of the ledger's window summed over the ranks, per
/// kind (ball-ball, then ball-wall) its bin counts, underflow, overflow and each bin's energy
/// [2 (2 bins + 2)] (counts as doubles, exact below 2^53). Empty when the run books no spectra.
std::vector<Real> reduce_spectra(const Ledger& L, const Bookkeeping& b, const parallel::Comm& comm);
/// The /spectra layout (docs/output.md) under `group` from reduce_spectra()'s values.
void write_spectra(output::H5File& f, const std::string& group, const Bookkeeping& b,
                   std::span<const Real> reduced);

/// The least-squares line v = a + b r of the sums (n, sum r, sum v, sum r^2, sum r v):
/// {a, b}, NaN where the sums do not fix it.
std::pair<Real, Real> line_fit(std::span<const Real, 5> sums);

class RunRecorder;

/// The recording blocks of a wear step's window (output.blocks): the window's recorded steps
/// split into that many runs of consecutive steps, as equal as whole steps allow, and the
/// scalars of the table against lifter age (AgeRow) of each block, found as the differences of
/// the run's running sums (the Ledger's window records, the recorder's charge-centre and
/// sector-velocity sums) between the block's ends. The sums at the window's start and at the end
/// of the last block, and the blocks booked so far, travel in checkpoints (pack()).
class WindowBlocks {
public:
    WindowBlocks() = default;
    /// `blocks` per window of `record_steps` recorded steps (fewer when the window is shorter).
    WindowBlocks(std::int64_t blocks, std::int64_t record_steps);
    std::int64_t blocks() const noexcept { return blocks_; }
    /// Whether a window's sums were taken (start() or a checkpoint's).
    bool started() const noexcept { return !at_start_.empty(); }
    /// Collective: the start of a window's record; its running sums now.
    void start(Engine& eng, const RunRecorder& rec);
    /// Collective: after the window's recorded step j (1 .. record_steps); books the block that
    /// ends there, if one does.
    void step(Engine& eng, const RunRecorder& rec, std::int64_t j, Real force_threshold);
    /// The row of the window whose last block was just booked; `ws` its summary (power, toe and
    /// shoulder), `spectra` its reduce_spectra(). The charge angle and the line fit are those
    /// of the window's samples (the running sums from its start).
    AgeRow row(const WindowSummary& ws, std::vector<Real> spectra) const;
    std::vector<Real> pack() const;
    /// Inverse of pack() (empty: a fresh window); mw::InputError naming `source` on a mismatch.
    void unpack(std::span<const Real> v, const std::string& source);

private:
    /// Collective: the running sums, over the ranks (see the layout in results_mill.cpp).
    std::vector<Real> sums(Engine& eng, const RunRecorder& rec) const;
    std::int64_t blocks_ = 1, record_ = 0;
    int n_lifters_ = 0;
    Real omega_ = 0;
    std::vector<Real> at_start_, at_block_; ///< running sums at the window start, last block end
    std::vector<Real> values_;              ///< [booked blocks * kAgeScalars]
};

class RunRecorder {
public:
    RunRecorder(const io::CaseSpec& c, const Scene& s, Engine& eng, output::H5File& file);
    /// After every step (and once before the first with initial = true).
    void sample(Engine& eng, bool initial);
    /// Reduces and writes everything into the file (collective); the caller commits.
    void finish(Engine& eng, const RunTotals& totals);
    /// Companion files next to the committed result (XDMF).
    void write_companions(const std::filesystem::path& h5) const;

    /// The provenance finish() writes; an empty case text is read from the case file, the
    /// resolved case and the start time are filled in here.
    void set_provenance(Provenance p);
    /// A resumed run: the checkpoint's own chain with the checkpoint appended (path, step, time,
    /// when written). Returns the chain as the checkpoints this run writes must carry it.
    std::string resumed_from(const std::filesystem::path& checkpoint, const std::string& chain,
                             std::int64_t step, Real time, const std::string& written_utc);

    /// Sampler state for checkpoints: `series` is the same on every rank (time series), `local`
    /// is additive over ranks (position density, charge centre sums), `trace` holds this rank's
    /// trace rows (5 values each).
    struct State {
        std::vector<Real> series, local, trace;
    };
    State state() const;
    /// Restores a state; on another rank count `local` is the sum over the old ranks on rank 0
    /// and zeros elsewhere, and `trace` is all old rows on rank 0. Throws mw::InputError naming
    /// `source` (the checkpoint file) when the state's sizes are not this recorder's.
    void set_state(const State& s, const std::string& source);

    /// This rank's sums of the charge centre over the recorded windows so far: mass-weighted x,
    /// y and the mass [kg m, kg m, kg] (summed over ranks, and differenced between windows, by
    /// the wear cycle for the charge angle of each step).
    std::array<Real, 3> charge_sums() const noexcept { return {com_x_, com_y_, com_w_}; }
    /// This rank's sums of the sector-velocity fit over the recorded windows so far (n, r, v,
    /// r^2, r v: line_fit()), differenced between blocks by WindowBlocks.
    const std::array<Real, 5>& kinematics_sums() const noexcept { return kin_fit_; }

    /// Trajectory frames written to the result file so far (0: no trajectory output).
    std::int64_t trajectory_frames() const noexcept {
        return traj_x_ ? static_cast<std::int64_t>(traj_x_->frames()) : 0;
    }
    /// Collective: keeps the first `frames` trajectory frames of a result file seeded from a
    /// checkpoint's frames file (H5File::create_atomic_from) and continues after them.
    /// mw::InputError naming `source` when the file holds fewer frames than that.
    void keep_trajectory_frames(std::int64_t frames, const std::string& source);

private:
    void write_mill(Engine& eng);
    /// /summary: where the lifters came from (lifters.from, operators), their volume, the
    /// filling convention and ball counts (Scene::liner).
    void write_liner_record();
    void write_particles(Engine& eng);

    const io::CaseSpec& case_;
    const Scene& scene_;
    output::H5File& file_;
    std::int64_t n_total_ = 0;
    int rank_ = 0; ///< of the run's communicator (companions are written by rank 0)
    // time series
    std::vector<Real> ts_time_, ts_torque_, ts_power_, ts_kinetic_;
    // trajectory
    std::optional<output::H5File::Series> traj_x_, traj_v_, traj_w_;
    // position density (mill, recorded window)
    std::vector<Real> pdp_counts_;
    int pdp_nx_ = 0, pdp_ny_ = 0;
    Real pdp_half_ = 0;
    // charge centre of mass, time-averaged over the window [kg m], and mass-time [kg s]
    Real com_x_ = 0, com_y_ = 0, com_w_ = 0;
    // tangential velocity against radius in the sector [kin_lo_, kin_hi_) of mill angles
    // (output.kinematics; thesis Figs. 8.2, 8.6): per radius bin the count and the sum of v_t, and
    // the sums of a least-squares line v_t = a + b r (n, r, v, r^2, r v)
    static constexpr int kin_bins_ = 40;
    Real kin_lo_ = 0, kin_hi_ = 0, kin_R_ = 0;
    std::vector<Real> kin_count_, kin_vsum_;
    std::array<Real, 5> kin_fit_{};
    // trace paths: (id, t, x, y, z) rows of the owned traced balls
    std::vector<Real> trace_rows_;
    std::vector<GlobalId> trace_ids_;
    output::XdmfContent xdmf_;
    std::vector<std::string> warnings_; ///< of the results, written to /summary `warnings`
    Provenance provenance_;
};

} // namespace mw::sim
