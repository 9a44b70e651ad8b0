#!/usr/bin/env bash
# canrecord records the lockstep bench on the userspace UDP bus: every frame of the 2000 periods
# of a 2 s run (SYNC, the three encoders, VALVE_STATUS, VALVE_CMD and CTRL_STATUS once a period,
# CTRL_TELEMETRY every 10th, CTRL_REJECTS every 100th, the one arm request), counts matching the bench's JSON summary, and
# every frame decodes through the DBC with E2E (one receiver of all messages) without a reject.
#
# The bench starts its own hub on the port, then the plant, the controller, then arms: canrecord
# must join in between (started beside the bench, it lost the first ~40 periods once in eight
# loaded runs). So the bench runs from a folder of its own where "excavator_plant" is a wrapper
# that starts canrecord on the hub (up by then: the bench waits for it), waits until canrecord has
# joined, and then becomes the real plant. The bench itself is unchanged (a copy: it starts its
# siblings from beside its own executable).
# usage: record_bench.sh <bin dir> <hub port>
set -uo pipefail
bin=$(cd "$1" && pwd) port=$2
out=$(mktemp -d)
rec_pid() { cat "$out/rec.pid" 2>/dev/null; }
cleanup() {
  [[ -n $(rec_pid) ]] && kill "$(rec_pid)" 2>/dev/null
  rm -rf "$out"
}
trap cleanup EXIT
die() { echo "FAIL: $*"; exit 1; }

mkdir "$out/bench"
ln "$bin/excavator_bench" "$out/bench/" 2>/dev/null || cp "$bin/excavator_bench" "$out/bench/" || die "cannot copy the bench"
ln -s "$bin/udp_bus_hub" "$bin/excavator_controller" "$out/bench/"
{
  echo '#!/usr/bin/env bash'
  echo '# canrecord joins the bench'"'"'s hub first: its join datagram reaches the hub before any of the plant'"'"'s.'
  printf '%q --bus udp:127.0.0.1:%s -o %q </dev/null >/dev/null 2>%q &\n' "$bin/canrecord" "$port" "$out/bench.log" "$out/rec.err"
  printf 'echo $! >%q\n' "$out/rec.pid"
  printf 'for _ in $(seq 500); do grep -q "^canrecord: recording" %q && break; sleep 0.01; done\n' "$out/rec.err"
  printf 'grep -q "^canrecord: recording" %q || { echo "wrapper: canrecord did not start" >&2; exit 1; }\n' "$out/rec.err"
  printf 'exec %q "$@"\n' "$bin/excavator_plant"
} >"$out/bench/excavator_plant"
chmod +x "$out/bench/excavator_plant"

"$out/bench/excavator_bench" --case 1 --controller proposed --mode lockstep --bus "udp:127.0.0.1:$port" --duration 2 \
  --json --quiet >"$out/bench.json" 2>"$out/bench.err"
rc=$?
cat "$out/bench.err"
[[ $rc == 0 ]] || die "the bench exited $rc"
[[ -n $(rec_pid) ]] || die "canrecord was not started"
sleep 0.2
kill -INT "$(rec_pid)"
for _ in $(seq 500); do kill -0 "$(rec_pid)" 2>/dev/null || break; sleep 0.01; done
cat "$out/rec.err"
grep -q "^canrecord: lost before they were read" "$out/rec.err" || die "canrecord did not end with its summary"
"$bin/canlog_check" "$out/bench.log" >"$out/check.json" || die "canlog_check: $(cat "$out/check.json")"

/usr/bin/python3 - "$out/bench.json" "$out/check.json" "$out/rec.err" "$out/bench.err" <<'PY'
import json, re, sys
s = json.load(open(sys.argv[1]))
c = json.load(open(sys.argv[2]))
rec = open(sys.argv[3]).read()
# The bench is the operator node: its heartbeats and arm requests, as it counted them.
op = re.search(r"operator: (\d+) heartbeats, (\d+) arm request\(s\), (\d+) job frames", open(sys.argv[4]).read())
if op is None:
    sys.exit("FAIL: the bench did not report its operator frames")
operator_frames = int(op.group(1)) + int(op.group(2))
job_frames = int(op.group(3))
cycles = s["cycles"]
ctrl, plant = s["bench"]["controller"], s["bench"]["plant"]
answered = plant["syncs_answered"]
want = {"SYNC": ctrl["cycles"], "ENC_BOOM": answered, "ENC_ARM": answered, "ENC_BUCKET": answered,
        "VALVE_STATUS": answered, "VALVE_CMD": ctrl["cycles"], "CTRL_STATUS": ctrl["cycles"],
        "CTRL_REJECTS": ctrl["cycles"] // 100, "CTRL_TELEMETRY": (ctrl["cycles"] + 9) // 10,
        "OPERATOR_CMD": operator_frames}
# The contour went as a job (a line: one JOB_HEADER), answered once.
want["JOB_HEADER"] = min(job_frames, 1)
want["JOB_POINTS"] = job_frames - want["JOB_HEADER"]
want["JOB_ACK"] = ctrl["jobs"]["accepted"] + ctrl["jobs"]["refused"]
got = c["by_message"]
print("bench: %d periods (controller %d cycles, plant answered %d SYNCs, took %d valve commands)"
      % (cycles, ctrl["cycles"], answered, plant["valve_commands"]))
print("recorded: %d frames, %d error frames, rejects %s" % (c["frames"], c["error_frames"], c["rejects"]))
fail = False
for name in sorted(set(want) | set(got)):
    ok = got.get(name, 0) == want.get(name, 0)
    fail |= not ok
    print("  %-13s recorded %5d, expected %5d%s" % (name, got.get(name, 0), want.get(name, 0), "" if ok else "  <- FAIL"))
m = re.search(r"^canrecord: (\d+) frames in .*\n.*rx drops\) (\d+), malformed (\d+)", rec, re.M)
checks = [
    (cycles == 2000, "2000 periods in a 2 s run"),
    (c["frames"] == sum(want.values()), "the recording holds exactly the expected frames"),
    (not c["rejects"] and c["error_frames"] == 0, "every frame decodes without a reject"),
    (m is not None and int(m.group(1)) == c["frames"] and m.group(2) == "0" and m.group(3) == "0",
     "canrecord's summary: the same count, nothing lost"),
    (plant["valve_commands"] in (cycles - 1, cycles), "the plant took every valve command (the last may come after its last step)"),
]
for ok, what in checks:
    print(("ok: " if ok else "FAIL: ") + what)
    fail |= not ok
sys.exit(1 if fail else 0)
PY
