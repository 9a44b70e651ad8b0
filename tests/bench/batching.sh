#!/usr/bin/env bash
# A lockstep bench on the UDP bus sends one datagram per node and period: the plant's answers to
# a SYNC in one, the controller's commands with the next SYNC in one (CanPort::send_batch). So
# the hub receives about two datagrams a period (seven before batching), and the controller's
# loop thread and the plant each block about once a period (their voluntary context switches).
# usage: batching.sh <bin dir> <hub port>
set -euo pipefail
bin=$1 port=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin/excavator_bench" --case 1 --controller proposed --mode lockstep --duration 2 --bus "udp:127.0.0.1:$port" \
  -o "$out/bus" >"$out/bench.txt" 2>&1 || { cat "$out/bench.txt"; exit 1; }
here=$(cd "$(dirname "$0")" && pwd)
# The counts are read by the benchmark report's own parser, so that the two cannot drift apart.
/usr/bin/python3 - "$out/bench.txt" "$here/../../tools/benchmarks" <<'PY'
import re, sys
sys.path.insert(0, sys.argv[2])
import report
text = open(sys.argv[1]).read()
try:
    c = report.lockstep_counts(text)
except report.RawError as e:
    sys.exit("FAIL: %s\n%s" % (e, text))
periods, datagrams, controller, plant = c["periods"], c["datagrams"], c["controller"], c["plant"]
m = re.search(r"\(([\d.]+)x real time\)", text)
speed = m.group(1) if m else "?"
print(f"{periods} periods: the hub received {datagrams} datagrams ({datagrams / periods:.2f} per period); "
      f"wake-ups per period: controller {controller}, plant {plant}; {speed}x real time")
ok = periods == 2000 and datagrams <= 2 * periods + 150 and controller <= 1.5 and plant <= 1.5
sys.exit(0 if ok else "FAIL: more than one datagram or wake-up per node and period")
PY
