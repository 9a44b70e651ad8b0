#!/usr/bin/env bash
# A stall of the operator's process in lockstep is no fault in simulated time: the bench (the
# operator) is stopped with SIGSTOP for 1 s in the middle of a lockstep run, as a loaded host
# does to it for a few milliseconds, which at several times real time is hundreds of controller
# periods.
#   1. default (the plant holds its answers while the operator lags): the run ends armed, the
#      plant reports at least one hold and none given up, and the CSV is byte-identical to the
#      in-process run's;
#   2. --operator-wait-s 0 (no hold), the same stall: the controller goes safe with the fault
#      operator_heartbeat, which shows the hold is what keeps run 1 armed.
# usage: operator_stall.sh <bin dir> <hub port>
set -uo pipefail
bin=$1 port=$2
out=$(mktemp -d)
trap 'kill -CONT "${bench:-0}" 2>/dev/null; rm -rf "$out"' EXIT
fail=0
run=(--case 1 --controller proposed --duration 20)
"$bin/excavator_sim" "${run[@]}" -o "$out/inprocess" --quiet >/dev/null || { echo "FAIL: excavator_sim"; exit 1; }

# stalled_run NAME [bench options]: the bench stopped for 1 s, 0.5 s after its controller started.
stalled_run() {
  local name=$1
  shift
  "$bin/excavator_bench" "${run[@]}" --mode lockstep --bus "udp:127.0.0.1:$port" -o "$out/$name" "$@" >"$out/$name.out" 2>&1 &
  bench=$!
  for _ in $(seq 2000); do pgrep -P "$bench" -f excavator_controller >/dev/null && break; sleep 0.01; done
  pgrep -P "$bench" -f excavator_controller >/dev/null || { echo "FAIL: $name: the controller never started"; cat "$out/$name.out"; return 1; }
  sleep 0.5
  kill -STOP "$bench"
  sleep 1
  kill -CONT "$bench"
  wait "$bench"
  local rc=$?
  grep -E "operator|SUPERVISOR|SAFE STATE|simulated" "$out/$name.out"
  return $rc
}

echo "--- 1. the plant holds while the operator is stopped"
stalled_run hold || { echo "FAIL: the bench exited non-zero"; fail=1; }
grep -q "SUPERVISOR" "$out/hold.out" && { echo "FAIL: the controller went safe although the plant held"; fail=1; }
grep -Eq "answers held for it [1-9][0-9]* " "$out/hold.out" || { echo "FAIL: no hold reported (did the stall miss the run?)"; fail=1; }
grep -Eq "holds given up after [0-9.]+ s 0$" "$out/hold.out" || { echo "FAIL: a hold was given up"; fail=1; }
a=$(ls "$out"/inprocess/*.csv) b=$(ls "$out"/hold/*.csv 2>/dev/null | head -1)
if [[ -z $b ]] || ! cmp "$a" "$b"; then
  echo "FAIL: the stalled bus run's CSV differs from the in-process run's"
  fail=1
else
  echo "identical to the in-process run: $(($(wc -l <"$a") - 1)) samples"
fi

echo "--- 2. no hold (--operator-wait-s 0): the same stall is an operator-heartbeat fault"
stalled_run nohold --operator-wait-s 0
grep -q "first fault operator_heartbeat" "$out/nohold.out" || { echo "FAIL: no operator_heartbeat fault without the hold"; fail=1; }
grep -q "operator (lockstep pace)" "$out/nohold.out" && { echo "FAIL: the plant watched the operator with --operator-wait-s 0"; fail=1; }
[[ $fail == 0 ]] && echo PASS
exit $fail
