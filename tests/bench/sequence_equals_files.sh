#!/usr/bin/env bash
# Case 1 then Case 2 as two jobs sent over the bus to one controller process (excavator_bench
# --then): each run's metrics and per-sample CSV equal, bit for bit, the in-process run whose
# contour came from the scenario file (excavator_sim); the controller ran both (two arms, two
# jobs accepted, both runs' periods); its black box replays bit for bit (excavator_replay
# --run-periods).
# usage: sequence_equals_files.sh <bin dir> <hub port>
set -euo pipefail
bin=$1 port=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for c in 1 2; do
  "$bin/excavator_sim" --case $c --controller proposed -o "$out/file$c" --quiet >/dev/null
done
"$bin/excavator_bench" --case 1 --then 2 --controller proposed --mode lockstep --bus "udp:127.0.0.1:$port" \
  -o "$out/seq" --json --quiet --blackbox "$out/seq.log" >"$out/seq.json"
"$bin/excavator_replay" "$out/seq.log" --tuning "$out/seq.log.tuning.toml" --run-periods 10000 --quiet
for c in 1 2; do
  a=$(ls "$out"/file$c/*.csv) b="$out/seq/case${c}_proposed.csv"
  if ! cmp "$a" "$b"; then
    echo "FAIL: run $c of the sequence: its CSV differs from the file run's"
    diff <(head -c 3000 "$a") <(head -c 3000 "$b") | head -20
    exit 1
  fi
  echo "run $c: CSV identical ($(($(wc -l <"$a") - 1)) samples)"
done
/usr/bin/python3 - "$out" <<'PY'
import json, sys, glob
out = sys.argv[1]
seq = json.load(open(out + "/seq.json"))["runs"]
assert len(seq) == 2, len(seq)
ok = True
for c in (1, 2):
    f = json.load(open(glob.glob(out + "/file%d/*.json" % c)[0]))
    s = json.load(open(out + "/seq/case%d_proposed.json" % c))
    assert s == seq[c - 1], "the files and --json disagree"
    # Every metric, exactly; not the wall time or how the bench's processes kept time.
    # The valve driver's figures are the plant's: the bench has them in bench.plant.
    keys = sorted((set(f) | set(s)) - {"wall_s", "bench", "valve_driver"})
    diff = [k for k in keys if f.get(k) != s.get(k)]
    keys += ["valve_driver." + k for k in f["valve_driver"]]
    diff += ["valve_driver." + k for k, v in f["valve_driver"].items() if s["bench"]["plant"].get(k) != v]
    print("run %d: %d metrics compared, %d differ%s" % (c, len(keys), len(diff), (": " + ", ".join(diff)) if diff else ""))
    ok = ok and not diff and s["cycles"] > 0
ctrl = seq[0]["bench"]["controller"]
print("controller: %d periods, %d arms, jobs accepted %d" % (ctrl["cycles"], ctrl["arms"], ctrl["jobs"]["accepted"]))
ok = ok and ctrl["cycles"] == 2 * seq[0]["cycles"] and ctrl["arms"] == 2 and ctrl["jobs"]["accepted"] == 2
ok = ok and seq[0]["bench"]["controller"] == seq[1]["bench"]["controller"]
sys.exit(0 if ok else 1)
PY
