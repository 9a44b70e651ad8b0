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
/usr/bin/python3 - "$out/bench.txt" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
def find(pattern):
    m = re.search(pattern, text)
    if not m:
        sys.exit("FAIL: no line matching %r in the bench's output:\n%s" % (pattern, text))
    return m
periods = int(find(r"excavator_bench: (\d+) periods joined").group(1))
datagrams = int(find(r"\[udp_bus_hub\] total: .*?rx_datagrams (\d+)").group(1))
controller = float(find(r"wake-ups of the loop thread: \d+ voluntary context switches \(([\d.]+) per period\)").group(1))
plant = float(find(r"\[excavator_plant\]\s+wake-ups: \d+ voluntary context switches \(([\d.]+) per SYNC answered\)").group(1))
speed = find(r"\(([\d.]+)x real time\)").group(1)
print(f"{periods} periods: the hub received {datagrams} datagrams ({datagrams / periods:.2f} per period); "
      f"wake-ups per period: controller {controller}, plant {plant}; {speed}x real time")
ok = periods == 2000 and datagrams <= 2 * periods + 150 and controller <= 1.5 and plant <= 1.5
sys.exit(0 if ok else "FAIL: more than one datagram or wake-up per node and period")
PY
