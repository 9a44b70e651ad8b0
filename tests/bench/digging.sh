#!/usr/bin/env bash
# The digging sequence on the bench (two processes, lockstep on the userspace bus): three trench
# passes at growing depth sent as jobs, an arm per pass confirmed on the controller's PassState.
# Each pass runs whole, reaches its depth and keeps every bound.
# usage: digging.sh <bin dir> <source dir> <hub port>
set -euo pipefail
bin=$1 src=$2 port=$3
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin/excavator_bench" --scenario "$src/scenarios/trench_pass.toml" --passes 3 --pass-depth-m 0.1 \
  --bus "udp:127.0.0.1:$port" --json --quiet >"$out/run.json" 2>"$out/bench.err" || { cat "$out/bench.err"; exit 1; }
/usr/bin/python3 - "$out/run.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
passes, ctrl = r["passes"], r["bench"]["controller"]
for i, p in enumerate(passes):
    print("pass %d: from %.3f s for %.3f s, reference down to %.4f m, max |eps|/b %s, violations %d"
          % (i + 1, p["start_s"], p["duration_s"], p["deepest_reference_m"],
             " ".join("%.2f" % x for x in p["max_error_ratio"]), p["bound_violations"]))
print("controller: %d arms, %d approaches, %d jobs accepted, %d refused requests"
      % (ctrl["arms"], ctrl["approaches"], ctrl["jobs"]["accepted"], ctrl["refused_requests"]))
ok = (len(passes) == 3 and ctrl["arms"] == 3 and ctrl["approaches"] == 2 and ctrl["jobs"]["accepted"] == 3
      and all(p["bound_violations"] == 0 and p["duration_s"] > 10.0 for p in passes)
      and [round(p["deepest_reference_m"], 6) for p in passes] == [-0.45, -0.55, -0.65])
sys.exit(0 if ok else 1)
PY
