#!/usr/bin/env bash
# excavator_operator --job against the real controller on the userspace UDP bus (real time, no
# plant: the controller assembles, checks and answers jobs in its periods whether or not the
# machine answers). Job files of scenarios/jobs/ go to the controller and come back accepted, in
# the slots they name, across invocations (--counter-file keeps every alive counter); a job file
# the controller's own check would refuse is refused before anything is sent; the controller's
# summary counts what it answered.
# usage: operator_jobs.sh <bin dir> <hub port>
set -uo pipefail
bin=$1 port=$2
src=$(cd "$(dirname "$0")/../.." && pwd)
bus=udp:127.0.0.1:$port
out=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  wait 2>/dev/null
  rm -rf "$out"
}
trap cleanup EXIT
fail=0
die() { echo "FAIL: $*"; exit 1; }
wait_for() {  # wait_for FILE REGEX SECONDS
  for _ in $(seq $((${3} * 100))); do grep -Eq -- "$2" "$1" 2>/dev/null && return 0; sleep 0.01; done
  return 1
}
expect() {  # expect FILE REGEX...
  local f=$1
  shift
  for re in "$@"; do grep -Eq -- "$re" "$f" || { echo "FAIL: no line matching '$re' in $f"; cat "$f"; fail=1; }; done
}

"$bin/udp_bus_hub" --listen "127.0.0.1:$port" --stats >"$out/hub.out" 2>&1 &
pids+=($!)
wait_for "$out/hub.out" listening 5 || die "the hub did not start: $(cat "$out/hub.out")"
"$bin/excavator_controller" --case 1 --bus "$bus" --mode realtime --duration 20 >"$out/ctl.out" 2>&1 &
ctl=$!
pids+=($ctl)
sleep 0.5
kill -0 "$ctl" 2>/dev/null || die "the controller did not start: $(cat "$out/ctl.out")"

op=("$bin/excavator_operator" --bus "$bus" --counter-file "$out/counter" --timeout-s 5)
n=0
for job in case2_slope45 trench_pass case1_horizontal; do
  n=$((n + 1))
  echo "--- job $n: scenarios/jobs/$job.toml"
  "${op[@]}" --job "$src/scenarios/jobs/$job.toml" --job-id $((n + 20)) >"$out/$n.out" 2>&1
  rc=$?
  cat "$out/$n.out"
  [[ $rc == 0 ]] || { echo "FAIL: job $n exited $rc"; fail=1; }
  expect "$out/$n.out" "^excavator_operator: job $((n + 20)) for slot [0-9]+: accepted \(detail 0\); stored jobs: "
done
expect "$out/1.out" "sent job 21 for slot 2 \(line, 1 frame\)" "stored jobs: 1,2$"
expect "$out/2.out" "sent job 22 for slot 3 \(path of 4 points, 2 frames\)" "stored jobs: 1,2,3$"
expect "$out/3.out" "stored jobs: 1,2,3$"
# --slot moves a job; the counter file holds all three counters.
"${op[@]}" --job "$src/scenarios/jobs/case2_slope45.toml" --slot 16 --job-id 7 >"$out/4.out" 2>&1 || fail=1
cat "$out/4.out"
expect "$out/4.out" "job 7 for slot 16: accepted" "stored jobs: 1,2,3,16$"
grep -Eq '^[0-9]+ 4 1$' "$out/counter" || { echo "FAIL: counter file '$(cat "$out/counter")', want 'N 4 1'"; fail=1; }

echo "--- a job the controller would refuse: refused before anything is sent"
sed 's/start_m = \[2.3, -0.4\]/start_m = [9.0, -0.4]/' "$src/scenarios/jobs/case1_horizontal.toml" >"$out/far.toml"
"${op[@]}" --job "$out/far.toml" >"$out/5.out" 2>&1
rc=$?
cat "$out/5.out"
[[ $rc == 2 ]] || { echo "FAIL: a refused job file exited $rc, want 2"; fail=1; }
expect "$out/5.out" "^excavator_operator: --job .*far.toml: 1 problem" "^  job: the contour fails the controller's check \(outside_tip_box\) at \(9, -0.4\) m"
grep -q "sent job" "$out/5.out" && { echo "FAIL: the refused job was sent"; fail=1; }

kill -INT "$ctl"
wait "$ctl"
tail -7 "$out/ctl.out"
expect "$out/ctl.out" "^  jobs: 5 frames, 4 accepted, 0 refused, 0 answers lost; stored slots 0x8007, active 1$"
((fail == 0)) && echo "operator jobs: all checks passed"
exit $fail
