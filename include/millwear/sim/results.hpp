#pragma once
/// \file
/// Samplers of a run (time series, trajectory frames, position density, trace paths) and the
/// reduction of everything booked into the result file (INTERFACE.md "Result file").
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/output/xdmf.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/scene.hpp"

#include <array>
#include <filesystem>
#include <optional>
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

double comm_max(MPI_Comm comm, double v);

/// Relative closure error of the energy balance of PHYSICS.md §4:
/// (Δ(kinetic + potential + stored) + dissipated − drive work) / scale, where scale is the
/// largest of the drive work, the dissipation and the initial mechanical energy of motion.
Real energy_balance_error(const EnergyState& e0, const EnergyState& e1);

/// Toe and shoulder of one lifter from its force per 1-degree bin (PHYSICS.md §5; the driver
/// passes the magnitude of the time-averaged normal and tangential force): the toe
/// is the first bin centre after 90 degrees where the force rises above `threshold` (and stays
/// above for 3 degrees), the shoulder the last bin centre before it falls back to or below it
/// for more than 5 degrees (short noisy gaps do not end the loaded arc). NaN when never above.
std::pair<Real, Real> toe_and_shoulder(std::span<const Real> force_by_degree, Real threshold);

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
    std::vector<Real> toe, shoulder;                ///< per lifter [deg], NaN: none
    Real toe_mean = 0, shoulder_mean = 0;           ///< over lifters [deg]
    int n = 0, m = 0;                               ///< wear cells
    std::vector<Real> facet_impact, facet_abrasion; ///< [n_facets] [J]
    std::vector<Real> cell_impact_by_lifter, cell_abrasion_by_lifter; ///< [n_lifters * n * m]
    std::vector<Real> cell_impact, cell_abrasion; ///< mean over lifters [n * m] [J]
    std::vector<Real> cell_area;                  ///< [n * m] [m^2]
    Real flank_impact = 0, flank_abrasion = 0;    ///< flanks, mean over lifters [J]
};
WindowSummary summarise_window(Engine& eng, Real force_threshold);
/// Clears the records of the recording window (a new wear step starts a new window).
void reset_window(Ledger& L);
/// Mean of the finite values (NaN if none); the sample standard deviation in *sd.
Real mean_finite(std::span<const Real> v, Real* sd = nullptr);

class RunRecorder {
public:
    RunRecorder(const io::CaseSpec& c, const Scene& s, Engine& eng, output::H5File& file);
    /// After every step (and once before the first with initial = true).
    void sample(Engine& eng, bool initial);
    /// Reduces and writes everything into the file (collective); the caller commits.
    void finish(Engine& eng, const RunTotals& totals);
    /// Companion files next to the committed result (XDMF).
    void write_companions(const std::filesystem::path& h5) const;

    /// Sampler state for checkpoints: `series` is the same on every rank (time series), `local`
    /// is additive over ranks (position density, charge centre sums), `trace` holds this rank's
    /// trace rows (5 values each).
    struct State {
        std::vector<Real> series, local, trace;
    };
    State state() const;
    /// Restores a state; on another rank count `local` is the sum over the old ranks on rank 0
    /// and zeros elsewhere, and `trace` is all old rows on rank 0.
    void set_state(const State& s);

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
    void write_particles(Engine& eng);

    const io::CaseSpec& case_;
    const Scene& scene_;
    output::H5File& file_;
    std::int64_t n_total_ = 0;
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
    // tangential velocity against radius in the sector [kin_lo_, kin_hi_] of mill angles
    // (thesis Figs. 8.2, 8.6): per radius bin the count and the sum of v_t, and the sums of a
    // least-squares line v_t = a + b r (n, r, v, r^2, r v)
    static constexpr int kin_bins_ = 40;
    Real kin_lo_ = 0, kin_hi_ = 0, kin_R_ = 0;
    std::vector<Real> kin_count_, kin_vsum_;
    std::array<Real, 5> kin_fit_{};
    // trace paths: (id, t, x, y, z) rows of the owned traced balls
    std::vector<Real> trace_rows_;
    std::vector<GlobalId> trace_ids_;
    output::XdmfContent xdmf_;
};

} // namespace mw::sim
