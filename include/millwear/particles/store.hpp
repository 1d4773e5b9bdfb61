#pragma once
/// \file
/// Structure-of-arrays particle storage. Owned particles occupy [0, n_owned), ghosts follow.
/// The store knows nothing about MPI; `parallel` moves fields according to their Sync policy.
#include "millwear/core/ball.hpp"
#include "millwear/core/pod_array.hpp"
#include "millwear/core/types.hpp"

#include <cstddef>
#include <limits>
#include <type_traits>
#include <vector>

namespace mw {

/// How a field travels between ranks. Declared once per field in for_each_field().
enum class Sync {
    on_migrate,      ///< copied only when a particle changes owner
    on_ghost_create, ///< sent when the ghost is created, constant until the next rebuild
    every_step,      ///< forward-communicated owner -> ghost every step
    reverse_sum,     ///< ghost contributions are summed back into the owner every step
};

struct ParticleStore {
    std::vector<StoreId> id;      ///< global id, dense 0..N-1 at creation (32 bits: StoreId)
    std::vector<TypeId> material; ///< index into the material table
    std::vector<Real> radius;     ///< [m]
    Field3 position;              ///< [m]
    Field3 velocity;              ///< [m/s]
    Field3 omega;                 ///< angular velocity [rad/s]
    Field3 force;                 ///< [N]
    Field3 torque;                ///< [N m]
    /// Impact and abrasion (frictional) energy booked on each ball over the run's record
    /// windows [J]: fields only while `ball_energies` is true (output.ball_energies). The ball
    /// wear per size class needs only sums per class, which the engine's ledger keeps.
    std::vector<Real> e_impact;
    std::vector<Real> e_abrasion; ///< [J], as e_impact
    /// Whether e_impact and e_abrasion are fields (for_each_field() visits them): when false they
    /// stay empty and travel nowhere (16 B a ball less, in the store and in every ghost, reverse
    /// and migration message). Set before the store holds particles.
    bool ball_energies = true;

    /// Mass per cubed radius of each material, rho 4/3 pi [kg/m^3] (mass_per_r3_of()), indexed
    /// by material: a ball's mass is mass_of(). Not a field: every rank holds the same table.
    std::vector<Real> mass_per_r3;

    std::size_t n_owned = 0;
    std::size_t size() const noexcept { return id.size(); }
    std::size_t n_ghost() const noexcept { return size() - n_owned; }
};

/// Single source of truth for the field list: resize, migration, halo exchange, HDF5 output and
/// checkpointing all iterate over this, so adding a field is a one-line change.
template <class Store, class F> void for_each_field(Store& s, F&& f) {
    f("id", s.id, Sync::on_ghost_create);
    f("material", s.material, Sync::on_ghost_create);
    f("radius", s.radius, Sync::on_ghost_create);
    f("position", s.position, Sync::every_step);
    f("velocity", s.velocity, Sync::every_step);
    f("omega", s.omega, Sync::every_step);
    f("force", s.force, Sync::reverse_sum);
    f("torque", s.torque, Sync::reverse_sum);
    if (s.ball_energies) {
        f("e_impact", s.e_impact, Sync::reverse_sum);
        f("e_abrasion", s.e_abrasion, Sync::reverse_sum);
    }
}

/// Mass of particle i [kg] (ball_mass_per_r3() of its material and radius: bitwise ball_mass()
/// of its material's density).
inline Real mass_of(const ParticleStore& s, std::size_t i) noexcept {
    return ball_mass_per_r3(s.mass_per_r3[s.material[i]], s.radius[i]);
}

/// 1 / I of a solid sphere, I = 2/5 m r^2 [1/(kg m^2)]: computed where it is used, not stored
/// (8 B a ball saved).
inline Real inverse_inertia(Real mass, Real radius) noexcept {
    return 1.0 / (0.4 * mass * radius * radius);
}

inline void resize(ParticleStore& s, std::size_t n) {
    for_each_field(s, [n](auto, auto& v, Sync) { v.resize(n); });
}

/// Capacity for n particles in every field (push_particle one by one then allocates exactly
/// once instead of doubling: no up-to-2x slack in the largest arrays of a run).
inline void reserve(ParticleStore& s, std::size_t n) {
    for_each_field(s, [n](auto, auto& v, Sync) {
        if constexpr (requires { v.storage(); })
            v.storage().reserve(3 * n);
        else
            v.reserve(n);
    });
}

/// n particles in every field, in arrays made anew with room for n/16 more (the old arrays freed
/// first, their values not kept): for a store all of whose particles are replaced. A resume
/// reads its checkpoint into the store the case's insertion was built in, which may hold more
/// balls than this rank's resumed slab needs (8 % more on a rank of a 2-rank Lethabo run,
/// docs/performance.md §5); its capacity would be held for the whole run.
inline void renew(ParticleStore& s, std::size_t n) {
    for_each_field(s, [](auto, auto& v, Sync) {
        if constexpr (requires { v.storage(); })
            std::vector<Real>().swap(v.storage());
        else
            std::decay_t<decltype(v)>().swap(v);
    });
    reserve(s, n + n / 16);
    resize(s, n);
}

/// resize() to n, first reserving n + n/16 in every field when n is more than the capacity: an
/// append past the capacity (ghosts, arrivals) would otherwise double each field one at a time,
/// and a slab that gains a few balls at each rebuild would reallocate every field at each one
/// (their freed blocks would grow a rank's heap, 12 MB in 100 steps of Lethabo on 2 ranks,
/// docs/performance.md §5).
inline void resize_with_room(ParticleStore& s, std::size_t n) {
    if (n > s.id.capacity()) reserve(s, n + n / 16);
    resize(s, n);
}

/// Append one particle (owned or ghost: the caller keeps n_owned right). Returns its index. Its
/// mass is mass_of(): the material's entry of mass_per_r3 (which the caller sets) times r^3.
inline std::size_t push_particle(ParticleStore& s, GlobalId id, TypeId mat, Real radius,
                                 const Vec3& x, const Vec3& v, const Vec3& w) {
    const std::size_t k = s.size();
    resize(s, k + 1);
    s.id[k] = id;
    s.material[k] = mat;
    s.radius[k] = radius;
    s.position[k] = x;
    s.velocity[k] = v;
    s.omega[k] = w;
    return k;
}

// ---- contact history ---------------------------------------------------------------------

/// State a contact carries from step to step (trivially copyable: travels with MPI and HDF5):
/// 32 bytes. Only what the model and the outputs read: the spring, and the event's impact energy
/// for the spectra (docs/physics.md §4). The abrasion energy goes to the maps step by step (each
/// step's d_abrasion), so an event's sum of it is not kept, nor its largest normal force or its
/// count of steps in contact: nothing reads them (docs/performance.md §5). Whether a pair touches
/// is the pair slots' bit (PairSlots), and a wall record exists only while its contact lasts.
struct ContactState {
    Real spring[3] = {0, 0, 0}; ///< tangential spring displacement xi [m]
    Real impact = 0;            ///< impact energy of this collision event so far [J]
};
static_assert(sizeof(ContactState) == 32);

/// Partner key of a wall contact: walls are numbered 0.. (one per connected surface patch), and
/// their key is negative so it never collides with a particle id.
constexpr GlobalId wall_partner(int wall) noexcept {
    return -1 - static_cast<GlobalId>(wall);
}
constexpr bool is_wall_partner(GlobalId p) noexcept {
    return p < 0;
}
constexpr int wall_of_partner(GlobalId p) noexcept {
    return static_cast<int>(-1 - p);
}

/// A particle id or wall key as a history entry holds it: 32 bits. Ids are dense 0..N-1 and a
/// run holds fewer than 2^31 balls (the engine checks it when it is built), so the entries that
/// every live contact widens into at a rebuild take 40 bytes, not 48 (the peak of a landing
/// charge, docs/performance.md §5). Checkpoints still write ids as 64-bit integers.
using HistoryId = std::int32_t;

/// One live contact in the rank-independent form used at rebuilds, migration and checkpoints.
/// `owner` is the particle whose rank computes the contact: for a ball-ball pair the smaller id,
/// for a wall contact the ball itself.
struct HistoryEntry {
    HistoryId owner = 0;
    HistoryId partner = 0;
    ContactState state;
};
static_assert(sizeof(HistoryEntry) == 40);

/// The contact history as it moves through a rebuild, a restore and the engine's live contacts:
/// a PodArray, so that it grows without a copy while a charge lands (docs/performance.md §5).
using HistoryList = PodArray<HistoryEntry>;

} // namespace mw
