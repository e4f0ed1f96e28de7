find_package(benchmark REQUIRED)
add_executable(tandem_bench_learn bench_learn.cpp)
target_link_libraries(tandem_bench_learn PRIVATE tandem benchmark::benchmark benchmark::benchmark_main)
target_compile_options(tandem_bench_learn PRIVATE ${TANDEM_WARNINGS})
