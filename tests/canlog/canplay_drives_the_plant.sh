#!/usr/bin/env bash
# canplay drives the plant from a recording: the controller's frames (SYNC and VALVE_CMD) of a
# golden black box, played in real time onto the UDP bus, make a real-time excavator_plant answer
# every SYNC with its three encoders and its valve status (canrecord counts them on the bus).
# usage: canplay_drives_the_plant.sh <bin dir> <hub port> <golden log>
set -uo pipefail
bin=$1 port=$2 golden=$3
bus=udp:127.0.0.1:$port
out=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  wait 2>/dev/null
  rm -rf "$out"
}
trap cleanup EXIT
wait_for() {  # FILE REGEX SECONDS
  for _ in $(seq $(($3 * 100))); do grep -Eq -- "$2" "$1" 2>/dev/null && return 0; sleep 0.01; done
  return 1
}
"$bin/udp_bus_hub" --listen "127.0.0.1:$port" >"$out/hub.out" 2>&1 &
pids+=($!)
wait_for "$out/hub.out" listening 5 || { echo "FAIL: hub: $(cat "$out/hub.out")"; exit 1; }
"$bin/excavator_plant" --case 1 --bus "$bus" --mode realtime --idle-timeout-s 30 >"$out/plant.out" 2>&1 &
plant=$!
pids+=($plant)
wait_for "$out/plant.out" ready 20 || { echo "FAIL: plant: $(cat "$out/plant.out")"; exit 1; }
"$bin/canrecord" --bus "$bus" -o "$out/rec.log" 2>"$out/rec.err" &
rec=$!
pids+=($rec)
sleep 0.5  # the recorder has joined the hub
syncs=$(grep -c ' 080#' "$golden")
"$bin/canplay" -I "$golden" --bus "$bus" --ids 0x080,0x201 >"$out/play.out" 2>&1 || { echo "FAIL: canplay: $(cat "$out/play.out")"; exit 1; }
sleep 0.5
kill -INT "$rec"
wait "$rec"
cat "$out/play.out" "$out/rec.err"
/usr/bin/python3 - "$out/rec.log" "$syncs" <<'PY'
import collections, sys
counts = collections.Counter(l.split()[2].split("#")[0] for l in open(sys.argv[1]) if l.strip())
syncs = int(sys.argv[2])
print("played %d SYNC; on the bus: %s" % (syncs, dict(sorted(counts.items()))))
answers = [counts[i] for i in ("181", "182", "183", "191")]
ok = counts["080"] == syncs and all(a == syncs for a in answers)
sys.exit(0 if ok else "FAIL: the plant did not answer every played SYNC once with each of its four frames")
PY
