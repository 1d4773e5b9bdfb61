#pragma once
/// \file
/// From a validated case (io::CaseSpec) to what the engine needs: contact-law tables, walls
/// (static walls or a mill liner), the initial particles, the time step and the step counts.
#include "millwear/io/case.hpp"
#include "millwear/sim/engine.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace mw::sim {

/// Which balls of a mill's charge a rank keeps: those of rank `rank`'s slab of `size` equal
/// slabs over the mill length (the engine's first decomposition). The default is the whole
/// charge. Every rank still places the whole charge (40 B a ball, freed once its part is made),
/// but keeps 88 B only for each ball of its own (docs/performance.md §5).
struct ScenePart {
    int rank = 0;
    int size = 1;
};

/// Where a mill's lifters came from and what the charge was held at (docs/output.md /summary).
struct LinerRecord {
    std::string lifters_from;               ///< lifters.from as written ("" when not given)
    std::int64_t from_step = -1;            ///< the wear step read
    Real start_service_hours = 0;           ///< age of the lifters at the start of this run [h]
    std::vector<std::string> operators;     ///< the operators applied, in order
    Real lifter_volume = 0;                 ///< of all lifters above the shell [m^3]
    Real lifter_volume_as_read = 0;         ///< the same before the operators [m^3]
    bool hold_filling = false;              ///< charge.hold_filling
    Real filling = 0;                       ///< J of the case (0 with charge.count)
    Real shell_volume = 0;                  ///< pi R^2 L [m^3]
    std::int64_t balls_of_shell_volume = 0; ///< the count J gives of pi R^2 L
    std::int64_t balls_as_read = -1; ///< hold_filling with operators: the count of the profile
                                     ///< before them (-1 otherwise)
};

struct Scene {
    EngineConfig engine;
    Walls walls;
    /// The initial particles: all of them, or (`partial`) this rank's part, whose global ids
    /// are `particle_ids` (sim::Engine's constructor for a part takes both).
    std::vector<ParticleInit> particles;
    PodArray<GlobalId> particle_ids; ///< a mapping of its own from 256 KiB: no hole in the heap
    bool partial = false;
    std::int64_t n_particles = 0; ///< in the whole scene (on every rank)
    std::vector<std::string> material_names;

    Real dt_scale = 0; ///< 2 sqrt(m_min/k_n) (linear) or the Hertz contact time [s]
    Real m_min = 0;    ///< smallest ball mass [kg]
    bool mill = false;
    // generic scene
    std::int64_t steps = 0; ///< total steps of a generic scene
    // mill scene
    Real omega = 0;           ///< [rad/s]
    Real rpm = 0;             ///< [rev/min]
    Real critical_rpm = 0;    ///< N_c [rev/min]
    Real revolution_time = 0; ///< [s]
    std::int64_t steps_per_revolution = 0;
    std::int64_t settle_steps = 0;
    std::int64_t record_steps = 0;
    std::vector<std::int64_t> balls_per_class;
    std::vector<Real> class_diameters;
    Real charge_mass = 0; ///< [kg]
    LinerRecord liner;
    /// Lines about the set-up that `run` (with progress) and `check` print on rank 0: the
    /// lifters' source and operators, the charge held at J.
    std::vector<std::string> notes;
};

/// Builds the scene. All ranks call it with the same case and get the same scene, or with
/// their own ScenePart the same scene with their own part of a mill's charge (a generic
/// scene's particles are always whole: `partial` stays false).
/// Throws InputError (exit 2) for anything the case loader could not check alone: the time step
/// above the stability limit (names `scene.dt`), lifters that do not fit, balls that do not fit.
Scene build_scene(const io::CaseSpec& c, ScenePart part = {});

/// This rank's part on `comm` (its rank and size).
ScenePart scene_part(MPI_Comm comm);

/// The engine of `s` on `comm`: the scene's walls and particles (all, or its part) move into
/// it, and the particle list is freed once the balls are in the engine's store. Collective.
Engine make_engine(MPI_Comm comm, Scene& s);

/// The liner of a mill case as build_scene() makes it: shell, end walls, the lifters on their
/// wear grid, static meshes. Throws InputError like build_scene().
liner::MillLiner build_mill_liner(const io::CaseSpec& c);

/// Effective mill rotation speed [rev/min] of a case (rpm or fraction of critical).
Real mill_rpm(const io::CaseSpec& c, Real* critical_rpm = nullptr);

/// The lifters of a mill case as the liner builds them (what `millwear check` prints).
struct LifterSummary {
    int count = 0;
    std::string source;        ///< "rectangle shape", "trapezoid shape", "profile FILE", ...
    Real height = 0;           ///< largest node height above the shell [m]
    Real base_width = 0;       ///< extent of the profile along the shell, s_last - s_first [m]
    Real front_angle_deg = 90; ///< leading face to the shell [deg] (90: a radial flank)
    Real back_angle_deg = 90;  ///< trailing face to the shell [deg]
    int cells_around = 0;      ///< wear cells around the profile (n)
    int cells_along = 0;       ///< wear cells along the mill (m)
    Real cell_min = 0, cell_max = 0; ///< smallest and largest cell extent along s [m]
    std::string spacing;             ///< "cosine-graded", "uniform" or "the profile's own nodes"
};

/// What a case builds, from the case alone: nothing that grows with the balls is allocated, so
/// a case of any size is counted in microseconds (`millwear check` and `run` print it and refuse
/// what cannot fit before building the scene). The counts, time step and steps are those
/// build_scene gives (the same functions compute them).
struct ScenePlan {
    bool mill = false;
    std::int64_t n_balls = 0;
    std::vector<Real> class_diameters;         ///< [m], in the case's order
    std::vector<std::int64_t> balls_per_class; ///< balls of each size class
    std::vector<Real> class_mass;              ///< mass of each size class [kg]
    Real charge_mass = 0;                      ///< [kg]
    Real density = 0;                          ///< of the charge's material [kg/m^3]
    Real filling = 0;          ///< J the balls give: solid volume / ((1 - porosity) pi R^2 L)
    Real porosity = 0;         ///< charge.porosity (for filling)
    Real r_min = 0, r_max = 0; ///< smallest and largest ball radius [m]
    Real m_min = 0, m_max = 0; ///< smallest and largest ball mass [kg]
    Real dt = 0, dt_scale = 0; ///< time step and its critical scale [s] (Scene::dt_scale)
    Real rpm = 0, critical_rpm = 0, omega = 0, revolution_time = 0;
    Real critical_diameter = 0; ///< D_c of N_c = 42.3 / sqrt(D_c) [m]
    std::int64_t steps_per_revolution = 0, settle_steps = 0, record_steps = 0;
    std::int64_t windows = 1; ///< DEM windows: wear.steps with [wear], else 1
    bool wear = false;        ///< a [wear] cycle: profile updates on the PETSc/TAO plug-in
    std::int64_t steps = 0;   ///< time steps of the whole run, every window
    Real cutoff = 0;          ///< interaction cutoff 2 r_max + skin [m]
    Real z_span = 0;          ///< extent the slabs divide [m]
    std::optional<LifterSummary> lifters;
    std::vector<std::string> warnings; ///< e.g. a profile whose units look wrong for the mill
};

/// The plan of a case. Throws InputError for what the counts refuse (e.g. more balls than the
/// charge generator handles) and what the liner refuses (lifters that do not fit).
ScenePlan plan_scene(const io::CaseSpec& c);

/// Memory of the machine a rank runs on [bytes].
struct HostMemory {
    double total = 0;         ///< physical memory (MemTotal)
    double available = 0;     ///< memory available now (MemAvailable)
    double limit = 0;         ///< what a run may use: total, or a smaller cgroup or ulimit -v
    std::string limit_source; ///< where `limit` comes from, for messages
    std::string host;         ///< host name
};
HostMemory host_memory();

/// Estimated peak memory of a run of the plan [bytes]: a model of measured costs
/// (docs/case-reference.md, "Scale"), every rank placing the whole charge, then holding its own
/// slab's balls and their ghosts.
struct MemoryPlan {
    int ranks = 1;             ///< ranks of the run
    int ranks_on_host = 1;     ///< of them on the most loaded host
    double fixed = 0;          ///< per rank: program, MPI, HDF5, liner, the wear plug-in
    double setup = 0;          ///< per rank while the charge is placed
    double engine = 0;         ///< per rank while it runs (own balls, ghosts, contacts)
    double peak = 0;           ///< per rank: fixed + max(setup, engine)
    double host = 0;           ///< peak x ranks_on_host
    double ghosts_per_own = 0; ///< ghost balls a rank holds per own ball (a cutoff each side)
    double uncertainty = 0; ///< relative: the estimate is within (1 +- uncertainty) x of the peak
};
MemoryPlan plan_memory(const ScenePlan& p, int ranks, int ranks_on_host);

/// Collective over `comm`: the plan, memory model and host memory of a case, and the refusal of a
/// case that cannot fit (InputError on every rank, naming the key that sets the ball count, the
/// balls, the estimate and the host's memory). `out` (rank 0 only, may be null) gets the lines
/// of the scale summary.
struct ScaleCheck {
    ScenePlan plan;
    MemoryPlan memory;
    HostMemory host; ///< of the most loaded host (rank 0's when all are alike)
};
ScaleCheck check_scale(MPI_Comm comm, const io::CaseSpec& c);
/// "42.5 s", "3.2 min", "1.5 h", "12 days".
std::string duration_text(double seconds);
/// "21.3 MiB", "1.5 GiB" (binary units, as ps and free print them).
std::string bytes_text(double bytes);
/// The lines `run` prints before it builds anything: balls, memory against the host, work (the
/// plan's warnings are not among them).
std::string scale_summary(const ScaleCheck& s);

} // namespace mw::sim
