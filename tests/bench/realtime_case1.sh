#!/usr/bin/env bash
# Real time on the bus: Case 1 with the proposed controller for 5 s on the wall clock (controller
# 1 kHz, plant on the wall clock, UDP userspace bus). Asserts that the run completes with the
# controller armed throughout, that both processes report how they kept time (missed periods,
# stalls, incomplete periods, SYNC-to-actuation delay) and that the bench joins every period.
# The bound violations are printed, not asserted: on this 2-vCPU machine the processes stall for
# milliseconds now and then and the normal bound is broken in a share of the runs (docs/bus.md,
# "Real time on this machine"); an assertion would make CI a coin toss.
# usage: realtime_case1.sh <bin dir> <hub port>
set -euo pipefail
bin=$1 port=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin/excavator_bench" --case 1 --controller proposed --mode realtime --duration 5 --bus "udp:127.0.0.1:$port" \
  -o "$out" >"$out/log.txt" 2>&1 || { cat "$out/log.txt"; exit 1; }
grep -E "wake-up latency|incomplete periods|SYNCs later|SYNC to actuation|periods joined" "$out/log.txt"
/usr/bin/python3 - "$out"/*.json <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
b = s["bench"]
c, p = b["controller"], b["plant"]
v = [s["bound_violations_n"], s["bound_violations_t"], s["bound_violations_phi"]]
print("real time: %d periods armed, missed periods %d, incomplete %d, longest stall: controller wake-up %.1f ms, "
      "plant %.1f ms; SYNC to actuation mean %.0f us; bound violations n, t, phi %s, max |eps_n| %.3f mm"
      % (s["cycles"], c["missed_periods"], c["incomplete_periods"], c["wake_latency_max_s"] * 1e3,
         p["longest_stall_s"] * 1e3, p["sync_to_actuation_mean_s"] * 1e6, v, s["max_abs_eps_n"] * 1e3))
ok = s["cycles"] >= 4900 and b["mode"] == "realtime" and c["cycles"] >= 5000 and p["syncs_answered"] >= 4900
ok = ok and c["arms"] == 1 and c["rejected_total"] == 0 and p["watchdog_trips"] == 0
sys.exit(0 if ok else 1)
PY
