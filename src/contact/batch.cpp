#include "millwear/contact/batch.hpp"

#include "clones.hpp"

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
