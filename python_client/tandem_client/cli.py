"""The ``tandem_client`` command line. Exit codes: 0 success, 1 bad input, 2 usage error.

Commands: ``send``, ``listen``, ``record``, ``analyze``, ``plot``, ``animate``, ``warp``,
``predict``, ``plot-gpmp``, ``plot-evaluation`` (``python3 -m tandem_client COMMAND --help``;
test/test_help.py runs every one). Warnings about skipped packets or log events go to stderr, one per kind; the
counts are printed at the end. Help strings are %-formatted by argparse: write a literal percent
sign in them as ``%%``.
"""

import argparse
import json
import logging
import math
import re
import sys
import time

from .errors import InputError, TandemClientError
from .plots import plot_gpmp

DEFAULT_POSE_CHANNEL = "TANDEM_HUMAN_POSE"


def _url_help():
    return "LCM URL (default: $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)"


def _parser():
    p = argparse.ArgumentParser(prog="python3 -m tandem_client",
                                description="tandem's standard-library client: LCM, log analysis and plots")
    sub = p.add_subparsers(dest="command", required=True)

    g = sub.add_parser("plot-gpmp", help="plot a 'tandem gpmp' CSV (mean, 95 %% band, demonstrations) as SVG")
    g.add_argument("csv", help="output of 'tandem gpmp'")
    g.add_argument("--demos", nargs="*", default=[], help="demonstration CSVs to overlay")
    g.add_argument("--time-column", default="t_s", help="time column of the demonstrations")
    g.add_argument("--title", default="")
    g.add_argument("-o", "--out", required=True, help="SVG file to write")

    s = sub.add_parser("send", help="stream human poses (human_pose_t) from a CSV, in real time or at a rate")
    s.add_argument("csv", help="CSV with a header line (tandem's demonstration format)")
    s.add_argument("--columns", help="2 or 3 position columns, comma-separated "
                   "(default: human_x,human_y,human_z, x,y,z or x,y)")
    s.add_argument("--time-column", help="time column in seconds (sends in real time)")
    s.add_argument("--rate", type=float, help="send at this rate in Hz (instead of the time column)")
    s.add_argument("--speed", type=float, default=1.0, help="play the time column this much faster")
    s.add_argument("--scale", type=float, default=1.0, help="multiply positions by this (e.g. 0.001 for mm)")
    s.add_argument("--offset", default="0,0,0", help="add this x,y,z after scaling (m, robot base frame)")
    s.add_argument("--sigma", type=float, default=0.01, help="isotropic std. dev. of each pose in m (default 0.01)")
    s.add_argument("--source-id", type=int, default=0)
    s.add_argument("--first-seq", type=int, default=0)
    s.add_argument("--repeat", type=int, default=1, help="play the file this many times")
    s.add_argument("--channel", default=DEFAULT_POSE_CHANNEL)
    s.add_argument("--url", help=_url_help())
    s.add_argument("--quiet", action="store_true")

    li = sub.add_parser("listen", help="print decoded messages as they arrive")
    li.add_argument("--channel", default=".*", help="channel regular expression (full match; default .*)")
    li.add_argument("--url", help=_url_help())
    li.add_argument("--count", type=int, help="stop after this many messages")
    li.add_argument("--duration", type=float, help="stop after this many seconds")
    li.add_argument("--json", action="store_true", help="one JSON object per line, with every field")

    r = sub.add_parser("record", help="record messages into an LCM log (lcm-logger's format)")
    r.add_argument("log", help="log file to write")
    r.add_argument("--channel", default=".*", help="channel regular expression (full match; default .*)")
    r.add_argument("--url", help=_url_help())
    r.add_argument("--count", type=int, help="stop after this many messages")
    r.add_argument("--duration", type=float, help="stop after this many seconds")
    r.add_argument("--append", action="store_true")

    a = sub.add_parser("analyze", help="per channel counts, rates, gaps; latency; rejections; tasks; limits; "
                                       "joint previews and their accuracy")
    a.add_argument("log")
    a.add_argument("--json", action="store_true", help="print the report as JSON")
    a.add_argument("--gap-factor", type=float, default=3.0, help="a gap is long above this × the median")
    a.add_argument("--truth", help="CSV of the replayed motion's robot joints (e.g. the held-out demonstration, "
                                   "warped like the human): RMSE of the tracking targets against it")
    a.add_argument("--truth-time-column", default="t_s", help="time column of --truth (default t_s)")

    pl = sub.add_parser("plot", help="SVG plots of a log: joint targets ±2σ, human, tasks, latency, "
                                     "joint previews")
    pl.add_argument("log")
    pl.add_argument("-o", "--out-dir", default=".", help="folder for the SVG files (default .)")
    pl.add_argument("--truth", help="CSV of the replayed motion's robot joints, drawn dashed on the joint targets")
    pl.add_argument("--truth-time-column", default="t_s", help="time column of --truth (default t_s)")

    an = sub.add_parser("animate", help="an animated replay of a log as one self-contained HTML file: the human's "
                                        "hand and both YuMi arms (forward kinematics of the joint targets), ±2σ, "
                                        "mode and task over time")
    an.add_argument("log")
    an.add_argument("-o", "--out", default="replay.html", help="HTML file to write (default replay.html); "
                    "open FILE#t=2.5 to show t = 2.5 s paused")
    an.add_argument("--urdf", help="the YuMi URDF (default: urdf/yumi.urdf of the sources, or the installed "
                                   "share/tandem/urdf/yumi.urdf)")
    an.add_argument("--trail", type=float, default=1.0, help="seconds of the hand's past drawn as a line (default 1)")
    w = sub.add_parser("warp", help="a demonstration CSV replayed by a person who changes speed: its time "
                                    "column remapped (hesitate, then faster), every other column kept")
    w.add_argument("csv", help="demonstration CSV with a header line")
    w.add_argument("-o", "--out", required=True, help="CSV to write")
    w.add_argument("--time-column", default="t_s", help="time column in seconds (default t_s)")
    w.add_argument("--speed", type=float, default=1.0, help="speed of the whole motion (default 1)")
    w.add_argument("--hesitate", help="AT,SECONDS: stop at progress AT in [0, 1] for SECONDS")
    w.add_argument("--speed-after", help="AT,FACTOR: from progress AT on, FACTOR times the speed")

    pr = sub.add_parser("predict", help="GP prediction through the C API (libtandem, ctypes; no daemon)")
    pr.add_argument("csv", help="training CSV with a header line")
    pr.add_argument("--inputs", required=True, help="input columns, comma-separated")
    pr.add_argument("--outputs", required=True, help="output columns, comma-separated")
    pr.add_argument("--ell", required=True, help="length-scale(s): one, or one per input")
    pr.add_argument("--sf", type=float, default=1.0, help="signal standard deviation (default 1)")
    pr.add_argument("--sn", type=float, default=0.01, help="noise standard deviation (default 0.01)")
    pr.add_argument("--at", action="append", required=True,
                    help="query input, comma-separated (repeatable)")
    pr.add_argument("--input-sd", help="input standard deviations: exact moments at x ~ N(at, diag(sd²))")
    pr.add_argument("--lib", help="path of libtandem.so (default: $TANDEM_LIB, the colcon install, the loader)")
    pr.add_argument("--json", action="store_true")
    pe = sub.add_parser("plot-evaluation", help="SVG figures of a 'tandem evaluate' result (evaluation.json)")
    pe.add_argument("json", help="evaluation.json written by 'tandem evaluate'")
    pe.add_argument("-o", "--out-dir", default=".", help="folder for the SVG files (default .)")
    return p


def _floats(text, what, n=None):
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError("%s: %r is not a comma-separated list of numbers" % (what, text)) from None
    if n is not None and len(vals) != n:
        raise InputError("%s: expected %d values, got %d" % (what, n, len(vals)))
    if not all(math.isfinite(v) for v in vals):
        raise InputError("%s: NaN or Inf in %r" % (what, text))
    return vals


def _limits(args):
    from .lcm import Subscription
    try:
        Subscription(args.channel, None)      # a bad pattern is reported before any socket is opened
    except re.error as e:
        raise InputError("channel pattern %r: %s" % (args.channel, e)) from None
    for name in ("count", "duration"):
        v = getattr(args, name)
        if v is not None and not v > 0:
            raise InputError("--%s must be > 0" % name)
    return (time.monotonic() + args.duration) if args.duration else None


def _print_stats(lc, what):
    st = dict(lc.stats)
    skipped = lc.stats.skipped()
    print("tandem_client: %s; skipped %d (%s)" % (
        what, skipped, ", ".join("%s %d" % (k, st[k]) for k in lc.stats.SKIPPED if st.get(k)) or "none"),
        file=sys.stderr)


def _cmd_send(args):
    from .lcm import Lcm
    from .sender import poses_from_csv, send_poses
    cols = args.columns.split(",") if args.columns else None
    poses = poses_from_csv(args.csv, columns=cols, time_column=args.time_column, sigma=args.sigma)
    off = _floats(args.offset, "--offset", 3)
    if not math.isfinite(args.scale):
        raise InputError("--scale must be finite")
    poses = [p._replace(position=[v * args.scale + o for v, o in zip(p.position, off)]) for p in poses]
    if args.rate is None and args.time_column is None:
        raise InputError("give --rate HZ or --time-column NAME (to send in real time)")
    with Lcm(args.url) as lc:
        def shown(m):
            if not args.quiet:
                print("seq %d  utime %d  position %.4f %.4f %.4f" % ((m.seq, m.utime) + tuple(m.position)))
        n = send_poses(lc, poses, channel=args.channel, rate=args.rate, speed=args.speed, source_id=args.source_id,
                       first_seq=args.first_seq, repeat=args.repeat, on_sent=shown)
    print("tandem_client: sent %d poses on %s" % (n, args.channel), file=sys.stderr)
    return 0


def _summary_line(channel, msg, recv_utime):
    from . import msgs
    name = type(msg).__name__
    if isinstance(msg, msgs.human_pose_t):
        detail = "seq %d src %d pos %.4f %.4f %.4f" % ((msg.seq, msg.source_id) + tuple(msg.position))
    elif isinstance(msg, msgs.joint_target_t):
        detail = "seq %d pose_seq %d mode %d task %d q[0..2] %.4f %.4f %.4f latency %.3f ms" % (
            msg.seq, msg.pose_seq, msg.mode, msg.task_id, msg.position[0], msg.position[1], msg.position[2],
            (msg.utime - msg.pose_utime) / 1e3 if msg.pose_seq >= 0 else float("nan"))
    elif isinstance(msg, msgs.task_belief_t):
        detail = "seq %d decision %s p %s" % (msg.seq, msg.decision_name,
                                              " ".join("%.3f" % p for p in msg.probability))
    elif isinstance(msg, msgs.joint_preview_t):
        end = msg.position[-1] if msg.position else (float("nan"),) * 3
        detail = "seq %d target_seq %d mode %d task %d K %d period %.3f ms q_end[0..2] %.4f %.4f %.4f" % (
            msg.seq, msg.target_seq, msg.mode, msg.task_id, msg.points, msg.period_s * 1e3, end[0], end[1], end[2])
    elif isinstance(msg, msgs.daemon_status_t):
        detail = "state %s accepted %d/%d overruns %d '%s'" % (msg.state_name, msg.poses_accepted,
                                                              msg.poses_received, msg.overruns, msg.message)
    else:
        detail = "seq %d q[0] %.4f" % (msg.seq, msg.position[0])
    return "%.6f %s %s %s" % (recv_utime / 1e6, channel, name, detail)


def _cmd_listen(args):
    from . import msgs
    from .lcm import Lcm
    end = _limits(args)
    got = [0]
    with Lcm(args.url) as lc:
        def on_msg(channel, msg, recv_utime):
            got[0] += 1
            if args.json:
                print(json.dumps(dict(msgs.to_dict(msg), _channel=channel, _type=type(msg).__name__,
                                      _recv_utime=recv_utime)), flush=True)
            else:
                print(_summary_line(channel, msg, recv_utime), flush=True)
        lc.subscribe_messages(args.channel, on_msg)
        print("tandem_client: listening to '%s' on %s" % (args.channel, lc.url), file=sys.stderr, flush=True)
        try:
            while (args.count is None or got[0] < args.count) and (end is None or time.monotonic() < end):
                lc.handle(0.2 if end is None else max(0.0, min(0.2, end - time.monotonic())))
        except KeyboardInterrupt:
            pass
        _print_stats(lc, "%d messages decoded" % got[0])
    return 0


def _cmd_record(args):
    from .eventlog import EventLogWriter
    from .lcm import Lcm
    end = _limits(args)
    with Lcm(args.url) as lc, EventLogWriter(args.log, append=args.append) as w:
        lc.subscribe(args.channel, lambda c, d, t: w.write(c, d, t))
        print("tandem_client: recording '%s' on %s into %s" % (args.channel, lc.url, args.log),
              file=sys.stderr, flush=True)
        last_flush = time.monotonic()
        try:
            while (args.count is None or w.count < args.count) and (end is None or time.monotonic() < end):
                lc.handle(0.1 if end is None else max(0.0, min(0.1, end - time.monotonic())))
                if time.monotonic() - last_flush > 0.1:      # lcm-logger's flush interval
                    w.flush()
                    last_flush = time.monotonic()
        except KeyboardInterrupt:
            pass
        _print_stats(lc, "%d events -> %s" % (w.count, args.log))
    return 0


def _cmd_analyze(args):
    from .analysis import analyze_log, format_report, read_truth, report_json
    truth = read_truth(args.truth, args.truth_time_column) if args.truth else None
    rep = analyze_log(args.log, gap_factor=args.gap_factor, truth=truth)
    print(report_json(rep) if args.json else format_report(rep))
    return 0


def _cmd_plot(args):
    from .analysis import read_truth
    from .logplots import plot_log
    truth = read_truth(args.truth, args.truth_time_column) if args.truth else None
    out = plot_log(args.log, args.out_dir, truth=truth)
    skipped = out.pop("skipped", {})
    for name, counts in out.items():
        print("tandem_client: %s (%s)" % (name, ", ".join("%s %d" % kv for kv in counts.items())))
    for name, why in skipped.items():
        print("tandem_client: %s not written: %s" % (name, why))
    return 0


def _cmd_animate(args):
    from .animate import animate_log
    n = animate_log(args.log, args.out, urdf=args.urdf, trail_s=args.trail)
    print("tandem_client: %s (%.2f s: %d targets as %d drawings, %d poses, %d beliefs, %d status; %d kB)" % (
        args.out, n["duration_s"], n["targets"], n["frames"], n["poses"], n["beliefs"], n["status"],
        (n["bytes"] + 512) // 1024))
    if n["skipped_nonfinite"]:
        print("tandem_client: warning: %d targets or poses with NaN or Inf not drawn" % n["skipped_nonfinite"],
              file=sys.stderr)
    return 0


def _cmd_predict(args):
    from .capi import Gp, load_library
    from .plots import read_csv_columns
    cols = read_csv_columns(args.csv)
    ins, outs = args.inputs.split(","), args.outputs.split(",")
    for c in ins + outs:
        if c not in cols:
            raise InputError("%s:1: missing column '%s' (header has: %s)" % (args.csv, c, ",".join(cols)))
    X = [[cols[c][k] for c in ins] for k in range(len(cols[ins[0]]))]
    Y = [[cols[c][k] for c in outs] for k in range(len(X))]
    if not X:
        raise InputError("%s: no data rows" % args.csv)
    ell = _floats(args.ell, "--ell")
    if len(ell) == 1:
        ell = ell * len(ins)
    if len(ell) != len(ins) or min(ell) <= 0 or not args.sf > 0 or not args.sn > 0:
        raise InputError("--ell needs 1 or %d positive values; --sf and --sn must be > 0" % len(ins))
    lib = load_library(args.lib)
    gp = Gp(lib, X, Y, [[math.log(v) for v in ell]] * len(outs), [math.log(args.sf)] * len(outs),
            [math.log(args.sn)] * len(outs))
    sd = _floats(args.input_sd, "--input-sd", len(ins)) if args.input_sd else None
    rows = []
    for q in args.at:
        x = _floats(q, "--at", len(ins))
        if sd is None:
            mean, var = gp.predict(x)
            sds = [math.sqrt(max(v, 0.0) + args.sn ** 2) for v in var]
        else:
            M, V, _ = gp.moments(x, [[sd[i] ** 2 if i == j else 0.0 for j in range(len(ins))] for i in range(len(ins))])
            mean, sds = M, [math.sqrt(max(V[a][a], 0.0)) for a in range(len(outs))]
        rows.append({"at": x, "mean": dict(zip(outs, mean)), "sd": dict(zip(outs, sds))})
    gp.close()
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(",".join(ins + ["%s_mean" % o for o in outs] + ["%s_sd" % o for o in outs]))
        for r in rows:
            print(",".join("%.10g" % v for v in r["at"] + [r["mean"][o] for o in outs] + [r["sd"][o] for o in outs]))
    return 0


def _cmd_warp(args):
    from .warp import warp_csv
    hes = _floats(args.hesitate, "--hesitate", 2) if args.hesitate else None
    aft = _floats(args.speed_after, "--speed-after", 2) if args.speed_after else None
    n_in, n_out = warp_csv(args.csv, args.out, args.time_column, args.speed, hes, aft)
    print("tandem_client: %d rows -> %d rows in %s" % (n_in, n_out, args.out))
    return 0


COMMANDS = {"send": _cmd_send, "listen": _cmd_listen, "record": _cmd_record, "analyze": _cmd_analyze,
            "plot": _cmd_plot, "animate": _cmd_animate, "predict": _cmd_predict, "warp": _cmd_warp}


def main(argv=None):
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="tandem_client: warning: %(message)s", stream=sys.stderr)
    try:
        if args.command == "plot-gpmp":
            n = plot_gpmp(args.csv, args.out, args.demos, args.time_column, args.title)
            print("tandem_client: %d panels -> %s" % (n, args.out))
            return 0
        if args.command == "plot-evaluation":
            from .evalplots import plot_evaluation
            for path in plot_evaluation(args.json, args.out_dir):
                print("tandem_client: %s" % path)
            return 0
        return COMMANDS[args.command](args)
    except TandemClientError as e:
        print("tandem_client: error: %s" % e, file=sys.stderr)
        return 1
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
