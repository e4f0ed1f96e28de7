"""The ``tandem_client`` command line. Exit codes: 0 success, 1 bad input, 2 usage error."""

import argparse
import sys

from .errors import TandemClientError
from .plots import plot_gpmp


def _parser():
    p = argparse.ArgumentParser(prog="python3 -m tandem_client",
                                description="tandem's standard-library client: plots and analysis")
    sub = p.add_subparsers(dest="command", required=True)
    g = sub.add_parser("plot-gpmp", help="plot a 'tandem gpmp' CSV (mean, 95 % band, demonstrations) as SVG")
    g.add_argument("csv", help="output of 'tandem gpmp'")
    g.add_argument("--demos", nargs="*", default=[], help="demonstration CSVs to overlay")
    g.add_argument("--time-column", default="t_s", help="time column of the demonstrations")
    g.add_argument("--title", default="")
    g.add_argument("-o", "--out", required=True, help="SVG file to write")
    return p


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        if args.command == "plot-gpmp":
            n = plot_gpmp(args.csv, args.out, args.demos, args.time_column, args.title)
            print("tandem_client: %d panels -> %s" % (n, args.out))
        return 0
    except TandemClientError as e:
        print("tandem_client: error: %s" % e, file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
