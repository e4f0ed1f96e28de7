#!/usr/bin/env bash
# Filter-stage benchmarks (docs/filter-performance.md): builds tandem in Release into
# build-bench/ (plain CMake, 2 jobs) and runs, in one go,
#   1. tandem_filter_latency: the GP-ADF step at (7,3,100) over CALLS calls (default 10⁵) per
#      variant (1 / 2 threads): p50, p99, max, and the step's floor
#      measured on this machine in the same run;
#   2. test/bench/numpy_step.py: the same step in vectorised NumPy on the same inputs (written by
#      the harness), checked against tandem's outputs, timed, with the ratio; and NumPy's bare
#      exp of as many doubles as the step has exponent entries, with tandem's p50 over it;
#   3. tandem_bench_filter (Google Benchmark): predict, update and step at six (D, F, N), and the
#      two-arm model exact and shared; then compared with the committed baseline.
# Results go to out/bench/ (latency.json, numpy.json, bench_filter.json). The runs use
# SCHED_FIFO (chrt -f 50) when permitted, as a real-time controller would; TANDEM_BENCH_RT=0
# turns that off. NumPy is a benchmark-only dependency (python3 with numpy on PATH, else Debian's
# python3-numpy, installed when missing; without either the comparison is skipped with a message).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bdir="${TANDEM_BENCH_BUILD:-$root/build-bench}"
out="$root/out/bench"
calls="${CALLS:-100000}"
mkdir -p "$out"

cmake -S "$root" -B "$bdir" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=ON >/dev/null
cmake --build "$bdir" -j2 --target tandem_filter_latency tandem_bench_filter >/dev/null

rt=()
if [ "${TANDEM_BENCH_RT:-1}" = 1 ] && command -v chrt >/dev/null && chrt -f 50 true 2>/dev/null; then
  rt=(chrt -f 50)
fi
echo "== machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) CPUs; load $(cut -d' ' -f1-3 /proc/loadavg);" \
     "scheduling: ${rt[*]:-default}"

echo "== latency harness"
"${rt[@]}" "$bdir/test/bench/tandem_filter_latency" --calls "$calls" --json "$out/latency.json" --dump "$out/case.json"

echo "== NumPy on the same inputs"
# NumPy: the python3 on PATH if it has it, else Debian's python3-numpy (installed when missing,
# from scripts/debian-packages-bench.txt) for /usr/bin/python3.
py=python3
if ! python3 -c "import numpy" 2>/dev/null; then
  bash scripts/ensure-deps.sh scripts/debian-packages-bench.txt || true
  py=/usr/bin/python3
fi
if "$py" -c "import numpy" 2>/dev/null; then
  # OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE slow a current NumPy down on this machine: unset for
  # this command only (see the environment notes in docs/filter-performance.md).
  env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "${rt[@]}" "$py" test/bench/numpy_step.py "$out/case.json" \
    --repeats "${NUMPY_REPEATS:-2000}" --json "$out/numpy.json"
else
  echo "no python3 with numpy: NumPy comparison skipped"
fi

echo "== Google Benchmark (predict = MM of f, update = MM of h, step = both + Kalman)"
"${rt[@]}" "$bdir/test/bench/tandem_bench_filter" --benchmark_min_time="${MIN_TIME:-0.3}" \
  --benchmark_out="$out/bench_filter.json" --benchmark_out_format=json

echo "== against the committed baseline (test/bench/baselines/bench_filter.json, scripts/bench-table.py)"
# A ratio above 1.15 is reported as SLOWER; it is a comparison across runs (and perhaps machines:
# the baseline's context names its machine), so it informs rather than fails the script. A new
# baseline: copy $out/bench_filter.json there and run `python3 scripts/bench-table.py update
# README.md test/bench/baselines/bench_filter.json` (the test command checks the README table).
python3 scripts/bench-table.py compare test/bench/baselines/bench_filter.json "$out/bench_filter.json" ||
  echo "(some benchmarks are more than 15 % slower than the baseline: see above)"
