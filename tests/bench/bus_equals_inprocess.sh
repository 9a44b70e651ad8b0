#!/usr/bin/env bash
# A lockstep run over the bus (controller and plant as two processes on the UDP userspace bus)
# gives the same result bits as the in-process runner: the per-sample CSVs are byte-identical,
# and the run keeps every error inside its bound.
# usage: bus_equals_inprocess.sh <bin dir> <case 1|2 | scenario file> <hub port> [options for both runs]
set -euo pipefail
bin=$1 case=$2 port=$3
shift 3
if [[ $case == 1 || $case == 2 ]]; then
  run=(--case "$case" --controller proposed "$@")
else
  run=(--scenario "$case" "$@")
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin/excavator_sim" "${run[@]}" -o "$out/inprocess" --quiet >/dev/null
"$bin/excavator_bench" "${run[@]}" --mode lockstep --bus "udp:127.0.0.1:$port" -o "$out/bus" --quiet
a=$(ls "$out"/inprocess/*.csv) b=$(ls "$out"/bus/*.csv)
rows=$(($(wc -l <"$a") - 1))
if ! cmp "$a" "$b"; then
  echo "FAIL: the bus run's CSV differs from the in-process run's"
  diff <(head -c 2000 "$a") <(head -c 2000 "$b") | head -20
  exit 1
fi
echo "identical: $rows samples, $(wc -c <"$a") bytes"
/usr/bin/python3 - "$out"/bus/*.json <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
v = [s["bound_violations_n"], s["bound_violations_t"], s["bound_violations_phi"]]
print("bound violations n, t, phi:", v, " max |eps_n| %.3f mm" % (s["max_abs_eps_n"] * 1e3))
sys.exit(0 if v == [0, 0, 0] and s["cycles"] > 0 else 1)
PY
