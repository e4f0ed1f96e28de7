#!/usr/bin/env bash
# Trains tandem models on the recorded data sets of ../shared/data (not redistributable, so
# never copied here) with `tandem train`'s defaults, and prints what README quotes: training
# time, file size, load time and a measured step (tandem inspect). Manifests and models go to
# out/shared-data/. Needs a build (bash scripts/build.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
shared="${TANDEM_SHARED_DATA:-$root/../shared/data}"
[ -d "$shared" ] || { echo "train-shared-data: $shared is absent" >&2; exit 1; }
out="$root/out/shared-data"
mkdir -p "$out"
tandem="$root/build/tandem/tandem"
python3 - "$shared" "$out" <<'PY'
import json, sys
shared, out = sys.argv[1], sys.argv[2]
letters = f"{shared}/thejose5_letters/a_b_pairs"
json.dump({"tandem_manifest": 1, "sampling_period": 0.01,
           "human": {"columns": ["b_x", "b_y"], "unit": "1"},
           "robot": {"columns": ["a_x", "a_y"], "unit": "1"},
           "tasks": [{"label": "ab", "files": [f"{letters}/pair_{i:02d}.csv" for i in range(1, 41)]}]},
          open(f"{out}/letters.json", "w"), indent=1)
maeda = f"{shared}/maeda_handover_3task"
counts = {1: 14, 2: 19, 3: 12}
json.dump({"tandem_manifest": 1, "sampling_period": 0.01,
           "human": {"columns": ["human_x", "human_y", "human_z"]},
           "robot": {"columns": [f"q{j}" for j in range(1, 8)]},
           "tasks": [{"label": f"task{t}", "files": [f"{maeda}/task{t}_demo{i:02d}.csv" for i in range(1, n + 1)]}
                     for t, n in counts.items()]},
          open(f"{out}/maeda.json", "w"), indent=1)
PY
"$tandem" train "$out/letters.json" -o "$out/letters_model.json" --stride 2 --max-points 300 --budget-us 1000000 --no-progress
"$tandem" inspect "$out/letters_model.json" | grep -E "loaded|step cost"
"$tandem" train "$out/maeda.json" -o "$out/maeda_model.json" --stride 10 --max-points 100 --budget-us 1000000 \
  --no-progress --no-recognizer
"$tandem" inspect "$out/maeda_model.json" | grep -E "loaded|step cost"
