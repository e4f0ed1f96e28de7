#!/usr/bin/env bash
# The main job, from a fresh Debian 12 machine: installs what is missing, builds with colcon
# (Release), trains the YuMi hand-over model (both tasks and the task recognizer) from all 16
# shipped synthetic demonstrations, starts tandemd with --task auto (it recognises which
# hand-over the person makes, then tracks it), replays a person none of them is (the first
# hand-over of another seed of the same generator, `tandem synth-handover --seed 2`) over LCM
# (loopback multicast, TTL 0) as a person who changes speed within the motion (stops for 0.8 s
# at 35 % of it, then goes on at 1.5x: tandem_client warp) while lcm-logger records every
# channel, stops, and analyses and plots the log with the stdlib Python client against that
# person's robot, warped the same way: out/run.lcmlog, out/run_report.json, out/plots/*.svg
# (task_probabilities.svg: the recognizer's probabilities and its decision), and
# out/replay.html, an animated replay of the run (the hand and both arms by forward kinematics of
# the targets, ±2σ, mode and task; one self-contained page, open it in any browser).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/ensure-deps.sh
# Only what the main job runs: no tests and no benchmarks (the test command builds those). A
# build tree already configured with them keeps them, so that they are rebuilt with the library
# instead of left stale beside it (a later test run would run old test binaries).
kept() { grep -q "^$1:BOOL=ON\$" build/tandem/CMakeCache.txt 2>/dev/null && echo ON || echo OFF; }
bash scripts/build.sh -DBUILD_TESTING="$(kept BUILD_TESTING)" -DTANDEM_BUILD_BENCHMARKS="$(kept TANDEM_BUILD_BENCHMARKS)"
set +u; . install/setup.sh; set -u  # colcon's POSIX-shell environment (tandem, tandem_client)
bash scripts/loopback-multicast.sh
mkdir -p out/plots
data=data/synthetic_handover

# 1. Train on every shipped demonstration (the recognizer's settings are chosen by
# leave-one-out over them: tandem inspect prints why). --budget-us 1000: a step sized for the
# daemon's 1 ms pose -> target answer (the default, 2500, sizes for accuracy; README "Benchmarks").
# --rate-modes 1.5: the filter follows a change of pace with a second, changing rate mode (an
# IMM, docs/filter.md "Rate modes"; this person stops, then hurries); the budget is split over
# the two modes.
tandem train "$data/manifest.json" -o out/yumi_handover.json --budget-us 1000 --rate-modes 1.5 --no-progress
tandem inspect out/yumi_handover.json > out/inspect.txt
head -n 12 out/inspect.txt

# 2. A person the model has not seen (and the robot of that hand-over, the ground truth), as one
# who hesitates, then hurries.
tandem synth-handover -o out/person --demos 2 --seed 2 >/dev/null
python3 -m tandem_client warp out/person/handover_mid_01.csv -o out/human_warped.csv --hesitate 0.35,0.8 --speed-after 0.35,1.5

# 3. Record, run the daemon, replay the warped human, stop.
url="udpm://239.255.76.67:7667?ttl=0"
lcm-logger --lcm-url="$url" --force --quiet out/run.lcmlog &
logger=$!
tandemd --model out/yumi_handover.json --task auto --lcm-url "$url" --run-for-s 60 &
daemon=$!
trap 'kill $daemon $logger 2>/dev/null || true' EXIT
sleep 1
tandem replay out/human_warped.csv --time-column t_s --columns hand_x,hand_y,hand_z --lcm-url "$url"
sleep 1.5   # the person is gone: predict-only, then the target is held
kill -INT $daemon; wait $daemon
sleep 0.3; kill -INT $logger; wait $logger || true
trap - EXIT

# 4. Analyse and plot the log, the targets against the warped held-out robot; animate the run.
python3 -m tandem_client analyze out/run.lcmlog --truth out/human_warped.csv
python3 -m tandem_client analyze out/run.lcmlog --truth out/human_warped.csv --json > out/run_report.json
python3 -m tandem_client plot out/run.lcmlog -o out/plots --truth out/human_warped.csv
python3 -m tandem_client animate out/run.lcmlog -o out/replay.html
echo "tandem: wrote out/run.lcmlog, out/run_report.json, out/plots/*.svg and out/replay.html"
