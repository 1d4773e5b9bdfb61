mw_module(NAME core PUBLIC Eigen3::Eigen)
target_compile_definitions(mw_core INTERFACE EIGEN_MPL2_ONLY)
