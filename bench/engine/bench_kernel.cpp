// The pair kernel alone: contact-law evaluations per second on realistic overlapping frames
// (Google Benchmark). Compare with bench_step's full-step figure to see what the rest costs.
#include "millwear/contact/table.hpp"

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

using namespace mw;

namespace {

template <class Pick> void run_law(benchmark::State& state, ContactModel model) {
    contact::LawConfig cfg;
    cfg.model = model;
    cfg.k_n = 4e5;
    cfg.k_t = 3e5;
    cfg.materials = {{"steel", 7800, 2e11, 0.3}};
    cfg.pairs = {{0.3, 0.5}};
    const contact::AnyLaw any = contact::make_law(cfg);
    const auto& lt = std::get<Pick>(any);
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<Real> u(-1, 1);
    const std::size_t n = 4096;
    std::vector<contact::ContactFrame> frames(n);
    std::vector<ContactState> states(n);
    for (auto& f : frames) {
        Vec3 nrm(u(rng), u(rng), u(rng));
        nrm.normalize();
        f = {nrm, 1e-5 * (1.1 + u(rng)), 0.0025, 0.002, Vec3(u(rng), u(rng), u(rng))};
    }
    const auto& p = lt.second(0, 0);
    Real sink = 0;
    for (auto _ : state) {
        for (std::size_t k = 0; k < n; ++k) {
            const auto r = lt.first.evaluate(p, frames[k], states[k], 1e-6);
            sink += r.force.x();
        }
        benchmark::DoNotOptimize(sink);
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}

void BM_linear(benchmark::State& s) {
    run_law<std::pair<contact::LinearLaw, contact::PairTable<contact::LinearLaw::Params>>>(
        s, ContactModel::linear);
}
void BM_hertz(benchmark::State& s) {
    run_law<
        std::pair<contact::HertzMindlinLaw, contact::PairTable<contact::HertzMindlinLaw::Params>>>(
        s, ContactModel::hertz);
}

} // namespace

BENCHMARK(BM_linear);
BENCHMARK(BM_hertz);
BENCHMARK_MAIN();
