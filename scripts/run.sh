#!/usr/bin/env bash
# The main job, from a fresh Debian 12 machine: installs what is missing, builds with colcon
# (Release), trains the YuMi hand-over model from the shipped synthetic demonstrations (one
# held out), starts tandemd, replays the held-out human over LCM (loopback multicast, TTL 0) as
# a person who changes speed within the motion (stops for 0.8 s at 35 % of it, then goes on at
# 1.5x: tandem_client warp) while lcm-logger records every channel, stops, and analyses and plots
# the log with the stdlib Python client against the held-out robot, warped the same way:
# out/run.lcmlog, out/run_report.json, out/plots/*.svg.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/ensure-deps.sh
bash scripts/build.sh
set +u; . install/setup.sh; set -u  # colcon's POSIX-shell environment (tandem, tandem_client)
bash scripts/loopback-multicast.sh
mkdir -p out/plots
data=data/synthetic_handover
held_out=handover_mid_08.csv

# 1. Train on every demonstration but the held-out one.
/usr/bin/python3 scripts/write-manifest.py held-out "$data" "$held_out" out/train_manifest.json
# --budget-us 1000: a step sized for the daemon's 1 ms pose -> target answer (the default, 2500,
# sizes for accuracy; README "Benchmarks").
tandem train out/train_manifest.json -o out/yumi_handover.json --budget-us 1000 --no-progress
tandem inspect out/yumi_handover.json > out/inspect.txt
head -n 12 out/inspect.txt

# 2. The held-out human (and its robot, the ground truth) as a person who hesitates, then hurries.
python3 -m tandem_client warp "$data/$held_out" -o out/human_warped.csv --hesitate 0.35,0.8 --speed-after 0.35,1.5

# 3. Record, run the daemon, replay the warped human, stop.
url="udpm://239.255.76.67:7667?ttl=0"
lcm-logger --lcm-url="$url" --force --quiet out/run.lcmlog &
logger=$!
tandemd --model out/yumi_handover.json --task handover_mid --lcm-url "$url" --run-for-s 60 &
daemon=$!
trap 'kill $daemon $logger 2>/dev/null || true' EXIT
sleep 1
tandem replay out/human_warped.csv --time-column t_s --columns hand_x,hand_y,hand_z --lcm-url "$url"
sleep 1.5   # the person is gone: predict-only, then the target is held
kill -INT $daemon; wait $daemon
sleep 0.3; kill -INT $logger; wait $logger || true
trap - EXIT

# 4. Analyse and plot the log, the targets against the warped held-out robot.
python3 -m tandem_client analyze out/run.lcmlog --truth out/human_warped.csv
python3 -m tandem_client analyze out/run.lcmlog --truth out/human_warped.csv --json > out/run_report.json
python3 -m tandem_client plot out/run.lcmlog -o out/plots --truth out/human_warped.csv
echo "tandem: wrote out/run.lcmlog, out/run_report.json and out/plots/*.svg"
