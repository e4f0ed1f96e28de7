#!/usr/bin/env bash
# Task recognition on the synthetic hand-over (issue 18; scripts/recognition-checks.py says what
# it measures): leave-one-out over the 16 shipped hand-overs through `tandem recognize` and
# `tandem predict --task auto` (and with --daemon tandemd --task auto over LCM), and twelve
# undemonstrated motions through a model of all 16; with --unseen-seed N also the 60 hand-overs of
# `tandem synth-handover --demos 30 --seed N` through that model (clean / wrong / unknown).
# --skip-loo leaves out the leave-one-out. Prints Markdown tables and writes
# WORK/recognition-checks.json. One fold trains one model (`tandem train`).
# TANDEM_BIN=dir of tandem and tandemd (default: the colcon install's bin).
# Usage: bash scripts/recognition-checks.sh [--folds handover_mid_08,handover_low_02 | --skip-loo]
#             [--daemon] [--train-args="--recognizer-window 0.6 ..."] [--unseen-seed N] [WORK]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export TANDEM_BIN="${TANDEM_BIN:-$root/install/tandem/bin}"
exec nice python3 "$root/scripts/recognition-checks.py" "$@"
