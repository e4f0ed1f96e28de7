#!/usr/bin/env bash
# The README's issue-16 checks through the user's own path (tandem train, then tandem predict),
# each printed as "RMSE r coverage c over n cells" (scripts/predict-rmse.py):
#  1. the letters (../shared/data, pairs 1-40 train, 41-50 test, human seen at every sample)
#     with `tandem train`'s defaults, and with the former default budget --budget-us 1000;
#  2. the main job's person (scripts/run.sh: the held-out hand-over, a 0.8 s stop at 35 %, then
#     1.5x) against its warped truth, with the main job's model and five variants of it.
# Needs a build (bash scripts/build.sh); writes into out/speed-checks/. About 3 minutes.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
shared="${TANDEM_SHARED_DATA:-$root/../shared/data}"
tandem="$root/build/tandem/tandem"
out="$root/out/speed-checks"
rmse="python3 $root/scripts/predict-rmse.py --tandem $tandem"
mkdir -p "$out"
export PYTHONPATH="$root/python_client${PYTHONPATH:+:$PYTHONPATH}"

letters="$shared/thejose5_letters/a_b_pairs"
python3 scripts/write-manifest.py letters "$letters" 1 40 "$out/letters.json"
tests=$(for i in $(seq 41 50); do echo "$letters/pair_$i.csv"; done)
for flags in "" "--budget-us 1000"; do
  "$tandem" train "$out/letters.json" -o "$out/letters_model.json" --no-progress $flags | grep "N_f"
  echo "letters, tandem train ${flags:-(defaults)}: $($rmse --model "$out/letters_model.json" --columns b_x,b_y --truth a_x,a_y $tests)"
done

data=data/synthetic_handover
held_out=handover_mid_08.csv
python3 scripts/write-manifest.py held-out "$data" "$held_out" "$out/train_manifest.json"
python3 -m tandem_client warp "$data/$held_out" -o "$out/human_warped.csv" --hesitate 0.35,0.8 --speed-after 0.35,1.5
joints=yumi_joint_1_r,yumi_joint_2_r,yumi_joint_7_r,yumi_joint_3_r,yumi_joint_4_r,yumi_joint_5_r,yumi_joint_6_r
for flags in "--rate-noise 0" "" "--rate-noise 0.5" "--rate-range 0.5 2" "--rate-range 0.5 2 --rate-noise 0.5" "--rate-modes 1.5"; do
  "$tandem" train "$out/train_manifest.json" -o "$out/handover_model.json" --budget-us 1000 --no-progress $flags >/dev/null
  echo "main job person, tandem train --budget-us 1000 ${flags:-(defaults)}: $($rmse \
    --model "$out/handover_model.json" --columns hand_x,hand_y,hand_z --truth $joints --time-column t_s \
    --task handover_mid "$out/human_warped.csv")"
done
