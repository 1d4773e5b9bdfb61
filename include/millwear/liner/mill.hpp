#pragma once
/// \file
/// The mill's walls: analytic shell (inside of the cylinder rho = R) and end walls (planes z = 0
/// and z = L), N lifters of one or more kinds (one LifterGrid per kind, arranged around the mill
/// by a pattern), optional static meshes.
/// Frames (docs/physics.md §1): mill angle theta = atan2(-x, y); the mill turns anticlockwise seen
/// from +z with omega z-hat; `rotation` phi is the angle the mill has turned (omega t for a
/// constant speed). Lifter k's leading edge is at mill angle theta0 + k 2 pi / N + phi; its node
/// (s, h, z) of its kind's grid is at mill angle theta_k - s/R, radius R - h. Lifter k is of kind
/// pattern[k mod len(pattern)] (docs/geometry.md, mixed lifters).
#include "millwear/core/types.hpp"
#include "millwear/geometry/surface_mesh.hpp"
#include "millwear/geometry/wall_contact.hpp"
#include "millwear/geometry/walls.hpp"
#include "millwear/liner/lifter_grid.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

namespace mw::liner {

/// Mill angle of a point about the axis (docs/physics.md §1): theta = atan2(-x, y) wrapped to
/// [0, 2 pi) [rad]; 0 at the top (+y), increasing in the direction of rotation.
inline Real mill_angle(Real x, Real y) {
    const Real th = std::atan2(-x, y);
    return th < 0 ? th + 2 * pi : th;
}

struct MillConfig {
    Real radius = 0;     ///< shell radius R = D/2 [m]
    Real length = 0;     ///< L [m]
    int n_lifters = 0;   ///< N >= 0 (0: smooth shell)
    Real theta0_deg = 0; ///< mill angle of lifter 0's leading edge at rotation 0 [deg]
    TypeId shell_material = 0, end_wall_material = 0, lifter_material = 0;
    Real clearance = 0; ///< lifters must satisfy max h < R - clearance [m]
    /// Largest fold between adjacent lifter facets within one smooth surface [deg], in [0, 90)
    /// (geometry::SurfaceMesh; case key contact.smooth_fold_deg).
    Real smooth_fold_deg = geometry::default_smooth_fold_deg;
    std::string source = "<mill>"; ///< file named in error messages
};

/// Mill walls and their contact lookup. Slots (history keys): 0 shell, 1 end wall z = 0, 2 end
/// wall z = L, 3 + 4 F k + key for lifter k (F = facets_per_lifter(), key the reference lifter's
/// geometry::SurfaceContact::key: the smooth surface and the contact's place on it), then the
/// static meshes' keys. Every kind has the same local facets (the same grid dimensions and
/// flanks), so the numbering does not depend on the kinds. Facets: lifter k local facet f has
/// global index k * facets_per_lifter() + f; static meshes follow. Local facet numbering of a
/// lifter: top cells 2 (i m + j) + {0, 1}, then the leading flank 2n m + 2j + {0, 1}, then the
/// trailing flank (flanks only where the initial profile starts/ends above the shell).
/// Where MillLiner::for_each_contact looks up the lifter contacts.
struct LifterLookup {
    enum class Mode : std::uint8_t { all, none, listed };
    Mode mode = Mode::all;
    std::span<const int> runs{}; ///< Mode::listed: the runs of MillLiner::lifter_candidates
    static LifterLookup all() noexcept { return {}; }
    static LifterLookup none() noexcept { return {Mode::none, {}}; }
    static LifterLookup listed(std::span<const int> r) noexcept { return {Mode::listed, r}; }
};

class MillLiner {
public:
    struct FacetInfo {
        int lifter; ///< -1 for a static mesh facet
        int i;      ///< cell index around the profile; -1 leading flank, n trailing flank
        int j;      ///< cell index along z
        Real area;  ///< [m^2]
    };

    /// Validates (mw::InputError naming cfg.source): R, L > 0, N >= 0, the grid spans z in [0, L],
    /// the lifter is narrower than its pitch 2 pi R / N, max h < R - clearance, s strictly
    /// increasing, flanks consistent, CGAL mesh check passes.
    MillLiner(const MillConfig& cfg, LifterGrid grid);
    /// Lifters of several kinds: lifter k is of kind pattern[k mod pattern.size()], kinds[K] its
    /// grid. Each kind is validated as above; besides, every kind must have kind 0's grid
    /// dimensions (n, m) and z nodes (InputError naming lifters.kinds.K), the pattern
    /// must be non-empty with entries in [0, kinds.size()) (lifters.pattern), and the envelope of
    /// the kinds' widths must be narrower than the pitch. One kind with pattern {0} is the
    /// one-grid constructor. Every kind gets the flanks any kind has (a kind whose end nodes are
    /// on the shell has zero-area flank facets, as a flank worn to the shell), so all kinds have
    /// the same local facets; an end node below the shell where a flank is is refused.
    MillLiner(const MillConfig& cfg, std::vector<LifterGrid> kinds, std::vector<int> pattern);
    /// Mill with a smooth shell (no lifters).
    explicit MillLiner(const MillConfig& cfg);

    /// A non-rotating mesh (e.g. a deflector plate), lab frame.
    void add_static_mesh(geometry::SurfaceMesh mesh, TypeId material);

    /// New node heights y'(i, j) (see LifterGrid::set_heights); rebuilds the lifter mesh and its
    /// bins. Throws mw::RunFailure when the worn mesh is invalid (inverted or self-intersecting
    /// facets, a lifter taller than R - clearance); the liner keeps its previous heights then.
    void set_heights(std::span<const Real> heights) { set_heights(0, heights); }
    /// set_heights for the lifters of one kind (the other kinds keep their heights).
    void set_heights(int kind, std::span<const Real> heights);

    /// Calls f(const geometry::WallContact&) for every contact of the ball (centre, radius) at
    /// mill rotation `rotation` [rad] and speed `omega` [rad/s], in this order:
    /// - shell (inside of rho = R): overlap = radius - (R - rho), normal = (x, y, 0)/rho, point
    ///   R normal + z z-hat;
    /// - lifters by ascending k (sector lookup in the reference lifter of lifter k's kind, both
    ///   neighbours near a sector boundary; the contact rule of geometry::surface_contacts per
    ///   lifter);
    /// - end walls z = 0 (normal -z-hat, overlap = radius - z) and z = L (normal +z-hat,
    ///   overlap = radius - (L - z));
    /// - static meshes (wall velocity 0).
    /// The wall velocity of shell, end walls and lifters is omega z-hat x point [m/s].
    /// Shell and lifters are skipped with one compare when rho < wall_free_radius() - radius.
    /// `lifters` says where the lifter contacts are looked up: LifterLookup::all() (the sector
    /// lookup), none() (a ball that lifter_reachable() rules out) or listed(runs), the runs of
    /// lifter_candidates() for this ball (the same contacts, without the sector lookup).
    template <class F>
    void for_each_contact(const Vec3& centre, Real radius, Real rotation, Real omega, F&& f,
                          LifterLookup lifters = LifterLookup::all()) const {
        using geometry::WallContact;
        using geometry::WallKind;
        auto wall_velocity = [omega](const Vec3& p) {
            return Vec3(-omega * p.y(), omega * p.x(), 0);
        };
        const Real rho2 = centre.x() * centre.x() + centre.y() * centre.y();
        const Real free = wall_free_radius_ - radius;
        if (free <= 0 || rho2 >= free * free) {
            const Real rho = std::sqrt(rho2);
            if (rho > 0 && R_ - rho < radius) {
                const Vec3 n(centre.x() / rho, centre.y() / rho, 0);
                const Vec3 p(R_ * n.x(), R_ * n.y(), centre.z());
                f(WallContact{0, -1, cfg_.shell_material, WallKind::shell, p, n,
                              radius - (R_ - rho), wall_velocity(p)});
            }
            if (lifters.mode == LifterLookup::Mode::all && n_lifters() > 0) {
                lifter_contacts(centre, radius, rotation, omega, &sink<F>,
                                const_cast<void*>(static_cast<const void*>(&f)));
            } else if (lifters.mode == LifterLookup::Mode::listed) {
                listed_lifter_contacts(centre, radius, rotation, omega, lifters.runs, &sink<F>,
                                       const_cast<void*>(static_cast<const void*>(&f)));
            }
        }
        if (centre.z() < radius) {
            const Vec3 p(centre.x(), centre.y(), 0);
            f(WallContact{1, -1, cfg_.end_wall_material, WallKind::end_wall, p, Vec3(0, 0, -1),
                          radius - centre.z(), wall_velocity(p)});
        }
        if (L_ - centre.z() < radius) {
            const Vec3 p(centre.x(), centre.y(), L_);
            f(WallContact{2, -1, cfg_.end_wall_material, WallKind::end_wall, p, Vec3(0, 0, 1),
                          radius - (L_ - centre.z()), wall_velocity(p)});
        }
        if (statics_.n_meshes() > 0) {
            statics_.for_each_contact(centre, radius, [&](const WallContact& c) {
                WallContact d = c;
                d.slot += static_slot_base();
                d.facet += static_facet_base();
                d.kind = WallKind::static_mesh;
                f(d);
            });
        }
    }

    /// False only if no ball of `radius` whose centre is within `reach` of `centre` can touch a
    /// lifter at any rotation within `window` [rad] of `rotation` (the lifter lookup of
    /// for_each_contact then finds no candidate lifter, with all its margins). True without
    /// lifters is false; near the axis it is true.
    bool lifter_reachable(const Vec3& centre, Real radius, Real reach, Real rotation,
                          Real window) const;
    /// Appends to `runs` the lifter triangles that a ball of `radius` whose centre is within
    /// `reach` of `centre` can touch at any rotation within `window` [rad] of `rotation`: for each
    /// such lifter k, ascending, the run {k, n, t_1 < ... < t_n} of its local triangles (none for
    /// a lifter out of reach). for_each_contact with LifterLookup::listed(runs) then finds the
    /// same contacts as the sector lookup, for any such centre and rotation, bit for bit.
    void lifter_candidates(const Vec3& centre, Real radius, Real reach, Real rotation, Real window,
                           std::vector<int>& runs) const;

    int n_slots() const noexcept { return static_slot_base() + statics_.n_slots(); }
    int n_facets() const noexcept { return static_facet_base() + statics_.n_facets(); }
    int n_lifters() const noexcept { return cfg_.n_lifters; }
    int facets_per_lifter() const noexcept { return facets_per_lifter_; }
    /// Number of lifter kinds (1 for a mill of identical lifters; 1 without lifters).
    int n_kinds() const noexcept { return static_cast<int>(kinds_.size()); }
    /// Kind of lifter k in [0, n_lifters()).
    int kind_of(int k) const { return kind_of_[static_cast<std::size_t>(k)]; }
    /// Lifters of kind K, ascending.
    std::vector<int> lifters_of_kind(int kind) const;
    FacetInfo facet(int global) const {
        const int base = static_facet_base();
        if (global >= base) return static_facets_[static_cast<std::size_t>(global - base)];
        const int k = lifter_of(global);
        FacetInfo fi = kinds_[static_cast<std::size_t>(kind_of(k))]
                           .facets[static_cast<std::size_t>(global % facets_per_lifter())];
        fi.lifter = k;
        return fi;
    }
    /// facet(global).lifter without the rest: the lifter of a lifter facet, -1 for a static one.
    int lifter_of(int global) const noexcept {
        return global >= static_facet_base() ? -1 : global / facets_per_lifter();
    }
    /// Surface area of wear cell (i, j) of a lifter of kind `kind`: its two top facets [m^2].
    Real cell_area(int i, int j, int kind = 0) const {
        const Kind& kd = kinds_[static_cast<std::size_t>(kind)];
        const int f = 2 * (i * kd.grid.m() + j);
        return kd.facets[static_cast<std::size_t>(f)].area +
               kd.facets[static_cast<std::size_t>(f) + 1].area;
    }
    /// Largest node height of the lifters of every kind [m] (0 without lifters).
    Real h_max() const noexcept { return h_max_; }
    /// Balls with rho < wall_free_radius() - radius touch neither shell nor lifters [m].
    Real wall_free_radius() const noexcept { return wall_free_radius_; }
    Real radius() const noexcept { return R_; }
    Real length() const noexcept { return L_; }
    Real pitch_angle() const noexcept { return 2 * pi / std::max(1, cfg_.n_lifters); }
    /// Mill angle [rad] of lifter k's leading edge at rotation phi (not wrapped).
    Real leading_edge_angle(int k, Real rotation) const {
        return theta0_ + k * pitch_angle() + rotation;
    }
    const MillConfig& config() const noexcept { return cfg_; }
    /// The wear grid of kind `kind` (kind 0: the grid of a mill of identical lifters).
    const LifterGrid& grid(int kind = 0) const {
        return kinds_[static_cast<std::size_t>(kind)].grid;
    }
    /// A lifter of kind `kind` at the place of lifter 0, rotation 0 (mill frame): the reference
    /// mesh the lookup uses for the lifters of that kind.
    const geometry::SurfaceMesh& reference_lifter(int kind = 0) const {
        return kinds_[static_cast<std::size_t>(kind)].reference;
    }
    /// Lifter k in the lab frame at rotation phi (facets in local order).
    geometry::SurfaceMesh lifter_mesh(int k, Real rotation) const;
    /// All lifters in the lab frame at rotation phi; triangle t is global facet t.
    geometry::SurfaceMesh lifters_mesh(Real rotation) const;
    const geometry::StaticWalls& static_walls() const noexcept { return statics_; }
    /// A number that changes whenever the geometry changes (construction, set_heights,
    /// add_static_mesh), unique in the process: what was derived from the liner (the engine's
    /// wall candidates) is stale when it differs.
    std::uint64_t revision() const noexcept { return revision_; }

private:
    using Sink = void (*)(void*, const geometry::WallContact&);
    template <class F> static void sink(void* ctx, const geometry::WallContact& c) {
        (*static_cast<std::remove_reference_t<F>*>(ctx))(c);
    }
    void lifter_contacts(const Vec3& centre, Real radius, Real rotation, Real omega, Sink sink,
                         void* ctx) const;
    void listed_lifter_contacts(const Vec3& centre, Real radius, Real rotation, Real omega,
                                std::span<const int> runs, Sink sink, void* ctx) const;
    /// The sector lookup: on_lifter(k, centre in the reference lifter's frame, its candidate
    /// triangles ascending) for each lifter k the ball of `radius` may touch, ascending.
    template <class F>
    void visit_lifter_candidates(const Vec3& centre, Real radius, Real rotation,
                                 F&& on_lifter) const;
    /// The contacts of lifter k (centre c in its frame) among `candidates`, to the sink.
    void emit_lifter_contacts(int k, const Vec3& c, Real radius, Real omega,
                              std::span<const int> candidates, Sink sink, void* ctx) const;
    /// Fills lifter_cs_ for `rotation` (lifter_contacts() does when the rotation changed).
    void update_lifter_angles(Real rotation) const;
    int static_slot_base() const noexcept {
        return 3 + geometry::max_contacts_per_patch * cfg_.n_lifters * facets_per_lifter();
    }
    int static_facet_base() const noexcept { return cfg_.n_lifters * facets_per_lifter(); }
    /// One lifter kind: its grid, reference mesh, facet table and (s, z) bins.
    struct Kind {
        LifterGrid grid;
        geometry::SurfaceMesh reference;
        /// The facets of one lifter of this kind (its lifters are copies of the reference: the
        /// same cells and areas). One entry per facet of every lifter would take 1.3 MB on every
        /// rank of the 30-lifter Lethabo mill (docs/performance.md §5).
        std::vector<FacetInfo> facets;
        Real h_max = 0, wall_free_radius = 0;
        // (s, z) bins of the reference lifter's facets.
        Real bin_s0 = 0, bin_ds = 1, bin_dz = 1;
        int bins_s = 1, bins_z = 1;
        std::vector<int> bin_start, bin_facets;
    };
    /// Validates kinds_[kind].grid (the checks of the constructor); throws InputError.
    void validate_grid(int kind);
    /// Builds kind's reference mesh, bins and facet table from its grid, then the liner's
    /// aggregates (refresh_aggregates); returns "" or the problem (the kind unchanged then).
    std::string build(int kind);
    /// h_max_, wall_free_radius_ and the s envelope from the kinds.
    void refresh_aggregates();

    MillConfig cfg_;
    Real R_ = 0, L_ = 0, theta0_ = 0;
    bool leading_flank_ = false, trailing_flank_ = false;
    std::vector<Kind> kinds_{1};
    std::vector<int> pattern_{0};
    /// kind_of_[k]: the kind of lifter k (pattern_ repeated), the one indirection of the lookup.
    std::vector<int> kind_of_;
    int facets_per_lifter_ = 0;
    /// The facets of the static meshes.
    std::vector<FacetInfo> static_facets_;
    geometry::StaticWalls statics_;
    Real h_max_ = 0, wall_free_radius_ = 0;
    /// s range [env_s_lo_, env_s_hi_] of every kind's bins: a lifter of any kind spans mill angles
    /// within [theta_k - env_s_hi_/R, theta_k - env_s_lo_/R].
    Real env_s_lo_ = 0, env_s_hi_ = 0;
    /// Per lifter k at rotation lifter_cs_rotation_ (rot = rotation + k pitch_angle()): cos(-rot),
    /// sin(-rot), cos(rot), sin(rot), computed once per rotation instead of once per ball and
    /// lifter (a cache: the same values as computing them on the spot).
    mutable std::vector<Real> lifter_cs_;
    mutable Real lifter_cs_rotation_ = std::numeric_limits<Real>::quiet_NaN();
    std::uint64_t revision_ = 0;
};

} // namespace mw::liner
