#!/usr/bin/env bash
# The black box of a bench run (controller and plant as two processes on the UDP bus) replays
# offline to the same controller frames, every VALVE_CMD bit for bit; nothing was dropped. The
# controller started with the tuning only and got the contour as a job (JOB_ACK in the log): the
# replay takes the tuning the bench kept beside the black box.
# usage: bench_blackbox_replays.sh <bin dir> <lockstep|realtime> <hub port> [duration s]
set -euo pipefail
bin=$1 mode=$2 port=$3 duration=${4:-3}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin/excavator_bench" --case 1 --controller proposed --mode "$mode" --bus "udp:127.0.0.1:$port" \
  --duration "$duration" --blackbox "$out/bb.log" -o "$out" --quiet >"$out/bench.txt" 2>&1 ||
  { cat "$out/bench.txt"; exit 1; }
/usr/bin/python3 - "$out/case1_proposed.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))["bench"]["controller"]
print("controller: %d cycles, %d missed periods, %d incomplete; black box: %d recorded, %d written, %d dropped"
      % (c["cycles"], c["missed_periods"], c["incomplete_periods"], c["blackbox_recorded"], c["blackbox_written"],
         c["blackbox_dropped"]))
sys.exit(0 if c["blackbox_dropped"] == 0 and c["blackbox_written"] == c["blackbox_recorded"] > 0 else 1)
PY
"$bin/excavator_replay" "$out/bb.log" --tuning "$out/bb.log.tuning.toml" --controller proposed --json >"$out/replay.json"
grep -q " 302##" "$out/bb.log" || { echo "no JOB_ACK in the black box"; exit 1; }
/usr/bin/python3 - "$out/replay.json" "$duration" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
periods = round(float(sys.argv[2]) * 1000)
print("replay: %d periods, %d controller frames compared (%d valve commands), %d differ" %
      (r["periods"], r["outputs"], r["valve_commands"], r["mismatches"]))
sys.exit(0 if r["equal"] and r["periods"] == periods and r["valve_commands"] == periods else 1)
PY
