#pragma once
/// \file
/// Tiny mill scenes for the stability stress tests (issue 7): the Moys mill
/// (cases/moys2001/mill60.toml) with a few hundred balls and short windows through `--set`
/// overrides, and readers of what a run leaves behind.
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/run.hpp"

#include <mpi.h>

#include "mpi_world.hpp"
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace mw::stress {

namespace fs = std::filesystem;

/// The Moys mill with `overrides` (KEY=VALUE) on top of 300 balls, 0.05 revolution to settle
/// and 0.05 recorded (about 0.17 s: the balls fall from the lattice and pile up), on the graded
/// wear cells the stress cases were measured with (docs/robustness.md: at dt_fraction 0.6 the
/// charge gains 0.57 of the energy scale, just past the watch's 0.5; the case's uniform cells
/// are other facets of the same lifter top, another chaotic history).
inline io::CaseSpec moys(const std::vector<std::string>& overrides) {
    std::vector<io::Override> o{io::parse_override("charge.count=300"),
                                io::parse_override("run.settle_revolutions=0.05"),
                                io::parse_override("run.record_revolutions=0.05"),
                                io::parse_override("lifters.cell_spacing=graded")};
    for (const auto& s : overrides) o.push_back(io::parse_override(s));
    return io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
}

using test::world_rank;
using test::world_size;

/// A result path in the test's working folder, per rank count; stale files of an earlier run
/// (result, checkpoint, dump) are removed first.
inline fs::path fresh_output(const std::string& what) {
    const fs::path out = fs::current_path() / (what + "_np" + std::to_string(world_size()) + ".h5");
    if (world_rank() == 0)
        for (const fs::path& p : {out, sim::checkpoint_path(out), sim::failure_dump_path(out)})
            fs::remove(p);
    MPI_Barrier(MPI_COMM_WORLD);
    return out;
}

/// What a finished run wrote: ball count, energy balance error, final positions and radii.
struct Finished {
    std::int64_t n = 0;
    double balance = 0, dt = 0;
    std::vector<double> x, r;
};
inline Finished read_result(const fs::path& out) {
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, out);
    Finished d;
    d.n = f.attr_int64("/summary", "n_particles");
    d.balance = f.attr_double("/summary", "energy_balance_error");
    d.dt = f.attr_double("/summary", "dt_s");
    d.x = f.read_double("/particles/final/position");
    d.r = f.read_double("/particles/final/radius");
    return d;
}

/// Balls whose centre is farther from the axis than the shell radius plus their radius, or
/// outside [0, length] by more than their radius.
inline int outside(const Finished& d, double radius, double length) {
    int n = 0;
    for (std::size_t i = 0; i < d.r.size(); ++i) {
        const double rho = std::hypot(d.x[3 * i], d.x[3 * i + 1]);
        const double z = d.x[3 * i + 2];
        if (!(rho <= radius + d.r[i]) || !(z >= -d.r[i]) || !(z <= length + d.r[i])) ++n;
    }
    return n;
}

/// The largest overlap of two balls over the smaller radius (all pairs; a few hundred balls).
inline double worst_pair_overlap(const Finished& d) {
    double worst = 0;
    const std::size_t n = d.r.size();
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j) {
            const double dx = d.x[3 * i] - d.x[3 * j], dy = d.x[3 * i + 1] - d.x[3 * j + 1],
                         dz = d.x[3 * i + 2] - d.x[3 * j + 2];
            const double ov = d.r[i] + d.r[j] - std::sqrt(dx * dx + dy * dy + dz * dz);
            if (ov > 0) worst = std::max(worst, ov / std::min(d.r[i], d.r[j]));
        }
    return worst;
}

} // namespace mw::stress
