#include "millwear/sim/checkpoint.hpp"

#include "millwear/core/error.hpp"
#include "millwear/output/h5file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>
#include <type_traits>

namespace mw::sim {
namespace {

constexpr std::int64_t format_version = 1;

int comm_size(MPI_Comm c) {
    int s = 1;
    MPI_Comm_size(c, &s);
    return s;
}
int comm_rank(MPI_Comm c) {
    int r = 0;
    MPI_Comm_rank(c, &r);
    return r;
}

} // namespace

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
    if (!f.has_attr("/meta", "format_version") ||
        f.attr_int64("/meta", "format_version") != format_version)
        throw InputError(checkpoint.string(), "--resume",
                         "not a millwear checkpoint (format version 1)");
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
    const MPI_Comm comm = eng.comm();
    const int size = comm_size(comm);
    auto f = output::H5File::create_atomic(comm, path);
    const ParticleStore& p = eng.particles();
    const std::size_t n = p.n_owned;
    const std::int64_t n_total = eng.global_count();
    const std::span<const GlobalId> ids(p.id.data(), n);

    for_each_field(const_cast<ParticleStore&>(p), [&](const char* name, const auto& v, Sync) {
        using V = std::decay_t<decltype(v)>;
        const std::string key = std::string("/particles/") + name;
        if constexpr (std::is_same_v<V, Field3>) {
            f.write_by_id(key, ids, v.raw().first(3 * n), 3, n_total, "");
        } else if constexpr (std::is_same_v<typename V::value_type, Real>) {
            f.write_by_id(key, ids, std::span<const Real>(v.data(), n), 1, n_total, "");
        } else {
            std::vector<std::int64_t> w(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n));
            f.write_by_id(key, ids, std::span<const std::int64_t>(w), 1, n_total);
        }
    });
    // per-rank order and slab bounds: a resume on the same rank count continues bit for bit
    std::vector<std::int64_t> order(p.id.begin(), p.id.begin() + static_cast<std::ptrdiff_t>(n));
    f.write_concat("/meta/order", std::span<const std::int64_t>(order), 1);
    std::vector<std::int64_t> counts(static_cast<std::size_t>(size));
    const auto mine = static_cast<std::int64_t>(n);
    MPI_Allgather(&mine, 1, MPI_INT64_T, counts.data(), 1, MPI_INT64_T, comm);
    f.write("/meta/rank_counts", std::span<const std::int64_t>(counts),
            {static_cast<hsize_t>(size)});
    const auto& bounds = eng.decomposition().bounds();
    f.write("/meta/bounds", bounds, {bounds.size()}, "m");
    // positions at the last rebuild, in store order: the resumed run rebuilds the same lists
    f.write_concat("/meta/rebuild_positions", std::span<const Real>(eng.rebuild_positions()), 3,
                   "m");

    // contact history
    const std::vector<HistoryEntry> hist = eng.history();
    std::vector<std::int64_t> hid;
    std::vector<Real> hstate;
    for (const auto& h : hist) {
        hid.insert(hid.end(), {h.owner, h.partner, h.state.steps});
        hstate.insert(hstate.end(), {h.state.spring[0], h.state.spring[1], h.state.spring[2],
                                     h.state.impact, h.state.abrasion, h.state.peak_force});
    }
    f.write_concat("/history/ids", std::span<const std::int64_t>(hid), 3);
    f.write_concat("/history/state", std::span<const Real>(hstate), 6, "");

    // booked records and samplers
    const std::vector<Real> led = eng.ledger().pack();
    f.write_concat("/ledger/rows", std::span<const Real>(led), static_cast<int>(led.size()), "");
    const RunRecorder::State st = rec.state();
    f.write("/recorder/series", st.series, {st.series.size()}, "");
    f.write_concat("/recorder/local", std::span<const Real>(st.local),
                   static_cast<int>(st.local.size()), "");
    f.write_concat("/recorder/trace", std::span<const Real>(st.trace), 5, "");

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
    const std::vector<Real> e0{meta.e0.kinetic, meta.e0.potential, meta.e0.stored,
                               meta.e0.dissipated, meta.e0.drive_work};
    f.write("/meta/initial_energy", e0, {5}, "J");
    f.write("/meta/driver_state", meta.extra, {meta.extra.size()}, "");
    f.commit();
}

CheckpointMeta read_checkpoint(const std::filesystem::path& path, Engine& eng, RunRecorder& rec) {
    const MPI_Comm comm = eng.comm();
    const int size = comm_size(comm), rank = comm_rank(comm);
    const std::string file = path.string();
    const auto f = output::H5File::open_read(comm, path);
    if (!f.has_attr("/meta", "format_version") ||
        f.attr_int64("/meta", "format_version") != format_version)
        throw InputError(file, "--resume", "not a millwear checkpoint (format version 1)");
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
    } else {
        const auto pos = f.read_double("/particles/position");
        for (std::int64_t k = 0; k < n_total; ++k)
            if (eng.decomposition().owner_of(pos[3 * static_cast<std::size_t>(k) + 2]) == rank)
                ids.push_back(k);
    }
    ParticleStore s;
    resize(s, ids.size());
    for_each_field(s, [&](const char* name, auto& v, Sync) {
        using V = std::decay_t<decltype(v)>;
        const std::string key = std::string("/particles/") + name;
        if constexpr (std::is_same_v<V, Field3>) {
            const auto rows = f.read_by_id(key, ids);
            std::copy(rows.begin(), rows.end(), v.raw().begin());
        } else if constexpr (std::is_same_v<typename V::value_type, Real>) {
            const auto rows = f.read_by_id(key, ids);
            std::copy(rows.begin(), rows.end(), v.begin());
        } else {
            const auto rows = f.read_int64_by_id(key, ids);
            for (std::size_t k = 0; k < rows.size(); ++k)
                v[k] = static_cast<typename V::value_type>(rows[k]);
        }
    });
    s.n_owned = ids.size();

    // history entries of the particles this rank owns
    std::vector<GlobalId> sorted = ids;
    std::sort(sorted.begin(), sorted.end());
    std::vector<HistoryEntry> hist;
    { // the file's rows are freed before the engine takes the store (peak memory on resume)
        const auto hid = f.read_int64("/history/ids");
        const auto hstate = f.read_double("/history/state");
        for (std::size_t k = 0; k < hid.size() / 3; ++k) {
            if (!std::binary_search(sorted.begin(), sorted.end(), hid[3 * k])) continue;
            HistoryEntry h;
            h.owner = hid[3 * k];
            h.partner = hid[3 * k + 1];
            h.state.steps = hid[3 * k + 2];
            for (int c = 0; c < 3; ++c)
                h.state.spring[c] = hstate[6 * k + static_cast<std::size_t>(c)];
            h.state.impact = hstate[6 * k + 3];
            h.state.abrasion = hstate[6 * k + 4];
            h.state.peak_force = hstate[6 * k + 5];
            hist.push_back(h);
        }
    }
    const std::vector<Real> bounds = f.read_double("/meta/bounds");
    std::vector<Real> ref;
    if (same) {
        const std::vector<Real> all_ref = f.read_double("/meta/rebuild_positions");
        const auto counts = f.read_int64("/meta/rank_counts");
        const auto begin = std::accumulate(counts.begin(), counts.begin() + rank, std::int64_t{0});
        ref.assign(all_ref.begin() + 3 * begin,
                   all_ref.begin() + 3 * (begin + counts[static_cast<std::size_t>(rank)]));
    }
    eng.restore(std::move(s), std::move(hist), f.attr_double("/meta", "time_s"),
                f.attr_int64("/meta", "step"), f.attr_int64("/meta", "rebuilds"),
                same ? &bounds : nullptr, same ? &ref : nullptr);
    eng.set_recording(f.attr_int64("/meta", "recording") != 0);

    // records: this rank's row, or (another rank count) the sum on rank 0
    const auto led_rows = f.read_double("/ledger/rows");
    Ledger& L = eng.ledger();
    const std::size_t len = L.pack().size();
    if (led_rows.size() != len * static_cast<std::size_t>(old_ranks))
        throw InputError(file, "--resume", "the booked records do not match this case's outputs");
    auto row = [&](int r) {
        return std::span<const Real>(led_rows).subspan(static_cast<std::size_t>(r) * len, len);
    };
    const auto local_rows = f.read_double("/recorder/local");
    RunRecorder::State st;
    st.series = f.read_double("/recorder/series");
    const std::size_t llen = local_rows.size() / static_cast<std::size_t>(old_ranks);
    st.local.assign(llen, 0.0);
    if (same) {
        L.unpack(row(rank));
        std::copy_n(local_rows.begin() + static_cast<std::ptrdiff_t>(rank * llen), llen,
                    st.local.begin());
    } else {
        L.unpack(row(0)); // identical records (window length, bin samples) come from any row
        Ledger sum = L, part = L;
        for (int r = 1; r < old_ranks; ++r) {
            part.unpack(row(r));
            sum.add_additive(part);
        }
        if (rank == 0) {
            L = sum;
            for (std::size_t k = 0; k < local_rows.size(); ++k) st.local[k % llen] += local_rows[k];
        } else {
            Ledger zero = L;
            zero.unpack(std::vector<Real>(len, 0.0));
            Ledger keep = L; // keep the identical records, zero the additive ones
            L = zero;
            L.rec_time = keep.rec_time;
            L.rec_steps = keep.rec_steps;
            L.lifter_samples = keep.lifter_samples;
        }
    }
    if (rank == 0)
        st.trace = f.read_double("/recorder/trace"); // sorted at the end anyway
    else
        (void)f.read_double("/recorder/trace");
    rec.set_state(st);

    CheckpointMeta meta;
    meta.loop_step = f.attr_int64("/meta", "loop_step");
    meta.wear_step = f.attr_int64("/meta", "wear_step");
    meta.case_file = f.attr_string("/meta", "case");
    const auto e0 = f.read_double("/meta/initial_energy");
    meta.e0 = {e0.at(0), e0.at(1), e0.at(2), e0.at(3), e0.at(4)};
    meta.extra = f.read_double("/meta/driver_state");
    meta.trajectory_frames =
        f.has_attr("/meta", "trajectory_frames") ? f.attr_int64("/meta", "trajectory_frames") : 0;
    if (f.has_attr("/meta", "trajectory_file"))
        meta.trajectory_file = f.attr_string("/meta", "trajectory_file");
    return meta;
}

} // namespace mw::sim
