#!/usr/bin/env bash
# A plant that stalls answers the SYNCs that come after, not its backlog
# (plant_sim/sync_window.hpp, a window of 16 periods): the real-time plant is stopped (SIGSTOP)
# for 200 ms while the controller goes on, then resumed, the bus recorded. Checked
# (plant_stall_check.py): no answer on the recording is to a SYNC more than 32 periods older than
# the newest SYNC before it (before the window, the resumed plant sent its 200 queued SYNCs'
# answers in a burst; a 7-bit SyncCycle, the valve status's, matches periods 128 apart); the
# plant counts the SYNCs it left unanswered (at least half the stop's 200); the controller took
# none of the burst as fresh (no second answer to one SYNC).
# usage: plant_stall.sh <bin dir> <hub port>
set -euo pipefail
bin=$(cd "$1" && pwd) port=$2
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
sc=$here/process_faults_hold.toml bus=udp:127.0.0.1:$port
out=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -CONT "$p" 2>/dev/null || true; kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$out"
}
trap cleanup EXIT
die() { echo "FAIL: $*"; for f in "$out"/*.out; do echo "--- $f"; tail -12 "$f"; done; exit 1; }
wait_line() {  # NAME REGEX SECONDS
  for ((i = 0; i < $3 * 100; i++)); do grep -qE "$2" "$out/$1.out" && return 0; sleep 0.01; done
  die "$1 did not print '$2' within $3 s"
}
start() {  # NAME CMD...
  local name=$1
  shift
  "$@" >"$out/$name.out" 2>&1 &
  pids+=($!)
  printf -v "pid_$name" %s $!
}
stop() {  # NAME SIGNAL
  local v="pid_$1" i
  kill -"$2" "${!v}" 2>/dev/null || true
  for ((i = 0; i < 500; i++)); do kill -0 "${!v}" 2>/dev/null || break; sleep 0.01; done
  wait "${!v}" 2>/dev/null || true
}
start hub "$bin/udp_bus_hub" --listen "127.0.0.1:$port" --stats --rt-priority 79
wait_line hub listening 5
start recorder "$bin/canrecord" --bus "$bus" -o "$out/bus.log" --progress 0
wait_line recorder "^canrecord: recording" 5
start plant "$bin/excavator_plant" --bus "$bus" --mode realtime --scenario "$sc" --rt-priority 76 --summary-json "$out/plant.json"
wait_line plant ready 20
start controller "$bin/excavator_controller" --bus "$bus" --mode realtime --scenario "$sc" --rt-priority 80 --summary-json "$out/controller.json"
wait_line controller ready 20
sleep 0.5
kill -STOP "$pid_plant"
sleep 0.2
kill -CONT "$pid_plant"
echo "the plant stopped for 0.2 s (SIGSTOP, SIGCONT)"
sleep 0.5
stop plant TERM
stop controller TERM
stop recorder INT
stop hub TERM
[[ -s $out/plant.json && -s $out/controller.json ]] || die "a summary is missing"
/usr/bin/python3 "$here/plant_stall_check.py" "$out" "$src/config/excavator.dbc" || die "the checks failed (above)"
