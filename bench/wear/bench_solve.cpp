// 3D profile update on the thesis-sized grid: 43 x 101 nodes (42 circumferential divisions of the
// Lethabo lifter, 100 axial cells), noisy V of about 3 mm of wear, thesis weights. One process:
//   ./bench_wear_solve   (coplanarity off, penalty 1e4, enforce by multipliers; all bounded Newton)
//   ./bench_wear_solve --benchmark_filter=almm      (enforce by TAOALMM: ~40 s, not converged)
#include "millwear/optimise/solve.hpp"

#include <benchmark/benchmark.h>
#include <mpi.h>

#include <cmath>
#include <random>

using namespace mw;
using namespace mw::optimise;

namespace {

struct Case {
    Grid3D g;
    std::vector<Real> V;
};

Case lethabo_grid() {
    // The Lethabo double wave (mesh/lethabo/unworn.csv, s = 0, 1, ..., 41, 42.2 cm), 5.79 m
    // long.
    const double h_cm[] = {1,    1.3,  1.45, 1.7, 2.25, 3.2,  3.9, 4.5,  4.8,  5.05, 5.15,
                           5.05, 4.8,  4.5,  3.9, 3.2,  2.25, 1.4, 0.75, 0.35, 0.1,  0,
                           0.1,  0.35, 0.75, 1.4, 2.25, 3.2,  3.9, 4.5,  4.8,  5.05, 5.15,
                           5.05, 4.8,  4.5,  3.9, 3.2,  2.25, 1.7, 1.45, 1.3,  1};
    Case c;
    const int n = 42, m = 100;
    for (int i = 0; i <= n; ++i) c.g.s_nodes.push_back(i < n ? 0.01 * i : 0.422);
    for (int j = 0; j <= m; ++j) c.g.z_nodes.push_back(5.79 * j / m);
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= m; ++j) c.g.y.push_back(0.01 * h_cm[i]);
    std::mt19937 rng(1);
    std::uniform_real_distribution<Real> u(-1, 1);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            const Real depth = 0.003 * (1.5 - Real(i) / n) * (1 + 0.5 * u(rng));
            c.V.push_back(depth * (c.g.s_nodes[i + 1] - c.g.s_nodes[i]) * (5.79 / m));
        }
    return c;
}

void solve(benchmark::State& state, Coplanarity cp,
           Weights::Enforce how = Weights::Enforce::multipliers) {
    static const Case c = lethabo_grid();
    Weights w;
    w.coplanarity = cp;
    w.enforce_method = how;
    w.coplanarity_weight = 1e4;
    SolveReport r;
    for (auto _ : state) {
        r = solve_3d(MPI_COMM_WORLD, c.g, c.V, w, -1.0);
        benchmark::DoNotOptimize(r.y_new.data());
    }
    state.counters["iterations"] = r.iterations;
    state.counters["dV_rel"] = (r.sum_V_removed - r.sum_V) / r.sum_V;
    state.counters["coplanarity_res_m"] = r.max_coplanarity_residual;
    state.SetLabel(r.converged_reason);
}

void BM_solve3d_off(benchmark::State& s) {
    solve(s, Coplanarity::off);
}
void BM_solve3d_penalty(benchmark::State& s) {
    solve(s, Coplanarity::penalty);
}
void BM_solve3d_enforce(benchmark::State& s) {
    solve(s, Coplanarity::enforce);
}
void BM_solve3d_enforce_almm(benchmark::State& s) {
    solve(s, Coplanarity::enforce, Weights::Enforce::almm);
}

} // namespace

BENCHMARK(BM_solve3d_off)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_solve3d_penalty)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_solve3d_enforce)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_solve3d_enforce_almm)->Unit(benchmark::kMillisecond)->Iterations(1);

int main(int argc, char** argv) {
    MPI_Init(&argc, &argv);
    {
        PetscSession session(MPI_COMM_WORLD);
        benchmark::Initialize(&argc, argv);
        benchmark::RunSpecifiedBenchmarks();
        benchmark::Shutdown();
    }
    MPI_Finalize();
    return 0;
}
