#!/usr/bin/env bash
# Builds the libFuzzer targets of test/fuzz with clang-14 (ASan + UBSan + libFuzzer, -O1) in
# build-fuzz/ and runs each for RUNS executions (default 10⁴) from its seed corpus, through
# ctest (two at a time). New inputs the fuzzer keeps go to build-fuzz/test/fuzz/corpus/<target>
# (emptied first: every campaign starts from the seeds, with a fixed -seed); a crashing input is
# saved as build-fuzz/test/fuzz/crash-<target>-*. Exit 0 only when no target crashed, hung,
# leaked or tripped a sanitizer or a property check. Usage: scripts/fuzz.sh [RUNS]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
runs="${1:-10000}"
bdir="$root/build-fuzz"
CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$bdir" -DCMAKE_BUILD_TYPE=None \
  -DCMAKE_CXX_FLAGS="-O1 -g1 -DNDEBUG" -DCMAKE_C_FLAGS="-O1 -g1 -DNDEBUG" -DTANDEM_FUZZ=ON \
  -DTANDEM_FUZZ_RUNS="$runs" -DBUILD_TESTING=OFF -DTANDEM_BUILD_BENCHMARKS=OFF -DTANDEM_NATIVE=OFF >/dev/null
cmake --build "$bdir" -j2 --target tandem_fuzz_all >/dev/null \
  || { cmake --build "$bdir" -j1 --target tandem_fuzz_all 2>&1 | tail -n 40 >&2; exit 1; }
for t in lcm_decode model_file demonstration_csv daemon_config filter_step; do
  rm -rf "$bdir/test/fuzz/corpus/$t"
  mkdir -p "$bdir/test/fuzz/corpus/$t"
done
log="$bdir/fuzz-ctest.log"
rc=0
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
  ctest --test-dir "$bdir" -j2 --output-on-failure -V >"$log" 2>&1 || rc=$?
grep -E "Done [0-9]+ runs|Test +#|tests passed|property violated|ERROR:|SUMMARY:" "$log" || true
[ "$rc" -eq 0 ] || { echo "tandem: fuzzing failed (full log: $log)" >&2; exit "$rc"; }
