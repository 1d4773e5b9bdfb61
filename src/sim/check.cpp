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

    // Calibration: a dense bed (a touching cubic lattice of the case's smallest balls in a box,
    // under gravity, with the case's law and time step) measures this machine's cost of a
    // particle-step in a settled charge; a mill's settled charge is about that dense.
    const std::int64_t n_cal = std::min<std::int64_t>(std::max<std::int64_t>(n, 1), 4000);
    Real r_min = s.particles.front().radius;
    TypeId mat = s.particles.front().material;
    for (const auto& p : s.particles)
        if (p.radius < r_min) {
            r_min = p.radius;
            mat = p.material;
        }
    const int side = std::max(2, static_cast<int>(std::cbrt(static_cast<double>(n_cal))));
    const Real h = 2 * r_min;
    std::vector<ParticleInit> cal;
    for (int i = 0; i < side; ++i)
        for (int j = 0; j < side; ++j)
            for (int k = 0; k < side; ++k)
                cal.push_back({Vec3((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h),
                               Vec3(0.01 * ((i + j + k) % 3 - 1), 0, 0), Vec3::Zero(), r_min, mat});
    const Real a = side * h;
    const geometry::StaticWalls box =
        geometry::box_walls(Vec3::Zero(), Vec3(a, a, a), mat, /*open_top=*/true);
    EngineConfig ecfg = s.engine;
    ecfg.z_min = 0;
    ecfg.z_max = a;
    Engine eng(comm, ecfg, Walls(box), cal);
    eng.set_recording(true);
    eng.run(20); // warm up
    const int cal_steps = 200;
    const auto t0 = std::chrono::steady_clock::now();
    eng.run(cal_steps);
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double el_max = el;
    MPI_Allreduce(&el, &el_max, 1, MPI_DOUBLE, MPI_MAX, comm);
    const double n_used = static_cast<double>(cal.size());
    const double pps = n_used * cal_steps / std::max(el_max, 1e-9);
    std::size_t mem = eng.memory_bytes();
    std::size_t mem_sum = mem;
    MPI_Allreduce(&mem, &mem_sum, 1, MPI_UNSIGNED_LONG, MPI_SUM, comm);
    const double bytes_per_ball = static_cast<double>(mem_sum) / n_used;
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
    out << fmt::format("memory estimate: {:.1f} MiB ({:.0f} bytes per ball of engine arrays, "
                       "measured on a dense bed of {} balls)\n",
                       bytes_per_ball * static_cast<double>(n) / (1024.0 * 1024.0), bytes_per_ball,
                       cal.size());
    const double total_steps = s.mill ? static_cast<double>(s.settle_steps + s.record_steps)
                                      : static_cast<double>(s.steps);
    const double per_step = static_cast<double>(n) / pps;
    out << fmt::format("speed here: {:.3g} particle-steps/s on {} rank(s) (calibration: {} "
                       "steps of a dense bed of {} balls)\n",
                       pps, ranks, cal_steps, cal.size());
    if (s.mill)
        out << fmt::format("estimated time per revolution: {:.1f} s\n",
                           per_step * static_cast<double>(s.steps_per_revolution));
    out << fmt::format("estimated run time: {:.1f} s\n", per_step * total_steps);
}

} // namespace mw::sim
