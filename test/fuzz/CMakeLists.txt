# libFuzzer targets (issue 9; test/fuzz/README.md). Built with TANDEM_FUZZ=ON, clang only: the
# whole library is then instrumented (fuzzer-no-link + ASan + UBSan, top-level CMakeLists.txt)
# and each target links libFuzzer's main. Every target is also a ctest test that runs a short
# campaign (TANDEM_FUZZ_RUNS executions, default 10⁴) from its seed corpus test/fuzz/<name>/;
# new inputs go to the build tree, never into the sources. scripts/fuzz-long.sh runs 10⁶.
set(TANDEM_FUZZ_RUNS 10000 CACHE STRING "Executions of each fuzz target in its ctest test")
set(TANDEM_FUZZ_TARGETS lcm_decode model_file demonstration_csv daemon_config filter_step)
# Only the sources the targets reach, as a static library: about half of libtandem, so the fuzz
# stage of scripts/test.sh compiles in a fraction of the time of the whole library.
set(src ${PROJECT_SOURCE_DIR}/src)
add_library(tandem_fuzz_core STATIC
  ${src}/core/student_t.cpp ${src}/core/base64.cpp ${src}/core/json_reader.cpp ${src}/gp/jitter_cholesky.cpp ${src}/gp/gp_model.cpp
  ${src}/filter/moment_matching.cpp ${src}/filter/pair_scheduler.cpp ${src}/filter/gp_adf.cpp ${src}/filter/vexp.cpp
  ${src}/filter/worker_thread.cpp ${src}/io/demonstration.cpp ${src}/io/lcm_log.cpp ${src}/model/state_layout.cpp
  ${src}/model/bundle.cpp ${src}/model/bundle_json_writer.cpp ${src}/model/bundle_json_reader.cpp
  ${src}/model/bundle_file.cpp
  ${src}/recognise/laplace_gpc.cpp ${src}/recognise/features.cpp ${src}/recognise/task_recognizer.cpp
  ${src}/recognise/task_recognizer_training.cpp
  ${src}/recognise/option_search.cpp
  ${src}/recognise/recognizer_json.cpp ${src}/recognise/bundle_recognizer.cpp ${src}/recognise/model_file.cpp
  ${src}/transport/daemon_config.cpp ${src}/transport/daemon_settings.cpp ${src}/io/manifest.cpp ${src}/gp/hyper_optimizer.cpp)
target_include_directories(tandem_fuzz_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(tandem_fuzz_core PUBLIC tandem_lcmtypes Eigen3::Eigen nlohmann_json::nlohmann_json
  Threads::Threads lbfgspp::lbfgspp lcm::lcm)
target_compile_definitions(tandem_fuzz_core PRIVATE TANDEM_VERSION="${PROJECT_VERSION}")
set_source_files_properties(${src}/filter/moment_matching.cpp ${src}/filter/pair_scheduler.cpp ${src}/filter/gp_adf.cpp
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
foreach(name IN LISTS TANDEM_FUZZ_TARGETS)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE tandem_fuzz_core)
  target_compile_options(fuzz_${name} PRIVATE ${TANDEM_WARNINGS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  file(MAKE_DIRECTORY ${work})
  # -seed fixed: the same campaign every run; -timeout: an input taking longer than 10 s is a hang.
  add_test(NAME fuzz.${name}
    COMMAND fuzz_${name} -runs=${TANDEM_FUZZ_RUNS} -seed=1 -timeout=10 -rss_limit_mb=2048
            -print_final_stats=1 -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/crash-${name}-
            ${work} ${CMAKE_CURRENT_SOURCE_DIR}/${name})
endforeach()
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE tandem_fuzz_core)
target_compile_options(fuzz_make_seeds PRIVATE ${TANDEM_WARNINGS})
# The committed binary seeds must equal fuzz_make_seeds' output (check_seeds.cmake).
add_test(NAME fuzz.seeds_match_make_seeds
  COMMAND ${CMAKE_COMMAND} -DMAKE_SEEDS=$<TARGET_FILE:fuzz_make_seeds> -DSEEDS=${CMAKE_CURRENT_SOURCE_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/made_seeds -P ${CMAKE_CURRENT_SOURCE_DIR}/check_seeds.cmake)
# Everything scripts/fuzz.sh builds.
add_custom_target(tandem_fuzz_all)
foreach(name IN LISTS TANDEM_FUZZ_TARGETS)
  add_dependencies(tandem_fuzz_all fuzz_${name})
  set_tests_properties(fuzz.${name} PROPERTIES TIMEOUT 7200)
endforeach()
add_dependencies(tandem_fuzz_all fuzz_make_seeds)
