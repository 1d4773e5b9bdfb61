#include "millwear/contact/batch.hpp"

// One clone per instruction set, selected at load time (GCC function multi-versioning): the
// binary stays portable and the lanes are as wide as the machine allows. The translation unit
// is compiled with -ffp-contract=off (CMakeLists.txt), so no clone fuses a multiply-add and all
// give bitwise the scalar result.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define MW_BATCH_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define MW_BATCH_CLONES
#endif

namespace mw::contact {

MW_BATCH_CLONES void evaluate_batch(const LinearLaw& law, const BallPairCoef<LinearLaw>* coefs,
                                    PairBatch& b, int m, bool uniform, Real dt) noexcept {
    if (uniform)
        evaluate_batch_impl<true>(law, coefs, b, m, dt);
    else
        evaluate_batch_impl<false>(law, coefs, b, m, dt);
}

MW_BATCH_CLONES void evaluate_batch(const HertzMindlinLaw& law,
                                    const BallPairCoef<HertzMindlinLaw>* coefs, PairBatch& b, int m,
                                    bool uniform, Real dt) noexcept {
    if (uniform)
        evaluate_batch_impl<true>(law, coefs, b, m, dt);
    else
        evaluate_batch_impl<false>(law, coefs, b, m, dt);
}

} // namespace mw::contact
