#!/usr/bin/env bash
# Builds tandem (C++) and tandem_client (Python) with colcon, Release, in build/ and install/.
# Extra CMake arguments may be given (e.g. -DTANDEM_WERROR=ON; they override the defaults here,
# so the test command can leave the benchmarks out and the main job the tests). Sourced
# settings: 2 jobs. Prints one progress line per package step and per 10 % of the C++ build.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
export MAKEFLAGS="-j2" CMAKE_BUILD_PARALLEL_LEVEL=2
# Progress instead of silence (issue 20): colcon's package start/finish lines and, from CMake's
# "[ NN%]" lines, one line per 10 % of the C++ build with the target being built; the whole
# output stays in log/latest_build/<package>/stdout_stderr.log.
progress() {
  awk '
    /^Starting >>> /  { print "build: " $3 " started"; fflush(); last = -10; next }
    /^Finished <<< /  { print "build: " $3 " finished " $4 " " $5; fflush(); next }
    /^(Failed|Aborted) <<< / { print "build: " $3 " failed"; fflush(); next }
    match($0, /^\[ *[0-9]+%\] /) {
      p = substr($0, 2, RLENGTH - 3) + 0
      if (p < last) last = -10
      if (p >= last + 10) {
        what = substr($0, RLENGTH + 1)
        if (sub(/^Building CXX object /, "", what)) { n = split(what, part, "/"); what = part[n]; sub(/\.o$/, "", what) }
        print "build: tandem " p " % (" what ")"; fflush(); last = p
      }
    }'
}
echo "build: tandem (C++, Release, 2 jobs) and tandem_client (Python) with colcon into build/ and install/"
colcon build --paths . python_client --event-handlers console_cohesion- console_stderr- console_direct+ \
  --cmake-args -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3 -DBUILD_TESTING=ON -DTANDEM_BUILD_BENCHMARKS=ON \
  "$@" 2>&1 \
  | progress \
  || { echo "tandem: build failed; see log/latest_build" >&2; \
       tail -n 60 log/latest_build/tandem/stdout_stderr.log 2>/dev/null >&2; exit 1; }
