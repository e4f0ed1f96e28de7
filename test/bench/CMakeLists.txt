find_package(benchmark REQUIRED)
add_executable(tandem_bench_learn bench_learn.cpp)
target_link_libraries(tandem_bench_learn PRIVATE tandem benchmark::benchmark benchmark::benchmark_main)
target_compile_options(tandem_bench_learn PRIVATE ${TANDEM_WARNINGS})

# Filter stage: Google Benchmark of predict / update / step, and the latency harness (p50/p99/
# max and the floor) that scripts/bench-filter.sh runs together with the NumPy comparison.
add_executable(tandem_bench_filter bench_filter.cpp)
target_link_libraries(tandem_bench_filter PRIVATE tandem benchmark::benchmark benchmark::benchmark_main)
target_compile_options(tandem_bench_filter PRIVATE ${TANDEM_WARNINGS})
add_executable(tandem_filter_latency filter_latency.cpp)
target_link_libraries(tandem_filter_latency PRIVATE tandem nlohmann_json::nlohmann_json)
target_compile_options(tandem_filter_latency PRIVATE ${TANDEM_WARNINGS})

# Validation stage: one validate() of a 14-joint target per branch (pass, clamp, hold).
add_executable(tandem_bench_validate bench_validate.cpp)
target_link_libraries(tandem_bench_validate PRIVATE tandem benchmark::benchmark benchmark::benchmark_main)
target_compile_options(tandem_bench_validate PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_bench_validate PRIVATE TANDEM_URDF="${PROJECT_SOURCE_DIR}/urdf/yumi.urdf")

# Evaluation: the letters ablation of docs/evaluation.md, one filter variant per run.
add_executable(tandem_eval_ablation eval_ablation.cpp)
target_link_libraries(tandem_eval_ablation PRIVATE tandem tandem_eval CLI11::CLI11)
target_compile_options(tandem_eval_ablation PRIVATE ${TANDEM_WARNINGS})
