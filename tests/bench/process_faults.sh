#!/usr/bin/env bash
# Process faults on the real-time bench (issues 7 and 19): a bus node killed with SIGKILL mid-run,
# then restarted, on the userspace UDP bus, every frame recorded by canrecord; the recording
# (candump -L), the processes' summaries, the controller's black box and the plant's truth are
# judged by process_faults_check.py (what it checks and why: its docstring).
#
#   plant:      the controller armed, holding the machine (process_faults_hold.toml); the plant
#               killed: the controller must detect the silent inputs input_timeout_periods
#               after their last answer, be in the safe state at once (within 3 periods) and
#               send only neutral valve commands; the plant restarted: its valve driver comes up
#               latched (neutral), the controller stays safe until a new arm request, which
#               re-arms it, and only that period's command carries the DriverReset that clears
#               the driver's latch: no spool moves before it.
#   controller: the controller armed, the machine moving (process_faults_move.toml); the
#               controller killed: the valve driver must put the spools to neutral and latch
#               within its command timeout (config/machine.toml [valve_driver]
#               command_timeout_periods, 3 ms of plant time) of the last command it acted on. With
#               the controller gone nobody sends SYNC and the plant answers none, so a standby SYNC
#               producer (excavator_sync_standby: SYNC only, never a valve command), told by
#               SIGUSR1 that the controller is dead, takes over after 1.5 ms of silence for 100
#               periods, on the killed controller's grid: the plant's answers (VALVE_STATUS:
#               Faults, spool feedback) and its truth records sample the trip once a period
#               (1.7, 2.7, 3.7 ms ... after the last command). Then the controller restarted: it
#               must come up in init/ready and send only neutral commands, and the driver, latched,
#               must stay neutral although those commands are valid and fresh: nothing moves. Then
#               an operator re-arm of the restarted controller: its DriverReset clears the latch
#               and the machine moves again, only from that period on.
#
# The operator: an armed controller needs the operator's heartbeat (OPERATOR_CMD every 50 ms,
# machine file [operator]) for as long as it is armed, so the arm is `excavator_operator --arm
# --wait-mode armed --hold 0` in the background, stopped with SIGTERM when it is no longer needed
# (the plant case: before the re-arm; the controller case: just after the kill). One operator
# process at a time (two would be two senders of OPERATOR_CMD, their alive counters colliding):
# each is stopped, and has written --counter-file, before the next starts.
#
# Real time on a shared 2-CPU machine: every bus node runs SCHED_FIFO, so that other work on the
# machine does not stall it. On the last CPU (the controller's, as the bench pins it) the
# controller (80), the standby (79) and the recorder (78); on the others the hub (79), the
# operator (78: its heartbeat is a safety input; as a normal task, and at 77 beside the controller
# and the recorder, it starved for 250 ms under ASan) and the plant (76). Not the recorder beside the plant: a restarted plant first works through the frames queued
# while it started (about 0.5 s of bus traffic, a burst of computing) and starved the recorder
# until its socket overflowed (1224 frames lost, which the checks reported). Each
# excavator_operator run stays a peer of the hub after it exits (the hub forwards every frame to
# it, which delays the answers): the script runs only two.
# The checks count periods (the recording's SYNC frames), not wall time. An attempt the machine
# disturbed (a fault before the kill that a stall measured on the recording explains: input
# timeouts, loop overruns, a controller stall; the arm request not carried out within 5 s; no
# standby sample near the driver's bound) is reported with what disturbed it and repeated, at
# most five times; no bound is relaxed. Five disturbed attempts: the test is reported SKIPPED
# (exit 77), the host could not show it. Anything else that goes wrong fails.
# usage: process_faults.sh <bin dir> plant|controller <hub port>
#   EXC_PROCESS_FAULTS_KEEP=DIR keeps each attempt's files (recording, summaries) in DIR/attempt<N>.
set -euo pipefail
bin=$(cd "$1" && pwd) what=$2 port=$3
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
[[ $what == plant || $what == controller ]] || { echo "usage: $0 <bin dir> plant|controller <hub port>"; exit 2; }
bus=udp:127.0.0.1:$port
ncpu=$(nproc)
last_cpu=$((ncpu - 1)) other_cpus=0-$((ncpu > 1 ? ncpu - 2 : 0))
for tool in udp_bus_hub canrecord excavator_plant excavator_controller excavator_operator excavator_sync_standby; do
  [[ -x $bin/$tool ]] || { echo "FAIL: $bin/$tool is not built"; exit 1; }
done

out=$(mktemp -d)
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [[ -n ${KEEP_OUT:-} ]] && cp -r "$out" "$KEEP_OUT"; rm -rf "$out"
}
trap cleanup EXIT
trap 'exit 143' TERM INT  # so that a ctest timeout still runs the cleanup
die() { echo "FAIL: $*"; exit 1; }

# start NAME CPUS CMD...: in the background, output to $out/NAME.out, pid in pid_NAME.
start() {
  local name=$1 cpus=$2
  shift 2
  taskset -c "$cpus" "$@" >"$out/$name.out" 2>&1 &
  pids+=($!)
  printf -v "pid_$name" %s $!
}
pid_of() { local v="pid_$1"; echo "${!v}"; }
# wait_line NAME REGEX SECONDS: until the process's output has the line; fails if it exits first.
wait_line() {
  local i
  for ((i = 0; i < $3 * 100; i++)); do
    grep -qE "$2" "$out/$1.out" && return 0
    kill -0 "$(pid_of "$1")" 2>/dev/null || { cat "$out/$1.out"; die "$1 exited before printing '$2'"; }
    sleep 0.01
  done
  cat "$out/$1.out"
  die "$1 did not print '$2' within $3 s"
}
# stop NAME SIGNAL: signal it and wait for it (5 s, then SIGKILL and fail).
stop() {
  local p i
  p=$(pid_of "$1")
  kill -"$2" "$p" 2>/dev/null || true
  for ((i = 0; i < 500; i++)); do kill -0 "$p" 2>/dev/null || break; sleep 0.01; done
  if kill -0 "$p" 2>/dev/null; then kill -KILL "$p"; die "$1 did not stop on SIG$2 within 5 s"; fi
  wait "$p" 2>/dev/null || true
}
mark() { echo "$1 $(date +%s.%N)" >>"$out/marks"; }

# operator NAME ARGS...: excavator_operator in the background (the attempt's counter file), waits
# until it holds (the controller reported armed); 3 when it gave up (not armed within 5 s).
operator() {
  local name=$1 i
  shift
  start "$name" "$other_cpus" chrt -f 78 "$bin/excavator_operator" --bus "$bus" --arm --wait-mode armed --timeout-s 5 --hold 0 \
    --counter-file "$out/operator.counter" "$@"
  for ((i = 0; i < 1000; i++)); do
    grep -q "holding" "$out/$name.out" && { grep "controller mode" "$out/$name.out" | head -1; return 0; }
    kill -0 "$(pid_of "$name")" 2>/dev/null || { cat "$out/$name.out"; return 3; }
    sleep 0.01
  done
  cat "$out/$name.out"
  return 3
}

run_plant() {
  local sc=$here/process_faults_hold.toml
  local plant=("$bin/excavator_plant" --bus "$bus" --mode realtime --scenario "$sc" --rt-priority 76)
  local ctrl=("$bin/excavator_controller" --bus "$bus" --mode realtime --scenario "$sc" --rt-priority 80 --spin-us 150)
  start plant1 "$other_cpus" "${plant[@]}" --summary-json "$out/plant1.json"
  wait_line plant1 "ready" 20
  start controller "$last_cpu" "${ctrl[@]}" --summary-json "$out/controller.json" --blackbox "$out/controller.bb"
  wait_line controller "ready" 20
  mark arm
  operator op1 || return 3
  sleep 0.4
  kill -KILL "$pid_plant1"
  wait "$pid_plant1" 2>/dev/null || true
  mark plant_killed  # after it is gone: no frame of it can be later
  echo "killed the plant (SIGKILL)"
  sleep 0.3
  mark plant_restarted
  start plant2 "$other_cpus" "${plant[@]}" --summary-json "$out/plant2.json" --truth "$out/plant2.truth"
  wait_line plant2 "ready" 20
  sleep 0.5
  stop op1 TERM  # one operator at a time: this one has written the counter file
  mark rearm
  # Not armed within 5 s: the checks tell why (the restarted plant was there: not a disturbance).
  operator op2 || echo "the re-arm's operator gave up (see above)"
  sleep 0.4
  mark stop
  stop plant2 TERM  # first: the controller goes on sending, the driver does not trip at the end
  stop controller TERM
  stop op2 TERM
}

run_controller() {
  local sc=$here/process_faults_move.toml
  local ctrl=("$bin/excavator_controller" --bus "$bus" --mode realtime --scenario "$sc" --rt-priority 80 --spin-us 150)
  start plant "$other_cpus" "$bin/excavator_plant" --bus "$bus" --mode realtime --scenario "$sc" --rt-priority 76 \
    --summary-json "$out/plant.json" --truth "$out/plant.truth"
  wait_line plant "ready" 20
  start controller1 "$last_cpu" "${ctrl[@]}"
  wait_line controller1 "ready" 20
  local t_start
  t_start=$(date +%s.%N)
  mark arm
  operator op1 || return 3
  start standby "$last_cpu" chrt -f 79 "$bin/excavator_sync_standby" --bus "$bus" --silence-ms 1.5 --periods 100 \
    --wait-s 20 --on-sigusr1
  wait_line standby "first SYNC heard" 10
  # The move runs from 0.5 s to 3.5 s of the controller's time: the kill at 1.5 s.
  sleep "$(/usr/bin/python3 -c "import sys; print(max(0.0, 1.5 - (float(sys.argv[2]) - float(sys.argv[1]))))" \
    "$t_start" "$(date +%s.%N)")"
  kill -KILL "$pid_controller1"
  kill -USR1 "$pid_standby"  # now it may take over, once SYNC is silent (not on a mere stall of the controller)
  wait "$pid_controller1" 2>/dev/null || true
  mark controller_killed  # after it is gone: no frame of it can be later
  echo "killed the controller (SIGKILL)"
  stop op1 TERM  # nothing to hold now; one operator at a time (it has written the counter file)
  local i
  for ((i = 0; i < 500; i++)); do kill -0 "$pid_standby" 2>/dev/null || break; sleep 0.01; done
  wait "$pid_standby" || { cat "$out/standby.out"; die "the standby SYNC producer failed"; }
  sed 's/^/  /' "$out/standby.out"
  mark controller_restarted
  start controller2 "$last_cpu" "${ctrl[@]}" --summary-json "$out/controller2.json" --blackbox "$out/controller2.bb"
  wait_line controller2 "ready" 20
  sleep 0.8  # its valid, fresh, neutral commands: the latched driver must not act on them
  mark rearm
  operator op2 || echo "the re-arm's operator gave up (see above)"
  sleep 1.0  # the machine moves again
  mark stop
  stop plant TERM  # first: the controller goes on sending, the driver does not trip at the end
  stop controller2 TERM
  stop op2 TERM
}

for attempt in 1 2 3 4 5; do
  rm -rf "${out:?}"/*
  start hub "$other_cpus" "$bin/udp_bus_hub" --listen "127.0.0.1:$port" --stats --rt-priority 79
  wait_line hub "listening" 5
  # The recorder joins first (the hub's first peer: its forwarding count is checked).
  start recorder "$last_cpu" chrt -f 78 "$bin/canrecord" --bus "$bus" -o "$out/bus.log" --progress 0
  wait_line recorder "^canrecord: recording" 5
  echo "attempt $attempt: $what killed and restarted, bus $bus"
  set +e
  "run_$what"
  rc=$?
  set -e
  if ((rc == 0)); then
    stop recorder INT
    stop hub TERM
    set +e
    /usr/bin/python3 "$here/process_faults_check.py" "$what" --dir "$out" --dbc "$src/config/excavator.dbc" \
      --machine "$src/config/machine.toml" \
      --scenario "$here/process_faults_$([[ $what == plant ]] && echo hold || echo move).toml" | tee "$out/check.out"
    rc=${PIPESTATUS[0]}
    set -e
  else
    echo "attempt $attempt: the controller was not armed within 5 s (disturbed by the machine's load, see above)"
    rc=3
  fi
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  pids=()
  if [[ -n ${EXC_PROCESS_FAULTS_KEEP:-} ]]; then
    mkdir -p "$EXC_PROCESS_FAULTS_KEEP/attempt$attempt" && cp -a "$out"/. "$EXC_PROCESS_FAULTS_KEEP/attempt$attempt"/
  fi
  if ((rc == 0)); then echo "PASS: $what killed and restarted (attempt $attempt)"; exit 0; fi
  if ((rc != 3)); then
    for f in "$out"/*.out; do [[ $f == */check.out ]] || { echo "--- $(basename "$f")"; tail -15 "$f"; }; done
    # Last, where a log cut to its tail still shows them: the checks that failed.
    echo "--- the failed checks (attempt $attempt)"
    grep -E '^FAIL' "$out/check.out" 2>/dev/null || echo "(none: the checker stopped before its checks, see above)"
    exit 1
  fi
done
echo "SKIPPED: five attempts, each disturbed by the machine's load before the kill (see above)"
exit 77
