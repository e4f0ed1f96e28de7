#!/usr/bin/env bash
# Regenerates tandem_client/msgs/tandem/ from ../lcmtypes/*.lcm with lcm-gen (liblcm-bin).
# The generated modules are committed (docs/python-client.md, "Codecs"); the test
# test_codecs.GeneratedModules fails when they differ from what this script writes.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
lcm-gen -p --ppath "$tmp" --package-prefix tandem_client.msgs "$here"/../lcmtypes/*.lcm >/dev/null
rm -rf "$here/tandem_client/msgs/tandem"
cp -r "$tmp/tandem_client/msgs/tandem" "$here/tandem_client/msgs/tandem"
echo "regenerated $(ls "$here/tandem_client/msgs/tandem" | wc -l) files in tandem_client/msgs/tandem"
