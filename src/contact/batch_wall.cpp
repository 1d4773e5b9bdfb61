#include "millwear/contact/batch.hpp"

#include "clones.hpp"

// The ball-wall batch, in a translation unit of its own: beside the ball-pair kernels, GCC's
// per-unit inlining budget ran out and left the Eigen helpers of those kernels out of line
// (3x slower). Same options and clones as batch.cpp.

namespace mw::contact {

MW_BATCH_CLONES void evaluate_wall_batch(const LinearLaw& law, const LinearLaw::Coef* coefs,
                                         WallBatch& b, int m, bool uniform, Real dt) noexcept {
    if (uniform)
        evaluate_wall_batch_impl<true>(law, coefs, b, m, dt);
    else
        evaluate_wall_batch_impl<false>(law, coefs, b, m, dt);
}

MW_BATCH_CLONES void evaluate_wall_batch(const HertzMindlinLaw& law,
                                         const HertzMindlinLaw::Coef* coefs, WallBatch& b, int m,
                                         bool uniform, Real dt) noexcept {
    if (uniform)
        evaluate_wall_batch_impl<true>(law, coefs, b, m, dt);
    else
        evaluate_wall_batch_impl<false>(law, coefs, b, m, dt);
}

} // namespace mw::contact
