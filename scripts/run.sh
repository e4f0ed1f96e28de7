#!/usr/bin/env bash
# The main job, from a fresh Debian 12 machine: installs what is missing, builds with colcon
# (Release), fits GP movement primitives to the shipped UCI letters and writes, per letter, the
# mean and the 95 % band of a new demonstration to out/gpmp_<letter>.csv and a plot to
# out/gpmp_<letter>.svg (drawn by the stdlib Python client).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/ensure-deps.sh
bash scripts/build.sh
set +u; . install/setup.sh; set -u  # colcon's POSIX-shell environment (tandem, tandem_client)
mkdir -p out
data=data/uci_chartraj/dtwclust_5_per_letter
for letter in a b c d e; do
  demos=("$data/${letter}"_0[1-5].csv)
  tandem gpmp "${demos[@]}" --columns x,y --velocity-columns vx,vy --velocity-scale 200 \
    --time-column t_s --points 200 -o "out/gpmp_${letter}.csv"
  python3 -m tandem_client plot-gpmp "out/gpmp_${letter}.csv" --demos "${demos[@]}" \
    --title "GP movement primitive of '${letter}' (5 UCI demonstrations)" -o "out/gpmp_${letter}.svg"
done
echo "tandem: wrote out/gpmp_{a,b,c,d,e}.csv and .svg"
