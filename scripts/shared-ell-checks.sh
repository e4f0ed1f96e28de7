#!/usr/bin/env bash
# Issue 19's work-reducing options at equal step budgets: each data set trained with the exact
# per-output model, with --shared-length-scales and with --sparse (FITC), at --budget-us 1000 and
# 2500, --max-points 1000 for all (so that the budget, not the cap, sets N), step cost measured
# (the default); BUDGETS="2500" and VARIANTS="exact sparse" choose a part, VARIANTS=both runs
# the two options together (not in the default list). Then
# held-out RMSE through `tandem predict` (scripts/predict-rmse.py) and the step `tandem inspect`
# measures. Data: the letters (pairs 1-40 / 41-50), Maeda's three tasks (every third
# demonstration held out, --stride 10), the shipped hand-over (handover_mid_08 held out).
# Needs a build and ../shared/data; writes into out/shared-ell-checks/. About 15 minutes (all).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
shared="${TANDEM_SHARED_DATA:-$root/../shared/data}"
tandem="$root/build/tandem/tandem"
out="$root/out/shared-ell-checks"
rmse="python3 $root/scripts/predict-rmse.py --tandem $tandem"
mkdir -p "$out/maeda_t"
export PYTHONPATH="$root/python_client${PYTHONPATH:+:$PYTHONPATH}"
[ -d "$shared" ] || { echo "shared-ell-checks: $shared is absent" >&2; exit 1; }

python3 scripts/write-manifest.py letters "$shared/thejose5_letters/a_b_pairs" 1 40 "$out/letters.json"
letters_tests=$(for i in $(seq 41 50); do echo "$shared/thejose5_letters/a_b_pairs/pair_$i.csv"; done)
python3 scripts/write-manifest.py maeda "$shared/maeda_handover_3task" "$out/maeda.json" "$out/maeda_test.txt"
# Maeda's CSVs have a sample index k at 0.01 s: a time column for the stride-10 model.
python3 - "$out/maeda_test.txt" "$out/maeda_t" <<'PY'
import csv, os, sys
for line in open(sys.argv[1]):
    task, path = line.split()
    rows = list(csv.reader(open(path)))
    with open(os.path.join(sys.argv[2], f"{task}__{os.path.basename(path)}"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s"] + rows[0])
        for r in rows[1:]:
            w.writerow([f"{int(r[0]) * 0.01:.2f}"] + r)
PY
python3 scripts/write-manifest.py held-out data/synthetic_handover handover_mid_08.csv "$out/handover.json"
joints=yumi_joint_1_r,yumi_joint_2_r,yumi_joint_7_r,yumi_joint_3_r,yumi_joint_4_r,yumi_joint_5_r,yumi_joint_6_r

step() {  # model.json -> "measured µs" per task, space separated
  "$tandem" inspect "$1" --repeats 20 | sed -n 's/.*step cost: estimated [0-9.e+]* us, measured here \([0-9.e+]*\) us.*/\1/p' | tr '\n' ' '
}
sizes() {  # model.json -> "N_f/N_h" per task
  "$tandem" inspect "$1" | sed -n 's/.*N_f = \([0-9]*\) .*N_h = \([0-9]*\) .*/\1\/\2/p' | tr '\n' ' '
}
printf '| data | budget µs | model | N_f/N_h | step µs measured | RMSE | coverage |\n|---|---|---|---|---|---|---|\n'
for budget in ${BUDGETS:-1000 2500}; do
  for variant in ${VARIANTS:-exact shared sparse}; do
    flags="--budget-us $budget --max-points 1000 --no-progress --no-recognizer"
    [ "$variant" = shared ] && flags="$flags --shared-length-scales"
    [ "$variant" = sparse ] && flags="$flags --sparse"
    [ "$variant" = both ] && flags="$flags --shared-length-scales --sparse"
    m="$out/letters_${variant}_$budget.json"
    "$tandem" train "$out/letters.json" -o "$m" $flags >/dev/null
    r=$($rmse --model "$m" --columns b_x,b_y --truth a_x,a_y $letters_tests)
    printf '| letters | %s | %s | %s | %s | %s |\n' "$budget" "$variant" "$(sizes "$m")" "$(step "$m")" \
      "$(echo "$r" | awk '{print $2" | "$4}')"
    m="$out/maeda_${variant}_$budget.json"
    "$tandem" train "$out/maeda.json" -o "$m" --stride 10 $flags >/dev/null
    rs=""
    for t in task1 task2 task3; do
      rs="$rs $($rmse --model "$m" --columns human_x,human_y,human_z --truth q1,q2,q3,q4,q5,q6,q7 --time-column t_s \
        --task $t "$out"/maeda_t/${t}__*.csv | awk '{print $2}')"
    done
    printf '| Maeda (task1 task2 task3) | %s | %s | %s | %s | %s | |\n' "$budget" "$variant" "$(sizes "$m")" "$(step "$m")" "$rs"
    m="$out/handover_${variant}_$budget.json"
    "$tandem" train "$out/handover.json" -o "$m" $flags >/dev/null
    r=$($rmse --model "$m" --columns hand_x,hand_y,hand_z --truth $joints --time-column t_s --task handover_mid \
      data/synthetic_handover/handover_mid_08.csv)
    printf '| hand-over (mid_08 held out) | %s | %s | %s | %s | %s |\n' "$budget" "$variant" "$(sizes "$m")" "$(step "$m")" \
      "$(echo "$r" | awk '{print $2" | "$4}')"
  done
done
