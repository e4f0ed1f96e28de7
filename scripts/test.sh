#!/usr/bin/env bash
# The whole test suite, from a fresh Debian 12 machine: installs what is missing, builds with
# colcon (Release, warnings as errors), runs every C++ and Python test, then builds the C++
# tests again with clang-14's AddressSanitizer + UndefinedBehaviorSanitizer (-O1, -march=native
# as in Release) and runs them all but five recorded-data evaluations (below), two at a time, the
# heavy ones on a smaller workload (test_util.hpp, kSmallWorkload: fewer Monte Carlo samples,
# folds and letters; their full-size checks ran in the Release stage); last, builds the libFuzzer
# targets with clang-14, checks the committed seeds and runs each target 10^4 times
# (scripts/fuzz.sh, about a minute). Exit 0 only when every test passed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/ensure-deps.sh
bash scripts/ensure-deps.sh scripts/debian-packages-test.txt
bash scripts/loopback-multicast.sh || true
export MAKEFLAGS="-j2" CMAKE_BUILD_PARALLEL_LEVEL=2
echo "== tandem: on $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-)," \
     "$(grep -qw avx512f /proc/cpuinfo && echo AVX-512 || { grep -qw avx2 /proc/cpuinfo && echo AVX2 || echo 'no AVX2'; })"

# When a stage's tests fail: the failed tests' assertion messages once more, at the end of the
# output (where a CI log's tail shows them), then exit 1.
failed_tests() {
  local log="$1/tandem/Testing/Temporary/LastTest.log"
  echo "== tandem: tests failed; their assertion messages ($log):"
  if [ -f "$log" ]; then
    grep -a -E -A4 ': Failure$|ERROR: (Address|Undefined)|runtime error:' "$log" | head -n 60 || true
    grep -a -E '^\[  FAILED  \] [A-Za-z]' "$log" | sort -u || true
  else
    echo "(no $log)"
  fi
  echo "== tandem: tests failed (above: the first assertion messages, then the failed tests)"
  exit 1
}

echo "== tandem: Release build and tests"
# BUILD_TESTING=ON explicitly: the main job (scripts/run.sh) configures the same build tree
# without the tests.
bash scripts/build.sh -DTANDEM_WERROR=ON -DBUILD_TESTING=ON -DTANDEM_BUILD_BENCHMARKS=OFF  # benchmarks: scripts/bench-*.sh
colcon test --paths . python_client --return-code-on-test-failure --event-handlers console_direct+ \
  --ctest-args " -j2" || failed_tests build

echo "== tandem: Release build and tests done after ${SECONDS} s"
echo "== tandem: ASan + UBSan build and C++ tests"
# Every C++ test; TANDEM_SANITIZE turns on TANDEM_SMALL_TESTS (the heavy tests' small workload).
# clang-14 rather than g++: it compiles this build ~10 % faster and its ASan runs the tests
# ~1.5-2x faster, which is what leaves room for the recorded-data evaluations in the budget.
# -march=native as in the Release build: the sanitizers then check the AVX-512/AVX2 kernels that
# ship (generic x86-64 code would run the scalar exp fallback instead, and slower).
colcon build --paths . --build-base build-asan --install-base install-asan \
  --event-handlers console_cohesion- console_stderr- \
  --cmake-args -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g0 -DNDEBUG" -DCMAKE_C_FLAGS="-O1 -g0 -DNDEBUG" -DTANDEM_SANITIZE=ON -DTANDEM_WERROR=ON -DTANDEM_NATIVE=ON \
               -DTANDEM_BUILD_BENCHMARKS=OFF -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null \
  || { tail -n 60 log/latest_build/tandem/stdout_stderr.log >&2; exit 1; }
# Five recorded-data evaluations are left out here (they were three fifths of this stage's test
# time: training on the letters, Maeda's leave-one-out, the recognizer's leave-one-out); they ran
# full-size in the Release stage, and their code (training, the filter, the recognizer, the
# evaluation protocol) runs under the sanitizers in the other tests, the quick `tandem evaluate`
# among them. TANDEM_ASAN_ALL=1 runs them here too.
asan_skip=()
if [ "${TANDEM_ASAN_ALL:-0}" != 1 ]; then
  asan_skip=(" -E" "^(SharedDataEval\.|GpmpRealData\.|RecogniseMaeda\.LeaveOneOut|RecogniseLetters\.Unseen)")
fi
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
  colcon test --paths . --build-base build-asan --install-base install-asan \
  --return-code-on-test-failure --event-handlers console_direct+ \
  --ctest-args " -j2" "${asan_skip[@]}" || failed_tests build-asan
echo "== tandem: ASan + UBSan tests done after ${SECONDS} s"
echo "== tandem: libFuzzer build (clang) and short fuzz runs, 10^4 executions per target"
bash scripts/fuzz.sh 10000
echo "== tandem: all tests passed in ${SECONDS} s"
