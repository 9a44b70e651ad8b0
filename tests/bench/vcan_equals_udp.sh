#!/usr/bin/env bash
# The lockstep bench over kernel vcan (SocketCAN: in the VM, or natively where the host kernel has
# CAN) gives the same result bits as over the userspace UDP bus: for each case, the proposed
# controller's per-sample CSVs are byte-identical, and the run keeps every error inside its bound.
# usage: vcan_equals_udp.sh <bin dir> <hub port> <case>...
set -euo pipefail
bin=$(cd "$1" && pwd) port=$2
shift 2
cases=("$@")
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

for c in "${cases[@]}"; do
  "$bin/excavator_bench" --case "$c" --controller proposed --mode lockstep --bus "udp:127.0.0.1:$port" \
    -o "$out/udp" --quiet
done

# One boot for all cases. The bench states its bus on stderr; socketcan:vcan0 is asked for
# explicitly, so a missing vcan0 fails rather than falling back to the userspace bus.
job="set -e; for c in ${cases[*]}; do \"$bin/excavator_bench\" --case \$c --controller proposed --mode lockstep --bus socketcan:vcan0 -o \"$out/vcan\" --quiet; done"
bash "$repo/tools/vm/run.sh" --writable "$out" --timeout 900 -- /bin/sh -c "$job"

fail=0
for c in "${cases[@]}"; do
  a=$out/udp/case${c}_proposed.csv b=$out/vcan/case${c}_proposed.csv
  [[ -s $b ]] || { echo "FAIL: case $c: no CSV from the vcan run"; fail=1; continue; }
  if cmp "$a" "$b"; then
    echo "case $c: identical over udp and kernel vcan: $(($(wc -l <"$a") - 1)) samples, $(wc -c <"$a") bytes"
  else
    echo "FAIL: case $c: the kernel-vcan run's CSV differs from the UDP-bus run's"
    diff <(head -c 3000 "$a") <(head -c 3000 "$b") | head -10
    fail=1
  fi
  /usr/bin/python3 - "$out/vcan/case${c}_proposed.json" <<'PY' || fail=1
import json, sys
s = json.load(open(sys.argv[1]))
v = [s["bound_violations_n"], s["bound_violations_t"], s["bound_violations_phi"]]
print("  bus %s: bound violations n, t, phi: %s, max |eps_n| %.3f mm" % (s["bench"]["bus"], v, s["max_abs_eps_n"] * 1e3))
sys.exit(0 if v == [0, 0, 0] and s["cycles"] > 0 and s["bench"]["bus"].startswith("socketcan:") else 1)
PY
done
exit "$fail"
