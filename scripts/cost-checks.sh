#!/usr/bin/env bash
# Issue 19's step cost check: each documented model trained with `tandem train`'s defaults (the
# step cost measured on this machine, docs/model.md "Step cost"), then `tandem inspect` times its
# step; prints, per task, N_f, N_h, the training's estimate, the measured step and their ratio.
# Models: the letters (../shared/data, pairs 1-40), Maeda's three hand-over tasks (every third
# demonstration held out, --stride 10 as the evaluation trains them), the shipped synthetic
# hand-over (all 16, as the main job trains it, --budget-us 1000, and with the default budget).
# `--fixed` trains with the fixed constants instead (--step-cost fixed), for the comparison.
# Needs a build (bash scripts/build.sh); writes into out/cost-checks/. About 2 minutes.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
shared="${TANDEM_SHARED_DATA:-$root/../shared/data}"
tandem="$root/build/tandem/tandem"
out="$root/out/cost-checks"
mkdir -p "$out"
extra=()
[ "${1:-}" = "--fixed" ] && extra=(--step-cost fixed)
echo "== machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) CPUs; load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== cost model: ${extra[*]:-measured at training (the default)}"
printf '%-34s %5s %5s %12s %12s %7s\n' "model / task" N_f N_h "estimate us" "measured us" ratio

check() {  # label model.json
  "$tandem" inspect "$2" --repeats 30 | python3 -c '
import re, sys
label = sys.argv[1]
task = None
for line in sys.stdin:
    m = re.match(r"\s*task .(\S+).: ", line)
    if m: task = m.group(1)
    m = re.match(r"\s*N_f = (\d+) .*N_h = (\d+)", line)
    if m: nf, nh = m.groups()
    m = re.match(r"\s*step cost: estimated ([0-9.e+]+) us, measured here ([0-9.e+]+) us", line)
    if m:
        e, t = map(float, m.groups())
        print("%-34s %5s %5s %12.0f %12.0f %7.2f" % (label + " / " + task, nf, nh, e, t, t / e))
' "$1"
}

if [ -d "$shared" ]; then
  python3 scripts/write-manifest.py letters "$shared/thejose5_letters/a_b_pairs" 1 40 "$out/letters.json"
  "$tandem" train "$out/letters.json" -o "$out/letters_model.json" --no-progress "${extra[@]}" >/dev/null
  check "letters (defaults)" "$out/letters_model.json"
  python3 scripts/write-manifest.py maeda "$shared/maeda_handover_3task" "$out/maeda.json" "$out/maeda_test.txt"
  "$tandem" train "$out/maeda.json" -o "$out/maeda_model.json" --stride 10 --no-progress "${extra[@]}" >/dev/null
  check "Maeda (--stride 10)" "$out/maeda_model.json"
else
  echo "($shared is absent: the letters and Maeda are skipped)"
fi
"$tandem" train data/synthetic_handover/manifest.json -o "$out/handover_model.json" --budget-us 1000 --no-progress \
  "${extra[@]}" >/dev/null
check "hand-over (--budget-us 1000)" "$out/handover_model.json"
"$tandem" train data/synthetic_handover/manifest.json -o "$out/handover_default.json" --no-progress "${extra[@]}" >/dev/null
check "hand-over (defaults)" "$out/handover_default.json"
