#!/usr/bin/env bash
# The long fuzz campaign of issue 9: 10⁶ executions of each libFuzzer target (scripts/fuzz.sh),
# about 20 minutes on 2 cores (the filter step is the slowest, ~1 000 executions/s). Prints each
# target's run count and verdict; exit 0 only with no crash, hang or sanitizer report.
set -euo pipefail
exec bash "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/fuzz.sh" "${1:-1000000}"
