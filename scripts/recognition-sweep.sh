#!/usr/bin/env bash
# Task recognition on the synthetic hand-over for several recognizer settings (a script, not a
# test; docs/recognition.md "Synthetic hand-over" quotes its output). The recognizer is trained
# with `tandem recognizer-train` on 30 freshly generated hand-overs per task (seed 7) and run with
# `tandem recognize` on the 16 shipped demonstrations (seed 1, unseen) and on undemonstrated
# motions made from handover_mid_08 / low_08 / mid_03 (stepping back, sideways, down; standing
# still with 2 mm noise; made by scripts/recognition-checks.py --write-motions). Per setting it
# prints how many shipped streams end with the right task, how many get exactly one decision and
# it is right ("clean"), and the decision on each undemonstrated motion. TANDEM=path/to/tandem (default: the colcon install's).
# Usage: bash scripts/recognition-sweep.sh ["--window 0.6 --relative" ...]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
T="${TANDEM:-$root/install/tandem/bin/tandem}"
D="$root/data/synthetic_handover"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$T" synth-handover -o "$work/gen" --demos 30 --seed 7 >/dev/null
python3 "$root/scripts/recognition-checks.py" --write-motions "$work"  # back_*, side_*, down_*, still_noise, ...
cols="--columns hand_x,hand_y,hand_z --time-column t_s"
sweep() {
  local opts="$1" ok=0 clean=0 t i d first changes unseen=""
  local mid low
  mid=$(ls "$work"/gen/handover_mid_*.csv | tr '\n' ',')
  low=$(ls "$work"/gen/handover_low_*.csv | tr '\n' ',')
  # shellcheck disable=SC2086
  "$T" recognizer-train --task "handover_mid=$mid" "handover_low=$low" $cols $opts -o "$work/rec.json" >/dev/null
  for t in mid low; do
    for i in 1 2 3 4 5 6 7 8; do
      # shellcheck disable=SC2086
      d=$("$T" recognize "$D/handover_${t}_0$i.csv" --recognizer "$work/rec.json" $cols -o "$work/s.csv" | head -1 | awk '{print $2}')
      first=$(awk -F, 'NR>1 && $NF!="unknown"{print $NF; exit}' "$work/s.csv")
      changes=$(awk -F, 'NR>1{ if ($NF!=p) c++; p=$NF } END{print c}' "$work/s.csv")
      [ "$d" = "handover_$t" ] && ok=$((ok + 1))
      [ "$first" = "handover_$t" ] && [ "$changes" = 2 ] && clean=$((clean + 1))
    done
  done
  for f in "$work"/back_*.csv "$work"/side_*.csv "$work"/down_*.csv "$work"/still_noise.csv; do
    # shellcheck disable=SC2086
    d=$("$T" recognize "$f" --recognizer "$work/rec.json" $cols | head -1 | awk '{print $2}')
    unseen="$unseen $(basename "$f" .csv | cut -d_ -f1):${d#handover_}"
  done
  echo "[$opts] shipped right at the end $ok/16, one clean decision $clean/16; undemonstrated:$unseen"
}
if [ $# -eq 0 ]; then
  set -- "--window 0.3" "--window 0.3 --relative" "--window 0.6 --relative" \
    "--window 0.6 --relative --min-progress 0.8" \
    "--window 0.6 --relative --min-progress 0.8 --min-step 0.01" \
    "--window 0.6 --relative --min-progress 0.8 --min-step 0.01 --threshold 0.7 --release 0.65"
fi
for o in "$@"; do sweep "$o"; done
