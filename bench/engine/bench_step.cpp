// Full-step throughput of the engine: particle-steps/s of a dense box of N balls (default
// 20,000) with gravity, linear law, all records on. Run under mpirun for several rank counts;
// prints one CSV line: ranks,n,steps,seconds,particle_steps_per_s,rebuilds,halo_bytes_per_step.
#include "millwear/core/free_heap.hpp"
#include "millwear/sim/engine.hpp"

#include <fmt/format.h>
#include <mpi.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

using namespace mw;

int main(int argc, char** argv) {
    mw::configure_heap(); // before any large block (docs/performance.md §5)
    MPI_Init(&argc, &argv);
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    const int nx = argc > 1 ? std::atoi(argv[1]) : 20; // 20 x 20 x 50 = 20,000 balls
    const int nz = argc > 2 ? std::atoi(argv[2]) : 50;
    const int steps = argc > 3 ? std::atoi(argv[3]) : 1000;
    const Real r = 0.005, gap = 1.001;

    sim::EngineConfig cfg;
    cfg.law.model = ContactModel::linear;
    cfg.law.k_n = 4e5;
    cfg.law.k_t = 3e5;
    cfg.law.materials = {{"steel", 7800, 2e11, 0.3}};
    cfg.law.pairs = {{0.3, 0.5}};
    const Real m = ball_mass(7800, r);
    cfg.dt = 0.1 * 2 * std::sqrt(m / 4e5);
    const Real h = 2 * r * gap, a = nx * h, c = nz * h;
    cfg.z_min = 0;
    cfg.z_max = c;
    const geometry::StaticWalls w = geometry::box_walls(Vec3::Zero(), Vec3(a, a, c), 0);
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<Real> u(-1, 1);
    std::vector<sim::ParticleInit> init;
    for (int i = 0; i < nx; ++i)
        for (int j = 0; j < nx; ++j)
            for (int k = 0; k < nz; ++k)
                init.push_back({Vec3((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h),
                                0.5 * Vec3(u(rng), u(rng), u(rng)), Vec3::Zero(), r, 0});
    sim::Engine eng(MPI_COMM_WORLD, cfg, sim::Walls(w), init);
    eng.set_recording(true);
    eng.run(100); // settle into a dense, colliding bed
    MPI_Barrier(MPI_COMM_WORLD);
    const auto t0 = std::chrono::steady_clock::now();
    const auto rb0 = eng.rebuilds();
    eng.run(steps);
    MPI_Barrier(MPI_COMM_WORLD);
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    unsigned long halo = eng.halo_bytes_per_step(), halo_sum = 0;
    MPI_Reduce(&halo, &halo_sum, 1, MPI_UNSIGNED_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
    const auto n = eng.global_count();
    if (rank == 0)
        std::printf("%d,%lld,%d,%.4f,%.4g,%lld,%lu\n", size, static_cast<long long>(n), steps, el,
                    static_cast<double>(n) * steps / el,
                    static_cast<long long>(eng.rebuilds() - rb0), halo_sum);
    MPI_Finalize();
    return 0;
}
