#!/usr/bin/env bash
# What the live view costs the controller in real time: the same real-time bench run (Case 1,
# the proposed controller, SCHED_FIFO where permitted) without the view and with it (the view
# on the bus and a headless Chromium page showing it for the whole run), alternately, and the
# controller's missed periods and wake-up latency of each side by side. A measurement on a
# shared machine, not a pass/fail test: docs/view.md reports its numbers.
# usage: realtime_cost.sh <bin dir> [PAIRS=2] [SECONDS=30] [UDP PORT=29700] [HTTP PORT=29701]
set -uo pipefail
bin=$(cd "$1" && pwd) pairs=${2:-2} secs=${3:-30} port=${4:-29700} http=${5:-29701}
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() {  # run <name> [--view]
  local name=$1
  shift
  "$bin/excavator_bench" --case 1 --controller proposed --mode realtime --rt-priority 80 --duration "$secs" \
    --bus "udp:127.0.0.1:$port" --json --quiet "$@" >"$out/$name.json" 2>"$out/$name.err" &
  local bench=$!
  if [[ $* == *--view* ]]; then
    for _ in $(seq 200); do grep -q "live view at" "$out/$name.err" && break; sleep 0.05; done
    node "$here/view_page.mjs" hold "http://127.0.0.1:$http/" "$out" "$((secs - 2))" >/dev/null 2>&1 &
  fi
  wait "$bench"
  wait
  /usr/bin/python3 - "$out/$name.json" "$out/hold.json" "$name" <<'PY'
import json, os, sys
s = json.load(open(sys.argv[1]))
c = s["bench"]["controller"]
page = ""
if sys.argv[3].startswith("with") and os.path.exists(sys.argv[2]):
    h = json.load(open(sys.argv[2]))
    page = f"  page: {h.get('samples', 0)} samples, {h.get('redraws', 0)} redraws"
    os.remove(sys.argv[2])
print(f"{sys.argv[3]:<12} cycles {c['cycles']:>6}  missed periods {c['missed_periods']:>3}  "
      f"wake-up latency p99 {c['wake_latency_p99_s'] * 1e6:7.1f} us  max {c['wake_latency_max_s'] * 1e6:8.1f} us  "
      f"execution p99 {c['exec_time_p99_s'] * 1e6:6.1f} us{page}")
PY
}
echo "real-time bench, Case 1, ${secs} s a run, $pairs pair(s), without and with the view (and a page) alternately"
for i in $(seq "$pairs"); do
  run "without_$i"
  run "with_$i" --view --view-listen "$http"
done
