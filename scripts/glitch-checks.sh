#!/usr/bin/env bash
# The glitch table of docs/reliability.md (issue 17) through the user's own path, `tandem train`
# with its defaults then `tandem predict` (scripts/glitch-checks.py: clean runs against runs with
# glitches of +0.3, +1, +10, +1000 once a second and in 0.2 s bursts, a real +0.5 move, and the
# clean samples gated) on three sets of held-out people:
#  1. the synthetic hand-over: the main job's model (every shipped demonstration but
#     handover_mid_08) on 4 new people per task (tandem synth-handover --seed 7);
#  2. the letters (../shared/data): pairs 1-40 train, 41-50 held out;
#  3. Maeda's hand-overs (../shared/data): 2 of 3 demonstrations per task train (stride 10: a
#     0.1 s step), the third held out.
# Needs a build (bash scripts/build.sh); writes into out/glitch-checks/. About 5 minutes.
# Options: --reuse-models (keep the models of the previous run: an A/B on the same models)
#          --predict-args=FLAGS (extra `tandem predict` flags of every run, clean and glitched, e.g.
#          --predict-args=--gate-phase-slip=0).
set -euo pipefail
reuse=0
pargs=()
for arg in "$@"; do
  case "$arg" in
    --reuse-models) reuse=1 ;;
    --predict-args=*) pargs=("$arg") ;;
    *) echo "glitch-checks: unknown option $arg" >&2; exit 2 ;;
  esac
done
train() {  # train MANIFEST MODEL [FLAGS...]: tandem train unless --reuse-models finds MODEL
  local manifest="$1" model="$2"
  shift 2
  if [ "$reuse" = 1 ] && [ -f "$model" ]; then return 0; fi
  "$tandem" train "$manifest" -o "$model" --no-progress "$@" >/dev/null
}
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
shared="${TANDEM_SHARED_DATA:-$root/../shared/data}"
tandem="$root/build/tandem/tandem"
out="$root/out/glitch-checks"
check="python3 $root/scripts/glitch-checks.py --tandem $tandem ${pargs[*]:-}"
mkdir -p "$out"
joints=yumi_joint_1_r,yumi_joint_2_r,yumi_joint_7_r,yumi_joint_3_r,yumi_joint_4_r,yumi_joint_5_r,yumi_joint_6_r

# 1. Synthetic hand-over.
python3 scripts/write-manifest.py held-out data/synthetic_handover handover_mid_08.csv "$out/handover.json"
train "$out/handover.json" "$out/handover_model.json" --budget-us 1000
"$tandem" synth-handover -o "$out/handover_people" --demos 4 --seed 7 >/dev/null
for task in handover_mid handover_low; do
  $check --model "$out/handover_model.json" --task $task --columns hand_x,hand_y,hand_z --joints $joints \
    --time-column t_s --label "synthetic hand-over, $task (main job model, 4 new people)" \
    --json "$out/handover_$task.json" "$out"/handover_people/${task}_0*.csv
done

if [ ! -d "$shared" ]; then
  echo "glitch-checks: $shared is absent: the letters and Maeda's sets are skipped" >&2
  exit 0
fi

# 2. Letters.
letters="$shared/thejose5_letters/a_b_pairs"
python3 scripts/write-manifest.py letters "$letters" 1 40 "$out/letters.json"
train "$out/letters.json" "$out/letters_model.json"
$check --model "$out/letters_model.json" --columns b_x,b_y --joints a_x,a_y --period 0.01 --label "letters (pairs 41-50)" \
  --json "$out/letters.json.out" $(for i in $(seq 41 50); do echo "$letters/pair_$i.csv"; done)

# 3. Maeda.
maeda="$shared/maeda_handover_3task"
python3 scripts/write-manifest.py maeda "$maeda" "$out/maeda.json" "$out/maeda_test.txt"
train "$out/maeda.json" "$out/maeda_model.json" --stride 10
for task in $(cut -d' ' -f1 "$out/maeda_test.txt" | sort -u); do
  $check --model "$out/maeda_model.json" --task "$task" --columns human_x,human_y,human_z --joints q1,q2,q3,q4,q5,q6,q7 --period 0.01 \
    --label "Maeda $task (every third demonstration held out)" --json "$out/maeda_$task.json" \
    $(grep "^$task " "$out/maeda_test.txt" | cut -d' ' -f2)
done
