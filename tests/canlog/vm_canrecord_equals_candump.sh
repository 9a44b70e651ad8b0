#!/usr/bin/env bash
# canrecord against can-utils' candump on a real kernel vcan0 (tools/vm/run.sh: in the qemu VM,
# or natively where this kernel has CAN): inside one run, `candump -L vcan0` and `canrecord --bus
# socketcan:vcan0` record the lockstep bench (2 s, Case 1, proposed) side by side; both are
# stopped with SIGINT; the two logs must hold the same frames in the same order on the same
# interface (candiff --interfaces; timestamps are compared too, for the record, not required).
# usage: vm_canrecord_equals_candump.sh <bin dir>
#        vm_canrecord_equals_candump.sh --inside <bin dir> <out dir>   (what runs on the vcan kernel)
set -uo pipefail

if [[ ${1:-} == --inside ]]; then
  bin=$2 out=$3
  # Logs on the guest's tmpfs (the shared folder is 9p: slow writes stall a reader), copied after.
  # candump: -d prints a DROPCOUNT line (into its log) if its socket dropped frames, -r gives it a
  # buffer for the whole run: under emulation it reads slower than the bench sends (with the
  # default buffer it lost a third of the frames in one trial, silently without -d).
  tmp=$(mktemp -d)
  candump -L -d -r 16777216 vcan0 >"$tmp/candump.log" 2>"$out/candump.err" &
  cd_pid=$!
  "$bin/canrecord" --bus socketcan:vcan0 -o "$tmp/canrecord.log" 2>"$out/canrecord.err" &
  cr_pid=$!
  for _ in $(seq 500); do grep -q "^canrecord: recording" "$out/canrecord.err" && break; sleep 0.01; done
  sleep 0.5  # candump says nothing when it is ready; it opens its socket at once
  "$bin/excavator_bench" --case 1 --controller proposed --mode lockstep --bus socketcan:vcan0 --duration 2 \
    --json --quiet >"$out/bench.json" 2>"$out/bench.err"
  brc=$?
  sleep 0.5
  kill -INT "$cd_pid" "$cr_pid"
  wait "$cd_pid"
  echo "candump exit $?" >"$out/candump.rc"
  wait "$cr_pid"
  echo "canrecord exit $?" >"$out/canrecord.rc"
  cp "$tmp/candump.log" "$tmp/canrecord.log" "$out/"
  exit "$brc"
fi

bin=$(cd "$1" && pwd)
self=$(cd "$(dirname "$0")" && pwd)/$(basename "$0")
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
bash "$repo/tools/vm/run.sh" --writable "$out" --timeout 500 -- bash "$self" --inside "$bin" "$out"
rc=$?
fail=0
cat "$out/bench.err" "$out/canrecord.err" "$out/candump.err" "$out"/*.rc 2>/dev/null
[[ $rc == 0 ]] || { echo "FAIL: the run in the VM exited $rc"; fail=1; }
grep -q "candump exit 0" "$out/candump.rc" 2>/dev/null || { echo "FAIL: candump did not exit 0"; fail=1; }
grep -q "canrecord exit 0" "$out/canrecord.rc" 2>/dev/null || { echo "FAIL: canrecord did not exit 0 (frames lost or refused?)"; fail=1; }
grep -q "lost before they were read (port rx drops) 0, malformed 0" "$out/canrecord.err" 2>/dev/null ||
  { echo "FAIL: canrecord lost frames"; fail=1; }
if grep -q DROPCOUNT "$out/candump.log" 2>/dev/null; then echo "FAIL: candump dropped frames"; fail=1; fi
[[ -s $out/candump.log && -s $out/canrecord.log ]] || { echo "FAIL: a log is missing or empty"; exit 1; }
echo "candump: $(wc -l <"$out/candump.log") lines, canrecord: $(wc -l <"$out/canrecord.log") lines"
# Frame for frame per message id: each id has one sender, whose frames every socket receives in the
# order sent; between two senders (the bench's operator heartbeat beside the controller's SYNC) vcan
# gives no order common to all sockets (each frame is delivered on its sender's CPU).
for id in $(awk '$1 == "BO_" { printf "0x%X\n", $2 }' "$repo/config/excavator.dbc"); do
  "$bin/candiff" --interfaces --ids "$id" "$out/candump.log" "$out/canrecord.log" >"$out/candiff.$id" 2>&1
  drc=$?
  [[ $drc == 0 ]] || { cat "$out/candiff.$id"; echo "FAIL: canrecord's log differs from candump's for id $id (candiff exit $drc)"; fail=1; }
done
echo "candiff per id: $(cat "$out"/candiff.0x* | grep -c '^identical') of $(ls "$out"/candiff.0x* | wc -l) ids identical"
echo "timestamps (not required to agree): $("$bin/candiff" --timestamps "$out/candump.log" "$out/canrecord.log" | head -1)"
if cmp -s "$out/candump.log" "$out/canrecord.log"; then
  echo "the two files are byte-identical"
else
  echo "the two files differ in bytes (candump prints the kernel's CANFD_FDF bit in the FD flags digit, 5 where canrecord writes 1), first lines:"
  diff "$out/candump.log" "$out/canrecord.log" | head -4
fi
"$bin/canlog_check" "$out/canrecord.log" || fail=1
/usr/bin/python3 - "$out/bench.json" "$out/canrecord.log" "$out/bench.err" <<'PY' || fail=1
import json, re, sys
s = json.load(open(sys.argv[1]))
frames = sum(1 for _ in open(sys.argv[2]))
cycles = s["bench"]["controller"]["cycles"]
# The bench is the operator node: the heartbeats, arm requests and job frames it counted.
op = re.search(r"operator: (\d+) heartbeats, (\d+) arm request\(s\), (\d+) job frames", open(sys.argv[3]).read())
if op is None:
    sys.exit("FAIL: the bench did not report its operator frames")
# 7 frames a period, CTRL_TELEMETRY every 10th, CTRL_REJECTS every 100th, the operator's frames,
# one JOB_ACK per job sent
jobs = s["bench"]["controller"]["jobs"]
want = (7 * cycles + (cycles + 9) // 10 + cycles // 100 + int(op.group(1)) + int(op.group(2)) + int(op.group(3))
        + jobs["accepted"] + jobs["refused"])
print("bench over %s: %d cycles; recorded %d frames, expected %d" % (s["bench"]["bus"], cycles, frames, want))
sys.exit(0 if s["bench"]["bus"] == "socketcan:vcan0" and cycles == 2000 and frames == want else 1)
PY
exit "$fail"
