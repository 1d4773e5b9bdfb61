mw_module(NAME core PUBLIC Eigen3::Eigen)
# EIGEN_DONT_VECTORIZE: Vec3 arithmetic is scalar everywhere (Eigen packs 3-vectors into partial
# SSE2 packets, which keeps the compiler from vectorising across contacts: contact/batch.hpp),
# and so it is the same code in every translation unit.
target_compile_definitions(mw_core INTERFACE EIGEN_MPL2_ONLY EIGEN_DONT_VECTORIZE)
