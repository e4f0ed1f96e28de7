#!/usr/bin/env bash
# ThreadSanitizer for tandemd's threads (issue 9): builds the library, tandemd and the C++ test
# binary with -fsanitize=thread (g++, -O1, generic x86-64) in build-tsan/, then runs the tests
# that exercise threads: the daemon end to end over LCM (tandemd itself runs instrumented:
# its LCM receive thread, control loop and optional filter worker), the loop driver and control
# loop, the SPSC ring and the latest-value box, the task switch, and the two-thread filter
# (worker thread). Exit 0 only when every test passed with no TSan report (halt_on_error=1).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/loopback-multicast.sh || true
bdir="$root/build-tsan"
flags="-O1 -g1 -DNDEBUG -fsanitize=thread"
cmake -S "$root" -B "$bdir" -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread \
  -DTANDEM_NATIVE=OFF -DTANDEM_WERROR=ON -DTANDEM_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$bdir" -j2 --target tandem_tests >/dev/null \
  || { cmake --build "$bdir" -j1 --target tandem_tests 2>&1 | tail -n 40 >&2; exit 1; }
filter="DaemonEndToEnd.*:DaemonConfigAuto.*:LoopDriver.*:ControlLoop.*:SpscRing.*:LatestBox.*:TaskSwitch.*"
filter+=":*Thread*:*thread*"
# Left out: the --task auto end-to-end test asserts how far the arm moves within a fixed time,
# which TSan's 5-15x slowdown of tandemd breaks (the recogniser decides late); it is timing,
# not a race (its threads are the same as the other DaemonEndToEnd tests').
filter+="-DaemonEndToEnd.TaskAutoRecognisesTheTaskThenTracksIt"
# setarch -R: TSan of GCC 12 cannot map its shadow with the kernel's high-entropy ASLR.
runner=()
command -v setarch >/dev/null && runner=(setarch "$(uname -m)" -R)
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
  "${runner[@]}" "$bdir/test/tandem_tests" --gtest_filter="$filter" --gtest_brief=1
echo "tandem: TSan run clean"
