#!/usr/bin/env bash
# Real time on the bus: Case 1 with the proposed controller for 5 s on the wall clock (controller
# 1 kHz on a CPU of its own, plant on the wall clock, UDP userspace bus): every error inside its
# bound while armed, overruns and stalls reported.
#
# This machine is not a real-time one (2 shared vCPUs): now and then it stalls every process for
# milliseconds (cyclictest at SCHED_FIFO 80 sees 7-9 ms in 10 s here). A stall longer than the
# supervisor's input timeout (config/machine.toml [supervisor] input_timeout_periods) starves
# the controller of answers, a skip of stall_max_periods periods in a row is a controller stall,
# and the supervisor then stops the run, as it must. The valve driver (plant) latches when it has
# acted on no command for [valve_driver] command_timeout_periods periods (3 ms): commands come one
# a period, so a host stall of command_timeout_periods - 1 ms between two of them trips it too. The bench (excavator_bench) is the operator node: it sends the heartbeat
# ([operator]) itself, so an operator_heartbeat fault is never the host's. An attempt is therefore
# one of:
#   clean   - armed for the whole run (one arm, the driver reset once by it), nothing rejected, no
#             valve driver trip, every bound kept: PASS;
#   stalled - stopped by the supervisor on a timing fault (an input timeout, loop overruns or a
#             controller stall) with a stall of at least input_timeout_periods - 1 ms measured in
#             that run (the plant's longest catch-up, its longest SYNC to actuation, the
#             controller's latest wake-up or its longest period), or a bound broken in such a run, or a valve driver trip
#             with a measured stall of command_timeout_periods - 1 ms or more: reported and repeated;
#   anything else (another fault, a stop no stall explains, a rejected frame, a driver trip no stall
#             explains, a bound broken with no stall): FAIL at once.
# Up to five attempts. If every one is stalled, the test is reported SKIPPED (exit 77): the host
# could not run 5 s in real time, and the bound was not shown on it. Neither the bound nor the
# supervisor's or the driver's thresholds are relaxed.
#
# With bench options after the machine file (--encoders canopen_cia406: CiA 406 encoders on every
# joint, docs/devices.md) the same run has the encoders' bring-up first, and a clean attempt also
# has every encoder operational at the end; an encoder_device fault (a lost heartbeat) is the
# host's only with a stall of the heartbeat consumer time.
# usage: realtime_case1.sh <bin dir> <hub port> [machine file [bench options...]]
set -euo pipefail
bin=$1 port=$2
machine=${3:-$(dirname "$0")/../../config/machine.toml}
extra=("${@:4}")
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for attempt in 1 2 3 4 5; do
  rm -f "$out"/*.json
  "$bin/excavator_bench" --case 1 --controller proposed --mode realtime --duration 5 --bus "udp:127.0.0.1:$port" \
    --machine "$machine" "${extra[@]}" -o "$out" >"$out/log.txt" 2>&1 || { cat "$out/log.txt"; exit 1; }
  grep -E "wake-up latency|incomplete periods|SYNCs later|SYNC to actuation|periods joined|controller on CPU" "$out/log.txt"
  set +e
  /usr/bin/python3 - "$out"/*.json "$attempt" "$machine" <<'PY'
import json, sys, tomllib
s = json.load(open(sys.argv[1]))
M = tomllib.load(open(sys.argv[3], "rb"))
T = M["supervisor"]["input_timeout_periods"]
D = M["valve_driver"]["command_timeout_periods"]  # the valve driver's command timeout, periods of 1 ms
b = s["bench"]
c, p = b["controller"], b["plant"]
sup = c["supervisor"]
v = [s["bound_violations_n"], s["bound_violations_t"], s["bound_violations_phi"]]
# The host's longest stall as the processes measured it: the plant's catch-up, its SYNC to
# actuation, the controller's wake-up latency and its longest period (wake-up to the last frame
# sent: a controller preempted between its answers and its command sends that command late).
stall = max(p["longest_stall_s"], p["sync_to_actuation_max_s"], c["wake_latency_max_s"], c["exec_time_max_s"])
print("attempt %s: %d periods armed, missed periods %d, incomplete %d, late answers %d, latest controller wake-up "
      "%.1f ms, longest plant stall %.1f ms, longest SYNC to actuation %.1f ms, SYNC to actuation mean %.0f us; "
      "supervisor first fault %s at cycle %d; valve driver trips %d, resets %d; bound violations n, t, phi %s, "
      "max |eps_n| %.3f mm"
      % (sys.argv[2], s["cycles"], c["missed_periods"], c["incomplete_periods"], c["late_answers"],
         c["wake_latency_max_s"] * 1e3, p["longest_stall_s"] * 1e3, p["sync_to_actuation_max_s"] * 1e3,
         p["sync_to_actuation_mean_s"] * 1e6, sup["first_fault"], sup["fault_cycle"], p["watchdog_trips"], p["driver_resets"], v, s["max_abs_eps_n"] * 1e3))
# CANopen encoders (--encoders canopen_cia406, or canopen_cia406_srdo): each operational at the
# end, with its counts (and its SRDO's).
HEARTBEAT_CONSUMER_S = 0.025  # Cia406Master::Config::heartbeat_timeout_us
encoders = [e for e in c.get("canopen_encoders", []) if e["profile"].startswith("canopen_cia406")]
for e in encoders:
    print("encoder %s: %s; %d positions, %d late, %d doubled, %d refused, %d heartbeats"
          % (e["joint"], e["describe"], e["positions"], e["late"], e["doubled"], e["refused"], e["heartbeats"]))
    if "srdo" in e:
        print("  its SRDO: %s; %d valid pairs (not compared, no recent TPDO1: %d), %d refused, %d out of order"
              % (e["srdo"]["state"], e["srdo"]["pairs"], e["srdo"]["unchecked"], e["srdo"]["refused"],
                 e["srdo"]["out_of_order"]))
encoders_ok = all(e["state"] == "operational" and not e["failed"] for e in encoders)
if encoders:
    print("incomplete periods %d, of them while an encoder was not operational (its bring-up) %d"
          % (c["incomplete_periods"], c["incomplete_periods_bringup"]))
clean_frames = c["arms"] == 1 and c["rejected_total"] == 0
# The driver comes up latched: the one arm's DriverReset clears it, once.
if clean_frames and encoders_ok and p["watchdog_trips"] == 0 and p["driver_resets"] == 1 and sup["first_fault"] == "none" and s["cycles"] >= 4900 and v == [0, 0, 0]:
    sys.exit(0)
timing = sup["first_fault"] in ("enc_boom_timeout", "enc_arm_timeout", "enc_bucket_timeout",
                                "valve_status_timeout", "loop_overruns", "controller_stall") or (
    sup["first_fault"] == "encoder_device" and stall >= HEARTBEAT_CONSUMER_S)
# A timing fault is the host's when a stall of T - 1 ms was measured, or when the controller
# measured its own lateness adding up to one: its loop missed T - 1 periods, or T answers came
# after its sample window (late answers: the plant or the bus late).
explained = stall >= (T - 1) * 1e-3 or c["missed_periods"] >= T - 1 or c["late_answers"] >= T
# The valve driver trips only when it acted on no command for D periods (D ms). Commands come one
# a period, so a stall of s ms between two of them makes a gap of 1 + s ms: a stall of D - 1 ms or
# more explains a trip, as T - 1 ms explains an input timeout (and the driver stays latched: at
# most one trip, after the arm's reset). So do stalls that add up: the controller's loop late
# (missed periods: D - 1 of them) while the plant is late too. Then the driver's own measure must
# show the gap that tripped it: its longest gap between commands at least D ms.
gap = p["longest_command_gap_s"]
host_gap = stall >= (D - 1) * 1e-3 or c["missed_periods"] >= D - 1
driver_gap = p["watchdog_trips"] == 1 and gap >= D * 1e-3 and host_gap
print("valve driver: longest gap between commands acted on %.2f ms (command timeout %d ms); the controller's loop missed "
      "%d periods" % (gap * 1e3, D, c["missed_periods"]))
explained_trips = p["watchdog_trips"] == 0 or driver_gap
# A driver latched by such a stall is, to the armed controller, a valve driver fault (its status
# shows the latch): the same stall explains that.
driver_timing = sup["first_fault"] == "valve_driver_fault" and driver_gap
if clean_frames and explained_trips and ((explained and (timing or sup["first_fault"] == "none")) or driver_timing):
    print("stalled: the host stalled %.1f ms (input timeout %d periods, driver command timeout %d); repeating"
          % (stall * 1e3, T, D))
    sys.exit(3)
print("FAIL: neither clean nor explained by a stall (first fault %s, longest stall %.1f ms, input timeout %d periods, "
      "driver command timeout %d periods, arms %d, rejected %d, driver trips %d, resets %d)"
      % (sup["first_fault"], stall * 1e3, T, D, c["arms"], c["rejected_total"], p["watchdog_trips"], p["driver_resets"]))
sys.exit(1)
PY
  rc=$?
  set -e
  if ((rc == 0)); then echo "PASS: armed for the whole run, every error inside its bound (attempt $attempt)"; exit 0; fi
  if ((rc != 3)); then exit 1; fi
done
echo "SKIPPED: five attempts, the host stalled past the supervisor's or the valve driver's timeouts in each"
exit 77
