#!/usr/bin/env bash
# Benchmark: seconds to replay a black-box log offline (target: a 60 s log in at most 1 s).
# Records a log of the given length (excavator_sim --blackbox, Case 1, proposed), replays it N
# times with excavator_replay and prints each run's wall time and the median. Asserts nothing.
# usage: tools/benchmarks/replay_speed.sh [--bin DIR] [--seconds S (60)] [--runs N (5)]
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/default/bin seconds=60 runs=5
while (($#)); do
  case $1 in
    --bin) bin=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    -h | --help) sed -n 2,5p "$0" | sed 's/^# //'; exit 0 ;;
    *) echo "replay_speed: unknown option '$1'" >&2; exit 2 ;;
  esac
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin/excavator_sim" --case 1 --controller proposed --duration "$seconds" --blackbox "$tmp/bb.log" --quiet >/dev/null
echo "log: $seconds s, $(wc -l <"$tmp/bb.log") frames, $(($(wc -c <"$tmp/bb.log") / 1024)) KiB"
for ((i = 1; i <= runs; i++)); do
  "$bin/excavator_replay" "$tmp/bb.log" --case 1 --controller proposed --json 2>/dev/null >>"$tmp/runs.jsonl"
done
/usr/bin/python3 - "$tmp/runs.jsonl" "$seconds" <<'PY'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
walls = [r["wall_s"] for r in runs]
assert all(r["equal"] for r in runs), "a replay was not equal"
med = statistics.median(walls)
print("replay wall s: %s; median %.3f s for %s s of log (%.0fx real time), %d frames/s"
      % (", ".join("%.3f" % w for w in walls), med, sys.argv[2], float(sys.argv[2]) / med, runs[0]["records"] / med))
PY
