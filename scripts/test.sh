#!/usr/bin/env bash
# The whole test suite, from a fresh Debian 12 machine: installs what is missing, builds with
# colcon (Release, warnings as errors), runs every C++ and Python test, then builds the C++
# tests again with AddressSanitizer + UndefinedBehaviorSanitizer (-O1, generic x86-64 code, no
# -march=native: GCC 12 warns falsely inside its AVX-512 headers under ASan) and runs them all but
# the recorded-data evaluations, two at a time; last, builds the libFuzzer targets with clang-14
# and runs each 10^4 times (scripts/fuzz.sh, about 3 minutes). Exit 0 only when every test passed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/ensure-deps.sh
bash scripts/loopback-multicast.sh || true
export MAKEFLAGS="-j2" CMAKE_BUILD_PARALLEL_LEVEL=2

echo "== tandem: Release build and tests"
bash scripts/build.sh -DTANDEM_WERROR=ON -DTANDEM_BUILD_BENCHMARKS=OFF  # benchmarks: scripts/bench-*.sh
colcon test --paths . python_client --return-code-on-test-failure --event-handlers console_direct+

echo "== tandem: Release build and tests done after ${SECONDS} s"
echo "== tandem: ASan + UBSan build and C++ tests"
# The evaluations on recorded data (seconds in Release, minutes under ASan) ran above; the
# sanitizer run covers every other C++ test, whose code paths they share.
# The Monte Carlo references (10⁶ samples each) check numbers, not memory: their code paths run
# under the sanitizers in the GpAdf.* and FilterProperties.* tests.
asan_skip="SharedDataEval|RecogniseMaeda|RecogniseLetters|GpmpRealData|OnlineHarness.IpprompOnTheLetterPairs|EvaluateCli|VsMonteCarlo|MatchesMonteCarlo"
colcon build --paths . --build-base build-asan --install-base install-asan \
  --event-handlers console_cohesion- console_stderr- \
  --cmake-args -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g0 -DNDEBUG" -DCMAKE_C_FLAGS="-O1 -g0 -DNDEBUG" -DTANDEM_SANITIZE=ON -DTANDEM_WERROR=ON -DTANDEM_NATIVE=OFF \
               -DTANDEM_BUILD_BENCHMARKS=OFF -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null \
  || { tail -n 60 log/latest_build/tandem/stdout_stderr.log >&2; exit 1; }
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
  colcon test --paths . --build-base build-asan --install-base install-asan \
  --return-code-on-test-failure --event-handlers console_direct+ \
  --ctest-args " -j2" " -E" "$asan_skip"
echo "== tandem: ASan + UBSan tests done after ${SECONDS} s"
echo "== tandem: libFuzzer build (clang) and short fuzz runs, 10^4 executions per target"
bash scripts/fuzz.sh 10000
echo "== tandem: all tests passed in ${SECONDS} s"
