#!/usr/bin/env bash
# Builds tandem (C++) and tandem_client (Python) with colcon, Release, in build/ and install/.
# Extra CMake arguments may be given (e.g. -DTANDEM_WERROR=ON; they override the defaults here,
# so the test command can leave the benchmarks out). Sourced settings: 2 jobs.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
export MAKEFLAGS="-j2" CMAKE_BUILD_PARALLEL_LEVEL=2
colcon build --paths . python_client --event-handlers console_cohesion- console_stderr- \
  --cmake-args -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3 -DTANDEM_BUILD_BENCHMARKS=ON "$@" >/dev/null \
  || { echo "tandem: build failed; see log/latest_build" >&2; \
       tail -n 60 log/latest_build/tandem/stdout_stderr.log 2>/dev/null >&2; exit 1; }
