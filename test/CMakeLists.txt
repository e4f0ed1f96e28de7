find_package(GTest REQUIRED)
include(GoogleTest)

# The tests' small model (model/model_fixture.hpp) is trained once per ctest run by this fixture
# test and loaded by every test process that uses it, instead of being trained in each of them.
add_executable(tandem_test_fixture fixture_small_bundle.cpp)
target_include_directories(tandem_test_fixture PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_test_fixture PRIVATE tandem GTest::gtest)
target_compile_options(tandem_test_fixture PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_test_fixture PRIVATE TANDEM_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  TANDEM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
set(TANDEM_TEST_SMALL_BUNDLE ${CMAKE_CURRENT_BINARY_DIR}/small_bundle.json)
add_test(NAME fixture.small_bundle COMMAND tandem_test_fixture ${TANDEM_TEST_SMALL_BUNDLE})
set_tests_properties(fixture.small_bundle PROPERTIES FIXTURES_SETUP small_bundle)
set(TANDEM_TEST_PROPERTIES PROPERTIES FIXTURES_REQUIRED small_bundle
  ENVIRONMENT TANDEM_TEST_SMALL_BUNDLE=${TANDEM_TEST_SMALL_BUNDLE})

# One test binary for the library (fast to link, one discovery step).
add_executable(tandem_tests
  # by layer, as the library (test/ mirrors src/)
  core/test_student_t.cpp
  core/test_chi_square.cpp
  core/test_flush_denormals.cpp
  core/test_assert.cpp
  core/test_json_reader.cpp
  gp/test_se_ard_kernel.cpp
  gp/test_gp_model.cpp
  gp/test_gp_training.cpp
  learn/test_gpmp.cpp
  io/test_demonstration.cpp
  io/test_lcm_log.cpp
  io/test_pose_check.cpp
  io/test_message_decode.cpp
  io/test_manifest.cpp
  filter/test_moment_matching.cpp
  filter/test_gp_adf.cpp
  filter/test_filter_properties.cpp
  filter/test_vexp.cpp
  filter/test_worker_handover.cpp
  filter/test_progressive_update.cpp
  filter/test_tracker.cpp
  filter/test_rate_modes.cpp
  filter/test_innovation_gate.cpp
  filter/test_jump_test.cpp
  filter/test_phase_slip.cpp
  filter/test_tracker_users.cpp
  model/test_bundle.cpp
  model/test_state_layout.cpp
  model/test_point_selection.cpp
  model/test_cost_calibration.cpp
  model/test_shared_length_scales.cpp
  model/test_sparse_gp.cpp
  model/test_model_cli.cpp
  model/test_shared_data_eval.cpp
  model/test_style_state.cpp
  model/test_json_overflow.cpp
  recognise/test_laplace_gpc.cpp
  recognise/test_features.cpp
  recognise/test_task_recognizer.cpp
  recognise/test_option_search.cpp
  recognise/test_later_window.cpp
  recognise/test_novelty_monitor.cpp
  recognise/test_cli_recognize.cpp
  recognise/test_bundle_recognizer.cpp
  validate/test_urdf_chain.cpp
  validate/test_validator.cpp
  runtime/test_runtime_parts.cpp
  runtime/test_control_loop.cpp
  runtime/test_preview_planner.cpp
  runtime/test_loop_driver.cpp
  runtime/test_task_switch.cpp
  transport/test_daemon_parts.cpp
  transport/test_daemon_settings.cpp
  transport/test_daemon_e2e.cpp
  transport/test_daemon_auto_e2e.cpp
  transport/test_daemon_commanders.cpp
  c_api/test_c_api_matches_cpp.cpp
  c_api/test_c_api_model_matches_cpp.cpp
  c_api/test_c_api_tracker.cpp
  # the research harnesses (tandem_eval)
  eval/test_promp.cpp
  eval/test_synthetic_handover.cpp
  eval/test_online_harness.cpp
  eval/test_filter_predictor.cpp
  eval/test_command_smoother.cpp
  eval/test_evaluate_cli.cpp
  apps/test_cli.cpp
)
target_include_directories(tandem_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_tests PRIVATE tandem tandem_eval GTest::gtest GTest::gtest_main)
target_link_libraries(tandem_tests PRIVATE lbfgspp::lbfgspp)  # recognise: a generic optimiser as reference
target_compile_options(tandem_tests PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_tests PRIVATE
  TANDEM_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  TANDEM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  TANDEM_CLI="$<TARGET_FILE:tandem_cli>")
target_compile_definitions(tandem_tests PRIVATE TANDEM_URDF="${PROJECT_SOURCE_DIR}/urdf/yumi.urdf")
add_dependencies(tandem_tests tandem_cli tandemd)
target_compile_definitions(tandem_tests PRIVATE TANDEM_DAEMON="$<TARGET_FILE:tandemd>")
target_link_libraries(tandem_tests PRIVATE lcm::lcm)
# gtest and Eigen parsed once per target: a precompiled header (measured when the ~45 test files
# were compiled one by one: 121 s instead of 138 s in Release; json in it too gained nothing).
target_precompile_headers(tandem_tests PRIVATE <gtest/gtest.h> <Eigen/Dense> <vector> <string> <memory> <cmath>)
# The test files compiled in batches (a unity build): each batch instantiates Eigen's product and
# factorisation kernels once instead of each file doing it (they are most of a test file's
# compile time: the sanitizer build's tests take about half as long). Off
# (-DTANDEM_UNITY_TESTS=OFF) compiles one file at a time, quicker when editing a single test.
set(TANDEM_UNITY_BATCH 8 CACHE STRING "Test files per unity batch")
option(TANDEM_UNITY_TESTS "Compile the test files in batches (unity build)" ON)
if(TANDEM_UNITY_TESTS)
  set_target_properties(tandem_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${TANDEM_UNITY_BATCH})
  # g++ takes a batch's included test files for headers and warns on every fixture in an
  # anonymous namespace that a test derives from; in a batch that is each file's own fixture.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(tandem_tests PRIVATE -Wno-subobject-linkage)
  endif()
endif()
gtest_discover_tests(tandem_tests DISCOVERY_TIMEOUT 60 ${TANDEM_TEST_PROPERTIES})
# The sanitizer build runs the heavy tests on a smaller workload (test_util.hpp, kSmallWorkload).
option(TANDEM_SMALL_TESTS "Heavy tests on a smaller workload (default in the sanitizer build)" ${TANDEM_SANITIZE})
if(TANDEM_SMALL_TESTS)
  target_compile_definitions(tandem_tests PRIVATE TANDEM_SMALL_TESTS)
endif()

if(TANDEM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# The C API from a C99 program.
add_executable(tandem_c_api_test c_api/test_c_api.c)
set_target_properties(tandem_c_api_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(tandem_c_api_test PRIVATE tandem m)
target_compile_options(tandem_c_api_test PRIVATE ${TANDEM_WARNINGS})
add_test(NAME c_api.from_c99 COMMAND tandem_c_api_test)

# Allocation proof (build-notes §7.2): a separate binary, because it replaces the global
# allocation functions of the whole process (and so not in the sanitizer build, whose
# runtime owns malloc).
if(NOT TANDEM_SANITIZE)
add_executable(tandem_alloc_tests filter/test_no_alloc.cpp)
target_include_directories(tandem_alloc_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_alloc_tests PRIVATE tandem GTest::gtest GTest::gtest_main)
target_compile_options(tandem_alloc_tests PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_alloc_tests PRIVATE
  TANDEM_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  TANDEM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(tandem_alloc_tests DISCOVERY_TIMEOUT 60 ${TANDEM_TEST_PROPERTIES})

# The same proof for validate() and for decoding + checking a pose (test/alloc_counter.hpp).
add_executable(tandem_alloc_tests_validate validate/test_no_alloc_validate.cpp)
target_include_directories(tandem_alloc_tests_validate PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_alloc_tests_validate PRIVATE tandem GTest::gtest GTest::gtest_main)
target_compile_options(tandem_alloc_tests_validate PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_alloc_tests_validate PRIVATE TANDEM_URDF="${PROJECT_SOURCE_DIR}/urdf/yumi.urdf")
gtest_discover_tests(tandem_alloc_tests_validate DISCOVERY_TIMEOUT 60)

# The same proof for the daemon's control loop.
add_executable(tandem_alloc_tests_loop runtime/test_no_alloc_loop.cpp)
target_include_directories(tandem_alloc_tests_loop PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_alloc_tests_loop PRIVATE tandem GTest::gtest GTest::gtest_main)
target_compile_options(tandem_alloc_tests_loop PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_alloc_tests_loop PRIVATE TANDEM_URDF="${PROJECT_SOURCE_DIR}/urdf/yumi.urdf"
  TANDEM_DATA_DIR="${PROJECT_SOURCE_DIR}/data" TANDEM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(tandem_alloc_tests_loop DISCOVERY_TIMEOUT 60 ${TANDEM_TEST_PROPERTIES})
endif()

# The same proof for the C API's tracker.
if(NOT TANDEM_SANITIZE)
add_executable(tandem_alloc_tests_c_api c_api/test_no_alloc_c_api.cpp)
target_include_directories(tandem_alloc_tests_c_api PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_alloc_tests_c_api PRIVATE tandem GTest::gtest GTest::gtest_main)
target_compile_options(tandem_alloc_tests_c_api PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_alloc_tests_c_api PRIVATE TANDEM_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  TANDEM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(tandem_alloc_tests_c_api DISCOVERY_TIMEOUT 60 ${TANDEM_TEST_PROPERTIES})
endif()

# The model C API from C99, on a model trained by the CLI (a CTest fixture).
add_executable(tandem_c_api_model_test c_api/test_c_api_model.c)
set_target_properties(tandem_c_api_model_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(tandem_c_api_model_test PRIVATE tandem m)
target_compile_options(tandem_c_api_model_test PRIVATE ${TANDEM_WARNINGS})
add_test(NAME c_api.model_fixture COMMAND tandem_cli train ${PROJECT_SOURCE_DIR}/data/synthetic_handover/manifest.json
  -o ${CMAKE_CURRENT_BINARY_DIR}/c_api_model.json --max-points 30 --gpmp-grid 30 --restarts 1
  --recognizer-window 0.6 --recognizer-relative --recognizer-min-progress 0.8 --recognizer-min-step 0.01)
set_tests_properties(c_api.model_fixture PROPERTIES FIXTURES_SETUP c_api_model)
add_test(NAME c_api.model_from_c99 COMMAND tandem_c_api_model_test ${CMAKE_CURRENT_BINARY_DIR}/c_api_model.json
  ${PROJECT_SOURCE_DIR}/data/synthetic_handover/handover_low_08.csv)
set_tests_properties(c_api.model_from_c99 PROPERTIES FIXTURES_REQUIRED c_api_model)

# The C example of the docs (docs/examples/follow_human.c), built as C99 and run on the fixture's
# model: its joint commands equal `tandem predict`'s (the daemon's) bit for bit, per task.
add_executable(tandem_follow_human ${PROJECT_SOURCE_DIR}/docs/examples/follow_human.c)
set_target_properties(tandem_follow_human PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(tandem_follow_human PRIVATE tandem m)
target_compile_options(tandem_follow_human PRIVATE ${TANDEM_WARNINGS})
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  foreach(task handover_low handover_mid)
    add_test(NAME c_api.example_follow_human_${task}
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/c_api/compare_follow.py $<TARGET_FILE:tandem_cli>
        $<TARGET_FILE:tandem_follow_human> ${CMAKE_CURRENT_BINARY_DIR}/c_api_model.json
        ${PROJECT_SOURCE_DIR}/data/synthetic_handover/handover_low_08.csv ${task} 0.002)
    set_tests_properties(c_api.example_follow_human_${task} PROPERTIES FIXTURES_REQUIRED c_api_model)
  endforeach()
endif()

# The same proof for tandem's filter behind the online evaluation protocol (FilterPredictor).
if(NOT TANDEM_SANITIZE)
add_executable(tandem_alloc_tests_eval eval/test_no_alloc_filter_predictor.cpp)
target_include_directories(tandem_alloc_tests_eval PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_alloc_tests_eval PRIVATE tandem tandem_eval GTest::gtest GTest::gtest_main)
target_compile_options(tandem_alloc_tests_eval PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_alloc_tests_eval PRIVATE TANDEM_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  TANDEM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(tandem_alloc_tests_eval DISCOVERY_TIMEOUT 60 ${TANDEM_TEST_PROPERTIES})
endif()

# Under the sanitizers the C99 programs link through the C++ driver: clang's UBSan keeps the C++
# half of its runtime (vptr checks inside libtandem) out of C links.
if(TANDEM_SANITIZE)
  set_target_properties(tandem_c_api_test tandem_c_api_model_test tandem_follow_human PROPERTIES LINKER_LANGUAGE CXX)
endif()

# The layers: every #include of include/ and src/ runs down the layers (scripts/check-layers.py
# holds the table of allowed edges), the check itself finds planted back-edges, and the shipped
# library exports nothing of the research harnesses (tandem_eval).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME layers.includes COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check-layers.py ${PROJECT_SOURCE_DIR})
  add_test(NAME layers.check_finds_back_edges COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check-layers.py --self-test)
  # README's benchmark table is generated from the committed baseline (scripts/bench-table.py).
  add_test(NAME bench.readme_table_from_baseline
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/bench-table.py check ${PROJECT_SOURCE_DIR}/README.md
            ${PROJECT_SOURCE_DIR}/test/bench/baselines/bench_filter.json)
endif()
add_test(NAME layers.no_eval_in_shared_library
  COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DLIB=$<TARGET_FILE:tandem> -P ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.cmake)
set_tests_properties(layers.no_eval_in_shared_library PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED")
