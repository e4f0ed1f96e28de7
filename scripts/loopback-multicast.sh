#!/usr/bin/env bash
# LCM's UDP multicast on loopback only (lcm-wire.md §9): bring lo up with multicast and route
# 224.0.0.0/4 through it. Needs root (or sudo); prints why and returns 1 when it cannot.
set -u
run=()
[ "$(id -u)" -eq 0 ] || run=(sudo -n)
if ip route show 224.0.0.0/4 2>/dev/null | grep -q "dev lo"; then exit 0; fi
"${run[@]}" ip link set lo up 2>/dev/null && "${run[@]}" ip link set lo multicast on 2>/dev/null &&
  "${run[@]}" ip route replace 224.0.0.0/4 dev lo 2>/dev/null && exit 0
echo "tandem: could not route multicast through loopback (needs root); LCM UDP tests may skip" >&2
exit 1
