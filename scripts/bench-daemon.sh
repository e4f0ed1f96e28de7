#!/usr/bin/env bash
# End-to-end benchmark of tandemd (a script, not a test): pose -> target latency over LCM on
# loopback at the 250 Hz loop with 1 kHz pose input, and the daemon's resident memory over a
# long run. Builds (Release), trains the shipped YuMi hand-over model, then
#   1. LATENCY_S seconds (default 60): poses at 1 kHz; lcm-logger records; the latency is the
#      logger's time of the first target answering each pose minus the pose's log time;
#   2. SOAK_S seconds (default 600): poses at 100 Hz; VmRSS of tandemd sampled every second.
# Writes out/bench-daemon/{latency.lcmlog,latency.json,rss.csv,summary.txt} and prints the summary.
# SOAK_S=0 skips part 2; BENCH_BUILD=0 skips the build; BENCH_OUT names the output folder
# (default out/bench-daemon); BENCH_URL the LCM URL; TANDEMD the daemon binary (default: the
# installed tandemd); BENCH_TRAIN_ARGS the training flags beside --budget-us 1000 (default
# --rate-modes 1.5, the main job's; "" for the single filter). The summary has the load average and tandemd's own breakdown of the path.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
LATENCY_S="${LATENCY_S:-60}"
SOAK_S="${SOAK_S:-600}"
if [ "${BENCH_BUILD:-1}" != 0 ]; then
  bash scripts/ensure-deps.sh
  bash scripts/build.sh
fi
set +u; . install/setup.sh; set -u
bash scripts/loopback-multicast.sh
out="${BENCH_OUT:-out/bench-daemon}"
TANDEMD="${TANDEMD:-tandemd}"
mkdir -p "$out"
# The measuring tools (replay, logger) run SCHED_FIFO when permitted, so that on a busy machine
# the numbers are tandemd's and not the tools' scheduling delays; TANDEMD_ARGS adds flags.
rt=""
if [ "${BENCH_RT:-1}" = 1 ] && chrt -f 70 true 2>/dev/null; then rt="chrt -f 70"; fi
echo "tools: ${rt:-normal scheduling}; tandemd ${TANDEMD_ARGS:-(defaults)}"
# A port of its own: other tandem runs on the default group and port (tests, demos) would reach
# the daemon's socket and mix into the log.
url="${BENCH_URL:-udpm://239.255.76.67:7681?ttl=0}"
# The main job's model (scripts/run.sh); BENCH_TRAIN_ARGS replaces its --rate-modes 1.5.
tandem train data/synthetic_handover/manifest.json -o "$out/model.json" --budget-us 1000 \
  ${BENCH_TRAIN_ARGS---rate-modes 1.5} --no-progress >/dev/null

# A human moving for the whole run: the held-out hand path, back and forth, resampled to the rate.
make_human() {  # seconds rate file
  /usr/bin/python3 - "$1" "$2" "$3" <<'PY'
import csv, sys
secs, rate, path = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
rows = list(csv.DictReader(open("data/synthetic_handover/handover_mid_08.csv")))
pts = [(float(r["hand_x"]), float(r["hand_y"]), float(r["hand_z"])) for r in rows]
pts = pts + pts[::-1]
n = int(secs * rate)
with open(path, "w") as f:
    f.write("hand_x,hand_y,hand_z\n")
    for k in range(n):
        u = (k / rate) / 0.05 % len(pts)            # the recording's own 20 Hz clock
        i = int(u); lam = u - i; a = pts[i]; b = pts[(i + 1) % len(pts)]
        f.write("%.6f,%.6f,%.6f\n" % tuple(a[j] + lam * (b[j] - a[j]) for j in range(3)))
PY
}

stop_daemon() {  # pid: SIGINT, then wait until it has exited (it is not this shell's child)
  kill -INT "$1" 2>/dev/null || true
  while kill -0 "$1" 2>/dev/null; do sleep 0.1; done
}

run_daemon() {  # seconds
  "$TANDEMD" --model "$out/model.json" --task handover_mid --lcm-url "$url" --run-for-s "$1" \
    --max-pose-age-s 1 ${TANDEMD_ARGS:-} >/dev/null 2>"$out/tandemd.err" &
  echo $!  # stdout is not inherited: $(run_daemon) returns at once
}

echo "== latency: ${LATENCY_S} s, 1 kHz poses, 250 Hz loop"
make_human "$LATENCY_S" 1000 "$out/human_1khz.csv"
$rt lcm-logger --lcm-url="$url" --force --quiet "$out/latency.lcmlog" &
logger=$!
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
daemon=$(run_daemon $((LATENCY_S + 15)))
sleep 1
$rt tandem replay "$out/human_1khz.csv" --columns hand_x,hand_y,hand_z --period 0.001 --lcm-url "$url" >/dev/null
sleep 0.5
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
stop_daemon "$daemon"
kill -INT "$logger" 2>/dev/null || true; wait "$logger" || true
cp "$out/tandemd.err" "$out/tandemd-latency.err"
echo "load average before/after the latency run: $load_before / $load_after" > "$out/load.txt"
python3 -m tandem_client analyze "$out/latency.lcmlog" --json > "$out/latency.json"

echo "t_s,rss_kb" > "$out/rss.csv"
if [ "$SOAK_S" -gt 0 ]; then
echo "== memory: ${SOAK_S} s, 100 Hz poses"
make_human "$SOAK_S" 100 "$out/human_100hz.csv"
daemon=$(run_daemon $((SOAK_S + 15)))
sleep 1
tandem replay "$out/human_100hz.csv" --columns hand_x,hand_y,hand_z --period 0.01 --lcm-url "$url" >/dev/null &
replay=$!
for ((t = 0; t < SOAK_S; t++)); do
  rss=$(awk '/VmRSS/ {print $2}' "/proc/$daemon/status" 2>/dev/null || echo "")
  [ -n "$rss" ] && echo "$t,$rss" >> "$out/rss.csv"
  sleep 1
done
wait "$replay" || true
stop_daemon "$daemon"
fi

/usr/bin/python3 - "$out" <<'PY' | tee "$out/summary.txt"
import csv, json, sys
out = sys.argv[1]
rep = json.load(open(out + "/latency.json"))
lat = rep["latency_ms"]["log_times"]
st = rep.get("daemon", {})
rss = [int(r["rss_kb"]) for r in csv.DictReader(open(out + "/rss.csv"))]
print("pose -> target latency over loopback, 1 kHz poses, 250 Hz loop: n=%d p50 %.3f ms, p99 %.3f ms, max %.3f ms"
      % (lat["n"], lat["p50"], lat["p99"], lat["max"]))
msg = rep["latency_ms"]["message_utimes"]
print("  on the messages' own stamps (target utime - pose utime): p50 %.3f ms, p99 %.3f ms, max %.3f ms"
      % (msg["p50"], msg["p99"], msg["max"]))
print(open(out + "/load.txt").read().strip())
other = sorted(c for c in rep.get("channels", {}) if not c.startswith("TANDEM_") and c != "LCM_SELF_TEST")
if other:
    print("  other traffic on the multicast group during the run (someone else's tests?): " + ", ".join(other))
for line in open(out + "/tandemd-latency.err"):
    if "pose -> target path" in line or line.startswith("tandemd:   ") or "SCHED_FIFO" in line:
        print("  " + line.rstrip())
if rss:
    first = rss[min(5, len(rss) - 1)]
    print("tandemd RSS over %d s at 100 Hz: %d kB after 5 s, %d kB at the end, max %d kB (growth %+d kB)"
          % (len(rss), first, rss[-1], max(rss), rss[-1] - first))
PY
