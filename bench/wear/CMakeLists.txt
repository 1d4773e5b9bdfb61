# Benchmarks of the wear profile update (Google Benchmark).
add_executable(bench_wear_solve bench_solve.cpp)
target_link_libraries(bench_wear_solve PRIVATE mw::optimise benchmark::benchmark)
mw_warnings(bench_wear_solve)
