cmake_minimum_required(VERSION 3.16)
project(tandem VERSION 0.1.0 LANGUAGES C CXX)

# tandem: GP-based human-robot interaction (learn -> model -> filter -> recognise -> validate
# -> transport). Every dependency is a Debian 12 package named in scripts/debian-packages.txt;
# nothing is downloaded at configure or build time.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Installed programs find libtandem next to them (<prefix>/lib) without LD_LIBRARY_PATH.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../lib")
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TANDEM_WERROR "Treat compiler warnings as errors (the test build)" OFF)
option(TANDEM_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)
option(TANDEM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(TANDEM_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(TANDEM_FUZZ "Build the libFuzzer targets of test/fuzz (clang only; ASan + UBSan)" OFF)

set(TANDEM_WARNINGS -Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 reports false "maybe-uninitialized" and "array-bounds" positives inside its own
  # avx512fintrin.h when Eigen's AVX-512 packets are inlined into code on small fixed-size
  # vectors (-march=native on AVX-512 machines). The ASan build checks bounds for real.
  list(APPEND TANDEM_WARNINGS -Wno-maybe-uninitialized -Wno-array-bounds)
endif()
if(TANDEM_WERROR)
  list(APPEND TANDEM_WARNINGS -Werror)
endif()
if(TANDEM_NATIVE)
  add_compile_options(-march=native)
endif()
if(TANDEM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TANDEM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TANDEM_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- dependencies (build-notes §3) -------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_path(LBFGSPP_INCLUDE_DIR LBFGS.h REQUIRED)
add_library(lbfgspp::lbfgspp INTERFACE IMPORTED)
set_target_properties(lbfgspp::lbfgspp PROPERTIES
  INTERFACE_INCLUDE_DIRECTORIES ${LBFGSPP_INCLUDE_DIR}
  INTERFACE_LINK_LIBRARIES Eigen3::Eigen)
find_package(orocos_kdl REQUIRED)
find_package(urdfdom REQUIRED)
find_path(LCM_INCLUDE_DIR lcm/lcm.h REQUIRED)
find_library(LCM_LIBRARY lcm REQUIRED)
add_library(lcm::lcm UNKNOWN IMPORTED)
set_target_properties(lcm::lcm PROPERTIES IMPORTED_LOCATION ${LCM_LIBRARY}
  INTERFACE_INCLUDE_DIRECTORIES ${LCM_INCLUDE_DIR})
find_program(LCM_GEN lcm-gen REQUIRED)

# ---- LCM message types (lcmtypes/, package tandem), C++ headers generated at build time --------
# The headers land in <build>/lcmgen/tandem/<type>.hpp (#include <tandem/human_pose_t.hpp>).
# They are a SYSTEM include directory: lcm-gen's code warns under -Wconversion and friends.
# They need only <lcm/lcm_coretypes.h> (inline functions), not liblcm itself.
set(TANDEM_LCM_TYPES human_pose_t robot_joint_state_t joint_target_t task_belief_t daemon_status_t joint_preview_t)
set(TANDEM_LCMGEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/lcmgen)
set(tandem_lcm_files "")
set(tandem_lcm_headers "")
foreach(t IN LISTS TANDEM_LCM_TYPES)
  list(APPEND tandem_lcm_files ${CMAKE_CURRENT_SOURCE_DIR}/lcmtypes/${t}.lcm)
  list(APPEND tandem_lcm_headers ${TANDEM_LCMGEN_DIR}/tandem/${t}.hpp)
endforeach()
add_custom_command(OUTPUT ${tandem_lcm_headers}
  COMMAND ${LCM_GEN} -x --cpp-std c++11 --cpp-hpath ${TANDEM_LCMGEN_DIR} ${tandem_lcm_files}
  DEPENDS ${tandem_lcm_files}
  COMMENT "lcm-gen: C++ headers of the tandem LCM types"
  VERBATIM)
add_custom_target(tandem_lcmtypes_gen DEPENDS ${tandem_lcm_headers})
add_library(tandem_lcmtypes INTERFACE)
add_dependencies(tandem_lcmtypes tandem_lcmtypes_gen)
target_include_directories(tandem_lcmtypes SYSTEM INTERFACE
  $<BUILD_INTERFACE:${TANDEM_LCMGEN_DIR}> $<BUILD_INTERFACE:${LCM_INCLUDE_DIR}>)

# ---- the library -------------------------------------------------------------------------------
# The source list runs by layer, lowest first; a file includes only its own layer and the layers
# above it in this list (scripts/check-layers.py, the test "layers.includes", holds the table).
add_library(tandem SHARED
  # core: errors, small numerics shared by every layer
  src/core/student_t.cpp
  src/core/chi_square.cpp
  src/core/base64.cpp
  src/core/json_reader.cpp
  # gp: SE-ARD kernel, GP regression, jittered Cholesky, type-II ML
  src/gp/jitter_cholesky.cpp
  src/gp/gp_model.cpp
  src/gp/gp_training.cpp
  src/gp/hyper_optimizer.cpp
  # learn: GP movement primitives (GPMP)
  src/learn/gpmp.cpp
  # io: demonstration CSV, LCM logs, the training manifest, LCM message decode and pose checks
  src/io/demonstration.cpp
  src/io/lcm_log.cpp
  src/io/manifest.cpp
  src/io/pose_check.cpp
  # filter: moment matching, GP-ADF predict/update, the tracker (the belief over time), the command smoother
  src/filter/vexp.cpp
  src/filter/worker_thread.cpp
  src/filter/moment_matching.cpp
  src/filter/pair_scheduler.cpp
  src/filter/gp_adf.cpp
  src/filter/tracker.cpp
  src/filter/tracker_rate_modes.cpp
  src/filter/correction_smoother.cpp
  # model: the state layout, training, the model file, the offline filter driver
  src/model/state_layout.cpp
  src/model/step_cost.cpp
  src/model/cost_calibration.cpp
  src/model/point_selection.cpp
  src/model/bundle.cpp
  src/model/bundle_json_writer.cpp
  src/model/bundle_json_reader.cpp
  src/model/bundle_file.cpp
  src/model/training_options.cpp
  src/model/demonstration_encoding.cpp
  src/model/noise_calibration.cpp
  src/model/training.cpp
  src/model/training_sets.cpp
  src/model/sequence_filter.cpp
  # recognise: Laplace GP classification, the task recognizer, the model file that holds it
  src/recognise/laplace_gpc.cpp
  src/recognise/features.cpp
  src/recognise/task_recognizer.cpp
  src/recognise/task_recognizer_training.cpp
  src/recognise/option_search.cpp
  src/recognise/novelty_monitor.cpp
  src/recognise/recognizer_json.cpp
  src/recognise/bundle_recognizer.cpp
  src/recognise/model_file.cpp
  # validate: URDF chains and the joint/TCP limits
  src/validate/urdf_chain.cpp
  src/validate/validator.cpp
  # runtime: the I/O-free real-time core (control loop, task switch, loop driver)
  src/runtime/control_loop.cpp
  src/runtime/preview_planner.cpp
  src/runtime/task_switch.cpp
  src/runtime/loop_driver.cpp
  # transport: LCM I/O (the daemon, its settings, pose replay)
  src/transport/daemon_config.cpp
  src/transport/daemon_settings.cpp
  src/transport/daemon.cpp
  src/transport/daemon_io.cpp
  src/transport/daemon_loop.cpp
  src/transport/pose_replay.cpp
  # c_api: the C facade of include/tandem/tandem.h
  src/c_api/tandem_c_api.cpp
  src/c_api/tandem_tracker_api.cpp
)
target_include_directories(tandem PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
# validate/ (KDL types in its public headers; urdfdom only inside) and transport/ (generated types).
target_include_directories(tandem SYSTEM PUBLIC ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(tandem PUBLIC ${orocos_kdl_LIBRARIES} tandem_lcmtypes PRIVATE urdfdom::urdfdom_model)
target_link_libraries(tandem PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads PRIVATE lbfgspp::lbfgspp)
# transport/daemon*.cpp, pose_replay.cpp: LCM I/O.
target_link_libraries(tandem PRIVATE lcm::lcm)
# Only the daemon's URDF lookup needs the source tree's path: the other files' compile lines
# stay free of it (the same in any checkout, so a compiler cache can share them).
set_source_files_properties(src/transport/daemon.cpp PROPERTIES
  COMPILE_DEFINITIONS TANDEM_SOURCE_URDF="${PROJECT_SOURCE_DIR}/urdf/yumi.urdf")
target_compile_options(tandem PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem PRIVATE TANDEM_VERSION="${PROJECT_VERSION}")
# The library is compiled without FMA contraction (the filter kernels and Eigen's products use
# FMA explicitly), and -Bsymbolic-functions binds its calls of out-of-line Eigen template
# functions (LLT, matrix-vector products) to its own copies, so that a program that instantiates
# the same functions with contraction (g++'s default) does not change the library's rounding.
# Both were introduced to keep the former fixed-size path bit-identical to the dynamic one. That
# path is gone; re-measured without the three flags (these two and tandem_eval's below): every
# test still passes, bit-equality batteries included, but every trained model changes at the
# rounding level (the optimisers amplify it), so the documented numbers would no longer be the
# ones a build reproduces. They stay, so that the library rounds the same whatever the compiler's
# contraction default and whichever program links it; their speed cost is not measured.
target_compile_options(tandem PRIVATE -ffp-contract=off)
target_link_options(tandem PRIVATE -Wl,-Bsymbolic-functions)
if(TANDEM_NATIVE)
  # Eigen's alignment and fixed-size layouts in tandem's C++ headers depend on the instruction
  # set: whoever compiles against them must use the same -march (the C API does not care).
  target_compile_options(tandem PUBLIC -march=native)
endif()
set_target_properties(tandem PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
# Eigen's core is parsed by most of the library's files, which took ~6 s each on the 2-vCPU
# machine before a line of tandem was compiled: one precompiled header per target parses it once
# (a header changes no code generated; the fuzz build, without it, still compiles each file
# from its own includes).
target_precompile_headers(tandem PRIVATE <Eigen/Core> <Eigen/Cholesky> <algorithm> <cmath> <memory> <string> <vector>)

# ---- research harnesses (not shipped) ----------------------------------------------------------
# The online evaluation protocol (eval/), the ProMP baseline (eval/promp) and the synthetic
# hand-over generator (eval/synthetic_handover): a static library that only the CLI
# (tandem evaluate, tandem synthetic), the tests and the benchmarks link, neither installed nor
# part of libtandem.so (the test "layers.no_eval_in_shared_library" checks its exports).
add_library(tandem_eval STATIC
  src/eval/promp.cpp
  src/eval/synthetic_handover.cpp
  src/eval/online_harness.cpp
  src/eval/promp_predictor.cpp
  src/eval/filter_predictor.cpp
  src/eval/filter_bank_predictor.cpp
  src/eval/command_smoother.cpp
  src/eval/paired_evaluation.cpp
  src/eval/maeda_evaluation.cpp
  src/eval/speed_evaluation.cpp
  src/eval/true_phase_predictor.cpp
  src/eval/evaluation.cpp
)
target_link_libraries(tandem_eval PUBLIC tandem)
target_compile_options(tandem_eval PRIVATE ${TANDEM_WARNINGS})
# The evaluation ran inside libtandem, without FMA contraction and bound to the library's own
# copies of the out-of-line Eigen functions. In a static library its objects are linked into the
# program, where the linker keeps the first copy of each such function it meets, the program's
# own objects' coming first. So the flag is PUBLIC: every program linking tandem_eval is compiled
# without contraction too, and the evaluation rounds exactly as it did in the shared library
# (the numbers of docs/evaluation.md, checked by test/eval and test/model/test_shared_data_eval.cpp).
target_compile_options(tandem_eval PUBLIC -ffp-contract=off)
target_precompile_headers(tandem_eval PRIVATE <Eigen/Core> <Eigen/Cholesky> <algorithm> <cmath> <memory> <string> <vector>)

# ---- command-line front end --------------------------------------------------------------------
add_executable(tandem_cli apps/tandem/main.cpp apps/tandem/cmd_gpmp.cpp
  apps/tandem/cmd_train.cpp apps/tandem/cmd_predict.cpp apps/tandem/cmd_inspect.cpp
  apps/tandem/cmd_synthetic.cpp)
set_target_properties(tandem_cli PROPERTIES OUTPUT_NAME tandem)
target_sources(tandem_cli PRIVATE apps/tandem/cmd_recognize.cpp apps/tandem/cmd_replay.cpp)
target_sources(tandem_cli PRIVATE apps/tandem/cmd_evaluate.cpp)
target_compile_definitions(tandem_cli PRIVATE TANDEM_PYTHON_CLIENT_DIR="${PROJECT_SOURCE_DIR}/python_client")
target_link_libraries(tandem_cli PRIVATE tandem tandem_eval CLI11::CLI11)
# CLI11 (header-only) is parsed by every command's file: once, as a precompiled header.
target_precompile_headers(tandem_cli PRIVATE <CLI/CLI.hpp> <Eigen/Core> <iostream> <memory> <string>)
target_compile_options(tandem_cli PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandem_cli PRIVATE TANDEM_VERSION="${PROJECT_VERSION}")

# The daemon's thin front end.
add_executable(tandemd apps/tandemd/main.cpp)
target_link_libraries(tandemd PRIVATE tandem CLI11::CLI11)
target_compile_options(tandemd PRIVATE ${TANDEM_WARNINGS})
target_compile_definitions(tandemd PRIVATE TANDEM_VERSION="${PROJECT_VERSION}")
if(TANDEM_SANITIZE)
  # The front ends only parse flags and call the library: in the sanitizer build they are
  # compiled unoptimised (still instrumented), CLI11's templates taking ~2.7x longer at -O1.
  target_compile_options(tandem_cli PRIVATE -O0)
  target_compile_options(tandemd PRIVATE -O0)
endif()

install(TARGETS tandem tandem_cli tandemd
  LIBRARY DESTINATION lib ARCHIVE DESTINATION lib RUNTIME DESTINATION bin)
install(DIRECTORY include/ DESTINATION include PATTERN eval EXCLUDE)
install(DIRECTORY data/ DESTINATION share/tandem/data)
install(FILES ${tandem_lcm_files} DESTINATION share/tandem/lcmtypes)
install(FILES ${tandem_lcm_headers} DESTINATION include/tandem)
install(FILES urdf/yumi.urdf DESTINATION share/tandem/urdf)

# ---- tests and benchmarks ----------------------------------------------------------------------
include(CTest)
if(BUILD_TESTING)
  add_subdirectory(test)
endif()
if(TANDEM_FUZZ)
  enable_testing()
  add_subdirectory(test/fuzz)
endif()
