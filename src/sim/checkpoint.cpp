#include "millwear/sim/checkpoint.hpp"

#include "millwear/core/error.hpp"
#include "millwear/core/free_heap.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/provenance.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace mw::sim {
namespace {

/// 9: /meta/driver_state's wear-step records carry each step's row of the table against lifter
/// age (AgeRow), and the current window's recording blocks (WindowBlocks) follow them; a file of
/// version 8 or before resumes with those rows' load behaviour from the step records alone (the
/// spreads, fit, energies and spectra NaN or empty) and the window it resumes in counted from the
/// resume.
/// 8: the partner key of a contact with a lifter or a static mesh names the smooth surface it is
/// on (geometry::SurfaceContact::key); 7 and before, its place among the ball's contacts with
/// that lifter or mesh patch. Those contacts of an older file are not carried over (a place says
/// nothing of the surface): they start afresh, and read_checkpoint() counts them; the analytic
/// walls' keys (shell, end walls, planes) are the same in every version.
/// 7: the energies of the balance by term: /meta/initial_energy holds 8 values (kinetic,
/// potential, stored, its tangential part, impact, abrasion, quadrature remainder, drive work),
/// and each /ledger/rows row the quadrature remainder by contact kind (Ledger::quadrature).
/// Versions 1 to 6 held 5 initial energies (kinetic, potential, the normal springs' stored
/// energy, impact + abrasion + the tangential springs' work, drive work: read as stored, impact
/// and 0 for the rest) and in each row, in the place of the quadrature, the tangential springs'
/// work with it: a term the balance no longer has, not read (the quadrature counts from the
/// resume).
/// 6: /history/ids holds 2 values per contact (owner, partner); 5 and before held the contact's
/// count of steps in contact after them, which nothing read (not read from those files either).
/// 5: the ball wear per size class in the ledger's rows (Ledger::ball_impact, ball_abrasion, at
/// the end of each row), and /particles/e_impact, e_abrasion only when the run books energy per
/// ball (output.ball_energies). A file of versions 1 to 4 (per-ball energies always, rows
/// without the class sums) resumes with the class sums made from its balls' energies.
/// 4: no /particles/mass (computed from the material's density and the radius: mass_of()).
/// 3: no /particles/inv_inertia (computed from the mass and radius: inverse_inertia()).
/// 2: /history/state holds 4 values per contact (xi, the event's impact energy); 1 held 6, the
/// event's abrasion energy and largest normal force after them: a
/// version-1 file still resumes (those two columns are not read: nothing uses them), and so do
/// files of versions 1 to 3 (their /particles/inv_inertia and /particles/mass, the same values
/// as computed, are not read).
constexpr std::int64_t format_version = 9;
constexpr std::int64_t oldest_format_version = 1;

/// The checkpoint's format version, or an error naming the file when it is not a checkpoint.
std::int64_t checked_format_version(const output::H5File& f, const std::string& file) {
    const std::int64_t v =
        f.has_attr("/meta", "format_version") ? f.attr_int64("/meta", "format_version") : 0;
    if (v < oldest_format_version || v > format_version)
        throw InputError(file, "--resume",
                         fmt::format("not a millwear checkpoint (format versions {} to {})",
                                     oldest_format_version, format_version));
    return v;
}
/// Values per contact in /history/state of a checkpoint of format version v.
constexpr hsize_t history_state_width(std::int64_t v) {
    return v == 1 ? 6 : 4;
}
/// Values per contact in /history/ids of a checkpoint of format version v.
constexpr hsize_t history_ids_width(std::int64_t v) {
    return v >= 6 ? 2 : 3;
}

/// Rows of the contact history (and of the other blocked datasets) read or written at a time
/// (set_checkpoint_block_rows()): 64 KiB of /history/state. Larger blocks cost memory at the stop
/// checkpoint: 16,384 rows (512 KiB of /history/state, 384 KiB of rebuild positions) put a
/// landing charge's stop 1 MB above its steps on each of 2 ranks (docs/performance.md §5).
std::size_t history_block = 2048;

} // namespace

std::size_t set_checkpoint_block_rows(std::size_t rows) {
    if (rows == 0) throw std::invalid_argument("set_checkpoint_block_rows: rows must be > 0");
    return std::exchange(history_block, rows);
}

std::filesystem::path checkpoint_path(const std::filesystem::path& result) {
    std::filesystem::path p = result;
    p.replace_extension();
    return p.string() + ".ckpt.h5";
}

std::filesystem::path trajectory_frames_path(const std::filesystem::path& checkpoint,
                                             const std::string& tag) {
    std::filesystem::path p = checkpoint;
    p.replace_extension();
    return p.string() + ".frames-" + tag + ".h5";
}

std::filesystem::path failure_dump_path(const std::filesystem::path& result) {
    std::filesystem::path p = result;
    p.replace_extension();
    return p.string() + ".failed.h5";
}

CheckpointFrames checkpoint_trajectory(MPI_Comm comm, const std::filesystem::path& checkpoint) {
    const auto f = output::H5File::open_read(comm, checkpoint);
    checked_format_version(f, checkpoint.string());
    CheckpointFrames out;
    if (f.has_attr("/meta", "trajectory_frames"))
        out.frames = f.attr_int64("/meta", "trajectory_frames");
    if (f.has_attr("/meta", "trajectory_file")) {
        const std::string name = f.attr_string("/meta", "trajectory_file");
        if (!name.empty()) out.file = checkpoint.parent_path() / name;
    }
    if (out.frames > 0 && out.file.empty())
        throw InputError(checkpoint.string(), "--resume",
                         "the checkpoint counts trajectory frames but names no frames file");
    return out;
}

void write_checkpoint(const std::filesystem::path& path, Engine& eng, const RunRecorder& rec,
                      const CheckpointMeta& meta) {
    const parallel::Comm& comm = eng.decomposition().comm();
    const int size = comm.size();
    auto f = output::H5File::create_atomic(eng.comm(), path);
    const ParticleStore& p = eng.particles();
    const std::size_t n = p.n_owned;
    const std::int64_t n_total = eng.global_count();
    const std::span<const StoreId> ids(p.id.data(), n);

    // contact history first (the by-id writes below keep row buffers while the file is open),
    // straight from the engine's contacts in blocks of rows: no copy of the history
    std::size_t n_hist = 0;
    eng.for_each_history([&](GlobalId, GlobalId, const ContactState&) { ++n_hist; });
    // rows [first, first + out.size() / ncomp) of the history, each through
    // `row(owner, partner, state, its ncomp values in out)` (a scan of the contacts per block)
    const auto history_rows = [&eng](std::size_t first, auto out, std::size_t ncomp, auto row) {
        const std::size_t end = first + out.size() / ncomp;
        std::size_t k = 0;
        eng.for_each_history([&](GlobalId owner, GlobalId partner, const ContactState& st) {
            if (k >= first && k < end) row(owner, partner, st, out.data() + (k - first) * ncomp);
            ++k;
        });
    };
    constexpr int id_width = static_cast<int>(history_ids_width(format_version));
    f.write_concat_blocks("/history/ids", n_hist, id_width, history_block,
                          [&](std::size_t first, std::span<std::int64_t> out) {
                              history_rows(first, out, id_width,
                                           [](GlobalId owner, GlobalId partner, const ContactState&,
                                              std::int64_t* r) {
                                               r[0] = owner;
                                               r[1] = partner;
                                           });
                          });
    constexpr int width = static_cast<int>(history_state_width(format_version));
    f.write_concat_blocks(
        "/history/state", n_hist, width, history_block,
        [&](std::size_t first, std::span<Real> out) {
            history_rows(first, out, width,
                         [](GlobalId, GlobalId, const ContactState& st, Real* r) {
                             r[0] = st.spring[0];
                             r[1] = st.spring[1];
                             r[2] = st.spring[2];
                             r[3] = st.impact;
                         });
        },
        "");
    for_each_field(const_cast<ParticleStore&>(p), [&](const char* name, const auto& v, Sync) {
        using V = std::decay_t<decltype(v)>;
        const std::string key = std::string("/particles/") + name;
        if constexpr (std::is_same_v<V, Field3>) {
            f.write_by_id(key, ids, v.raw().first(3 * n), 3, n_total, "");
        } else if constexpr (std::is_same_v<typename V::value_type, Real>) {
            f.write_by_id(key, ids, std::span<const Real>(v.data(), n), 1, n_total, "");
        } else { // integers (ids, material indices): written as 64-bit, widened a round at a time
            f.write_by_id(key, ids, std::span<const typename V::value_type>(v.data(), n), 1,
                          n_total);
        }
    });
    // per-rank order and slab bounds: a resume on the same rank count continues bit for bit
    f.write_concat_blocks(
        "/meta/order", n, 1, history_block, [&p](std::size_t first, std::span<std::int64_t> out) {
            std::copy_n(p.id.begin() + static_cast<std::ptrdiff_t>(first), out.size(), out.begin());
        });
    const std::vector<std::int64_t> counts = comm.all_gather(static_cast<std::int64_t>(n));
    f.write("/meta/rank_counts", std::span<const std::int64_t>(counts),
            {static_cast<hsize_t>(size)});
    const auto& bounds = eng.decomposition().bounds();
    f.write("/meta/bounds", bounds, {bounds.size()}, "m");
    // positions at the last rebuild, in store order: the resumed run rebuilds the same lists
    // in blocks of rows, as the history (whole, the array would be buffered by MPI-IO: 4 MB more
    // on each of 2 ranks at the stop of a 367,368-ball run, its peak; docs/performance.md §5)
    const std::span<const Real> ref(eng.rebuild_positions());
    f.write_concat_blocks(
        "/meta/rebuild_positions", ref.size() / 3, 3, history_block,
        [&](std::size_t first, std::span<Real> out) {
            std::copy_n(ref.begin() + static_cast<std::ptrdiff_t>(3 * first), out.size(),
                        out.begin());
        },
        "m");

    // booked records and samplers: the ledger in blocks of its packed row (whole, 1.2 MB
    // at Lethabo's 52,800 facets, the peak of a 2-rank run's stop; docs/performance.md §5)
    {
        const Ledger& L = eng.ledger();
        f.write_rank_row_blocks(
            "/ledger/rows", L.packed_size(), history_block,
            [&L](std::size_t first, std::span<Real> out) { L.pack_range(first, out); }, "");
    }
    {
        const RunRecorder::State st = rec.state();
        f.write("/recorder/series", st.series, {st.series.size()}, "");
        f.write_concat("/recorder/local", std::span<const Real>(st.local),
                       static_cast<int>(st.local.size()), "");
        f.write_concat("/recorder/trace", std::span<const Real>(st.trace), 5, "");
    }

    f.attr("/meta", "format_version", format_version);
    f.attr("/meta", "step", eng.step_count());
    f.attr("/meta", "time_s", eng.time(), "s");
    f.attr("/meta", "rebuilds", eng.rebuilds());
    f.attr("/meta", "ranks", static_cast<std::int64_t>(size));
    f.attr("/meta", "n_particles", n_total);
    f.attr("/meta", "recording", static_cast<std::int64_t>(eng.recording() ? 1 : 0));
    f.attr("/meta", "loop_step", meta.loop_step);
    f.attr("/meta", "wear_step", meta.wear_step);
    f.attr("/meta", "case", meta.case_file);
    f.attr("/meta", "trajectory_frames", meta.trajectory_frames);
    f.attr("/meta", "trajectory_file", meta.trajectory_file);
    f.attr("/meta", "resume_chain", meta.resume_chain);
    f.attr("/meta", "written_utc", utc_now());
    const std::vector<Real> e0{meta.e0.kinetic,           meta.e0.potential, meta.e0.stored,
                               meta.e0.stored_tangential, meta.e0.impact,    meta.e0.abrasion,
                               meta.e0.quadrature,        meta.e0.drive_work};
    f.write("/meta/initial_energy", e0, {e0.size()}, "J");
    f.write("/meta/driver_state", meta.extra, {meta.extra.size()}, "");
    f.commit();
    release_free_heap();
}

CheckpointMeta read_checkpoint(const std::filesystem::path& path, Engine& eng, RunRecorder& rec) {
    const int size = eng.decomposition().size(), rank = eng.decomposition().rank();
    const std::string file = path.string();
    const auto f = output::H5File::open_read(eng.comm(), path);
    const std::int64_t version = checked_format_version(f, file);
    const hsize_t width = history_state_width(version);
    const hsize_t id_width = history_ids_width(version);
    const std::int64_t n_total = f.attr_int64("/meta", "n_particles");
    if (n_total != eng.global_count())
        throw InputError(file, "--resume",
                         fmt::format("the checkpoint holds {} particles, the case {}: it belongs "
                                     "to another case or other overrides",
                                     n_total, eng.global_count()));
    const int old_ranks = static_cast<int>(f.attr_int64("/meta", "ranks"));
    const bool same = old_ranks == size;

    // which particles this rank takes, in which order
    std::vector<GlobalId> ids;
    if (same) {
        const auto counts = f.read_int64("/meta/rank_counts");
        const auto order = f.read_int64("/meta/order");
        const auto begin = std::accumulate(counts.begin(), counts.begin() + rank, std::int64_t{0});
        ids.assign(order.begin() + begin,
                   order.begin() + begin + counts[static_cast<std::size_t>(rank)]);
    } else { // another rank count: the owners by position, a block of rows at a time (the
             // whole column would be 4.4 MB at 183,684 balls on every rank, above the restore's
             // peak)
        std::vector<Real> pos;
        const auto blk = static_cast<std::int64_t>(history_block);
        for (std::int64_t b = 0; b < n_total; b += blk) {
            const std::int64_t rows = std::min(blk, n_total - b);
            f.read_row_range("/particles/position", static_cast<hsize_t>(b),
                             static_cast<hsize_t>(rows), 3, pos);
            for (std::int64_t k = 0; k < rows; ++k)
                if (eng.decomposition().owner_of(pos[3 * static_cast<std::size_t>(k) + 2]) == rank)
                    ids.push_back(b + k);
        }
    }
    // read straight into the engine's own arrays: the particles it was built with (the case's
    // insertion) are overwritten, so that two stores never coexist (peak memory on resume)
    ParticleStore& s = eng.particles();
    if (s.ball_energies && !f.exists("/particles/e_impact"))
        throw InputError(file, "output.ball_energies",
                         "the checkpoint holds no energy per ball (its run had "
                         "output.ball_energies = false), so this run cannot continue them: "
                         "resume with output.ball_energies = false");
    renew(s, ids.size()); // the insertion's arrays freed, not kept at their capacity
    for_each_field(s, [&](const char* name, auto& v, Sync) {
        using V = std::decay_t<decltype(v)>;
        const std::string key = std::string("/particles/") + name;
        // rows straight into the field (no copy of a column beside the store)
        if constexpr (std::is_same_v<V, Field3>) {
            f.read_by_id(key, ids, v.raw().first(3 * ids.size()));
        } else if constexpr (std::is_same_v<typename V::value_type, Real> ||
                             std::is_same_v<typename V::value_type, std::int64_t>) {
            f.read_by_id(key, ids, std::span<typename V::value_type>(v.data(), ids.size()));
        } else {
            const auto rows = f.read_int64_by_id(key, ids);
            for (std::size_t k = 0; k < rows.size(); ++k)
                v[k] = static_cast<typename V::value_type>(rows[k]);
        }
    });
    s.n_owned = ids.size();
    // A file of versions 1 to 4 has no ball wear per size class in its ledger rows: the sums of
    // this rank's balls' energies instead (added to the ledger once its rows are read).
    const std::vector<Real>& classes = eng.config().book.ball_classes;
    std::vector<Real> old_class_sums(2 * classes.size(), 0.0);
    if (version < 5 && !classes.empty()) {
        const auto add = [&](std::size_t half, std::span<const Real> e) {
            for (std::size_t k = 0; k < e.size(); ++k)
                old_class_sums[half * classes.size() +
                               contact::nearest_ball_class(classes, s.radius[k])] += e[k];
        };
        if (s.ball_energies) {
            add(0, std::span<const Real>(s.e_impact.data(), ids.size()));
            add(1, std::span<const Real>(s.e_abrasion.data(), ids.size()));
        } else {
            add(0, f.read_by_id("/particles/e_impact", ids));
            add(1, f.read_by_id("/particles/e_abrasion", ids));
        }
    }

    // history entries of the particles this rank owns, read in blocks of rows (every rank reads
    // the whole history; no copy of the file's rows is held beside the entries)
    std::vector<GlobalId> sorted = std::move(ids); // the store is read: only the set is needed
    std::sort(sorted.begin(), sorted.end());
    const auto mine = [&](std::int64_t owner) {
        return std::binary_search(sorted.begin(), sorted.end(), owner);
    };
    const hsize_t n_rows = f.dims("/history/ids").at(0);
    if (f.dims("/history/state").at(0) != n_rows)
        throw InputError(file, "/history/state", "not one row per row of /history/ids");
    HistoryList hist;
    // format 6 and before: a lifter or mesh contact's key was a place in a list (see above)
    const int analytic_slots = eng.walls().n_analytic_slots();
    std::int64_t dropped = 0;
    {
        std::vector<std::int64_t> hid;
        std::vector<Real> hstate;
        std::size_t count = 0;
        const auto blk = static_cast<hsize_t>(history_block);
        for (hsize_t b = 0; b < n_rows; b += blk) {
            f.read_row_range("/history/ids", b, std::min(blk, n_rows - b), id_width, hid);
            for (std::size_t k = 0; k < hid.size() / id_width; ++k)
                count += mine(hid[id_width * k]) ? 1 : 0;
        }
        // room for the contacts that begin before the first rebuild (Engine::rebuild_with)
        hist.reserve(count + count / 8);
        for (hsize_t b = 0; b < n_rows; b += blk) {
            const hsize_t rows = std::min(blk, n_rows - b);
            f.read_row_range("/history/ids", b, rows, id_width, hid);
            f.read_row_range("/history/state", b, rows, width, hstate);
            for (std::size_t k = 0; k < rows; ++k) {
                // every rank reads every row: a bad one is refused on all ranks alike
                if (hid[id_width * k + 1] >= n_total ||
                    hid[id_width * k + 1] < std::numeric_limits<HistoryId>::min())
                    throw InputError(file, "/history/ids",
                                     fmt::format("partner {} of particle {} is not a particle "
                                                 "id (0 to {}) or a wall key",
                                                 hid[id_width * k + 1], hid[id_width * k],
                                                 n_total - 1));
                if (!mine(hid[id_width * k])) continue;
                const GlobalId partner = hid[id_width * k + 1];
                if (version < 8 && is_wall_partner(partner) &&
                    wall_of_partner(partner) >= analytic_slots) {
                    ++dropped;
                    continue;
                }
                HistoryEntry h;
                h.owner = static_cast<HistoryId>(hid[id_width * k]);
                h.partner = static_cast<HistoryId>(hid[id_width * k + 1]);
                const Real* r = hstate.data() + width * k;
                for (int c = 0; c < 3; ++c) h.state.spring[c] = r[c];
                h.state.impact = r[3];
                hist.push_back(h);
            }
        }
    }
    std::vector<GlobalId>().swap(sorted);
    const std::vector<Real> bounds = f.read_double("/meta/bounds");
    std::vector<Real> ref;
    if (same) { // this rank's rows only
        const auto counts = f.read_int64("/meta/rank_counts");
        const auto begin = std::accumulate(counts.begin(), counts.begin() + rank, std::int64_t{0});
        const auto n_ref = static_cast<hsize_t>(counts[static_cast<std::size_t>(rank)]);
        if (f.dims("/meta/rebuild_positions").at(0) !=
            static_cast<hsize_t>(std::accumulate(counts.begin(), counts.end(), std::int64_t{0})))
            throw InputError(file, "/meta/rebuild_positions", "not one row per particle");
        f.read_row_range("/meta/rebuild_positions", static_cast<hsize_t>(begin), n_ref, 3, ref);
    }
    eng.restore(std::move(s), std::move(hist), f.attr_double("/meta", "time_s"),
                f.attr_int64("/meta", "step"), f.attr_int64("/meta", "rebuilds"),
                same ? &bounds : nullptr, same ? &ref : nullptr);
    eng.set_recording(f.attr_int64("/meta", "recording") != 0);
    std::vector<Real>().swap(ref); // the restore's rebuild is done (4.4 MB at 183,684 balls)

    // records: this rank's row, or (another rank count) the sum on rank 0. One row of the file
    // at a time, summed in place: the rows of every old rank at once, and copies of the ledger
    // to sum and zero them, would be 5.7 MB above the restore's peak on each of 2 ranks resuming
    // a 1-rank Lethabo checkpoint (its ledger is 1.2 MB; docs/performance.md §5).
    Ledger& L = eng.ledger();
    // older rows end before the ball class sums (version 4 and before) and hold the tangential
    // springs' work in the place of the quadrature by kind (6 and before)
    const PackedLayout layout{.ball_sums = version >= 5, .quadrature_by_kind = version >= 7};
    const std::size_t len = L.packed_size(layout);
    const auto old_rows = static_cast<hsize_t>(old_ranks);
    if (f.dims("/ledger/rows") != std::vector<hsize_t>{old_rows, static_cast<hsize_t>(len)})
        throw InputError(file, "--resume", "the booked records do not match this case's outputs");
    const std::vector<hsize_t> local_dims = f.dims("/recorder/local");
    if (local_dims.size() != 2 || local_dims[0] != old_rows)
        throw InputError(file, "/recorder/local", "not one row per rank of the checkpoint");
    const auto llen = static_cast<std::size_t>(local_dims[1]);
    RunRecorder::State st;
    st.series = f.read_double("/recorder/series");
    // Collective reads: every rank reads each row it needs. The ledger row goes into `into` (or
    // nowhere: a rank that only takes part in the read) a block of values at a time; read whole,
    // the 1.2 MB row of Lethabo's 52,800 facets and the read's buffers would be 1.2 MB above the
    // restore on each of 2 ranks resuming a 1-rank checkpoint (docs/performance.md §5).
    std::vector<Real> local_row;
    const auto read_row = [&](int r, Ledger* into) {
        f.read_row_blocks("/ledger/rows", static_cast<hsize_t>(r), history_block,
                          [&](std::size_t first, std::span<const Real> v) {
                              if (into) into->unpack_range(first, v, layout);
                          });
        if (llen > 0)
            f.read_row_range("/recorder/local", static_cast<hsize_t>(r), 1, llen, local_row);
    };
    if (same) {
        read_row(rank, &L);
        st.local = std::move(local_row);
    } else {
        read_row(0, &L); // identical records (window length, bin samples) come from any row
        st.local = local_row;
        if (rank != 0) { // the sums are rank 0's: the other ranks keep only the identical records
            L.clear_additive();
            std::fill(st.local.begin(), st.local.end(), 0.0);
        }
        std::optional<Ledger> part;
        for (int r = 1; r < old_ranks; ++r) {
            if (rank == 0 && !part) part.emplace(L);
            read_row(r, rank == 0 ? &*part : nullptr);
            if (rank != 0) continue;
            L.add_additive(*part);
            for (std::size_t k = 0; k < llen; ++k) st.local[k] += local_row[k];
        }
    }
    if (!layout.ball_sums) // each rank's balls' part (older files; zero otherwise)
        for (std::size_t k = 0; k < classes.size(); ++k) {
            L.ball_impact[k] += old_class_sums[k];
            L.ball_abrasion[k] += old_class_sums[classes.size() + k];
        }
    if (rank == 0)
        st.trace = f.read_double("/recorder/trace"); // sorted at the end anyway
    else
        (void)f.read_double("/recorder/trace");
    rec.set_state(st, file);

    CheckpointMeta meta;
    meta.loop_step = f.attr_int64("/meta", "loop_step");
    meta.wear_step = f.attr_int64("/meta", "wear_step");
    meta.case_file = f.attr_string("/meta", "case");
    const auto e0 = f.read_double("/meta/initial_energy");
    const std::size_t n_e0 = version >= 7 ? 8 : 5;
    if (e0.size() != n_e0)
        throw InputError(file, "/meta/initial_energy",
                         fmt::format("{} values, not {}", e0.size(), n_e0));
    if (version >= 7) {
        meta.e0.kinetic = e0[0];
        meta.e0.potential = e0[1];
        meta.e0.stored = e0[2];
        meta.e0.stored_tangential = e0[3];
        meta.e0.impact = e0[4];
        meta.e0.abrasion = e0[5];
        meta.e0.quadrature = e0[6];
        meta.e0.drive_work = e0[7];
    } else {
        meta.e0.kinetic = e0[0];
        meta.e0.potential = e0[1];
        meta.e0.stored = e0[2];
        meta.e0.impact = e0[3];
        meta.e0.drive_work = e0[4];
    }
    meta.extra = f.read_double("/meta/driver_state");
    meta.format_version = version;
    meta.dropped_mesh_contacts = eng.decomposition().comm().sum(dropped);
    meta.trajectory_frames =
        f.has_attr("/meta", "trajectory_frames") ? f.attr_int64("/meta", "trajectory_frames") : 0;
    if (f.has_attr("/meta", "trajectory_file"))
        meta.trajectory_file = f.attr_string("/meta", "trajectory_file");
    if (f.has_attr("/meta", "resume_chain"))
        meta.resume_chain = f.attr_string("/meta", "resume_chain");
    meta.step = f.attr_int64("/meta", "step");
    meta.time = f.attr_double("/meta", "time_s");
    if (f.has_attr("/meta", "written_utc"))
        meta.written_utc = f.attr_string("/meta", "written_utc");
    release_free_heap();
    return meta;
}

} // namespace mw::sim
