#include "millwear/core/error.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/sim/scene.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <ostream>

namespace mw::sim {

void check_case(MPI_Comm comm, const io::CaseSpec& c, std::ostream& out) {
    int rank = 0, ranks = 1;
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &ranks);
    const Scene s = build_scene(c); // validates everything, inserts the charge
    const auto n = static_cast<std::int64_t>(s.particles.size());

    // Calibration: a short run of the scene's first balls (the bottom of the charge) with the
    // scene's law, walls and time step measures this machine's particle-steps/s.
    const std::int64_t n_cal = std::min<std::int64_t>(n, 4000);
    std::vector<ParticleInit> cal(s.particles.begin(), s.particles.begin() + n_cal);
    Engine eng(comm, s.engine, s.walls, cal);
    const int cal_steps = 100;
    const auto t0 = std::chrono::steady_clock::now();
    eng.run(cal_steps);
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double el_max = el;
    MPI_Allreduce(&el, &el_max, 1, MPI_DOUBLE, MPI_MAX, comm);
    const double pps = static_cast<double>(n_cal) * cal_steps / std::max(el_max, 1e-9);
    std::size_t mem = eng.memory_bytes();
    std::size_t mem_sum = mem;
    MPI_Allreduce(&mem, &mem_sum, 1, MPI_UNSIGNED_LONG, MPI_SUM, comm);
    const double bytes_per_ball = static_cast<double>(mem_sum) / static_cast<double>(n_cal);
    if (rank != 0) return;

    out << fmt::format("case: {}\n", c.source.string());
    out << fmt::format("kind: {}\n", s.mill ? "mill" : "generic scene");
    out << fmt::format("particles: {}\n", n);
    if (s.mill) {
        for (std::size_t k = 0; k < s.balls_per_class.size(); ++k)
            out << fmt::format("  size class {}: d = {:.4g} m, {} balls\n", k, s.class_diameters[k],
                               s.balls_per_class[k]);
        out << fmt::format("charge mass: {:.6g} kg\n", s.charge_mass);
        out << fmt::format("speed: {:.4g} rpm ({:.4g} of critical {:.4g} rpm), {:.5g} s per "
                           "revolution\n",
                           s.rpm, s.rpm / s.critical_rpm, s.critical_rpm, s.revolution_time);
    }
    out << fmt::format("dt: {:.6g} s\n", s.engine.dt);
    out << fmt::format("critical dt scale: {:.6g} s ({}; dt limit {:.6g} s)\n", s.dt_scale,
                       s.engine.law.model == contact::Model::linear ? "2 sqrt(m_min/k_n)"
                                                                    : "Hertz contact time",
                       0.5 * s.dt_scale);
    if (s.mill) {
        out << fmt::format("steps per revolution: {}\n", s.steps_per_revolution);
        out << fmt::format("steps: {} settle + {} record\n", s.settle_steps, s.record_steps);
    } else {
        out << fmt::format("steps: {}\n", s.steps);
    }
    out << fmt::format("memory estimate: {:.1f} MiB ({:.0f} bytes per ball, measured on {} "
                       "balls)\n",
                       bytes_per_ball * static_cast<double>(n) / (1024.0 * 1024.0), bytes_per_ball,
                       n_cal);
    const double total_steps = s.mill ? static_cast<double>(s.settle_steps + s.record_steps)
                                      : static_cast<double>(s.steps);
    const double per_step = static_cast<double>(n) / pps;
    out << fmt::format("speed here: {:.3g} particle-steps/s on {} rank(s) (calibration: {} "
                       "steps of {} balls)\n",
                       pps, ranks, cal_steps, n_cal);
    if (s.mill)
        out << fmt::format("estimated time per revolution: {:.1f} s\n",
                           per_step * static_cast<double>(s.steps_per_revolution));
    out << fmt::format("estimated run time: {:.1f} s\n", per_step * total_steps);
}

} // namespace mw::sim
