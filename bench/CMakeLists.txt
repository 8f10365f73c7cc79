add_executable(elbowcal_bench elbowcal_bench.cc)
target_link_libraries(elbowcal_bench PRIVATE elbowcal_runner benchmark::benchmark)

# smoke test: every benchmark once, briefly (the largest Ceres sizes are left to scripts/bench)
add_test(NAME bench_smoke COMMAND elbowcal_bench --benchmark_min_time=0.001
         "--benchmark_filter=-BM_CalibrateCeres/(20000|100000)")
