#!/usr/bin/env python3
"""Benchmark baselines that stay true (issue 19): Google Benchmark JSON in, tables and
comparisons out, so that README's tables are generated from the committed JSON rather than
copied by hand.

  bench-table.py table BENCH.json
      the Markdown table of a tandem_bench_filter run (µs per call: predict, update and step at
      1 and 2 threads per (D, F, N), then the two-arm model exact and shared), with the run's
      machine line;
  bench-table.py update README.md BENCH.json
      replaces the text between README's "<!-- bench-table:begin -->" and
      "<!-- bench-table:end -->" markers with that table;
  bench-table.py check README.md BENCH.json
      exit 1 (naming the first differing line) unless README's marked table is the one
      generated from BENCH.json — run by the test command, so a hand edit or a new baseline
      without `update` fails;
  bench-table.py compare BASE.json NEW.json [--tolerance 0.15]
      per benchmark present in both, NEW / BASE of the real time, sorted; exit 1 when any is
      slower than 1 + tolerance (a regression) — `scripts/bench-filter.sh` runs it against the
      committed baseline test/bench/baselines/bench_filter.json.

Standard library only.
"""
import json
import re
import sys

BEGIN, END = "<!-- bench-table:begin -->", "<!-- bench-table:end -->"


def load(path):
    with open(path) as fh:
        j = json.load(fh)
    runs = {}
    for b in j.get("benchmarks", []):
        if b.get("run_type", "iteration") != "iteration" or "real_time" not in b:
            continue
        scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[b.get("time_unit", "ns")]
        runs[b["name"]] = b["real_time"] * scale  # µs
    return j.get("context", {}), runs


def fmt(us):
    return "–" if us is None else (f"{us:.0f}" if us >= 10 else f"{us:.1f}")


def table(path):
    ctx, runs = load(path)
    sizes, seen = [], set()
    for name in runs:
        m = re.match(r"BM_(Predict|Update|Step)/D:(\d+)/F:(\d+)/N:(\d+)/threads:(\d+)$", name)
        if m and m.group(2, 3, 4) not in seen:
            seen.add(m.group(2, 3, 4))
            sizes.append(m.group(2, 3, 4))
    lines = [f"Google Benchmark `tandem_bench_filter`, µs per call (real time); run {ctx.get('date', '?')} on "
             f"{ctx.get('host_name', '?')}, {ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz, load "
             f"{' '.join(f'{x:.2f}' for x in ctx.get('load_avg', []))} (`{path.split('/')[-1]}`).",
             "",
             "| (D, F, N) | predict 1 thr | predict 2 thr | update 1 thr | update 2 thr | step 1 thr | step 2 thr |",
             "|---|---|---|---|---|---|---|"]
    for d, f, n in sizes:
        cells = [fmt(runs.get(f"BM_{k}/D:{d}/F:{f}/N:{n}/threads:{t}")) for k in ("Predict", "Update", "Step")
                 for t in (1, 2)]
        lines.append(f"| ({d}, {f}, {n}) | " + " | ".join(cells) + " |")
    exact, shared = runs.get("BM_StepTwoArms/shared:0"), runs.get("BM_StepTwoArms/shared:1")
    if exact is not None or shared is not None:
        ratio = f"{exact / shared:.1f}×" if exact and shared else "–"
        lines += ["", "| two-arm model (D = 17, F = 3, N = 200), step 1 thr | exact | shared length-scales | exact ÷ shared |",
                  "|---|---|---|---|", f"| µs | {fmt(exact)} | {fmt(shared)} | {ratio} |"]
    return "\n".join(lines) + "\n"


def marked(text):
    i, k = text.find(BEGIN), text.find(END)
    if i < 0 or k < i:
        raise SystemExit(f"bench-table: no {BEGIN} … {END} section")
    return i + len(BEGIN), k


def main(argv):
    if len(argv) >= 2 and argv[0] == "table":
        sys.stdout.write(table(argv[1]))
        return 0
    if len(argv) >= 3 and argv[0] in ("update", "check"):
        text = open(argv[1]).read()
        a, b = marked(text)
        want = "\n" + table(argv[2])
        if argv[0] == "update":
            open(argv[1], "w").write(text[:a] + want + text[b:])
            return 0
        have = text[a:b]
        if have != want:
            for n, (x, y) in enumerate(zip(have.splitlines() + [""] * 99, want.splitlines() + [""] * 99)):
                if x != y:
                    print(f"bench-table: {argv[1]}'s table differs from {argv[2]} at line {n}:\n  has  {x!r}\n  want {y!r}\n"
                          f"  (regenerate: python3 scripts/bench-table.py update {argv[1]} {argv[2]})", file=sys.stderr)
                    break
            return 1
        print(f"bench-table: {argv[1]}'s table is the one generated from {argv[2]}")
        return 0
    if len(argv) >= 3 and argv[0] == "compare":
        tol = 0.15
        if "--tolerance" in argv:
            tol = float(argv[argv.index("--tolerance") + 1])
        _, base = load(argv[1])
        _, new = load(argv[2])
        common = sorted(set(base) & set(new), key=lambda k: new[k] / base[k])
        worst = 1.0
        for name in common:
            r = new[name] / base[name]
            worst = max(worst, r)
            flag = "  SLOWER" if r > 1 + tol else ("  faster" if r < 1 - tol else "")
            print(f"{name:50s} {fmt(base[name]):>8} → {fmt(new[name]):>8} µs  {r:5.2f}×{flag}")
        missing = sorted(set(base) - set(new))
        if missing:
            print(f"not in the new run: {', '.join(missing)}")
        print(f"{len(common)} benchmarks compared; slowest ratio {worst:.2f} (tolerance {tol:.2f})")
        return 1 if worst > 1 + tol else 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
